"""A* over the prepares graph (paper Sec. IV-D): the cheapest policy sequence."""

from __future__ import annotations

import itertools
import logging
from collections.abc import Callable, Hashable, Iterable, Mapping
from dataclasses import dataclass

import networkx as nx

from ballbotnav.errors import NoPlanError

__all__ = ["Route", "plan_sequence"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Route:
    """An optimal policy sequence: node ids in execution order and its total cost."""

    path: tuple[Hashable, ...]
    cost: float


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
    cost = start[inner[0]] + sum(graph[a][b][weight] for a, b in itertools.pairwise(inner))
    return Route(path=inner, cost=float(cost))
