"""Peer comparison (issue 9): OMPL's control-based planners against ballbotnav's place + plan on
the same maps, the motions of both executed on the 3D ballbot.

OMPL plans for the ballbot as a 4D double integrator (:mod:`peer_ompl`: ``|a|`` bounded by
the lean limit, ``|v|`` by ``--speed``, the robot's disc clear of static obstacles and inside
the bounds). Its piecewise-constant-acceleration path is resampled to a smooth reference --
knots every ``--knot`` seconds with the exact position and velocity, the acceleration averaged
over the knot interval, degree-7 Bezier segments between knots, and the library's Bezier stop
from the last knot to the goal at rest -- and tracked by the PD tracking and PID balancing
controllers (Eqs. 14-15) with the optimal shape trajectories (Eq. 11), with no replanning.
Ours is the hybrid executor with replanning on the plan of the map's policies: ``place(...)``
from the bare map, and the bundled hand placement where there is one.

Per map and method, ``--runs`` seeded runs measure the time to a first solution (median), the
success of the executed motion (goal reached within its tolerance below 2 cm/s, no collision
with a static obstacle or the bounds, no fall) and the success under one push per run
(10-40 N for 0.5 s, random direction, at a random 10-90 % of the unpushed motion's
duration; run i gets the same push draw for every method). A run whose planner found no
solution within ``--time-limit`` fails both. Ours is the same-run baseline of the times
(the ``x ours`` column).

With ``--library``, library queries instead (issue 18): per map (the five of
:data:`library_queries.MAPS`) a policy library placed once over the whole map
(``place_library``, not verified) and, over ``--pairs`` seeded random start and goal pairs
(:func:`library_queries.random_pairs`: at least 0.8 m clear, joined by a passage the narrowest
domain fits), the time per query of: ours in process between random pairs of the library's
stations (``--queries`` of them, :func:`library_queries.station_queries`); ours for the random
pair, its start and stop links placed (``link_query``, not verified) and planned
(``plan_navigation``); OMPL's control planners above to a first solution; OMPL's geometric
planners (:data:`peer_ompl.GEOMETRIC`, the disc's centre in the plane) to a first solution;
and PRM asked every pair of a map on one roadmap grown for ``--roadmap`` seconds
(:class:`peer_ompl.Roadmap`). Nothing is executed. The ``x`` columns are the ratios of the
medians to ours in the same run.

Run: ``python benchmarks/bench_peers.py [--runs 10] [--time-limit 30] [--maps ...]``, or
``python benchmarks/bench_peers.py --library [--pairs 20] [--time-limit 30] [--maps ...]``.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import statistics
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import shapely
from library_queries import MAPS as LIBRARY_MAPS
from library_queries import load_bundled, random_pairs, station_queries, station_rests, timed
from peer_ompl import (
    CELL,
    GEOMETRIC,
    PLANNERS,
    DoubleIntegrator,
    PeerPath,
    Roadmap,
    least_gap,
    solve,
    solve_geometric,
)
from scipy.stats import beta

from ballbotnav.control.bezier import (
    BezierTrajectory,
    control_points,
    plan_trajectories,
    sampled_derivatives,
)
from ballbotnav.control.controllers import ClosedLoopState, Reference, run_closed_loop
from ballbotnav.control.policy import goal_boundary
from ballbotnav.control.shape_planner import ShapePlanner
from ballbotnav.dynamics.model import Ballbot, external_state, upright_states
from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import BallbotnavError
from ballbotnav.execution.convergence import CheckSettings
from ballbotnav.execution.disturbances import Push, push_forces, random_pushes
from ballbotnav.execution.executor import ExecutionOptions
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.simulation import execute_plan
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map
from ballbotnav.io.files import data_path
from ballbotnav.io.maps import load_map
from ballbotnav.io.policies import load_policies
from ballbotnav.placement.library import place_library
from ballbotnav.placement.links import link_query
from ballbotnav.placement.placer import place
from ballbotnav.planning.library import PolicyLibrary
from ballbotnav.planning.plan import Plan, plan_navigation

MAPS = ("paper", "doorway", "corridor", "uturn")
"""The bundled maps compared (those that exist)."""
PUSH_FORCE = (10.0, 40.0)
PUSH_WINDOW = (0.1, 0.9)
"""When the push starts, as a fraction of the unpushed motion's duration."""
SETTLE = 30.0
"""Time [s] a tracked OMPL motion has after its reference ends to come to rest at the goal."""
_CHUNK = 25
"""Control steps per closed-loop call between checks (50 ms at 500 Hz)."""
_FIT_SAMPLES = 81
HAND, PLACED = "ballbotnav hand-placed + plan", "ballbotnav place + plan"
"""Ours with the map's bundled policy file, and with the placement from the bare map."""


@dataclass(frozen=True)
class Outcome:
    """How an executed motion ended (``reached``, ``collision``, ``fell``, ``lost``,
    ``timeout`` or ``no-plan``), when [s], and the least gap [m] between the robot's disc
    and a static obstacle or the bounds on the way."""

    outcome: str
    time: float
    clearance: float = float("nan")


@dataclass(frozen=True)
class Row:
    """One line of the table: a method on a map over its runs."""

    map: str
    method: str
    times: list[float]
    solved: int
    unpushed: list[Outcome]
    pushed: list[Outcome]
    note: str = ""


# --- OMPL's path as a reference for our controllers ---------------------------------------


@dataclass(frozen=True)
class Schedule:
    """A reference made of segments: segment i (row i of ``reference``) is tracked from
    control step ``starts[i]`` on; the last one ends at rest at the goal by step ``end``."""

    reference: Reference
    starts: np.ndarray
    end: int


def _shape_gains(bot: Ballbot, traj: BezierTrajectory) -> np.ndarray:
    """The optimal shape gain ``K_qx`` (Eq. 11) of each trajectory, as a policy fits it."""
    shape = ShapePlanner(bot)
    s = np.linspace(0.0, 1.0, _FIT_SAMPLES)
    d = sampled_derivatives(traj.points, traj.duration, s, order=4) / bot.params.ball_radius
    return shape.optimal_gain(d[..., 2, :], d[..., 3, :], d[..., 4, :], shape.k_hat())


def smooth_reference(path: PeerPath, world: Map, bot: Ballbot, knot: float) -> Schedule:
    """OMPL's path resampled to a smooth reference (see the module notes)."""
    rp = bot.params
    dt = rp.control_dt
    n = int(path.duration // knot)
    t = np.arange(n + 1) * knot
    p, v = path.at(t)
    v_after, v_before = path.at(t + knot / 2)[1], path.at(t - knot / 2)[1]
    a = (v_after - v_before) / knot
    a[0] = 0.0  # the robot starts upright
    j = np.zeros_like(a)
    j[1:-1] = (a[2:] - a[:-2]) / (2 * knot)
    knots = np.stack([p, v, a, j], axis=1)  # (n+1, 4, 2)
    points = control_points(knots[:-1], knots[1:], np.full(n, knot))
    k_hat = ShapePlanner(bot).k_hat()
    stop, _ = plan_trajectories(
        knots[-1:],
        goal_boundary(world.goal_position, np.zeros(2)),
        lean_of_acceleration=k_hat / rp.ball_radius,
        lean_limit=rp.lean_limit,
    )
    traj = BezierTrajectory(
        np.concatenate([points, stop.points]),
        np.concatenate([np.full(n, knot), stop.duration]),
    )
    starts = np.round(t / dt).astype(int)
    end = int(starts[-1] + np.ceil(stop.duration[0] / dt))
    reference = Reference.from_trajectory(traj, starts * dt, _shape_gains(bot, traj))
    return Schedule(reference, starts, end)


# --- judging an executed motion -------------------------------------------------------------


def clearance(
    xy: np.ndarray, world: Map, obstacles: shapely.Geometry | None, radius: float
) -> float:
    """The least gap [m] between the robot's disc at positions (n, 2) and a static obstacle
    (as the executor measures it) or the bounds; negative when they overlap."""
    xmin, ymin, xmax, ymax = world.bounds
    x, y = xy[:, 0], xy[:, 1]
    gap = np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])
    if obstacles is not None:
        gap = np.minimum(gap, shapely.distance(obstacles, shapely.points(xy)))
    return float(gap.min() - radius)


def track(
    bot: Ballbot,
    schedule: Schedule,
    world: Map,
    radius: float,
    pushes: Sequence[Push] = (),
    options: ExecutionOptions | None = None,
) -> Outcome:
    """Track a schedule from the map's start, upright, with no replanning: the outcome."""
    options = options or ExecutionOptions()
    rp = bot.params
    r, dt = rp.ball_radius, rp.control_dt
    y0 = upright_states(world.start_state, r)
    state = ClosedLoopState.at_rest(y0[:, :4], y0[:, 4:])
    static = world.static_obstacles
    obstacles = shapely.union_all([o.shape for o in static]) if static else None
    cuts = {int(s) for s in schedule.starts}
    for p in pushes:
        cuts |= {int(np.ceil(p.t / dt)), int(np.ceil((p.t + p.duration) / dt))}
    cut = np.array(sorted(cuts))
    limit = schedule.end + round(SETTLE / dt)
    k, least = 0, np.inf
    while k < limit:
        seg = int(np.searchsorted(schedule.starts, k, side="right") - 1)
        later = cut[cut > k]
        n = min(_CHUNK, limit - k, int(later[0]) - k if len(later) else _CHUNK)
        force = bot.push_force(state.y[:, :4], push_forces([list(pushes)], state.t))
        log = run_closed_loop(
            bot, state, schedule.reference.take([seg]), n, force=force, record=True
        )
        k += n
        y = np.concatenate([log.y[0], state.y])
        if (np.hypot(y[:, 2], y[:, 3]) > options.fall_lean).any() or not np.isfinite(y).all():
            return Outcome("fell", k * dt, least)
        least = min(least, clearance(external_state(y, r)[:, :2], world, obstacles, radius))
        if least < 0.0:
            return Outcome("collision", k * dt, least)
        ext = external_state(state.y[0], r)
        near = np.linalg.norm(ext[:2] - world.goal_position) <= world.goal_tolerance
        if k >= schedule.end and near and np.linalg.norm(ext[2:]) < options.reach_speed:
            return Outcome("reached", k * dt, least)
    return Outcome("timeout", k * dt, least)


# --- the runs -------------------------------------------------------------------------------


def push_draws(runs: int, seed: int) -> list[Push]:
    """Run i's push, its start time a fraction of the motion (scaled by :func:`scaled`)."""
    return [
        random_pushes(1, PUSH_FORCE, PUSH_WINDOW, np.random.default_rng([seed, i]))[0]
        for i in range(runs)
    ]


def scaled(push: Push, duration: float) -> Push:
    """The push at its fraction of a motion lasting ``duration`` [s]."""
    return Push(push.t * duration, push.fx, push.fy, push.duration)


def robot_radius(world: Map, robot: RobotParams) -> float:
    """The disc radius [m] that ``plan`` filters with: the map's, else the body's."""
    return world.robot_radius if world.robot_radius is not None else robot.body_radius


def run_ompl(
    world: Map,
    robot: RobotParams,
    planner: str,
    margin: float,
    args: argparse.Namespace,
    draws: Sequence[Push],
) -> Row:
    """``args.runs`` seeded OMPL searches for the robot's disc grown by ``margin`` [m], each
    tracked unpushed and pushed (and judged with the true disc)."""
    bot = Ballbot(robot)
    radius = robot_radius(world, robot)
    model = DoubleIntegrator.of_robot(robot, args.speed)
    times, unpushed, pushed, solved = [], [], [], 0
    for i in range(args.runs):
        # Run i's OMPL seed is seed + i + 1: OMPL ignores a seed of 0.
        seed = args.seed + i + 1
        path = solve(world, radius + margin, model, planner, seed, args.time_limit, cell=args.cell)
        times.append(path.time)
        if not path.solved:
            unpushed.append(Outcome("no-plan", 0.0))
            pushed.append(Outcome("no-plan", 0.0))
            continue
        solved += 1
        schedule = smooth_reference(path, world, bot, args.knot)
        unpushed.append(track(bot, schedule, world, radius))
        motion = schedule.end * robot.control_dt
        pushed.append(track(bot, schedule, world, radius, [scaled(draws[i], motion)]))
    method = f"OMPL control.{planner}" + (f", disc +{margin * 100:g} cm" if margin else "")
    return Row(world.name, method, times, solved, unpushed, pushed)


Policies = tuple[PolicySpec, ...]


@dataclass(frozen=True)
class PolicySource:
    """Where ours gets its policies: ``first(seed)`` those timed to a first solution,
    ``deployed()`` those executed (for ``place``, verified)."""

    method: str
    first: Callable[[int], Policies]
    deployed: Callable[[], Policies]


def run_ours(
    world: Map,
    robot: RobotParams,
    source: PolicySource,
    args: argparse.Namespace,
    draws: Sequence[Push],
) -> Row:
    """Ours: the time to a first solution (``source.first(seed)`` and the plan) of each
    seeded run; the plan of the deployed policies executed with replanning, unpushed and
    under each run's push (one batch)."""
    times, runs, solved, method = [], args.runs, 0, source.method
    for i in range(runs):
        began = time.perf_counter()
        # A placement that cannot link the start to the goal raises; the run is unsolved.
        with contextlib.suppress(BallbotnavError):
            solved += plan_navigation(world, source.first(args.seed + i), robot).success
        times.append(time.perf_counter() - began)
    began = time.perf_counter()
    try:
        policies = source.deployed()
    except BallbotnavError as exc:
        none = [Outcome("no-plan", 0.0)] * runs
        return Row(world.name, method, times, solved, none, none, str(exc))
    deployed = time.perf_counter() - began
    plan = plan_navigation(world, policies, robot)
    if not plan.success:
        none = [Outcome("no-plan", 0.0)] * runs
        return Row(world.name, method, times, solved, none, none, plan.message or "")
    scenario = Scenario(map=world, policies=policies, robot=robot)
    y0 = upright_states(world.start_state, robot.ball_radius)
    base = _judged(scenario, plan, y0, None)[0]
    duration = base.time if base.outcome == "reached" else 60.0
    pushes = [[scaled(d, duration)] for d in draws]
    pushed = _judged(scenario, plan, np.repeat(y0, runs, 0), pushes)
    note = f"deployed policies in {deployed:.1f} s" if deployed > 0.05 else ""
    return Row(world.name, method, times, solved, [base], pushed, note)


def _judged(
    scenario: Scenario,
    plan: Plan,
    starts: np.ndarray,
    pushes: Sequence[Sequence[Push]] | None,
) -> list[Outcome]:
    """The executor's outcomes from ``starts`` (B, 8), with the same clearance judging as
    :func:`track`."""
    ex = execute_plan(scenario, plan, starts, pushes=pushes, record=True)
    world, r = scenario.map, scenario.robot.ball_radius
    static = world.static_obstacles
    obstacles = shapely.union_all([o.shape for o in static]) if static else None
    out = []
    for b in range(len(starts)):
        y = np.concatenate([ex.log.y[b, : int(ex.steps[b])], ex.final_state[b : b + 1]])
        least = clearance(external_state(y, r)[:, :2], world, obstacles, plan.robot_radius)
        # The executor does not check the bounds (its domains keep inside them): judged here.
        outcome = "collision" if least < 0.0 else str(ex.outcome[b])
        out.append(Outcome(outcome, float(ex.end_time[b]), least))
    return out


# --- maps and policy sources ----------------------------------------------------------------


def ours_sources(world: Map, robot: RobotParams, args: argparse.Namespace) -> list[PolicySource]:
    """The policy sources compared on a map: its bundled hand placement, if any, and
    ``place(...)`` (timed without verification, deployed verified with ``args.verify``
    samples per policy, ``auto`` for ``check-domains --samples auto``'s rule, from seed
    ``args.seed``)."""
    sources = []
    samples = None if args.verify == "auto" else int(args.verify)
    checks = CheckSettings(samples=samples, seed=args.seed)
    hand = Path(data_path("maps", f"{world.name}-policies.yaml"))
    if hand.exists():
        fixed = load_policies(hand)
        sources.append(PolicySource(HAND, lambda _: fixed, lambda: fixed))
    sources.append(
        PolicySource(
            PLACED,
            lambda _: place(world, robot, verify=None).policies,
            lambda: place(world, robot, verify=checks).policies,
        )
    )
    return sources


def load_maps(names: Sequence[str]) -> list[Map]:
    """The bundled maps of these names (a missing one is skipped, with a note)."""
    maps = []
    for name in names:
        path = Path(data_path("maps", f"{name}.yaml"))
        if path.exists():
            maps.append(load_map(path))
        else:
            print(f"note: no bundled map {name!r}, skipped")
    return maps


# --- the table ------------------------------------------------------------------------------


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """The exact two-sided ``level`` confidence interval of a rate of ``k`` in ``n``."""
    tail = (1.0 - level) / 2
    lo = beta.ppf(tail, k, n - k + 1) if k > 0 else 0.0
    hi = beta.ppf(1.0 - tail, k + 1, n - k) if k < n else 1.0
    return float(lo), float(hi)


def _share(outcomes: list[Outcome]) -> str:
    """``k/n [lo-hi %]`` reached, with the 95 % interval and the failures by kind."""
    n = len(outcomes)
    ok = sum(o.outcome == "reached" for o in outcomes)
    lo, hi = clopper_pearson(ok, n)
    fails = Counter(o.outcome for o in outcomes if o.outcome != "reached")
    why = ", ".join(f"{c} {kind}" for kind, c in sorted(fails.items()))
    return f"{ok}/{n} [{lo:.0%}-{hi:.0%}]" + (f" ({why})" if why else "")


def table(rows: list[Row]) -> str:
    """The markdown table of the rows."""
    head = (
        "| map | method | solved | first solution, median (range) [s] | x ours "
        "| executed: reached | motion [s] | least gap [m] | pushed: reached |\n"
        "|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    # The baseline of a map's times: ours from the bare map (place + plan), else the plan of
    # the hand placement.
    baseline: dict[str, float] = {}
    for row in sorted(rows, key=lambda r: r.method != PLACED):
        if row.method in (PLACED, HAND):
            baseline.setdefault(row.map, statistics.median(row.times))
    for row in rows:
        med = statistics.median(row.times)
        ratio = f"{med / baseline[row.map]:.2g}" if row.map in baseline else "-"
        reached = [o.time for o in row.unpushed if o.outcome == "reached"]
        motion = f"{statistics.median(reached):.1f}" if reached else "-"
        gaps = [o.clearance for o in row.unpushed if np.isfinite(o.clearance)]
        gap = f"{min(gaps):.3f}" if gaps else "-"
        lines.append(
            f"| {row.map} | {row.method} | {row.solved}/{len(row.times)} "
            f"| {med:.3g} ({min(row.times):.3g}-{max(row.times):.3g}) | {ratio} "
            f"| {_share(row.unpushed)} | {motion} | {gap} "
            f"| {_share(row.pushed)} |"
        )
    return "\n".join(lines)


# --- library queries (--library) -----------------------------------------------------------

LIBRARY, LINKED = "ballbotnav library query (stations)", "ballbotnav linked query"
"""Ours between the library's stations in process, and for a random pair, linked and planned."""


@dataclass(frozen=True)
class QueryRow:
    """One line of the library-query table: a method on a map over its queries, the time [s]
    of each and whether it found a path (and, for OMPL's, each found path's least gap [m])."""

    map: str
    method: str
    times: list[float]
    solved: list[bool]
    gaps: list[float]
    note: str = ""


def _linked(query: Map, policies: Policies, robot: RobotParams) -> tuple[bool, int]:
    """Link the query to the library (not verified) and plan: a plan, and the link policies."""
    try:
        links = link_query(query, policies, robot, verify=None)
    except BallbotnavError:
        return False, 0
    plan = plan_navigation(query, policies + links.policies, robot)
    return plan.success, len(links.policies)


def _path_row(world: Map, method: str, paths: list, gaps: list[float], note: str = "") -> QueryRow:
    return QueryRow(
        world.name, method, [p.time for p in paths], [p.solved for p in paths], gaps, note
    )


def library_rows(name: str, args: argparse.Namespace) -> list[QueryRow]:
    """The rows of one map: the library placed once, then each method over the same queries
    (printed as they come)."""
    world, robot = load_bundled(name)
    radius = world.disc_radius(robot)
    rows: list[QueryRow] = []

    def add(row: QueryRow) -> None:
        rows.append(row)
        print(query_table(rows).splitlines()[-1], flush=True)

    library, placed = timed(place_library, world, robot, verify=None)
    specs = library.policies
    lib, built = timed(PolicyLibrary, world, specs, robot)
    rests = station_rests(library)
    # The process's first query pays for imports and compiled kernels: one, untimed, on a
    # library of its own (``lib`` builds its trees afresh).
    with contextlib.suppress(BallbotnavError):
        PolicyLibrary(world, specs, robot).query(np.r_[rests[0], 0.0, 0.0], rests[-1])
    answers = station_queries(lib, rests, args.queries, args.seed)
    note = (
        f"{len(specs)} policies on {library.report.stations} stations placed once in "
        f"{placed:.1f} s (not verified); PolicyLibrary built in {built * 1e3:.0f} ms"
    )
    add(QueryRow(world.name, LIBRARY, [t for t, _ in answers], [ok for _, ok in answers], [], note))
    pairs, apart = random_pairs(world, robot, args.pairs, args.seed)
    queries = [replace(world, start_position=a, goal_position=b) for a, b in pairs]
    times, solved, linked = [], [], []
    for query in queries:
        (ok, links), took = timed(_linked, query, specs, robot)
        times.append(took)
        solved.append(ok)
        linked.append(links)
    note = (
        f"{args.pairs} random pairs ({apart} drawn again: no passage joins them); links of "
        f"{min(linked)}-{max(linked)} policies, placed unverified"
    )
    add(QueryRow(world.name, LINKED, times, solved, [], note))
    model = DoubleIntegrator.of_robot(robot, args.speed)
    for planner in filter(None, args.planners.split(",")):
        paths, gaps = [], []
        for i, query in enumerate(queries):
            path = solve(
                query, radius, model, planner, args.seed + i + 1, args.time_limit, cell=args.cell
            )
            paths.append(path)
            if path.solved:
                t = np.append(np.arange(0.0, path.duration, 0.01), path.duration)
                gaps.append(least_gap(query, path.at(t)[0], radius))
        add(_path_row(world, f"OMPL control.{planner}", paths, gaps))
    for planner in filter(None, args.geometric.split(",")):
        paths = [
            solve_geometric(query, radius, planner, args.seed + i + 1, args.time_limit)
            for i, query in enumerate(queries)
        ]
        gaps = [least_gap(world, p.points, radius) for p in paths if p.solved]
        add(_path_row(world, f"OMPL geometric.{planner}", paths, gaps))
    if args.roadmap > 0:
        roadmap = Roadmap(world, radius, args.seed + 1, args.roadmap)
        paths = [roadmap.query(a, b, args.time_limit) for a, b in pairs]
        gaps = [least_gap(world, p.points, radius) for p in paths if p.solved]
        note = (
            f"roadmap grown once in {roadmap.built:.1f} s ({roadmap.milestones} milestones), "
            f"{roadmap.prm.milestoneCount()} after the queries"
        )
        add(_path_row(world, "OMPL geometric.PRM, multi-query", paths, gaps, note))
    return rows


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.3g}"


def query_table(rows: list[QueryRow]) -> str:
    """The markdown table of the library-query rows."""
    head = (
        "| map | method | solved | time per query, median (range) [ms] | x library query "
        "| x linked query | path's least gap, min (median) [m] |\n"
        "|---|---|---|---|---|---|---|"
    )
    lines = [head]
    base = {(r.map, r.method): statistics.median(r.times) for r in rows}
    for row in rows:
        med = statistics.median(row.times)
        ratios = [
            f"{med / base[row.map, of]:.3g}" if (row.map, of) in base else "-"
            for of in (LIBRARY, LINKED)
        ]
        k, n = sum(row.solved), len(row.solved)
        lo, hi = clopper_pearson(k, n)
        gap = f"{min(row.gaps):.3f} ({statistics.median(row.gaps):.3f})" if row.gaps else "-"
        lines.append(
            f"| {row.map} | {row.method} | {k}/{n} [{lo:.0%}-{hi:.0%}] "
            f"| {_ms(med)} ({_ms(min(row.times))}-{_ms(max(row.times))}) "
            f"| {ratios[0]} | {ratios[1]} | {gap} |"
        )
    return "\n".join(lines)


def run_library(args: argparse.Namespace) -> None:
    """The library-query comparison (``--library``)."""
    print(
        f"library queries: {args.pairs} random pairs and {args.queries} station queries per "
        f"map from seed {args.seed}, OMPL time limit {args.time_limit:g} s, PRM roadmap "
        f"grown {args.roadmap:g} s"
    )
    rows: list[QueryRow] = []
    began = time.perf_counter()
    for name in args.maps.split(","):
        rows.extend(library_rows(name, args))
    print()
    print(query_table(rows))
    for row in rows:
        if row.note:
            print(f"{row.map}, {row.method}: {row.note}")
    print(f"\nwall {time.perf_counter() - began:.0f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--time-limit", type=float, default=30.0, help="per OMPL search [s]")
    parser.add_argument("--speed", type=float, default=0.5, help="OMPL's speed bound [m/s]")
    parser.add_argument("--cell", type=float, default=CELL, help="KPIECE1/EST grid [m]")
    parser.add_argument("--knot", type=float, default=0.5, help="reference knot spacing [s]")
    parser.add_argument(
        "--verify",
        default="auto",
        help="samples per policy verifying the executed placement (auto: check-domains' rule)",
    )
    parser.add_argument("--planners", default=",".join(PLANNERS))
    parser.add_argument(
        "--margins",
        default="0,0.05",
        help="clearances [m] OMPL keeps beyond the robot's disc (0.05: the placement's spare)",
    )
    parser.add_argument("--maps", help="comma-separated names (default: the bundled maps)")
    parser.add_argument("--library", action="store_true", help="compare library queries")
    parser.add_argument("--pairs", type=int, default=20, help="random pairs per map (--library)")
    parser.add_argument("--queries", type=int, default=200, help="station queries (--library)")
    parser.add_argument("--geometric", default=",".join(GEOMETRIC), help="(--library)")
    parser.add_argument(
        "--roadmap", type=float, default=2.0, help="multi-query PRM's growing [s] (--library)"
    )
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    if args.library:
        args.maps = args.maps or ",".join(LIBRARY_MAPS)
        run_library(args)
        return
    args.maps = args.maps or ",".join(MAPS)
    robot = RobotParams.default()
    model = DoubleIntegrator.of_robot(robot, args.speed)
    print(
        f"double integrator: |a| <= {model.accel:.3f} m/s^2 (lean limit "
        f"{np.degrees(robot.lean_limit):g} deg), |v| <= {model.speed:g} m/s; "
        f"{args.runs} runs from seed {args.seed}, OMPL time limit {args.time_limit:g} s"
    )
    rows: list[Row] = []
    began = time.perf_counter()
    for world in load_maps(args.maps.split(",")):
        draws = push_draws(args.runs, args.seed)
        for source in ours_sources(world, robot, args):
            rows.append(run_ours(world, robot, source, args, draws))
            print(table(rows).splitlines()[-1], flush=True)
        for margin in (float(m) for m in args.margins.split(",")):
            for planner in args.planners.split(","):
                rows.append(run_ompl(world, robot, planner, margin, args, draws))
                print(table(rows).splitlines()[-1], flush=True)
    print()
    print(table(rows))
    for row in rows:
        if row.note:
            print(f"{row.map}, {row.method}: {row.note}")
    print(f"\nwall {time.perf_counter() - began:.0f} s")


if __name__ == "__main__":
    main()
