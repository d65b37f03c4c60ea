"""A* over the prepares graph (paper Sec. IV-D): the cheapest policy sequence.

:func:`plan_sequence` searches a networkx graph; :func:`plan_sequence_arrays` the same graph
as arrays (the planner's, which makes no networkx graph of 10^5 nodes to search it), and
finds the same path: it is networkx's A*, step for step, ties broken alike.
"""

from __future__ import annotations

import heapq
import itertools
import logging
from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ballbotnav.errors import NoPlanError

if TYPE_CHECKING:
    import networkx as nx

__all__ = ["Route", "plan_sequence", "plan_sequence_arrays"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Route:
    """An optimal policy sequence: node ids in execution order, its total cost and the cost
    of each step (entering the first node, then each edge)."""

    path: tuple[Hashable, ...]
    cost: float
    steps: tuple[float, ...] = ()


class _Terminal:
    """The virtual source (or sink) node added for the search; never equal to a real node."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return f"<{self.name}>"


def plan_sequence(
    graph: nx.DiGraph,
    start: Mapping[Hashable, float],
    goal: Iterable[Hashable],
    *,
    heuristic: Callable[[Hashable], float] | None = None,
    weight: str = "weight",
) -> Route:
    """Cheapest path from any start node to any goal node, by A* (``networkx.astar_path``).

    Parameters
    ----------
    graph : networkx.DiGraph
        The prepares graph; it is left as it was (two terminal nodes are added during the
        search and removed before returning, so do not search one graph from two threads).
    start : mapping of node to float
        The start nodes and the cost of entering each.
    goal : iterable of nodes
        The goal nodes; reaching any of them ends the path at no extra cost.
    heuristic : callable, optional
        Lower bound on the cost from a node to the nearest goal node (admissible, so the path
        is optimal); None searches with 0 (Dijkstra).
    weight : str
        Edge attribute holding the cost.

    Returns
    -------
    Route

    Raises
    ------
    NoPlanError
        ``start-not-covered`` when ``start`` is empty, ``goal-not-covered`` when ``goal`` is
        empty, ``no-path`` when no goal node is reachable.
    ValueError
        When a start or goal node is not in the graph.
    """
    goals = list(goal)
    unknown = [n for n in [*start, *goals] if n not in graph]
    if unknown:
        raise ValueError(f"nodes not in the graph: {unknown!r}")
    if not start:
        raise NoPlanError("start-not-covered", "no domain contains the start state")
    if not goals:
        raise NoPlanError("goal-not-covered", "no goal domain")
    import networkx as nx  # a plan searches arrays; only this search needs networkx

    source, sink = _Terminal("start"), _Terminal("goal")

    def estimate(node: Hashable, _target: Hashable) -> float:
        if heuristic is None or isinstance(node, _Terminal):
            return 0.0
        return heuristic(node)

    # The terminals are added for the search and removed after it, whatever happens: cheaper
    # than copying a graph of 10^5 nodes, at the price of not sharing it with another thread.
    graph.add_weighted_edges_from(((source, n, c) for n, c in start.items()), weight=weight)
    graph.add_weighted_edges_from(((n, sink, 0.0) for n in goals), weight=weight)
    try:
        path = nx.astar_path(graph, source, sink, heuristic=estimate, weight=weight)
    except nx.NetworkXNoPath:
        raise NoPlanError("no-path", "no prepares path from a start node to a goal node") from None
    finally:
        graph.remove_nodes_from([source, sink])
    inner = tuple(path[1:-1])
    edges = [graph[a][b][weight] for a, b in itertools.pairwise(inner)]
    steps = tuple(float(c) for c in (start[inner[0]], *edges))
    return Route(path=inner, cost=float(start[inner[0]] + sum(edges)), steps=steps)


def plan_sequence_arrays(
    indptr: Sequence[int],
    targets: Sequence[int],
    weights: Sequence[float],
    start: Mapping[int, float],
    goal: Iterable[int],
    *,
    heuristic: Callable[[int], float] | None = None,
) -> Route:
    """:func:`plan_sequence` on a graph of nodes ``0 .. n-1`` given as arrays (CSR): the
    edges of node ``u`` go to ``targets[indptr[u]:indptr[u + 1]]`` with those ``weights``,
    in that order (networkx's adjacency order). The same search as networkx's
    ``astar_path`` from a virtual source (edges to ``start``, in its order, at its costs) to
    a virtual sink (an edge from each goal, after its own edges, at no cost), so the same
    path, ties included.

    Raises
    ------
    NoPlanError
        As :func:`plan_sequence`.
    """
    goals = set(goal)
    if not start:
        raise NoPlanError("start-not-covered", "no domain contains the start state")
    if not goals:
        raise NoPlanError("goal-not-covered", "no goal domain")
    source, sink = -1, -2
    h = heuristic or (lambda node: 0.0)
    counter = itertools.count()
    queue: list[tuple[float, int, int, float, int | None]] = [(0, next(counter), source, 0, None)]
    enqueued: dict[int, tuple[float, float]] = {}
    explored: dict[int, int | None] = {}
    while queue:
        _, _, node, dist, parent = heapq.heappop(queue)
        if node == sink:
            path = [parent]
            while (parent := explored[parent]) != source:
                path.append(parent)
            path.reverse()
            return _route(path, start, indptr, targets, weights)
        if node in explored:
            if explored[node] is None:
                continue
            if enqueued[node][0] < dist:
                continue
        explored[node] = parent
        if node == source:
            edges = list(start.items())
        else:
            lo, hi = indptr[node], indptr[node + 1]
            edges = list(zip(targets[lo:hi], weights[lo:hi], strict=True))
            if node in goals:
                edges.append((sink, 0.0))
        for neighbor, cost in edges:
            ncost = dist + cost
            if neighbor in enqueued:
                qcost, estimate = enqueued[neighbor]
                if qcost <= ncost:
                    continue
            else:
                estimate = 0.0 if neighbor == sink else h(neighbor)
            enqueued[neighbor] = ncost, estimate
            heapq.heappush(queue, (ncost + estimate, next(counter), neighbor, ncost, node))
    raise NoPlanError("no-path", "no prepares path from a start node to a goal node")


def _route(
    path: list[int],
    start: Mapping[int, float],
    indptr: Sequence[int],
    targets: Sequence[int],
    weights: Sequence[float],
) -> Route:
    edges = []
    for a, b in itertools.pairwise(path):
        lo, hi = indptr[a], indptr[a + 1]
        edges.append(weights[lo + list(targets[lo:hi]).index(b)])
    steps = tuple(float(c) for c in (start[path[0]], *edges))
    return Route(path=tuple(path), cost=float(start[path[0]] + sum(edges)), steps=steps)
