"""``place`` on the bundled maps: its time against ``plan``, and the robot's mean speed.

For each bundled map-only scenario (paper, doorway, corridor, uturn, office) times
``place(verify=None)`` (best of three) and, with ``--verify``, ``place`` with its default
verification (``check-domains --samples auto`` and the end-to-end check; once, wall and CPU
seconds of this process, since the machine is shared), each also as a ratio to the baseline
measured first in the same process: one ``plan`` of the bundled paper scenario.

Then the *mean speed*: the route's length over the time the robot takes to reach the goal
when ``simulate`` runs the placement (undisturbed). "before" runs the placement pinned
before this round's changes to placement (``tests/data/pinned/<map>-placed.yaml``, its route
length from its header), "now" the one placed here; both in this process.

Run: ``python benchmarks/bench_place.py [--verify] [--speed V]``.
"""

from __future__ import annotations

import argparse
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.execution.modes import Outcome
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.simulation import simulate
from ballbotnav.io.files import data_path
from ballbotnav.io.maps import load_map
from ballbotnav.io.policies import load_policies
from ballbotnav.io.scenario import load_world
from ballbotnav.placement.placer import place
from ballbotnav.planning.plan import plan_navigation

MAPS = ("paper", "doorway", "corridor", "uturn", "office")
PINNED = Path(__file__).parents[1] / "tests" / "data" / "pinned"
TARGET_PLACE, TARGET_VERIFIED = 10.0, 60.0


def timed(fn: Callable[[], Any], repeat: int = 1) -> tuple[float, Any]:
    """Best wall time of ``repeat`` calls [s] and the last result."""
    best, result = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def cpu_timed(fn: Callable[[], Any]) -> tuple[float, float, Any]:
    """Wall and CPU time of one call [s] and its result."""
    w0, c0 = time.perf_counter(), time.process_time()
    result = fn()
    return time.perf_counter() - w0, time.process_time() - c0, result


def mean_speed(world, policies, robot: RobotParams, length: float) -> float:
    """Route length over the time to reach the goal [m/s] (nan when it is not reached)."""
    run = simulate(Scenario(world, tuple(policies), robot))
    if run.outcome is not Outcome.REACHED:
        return float("nan")
    return length / (int(run.execution.steps[0]) / robot.control_rate)


def pinned_speed(name: str, world, robot: RobotParams) -> float:
    """The mean speed of the placement pinned before (nan without a pin)."""
    path = PINNED / f"{name}-placed.yaml"
    if not path.exists():
        return float("nan")
    length = float(re.search(r"Route: ([\d.]+) m", path.read_text()).group(1))
    return mean_speed(world, load_policies(path), robot, length)


def main(verify: bool, speed: float | None) -> None:
    paper = load_map(data_path("maps", "paper.yaml"))
    policies = load_policies(data_path("maps", "paper-policies.yaml"))
    baseline, _ = timed(lambda: plan_navigation(paper, policies), repeat=3)
    print(f"baseline: plan of the paper scenario {baseline * 1e3:.1f} ms")
    print(
        f"{'map':<10}{'policies':>9}{'place s':>9}{'x base':>8}{'verified s':>11}{'cpu s':>7}"
        f"  {'end to end':<17}{'m/s before':>11}{'m/s now':>9}"
    )
    for name in MAPS:
        world, _, robot = load_world(str(data_path("maps", f"{name}.yaml")))
        t_place, placed = timed(
            lambda w=world, r=robot: place(w, r, speed=speed, verify=None), repeat=3
        )
        t_verified = c_verified = float("nan")
        bound = "-"
        if verify:
            t_verified, c_verified, checked = cpu_timed(
                lambda w=world, r=robot: place(w, r, speed=speed)
            )
            sequence = checked.report.verification.sequence
            bound = f"{sequence.reached}/{sequence.runs} >= {sequence.lower:.3f}"
        now = mean_speed(world, placed.policies, robot, placed.report.route_length)
        before = pinned_speed(name, world, robot) if speed is None else float("nan")
        print(
            f"{name:<10}{placed.report.count:>9}{t_place:>9.2f}{t_place / baseline:>8.0f}"
            f"{t_verified:>11.1f}{c_verified:>7.1f}  {bound:<17}{before:>11.3f}{now:>9.3f}"
        )
        if t_place > TARGET_PLACE or t_verified > TARGET_VERIFIED:
            print(f"  {name}: over target ({TARGET_PLACE:g} s / {TARGET_VERIFIED:g} s)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--verify", action="store_true", help="also place with verification")
    parser.add_argument("--speed", type=float, default=None, help="place's --speed [m/s]")
    args = parser.parse_args()
    main(args.verify, args.speed)
