"""A policy library loaded once and queried many times: its screened domains and prepares
graph built once, and a single-goal optimal policy tree per goal (Dijkstra from the goal's
stop policies over the reversed graph, as in Nagarajan, Kantor and Hollis, IJRR 2013).

A query from a start state follows the tree from the cheapest kept domain holding the start:
the cost of entering it (the distance from the start to its goal) plus its cost-to-go. These
are the costs :func:`~ballbotnav.planning.plan.plan_navigation`'s A* minimises, so a query
finds a path of the same cost; the tree of a goal is kept, so every later query with that
goal costs a membership test and a walk down the tree.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import NoPlanError
from ballbotnav.geometry.domains import Domain, DomainArrays
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map
from ballbotnav.planning.plan import policy_arrays
from ballbotnav.planning.prepares import screened_links
from ballbotnav.planning.store import ResultStore

__all__ = ["GoalTree", "PolicyLibrary", "Query"]


@dataclass(frozen=True)
class GoalTree:
    """The optimal policy tree of one goal: for each kept domain (row of the library's kept
    arrays), its cost-to-go to the goal [m] (``inf`` where it cannot reach it) and the next
    domain on its way (-1 at a goal domain or where there is none)."""

    goal: tuple[float, float]
    tolerance: float
    cost: NDArray[np.float64]
    next: NDArray[np.intp]


@dataclass(frozen=True)
class Query:
    """A query's answer: the policy ids from the start domain to the goal's stop policy and
    the path's cost [m] (entering the first, then between goals)."""

    path: tuple[str, ...]
    cost: float


@dataclass(eq=False)
class PolicyLibrary:
    """The kept domains of ``policies`` on ``world`` (screened as ``plan`` screens them) and
    their prepares graph, built once (or read from ``store``,
    :func:`~ballbotnav.planning.prepares.screened_links`); :meth:`query` plans from any start
    to any goal."""

    world: Map
    policies: Sequence[PolicySpec | Domain]
    robot: RobotParams | None = None
    store: ResultStore | None = None
    kept: DomainArrays = field(init=False)
    stops: NDArray[np.bool_] = field(init=False)
    _reverse: csr_array = field(init=False)
    _trees: dict[tuple[float, float, float], GoalTree] = field(init=False, default_factory=dict)

    def __post_init__(self) -> None:
        robot = self.robot or RobotParams.default()
        arrays, kinds = policy_arrays(tuple(self.policies))
        radius = self.world.disc_radius(robot)
        _, rows, links = screened_links(arrays, self.world, radius, self.store)
        self.kept = arrays.take(rows)
        self.stops = np.array([kinds[k] == "stop" for k in rows.tolist()], dtype=bool)
        n = len(self.kept)
        # Reversed (target -> source): Dijkstra from the goal domains gives costs-to-go.
        # A zero-length link still counts (scipy drops explicit zeros from a sparse graph).
        weight = np.maximum(links.weight, 1e-12)
        self._reverse = csr_array((weight, (links.target, links.source)), shape=(n, n))

    @property
    def ids(self) -> tuple[str, ...]:
        """The kept domains' ids, in file order."""
        return tuple(self.kept.ids)

    def tree(self, goal: ArrayLike, tolerance: float | None = None) -> GoalTree:
        """The optimal policy tree of ``goal`` (x, y) [m] within ``tolerance`` (default the
        map's goal tolerance), built on first use and kept."""
        x, y = (float(v) for v in np.asarray(goal, dtype=float))
        tol = self.world.goal_tolerance if tolerance is None else float(tolerance)
        key = (x, y, tol)
        if key not in self._trees:
            near = np.linalg.norm(self.kept.goal_position - [x, y], axis=1) <= tol
            goals = np.flatnonzero(near & self.stops)
            n = len(self.kept)
            if len(goals):
                cost, pred, _ = dijkstra(
                    self._reverse, indices=goals, min_only=True, return_predecessors=True
                )
            else:
                cost, pred = np.full(n, np.inf), np.full(n, -9999)
            nxt = np.where(pred < 0, -1, pred).astype(np.intp)
            self._trees[key] = GoalTree((x, y), tol, cost, nxt)
        return self._trees[key]

    def query(self, start: ArrayLike, goal: ArrayLike, tolerance: float | None = None) -> Query:
        """The cheapest policy sequence from the start state ``(x, y, vx, vy)`` to the goal,
        down the goal's tree.

        Raises
        ------
        NoPlanError
            ``start-not-covered``, ``goal-not-covered`` or ``no-path``, as ``plan`` says.
        """
        state = np.asarray(start, dtype=float)
        tree = self.tree(goal, tolerance)
        holds = np.flatnonzero(self.kept.contains(state)) if len(self.kept) else np.empty(0, int)
        if not len(holds):
            raise NoPlanError("start-not-covered", "no kept domain contains the start state")
        if not np.isfinite(tree.cost).any():
            raise NoPlanError("goal-not-covered", "no kept stop policy serves the goal")
        enter = np.linalg.norm(self.kept.goal_position[holds] - state[:2], axis=1)
        total = enter + tree.cost[holds]
        best = int(np.argmin(total))
        if not np.isfinite(total[best]):
            raise NoPlanError("no-path", "no chain of prepares links leads to a goal domain")
        node, path = int(holds[best]), []
        while node >= 0:
            path.append(self.kept.ids[node])
            node = int(tree.next[node])
        return Query(tuple(path), float(total[best]))
