"""A policy library over the whole map (``ballbotnav place --cover``): placed and verified once,
then queried for any start and goal.

After Nagarajan, Kantor and Hollis, "Integrated motion planning and control for graceful
balancing mobile robots" (IJRR 32(9-10), 2013), which instantiates motion policies over the
whole map and searches them for each goal. Here the library rests the robot at *stations*
(:mod:`.stations`: the junctions and dead ends of the free space's medial axis) and flows it
along every *way* between two stations, in both directions: each directed way is a chain of
:mod:`.chain` from rest at one station to the stop policy at the other, so every stop at a
station prepares every chain leaving it and the prepares graph has the cycles and
alternatives of the map's corridors (where a flow of one way also prepares a flow of the
next, the graph finds that link too and the robot need not stop).

The library is verified as :func:`~ballbotnav.placement.placer.place` verifies a chain, with
``check-domains``' defaults (:func:`~ballbotnav.execution.verification.verify_policies`): a
way whose policies fail is placed again with smaller shapes there, a bounded number of
rounds, and a way that still fails is left out (the report names it). Results are cached per
policy, so a library placed again after an edit re-runs only the policies that changed. The
file is a policy-placement file (``library: true``), read by every command; queries link
their start and goal to it (:mod:`.links`).
"""

from __future__ import annotations

import contextlib
import logging
from dataclasses import dataclass, field, replace

import networkx as nx
import numpy as np

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.execution.convergence import CheckSettings
from ballbotnav.execution.montecarlo import Engine, InProcessEngine, ResultStore
from ballbotnav.execution.verification import Verification, verify_policies
from ballbotnav.geometry.domains import Domain, DomainArrays
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map
from ballbotnav.placement.chain import STATION_SET, ChainSearch, Link, NoChainError
from ballbotnav.placement.placer import (
    DEFAULT_CHECK,
    DEFAULT_SPEED,
    END_SPARE,
    ROUNDS,
    SPARE,
    PlacementError,
    need_clearance,
    route_along,
    smaller_floors,
)
from ballbotnav.placement.report import LibraryReport
from ballbotnav.placement.stations import Stations, StationWay, stations
from ballbotnav.placement.text import library_yaml
from ballbotnav.planning.freespace import FreeSpace, free_space
from ballbotnav.planning.prepares import Links, prepares, screened_links, screenings
from ballbotnav.planning.roadmap import Roadmap, build_roadmap

__all__ = ["Library", "place_library"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class Library:
    """The result of :func:`place_library`: the policies, the report, the stations and the
    roadmap they were placed on."""

    policies: tuple[PolicySpec, ...]
    report: LibraryReport
    stations: Stations
    roadmap: Roadmap
    chains: dict[str, tuple[Link, ...]] = field(default_factory=dict)

    def to_yaml(self) -> str:
        """The policy-placement file (``library: true``), its header the report."""
        return library_yaml(self.policies, self.report)


@dataclass(frozen=True)
class _Leg:
    """A directed way: its name (the prefix of its policies' ids), its ends and route."""

    name: str
    way: StationWay
    way_start: int
    way_goal: int
    start: np.ndarray
    goal: np.ndarray
    points: np.ndarray


def _legs(found: Stations) -> list[_Leg]:
    """Both directions of every way, named ``S<a>-S<b>`` (a letter after it for a second way
    between the same stations)."""
    positions = found.positions
    legs: list[_Leg] = []
    seen: dict[tuple[int, int], int] = {}
    for way in found.ways:
        for a, b, points in ((way.a, way.b, way.points), (way.b, way.a, way.points[::-1])):
            n = seen.get((a, b), 0)
            seen[(a, b)] = n + 1
            suffix = "" if n == 0 else chr(ord("a") + n)
            legs.append(_Leg(f"S{a}-S{b}{suffix}", way, a, b, positions[a], positions[b], points))
    return legs


FITTED_SETS = (0.015, 0.01, 0.007, 0.005)
"""Goal-set half-widths [m, m/s] tried, largest first, for a stop into a station whose ways
out do not all hold its :data:`~ballbotnav.placement.chain.STATION_SET` goal set (near a wall
the only way out may begin with an end shape)."""


@dataclass
class _Ways:
    """The ways of a library being placed: their chains by name (the legs placed), why the
    others are left out, and the floors each way's chain is placed with (smaller shapes where
    its policies failed verification)."""

    world: Map
    space: FreeSpace
    top: float
    legs: list[_Leg]
    chains: dict[str, tuple[Link, ...]] = field(default_factory=dict)
    why: dict[str, str] = field(default_factory=dict)
    floors: dict[str, list] = field(default_factory=dict)

    def place(self, leg: _Leg) -> tuple[Link, ...]:
        """The chain along ``leg`` from rest at its start to rest at its goal, its ids
        ``<leg>.01``..., with the leg's floors (NoChainError when none is placed)."""
        ends = replace(
            self.world,
            start_position=leg.start,
            start_velocity=np.zeros(2),
            goal_position=leg.goal,
        )
        route = route_along(self.space, leg.points, self.top)
        floors = self.floors.setdefault(leg.name, [])
        search = ChainSearch(
            ends, route, self.space.radius, SPARE, END_SPARE, self.top, floors, STATION_SET, True
        )
        named = []
        for k, link in enumerate(search.run(), start=1):
            spec = replace(link.spec, id=f"{leg.name}.{k:02d}")
            named.append(replace(link, spec=spec, domain=Domain.from_policy(spec)))
        return tuple(named)

    def place_all(self) -> None:
        """Place every leg (the ones that cannot be placed go in :attr:`why`), then fit the
        stations."""
        for leg in self.legs:
            try:
                self.chains[leg.name] = self.place(leg)
            except NoChainError as exc:
                self.why[leg.name] = (
                    f"no chain placed beyond {exc.s:.2f} m of its {leg.way.length:.2f} m"
                )
        logger.info("library: %d of %d ways placed", len(self.chains), len(self.legs))
        self.fit_stations()

    def verify(
        self, robot: RobotParams, settings: CheckSettings, engine: Engine, cache: ResultStore | None
    ) -> tuple[Verification, int]:
        """Verify every chain's policies, placing the chains with failures again with smaller
        shapes there (at most :data:`~ballbotnav.placement.placer.ROUNDS` rounds); chains
        that still fail are dropped (:attr:`why` says how). The verification of the chains
        kept, and the rounds run."""
        by_name = {leg.name: leg for leg in self.legs}
        rounds = 0
        checks: dict = {}
        pending = dict(self.chains)
        while pending and rounds < ROUNDS:
            rounds += 1
            domains = [link.domain for links in pending.values() for link in links]
            checks.update(verify_policies(robot, domains, settings, engine=engine, cache=cache).mc)
            failed = [n for n, links in pending.items() if _fails(links, checks)]
            pending = {}
            for name in failed:
                more = smaller_floors(list(self.chains[name]), Verification(settings, checks, None))
                if not more or rounds == ROUNDS:
                    continue
                self.floors[name] += more
                with contextlib.suppress(NoChainError):  # no smaller shapes fit: it stays failed
                    pending[name] = self.chains[name] = self.place(by_name[name])
            # A way placed again may leave its station with a smaller first policy.
            pending |= {n: self.chains[n] for n in self.fit_stations()}
        for name in [n for n, links in self.chains.items() if _fails(links, checks)]:
            weak = [
                checks[link.spec.id]
                for link in self.chains.pop(name)
                if checks[link.spec.id].verdict != "verified"
            ]
            self.why[name] = "not verified: " + ", ".join(
                f"{c.id} {c.verdict} ({c.converged}/{c.samples}, lower bound {c.lower:.3f})"
                for c in weak
            )
        kept = {
            link.spec.id: checks[link.spec.id] for links in self.chains.values() for link in links
        }
        return Verification(settings, kept, None), rounds

    def fit_stations(self) -> set[str]:
        """Shrink the goal set of each way's stop, where needed, until the first policy of
        every way out of its station holds it (:data:`FITTED_SETS`; left as it is when none
        does). The names of the ways changed."""
        ends = {leg.name: leg for leg in self.legs}
        changed = set()
        for name, chain in self.chains.items():
            leaving = [
                c[0].domain
                for n, c in self.chains.items()
                if ends[n].way_start == ends[name].way_goal
            ]
            stop = chain[-1]
            if all(prepares(stop.domain, first) for first in leaving):
                continue
            for eps in FITTED_SETS:
                if eps >= min(stop.spec.goal_set):
                    continue
                spec = replace(stop.spec, goal_set=(eps, eps))
                domain = Domain.from_policy(spec)
                if all(prepares(domain, first) for first in leaving):
                    self.chains[name] = (*chain[:-1], replace(stop, spec=spec, domain=domain))
                    changed.add(name)
                    break
        return changed


def place_library(
    world: Map,
    robot: RobotParams | None = None,
    *,
    speed: float | None = None,
    verify: CheckSettings | None = DEFAULT_CHECK,
    engine: Engine | None = None,
    cache: ResultStore | None = None,
) -> Library:
    """Place a verified policy library over the whole free space of ``world`` (its start and
    goal, if any, are not used).

    Parameters
    ----------
    world : Map
    robot : RobotParams, optional
        The robot (default: the CMU ballbot).
    speed : float, optional
        Exit speed of the full-size flow policies [m/s] (default
        :data:`~ballbotnav.placement.placer.DEFAULT_SPEED`).
    verify : CheckSettings or None
        How every policy is checked (default: ``check-domains --samples auto``'s); None: not
        checked.
    engine, cache
        Where the checks run and the results they reuse.

    Raises
    ------
    PlacementError
        When the free space has no way between two stations wide enough, or no way could be
        placed and verified.
    """
    robot = robot or RobotParams.default()
    top = DEFAULT_SPEED if speed is None else float(speed)
    if not top > 0.0:
        raise ValueError("speed must be > 0")
    space = free_space(world, world.disc_radius(robot))
    roadmap = build_roadmap(space)
    found = stations(roadmap, need_clearance(top))
    legs = _legs(found)
    if not legs:
        raise PlacementError(
            "too-narrow",
            "the free space has no corridor the narrowest domain fits (it needs "
            f"{need_clearance(top):.2f} m of clearance on each side of the robot's disc) "
            "between two of its junctions or dead ends",
            None,
            space=space,
            roadmap=roadmap,
        )
    ways = _Ways(world, space, top, legs)
    ways.place_all()
    verification, rounds = None, 0
    if verify is not None:
        verification, rounds = ways.verify(robot, verify, engine or InProcessEngine(), cache)
    chains, why = ways.chains, ways.why
    if not chains:
        raise PlacementError(
            "no-chain",
            "no way between two stations could be placed: "
            + "; ".join(f"{name}: {text}" for name, text in sorted(why.items())),
            None,
            space=space,
            roadmap=roadmap,
        )
    ordered = {leg.name: chains[leg.name] for leg in legs if leg.name in chains}
    specs = tuple(link.spec for chain in ordered.values() for link in chain)
    report = _report(world, space, found, legs, ordered, why, verification, rounds, cache)
    return Library(specs, report, found, roadmap, ordered)


def _fails(links, checks) -> bool:
    return any(checks[link.spec.id].verdict != "verified" for link in links)


def _report(world, space, found, legs, chains, why, verification, rounds, store) -> LibraryReport:
    """The library's report. Its screening and prepares links are those of the file the
    library is written as (its policies in file order), made through ``store``: the first
    query on the library reads them from it."""
    links = [link for chain in chains.values() for link in chain]
    arrays = DomainArrays.from_domains([k.domain for k in links])
    check, kept, joined = screened_links(arrays, world, space.radius, store)
    clearances = [s.clearance for s in screenings(arrays.ids, check, space.radius)]
    clearances = [c for c in clearances if c is not None]
    stops = sum(k.spec.kind == "stop" for k in links)
    length = sum(leg.way.length for leg in legs if leg.name in chains)
    return LibraryReport(
        map_name=world.name,
        robot_radius=space.radius,
        stations=len(found.stations),
        ways=len(legs),
        placed=len(chains),
        left_out=tuple(f"{name}: {why[name]}" for name in sorted(why)),
        flows=len(links) - stops,
        stops=stops,
        length=float(length),
        min_clearance=min(clearances) if clearances else None,
        connected=_connected(found, chains, legs, [arrays.ids[k] for k in kept], joined),
        verification=verification,
        rounds=rounds,
    )


def _connected(
    found: Stations,
    chains: dict[str, tuple[Link, ...]],
    legs: list[_Leg],
    kept: list[str],
    joined: Links,
) -> int:
    """The most stations of which each reaches every other through the prepares graph of the
    ``kept`` policies (``joined``: links between their rows): from the first policy of a way
    leaving one, to the stop of a way ending at the other."""
    if not kept:
        return 0
    graph = nx.DiGraph()
    graph.add_nodes_from(range(len(kept)))
    graph.add_edges_from(zip(joined.source.tolist(), joined.target.tolist(), strict=True))
    row = {pid: k for k, pid in enumerate(kept)}
    ends = {leg.name: leg for leg in legs}
    leaving: dict[int, list[int]] = {}
    arriving: dict[int, int] = {}
    for name, chain in chains.items():
        first, last = row.get(chain[0].spec.id), row.get(chain[-1].spec.id)
        if first is not None:
            leaving.setdefault(ends[name].way_start, []).append(first)
        if last is not None:
            arriving[last] = ends[name].way_goal
    stations_graph = nx.DiGraph()
    stations_graph.add_nodes_from(range(len(found.stations)))
    for a, firsts in leaving.items():
        reached = set(firsts).union(*(nx.descendants(graph, k) for k in firsts))
        stations_graph.add_edges_from((a, arriving[k]) for k in reached if k in arriving)
    return max(len(c) for c in nx.strongly_connected_components(stations_graph))
