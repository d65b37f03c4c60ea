"""Time of ``place`` on the bundled maps, without and with verification, against ``plan``.

For each bundled map-only scenario (paper, doorway, corridor, uturn) times
``place(verify=0)`` (best of three), ``place(verify=N)`` (once: N Monte Carlo samples per
placed policy, default 100) and ``plan_navigation`` of the placed policies (best of three),
and prints each (the verified run also in CPU seconds of this process, since the machine
is shared) as a ratio to the baseline measured first in the same process: one ``plan``
of the bundled paper scenario (``maps/paper.yaml`` with ``maps/paper-policies.yaml``).
Targets (issue 9), on this machine: place without verification under 10 s per map, with
``--verify 100`` under 60 s.

Run: ``python benchmarks/bench_place.py [N]`` (``N = 0`` skips the verified runs).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

from ballbotnav.io.files import data_path
from ballbotnav.io.maps import load_map
from ballbotnav.io.policies import load_policies
from ballbotnav.placement.placer import place
from ballbotnav.planning.plan import plan_navigation

MAPS = ("paper", "doorway", "corridor", "uturn")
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
    """Wall and CPU time of one call [s] (this process's CPU: on a shared machine the wall
    time also counts what others run) and its result."""
    w0, c0 = time.perf_counter(), time.process_time()
    result = fn()
    return time.perf_counter() - w0, time.process_time() - c0, result


def main(samples: int) -> None:
    paper = load_map(data_path("maps", "paper.yaml"))
    policies = load_policies(data_path("maps", "paper-policies.yaml"))
    baseline, _ = timed(lambda: plan_navigation(paper, policies), repeat=3)
    print(f"baseline: plan of the paper scenario {baseline * 1e3:.1f} ms")
    print(
        f"{'map':<10}{'policies':>9}{'place s':>10}{'x base':>9}{'verified s':>12}"
        f"{'worst':>9}{'plan ms':>10}"
    )
    for name in MAPS:
        world = load_map(data_path("maps", f"{name}.yaml"))
        t_place, placed = timed(lambda w=world: place(w, verify=0), repeat=3)
        t_plan, _ = timed(lambda w=world, p=placed: plan_navigation(w, p.policies), repeat=3)
        t_verified, c_verified, worst = float("nan"), float("nan"), "-"
        if samples:
            t_verified, c_verified, verified = cpu_timed(lambda w=world: place(w, verify=samples))
            v = verified.report.worst
            worst = f"{v.converged}/{v.samples}"
        print(
            f"{name:<10}{placed.report.count:>9}{t_place:>10.2f}{t_place / baseline:>9.0f}"
            f"{t_verified:>12.1f}{c_verified:>8.1f}{worst:>9}{t_plan * 1e3:>10.1f}"
        )
        if t_place > TARGET_PLACE or (samples == 100 and t_verified > TARGET_VERIFIED):
            print(f"  {name}: over target ({TARGET_PLACE:g} s / {TARGET_VERIFIED:g} s)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100)
