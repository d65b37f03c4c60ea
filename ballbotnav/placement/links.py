"""Linking a query to a policy library: the start and stop policies that take the robot from
its start to a station of the library, and from a station to its goal.

A library (:mod:`~ballbotnav.placement.library`) rests the robot at its stations: the goals
of its stop policies.
When no kept domain holds a query's start state, a chain is placed from the start to the
nearest station it can reach (:func:`~ballbotnav.placement.placer.place`, to rest there,
where the library's ways leave from); when no kept stop policy ends at the goal, a chain is
placed from rest at the nearest station to the goal; a link that does not join the library
there (no prepares link between it and a kept domain) is placed to the next station. Each
link is verified as ``place`` verifies (every policy, then whole navigations along it), its
checks cached per policy, and the link itself cached by its end's point, the library, the
map, the robot and the settings: the same start or goal on the same library and robot costs
its placement only once, whatever the query's other end. The links' ids are those of their
placement after ``start.`` or ``goal.``.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.execution.check_settings import DEFAULT_CHECK, DEFAULT_TARGET, CheckSettings
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map, Waypoint
from ballbotnav.planning.plan import Plan, plan_navigation
from ballbotnav.planning.prepares import prepares
from ballbotnav.planning.store import ResultStore

if TYPE_CHECKING:
    from ballbotnav.execution.montecarlo import Engine
    from ballbotnav.planning.roadmap import Roadmap

# The placer (and the simulator it verifies with) is imported where a link is placed: a query
# whose links are all cached loads neither.

__all__ = ["TRIED", "QueryLinks", "link_query", "link_tour", "rest_points"]

logger = logging.getLogger(__name__)

TRIED = 5
"""Stations tried for each end, nearest first."""


@dataclass(frozen=True)
class QueryLinks:
    """The policies that link a query to a library: the start's (empty when a kept domain
    holds the start state) and the goal's (empty when a kept stop policy serves the goal),
    with the station each joins (None for no link)."""

    start: tuple[PolicySpec, ...] = ()
    goal: tuple[PolicySpec, ...] = ()
    start_station: tuple[float, float] | None = None
    goal_station: tuple[float, float] | None = None

    @property
    def policies(self) -> tuple[PolicySpec, ...]:
        """Both links' policies."""
        return self.start + self.goal


def rest_points(plan: Plan) -> np.ndarray:
    """Where the plan's kept stop policies bring the robot to rest, shape (R, 2), sorted."""
    goals = plan.kept_arrays.goal_position[plan.kept_stops]
    tips = {tuple(point) for point in np.round(goals, 6).tolist()}
    return np.array(sorted(tips), dtype=float).reshape(-1, 2)


def link_query(
    world: Map,
    policies: tuple[PolicySpec, ...],
    robot: RobotParams | None = None,
    *,
    speed: float | None = None,
    verify: CheckSettings | None = DEFAULT_CHECK,
    target: float | None = DEFAULT_TARGET,
    engine: Engine | None = None,
    cache: ResultStore | None = None,
    prefix: str = "",
    goal_set: float | None = None,
    served_within: float | None = None,
    plan: Plan | None = None,
    roadmap: Roadmap | Callable[[], Roadmap] | None = None,
    cached_only: bool = False,
) -> QueryLinks | None:
    """The links between the query of ``world`` (its start and goal) and the library
    ``policies``: none where the library already holds the start or serves the goal. The
    links' ids start with ``prefix`` (then ``start.`` or ``goal.``); ``goal_set`` caps the
    goal link's stop's goal set (at a tour's waypoint, where the next leg leaves from rest);
    With ``served_within`` [m], a kept policy of either kind whose goal lies that close to the
    goal serves it (a waypoint to flow through); without, a stop policy within the goal
    tolerance. ``plan`` is :func:`~ballbotnav.planning.plan.plan_navigation`'s plan of
    ``world`` over ``policies``, and ``roadmap`` the roadmap of its free space (or what makes
    it when first needed), when the caller has them (else they are made here, when needed).

    With a ``cache``, each end's link is read from it when it holds the link for this end's
    point, this library, map, robot and settings (a start link whatever the goal, a goal link
    whatever the start), and kept there once placed: a query asked again places nothing.
    With ``cached_only``, nothing is placed: None when some link is not in the cache.

    Raises
    ------
    PlacementError
        When an end is linked to none of the :data:`TRIED` nearest stations (the last
        station's reason).
    """
    robot = robot or RobotParams.default()
    if plan is None:
        plan = plan_navigation(world, policies, robot, store=cache)
    need_start, need_goal = not plan.start_domains, not plan.goal_domains
    if served_within is not None:
        gap = np.linalg.norm(plan.kept_arrays.goal_position - world.goal_position, axis=1)
        need_goal = not bool(np.any(gap <= served_within))
    if not (need_start or need_goal):
        return QueryLinks()
    rests = rest_points(plan)
    kept_ids = set(plan.kept_arrays.ids)  # (the plan's graph would load networkx)
    kept = [d for d in plan.domains if d.id in kept_ids]
    if not len(rests):
        from ballbotnav.placement.placer import PlacementError

        raise PlacementError("no-chain", "the library has no kept stop policy to link to", None)
    lazy = roadmap if callable(roadmap) else _Lazy(world, robot, roadmap)
    settings = {"speed": speed, "verify": verify, "target": target, "engine": engine}
    link = _Link(world, robot, plan, kept, rests, cache, settings, prefix, goal_set)
    ends = [end for end, needed in (("start", need_start), ("goal", need_goal)) if needed]
    try:
        found = {end: link(end, lazy, cached_only) for end in ends}
    except _NotCachedError:
        return None
    start, goal = found.get("start", ((), None)), found.get("goal", ((), None))
    return QueryLinks(start[0], goal[0], start[1], goal[1])


@dataclass
class _Lazy:
    """The roadmap links are placed along, built when a link is first placed (a query whose
    links are all cached needs none)."""

    world: Map
    robot: RobotParams
    roadmap: Roadmap | None = None

    def __call__(self) -> Roadmap:
        if self.roadmap is None:
            self.roadmap = _roadmap(self.world, self.robot)
        return self.roadmap


def _roadmap(world: Map, robot: RobotParams | None) -> Roadmap:
    """The roadmap the links are placed along: of the free space of the robot's disc."""
    from ballbotnav.planning.freespace import free_space
    from ballbotnav.planning.roadmap import build_roadmap

    robot = robot or RobotParams.default()
    return build_roadmap(free_space(world, world.disc_radius(robot)))


def _joins(specs: tuple[PolicySpec, ...], library: list[Domain], end: str) -> bool:
    """Whether the link ``specs`` joins the library's kept domains ``library``: the start
    link's stop prepares one of them, or one of them prepares the goal link's first policy."""
    if end == "start":
        last = Domain.from_policy(specs[-1])
        return any(prepares(last, d) for d in library)
    first = Domain.from_policy(specs[0])
    return any(prepares(d, first) for d in library)


_LINK = "query-link"
"""The kind of result a link is cached as."""


class _NotCachedError(Exception):
    """A link asked for from the cache only is not there."""


@dataclass(frozen=True)
class _Link:
    """Links one end of a query to the library (:meth:`__call__`), read from ``cache`` when
    it holds the link for this end, library, map, robot and settings."""

    world: Map
    robot: RobotParams
    plan: Plan
    library: list[Domain]
    rests: np.ndarray
    cache: ResultStore | None
    settings: dict
    prefix: str
    goal_set: float | None

    def __call__(
        self, end: str, roadmap: Callable[[], Roadmap], cached_only: bool
    ) -> tuple[tuple[PolicySpec, ...], tuple[float, float]]:
        """The link of ``end`` and the station it joins; with ``cached_only``,
        :class:`_NotCachedError` when the cache does not hold it."""
        key = None if self.cache is None else self.cache.key(_LINK, self._fields(end))
        found = _from_result(self.cache.get(key)) if key is not None else None
        if found is not None:
            return found
        if cached_only:
            raise _NotCachedError(end)
        found = self._place(end, roadmap)
        if key is not None:
            specs, station = found
            self.cache.put(key, {"specs": [asdict(p) for p in specs], "station": station})
        return found

    def _fields(self, end: str) -> dict:
        """Everything the link of ``end`` depends on: the library's kept domains, the map's
        field and moving obstacles, the robot, the end's own point (a start link does not
        depend on the goal, nor a goal link on the start) and how the link is placed."""
        world, plan = self.world, self.plan
        point = world.start_state if end == "start" else world.goal_position
        stops = hashlib.sha256(np.asarray(plan.kept_stops, dtype=bool).tobytes()).hexdigest()
        moving = [
            (o.id, o.kind, o.core.wkb_hex, o.inflation, o.velocity) for o in world.moving_obstacles
        ]
        return {
            "library": plan.kept_arrays.digest,
            "stops": stops,
            "field": world.field.digest,
            "moving": moving,
            "radius": world.disc_radius(self.robot),
            "tolerance": world.goal_tolerance,
            "robot": self.robot,
            "end": end,
            "point": np.asarray(point, dtype=float),
            "settings": {k: v for k, v in self.settings.items() if k != "engine"},
            "prefix": self.prefix,
            "goal_set": self.goal_set,
        }

    def _place(
        self, end: str, roadmap: Callable[[], Roadmap]
    ) -> tuple[tuple[PolicySpec, ...], tuple[float, float]]:
        """The link of ``end`` (``start``: from the start to a station; ``goal``: from rest at
        a station to the goal), to the nearest station it can be placed to."""
        from ballbotnav.placement.chain import STATION_SET
        from ballbotnav.placement.placer import PlacementError, goal_room, place

        world, robot = self.world, self.robot
        point = world.start_position if end == "start" else world.goal_position
        blocked = goal_room(world, world.disc_radius(robot)) if end == "goal" else None
        if blocked is not None:  # whatever the station: none is tried
            raise blocked
        order = np.argsort(np.linalg.norm(self.rests - point, axis=1), kind="stable")[:TRIED]
        last: PlacementError | None = None
        for k in order.tolist():
            station = self.rests[k]
            if end == "start":  # to rest at the station, in a goal set every way out holds
                query, held, leave = replace(world, goal_position=station), STATION_SET, False
            else:
                query = replace(world, start_position=station, start_velocity=np.zeros(2))
                held, leave = self.goal_set, True
            try:
                placement = place(
                    query,
                    robot,
                    cache=self.cache,
                    roadmap=roadmap(),
                    goal_set=held,
                    from_stop=leave,
                    **self.settings,
                )
            except PlacementError as exc:
                logger.info("%s link to station (%.2f, %.2f): %s", end, *station, exc)
                last = exc
                continue
            specs = tuple(replace(p, id=f"{self.prefix}{end}.{p.id}") for p in placement.policies)
            if not _joins(specs, self.library, end):
                logger.info(
                    "%s link to station (%.2f, %.2f): does not join the library", end, *station
                )
                last = PlacementError(
                    "no-chain",
                    f"the link to the station ({station[0]:.2f}, {station[1]:.2f}) does not "
                    "join the library there (no prepares link between them)",
                    (float(station[0]), float(station[1])),
                )
                continue
            return specs, (float(station[0]), float(station[1]))
        assert last is not None
        raise PlacementError(
            last.reason,
            f"the {end} is linked to none of the {len(order)} nearest stations of the library "
            f"(the last: {last})",
            last.where,
        )


def _from_result(result: Any) -> tuple[tuple[PolicySpec, ...], tuple[float, float]] | None:
    """A cached link (its policies and station), or None when ``result`` is not one."""
    try:
        specs = tuple(
            PolicySpec(
                id=str(p["id"]),
                kind=str(p["kind"]),
                goal=(float(p["goal"][0]), float(p["goal"][1])),
                heading=float(p["heading"]),
                speed=float(p["speed"]),
                ellipsoid=tuple(float(v) for v in p["ellipsoid"]),
                cone_length=float(p["cone_length"]),
                outer_scale=float(p["outer_scale"]),
                goal_set=(float(p["goal_set"][0]), float(p["goal_set"][1])),
            )
            for p in result["specs"]
        )
        station = (float(result["station"][0]), float(result["station"][1]))
    except (KeyError, TypeError, ValueError, IndexError, OverflowError):
        return None
    if not specs or not all(_sound(p) for p in specs) or not np.isfinite(station).all():
        return None
    return specs, station


def _sound(spec: PolicySpec) -> bool:
    """Whether a cached policy is one placement could have made: a known kind, finite
    numbers, positive sizes and an outer scale of at least 1."""
    sizes = (*spec.ellipsoid, spec.cone_length, *spec.goal_set)
    numbers = (*spec.goal, spec.heading, spec.speed, *sizes, spec.outer_scale)
    return (
        spec.kind in ("stop", "flow")
        and len(spec.ellipsoid) == 4
        and bool(np.isfinite(numbers).all())
        and min(sizes) > 0.0
        and spec.outer_scale >= 1.0
        and spec.speed >= 0.0
    )


def link_tour(
    world: Map,
    policies: tuple[PolicySpec, ...],
    robot: RobotParams | None = None,
    plan: Plan | None = None,
    **options,
) -> QueryLinks | None:
    """The links of a tour (``world.waypoints``, then the goal) to the library ``policies``:
    each leg linked as a query (:func:`link_query`, ``options`` passed on) from the end of
    the leg before (at rest) to its waypoint, its links' ids starting ``leg<k>.``. A waypoint
    to flow through that no kept policy passes within
    :data:`~ballbotnav.geometry.world.PASS_TOLERANCE` of is linked with a stop: the robot
    comes to rest there. Without waypoints, :func:`link_query`'s links (given ``plan``, the
    plan of ``world`` over ``policies``, if made already). With ``cached_only``
    (:func:`link_query`'s), None when some leg's link is not in the cache."""
    if not world.waypoints:
        return link_query(world, policies, robot, plan=plan, **options)
    from ballbotnav.placement.chain import STATION_SET

    legs = [*world.waypoints, Waypoint(tuple(world.goal_position), stop=True)]
    start, velocity = world.start_position, world.start_velocity
    roadmap = _Lazy(world, robot or RobotParams.default())  # one for every leg, if any
    found: list[QueryLinks] = []
    for k, point in enumerate(legs, start=1):
        leg = replace(
            world,
            start_position=np.asarray(start, dtype=float),
            start_velocity=np.asarray(velocity, dtype=float),
            goal_position=np.asarray(point.position, dtype=float),
            waypoints=(),
        )
        last = k == len(legs)
        links = link_query(
            leg,
            policies,
            robot,
            prefix=f"leg{k}.",
            goal_set=None if last else STATION_SET,
            served_within=point.tolerance,
            roadmap=roadmap,
            **options,
        )
        if links is None:  # cached_only, and a leg's link is not cached
            return None
        found.append(links)
        start, velocity = point.position, (0.0, 0.0)
    return QueryLinks(
        tuple(p for links in found for p in links.start),
        tuple(p for links in found for p in links.goal),
        found[0].start_station,
        found[-1].goal_station,
    )
