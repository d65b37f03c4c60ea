r"""D* Lite: incremental replanning over the prepares graph (paper Sec. IV-D, VII).

The paper keeps the policy sequence up to date with the robot's state and names D* for
replanning when the robot is pushed off its path or an obstacle moves (Sec. IV-D). This
module is that planner: :class:`DStarLite`, the optimized D* Lite of Koenig & Likhachev
(2002) with the key modifier :math:`k_m`, over a ``networkx.DiGraph`` whose edge ``i → j``
(policy ``i`` hands over to ``j``) costs its ``weight``.

Like D* Lite, it searches backwards, from the goal: :math:`g(s)` is the cost from node
:math:`s` to the goal, so when only the start moves or a few edge costs change, the
goal distances it has already found stay valid and only the affected ones are repaired.

Several starts and several goals
    The robot's state may lie in several domains, each entered at its own cost, and several
    stop policies may reach the goal. Both are folded into a single search problem: the
    goals are every node whose goal distance is zero (as if each had a zero-cost edge to
    one virtual goal), and the search runs towards one virtual start node :math:`s^*` with
    an edge :math:`s^* → s` of cost :math:`e_s` to every start :math:`s`. Its goal distance
    is the plan's cost,

    .. math::

        g(s^*) = \min_{s \in S} \left( e_s + g(s) \right),

    and moving the robot (:meth:`DStarLite.move_start`) only changes the costs of the edges
    leaving :math:`s^*`: a batch of edge-cost changes for D* Lite.

Ties and zero costs
    D* Lite assumes positive edge costs. With zero-cost edges (two policies with the same goal
    position) or costs too small to change a float sum, a cycle of nodes can keep supporting
    each other's stale goal distances after the edge they all relied on is blocked, and the
    search would not notice. Every cost is therefore a pair (distance, number of edges),
    compared lexicographically: each edge then costs strictly more than nothing, the search
    finds the shortest paths by distance and, among those, the one with fewest policies, and
    the distances themselves are exactly those of the weights.

References
----------
S. Koenig, M. Likhachev, "D* Lite", Proc. AAAI Conference on Artificial Intelligence,
pp. 476-483, 2002.

S. Koenig, M. Likhachev, D. Furcy, "Lifelong Planning A*", Artificial Intelligence 155(1-2),
pp. 93-146, 2004.

U. Nagarajan, G. Kantor, R. Hollis, "Hybrid control for navigation of shape-accelerated
underactuated balancing systems", Proc. IEEE Conference on Decision and Control, 2012,
Sec. IV-D.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Hashable, Iterable, Iterator, Mapping
from types import MappingProxyType

import networkx as nx

from ballbotnav.errors import NoPlanError

__all__ = ["DStarLite"]

_Cost = tuple[float, int]
"""A path cost: (sum of the weights, number of edges), compared lexicographically."""

_Key = tuple[float, int, float]
"""A queue key ``[min(g, rhs) + h + k_m; min(g, rhs)]`` flattened: (k1 distance, hops, k2
distance). The heuristic and ``k_m`` add no edges, so the second entry is the hop count of
both halves and the pair's hop component need not be repeated."""

_INF: _Cost = (math.inf, 0)
_ZERO: _Cost = (0.0, 0)
_MARGIN = 1e-9
"""Relative margin of the stopping test, far above the rounding of a sum of weights."""


def _plus(weight: float, hops: int, cost: _Cost) -> _Cost:
    """An edge of ``weight`` (``hops`` edges) followed by a path of ``cost``."""
    total = weight + cost[0]
    if total == math.inf:
        return _INF
    return (total, hops + cost[1])


def _checked_cost(value: object, what: str, *, finite: bool = False) -> float:
    """``value`` as a float ≥ 0 (finite if asked), or a ValueError naming ``what``."""
    try:
        cost = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{what} is {value!r}; expected a number >= 0") from None
    if math.isnan(cost) or cost < 0 or (finite and cost == math.inf):
        bound = "a finite number >= 0" if finite else "a number >= 0 (or inf)"
        raise ValueError(f"{what} is {value!r}; expected {bound}")
    return cost


class _VirtualStart:
    """The virtual start node :math:`s^*`; equal to no node of any graph."""

    __slots__ = ()

    def __repr__(self) -> str:
        return "<virtual start>"


class DStarLite:
    r"""Incremental cheapest path from any of several starts to any of several goals.

    D* Lite (Koenig & Likhachev 2002, the optimized version with the key modifier
    :math:`k_m`) over a copy of the edge costs of ``graph``: the search runs from the goals
    backwards, so the goal distances it finds survive a move of the start
    (:meth:`move_start`) and changes of edge costs (:meth:`update_edge_cost`); the next
    :meth:`path` or :meth:`cost` repairs only the distances the changes affect. This is the
    replanning of the paper's Sec. IV-D: the robot pushed into other domains, or domains
    blocked by a moving obstacle.

    Parameters
    ----------
    graph : networkx.DiGraph
        The prepares graph: an edge ``u → v`` means policy ``u`` hands over to ``v``. Its
        edge costs are copied when the planner is built; later changes to ``graph`` are not
        seen (use :meth:`update_edge_cost`), and the planner never modifies it.
    starts : mapping of node to float
        The start nodes (the domains containing the robot's state) and the cost of entering
        each (finite, ≥ 0). May be empty until the first :meth:`move_start`.
    goals : iterable of nodes
        The goal nodes; reaching any of them ends the path at no extra cost. Fixed for the
        planner's life (a new goal needs a new search, hence a new planner).
    heuristic : callable, optional
        ``heuristic(a, b)``: a lower bound on the cost of any path from node ``a`` to node
        ``b`` that satisfies the triangle inequality, as for ``networkx.astar_path`` (e.g.
        the distance between the policies' goal positions, since the prepares weights are
        such distances; rounding is allowed for, see Notes); finite, ≥ 0, and 0 when
        ``a == b``. The search then uses
        :math:`H(s) = \min_{a \in S} (e_a + h(a, s))`, a consistent estimate of the cost from
        the virtual start. None (the default) searches with :math:`H = 0`.
    weight : str
        The edge attribute holding the cost; an edge without it costs 1, as in networkx.
        Costs must be ≥ 0; ``inf`` means the edge is blocked.

    Raises
    ------
    TypeError
        If ``graph`` is not a directed simple graph (a ``networkx.DiGraph``).
    ValueError
        If an edge cost or entry cost is negative, NaN or not a number, an entry cost is
        infinite, or a start or goal node is not in the graph.

    See Also
    --------
    ballbotnav.planning.astar.plan_sequence : the one-shot A* search of the initial plan.

    Notes
    -----
    With :math:`S` the starts, :math:`e_s` their entry costs and :math:`G` the goals, the
    goal distance of a node and the one-step lookahead the search keeps for it are

    .. math::

        g^*(s) = \begin{cases} 0 & s \in G \\
                 \min_{s' \in \mathrm{Succ}(s)} \left( c(s, s') + g^*(s') \right)
                 & \text{otherwise,} \end{cases}
        \qquad
        \mathrm{rhs}(s) = \min_{s' \in \mathrm{Succ}(s)} \left( c(s, s') + g(s') \right),

    with :math:`\mathrm{Succ}(s^*) = S` and :math:`c(s^*, s) = e_s`. Nodes whose
    :math:`g \ne \mathrm{rhs}` wait in a binary heap (lazy deletion) under the key

    .. math::

        k(s) = \left[ \min(g(s), \mathrm{rhs}(s)) + H(s) + k_m;\;
                      \min(g(s), \mathrm{rhs}(s)) \right],

    and are expanded in key order until :math:`s^*` is consistent and no key is below its
    own. The path then follows, from :math:`s^*`, the successor minimizing
    :math:`c(s, s') + g(s')` until it reaches a goal. The stopping test allows for
    rounding: float sums are not associative, and with a heuristic a node on the cheapest
    path can have a first key an ulp above that of :math:`s^*` (it would be left out, and a
    blocked edge under it missed), so the search goes on while the top key is within a
    relative :math:`10^{-9}` of :math:`g(s^*) + k_m`.

    When the robot moves, :math:`H` changes with the start set. Keys already in the heap
    must stay lower bounds of the keys recomputed with the new :math:`H`, which D* Lite
    ensures by adding :math:`h(s_\mathrm{last}, s_\mathrm{start})` to :math:`k_m`. For start
    sets the triangle inequality gives
    :math:`H_\mathrm{old}(s) - H_\mathrm{new}(s) \le \max_{b \in S'} (H_\mathrm{old}(b) -
    e'_b)` for every node :math:`s`, so :meth:`move_start` adds that maximum (if positive)
    to :math:`k_m` and keys found stale when popped are reinserted, as in the paper.

    Costs are pairs (distance, edges) compared lexicographically (see the module notes), so
    that zero-cost edges cannot hide a blocked path. The reported distance is the sum of the
    weights from the path's end backwards; summed from its start it may differ by rounding.

    The planner is not thread-safe.

    References
    ----------
    S. Koenig, M. Likhachev, "D* Lite", Proc. AAAI, pp. 476-483, 2002.

    U. Nagarajan, G. Kantor, R. Hollis, "Hybrid control for navigation of shape-accelerated
    underactuated balancing systems", Proc. IEEE CDC, 2012, Sec. IV-D (D* for replanning).

    Examples
    --------
    >>> import math
    >>> import networkx as nx
    >>> graph = nx.DiGraph()
    >>> graph.add_weighted_edges_from(
    ...     [("a", "b", 1.0), ("b", "d", 1.0), ("a", "c", 1.5), ("c", "d", 1.5)]
    ... )
    >>> planner = DStarLite(graph, {"a": 0.5}, ["d"])
    >>> planner.path(), planner.cost()
    (('a', 'b', 'd'), 2.5)

    An obstacle blocks the hand-over from ``b`` to ``d``; the plan is repaired:

    >>> planner.update_edge_cost("b", "d", math.inf)
    >>> planner.path(), planner.cost()
    (('a', 'c', 'd'), 3.5)

    A push leaves the robot in the domains of ``b`` and ``c``:

    >>> planner.move_start({"b": 0.25, "c": 0.5})
    >>> planner.path(), planner.cost()
    (('c', 'd'), 2.0)
    >>> planner.update_edge_cost("c", "d", math.inf)
    >>> planner.cost()
    Traceback (most recent call last):
    ...
    ballbotnav.errors.NoPlanError: no path from a start node to a goal node
    """

    def __init__(
        self,
        graph: nx.DiGraph,
        starts: Mapping[Hashable, float],
        goals: Iterable[Hashable],
        *,
        heuristic: Callable[[Hashable, Hashable], float] | None = None,
        weight: str = "weight",
    ) -> None:
        if not isinstance(graph, nx.DiGraph) or graph.is_multigraph():
            raise TypeError(f"expected a networkx.DiGraph, got {type(graph).__name__}")
        self._source = _VirtualStart()
        self._succ: dict[Hashable, dict[Hashable, float]] = {n: {} for n in graph}
        self._pred: dict[Hashable, dict[Hashable, None]] = {n: {} for n in graph}
        self._pred[self._source] = {}
        for u, v, data in graph.edges(data=True):
            cost = _checked_cost(data.get(weight, 1.0), f"the {weight!r} of edge ({u!r}, {v!r})")
            self._succ[u][v] = cost
            self._pred[v][u] = None
        goal_list = list(goals)
        self._require_nodes(goal_list, "goal")
        self._goals = frozenset(goal_list)
        self._heuristic = heuristic
        self._entry: dict[Hashable, float] = {}
        self._h_starts: dict[Hashable, float] = {}
        self._h_cache: dict[Hashable, float] = {}
        self._km = 0.0
        self._g: dict[Hashable, _Cost] = {}
        self._rhs: dict[Hashable, _Cost] = {}
        self._heap: list[tuple[_Key, int, Hashable]] = []
        self._queued: dict[Hashable, tuple[_Key, int]] = {}
        self._sequence = itertools.count()
        self._expanded = 0
        for goal in self._goals:
            self._rhs[goal] = _ZERO
            self._update_vertex(goal)
        self.move_start(starts)

    # --- public interface ---------------------------------------------------------------

    @property
    def starts(self) -> Mapping[Hashable, float]:
        """The current start nodes and their entry costs (read-only)."""
        return MappingProxyType(self._entry)

    @property
    def goals(self) -> frozenset[Hashable]:
        """The goal nodes."""
        return self._goals

    @property
    def expanded(self) -> int:
        """Node expansions (a ``g`` value set) since the planner was built: the search's work."""
        return self._expanded

    def edge_cost(self, u: Hashable, v: Hashable) -> float:
        """The planner's current cost of the edge ``u → v`` (``inf`` if blocked or absent)."""
        self._require_nodes([u, v], "edge")
        return self._succ[u].get(v, math.inf)

    def update_edge_cost(self, u: Hashable, v: Hashable, cost: float) -> None:
        """Set the cost of the edge ``u → v``; the search is repaired at the next query.

        Parameters
        ----------
        u, v : node
            Nodes of the graph. An edge the graph lacks has cost ``inf``; giving it a finite
            cost adds it.
        cost : float
            The new cost, ≥ 0; ``math.inf`` blocks the edge, a finite cost unblocks it.

        Raises
        ------
        ValueError
            If ``u`` or ``v`` is not in the graph or ``cost`` is negative, NaN or not a number.
        """
        self._require_nodes([u, v], "edge")
        new = _checked_cost(cost, f"the cost of edge ({u!r}, {v!r})")
        old = self._succ[u].get(v, math.inf)
        if new == old:
            return
        self._succ[u][v] = new
        self._pred[v][u] = None
        self._edge_changed(u, v, old, new, 1)

    def move_start(self, starts: Mapping[Hashable, float]) -> None:
        """Replace the start nodes and entry costs (the robot moved); uses the key modifier.

        Parameters
        ----------
        starts : mapping of node to float
            The new start nodes and their entry costs (finite, ≥ 0); may be empty (then
            queries raise ``start-not-covered`` until the next move).

        Raises
        ------
        ValueError
            If a node is not in the graph or an entry cost is negative, infinite, NaN or not
            a number.
        """
        self._require_nodes(list(starts), "start")
        entry = {
            node: _checked_cost(cost, f"the entry cost of start {node!r}", finite=True)
            for node, cost in starts.items()
        }
        if self._heuristic is not None and entry:
            if self._h_starts:
                # Keys in the heap were computed with the old H; k_m grows by the most H can
                # have fallen anywhere, so they stay lower bounds (Koenig & Likhachev 2002).
                drop = max(self._h(node) - cost for node, cost in entry.items())
                self._km += max(0.0, drop)
            self._h_starts = dict(entry)
            self._h_cache = {}
        # With no start the old H is kept: nothing is searched until a start is given, and
        # the next move then accounts for the change from it.
        old = self._entry
        self._entry = entry
        for node in dict.fromkeys([*old, *entry]):
            self._edge_changed(
                self._source, node, old.get(node, math.inf), entry.get(node, math.inf), 1
            )

    def cost(self) -> float:
        """The cost of the cheapest path: entry cost plus the edge costs along it.

        Raises
        ------
        NoPlanError
            ``goal-not-covered`` without goals, ``start-not-covered`` without starts,
            ``no-path`` when no goal can be reached from any start.
        """
        return self._solve()[0]

    def path(self) -> tuple[Hashable, ...]:
        """The cheapest path: nodes from a start node to a goal node, in execution order.

        Among paths of equal cost, one with the fewest edges.

        Raises
        ------
        NoPlanError
            As :meth:`cost`.
        """
        self._solve()
        g = self._g
        node: Hashable = self._source
        path: list[Hashable] = []
        while node is self._source or node not in self._goals:
            best, best_cost = None, _INF
            for succ, weight, hops in self._successors(node):
                candidate = _plus(weight, hops, g.get(succ, _INF))
                if candidate < best_cost:
                    best, best_cost = succ, candidate
            if best is None or len(path) > len(self._succ):
                raise RuntimeError(f"D* Lite: no consistent path at {node!r} (internal error)")
            path.append(best)
            node = best
        return tuple(path)

    # --- the search ----------------------------------------------------------------------

    def _require_nodes(self, nodes: Iterable[Hashable], role: str) -> None:
        unknown = [n for n in nodes if n not in self._succ]
        if unknown:
            raise ValueError(f"{role} nodes not in the graph: {unknown!r}")

    def _h(self, node: Hashable) -> float:
        """H(node): a lower bound on the cost from the virtual start to ``node``."""
        if self._heuristic is None or not self._h_starts or node is self._source:
            return 0.0
        value = self._h_cache.get(node)
        if value is None:
            value = min(
                cost + self._checked_heuristic(start, node)
                for start, cost in self._h_starts.items()
            )
            self._h_cache[node] = value
        return value

    def _checked_heuristic(self, a: Hashable, b: Hashable) -> float:
        assert self._heuristic is not None
        value = self._heuristic(a, b)
        try:
            h = float(value)
        except (TypeError, ValueError):
            h = math.nan
        if not 0.0 <= h < math.inf:
            raise ValueError(f"heuristic({a!r}, {b!r}) is {value!r}; expected a finite number >= 0")
        return h

    def _key(self, node: Hashable) -> _Key:
        g = self._g.get(node, _INF)
        rhs = self._rhs.get(node, _INF)
        least = min(g, rhs)
        return (least[0] + self._h(node) + self._km, least[1], least[0])

    def _successors(self, node: Hashable) -> Iterator[tuple[Hashable, float, int]]:
        """(successor, weight, hops) of each edge leaving ``node``."""
        if node is self._source:
            for start, cost in self._entry.items():
                yield start, cost, 1
        else:
            for succ, cost in self._succ[node].items():
                yield succ, cost, 1

    def _predecessors(self, node: Hashable) -> Iterator[tuple[Hashable, float, int]]:
        """(predecessor, weight, hops) of each edge entering ``node``."""
        for pred in self._pred[node]:
            yield pred, self._succ[pred][node], 1
        if node in self._entry:
            yield self._source, self._entry[node], 1

    def _lookahead(self, node: Hashable) -> _Cost:
        """rhs(node) recomputed from its successors."""
        g = self._g
        best = _INF
        for succ, weight, hops in self._successors(node):
            candidate = _plus(weight, hops, g.get(succ, _INF))
            if candidate < best:
                best = candidate
        return best

    def _push(self, node: Hashable, key: _Key) -> None:
        entry = self._queued.get(node)
        if entry is not None and entry[0] == key:
            return
        sequence = next(self._sequence)
        self._queued[node] = (key, sequence)
        heapq.heappush(self._heap, (key, sequence, node))
        if len(self._heap) > 2 * len(self._queued) + 1024:
            # Too many stale entries (lazy deletion): rebuild the heap from the live ones.
            self._heap = [(k, seq, n) for n, (k, seq) in self._queued.items()]
            heapq.heapify(self._heap)

    def _top(self) -> tuple[_Key, Hashable] | None:
        heap = self._heap
        while heap:
            key, sequence, node = heap[0]
            entry = self._queued.get(node)
            if entry is not None and entry[1] == sequence:
                return key, node
            heapq.heappop(heap)
        return None

    def _update_vertex(self, node: Hashable) -> None:
        if self._g.get(node, _INF) != self._rhs.get(node, _INF):
            self._push(node, self._key(node))
        else:
            self._queued.pop(node, None)

    def _edge_changed(self, u: Hashable, v: Hashable, old: float, new: float, hops: int) -> None:
        """Repair rhs(u) after the cost of ``u → v`` went from ``old`` to ``new``."""
        if u in self._goals or old == new:
            return
        g_v = self._g.get(v, _INF)
        if new < old:
            candidate = _plus(new, hops, g_v)
            if candidate < self._rhs.get(u, _INF):
                self._rhs[u] = candidate
        elif self._rhs.get(u, _INF) == _plus(old, hops, g_v):
            self._rhs[u] = self._lookahead(u)
        self._update_vertex(u)

    def _compute_shortest_path(self) -> None:
        g, rhs, goals, source = self._g, self._rhs, self._goals, self._source
        while True:
            top = self._top()
            if top is None:
                return
            k_old, u = top
            if rhs.get(source, _INF) == g.get(source, _INF):
                # The paper stops at TopKey >= key(s*); rounding can put a node of the
                # cheapest path an ulp above it (see the class notes), hence the margin.
                bound = self._key(source)[0]
                if k_old[0] > bound + _MARGIN * bound:
                    return
            k_new = self._key(u)
            if k_old != k_new:
                # Stale key (the start moved since it was computed): reinsert and go on.
                self._push(u, k_new)
                continue
            self._expanded += 1
            g_u, rhs_u = g.get(u, _INF), rhs.get(u, _INF)
            if g_u > rhs_u:  # overconsistent: settle it
                g[u] = rhs_u
                del self._queued[u]
                for s, weight, hops in self._predecessors(u):
                    if s not in goals:
                        candidate = _plus(weight, hops, rhs_u)
                        if candidate < rhs.get(s, _INF):
                            rhs[s] = candidate
                    self._update_vertex(s)
            else:  # underconsistent: forget g and let its predecessors look again
                g[u] = _INF
                for s, weight, hops in self._predecessors(u):
                    if s not in goals and rhs.get(s, _INF) == _plus(weight, hops, g_u):
                        rhs[s] = self._lookahead(s)
                    self._update_vertex(s)
                # rhs(u) does not depend on g(u), save through a self-loop, and then u is
                # one of its own predecessors above.
                self._update_vertex(u)

    def _solve(self) -> _Cost:
        if not self._goals:
            raise NoPlanError("goal-not-covered", "no goal node")
        if not self._entry:
            raise NoPlanError("start-not-covered", "no start node")
        self._compute_shortest_path()
        cost = self._g.get(self._source, _INF)
        if cost[0] == math.inf:
            raise NoPlanError("no-path", "no path from a start node to a goal node")
        return cost
