"""Stations of a policy library and the ways between them: the free space's medial axis as a
graph of junctions and dead ends joined by corridors.

A library (:mod:`~ballbotnav.placement.library`) rests the robot at stations and flows it
along the ways between them, so its stations are where the roadmap branches (junctions,
where a route may turn into another corridor) and where it ends (dead ends, where a route
may end). The medial-axis roadmap (:mod:`~ballbotnav.planning.roadmap`) is first cut to the
edges the narrowest domain fits, then its spurs shorter than :data:`SPUR` are pruned (the
medial axis of a rectangle sends one into each corner: no way leads there), as are those
that narrow into a corner all along (:data:`CORNER`); junctions closer than :data:`MERGE`
merge into one station (the widest place among them), and a loop with a single junction on
it gets a second station halfway round, so that every way joins two stations.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import networkx as nx
import numpy as np
from numpy.typing import NDArray

from ballbotnav.planning.roadmap import Corridor, Roadmap, corridor_graph

__all__ = ["CORNER", "MERGE", "SPUR", "Station", "StationWay", "Stations", "stations"]

SPUR = 1.5
"""Dead-end branches of the medial axis shorter than this [m] are pruned."""

CORNER = 0.5
"""A dead-end branch whose clearance falls by this much per metre of it runs into a corner
(into a right-angled one it falls by 0.71 m per metre) and is pruned."""

MERGE = 2.0
"""Junctions joined by a corridor shorter than this [m] are one station: a door and the
hall it opens on, the two ends of a speck of a scan."""


@dataclass(frozen=True)
class Station:
    """A rest point of the library: where (x, y) [m] and the robot's clearance there [m]."""

    position: tuple[float, float]
    clearance: float


@dataclass(frozen=True)
class StationWay:
    """A corridor between stations ``a`` and ``b`` (indices): its polyline from a to b,
    shape (K, 2), length and smallest clearance [m]."""

    a: int
    b: int
    points: NDArray[np.float64]
    length: float
    clearance: float


@dataclass(frozen=True)
class Stations:
    """The stations of a free space and the ways between them."""

    stations: tuple[Station, ...]
    ways: tuple[StationWay, ...]

    @property
    def positions(self) -> NDArray[np.float64]:
        """The stations' positions, shape (S, 2)."""
        return np.array([s.position for s in self.stations], dtype=float).reshape(-1, 2)


def _pruned(graph: nx.Graph) -> nx.Graph:
    """``graph`` without the dead-end branches that lead nowhere, pruned round after round (a
    junction whose spurs are gone may end a long branch, which stays): those shorter than
    :data:`SPUR`, and those that narrow all the way, into a corner (their clearance falls by
    at least :data:`CORNER` of their length; a dead-end corridor keeps its width)."""
    graph = graph.copy()
    clearance = nx.get_node_attributes(graph, "clearance")
    while True:
        cut = []
        for leaf in [n for n in graph if graph.degree(n) == 1]:
            branch, length = [leaf], 0.0
            while graph.degree(branch[-1]) <= 2:
                ahead = [m for m in graph.neighbors(branch[-1]) if m not in branch[-2:]]
                if not ahead:
                    break
                length += float(np.hypot(*np.subtract(ahead[0], branch[-1])))
                branch.append(ahead[0])
            narrows = clearance[branch[-1]] - clearance[leaf] >= CORNER * length
            if graph.degree(branch[-1]) > 2 and (length < SPUR or narrows):
                cut += branch[:-1]
        if not cut:
            return graph
        graph.remove_nodes_from(cut)


def _clusters(corridors: nx.MultiGraph) -> dict[tuple[float, float], int]:
    """Each junction's station: junctions joined by corridors shorter than :data:`MERGE`
    share one, numbered in the order of their sorted positions."""
    short = nx.Graph()
    short.add_nodes_from(corridors)
    short.add_edges_from(
        (u, v) for u, v, c in corridors.edges(data="length") if u != v and c < MERGE
    )
    groups = sorted(sorted(group) for group in nx.connected_components(short))
    return {node: k for k, group in enumerate(groups) for node in group}


def stations(roadmap: Roadmap, need: float) -> Stations:
    """The stations of ``roadmap`` and the ways between them, through the roadmap edges whose
    clearance is at least ``need`` [m] (the narrowest domain's); every station in a
    component of the free space with a way."""
    graph = roadmap.graph
    wide = graph.edge_subgraph(
        [e for e in graph.edges if graph.edges[e]["clearance"] >= need]
    ).copy()
    pruned = _pruned(wide)
    keep = [n for n in pruned if pruned.degree(n) == 1]
    corridors = corridor_graph(pruned, keep)
    cluster = _clusters(corridors)
    members: dict[int, list[tuple[float, float]]] = {}
    for node, k in cluster.items():
        members.setdefault(k, []).append(node)
    clearance = nx.get_node_attributes(graph, "clearance")
    centre = {k: max(nodes, key=lambda n: (clearance[n], n)) for k, nodes in members.items()}
    found = [Station(centre[k], float(clearance[centre[k]])) for k in sorted(centre)]
    ways: list[StationWay] = []
    for u, v, corridor in sorted(corridors.edges(data="corridor"), key=_edge_order):
        a, b = cluster[u], cluster[v]
        if a == b and corridor.length < MERGE:
            continue
        inside = [
            _inside(pruned, centre[a], u),
            corridor.points(u)[1:-1],
            _inside(pruned, v, centre[b]),
        ]
        points = np.array([p for part in inside for p in part], dtype=float)
        points = points[np.r_[True, np.any(np.diff(points, axis=0) != 0.0, axis=1)]]
        if a == b:  # a loop: a station halfway round it
            half = _halfway(points)
            found.append(
                Station(
                    tuple(points[half].tolist()),
                    float(clearance.get(tuple(points[half].tolist()), corridor.clearance)),
                )
            )
            c = len(found) - 1
            ways.append(_way(a, c, points[: half + 1], corridor))
            ways.append(_way(c, b, points[half:], corridor))
        else:
            ways.append(_way(a, b, points, corridor))
    return Stations(tuple(found), tuple(ways))


def _inside(graph: nx.Graph, a: tuple[float, float], b: tuple[float, float]) -> list:
    """The shortest way from junction ``a`` to junction ``b`` of one station, through the
    roadmap (both ends included)."""
    return nx.shortest_path(graph, a, b, weight="length")


def _edge_order(edge: tuple) -> tuple:
    u, v, corridor = edge
    return (min(u, v), max(u, v), corridor.nodes)


def _halfway(points: NDArray[np.float64]) -> int:
    """The vertex of the polyline nearest its middle (by length), never an end."""
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    return int(np.clip(np.argmin(np.abs(s - s[-1] / 2.0)), 1, len(points) - 2))


def _way(a: int, b: int, points: NDArray[np.float64], corridor: Corridor) -> StationWay:
    length = float(sum(np.hypot(*(q - p)) for p, q in itertools.pairwise(points)))
    return StationWay(a, b, points, length, corridor.clearance)
