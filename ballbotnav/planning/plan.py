"""Planning the sequence of control policies: A* over the prepares graph (paper Sec. IV-D, V).

:func:`plan_sequence` is the graph search; :func:`plan_navigation` is the whole planning
call behind ``ballbotnav plan`` (and ``simulate``): build the domains, filter them against
the map, build the prepares graph, find the start and goal domains and search. It returns a
:class:`Plan` that says why when there is no plan. :func:`check_plan` derives the per-policy
diagnosis of ``ballbotnav check-domains``.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import NoPlanError
from ballbotnav.geometry.domains import Domain, DomainArrays
from ballbotnav.geometry.obstacle_field import FootprintCheck
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map
from ballbotnav.planning.astar import plan_sequence_arrays
from ballbotnav.planning.prepares import (
    Links,
    Screening,
    links_graph,
    removed_mask,
    screened_links,
    screening_row,
    screenings,
)
from ballbotnav.planning.store import ResultStore

if TYPE_CHECKING:
    import networkx as nx

__all__ = ["DomainCheck", "Plan", "check_plan", "plan_navigation"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class Plan:
    """The result of :func:`plan_navigation`.

    Attributes
    ----------
    map : Map
    robot_radius : float
        The radius used for collision filtering [m].
    start_domains, goal_domains : tuple of str
        Kept domains whose D contains the start state; kept stop policies whose goal lies
        within the goal tolerance (file order).
    path : tuple of str
        Policy ids in execution order (empty without a plan).
    cost : float or None
        Entry cost (start to the first goal) plus the edge weights along the path [m].
    step_costs : tuple of float
        The cost of each step of the path: from the start to the first goal, then the
        weight of each edge [m] (empty without a plan).
    reason : str or None
        None with a plan, else ``start-not-covered``, ``goal-not-covered`` or ``no-path``.
    message : str or None
        The reason in words.
    ids : tuple of str
        Every policy's id, in file order.
    fences : tuple of int
        For a tour (:func:`~ballbotnav.planning.tour.plan_tour`): the positions along
        ``path`` of the policies that visit its waypoints, in order; empty otherwise.

    The policies' :attr:`domains`, their :attr:`screening` and the prepares :attr:`graph`
    are made when first asked for: planning itself works on arrays (10^5 policies would
    otherwise cost 10^5 objects of each kind that a command may never read).
    """

    map: Map
    robot_radius: float
    start_domains: tuple[str, ...]
    goal_domains: tuple[str, ...]
    path: tuple[str, ...]
    cost: float | None
    step_costs: tuple[float, ...]
    reason: str | None
    message: str | None
    _policies: tuple[PolicySpec | Domain, ...] = field(repr=False)
    _arrays: DomainArrays = field(repr=False)
    _kinds: tuple[str, ...] = field(repr=False)
    _check: FootprintCheck = field(repr=False)
    _kept: NDArray[np.intp] = field(repr=False)
    _links: Links = field(repr=False)
    fences: tuple[int, ...] = ()

    @property
    def success(self) -> bool:
        """Whether a sequence was found."""
        return self.reason is None

    @property
    def ids(self) -> tuple[str, ...]:
        """Every policy's id, in file order."""
        return self._arrays.ids

    @cached_property
    def domains(self) -> tuple[Domain, ...]:
        """Every policy's domain, in file order (removed ones included)."""
        return tuple(p if isinstance(p, Domain) else Domain.from_policy(p) for p in self._policies)

    @cached_property
    def screening(self) -> tuple[Screening, ...]:
        """The collision check of each domain, in file order."""
        return tuple(screenings(self.ids, self._check, self.robot_radius))

    @cached_property
    def graph(self) -> nx.DiGraph:
        """The prepares graph of the kept domains (:func:`prepares_graph`'s)."""
        kept = self._kept.tolist()
        return links_graph(
            [self.ids[k] for k in kept],
            [self._kinds[k] for k in kept],
            self._arrays.goal_position[self._kept],
            self._links,
        )

    @cached_property
    def removed(self) -> tuple[str, ...]:
        """Ids of the removed domains, sorted."""
        return tuple(sorted(self.ids[k] for k in np.flatnonzero(self._removed).tolist()))

    @cached_property
    def _removed(self) -> NDArray[np.bool_]:
        return removed_mask(self._check)

    @property
    def kept(self) -> int:
        """How many domains were kept (the nodes of the prepares graph)."""
        return len(self._kept)

    @cached_property
    def kept_arrays(self) -> DomainArrays:
        """The kept domains as arrays, in file order: the rows :attr:`links` index."""
        return self._arrays.take(self._kept)

    @cached_property
    def kept_stops(self) -> NDArray[np.bool_]:
        """Which of :attr:`kept_arrays` are stop policies."""
        return np.array([self._kinds[k] == "stop" for k in self._kept.tolist()], dtype=bool)

    @property
    def links(self) -> Links:
        """The prepares links among :attr:`kept_arrays` (rows), sorted by source."""
        return self._links

    def screening_of(self, policy_id: str) -> Screening:
        """The collision check of one policy's domain (KeyError if none)."""
        return screening_row(policy_id, self._check, self._rows[policy_id], self.robot_radius)

    def domain(self, policy_id: str) -> Domain:
        """The domain of the policy with this id (KeyError if none)."""
        return self._by_id[policy_id]

    @property
    def sequence(self) -> tuple[Domain, ...]:
        """The domains of the path, in execution order."""
        return tuple(self._by_id[p] for p in self.path)

    @cached_property
    def _by_id(self) -> dict[str, Domain]:
        return {d.id: d for d in self.domains}

    @cached_property
    def _rows(self) -> dict[str, int]:
        return {pid: k for k, pid in enumerate(self.ids)}

    def no_plan_error(self) -> NoPlanError:
        """The :class:`NoPlanError` that says why there is no plan (ValueError if there is)."""
        if self.reason is None:
            raise ValueError("the plan succeeded")
        return NoPlanError(self.reason, f"no plan: {self.message}")

    def removed_by(self) -> dict[str, list[str]]:
        """Per obstacle (a named one, or a kind of occupancy-grid cells) that removes
        domains, the removed ids it touches (sorted); the map's obstacles in map order,
        then the others by name."""
        by: dict[str, list[str]] = {}
        for pid in self.removed:
            for name in self._check.touches[self._rows[pid]]:
                by.setdefault(name, []).append(pid)
        order = {o.id: k for k, o in enumerate(self.map.obstacles)}
        return {n: by[n] for n in sorted(by, key=lambda n: (order.get(n, len(order)), n))}

    @property
    def out_of_bounds(self) -> list[str]:
        """The removed ids whose grown outer footprint leaves the bounds, sorted."""
        return [p for p in self.removed if not self._check.in_bounds[self._rows[p]]]

    def to_document(
        self,
        map_path: str,
        policies_path: str,
        *,
        certificate: Mapping[str, Any] | None = None,
        graph: bool = False,
    ) -> dict[str, Any]:
        """The ``plan.json`` document (``schemas/plan.schema.json``).

        ``certificate``: when a Monte Carlo check of the sequence was run, its certificate
        (:meth:`ballbotnav.execution.convergence.SequenceCertificate.to_document`), a lower
        bound on the probability that every policy of the path converges. ``graph``: add
        the prepares graph, its nodes ``[id, type, x, y]`` and edges ``[from, to, weight]``.
        """
        document = {
            "map": map_path,
            "policies": policies_path,
            "robot_radius": self.robot_radius,
            "start": [float(v) for v in self.map.start_position],
            "start_velocity": [float(v) for v in self.map.start_velocity],
            "goal": [float(v) for v in self.map.goal_position],
            "goal_tolerance": float(self.map.goal_tolerance),
            "path": list(self.path),
            "cost": self.cost,
            "step_costs": list(self.step_costs),
            "reason": self.reason,
            "message": self.message,
            "start_domains": list(self.start_domains),
            "goal_domains": list(self.goal_domains),
            "domains": len(self.ids),
            "kept": self.kept,
            "removed": list(self.removed),
            "removed_by": self.removed_by(),
            "out_of_bounds": self.out_of_bounds,
        }
        if graph:
            document["graph"] = self._graph_document()
        if certificate is not None:
            document["certificate"] = dict(certificate)
        return document

    def _graph_document(self) -> dict[str, list[list[Any]]]:
        kept = self._kept.tolist()
        ids = [self.ids[k] for k in kept]
        goals = self._arrays.goal_position[self._kept].tolist()
        links = self._links
        return {
            "nodes": [[ids[n], self._kinds[k], *goals[n]] for n, k in enumerate(kept)],
            "edges": [
                [ids[a], ids[b], w]
                for a, b, w in zip(
                    links.source.tolist(), links.target.tolist(), links.weight.tolist(), strict=True
                )
            ],
        }


def _point(p: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"


def _removed_note(ids: Sequence[str], plan_check: Callable[[str], Screening]) -> str:
    if not ids:
        return ""
    causes = []
    for pid in ids:
        s = plan_check(pid)
        why = [f"obstacle {', '.join(s.collides)}"] if s.collides else []
        why += [] if s.in_bounds else ["the bounds"]
        causes.append(f"{pid} (hits {' and '.join(why)})")
    return "; removed domains that would: " + ", ".join(causes)


def policy_arrays(
    policies: tuple[PolicySpec | Domain, ...],
) -> tuple[DomainArrays, tuple[str, ...]]:
    """The policies' domains as arrays, and their kinds (without making a :class:`Domain`
    of a :class:`PolicySpec`)."""
    if all(type(p) is PolicySpec for p in policies):
        return DomainArrays.from_specs(policies), tuple(p.kind for p in policies)
    domains = [p if isinstance(p, Domain) else Domain.from_policy(p) for p in policies]
    return DomainArrays.from_domains(domains), tuple(d.kind for d in domains)


def plan_navigation(
    world: Map,
    policies: Sequence[PolicySpec | Domain],
    robot: RobotParams | None = None,
    *,
    store: ResultStore | None = None,
    base: int | None = None,
) -> Plan:
    """Plan the sequence of policies from the map's start state to its goal (Sec. IV-D, V).

    Domains whose outer footprint, grown by the robot radius (the map's ``robot_radius``,
    else the robot's body radius), touches an obstacle or leaves the bounds are removed; A*
    runs over the prepares graph of the rest, entering a start domain at the cost of the
    distance from the start to its goal, with edge weights the distances between goals and
    the distance to the map goal (less the goal tolerance, to stay admissible) as heuristic.

    With a ``store`` the screening and the prepares links are read from it when it holds
    them for these domains on this map, and kept there otherwise
    (:func:`~ballbotnav.planning.prepares.screened_links`; ``base``: the first ``base``
    policies are a library kept as a set of its own, the rest the links of this query): the
    same plan, without recomputing them.

    Never raises for a missing plan: :attr:`Plan.reason` says what failed.
    """
    clock = time.perf_counter()
    inputs = tuple(policies)
    robot = robot or RobotParams.default()
    radius = world.disc_radius(robot)
    arrays, kinds = policy_arrays(inputs)
    check, kept, links = screened_links(arrays, world, radius, store, base)
    near = arrays.take(kept)
    clock = _log_time("screen and graph", clock)
    logger.info(
        "prepares graph: %d nodes, %d edges (%d candidate pairs)",
        len(near),
        len(links.source),
        links.candidates,
    )
    covers, goal_near = _terminals(arrays, kinds, world)
    start_domains = [arrays.ids[k] for k in np.flatnonzero(covers).tolist()]
    goal_domains = [arrays.ids[k] for k in np.flatnonzero(goal_near).tolist()]
    positions = near.goal_position.tolist()
    start = {
        n: _distance(world.start_position, positions[n])
        for n in np.flatnonzero(covers[kept]).tolist()
    }
    goal_rows = np.flatnonzero(goal_near[kept]).tolist()
    goal = world.goal_position
    tolerance = world.goal_tolerance

    def heuristic(node: int) -> float:
        return max(0.0, _distance(positions[node], goal) - tolerance)

    path: tuple[str, ...] = ()
    cost: float | None = None
    steps: tuple[float, ...] = ()
    reason = message = None
    try:
        route = plan_sequence_arrays(
            np.searchsorted(links.source, np.arange(len(near) + 1)).tolist(),
            links.target.tolist(),
            links.weight.tolist(),
            start,
            goal_rows,
            heuristic=heuristic,
        )
        path, cost, steps = tuple(near.ids[n] for n in route.path), route.cost, route.steps
        logger.info("plan: %s (cost %.3f m)", " -> ".join(path), cost)
    except NoPlanError as exc:
        reason = exc.reason
        message = _no_plan_message(
            reason,
            world,
            check,
            radius,
            arrays.ids,
            [near.ids[n] for n in start],
            [near.ids[n] for n in goal_rows],
            start_domains,
            goal_domains,
        )
    _log_time("search", clock)
    return Plan(
        map=world,
        robot_radius=radius,
        start_domains=tuple(near.ids[n] for n in start),
        goal_domains=tuple(near.ids[n] for n in goal_rows),
        path=path,
        cost=cost,
        step_costs=steps,
        reason=reason,
        message=message,
        _policies=inputs,
        _arrays=arrays,
        _kinds=kinds,
        _check=check,
        _kept=kept,
        _links=links,
    )


def _no_plan_message(
    reason: str,
    world: Map,
    check: FootprintCheck,
    radius: float,
    ids: Sequence[str],
    start_ids: Sequence[str],
    goal_ids: Sequence[str],
    start_domains: Sequence[str],
    goal_domains: Sequence[str],
) -> str:
    """Why there is no plan, in words: ``start_ids`` and ``goal_ids`` are the kept start and
    goal domains, ``start_domains`` and ``goal_domains`` every domain (kept or removed) that
    holds the start or serves the goal, so that the removed ones are named with what removed
    them."""
    rows = {pid: k for k, pid in enumerate(ids)}

    def screen(pid: str) -> Screening:
        return screening_row(pid, check, rows[pid], radius)

    if reason == "start-not-covered":
        removed = [p for p in start_domains if p not in set(start_ids)]
        return f"no kept domain contains the start state {_point(world.start_state)}" + (
            _removed_note(removed, screen)
        )
    if reason == "goal-not-covered":
        removed = [p for p in goal_domains if p not in set(goal_ids)]
        return (
            f"no kept stop policy has its goal within {world.goal_tolerance:g} m of the goal "
            f"{_point(world.goal_position)}" + _removed_note(removed, screen)
        )
    return (
        f"no chain of prepares links leads from a start domain ({', '.join(start_ids)}) to a "
        f"goal domain ({', '.join(goal_ids)})"
    )


def _log_time(phase: str, since: float) -> float:
    """Log how long a phase took (``time: PHASE S s``, at debug level); the time now."""
    now = time.perf_counter()
    logger.debug("time: %s %.3f s", phase, now - since)
    return now


def _distance(a: Sequence[float], b: Sequence[float]) -> float:
    return math.hypot(float(a[0]) - float(b[0]), float(a[1]) - float(b[1]))


def _terminals(
    arrays: DomainArrays, kinds: Sequence[str], world: Map
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Which domains (kept or not) contain the start state, and which are goal stop
    policies (within the goal tolerance of the goal)."""
    if not len(arrays):
        return np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)
    covers = arrays.contains(world.start_state)
    near = np.linalg.norm(arrays.goal_position - world.goal_position, axis=1)
    stop = np.array([k == "stop" for k in kinds], dtype=bool)
    return covers, stop & (near <= world.goal_tolerance)


@dataclass(frozen=True)
class DomainCheck:
    """The static diagnosis of one policy (``ballbotnav check-domains``).

    ``prepares`` and ``prepared_by`` count out- and in-links in the prepares graph;
    ``reachable``: some start domain leads to it; ``reaches_goal``: it leads to a goal
    domain. A kept domain that is not both is useless for this start and goal.
    """

    id: str
    kind: str
    removed: bool
    collides: tuple[str, ...]
    in_bounds: bool
    clearance: float | None
    prepares: int
    prepared_by: int
    reachable: bool
    reaches_goal: bool

    @property
    def useless(self) -> bool:
        """Kept, but on no chain from the start to the goal."""
        return not self.removed and not (self.reachable and self.reaches_goal)

    def to_document(self) -> dict[str, Any]:
        """This row as in ``schemas/check.schema.json``."""
        return {
            "id": self.id,
            "type": self.kind,
            "removed": self.removed,
            "collides": list(self.collides),
            "in_bounds": self.in_bounds,
            "clearance": self.clearance,
            "prepares": self.prepares,
            "prepared_by": self.prepared_by,
            "reachable": self.reachable,
            "reaches_goal": self.reaches_goal,
        }


def _closure(graph: nx.DiGraph, sources: Iterable[str]) -> set[str]:
    sources = list(sources)
    if not sources:
        return set()
    import networkx as nx

    return {n for layer in nx.bfs_layers(graph, sources) for n in layer}


def check_plan(plan: Plan) -> list[DomainCheck]:
    """Per-policy diagnosis of a plan's domains, in file order."""
    graph = plan.graph
    reachable = _closure(graph, plan.start_domains)
    reaches_goal = _closure(graph.reverse(copy=False), plan.goal_domains)
    rows = []
    for domain, screen in zip(plan.domains, plan.screening, strict=True):
        kept = domain.id in graph
        rows.append(
            DomainCheck(
                id=domain.id,
                kind=domain.kind,
                removed=screen.removed,
                collides=screen.collides,
                in_bounds=screen.in_bounds,
                clearance=screen.clearance,
                prepares=graph.out_degree(domain.id) if kept else 0,
                prepared_by=graph.in_degree(domain.id) if kept else 0,
                reachable=domain.id in reachable,
                reaches_goal=domain.id in reaches_goal,
            )
        )
    return rows
