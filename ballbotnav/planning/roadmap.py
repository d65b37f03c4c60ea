"""A roadmap through the free space that keeps clear of obstacles, and the route on it.

The roadmap is the medial axis of the free space, approximated by the Voronoi diagram of
points sampled along its boundary: the Voronoi edges that lie inside the free space run
midway between obstacles (and bounds), where the clearance is largest. Each node knows its
clearance; an edge is weighted by its length times ``1 + CLEARANCE_WEIGHT / clearance``, so
the shortest path prefers wide passages to narrow ones when the detour is short. The start
and the goal are joined to the nodes they see. The route is that path pulled taut
(:func:`pull_taut`) wherever the straighter line keeps the clearance the domains need.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import networkx as nx
import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ballbotnav.planning.freespace import FreeSpace

__all__ = [
    "CLEARANCE_WEIGHT",
    "Roadmap",
    "Route",
    "build_roadmap",
    "pull_taut",
    "round_corners",
    "route",
]

logger = logging.getLogger(__name__)

CLEARANCE_WEIGHT = 0.3
"""Metres of clearance at which an edge costs twice its length."""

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
    return length * (1.0 + CLEARANCE_WEIGHT / max(clearance, 1e-3))


def build_roadmap(space: FreeSpace) -> Roadmap:
    """The Voronoi roadmap of ``space`` (empty when the free space is)."""
    graph = nx.Graph()
    if space.region.is_empty:
        return Roadmap(space, graph)
    samples = _boundary_samples(space)
    edges = shapely.voronoi_polygons(shapely.multipoints(samples), only_edges=True)
    segments = shapely.get_parts(edges)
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


def route(roadmap: Roadmap, start: ArrayLike, goal: ArrayLike) -> NDArray[np.float64] | None:
    """The clearance-weighted shortest path from ``start`` to ``goal``, shape (K, 2).

    A straight segment when it lies in the free space; else through the roadmap. None when
    start and goal are not connected in it.
    """
    a = tuple(float(v) for v in np.asarray(start, dtype=float))
    b = tuple(float(v) for v in np.asarray(goal, dtype=float))
    graph = roadmap.graph.copy()
    graph.add_node(a, clearance=float(roadmap.space.clearance(np.array(a))))
    graph.add_node(b, clearance=float(roadmap.space.clearance(np.array(b))))
    _join(roadmap, graph, a)
    _join(roadmap, graph, b)
    try:
        nodes = nx.shortest_path(graph, a, b, weight="weight")
    except nx.NetworkXNoPath:
        return None
    return np.array(nodes, dtype=float)


def pull_taut(space: FreeSpace, path: ArrayLike, wanted: float) -> NDArray[np.float64]:
    """``path`` (K, 2) with its detours cut: from each kept vertex, the farthest later vertex
    reached by a segment whose clearance is at least ``wanted`` [m], or at least the
    smallest clearance of the vertices it replaces (so a narrow passage keeps its middle)."""
    path = np.asarray(path, dtype=float)
    vertex_clearance = space.clearance(path)
    kept = [0]
    i = 0
    while i < len(path) - 1:
        later = np.arange(i + 1, len(path))
        gaps = space.segment_clearance(path[i], path[later])
        passed = np.minimum.accumulate(vertex_clearance[later])
        need = np.minimum(wanted, np.minimum(passed, vertex_clearance[i]) - 1e-9)
        ok = np.flatnonzero(gaps >= np.maximum(need, 0.0))
        i = int(later[ok[-1]]) if ok.size else i + 1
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

    @property
    def arclength(self) -> NDArray[np.float64]:
        """Distance along the route at each vertex [m], shape (K,)."""
        steps = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(steps)])

    @property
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


_ARC_STEP = 0.1
"""Largest spacing of the points of a rounded corner [m]."""


def _fillet(a, b, c, radius: float) -> NDArray[np.float64] | None:
    """Points of the arc of ``radius`` tangent to segments b->a and b->c, or None if the
    tangent points would fall outside half of either segment."""
    u, w = a - b, c - b
    lu, lw = float(np.linalg.norm(u)), float(np.linalg.norm(w))
    u, w = u / lu, w / lw
    angle = math.acos(float(np.clip(u @ w, -1.0, 1.0)))
    turn = math.pi - angle
    if turn < 1e-3:
        return np.empty((0, 2))
    tangent = radius / math.tan(angle / 2)
    if tangent > 0.5 * min(lu, lw):
        return None
    bisector = (u + w) / np.linalg.norm(u + w)
    centre = b + bisector * radius / math.sin(angle / 2)
    p, q = b + u * tangent - centre, b + w * tangent - centre
    start, sweep = math.atan2(p[1], p[0]), math.atan2(q[1], q[0]) - math.atan2(p[1], p[0])
    sweep = (sweep + math.pi) % (2 * math.pi) - math.pi
    count = max(2, math.ceil(abs(sweep) * radius / _ARC_STEP) + 1)
    phi = start + sweep * np.linspace(0.0, 1.0, count)
    return centre + radius * np.stack([np.cos(phi), np.sin(phi)], axis=-1)


def round_corners(
    space: FreeSpace, path: ArrayLike, wanted: float, largest: float = 4.0
) -> NDArray[np.float64]:
    """``path`` (K, 2) with each corner replaced by the widest circular arc (radius up to
    ``largest`` [m], halved until it fits) that keeps the clearance of the corner or
    ``wanted`` [m], whichever is less; a corner with no such arc stays sharp."""
    path = np.asarray(path, dtype=float)
    out = [path[0]]
    for k in range(1, len(path) - 1):
        need = min(wanted, float(space.clearance(path[k])))
        radius, arc = largest, None
        while radius >= 0.05 and arc is None:
            arc = _fillet(path[k - 1], path[k], path[k + 1], radius)
            if arc is not None and len(arc) > 1:
                gaps = space.segment_clearance(arc[:-1], arc[1:])
                arc = arc if gaps.min() >= need - 1e-9 else None
            radius /= 2
        out.extend(arc if arc is not None and len(arc) else [path[k]])
    out.append(path[-1])
    return np.array(out)
