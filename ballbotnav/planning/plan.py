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
from collections.abc import Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import networkx as nx
import numpy as np

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import NoPlanError
from ballbotnav.geometry.domains import Domain, DomainArrays
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map
from ballbotnav.planning.astar import plan_sequence
from ballbotnav.planning.prepares import Screening, prepares_graph, screen_domains

__all__ = ["DomainCheck", "Plan", "check_plan", "plan_navigation"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class Plan:
    """The result of :func:`plan_navigation`.

    Attributes
    ----------
    map : Map
    domains : tuple of Domain
        Every policy's domain, in file order (removed ones included).
    screening : tuple of Screening
        The collision check of each domain, in the same order.
    graph : networkx.DiGraph
        The prepares graph of the kept domains.
    robot_radius : float
        The radius used for collision filtering [m].
    start_domains, goal_domains : tuple of str
        Kept domains whose D contains the start state; kept stop policies whose goal lies
        within the goal tolerance (file order).
    path : tuple of str
        Policy ids in execution order (empty without a plan).
    cost : float or None
        Entry cost (start to the first goal) plus the edge weights along the path [m].
    reason : str or None
        None with a plan, else ``start-not-covered``, ``goal-not-covered`` or ``no-path``.
    message : str or None
        The reason in words.
    """

    map: Map
    domains: tuple[Domain, ...]
    screening: tuple[Screening, ...]
    graph: nx.DiGraph
    robot_radius: float
    start_domains: tuple[str, ...]
    goal_domains: tuple[str, ...]
    path: tuple[str, ...]
    cost: float | None
    reason: str | None
    message: str | None

    @property
    def success(self) -> bool:
        """Whether a sequence was found."""
        return self.reason is None

    @property
    def removed(self) -> tuple[str, ...]:
        """Ids of the removed domains, sorted."""
        return tuple(sorted(s.id for s in self.screening if s.removed))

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

    def no_plan_error(self) -> NoPlanError:
        """The :class:`NoPlanError` that says why there is no plan (ValueError if there is)."""
        if self.reason is None:
            raise ValueError("the plan succeeded")
        return NoPlanError(self.reason, f"no plan: {self.message}")

    def to_document(
        self,
        map_path: str,
        policies_path: str,
        *,
        certificate: Mapping[str, Any] | None = None,
    ) -> dict[str, Any]:
        """The ``plan.json`` document (``schemas/plan.schema.json``).

        ``certificate``: when a Monte Carlo check of the sequence was run, its certificate
        (:meth:`ballbotnav.execution.convergence.SequenceCertificate.to_document`), a lower
        bound on the probability that every policy of the path converges.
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
            "removed": list(self.removed),
            "nodes": [
                {"id": n, "type": data["kind"], "goal": list(data["position"])}
                for n, data in self.graph.nodes(data=True)
            ],
            "edges": [
                {"from": a, "to": b, "weight": w} for a, b, w in self.graph.edges(data="weight")
            ],
            "start_domains": list(self.start_domains),
            "goal_domains": list(self.goal_domains),
            "reason": self.reason,
            "message": self.message,
        }
        if certificate is not None:
            document["certificate"] = dict(certificate)
        return document


def _point(p: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"


def _removed_note(ids: Sequence[str], screening: Mapping[str, Screening]) -> str:
    if not ids:
        return ""
    causes = []
    for pid in ids:
        s = screening[pid]
        why = [f"obstacle {', '.join(s.collides)}"] if s.collides else []
        why += [] if s.in_bounds else ["the bounds"]
        causes.append(f"{pid} (hits {' and '.join(why)})")
    return "; removed domains that would: " + ", ".join(causes)


def plan_navigation(
    world: Map,
    policies: Sequence[PolicySpec | Domain],
    robot: RobotParams | None = None,
) -> Plan:
    """Plan the sequence of policies from the map's start state to its goal (Sec. IV-D, V).

    Domains whose outer footprint, grown by the robot radius (the map's ``robot_radius``,
    else the robot's body radius), touches an obstacle or leaves the bounds are removed; A*
    runs over the prepares graph of the rest, entering a start domain at the cost of the
    distance from the start to its goal, with edge weights the distances between goals and
    the distance to the map goal (less the goal tolerance, to stay admissible) as heuristic.

    Never raises for a missing plan: :attr:`Plan.reason` says what failed.
    """
    domains = tuple(p if isinstance(p, Domain) else Domain.from_policy(p) for p in policies)
    robot = robot or RobotParams.default()
    radius = world.disc_radius(robot)
    screening = tuple(screen_domains(domains, world, radius))
    kept = [d for d, s in zip(domains, screening, strict=True) if not s.removed]
    graph = prepares_graph(kept)
    start_domains, goal_domains = _terminals(domains, world)
    by_screen = {s.id: s for s in screening}
    start = {
        d.id: _distance(world.start_position, d.goal_position)
        for d in kept
        if d.id in start_domains
    }
    goal_ids = [d.id for d in kept if d.id in goal_domains]
    goal = world.goal_position
    tolerance = world.goal_tolerance
    positions = {d.id: d.goal_position for d in kept}

    def heuristic(node: Hashable) -> float:
        return max(0.0, _distance(positions[node], goal) - tolerance)

    path: tuple[str, ...] = ()
    cost: float | None = None
    reason = message = None
    try:
        route = plan_sequence(graph, start, goal_ids, heuristic=heuristic)
        path, cost = tuple(map(str, route.path)), route.cost
        logger.info("plan: %s (cost %.3f m)", " -> ".join(path), cost)
    except NoPlanError as exc:
        reason = exc.reason
        if reason == "start-not-covered":
            message = (
                f"no kept domain contains the start state {_point(world.start_state)}"
                + _removed_note([p for p in start_domains if p not in start], by_screen)
            )
        elif reason == "goal-not-covered":
            message = (
                f"no kept stop policy has its goal within {tolerance:g} m of the goal "
                f"{_point(goal)}"
                + _removed_note([p for p in goal_domains if p not in goal_ids], by_screen)
            )
        else:
            message = (
                f"no chain of prepares links leads from a start domain ({', '.join(start)}) "
                f"to a goal domain ({', '.join(goal_ids)})"
            )
    return Plan(
        map=world,
        domains=domains,
        screening=screening,
        graph=graph,
        robot_radius=radius,
        start_domains=tuple(start),
        goal_domains=tuple(goal_ids),
        path=path,
        cost=cost,
        reason=reason,
        message=message,
    )


def _distance(a: Sequence[float], b: Sequence[float]) -> float:
    return math.hypot(float(a[0]) - float(b[0]), float(a[1]) - float(b[1]))


def _terminals(domains: Sequence[Domain], world: Map) -> tuple[list[str], list[str]]:
    """Ids of all domains (kept or not) containing the start, and of all goal stop policies."""
    if not domains:
        return [], []
    arrays = DomainArrays.from_domains(list(domains))
    covers = arrays.contains(world.start_state)
    near = np.linalg.norm(arrays.goal_position - world.goal_position, axis=1)
    starts = [d.id for d, c in zip(domains, covers, strict=True) if c]
    goals = [
        d.id
        for d, r in zip(domains, near, strict=True)
        if d.kind == "stop" and r <= world.goal_tolerance
    ]
    return starts, goals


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
