"""Ways from the start to the goal through the free space, and the passages that bind them.

The ways are shortest paths through the roadmap (:mod:`ballbotnav.planning.roadmap`), each
found with the roadmap's edges along the ways already found made dearer, so that it goes
round the obstacles on other sides where that is not much longer. Ways that barely differ
(round a speck of a scan, either side of it) count once. With ``need``, a roadmap edge
narrower than the clearance the narrowest domain needs is left out, except near the start
and the goal, where small start and stop policies go: so a way that fits is found however
much shorter a too-narrow one is.

Each way's *binding passage* is where its clearance is least (its ends left out): how wide
the passage is there, wall to wall, and what makes it, the nearest obstacle on either side.

A start close to a wall gets an *exit*: the way leaves it straight away from the nearest
obstacle until it is clear (:func:`exits`), so that the small policies that fit there need
not follow the wall. A goal gets none: the stop policy that ends there reaches farther ahead
of its tip than beside it, so a goal beside a wall is best approached along it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import networkx as nx
import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from ballbotnav.geometry.grid_field import CELL_NAMES
from ballbotnav.planning.freespace import FreeSpace
from ballbotnav.planning.roadmap import Roadmap, Route, joined

__all__ = ["Passage", "binding_passage", "exits", "ways"]

_ATTEMPTS = 3
"""Shortest paths tried for each way wanted."""

_PENALTY = 4.0
"""Each way found makes the roadmap edges along it this much dearer for the next."""

_DISTINCT = 1.5
"""A way is new when this much of it [m] lies off the ways found already..."""

_APART = 0.5
"""... by more than this [m]."""

_PROFILE_STEP = 0.05
"""Spacing of the route points whose clearance is measured [m]."""

_EXIT_STEPS = 40
"""Points an exit's ray is measured at."""

_EXIT_DIRECTIONS = 32
"""Directions an exit is looked for in."""


@dataclass(frozen=True)
class Passage:
    """A passage of a route: its width wall to wall [m], the robot's clearance there [m],
    where it is (x, y), the two obstacles (or walls, or kinds of grid cells) either side of
    it and the nearest point of each."""

    width: float
    clearance: float
    where: tuple[float, float]
    sides: tuple[str, str]
    side_points: tuple[tuple[float, float], tuple[float, float]]

    def text(self) -> str:
        """The passage in words: its width, where, and between what (a grid's cells by
        where they are: they have no names)."""
        named = [
            name if name not in CELL_NAMES.values() else f"{name} at ({x:.2f}, {y:.2f})"
            for name, (x, y) in zip(self.sides, self.side_points, strict=True)
        ]
        x, y = self.where
        return f"{self.width:.2f} m wide at ({x:.2f}, {y:.2f}), between {named[0]} and {named[1]}"


def ways(
    roadmap: Roadmap,
    start: ArrayLike,
    goal: ArrayLike,
    *,
    count: int,
    need: float | None = None,
    ends: float = 1.0,
) -> list[NDArray[np.float64]]:
    """Up to ``count`` distinct ways from ``start`` to ``goal`` through the roadmap, cheapest
    (clearance-weighted length) first, each a polyline (K, 2); with ``need`` [m], only
    through roadmap edges whose clearance is at least that, but within ``ends`` [m] of the
    start or the goal."""
    a, b = (tuple(float(v) for v in np.asarray(p, dtype=float)) for p in (start, goal))
    graph = joined(roadmap, a, b)
    near = shapely.MultiPoint([a, b]).buffer(ends)
    edges = list(graph.edges)
    lines = shapely.linestrings(np.array(edges, dtype=float).reshape(-1, 2, 2))
    if need is not None:
        clearance = np.array([graph.edges[e]["clearance"] for e in edges])
        narrow = (clearance < need) & ~shapely.intersects(near, lines)
        graph.remove_edges_from([e for e, cut in zip(edges, narrow, strict=True) if cut])
    found: list[NDArray[np.float64]] = []
    taken = shapely.GeometryCollection()
    apart = taken  # within _APART of the ways found
    for _ in range(_ATTEMPTS * count):
        try:
            nodes = nx.shortest_path(graph, a, b, weight="weight")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            break
        line = np.array(nodes, dtype=float)
        shape = shapely.LineString(line)
        if not found or shape.difference(apart).length >= _DISTINCT:
            found.append(line)
            taken = shapely.union(taken, shape)
            apart = taken.buffer(_APART)
            if len(found) == count:
                break
        # The next way keeps off this one (but near the ends, which every way shares).
        corridor = shape.buffer(_APART).difference(near)
        shapely.prepare(corridor)
        steps = list(itertools.pairwise(nodes))
        hit = shapely.intersects(corridor, shapely.linestrings(np.array(steps).reshape(-1, 2, 2)))
        for (u, v), penalised in zip(steps, hit.tolist(), strict=True):
            if penalised:
                graph.edges[u, v]["weight"] *= _PENALTY
    return found


def binding_passage(space: FreeSpace, route: Route, ends: float = 0.5) -> Passage:
    """Where the route's clearance is least (leaving out ``ends`` [m] at each end: a start
    or goal near a wall is no passage), with the width and the obstacles there."""
    length = route.length
    lo, hi = (ends, length - ends) if length > 2 * ends else (0.0, length)
    s = np.linspace(lo, hi, max(2, int((hi - lo) / _PROFILE_STEP) + 1))
    points = route.point(s)
    clearance = space.clearance(points)
    k = int(np.argmin(clearance))
    width, sides, side_points = space.passage(points[k])
    where = (float(points[k, 0]), float(points[k, 1]))
    return Passage(width, float(clearance[k]), where, sides, side_points)


def exits(
    space: FreeSpace, points: ArrayLike, clear: float, reach: float = 1.0
) -> NDArray[np.float64]:
    """Where the way ``points`` (K, 2) should first head from its start when that is closer
    than ``clear`` [m] to an obstacle, as an array (1, 2); (0, 2) for a start already clear.

    Of the straight lines out of the start (every 360/:data:`_EXIT_DIRECTIONS` degrees, at
    most ``reach`` [m] long) along which the clearance keeps growing, the one that reaches
    ``clear`` soonest, to where it does; if none does, the one that gets clearest, to where
    its clearance stops growing. Straight away from a wall, diagonally out of a corner.
    """
    start = np.asarray(points, dtype=float)[0]
    if float(space.clearance(start[None])[0]) >= clear:
        return np.empty((0, 2))
    angles = np.linspace(0.0, 2.0 * np.pi, _EXIT_DIRECTIONS, endpoint=False)
    t = np.linspace(0.0, reach, _EXIT_STEPS + 1)
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    rays = start + t[None, :, None] * directions[:, None, :]
    gain = space.clearance(rays.reshape(-1, 2)).reshape(rays.shape[:2])
    # Along each ray, as far as the clearance keeps growing (by half the step at least).
    growing = np.diff(gain, axis=1) > 0.5 * (t[1] - t[0])
    stops = np.where(growing.all(axis=1), len(t) - 1, np.argmin(growing, axis=1))
    held = np.arange(len(t))[None, :] <= stops[:, None]
    enough = held & (gain >= clear)
    if enough.any():
        first = np.where(enough.any(axis=1), np.argmax(enough, axis=1), len(t))
        soonest = np.flatnonzero(first == first.min())
        # Of the rays clear at the same step, the clearest there: the most direct way out.
        ray = int(soonest[np.argmax(gain[soonest, first.min()])])
        k = int(first[ray])
    else:
        ray = int(np.argmax(gain[np.arange(len(angles)), stops]))
        k = int(stops[ray])
    return rays[ray, k : k + 1] if k > 0 else np.empty((0, 2))
