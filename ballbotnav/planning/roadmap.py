"""A roadmap through the free space that keeps clear of obstacles, and the route on it.

The roadmap is the medial axis of the free space, approximated by the Voronoi diagram of
points sampled along its boundary: the Voronoi edges that lie inside the free space run
midway between obstacles (and bounds), where the clearance is largest. Each node knows its
clearance; an edge is weighted by its length times ``1 + (CLEARANCE_WEIGHT / clearance)^2``,
so the shortest path prefers wide passages to narrow ones when the detour is short. The start
and the goal are joined to the nodes they see. The route is that path pulled taut
(:func:`pull_taut`) wherever the straighter line keeps the clearance the domains need.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Collection, Hashable
from dataclasses import dataclass
from functools import cached_property

import networkx as nx
import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ballbotnav.planning.freespace import FreeSpace

__all__ = [
    "CLEARANCE_WEIGHT",
    "Corridor",
    "Roadmap",
    "Route",
    "build_roadmap",
    "corridor_graph",
    "joined",
    "pull_taut",
    "route",
    "smooth",
]

logger = logging.getLogger(__name__)

CLEARANCE_WEIGHT = 0.8
"""Clearance [m] at which an edge costs twice its length (about what the full-size domain
needs on each side): an edge of clearance c costs its length times ``1 + (0.8 / c)^2``, so a
passage half as wide costs five times its length, and the route takes a wide way round
when the detour is less than that."""

_SPACING = 0.1
"""Boundary sample spacing [m] (coarsened on large maps to keep about 20 000 samples)."""

_MAX_SAMPLES = 20_000
_LINKS = 12
"""Nearest nodes tried when joining the start or the goal to the roadmap."""

_DIGITS = 6
"""Node coordinates are rounded to micrometres, which merges Voronoi vertices met twice."""


@dataclass(frozen=True, eq=False)
class Roadmap:
    """The medial-axis roadmap of a free space.

    Attributes
    ----------
    space : FreeSpace
    graph : networkx.Graph
        Nodes are ``(x, y)`` tuples with a ``clearance`` attribute [m]; edges carry
        ``length`` [m], ``clearance`` (the smallest along the edge) and ``weight``.
    """

    space: FreeSpace
    graph: nx.Graph

    def edges(self) -> NDArray[np.float64]:
        """The edges as segments, shape (E, 2, 2), in a fixed order."""
        segments = sorted(self.graph.edges())
        return np.array(segments, dtype=float).reshape(len(segments), 2, 2)


def _boundary_samples(space: FreeSpace) -> NDArray[np.float64]:
    boundary = space.region.boundary
    spacing = max(_SPACING, boundary.length / _MAX_SAMPLES)
    return shapely.get_coordinates(shapely.segmentize(boundary, spacing))


def _edge_weight(length: float, clearance: float) -> float:
    return length * (1.0 + (CLEARANCE_WEIGHT / max(clearance, 1e-3)) ** 2)


def build_roadmap(space: FreeSpace) -> Roadmap:
    """The Voronoi roadmap of ``space`` (empty when the free space is)."""
    graph = nx.Graph()
    if space.region.is_empty:
        return Roadmap(space, graph)
    samples = _boundary_samples(space)
    edges = shapely.voronoi_polygons(shapely.multipoints(samples), only_edges=True)
    segments = shapely.get_parts(edges)
    # Prepared, the region answers each of the tens of thousands of edges from its index: a
    # building-scale grid's region has thousands of holes (speckle), and unprepared, covers
    # took 25 s on a 2000 x 2000 px map.
    shapely.prepare(space.region)
    segments = segments[shapely.covers(space.region, segments)]
    coords = np.round(shapely.get_coordinates(segments).reshape(-1, 2, 2), _DIGITS)
    coords = coords[np.any(coords[:, 0] != coords[:, 1], axis=1)]
    ends = coords.reshape(-1, 2)
    mids = coords.mean(axis=1)
    clearance = space.clearance(ends).reshape(-1, 2)
    edge_clearance = np.minimum(clearance.min(axis=1), space.clearance(mids))
    lengths = np.linalg.norm(coords[:, 1] - coords[:, 0], axis=1)
    for (a, b), (ca, cb), c, n in zip(
        coords.tolist(),
        clearance.tolist(),
        edge_clearance.tolist(),
        lengths.tolist(),
        strict=True,
    ):
        a, b = tuple(a), tuple(b)
        graph.add_node(a, clearance=ca)
        graph.add_node(b, clearance=cb)
        graph.add_edge(a, b, length=n, clearance=c, weight=_edge_weight(n, c))
    logger.info("roadmap: %d nodes, %d edges", graph.number_of_nodes(), graph.number_of_edges())
    return Roadmap(space, graph)


def _join(roadmap: Roadmap, graph: nx.Graph, point: tuple[float, float]) -> bool:
    """Join ``point`` to the nearest roadmap nodes it sees (by a segment in free space)."""
    nodes = list(roadmap.graph.nodes)
    if not nodes:
        return False
    positions = np.array(nodes, dtype=float)
    count = min(len(nodes), _LINKS)
    _, index = cKDTree(positions).query(point, k=count)
    index = np.atleast_1d(index)
    gaps = roadmap.space.segment_clearance(np.asarray(point), positions[index])
    joined = False
    for k, gap in zip(index.tolist(), gaps.tolist(), strict=True):
        if gap < 0.0:
            continue
        length = float(np.linalg.norm(positions[k] - point))
        clearance = max(gap, 0.0)
        graph.add_edge(
            point,
            nodes[k],
            length=length,
            clearance=clearance,
            weight=_edge_weight(length, clearance),
        )
        joined = True
    return joined


def joined(roadmap: Roadmap, start: ArrayLike, goal: ArrayLike) -> nx.Graph:
    """A copy of the roadmap's graph with ``start`` and ``goal`` (nodes ``(x, y)``) joined to
    the nearest nodes they see."""
    graph = roadmap.graph.copy()
    for point in (start, goal):
        node = tuple(float(v) for v in np.asarray(point, dtype=float))
        graph.add_node(node, clearance=float(roadmap.space.clearance(np.array(node))))
        _join(roadmap, graph, node)
    return graph


def route(roadmap: Roadmap, start: ArrayLike, goal: ArrayLike) -> NDArray[np.float64] | None:
    """The clearance-weighted shortest path from ``start`` to ``goal``, shape (K, 2), through
    the roadmap; None when start and goal are not connected in it."""
    graph = joined(roadmap, start, goal)
    a, b = (tuple(float(v) for v in np.asarray(p, dtype=float)) for p in (start, goal))
    try:
        nodes = nx.shortest_path(graph, a, b, weight="weight")
    except nx.NetworkXNoPath:
        return None
    return np.array(nodes, dtype=float)


@dataclass(frozen=True)
class Corridor:
    """A chain of roadmap edges between two junctions: its polyline (first node to last),
    length [m], smallest clearance [m] and summed weight."""

    nodes: tuple[tuple[float, float], ...]
    length: float
    clearance: float
    weight: float

    def points(self, start: tuple[float, float]) -> list[tuple[float, float]]:
        """The polyline walked from the end ``start``."""
        return list(self.nodes) if self.nodes[0] == start else list(self.nodes[::-1])


def corridor_graph(graph: nx.Graph, keep: Collection[Hashable] = ()) -> nx.MultiGraph:
    """The roadmap contracted: dead ends pruned (but the nodes of ``keep`` and the way to
    them), then every chain of degree-2 nodes replaced by one :class:`Corridor` edge between
    the junctions it joins (attribute ``corridor``; ``weight``, ``length`` and
    ``clearance`` as the roadmap's edges). Parallel corridors round an obstacle stay apart:
    they are different ways."""
    graph = graph.copy()
    keep = set(keep)
    leaves = [n for n in graph if graph.degree(n) <= 1 and n not in keep]
    while leaves:
        node = leaves.pop()
        if node not in graph:
            continue
        neighbours = list(graph.neighbors(node))
        graph.remove_node(node)
        leaves += [m for m in neighbours if graph.degree(m) <= 1 and m not in keep]
    junctions = {n for n in graph if graph.degree(n) != 2} | (keep & set(graph))
    corridors = nx.MultiGraph()
    corridors.add_nodes_from(junctions)
    seen: set[frozenset] = set()
    for component in nx.connected_components(graph):
        if not junctions & component:
            junctions.add(next(iter(sorted(component))))  # a loop with no junction on it
            corridors.add_node(max(junctions & component))
    for u in sorted(junctions):
        for v in sorted(graph.neighbors(u)):
            if frozenset((u, v)) in seen:
                continue
            chain = [u, v]
            seen.add(frozenset((u, v)))
            while chain[-1] not in junctions:
                here, before = chain[-1], chain[-2]
                nxt = next(m for m in graph.neighbors(here) if m != before)
                seen.add(frozenset((here, nxt)))
                chain.append(nxt)
            edges = [graph.edges[a, b] for a, b in itertools.pairwise(chain)]
            corridor = Corridor(
                tuple(chain),
                sum(e["length"] for e in edges),
                min(e["clearance"] for e in edges),
                sum(e["weight"] for e in edges),
            )
            corridors.add_edge(
                u,
                chain[-1],
                corridor=corridor,
                weight=corridor.weight,
                length=corridor.length,
                clearance=corridor.clearance,
            )
    return corridors


def pull_taut(space: FreeSpace, path: ArrayLike, wanted: float) -> NDArray[np.float64]:
    """``path`` (K, 2) with its detours cut: from each kept vertex, a farther vertex reached
    by a segment whose clearance is at least ``wanted`` [m], or at least the smallest
    clearance of the vertices it replaces (so a narrow passage keeps its middle).

    The farther vertex is found by galloping (the 1st, 2nd, 4th, ... later vertex) and then
    bisection: the end of the first run of reachable vertices, in O(log K) segment tests a
    step, where testing every later vertex costs O(K) (a medial-axis path on a building-sized
    grid has about ten vertices a metre).
    """
    path = np.asarray(path, dtype=float)
    vertex_clearance = space.clearance(path)
    kept = [0]
    i = 0
    while i < len(path) - 1:
        passed = np.minimum.accumulate(vertex_clearance[i + 1 :])
        need = np.maximum(np.minimum(wanted, np.minimum(passed, vertex_clearance[i]) - 1e-9), 0.0)

        def reaches(step: int, i: int = i, need: NDArray[np.float64] = need) -> bool:
            return bool(space.segments_clear(path[i], path[i + step], need[step - 1]))

        last = len(path) - 1 - i
        good, step = 0, 1
        while step <= last and reaches(step):
            good, step = step, min(2 * step, last) if step < last else last + 1
        bad = min(step, last + 1)
        while bad - good > 1:
            middle = (good + bad) // 2
            good, bad = (middle, bad) if reaches(middle) else (good, middle)
        i += max(good, 1)
        kept.append(i)
    return path[kept]


@dataclass(frozen=True, eq=False)
class Route:
    """A polyline route with its arclength: where policies are placed along it.

    Attributes
    ----------
    points : ndarray, shape (K, 2)
        Vertices from the start to the goal [m].
    """

    points: NDArray[np.float64]

    @cached_property
    def arclength(self) -> NDArray[np.float64]:
        """Distance along the route at each vertex [m], shape (K,)."""
        steps = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(steps)])

    @cached_property
    def length(self) -> float:
        """Total length [m]."""
        return float(self.arclength[-1])

    def point(self, s: ArrayLike) -> NDArray[np.float64]:
        """Points at distances ``s`` (...) along the route (clamped to its ends), (..., 2)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        along = self.arclength
        return np.stack(
            [np.interp(s, along, self.points[:, 0]), np.interp(s, along, self.points[:, 1])],
            axis=-1,
        )

    def heading(self, s: ArrayLike, window: float) -> NDArray[np.float64]:
        """Direction of travel at ``s`` [rad]: of the chord from ``s - window`` to
        ``s + window`` (a tangent smoothed over the window, defined at corners too)."""
        s = np.asarray(s, dtype=float)
        chord = self.point(s + window) - self.point(s - window)
        return np.arctan2(chord[..., 1], chord[..., 0])


_SMOOTH_STEP = 0.25
"""Spacing of the points of a smoothed route [m]."""

_SMOOTH_ITERATIONS = 400


def smooth(space: FreeSpace, path: ArrayLike, wanted: float) -> NDArray[np.float64]:
    """``path`` (K, 2) resampled every 0.25 m and smoothed by repeated averaging (each point
    moves halfway to the midpoint of its neighbours, the ends fixed), a move kept only where
    the point's clearance stays at least ``wanted`` [m] or what it was: corners round off as
    far as the free space allows, and a narrow passage keeps its middle."""
    path = np.asarray(path, dtype=float)
    line = shapely.segmentize(shapely.LineString(path), _SMOOTH_STEP)
    points = shapely.get_coordinates(line)
    if len(points) < 3:
        return points
    clearance = space.clearance(points)
    for _ in range(_SMOOTH_ITERATIONS):
        inner = points[1:-1]
        moved = 0.5 * inner + 0.25 * (points[:-2] + points[2:])
        gap = space.clearance(moved)
        ok = gap >= np.minimum(wanted, clearance[1:-1]) - 1e-9
        points[1:-1] = np.where(ok[:, None], moved, inner)
        clearance[1:-1] = np.where(ok, gap, clearance[1:-1])
    return points
