"""Pushes along the route (issue 18, item 5): does the policy library survive pushes that defeat
a single chain?

For each map, the single chain ``place`` lays from the map's start to its goal and the policy
library (``place_library``) linked to the same start and goal (both verified as
``check-domains --samples auto`` would, links included; ``--no-verify``: neither), each
planned and run once undisturbed (recorded: its route). Then the same pushes on both:

- ``--points N`` (default 20) places along the route, drawn uniformly (seeded) as fractions
  2-98 % of the undisturbed run's path length, the same fractions for both;
- at each, the moment the undisturbed run gets there, one push of 0.5 s on the body, in each
  of four directions relative to the route's tangent there (left and right across it, forward
  and back along it) and each magnitude of :data:`MAGNITUDES` (40-200 N; the robot weighs
  about 530 N, the IJRR 2014 experiments pushed with 20 N);
- each push in a class (:data:`CLASSES`): *along* the motion; *across* it toward a wall or
  obstacle that the robot's disc meets within :data:`REACH` of the push point; or across it
  toward *open* space (a door, a junction, a room): farther than any excursion of an upright
  robot pushed by these forces.

Per class, each planner's share reaching the goal with exact Clopper-Pearson bounds (each
one-sided at 95 %), its failures by outcome, and the pushes (same fraction of the way,
direction and magnitude, paired by the chain's class) that only one of the two survived; per
magnitude, the shares reached. What the executor did after the push, in the runs that reached
the goal: how many replanned at once (the pushed state lay in another kept domain: D* Lite
found another way without stopping), stopped and went on from where they stood, or stopped
outside every kept domain and went to a rest point. Then up to :data:`RECORDED` survived pushes
of each planner (the strongest across the motion) are run again recorded: how far the push
carried the robot and how far from the push point it came to rest.

Run: ``python benchmarks/bench_library_pushes.py [MAP ...] [--points N] [--seed S]
[--no-verify]`` (default: the office grid, whose library has rooms, doors and a loop off the
chain's corridor, and the paper map, whose library goes round both obstacles).
"""

from __future__ import annotations

import argparse
import logging
import math
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np
from library_queries import load_bundled

from ballbotnav.dynamics.model import external_state, upright_states
from ballbotnav.execution.disturbances import Push
from ballbotnav.execution.events import Recover, Replan
from ballbotnav.execution.executor import Execution
from ballbotnav.execution.modes import Outcome
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.simulation import execute_plan
from ballbotnav.execution.statistics import clopper_pearson
from ballbotnav.placement.library import place_library
from ballbotnav.placement.links import link_query
from ballbotnav.placement.placer import place
from ballbotnav.planning.plan import Plan, plan_navigation

MAGNITUDES = (40.0, 80.0, 120.0, 160.0, 200.0)
"""Push forces swept [N], each held for :data:`DURATION`."""
DURATION = 0.5
"""How long each push lasts [s]."""
DIRECTIONS = (("left", 90.0), ("right", -90.0), ("forward", 0.0), ("back", 180.0))
"""Push directions, degrees anticlockwise from the route's tangent."""
REACH = 1.2
"""A push across the motion is toward a wall when the robot's disc, moved that far [m] from
the push point, would touch an obstacle: farther than the 1.1 m the strongest push carries an
upright robot (the recorded reruns below)."""
CLASSES = ("across, toward a wall", "across, toward open space", "along the motion")
RECORDED = 8
"""Survived pushes of each planner run again recorded, to see where the robot came to rest."""
TANGENT = 0.1
"""Half the stretch of path [m] whose chord is the route's tangent at a push point."""


@dataclass(frozen=True)
class Route:
    """A plan and its undisturbed run: the ball's states ``ext`` (n, 4) at each control step,
    the path length ``arc`` (n,) [m] to each."""

    scenario: Scenario
    plan: Plan
    start: np.ndarray
    ext: np.ndarray
    arc: np.ndarray
    duration: float

    @classmethod
    def run(cls, world, robot, policies) -> Route:
        scenario = Scenario(world, policies, robot)
        plan = plan_navigation(world, policies, robot)
        start = upright_states(world.start_state, robot.ball_radius)
        run = execute_plan(scenario, plan, start, record=True)
        if run.outcome[0] is not Outcome.REACHED:
            raise RuntimeError(f"the undisturbed run ended {run.outcome[0]}")
        ext = external_state(run.log.y[0, : run.steps[0] + 1], robot.ball_radius)
        arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(ext[:, :2], axis=0), axis=1))]
        return cls(scenario, plan, start, ext, arc, float(run.end_time[0]))

    def at(self, fraction: float) -> tuple[int, np.ndarray]:
        """The control step at which the run has gone ``fraction`` of its path, and the
        route's unit tangent there."""
        s = fraction * self.arc[-1]
        k = int(np.searchsorted(self.arc, s))
        ahead, behind = np.searchsorted(self.arc, [s + TANGENT, s - TANGENT])
        chord = self.ext[min(ahead, len(self.arc) - 1), :2] - self.ext[max(behind, 0), :2]
        return k, chord / np.linalg.norm(chord)


@dataclass(frozen=True)
class Pushed:
    """One planner's pushed runs: per push its class, magnitude and control step."""

    route: Route
    pushes: list[list[Push]]
    kind: np.ndarray
    force: np.ndarray
    step: np.ndarray
    execution: Execution


def _free_run(world, radius: float, point: np.ndarray, way: np.ndarray) -> float:
    """How far [m, up to REACH] the robot's disc can move from ``point`` along ``way``."""
    s = np.arange(0.02, REACH + 0.02, 0.02)
    blocked = world.field.distance(point + s[:, None] * way) < radius
    return float(s[np.argmax(blocked)] if blocked.any() else REACH)


def _push(route: Route, fractions: np.ndarray, world, radius: float) -> Pushed:
    rate = route.scenario.robot.control_rate
    pushes, kind, force, step = [], [], [], []
    for fraction in fractions:
        k, tangent = route.at(fraction)
        point = route.ext[k, :2]
        for name, degrees in DIRECTIONS:
            a = math.radians(degrees)
            way = np.array(
                [
                    tangent[0] * math.cos(a) - tangent[1] * math.sin(a),
                    tangent[0] * math.sin(a) + tangent[1] * math.cos(a),
                ]
            )
            if name in ("forward", "back"):
                label = CLASSES[2]
            else:
                label = CLASSES[_free_run(world, radius, point, way) >= REACH]
            for f in MAGNITUDES:
                pushes.append([Push(k / rate, f * way[0], f * way[1], DURATION)])
                kind.append(label)
                force.append(f)
                step.append(k)
    starts = np.repeat(route.start, len(pushes), 0)
    execution = execute_plan(route.scenario, route.plan, starts, pushes=pushes)
    return Pushed(route, pushes, np.array(kind), np.array(force), np.array(step), execution)


def _after(events, t: float) -> str:
    """What the executor did first after the push at ``t``: ``replan`` (another kept domain
    held the pushed state), ``rest`` (stopped, then went to a rest point), ``hold`` (stopped
    and went on from where it stood) or ``none`` (it never left its domain)."""
    later = [e for e in events if e.t >= t]
    if not later:
        return "none"
    if isinstance(later[0], Replan):
        return "replan"
    return "rest" if len(later) > 1 and isinstance(later[1], Recover) else "hold"


def _returns(pushed: Pushed, robot) -> tuple[np.ndarray, np.ndarray]:
    """Rerun, recorded, up to RECORDED reached runs pushed hardest across the motion: per run
    the farthest [m] the push carried the robot from the push point, and the distance [m] from
    the push point to where it first came to rest (the event after its first stop)."""
    ex = pushed.execution
    reached = (ex.outcome == Outcome.REACHED) & (pushed.kind != CLASSES[2])
    chosen = [b for b in np.argsort(-pushed.force, kind="stable") if reached[b]][:RECORDED]
    if not chosen:
        return np.zeros(0), np.zeros(0)
    route = pushed.route
    starts = np.repeat(route.start, len(chosen), 0)
    again = execute_plan(
        route.scenario, route.plan, starts, pushes=[pushed.pushes[b] for b in chosen], record=True
    )
    rate = robot.control_rate
    far, rest = [], []
    for i, b in enumerate(chosen):
        xy = external_state(again.log.y[i, : again.steps[i] + 1], robot.ball_radius)[:, :2]
        k = int(pushed.step[b])
        t = k / rate
        stops = [j for j, e in enumerate(again.events[i]) if e.t >= t and isinstance(e, Recover)]
        if not stops or stops[0] + 1 >= len(again.events[i]):
            continue
        settled = round(again.events[i][stops[0] + 1].t * rate)
        far.append(np.linalg.norm(xy[k:settled] - xy[k], axis=1).max())
        rest.append(np.linalg.norm(xy[settled] - xy[k]))
    return np.array(far), np.array(rest)


def _share(reached: int, runs: int) -> str:
    if not runs:
        return "-"
    low, high = clopper_pearson(reached, runs, 0.95)
    return f"{reached}/{runs} ({reached / runs:.0%}, [{low:.3f}, {high:.3f}])"


def _failures(outcome: np.ndarray) -> str:
    counts = Counter(o.label for o in outcome if o is not Outcome.REACHED)
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) or "none"


def bench(name: str, args: argparse.Namespace) -> None:
    world, robot = load_bundled(name)
    unchecked = {"verify": None, "target": None} if args.no_verify else {}
    began = time.perf_counter()
    chain = place(world, robot, **unchecked)
    library = place_library(world, robot, **({"verify": None} if args.no_verify else {})).policies
    links = link_query(world, library, robot, **unchecked)
    placed = time.perf_counter() - began
    routes = {
        "chain": Route.run(world, robot, chain.policies),
        "library": Route.run(world, robot, library + links.policies),
    }
    fractions = np.sort(np.random.default_rng(args.seed).uniform(0.02, 0.98, args.points))
    radius = world.disc_radius(robot)
    began = time.perf_counter()
    runs = {k: _push(r, fractions, world, radius) for k, r in routes.items()}
    ran = time.perf_counter() - began
    c, lib = runs["chain"], runs["library"]
    print(
        f"{world.name}: chain of {len(chain.policies)} policies (path {c.route.arc[-1]:.1f} m, "
        f"{c.route.duration:.1f} s undisturbed), library of {len(library)} + "
        f"{len(links.policies)} links (path {lib.route.arc[-1]:.1f} m, "
        f"{lib.route.duration:.1f} s); placed in {placed:.0f} s "
        f"({'not verified' if args.no_verify else 'verified'}); {len(c.pushes)} pushes each "
        f"({args.points} places x {len(DIRECTIONS)} directions x {len(MAGNITUDES)} "
        f"magnitudes, seed {args.seed}), run in {ran:.0f} s"
    )
    done = {k: r.execution.outcome == Outcome.REACHED for k, r in runs.items()}
    for label in CLASSES:
        parts = []
        for key, r in runs.items():
            mask = r.kind == label
            parts.append(
                f"{key} {_share(int(done[key][mask].sum()), int(mask.sum()))} "
                f"failed: {_failures(r.execution.outcome[mask])}"
            )
        mine = c.kind == label  # pairs by the chain's class
        only_lib = int((done["library"] & ~done["chain"] & mine).sum())
        only_chain = int((done["chain"] & ~done["library"] & mine).sum())
        print(
            f"  {label}: {'; '.join(parts)}; only the library reached {only_lib}, "
            f"only the chain {only_chain}"
        )
    for f in MAGNITUDES:
        shares = [
            f"{k} {int(done[k][r.force == f].sum())}/{int((r.force == f).sum())}"
            for k, r in runs.items()
        ]
        print(f"  {f:g} N: {', '.join(shares)}")
    for key, r in runs.items():
        ex = r.execution
        after = Counter(_after(ex.events[b], r.pushes[b][0].t) for b in np.flatnonzero(done[key]))
        far, rest = _returns(r, robot)
        back = (
            f"{len(rest)} rerun recorded: carried up to {np.median(far):.2f} m (median; "
            f"max {far.max():.2f}), came to rest {np.median(rest):.2f} m (max "
            f"{rest.max():.2f}) from the push point"
            if len(rest)
            else "none rerun"
        )
        print(
            f"  {key}, the {int(done[key].sum())} that reached: replanned at once "
            f"{after['replan']}, stopped and went on {after['hold']}, went to a rest point "
            f"{after['rest']}, never strayed {after['none']}; {back}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", nargs="*", default=["office", "paper"])
    parser.add_argument("--points", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-verify", action="store_true")
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    began = time.perf_counter()
    for name in args.maps:
        bench(name, args)
    print(f"wall time {time.perf_counter() - began:.0f} s")


if __name__ == "__main__":
    main()
