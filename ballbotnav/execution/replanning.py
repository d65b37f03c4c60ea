"""Replanning the policy sequence from wherever the robot is (paper Sec. IV-D, VII).

When a disturbance throws the robot out of its active policy's outer domain, the kept domains
whose inner domain D contains its state become the new starts, each entered at the distance
from the robot to its goal, and D* Lite repairs the cheapest path through the prepares graph
to the goal domains: only the start moved, so most of the previous search is reused. A robot
that came to rest outside every domain is sent to the nearest *rest point*: a position where
some domain that leads to the goal contains the robot at rest, reachable along a straight
line that keeps the robot's disc clear of the walls and static obstacles (the map's obstacle
field).

Moving obstacles (Sec. VII: dynamic obstacles) block domains for a while. At time t, a kept
domain is *blocked* when its outer footprint, grown by the robot's radius, touches the
region a moving obstacle sweeps over the look-ahead window ``[t, t + horizon]`` (the convex
hull of the obstacle at both ends: the whole sweep of a translation, conservatively for a
non-convex polygon). A blocked domain costs ``inf`` to enter and to leave in D* Lite and is
no start, so the next path avoids it; once the sweep no longer touches it, the prepares
graph's weights are restored. Either way only the edges of the domains whose state changed
are updated, and D* Lite repairs its previous search.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import networkx as nx
import numpy as np
import shapely
from numpy.typing import NDArray

from ballbotnav.errors import NoPlanError
from ballbotnav.execution.executor import ExecutionOptions
from ballbotnav.geometry.domains import Domain, DomainArrays
from ballbotnav.planning.dstar_lite import DStarLite
from ballbotnav.planning.plan import Plan

__all__ = ["GraphReplanner"]

_LINE_SAMPLES = 16  # points of a straight track to a rest point handed to ``clear``

SHORTCUT = 1.0
"""How much cheaper [m] a path from a nearby rest point must be than the path from where a
robot settled for it to step there first (:meth:`GraphReplanner.shortcut`): coming to rest
again costs seconds, worth it for a metre of way saved, not for centimetres."""

SHORTCUT_REACH = 1.0
"""How far [m] from where a robot settled a shortcut's rest point may lie."""


class GraphReplanner:
    """A :class:`~ballbotnav.execution.executor.Replanner` over a plan's prepares graph, by D* Lite.

    ``domains`` are the kept domains of the plan (the nodes of its graph), in file order.
    The map's moving obstacles block them as :meth:`block` finds; no domain is blocked until
    it is first called. ``settled`` [m/s] is the speed below which the executor counts a robot
    as settled (``ExecutionOptions.reach_speed``): a rest point's domain holds a robot moving
    that fast in any direction there, since it replans as soon as it has settled.
    """

    def __init__(self, plan: Plan, settled: float = ExecutionOptions.reach_speed) -> None:
        self.domains: tuple[Domain, ...] = tuple(d for d in plan.domains if d.id in plan.graph)
        self._index = {d.id: i for i, d in enumerate(self.domains)}
        # The kept domains' arrays, built once: the executor tests membership on them too.
        self.arrays = DomainArrays.from_domains(self.domains)
        self._graph: nx.DiGraph = plan.graph
        self._goals = tuple(plan.goal_domains)
        self._field = plan.map.field
        self._moving = plan.map.moving_obstacles
        self._footprints = shapely.STRtree(self.arrays.footprints(outer=True))
        self._blocked = np.zeros(len(self.domains), dtype=bool)
        # By goal (None: the plan's goal domains; else one domain, a tour's waypoint), made
        # on first use: the search with the blocking, and one never blocked (whether a path
        # exists but for the blocking).
        self._searches: dict[int | None, tuple[DStarLite, DStarLite]] = {}
        self._radius = plan.robot_radius
        points = [_rest_point(d, settled) for d in self.domains]
        self._rest = np.array(
            [p for p in points if p is not None and self.replan(np.r_[p, 0.0, 0.0]) is not None]
        ).reshape(-1, 2)

    @property
    def blocked(self) -> NDArray[np.bool_]:
        """Which of ``domains`` are blocked (S,), as of the last :meth:`block` (a copy)."""
        return self._blocked.copy()

    def block(self, t: float, horizon: float) -> bool:
        """Block the domains that a moving obstacle will touch over ``[t, t + horizon]`` [s]
        and unblock the others; whether any domain changed.

        A domain is blocked when its outer footprint, grown by the robot radius, touches the
        region an obstacle sweeps in that window; its in- and out-edges then cost ``inf`` in
        the search, and regain their prepares-graph weights when it is unblocked (an edge
        stays ``inf`` while either end is blocked).
        """
        blocked = np.zeros(len(self.domains), dtype=bool)
        if self._moving:
            swept = [o.swept_core(t, t + horizon) for o in self._moving]
            reach = [self._radius + o.inflation for o in self._moving]
            _, hit = self._footprints.query(swept, predicate="dwithin", distance=reach)
            blocked[hit] = True
        changed = np.flatnonzero(blocked != self._blocked)
        self._blocked = blocked
        for search, _ in self._searches.values():
            self._cut(search, changed)
        return bool(changed.size)

    def _cut(self, search: DStarLite, changed: NDArray[np.intp]) -> None:
        """Give the edges of the domains ``changed`` (indices) their costs under the current
        blocking in ``search``."""
        graph, index, blocked = self._graph, self._index, self._blocked
        for k in changed.tolist():
            node = self.domains[k].id
            for u, v, weight in [
                *graph.in_edges(node, data="weight"),
                *graph.out_edges(node, data="weight"),
            ]:
                cut = blocked[index[u]] or blocked[index[v]]
                search.update_edge_cost(u, v, math.inf if cut else weight)

    def replan(self, external: np.ndarray, goal: int | None = None) -> list[int] | None:
        """The cheapest path (indices into ``domains``) from the ball state ``[x, y, vx, vy]``
        to a goal domain, or with ``goal`` to that domain (a tour's next waypoint), through
        unblocked domains; None when no unblocked domain contains the state or none leads
        on."""
        return self._path(self._towards(goal)[0], external, self._blocked)

    def _towards(self, goal: int | None) -> tuple[DStarLite, DStarLite]:
        """The searches, with and without the blocking, to the plan's goal domains (``goal``
        None) or to domain ``goal``."""
        if goal not in self._searches:
            goals = self._goals if goal is None else [self.domains[goal].id]
            search = DStarLite(self._graph, {}, goals)
            self._cut(search, np.flatnonzero(self._blocked))
            self._searches[goal] = (search, DStarLite(self._graph, {}, goals))
        return self._searches[goal]

    def blocked_only(self, external: np.ndarray, goal: int | None = None) -> bool:
        """Whether a path from the ball state to the goal (or to domain ``goal``) would exist
        if no domain were blocked (so that the blocking is why :meth:`replan` finds none)."""
        free = self._towards(goal)[1]
        return self._path(free, external, np.zeros_like(self._blocked)) is not None

    def _path(
        self, search: DStarLite, external: np.ndarray, blocked: NDArray[np.bool_]
    ) -> list[int] | None:
        external = np.asarray(external, float)
        inside = self.arrays.contains(external) & ~blocked
        starts = {
            d.id: math.dist(external[:2], d.goal_position)
            for d, covered in zip(self.domains, inside, strict=True)
            if covered
        }
        if not starts:
            return None
        search.move_start(starts)
        try:
            path = search.path()
        except NoPlanError:
            return None
        return [self._index[node] for node in path]

    def rest_point(
        self, external: np.ndarray, clear: Callable[[np.ndarray], bool] | None = None
    ) -> np.ndarray | None:
        """The nearest rest point (2,) reachable in a straight line from the ball state
        ``[x, y, vx, vy]`` with the robot's disc clear of the static obstacles and the bounds,
        and, with ``clear``, whose line (as points (n, 2)) passes ``clear``; or None."""
        here = np.asarray(external, float)[:2]
        if not len(self._rest):
            return None
        free = self._field.segments_clear(here, self._rest, self._radius)
        for k in np.argsort(np.linalg.norm(self._rest - here, axis=1), kind="stable"):
            if not free[k]:
                continue
            if clear is None or clear(np.linspace(here, self._rest[k], _LINE_SAMPLES)):
                return self._rest[k].copy()
        return None

    def shortcut(
        self,
        external: np.ndarray,
        goal: int | None = None,
        clear: Callable[[np.ndarray], bool] | None = None,
    ) -> np.ndarray | None:
        """A rest point (2,) to come to rest at first: within :data:`SHORTCUT_REACH` of the
        ball state, reachable in a straight line as :meth:`rest_point`'s are, and such that
        its distance plus the cost of the path from rest there (to the goal, or to domain
        ``goal``) undercuts the cost of the path from the state by more than
        :data:`SHORTCUT`; the cheapest such point, or None.

        A robot that settles after a push where only the ways leading back hold it at rest
        (a library's flow policies hold rest only behind their caps) would otherwise go back
        to a station and come again: with the way onward's rest point a few decimetres
        ahead, it steps there and follows that way.
        """
        external = np.asarray(external, float)
        here = external[:2]
        search = self._towards(goal)[0]
        if not len(self._rest) or self._path(search, external, self._blocked) is None:
            return None
        bound = search.cost() - SHORTCUT
        gap = np.linalg.norm(self._rest - here, axis=1)
        near = np.flatnonzero(gap <= SHORTCUT_REACH)
        if not near.size:
            return None
        free = self._field.segments_clear(here, self._rest[near], self._radius)
        best = None
        for k in near[free][np.argsort(gap[near[free]], kind="stable")].tolist():
            point = self._rest[k]
            if clear is not None and not clear(np.linspace(here, point, _LINE_SAMPLES)):
                continue
            if self._path(search, np.r_[point, 0.0, 0.0], self._blocked) is None:
                continue
            cost = float(gap[k]) + search.cost()
            if cost < bound:
                bound, best = cost, point
        return None if best is None else best.copy()


def _rest_point(domain: Domain, settled: float) -> np.ndarray | None:
    """A position on the domain's axis where its D contains the robot at rest or settling
    (slower than ``settled`` [m/s], in any direction), or None.

    A settling robot's velocity deviates from the goal velocity by at most ``speed +
    settled`` along the axis (rolling back) and ``settled`` across it, using
    ``((speed + settled) / a_du)^2 + (settled / a_dv)^2`` of the cross-section; the point is
    half-way into the cap depth that leaves, or at the cone's base for a stop policy. (With
    the robot at rest alone, a robot that settled there still rolling back at 1-2 cm/s was
    outside D, had no path and was lost.)
    """
    a_u, _, a_du, a_dv = domain.semi_axes
    used = ((domain.speed + settled) / a_du) ** 2 + (settled / a_dv) ** 2
    if used >= 1.0:
        return None
    depth = domain.cone_length + 0.5 * a_u * math.sqrt(1.0 - used)
    heading = np.array([math.cos(domain.heading), math.sin(domain.heading)])
    point = domain.goal_position - depth * heading
    return point if domain.contains(np.r_[point, 0.0, 0.0]) else None
