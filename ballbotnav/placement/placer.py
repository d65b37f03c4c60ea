"""Automatic policy placement (``ballbotnav place``): verified policies along a route.

:func:`place` builds the free space of the robot's centre
(:mod:`~ballbotnav.planning.freespace`), its medial-axis roadmap and the clearance-weighted
route from the start to the goal, pulled taut where the domains keep their room and smoothed
(:mod:`~ballbotnav.planning.roadmap`); then a chain of policies along it, each sized to the
free space and preparing the next (:mod:`.chain`, shapes from :mod:`.shapes`); then, with
``verify`` > 0, the Monte Carlo check of every policy (:mod:`.verify`): the policies that
fail are replaced by smaller, slower ones and checked again, a bounded number of rounds. The
result is accepted unchanged by ``plan``, ``simulate`` and ``check-domains``: nothing placed
is removed by the collision filtering (it is placed with :data:`SPARE` to spare)."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import shapely
from numpy.typing import NDArray

from ballbotnav.dynamics.model import Ballbot
from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import BallbotnavError
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map
from ballbotnav.placement.chain import ChainSearch, Link, NoChainError
from ballbotnav.placement.report import PlacementReport
from ballbotnav.placement.shapes import LEVELS, shape
from ballbotnav.placement.text import placement_yaml
from ballbotnav.placement.verify import Verdict, verdict
from ballbotnav.planning.freespace import FreeSpace, free_space
from ballbotnav.planning.prepares import screen_domains
from ballbotnav.planning.roadmap import Roadmap, Route, build_roadmap, pull_taut, smooth
from ballbotnav.planning.roadmap import route as roadmap_route

__all__ = ["DEFAULT_SPEED", "SPARE", "Placement", "PlacementError", "place"]

logger = logging.getLogger(__name__)

DEFAULT_SPEED = 0.35
"""Exit speed of the full-size flow policies [m/s] (the measured paper placement's)."""

SPARE = 0.05
"""Room every grown outer footprint keeps from the obstacles and bounds [m]."""

ROUNDS = 3
"""Verification rounds: each replaces the failing policies by smaller ones."""

LONGEST_ROUTE = 1000.0
"""Longest route placed [m] (about a thousand policies): a longer one is refused rather than
searched for minutes."""

_PROFILE_STEP = 0.05
"""Spacing of the route points whose clearance and passage width are measured [m]."""

_END = 0.5
"""Length at each end of the route left out of those measures [m]."""


class PlacementError(BallbotnavError):
    """No placement links the start to the goal: ``reason`` says why, ``where`` (x, y) where.

    ``reason`` is one of :attr:`REASONS`.
    """

    REASONS = (
        "start-blocked",
        "goal-unreachable",
        "too-narrow",
        "too-long",
        "no-chain",
        "unverified",
    )

    def __init__(self, reason: str, message: str, where: tuple[float, float] | None) -> None:
        if reason not in self.REASONS:
            raise ValueError(f"unknown placement failure {reason!r}")
        self.reason = reason
        self.where = where
        super().__init__(message)


@dataclass(frozen=True, eq=False)
class Placement:
    """The result of :func:`place`: the policies, the report and what they were built on."""

    policies: tuple[PolicySpec, ...]
    report: PlacementReport
    space: FreeSpace
    roadmap: Roadmap
    route: Route

    def to_yaml(self) -> str:
        """The policy-placement file, its header saying what was placed and measured."""
        return placement_yaml(self.policies, self.report)


def _point(p: Sequence[float]) -> str:
    return f"({p[0]:.2f}, {p[1]:.2f})"


def _route(world: Map, space: FreeSpace, roadmap: Roadmap) -> Route:
    """The route from the start to the goal (PlacementError when there is none)."""
    start, goal = world.start_position, world.goal_position
    radius = space.radius
    for name, p, reason in (("start", start, "start-blocked"), ("goal", goal, "goal-unreachable")):
        if not bool(space.contains(p)):
            raise PlacementError(
                reason,
                f"the {name} {_point(p)} is not in the free space: the robot's disc "
                f"(radius {radius:g} m) there touches an obstacle or a bound",
                (float(p[0]), float(p[1])),
            )
    component = space.component(start)
    path = roadmap_route(roadmap, start, goal)
    if path is None or component is None or not component.covers(shapely.Point(goal)):
        raise PlacementError(
            "goal-unreachable",
            f"the goal {_point(goal)} is not reachable in free space from the start "
            f"{_point(start)}: no way between them is wide enough for the robot's disc "
            f"(radius {radius:g} m)",
            (float(goal[0]), float(goal[1])),
        )
    wanted = shape(0, "flow", DEFAULT_SPEED).outer_half_width + 2 * SPARE
    return Route(smooth(space, pull_taut(space, path, wanted), wanted))


def _profile(route: Route) -> NDArray[np.float64]:
    """Points every :data:`_PROFILE_STEP` m along the route, leaving out its first and last
    :data:`_END` m: a start or goal near a wall is no passage (the chain search judges them)."""
    lo, hi = (_END, route.length - _END) if route.length > 2 * _END else (0.0, route.length)
    return route.point(np.linspace(lo, hi, max(2, int((hi - lo) / _PROFILE_STEP) + 1)))


def _tightest(space: FreeSpace, points: NDArray[np.float64]) -> tuple[float, tuple[float, float]]:
    """The smallest clearance [m] at the points and where it is."""
    gap = space.clearance(points)
    k = int(np.argmin(gap))
    return float(gap[k]), (float(points[k, 0]), float(points[k, 1]))


def _narrowest(space: FreeSpace, points: NDArray[np.float64]) -> tuple[float, tuple[float, float]]:
    """The narrowest passage width [m] at the points and where it is."""
    width = space.passage_width(points)
    k = int(np.argmin(width))
    return float(width[k]), (float(points[k, 0]), float(points[k, 1]))


def _need(top_speed: float) -> float:
    """Clearance the narrowest shape needs on each side [m]."""
    return shape(len(LEVELS) - 1, "flow", top_speed).outer_half_width + SPARE


def _too_narrow(space: FreeSpace, gap: float, where: tuple[float, float], top: float):
    """The refusal of a route that keeps only ``gap`` [m] of clearance at ``where``, less
    than the narrowest domain needs on each side (the passage width there is said too)."""
    r = space.radius
    width = float(space.passage_width(np.array([where]))[0])
    return PlacementError(
        "too-narrow",
        f"a passage at {_point(where)} is {width:.2f} m wide, narrower than the "
        f"narrowest domain the robot can hold ({2 * (_need(top) + r):.2f} m: outer "
        f"half-width {_need(top) - SPARE:.2f} m, robot radius {r:g} m and {SPARE:g} m spare "
        f"on each side); the robot's disc keeps {gap:.2f} m from the nearest obstacle or bound "
        f"there, {_need(top):.2f} m are needed",
        where,
    )


def _chain(world: Map, space: FreeSpace, route: Route, top: float, floors) -> list[Link]:
    """The policy chain along ``route`` (PlacementError where none can be placed)."""
    search = ChainSearch(world, route, space.radius, SPARE, top, floors)
    try:
        return search.run()
    except NoChainError as exc:
        lo, hi = max(0.0, exc.s - 1.0), min(route.length, exc.s + 2.0)
        s = np.linspace(lo, hi, 61)
        points = route.point(s)
        gap = space.clearance(points)
        k = int(np.argmin(gap))
        where = (float(points[k, 0]), float(points[k, 1]))
        if exc.s == 0.0:
            start = world.start_position
            raise PlacementError(
                "start-blocked",
                f"no start policy fits at the start {_point(start)}: the robot's disc keeps "
                f"only {float(space.clearance(start)):.2f} m from the nearest obstacle or bound "
                "there, too little for the smallest domain that holds it at rest",
                (float(start[0]), float(start[1])),
            ) from None
        if gap[k] < _need(top) + 0.02:
            raise _too_narrow(space, float(gap[k]), where, top) from None
        raise PlacementError(
            "no-chain",
            f"no chain of linked policies could be placed beyond {_point(route.point(exc.s))}"
            f" (searched {search.expansions} placements; the passage near {_point(where)} is "
            f"{float(space.passage_width(points[k : k + 1])[0]):.2f} m wide): the route turns "
            "more sharply than a domain that fits there can follow",
            where,
        ) from None


def _named(chain: list[Link]) -> list[Link]:
    """The chain with its final ids: P01, P02, ... in route order, G for the goal."""
    width = max(2, len(str(len(chain))))
    named = []
    for k, link in enumerate(chain):
        pid = "G" if k == len(chain) - 1 else f"P{k + 1:0{width}d}"
        spec = replace(link.spec, id=pid)
        named.append(replace(link, spec=spec, domain=Domain.from_policy(spec)))
    return named


def _verify(
    chain: list[Link], robot: RobotParams, samples: int, seed: int, cache: dict
) -> list[Verdict]:
    """The verdict of every policy of the chain (reusing those of identical policies, whose
    streams are the same)."""
    bot = Ballbot(robot)
    verdicts = []
    for link in chain:
        key = link.spec
        if key not in cache:
            cache[key] = verdict(bot, link.domain, samples, seed)
            logger.info("verified %s: %d of %d", link.spec.id, cache[key].converged, samples)
        verdicts.append(cache[key])
    return verdicts


def _floors(chain: list[Link], verdicts: list[Verdict]) -> list[tuple[float, float, int]]:
    """Where the next round must use smaller shapes: about each failed policy, one level
    below its own (none for a policy already of the smallest shape)."""
    floors = []
    for link, v in zip(chain, verdicts, strict=True):
        if not v.passed and link.form.level + 1 < len(LEVELS):
            h = link.form.cone_length
            floors.append((link.s - 1.5 * h, link.s + 0.5 * h, link.form.level + 1))
    return floors


def place(
    world: Map,
    robot: RobotParams | None = None,
    *,
    speed: float | None = None,
    verify: int = 100,
    seed: int = 0,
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
    verify : int
        Monte Carlo samples per policy (0: no verification).
    seed : int
        Seed of the verification streams.

    Raises
    ------
    PlacementError
        When no placement links the start to the goal, or a policy of it could not be
        verified after :data:`ROUNDS` rounds.
    """
    robot = robot or RobotParams.default()
    top = DEFAULT_SPEED if speed is None else float(speed)
    if not top > 0.0 or verify < 0:
        raise ValueError("speed must be > 0 and verify >= 0")
    radius = world.disc_radius(robot)
    space = free_space(world, radius)
    roadmap = build_roadmap(space)
    path = _route(world, space, roadmap)
    if path.length > LONGEST_ROUTE:
        raise PlacementError(
            "too-long",
            f"the route from the start to the goal is {path.length:.0f} m long: more than the "
            f"{LONGEST_ROUTE:g} m a placement covers",
            None,
        )
    profile = _profile(path)
    gap, where = _tightest(space, profile)
    if gap < _need(top):
        raise _too_narrow(space, gap, where, top)
    chain, verdicts, rounds = _verified_chain(world, space, path, top, robot, verify, seed)
    narrowest = _narrowest(space, profile)
    report = _report(world, space, path, chain, verdicts, verify, rounds, seed, narrowest)
    placement = Placement(tuple(k.spec for k in chain), report, space, roadmap, path)
    if report.unverified:
        faster = (
            f"; the shapes are measured at {DEFAULT_SPEED:g} m/s, a slower exit speed "
            "converges more often"
            if top > DEFAULT_SPEED
            else ""
        )
        raise PlacementError(
            "unverified",
            f"{len(report.unverified)} placed policies could not be verified after {rounds} "
            f"rounds ({_verdicts_text(verdicts)}), and the route needs each of them{faster}",
            None,
        )
    return placement


def _verified_chain(
    world: Map,
    space: FreeSpace,
    path: Route,
    top: float,
    robot: RobotParams,
    samples: int,
    seed: int,
) -> tuple[list[Link], list[Verdict], int]:
    """The chain, its verdicts and the rounds run: each round checks every policy and, where
    some failed, places the chain again with smaller shapes there (at most :data:`ROUNDS`)."""
    floors: list[tuple[float, float, int]] = []
    cache: dict = {}
    chain = _named(_chain(world, space, path, top, floors))
    verdicts: list[Verdict] = []
    rounds = 0
    while samples and rounds < ROUNDS:
        rounds += 1
        verdicts = _verify(chain, robot, samples, seed, cache)
        more = _floors(chain, verdicts)
        if not more or rounds == ROUNDS:
            break
        try:
            chain = _named(_chain(world, space, path, top, floors + more))
        except PlacementError:
            break  # no smaller shapes fit there: report what failed
        floors += more
    return chain, verdicts, rounds


def _verdicts_text(verdicts: list[Verdict]) -> str:
    return ", ".join(f"{v.id} {v.converged}/{v.samples}" for v in verdicts if not v.passed)


def _report(world, space, path, chain, verdicts, samples, rounds, seed, narrowest):
    """The :class:`PlacementReport` of a finished placement."""
    width, where = narrowest
    screening = screen_domains([k.domain for k in chain], world, space.radius)
    clearances = [s.clearance for s in screening if s.clearance is not None]
    scales = [k.form.scale for k in chain]
    speeds = [k.spec.speed for k in chain if k.spec.kind == "flow"] or [0.0]
    stops = sum(k.spec.kind == "stop" for k in chain)
    return PlacementReport(
        map_name=world.name,
        robot_radius=space.radius,
        route_length=path.length,
        flows=len(chain) - stops,
        stops=stops,
        narrowest_width=width,
        narrowest_at=where,
        scales=(min(scales), max(scales)),
        speeds=(min(speeds), max(speeds)),
        min_clearance=min(clearances) if clearances else None,
        samples=samples,
        worst=min(verdicts, key=lambda v: (v.rate, v.id)) if verdicts else None,
        verdicts=tuple(verdicts),
        unverified=tuple(v.id for v in verdicts if not v.passed),
        rounds=rounds,
        seed=seed,
    )
