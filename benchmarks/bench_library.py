"""The policy library (issue 18), per map: its size and coverage, the time to place and
verify it, query times and random queries reaching their goals.

For each map:

- ``place_library`` with ``check-domains --samples auto``'s verification, in this process
  on one core, no cache (``--no-verify``: placement only); its policies, stations, the ways
  placed and the stations that reach each other; the share of the free space (disc centres
  on a 5 cm lattice) whose at-rest state lies in some kept D;
- in-process queries (:class:`~ballbotnav.planning.library.PolicyLibrary`, built once) between
  random pairs of stations, each tree built on first use: the median and worst time, against
  the baseline of one ``plan_navigation`` A* on the same library in the same process;
- random start/goal pairs at least 0.8 m from every obstacle and wall, and joined by a way
  through passages the narrowest domain fits (pairs in parts of the free space no such
  passage joins are drawn again, and counted): each query linked (links placed without
  verification, to keep the benchmark short), planned and executed once; the share reaching
  the goal with its exact Clopper-Pearson bounds (each one-sided at 95 %).

Pushes along the route, the library against a single chain, are ``bench_library_pushes.py``.

Run: ``python benchmarks/bench_library.py [MAP ...] [--pairs N] [--no-verify]`` (default: the
bundled paper, doorway, corridor, uturn and office maps).
"""

from __future__ import annotations

import argparse
import dataclasses
import logging

import numpy as np
from library_queries import (
    MAPS,
    load_bundled,
    random_pairs,
    station_queries,
    station_rests,
    timed,
)

from ballbotnav.dynamics.model import upright_states
from ballbotnav.errors import BallbotnavError
from ballbotnav.execution.modes import Outcome
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.simulation import execute_plan
from ballbotnav.execution.statistics import clopper_pearson
from ballbotnav.placement.library import place_library
from ballbotnav.placement.links import link_query
from ballbotnav.planning.coverage import free_space_coverage
from ballbotnav.planning.library import PolicyLibrary
from ballbotnav.planning.plan import plan_navigation


def _run(scenario: Scenario) -> Outcome:
    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    if not plan.success:
        return Outcome.NO_PLAN
    start = upright_states(scenario.map.start_state, scenario.robot.ball_radius)
    return execute_plan(scenario, plan, start).outcome[0]


def _pairs(world, robot, policies, count: int, seed: int) -> tuple[int, int, int, dict]:
    """``count`` random queries (:func:`~library_queries.random_pairs`: start and goal at
    least 0.8 m clear, joined by a way through passages the narrowest domain fits), linked,
    planned and run once each. The reached, the run, the pairs drawn again and the failures
    by kind."""
    pairs, apart = random_pairs(world, robot, count, seed)
    reached, failures = 0, {}
    for start, goal in pairs:
        query = dataclasses.replace(world, start_position=start, goal_position=goal)
        try:
            links = link_query(query, policies, robot, verify=None)
        except BallbotnavError as exc:
            failures[type(exc).__name__] = failures.get(type(exc).__name__, 0) + 1
            continue
        outcome = _run(Scenario(query, policies + links.policies, robot))
        reached += outcome is Outcome.REACHED
        if outcome is not Outcome.REACHED:
            failures[outcome.label] = failures.get(outcome.label, 0) + 1
    return reached, len(pairs), apart, failures


def bench(name: str, args: argparse.Namespace) -> None:
    world, robot = load_bundled(name)
    kwargs = {"verify": None} if args.no_verify else {}
    library, placed = timed(place_library, world, robot, **kwargs)
    r = library.report
    specs = library.policies
    cover = free_space_coverage(
        world.field,
        PolicyLibrary(world, specs, robot).kept,
        world.disc_radius(robot),
        spacing=0.05,
    )
    verified = (
        "not verified"
        if r.verification is None
        else (
            f"{sum(c.verdict == 'verified' for c in r.verification.mc.values())} of "
            f"{len(r.verification.mc)} verified in {r.rounds} round(s)"
        )
    )
    print(
        f"{world.name}: {r.count} policies on {r.placed} of {r.ways} ways between "
        f"{r.stations} stations ({r.connected} reach each other), {verified}; placed in "
        f"{placed:.1f} s; {cover.describe()}"
    )
    lib, built = timed(PolicyLibrary, world, specs, robot)
    rests = station_rests(library)
    answers = station_queries(lib, rests, args.queries, args.seed)
    times = [took if ok else np.nan for took, ok in answers]
    found = sum(ok for _, ok in answers)
    a, b = rests[0], rests[-1]
    query = dataclasses.replace(world, start_position=a, goal_position=b)
    _, astar = timed(plan_navigation, query, specs, robot)
    print(
        f"  queries: library built in {built * 1e3:.0f} ms; {found} of {args.queries} random "
        f"station pairs planned, median {np.nanmedian(times) * 1e3:.2f} ms, worst "
        f"{np.nanmax(times) * 1e3:.2f} ms (first use of a goal builds its tree); baseline: "
        f"one plan_navigation A* {astar * 1e3:.1f} ms ({np.nanmedian(times) / astar:.3f}x)"
    )
    if args.pairs:
        reached, count, apart, failures = _pairs(world, robot, specs, args.pairs, args.seed)
        low, high = clopper_pearson(reached, count, 0.95)
        print(
            f"  random pairs >= 0.8 m clear and joined by passages a domain fits: {reached} of "
            f"{count} reached the goal, P(reach) in [{low:.3f}, {high:.3f}] at 95 %; failures "
            f"{failures or 'none'}; {apart} pairs drawn again (no passage the narrowest "
            "domain fits joins them)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", nargs="*", default=list(MAPS))
    parser.add_argument("--pairs", type=int, default=20)
    parser.add_argument("--queries", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-verify", action="store_true")
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    for name in args.maps:
        bench(name, args)


if __name__ == "__main__":
    main()
