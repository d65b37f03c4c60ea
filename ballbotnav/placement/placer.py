"""Automatic policy placement (``ballbotnav place``): verified policies along the way that fits.

:func:`place` builds the free space of the robot's centre
(:mod:`~ballbotnav.planning.freespace`) and its medial-axis roadmap
(:mod:`~ballbotnav.planning.roadmap`), then up to :data:`ROUTES` distinct ways from the start
to the goal through passages the narrowest domain fits (:mod:`~ballbotnav.planning.routes`),
each pulled taut and smoothed into a route and ranked by the time it should take (its length
at the speeds its clearance allows). Along the routes in that order it places a chain of
policies, each sized to the free space and preparing the next (:mod:`.chain`, shapes from
:mod:`.shapes`), and verifies it as ``check-domains --samples auto`` would
(:mod:`ballbotnav.execution.verification`: every policy alone, leaning, and then whole
navigations from the start): policies that fail are replaced by smaller, slower ones and
checked again, a bounded number of rounds. The first route whose chain is verified is the
placement. When none is, the :class:`PlacementError` says for each route tried what stopped
it (its binding passage: width, the obstacles either side, the clearance needed; or the
policy that failed and how) and carries the routes, so that the drawing shows them.

The result is accepted unchanged by ``plan``, ``simulate`` and ``check-domains``: nothing
placed is removed by the collision filtering (it is placed with :data:`SPARE` to spare), and
``check-domains --samples auto`` on the written file gives the verdict place gave.
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import shapely

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import BallbotnavError
from ballbotnav.execution.check_settings import DEFAULT_CHECK, DEFAULT_TARGET, CheckSettings
from ballbotnav.execution.montecarlo import Engine, InProcessEngine, ResultStore
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.verification import Verification, verify_plan
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map
from ballbotnav.placement.chain import END_REACH, LEAVE_STEPS, ChainSearch, Link, NoChainError
from ballbotnav.placement.report import PlacementReport
from ballbotnav.placement.shapes import LEVELS, WAY_LEVELS, role_levels, shape, spec
from ballbotnav.placement.text import placement_yaml
from ballbotnav.planning.freespace import FreeSpace, free_space
from ballbotnav.planning.plan import plan_navigation
from ballbotnav.planning.prepares import screen_domains
from ballbotnav.planning.roadmap import Roadmap, Route, build_roadmap, pull_taut, smooth
from ballbotnav.planning.routes import Passage, binding_passage, exits, ways

__all__ = [
    "DEFAULT_CHECK",
    "DEFAULT_SPEED",
    "ROUTES",
    "SPARE",
    "Placement",
    "PlacementError",
    "RouteAttempt",
    "goal_room",
    "need_clearance",
    "place",
    "route_along",
    "smaller_floors",
]

logger = logging.getLogger(__name__)

DEFAULT_SPEED = 0.35
"""Exit speed of the full-size flow policies [m/s] (the measured paper placement's)."""

SPARE = 0.05
"""Room every grown outer footprint keeps from the obstacles and bounds [m]."""

END_SPARE = 0.02
"""Room the end shapes' grown outer footprints keep [m]: what lets a robot 0.1 m clear of a
wall leave and arrive (their outer domains are already wider than the way's)."""


ROUNDS = 3
"""Verification rounds of a route: each replaces the failing policies by smaller ones."""

ROUTES = 4
"""Distinct routes tried, soonest first."""

LONGEST_ROUTE = 1000.0
"""Longest route placed [m] (about a thousand policies): a longer one is refused rather than
searched for minutes."""


@dataclass(frozen=True, eq=False)
class RouteAttempt:
    """One route tried: its points, its binding passage, the time it should take at the
    speeds its clearance allows [s], and what became of it (``reason`` None: placed)."""

    route: Route
    passage: Passage
    time: float
    reason: str | None = None
    message: str = ""

    def text(self, number: int) -> str:
        """The attempt in a line."""
        time = f", ~{self.time:.0f} s" if self.time else ""
        return f"route {number} ({self.route.length:.1f} m{time}): {self.message or 'placed'}"


class PlacementError(BallbotnavError):
    """No placement links the start to the goal: ``reason`` says why, ``where`` (x, y) where;
    ``attempts`` are the routes tried (for the drawing), ``space`` and ``roadmap`` what they
    were built on (None when it never got that far).

    ``reason`` is one of :attr:`REASONS`.
    """

    REASONS = (
        "start-blocked",
        "goal-blocked",
        "goal-unreachable",
        "too-narrow",
        "too-long",
        "no-chain",
        "unverified",
    )

    def __init__(
        self,
        reason: str,
        message: str,
        where: tuple[float, float] | None,
        *,
        attempts: Sequence[RouteAttempt] = (),
        space: FreeSpace | None = None,
        roadmap: Roadmap | None = None,
    ) -> None:
        if reason not in self.REASONS:
            raise ValueError(f"unknown placement failure {reason!r}")
        self.reason = reason
        self.where = where
        self.attempts = tuple(attempts)
        self.space = space
        self.roadmap = roadmap
        super().__init__(message)


@dataclass(frozen=True, eq=False)
class Placement:
    """The result of :func:`place`: the policies, the report and what they were built on
    (``attempts``: every route tried, this one last)."""

    policies: tuple[PolicySpec, ...]
    report: PlacementReport
    space: FreeSpace
    roadmap: Roadmap
    route: Route
    attempts: tuple[RouteAttempt, ...] = field(default=())

    def to_yaml(self) -> str:
        """The policy-placement file, its header saying what was placed and measured."""
        return placement_yaml(self.policies, self.report)


@dataclass(frozen=True)
class _Job:
    """What a placement is asked: where, for which robot, how fast, how it is checked."""

    world: Map
    robot: RobotParams
    top: float
    settings: CheckSettings | None
    target: float | None
    engine: Engine
    cache: ResultStore | None
    goal_set: float | None = None
    from_stop: bool = False


def _point(p: Sequence[float]) -> str:
    return f"({p[0]:.2f}, {p[1]:.2f})"


def need_clearance(top_speed: float) -> float:
    """Clearance the narrowest shape needs on each side of the robot's disc [m]."""
    return shape(len(WAY_LEVELS) - 1, "flow", top_speed).outer_half_width + SPARE


def _estimate(space: FreeSpace, route: Route, top: float) -> float:
    """The time [s] the route should take: each stretch at the exit speed of the largest
    shape that fits its clearance (the speed scales with the shape)."""
    s = np.linspace(0.0, route.length, max(2, int(route.length / 0.1) + 1))
    clearance = space.clearance(route.point(s))
    full = shape(0, "flow", top).outer_half_width + SPARE
    scale = np.clip(clearance / full, LEVELS[-1], LEVELS[0])
    return float(np.trapezoid(1.0 / (top * scale), s))


def _routes(job: _Job, space: FreeSpace, roadmap: Roadmap) -> list[RouteAttempt]:
    """The routes to try, soonest first (PlacementError when no way is wide enough)."""
    world, top = job.world, job.top
    start, goal = world.start_position, world.goal_position
    found = ways(roadmap, start, goal, count=ROUTES, need=need_clearance(top))
    options = []
    for points in found:
        route = route_along(space, points, top)
        passage = binding_passage(space, route, ends=END_REACH)
        options.append(RouteAttempt(route, passage, _estimate(space, route, top)))
    if options:
        return sorted(options, key=lambda o: o.time)
    narrow = [
        RouteAttempt(route := Route(points), binding_passage(space, route), 0.0)
        for points in ways(roadmap, start, goal, count=ROUTES)
    ]
    if not narrow:
        raise PlacementError(
            "goal-unreachable",
            f"the goal {_point(goal)} is not reachable in free space from the start "
            f"{_point(start)}: no way between them is wide enough for the robot's disc "
            f"(radius {space.radius:g} m)",
            (float(goal[0]), float(goal[1])),
            space=space,
            roadmap=roadmap,
        )
    attempts = [replace(a, reason="too-narrow", message=_passage_text(a.passage)) for a in narrow]
    where = attempts[0].passage.where
    raise PlacementError(
        "too-narrow",
        f"no way from the start to the goal is wide enough: {_need_text(space, top)}"
        + "".join(f"\n  {a.text(k + 1)}" for k, a in enumerate(attempts)),
        where,
        attempts=attempts,
        space=space,
        roadmap=roadmap,
    )


def route_along(space: FreeSpace, points: np.ndarray, top: float) -> Route:
    """The route a chain follows along the way ``points`` (K, 2): pulled taut where the
    full-size domain keeps its clearance, after its exit from a start near a wall, and
    smoothed."""
    wanted = shape(0, "flow", DEFAULT_SPEED).outer_half_width + 2 * SPARE
    return Route(smooth(space, _taut(space, points, wanted, need_clearance(top)), wanted))


def _taut(space: FreeSpace, points: np.ndarray, wanted: float, clear: float) -> np.ndarray:
    """The way pulled taut (:func:`~ballbotnav.planning.roadmap.pull_taut`) after its exit
    (:func:`~ballbotnav.planning.routes.exits`): a start nearer than ``clear`` [m] to an
    obstacle is left straight away from it."""
    head = exits(space, points, clear, END_REACH)
    if not len(head):
        return pull_taut(space, points, wanted)
    # The way's first vertices, less clear than the exit, are what it replaces: kept, their
    # clearance would let the taut line graze the walls the exit leaves.
    rest = points[1:]
    low = space.clearance(rest) < float(space.clearance(head)[0])
    first = len(rest) - 1 if low.all() else int(np.argmin(low))
    taut = pull_taut(space, np.concatenate([head, rest[first:]]), wanted)
    return np.concatenate([points[:1], taut])


def _need_text(space: FreeSpace, top: float) -> str:
    """What the narrowest domain needs, in words."""
    r = space.radius
    return (
        f"the narrowest domain needs {need_clearance(top):.2f} m of clearance on each side of the "
        f"robot's disc (its outer half-width {need_clearance(top) - SPARE:.2f} m and {SPARE:g} m "
        f"spare), a passage {2 * (need_clearance(top) + r):.2f} m wide with the robot's {2 * r:g} m"
    )


def _passage_text(passage: Passage) -> str:
    """A passage and the clearance it leaves, in words."""
    return (
        f"a passage {passage.text()}, where the robot's disc keeps {passage.clearance:.2f} m "
        "from each side"
    )


def _too_narrow_text(passage: Passage, space: FreeSpace, top: float) -> str:
    """Why a passage is too narrow: its width and what makes it, and what is needed."""
    return f"{_passage_text(passage)}; {_need_text(space, top)}"


def _chain(job: _Job, space: FreeSpace, route: Route, floors) -> list[Link]:
    """The policy chain along ``route`` (PlacementError where none can be placed)."""
    search = ChainSearch(
        job.world,
        route,
        space.radius,
        SPARE,
        END_SPARE,
        job.top,
        floors,
        job.goal_set,
        job.from_stop,
    )
    try:
        return _named(search.run())
    except NoChainError as exc:
        raise _no_chain(job, space, route, search, exc.s) from None


def _no_chain(
    job: _Job, space: FreeSpace, route: Route, search: ChainSearch, s: float
) -> PlacementError:
    """Why the chain stopped at ``s`` [m] along the route: the start or the goal too close to
    an obstacle for the smallest policies, a passage too narrow, or a turn or an end no
    domain that fits there can follow."""
    world, top = job.world, job.top
    end = route.length - s
    goal_blocked = end <= END_REACH and _end_room(space, world.goal_position, "stop")[0] < 0.0
    if s == 0.0 or goal_blocked:
        which = "start" if s == 0.0 else "goal"
        point = world.start_position if s == 0.0 else world.goal_position
        role = "start" if s == 0.0 else "stop"
        _, text = _end_room(space, point, role)
        return PlacementError(
            f"{which}-blocked",
            f"no {which} policy fits at the {which} {_point(point)}: {text}",
            (float(point[0]), float(point[1])),
        )
    lo, hi = max(END_REACH, s - 1.0), min(route.length - END_REACH, s + 2.0)
    points = route.point(np.linspace(min(lo, hi), hi, 61))
    gap = space.clearance(points)
    k = int(np.argmin(gap))
    where = (float(points[k, 0]), float(points[k, 1]))
    if gap[k] < need_clearance(top) + 0.02:
        return PlacementError(
            "too-narrow", _too_narrow_text(binding_passage(space, Route(points)), space, top), where
        )
    width, sides, _ = space.passage(points[k])
    what = (
        f"the goal's stop policy does not fit {end:.2f} m from the end of the route"
        if end < 2.0
        else "the route turns more sharply than a domain that fits there can follow"
    )
    return PlacementError(
        "no-chain",
        f"no chain of linked policies could be placed beyond {_point(route.point(s))}"
        f" (searched {search.expansions} placements; the passage near {_point(where)} is "
        f"{width:.2f} m wide, between {sides[0]} and {sides[1]}): {what}",
        where,
    )


_TIP_ROUNDING = math.sqrt(2.0) * 0.0005
"""How far a placed policy's tip may lie from where it was asked for [m]: its coordinates
are written to the millimetre (:func:`~ballbotnav.placement.shapes.spec`)."""


@functools.cache
def _tip_reach() -> float:
    """The least distance from a stop policy's goal (its tip) to its outer footprint's
    outline, over every stop shape placement chooses from [m]."""
    reach = []
    for level in role_levels("stop"):
        form = shape(level, "stop", DEFAULT_SPEED)
        footprint = Domain.from_policy(spec("end", (0.0, 0.0), 0.0, form)).footprint(outer=True)
        reach.append(float(footprint.exterior.distance(shapely.Point(0.0, 0.0))))
    return min(reach)


def goal_room(world: Map, radius: float) -> PlacementError | None:
    """The error when no stop policy fits at the goal of ``world`` for a robot's disc of
    ``radius`` [m], whatever its heading and shape; None when one may.

    A stop policy's outer footprint holds the disc of :func:`_tip_reach` round its goal, and
    a placed footprint, grown by the robot's radius and :data:`END_SPARE`, must touch
    nothing: so where the robot's disc keeps less than that reach and the spare from an
    obstacle, the obstacle lies inside every grown footprint there. The goal's stop has its
    tip at the goal rounded to the millimetre (:data:`_TIP_ROUNDING` away at most), so the
    test asks that much less: it never refuses a goal some stop policy fits.
    """
    here = np.asarray(world.goal_position, dtype=float).reshape(1, 2)
    has = float(world.field.clearance(here, radius)[0])
    need = _tip_reach() + END_SPARE
    if has >= need - _TIP_ROUNDING:
        return None
    name = world.field.nearest(here).names[0]
    return PlacementError(
        "goal-blocked",
        f"no goal policy fits at the goal {_point(here[0])}: the robot's disc keeps {has:.3f} m "
        f"from {name} there, and every stop policy needs {need:.3f} m, whatever its heading "
        f"(its outer footprint reaches {need - END_SPARE:.3f} m round its goal, and "
        f"{END_SPARE:g} m spare)",
        (float(here[0, 0]), float(here[0, 1])),
    )


def _end_room(space: FreeSpace, point: np.ndarray, role: str) -> tuple[float, str]:
    """How much clearance the start or goal ``point`` has beyond what the smallest policy
    of ``role`` needs [m] (negative: too little), and that in words: what its outer footprint
    needs beside the axis and behind a start at rest in its cap (as far forward as it may be;
    or ahead of a goal at its tip), the larger counted."""
    has = float(space.clearance(point))
    form = shape(len(LEVELS) - 1, role, DEFAULT_SPEED)
    x0, _, x1, y1 = (
        Domain.from_policy(spec("end", (0.0, 0.0), 0.0, form)).footprint(outer=True).bounds
    )
    beside = y1 + END_SPARE
    rest = -max(LEAVE_STEPS) * form.cone_length  # the farthest a start rests behind the tip
    along, side = (rest - x0, "behind") if role == "start" else (x1, "ahead of")
    name = space.field.nearest(np.asarray(point, dtype=float)[None]).names[0]
    along += END_SPARE
    return has - max(beside, along), (
        f"the robot's disc keeps {has:.3f} m from {name} there, the smallest {role} policy "
        f"needs {beside:.3f} m beside it and {along:.3f} m {side} it"
    )


def _named(chain: list[Link]) -> list[Link]:
    """The chain with its final ids: P01, P02, ... in route order, G for the goal."""
    width = max(2, len(str(len(chain))))
    named = []
    for k, link in enumerate(chain):
        pid = "G" if k == len(chain) - 1 else f"P{k + 1:0{width}d}"
        spec = replace(link.spec, id=pid)
        named.append(replace(link, spec=spec, domain=Domain.from_policy(spec)))
    return named


def smaller_floors(chain: list[Link], verification: Verification) -> list[tuple[float, float, int]]:
    """Where the next round must use smaller shapes: about each policy not verified, one
    level below its own (none for a policy already of the smallest shape)."""
    floors = []
    for link in chain:
        check = verification.mc[link.spec.id]
        if check.verdict != "verified" and link.form.level + 1 < len(LEVELS):
            h = link.form.cone_length
            floors.append((link.s - 1.5 * h, link.s + 0.5 * h, link.form.level + 1))
    return floors


def _check(job: _Job, chain: list[Link]) -> Verification | None:
    """The verification of a chain, as check-domains would verify its file (its screening and
    prepares links made through the cache, which a plan of the file then reads)."""
    if job.settings is None:
        return None
    specs = tuple(k.spec for k in chain)
    scenario = Scenario(job.world, specs, job.robot)
    plan = plan_navigation(job.world, specs, job.robot, store=job.cache)
    return verify_plan(
        scenario, plan, job.settings, target=job.target, engine=job.engine, cache=job.cache
    )


def _verified_chain(
    job: _Job, space: FreeSpace, route: Route
) -> tuple[list[Link], Verification | None, int]:
    """The chain, its verification and the rounds run: each round checks every policy and,
    where some failed, places the chain again with smaller shapes there (at most
    :data:`ROUNDS`)."""
    floors: list[tuple[float, float, int]] = []
    chain = _chain(job, space, route, floors)
    verification = _check(job, chain)
    rounds = 1
    while verification is not None and not verification.verified and rounds < ROUNDS:
        more = smaller_floors(chain, verification)
        if not more:
            break
        try:
            smaller = _chain(job, space, route, floors + more)
        except PlacementError:
            break  # no smaller shapes fit there: report what failed
        floors += more
        chain, verification = smaller, _check(job, smaller)
        rounds += 1
    return chain, verification, rounds


def _unverified_text(verification: Verification, rounds: int, top: float) -> str:
    """Why a verified chain failed: the policies not verified and how, or the whole
    navigation."""
    weak = [c for c in verification.mc.values() if c.verdict != "verified"]
    parts = []
    if weak:
        parts.append(
            f"{len(weak)} placed policies could not be verified after {rounds} round(s) ("
            + ", ".join(
                f"{c.id} {c.verdict}, {c.converged}/{c.samples} converged, lower bound "
                f"{c.lower:.3f}" + (f", {c.left_outer} left D'" if c.left_outer else "")
                for c in weak
            )
            + ")"
        )
        if top > DEFAULT_SPEED:
            parts.append(
                f"the shapes are measured at {DEFAULT_SPEED:g} m/s, a slower exit speed "
                "converges more often"
            )
    sequence = verification.sequence
    if sequence is not None and sequence.verdict != "verified":
        parts.append(sequence.text())
    return "; ".join(parts)


def place(
    world: Map,
    robot: RobotParams | None = None,
    *,
    speed: float | None = None,
    verify: CheckSettings | None = DEFAULT_CHECK,
    target: float | None = DEFAULT_TARGET,
    engine: Engine | None = None,
    cache: ResultStore | None = None,
    roadmap: Roadmap | None = None,
    goal_set: float | None = None,
    from_stop: bool = False,
) -> Placement:
    """Place verified control policies that take the robot from the map's start to its goal.

    Parameters
    ----------
    world : Map
    robot : RobotParams, optional
        The robot (default: the CMU ballbot); its body radius unless the map gives one.
    speed : float, optional
        Exit speed of the full-size flow policies [m/s] (default :data:`DEFAULT_SPEED`);
        smaller shapes go proportionally slower.
    verify : CheckSettings or None
        How every placed policy is checked (default: ``check-domains --samples auto``'s);
        None: not checked.
    target : float or None
        The probability of reaching the goal the end-to-end check must verify (None: no
        end-to-end check).
    engine, cache
        Where the checks run (default: in this process, entered already) and the results
        they reuse.
    roadmap : Roadmap, optional
        The roadmap of this map's free space for this robot, when already built (several
        placements on one map share it).
    goal_set : float, optional
        Largest goal-set half-width [m, m/s] of the goal's stop policy (at a library's
        station: :data:`~ballbotnav.placement.chain.STATION_SET`).
    from_stop : bool
        The robot arrives at the start in a stop policy's goal set (a library's station):
        the first policies are shaped to leave it.

    Raises
    ------
    PlacementError
        When no route is placed and verified: each route tried and what stopped it.
    """
    robot = robot or RobotParams.default()
    top = DEFAULT_SPEED if speed is None else float(speed)
    if not top > 0.0:
        raise ValueError("speed must be > 0")
    job = _Job(
        world, robot, top, verify, target, engine or InProcessEngine(), cache, goal_set, from_stop
    )
    if roadmap is None:
        roadmap = build_roadmap(free_space(world, world.disc_radius(robot)))
    space = roadmap.space
    blocked = goal_room(world, space.radius)
    if blocked is not None:
        raise PlacementError(
            blocked.reason, str(blocked), blocked.where, space=space, roadmap=roadmap
        )
    attempts: list[RouteAttempt] = []
    last: PlacementError | None = None
    for option in _routes(job, space, roadmap):
        last = _refused(option, space, top)
        if last is None:
            try:
                chain, verification, rounds = _verified_chain(job, space, option.route)
            except PlacementError as exc:
                last = exc
            else:
                if verification is None or verification.verified:
                    attempts.append(option)
                    report = _report(job, space, option, len(attempts), chain, verification, rounds)
                    specs = tuple(k.spec for k in chain)
                    return Placement(specs, report, space, roadmap, option.route, tuple(attempts))
                last = PlacementError(
                    "unverified", _unverified_text(verification, rounds, top), None
                )
        logger.info("route %d: %s", len(attempts) + 1, last)
        attempts.append(replace(option, reason=last.reason, message=str(last)))
    if len(attempts) == 1:
        message = str(last)
    else:
        tried = "".join(f"\n  {a.text(k + 1)}" for k, a in enumerate(attempts))
        message = f"none of the {len(attempts)} routes tried could be placed:{tried}"
    raise PlacementError(
        last.reason, message, last.where, attempts=attempts, space=space, roadmap=roadmap
    )


def _refused(option: RouteAttempt, space: FreeSpace, top: float) -> PlacementError | None:
    """Why a route is not worth a chain search: too long, or a passage too narrow for the
    way's shapes; None when it is."""
    if option.route.length > LONGEST_ROUTE:
        return PlacementError(
            "too-long",
            f"the route is {option.route.length:.0f} m long: more than the "
            f"{LONGEST_ROUTE:g} m a placement covers",
            None,
        )
    # A route within END_REACH of its ends all along has no way to hold the way's shapes:
    # the end shapes go there, as the chain search finds.
    if option.route.length > 2 * END_REACH and option.passage.clearance < need_clearance(top):
        return PlacementError(
            "too-narrow", _too_narrow_text(option.passage, space, top), option.passage.where
        )
    return None


def _report(
    job: _Job,
    space: FreeSpace,
    option: RouteAttempt,
    tried: int,
    chain: list[Link],
    verification: Verification | None,
    rounds: int,
) -> PlacementReport:
    """The :class:`PlacementReport` of a finished placement."""
    screening = screen_domains([k.domain for k in chain], job.world, space.radius)
    clearances = [s.clearance for s in screening if s.clearance is not None]
    scales = [k.form.scale for k in chain]
    speeds = [k.spec.speed for k in chain if k.spec.kind == "flow"] or [0.0]
    stops = sum(k.spec.kind == "stop" for k in chain)
    tips = np.array([job.world.start_position, *(k.domain.goal_position for k in chain)])
    legs = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    pace = np.array([k.spec.speed or k.form.speed or job.top * k.form.scale for k in chain])
    return PlacementReport(
        map_name=job.world.name,
        robot_radius=space.radius,
        route_length=option.route.length,
        routes_tried=tried,
        flows=len(chain) - stops,
        stops=stops,
        narrowest=option.passage,
        scales=(min(scales), max(scales)),
        speeds=(min(speeds), max(speeds)),
        nominal_time=float(np.sum(legs / np.maximum(pace, 1e-3))),
        min_clearance=min(clearances) if clearances else None,
        verification=verification,
        rounds=rounds,
    )
