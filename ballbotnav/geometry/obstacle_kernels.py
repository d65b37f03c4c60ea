"""Compiled distances to obstacles held as arrays
(:class:`~ballbotnav.geometry.world.ObstacleGeometry`): circles exactly, polygons by their
edges. Kept apart from :mod:`ballbotnav.geometry.world` so that loading a map, and reporting
what is wrong with one, does not import numba."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["distances", "obstacle_distance"]


@njit(cache=True, inline="always")
def obstacle_distance(circles, edges, starts, velocity, x, y, t):  # pragma: no cover
    """Distance from the point ``(x, y)`` to the nearest obstacle at time ``t`` (0 inside)."""
    best = np.inf
    for c in range(circles.shape[0]):
        cx, cy = circles[c, 0] + circles[c, 3] * t, circles[c, 1] + circles[c, 4] * t
        best = min(best, max(math.hypot(x - cx, y - cy) - circles[c, 2], 0.0))
    for k in range(starts.shape[0] - 1):
        # The polygon moving forward is the point moving back.
        px, py = x - velocity[k, 0] * t, y - velocity[k, 1] * t
        inside = False
        for e in range(starts[k], starts[k + 1]):
            x0, y0, x1, y1 = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
            if (y0 > py) != (y1 > py) and px < x0 + (py - y0) * (x1 - x0) / (y1 - y0):
                inside = not inside
            best = min(best, _segment_distance(px, py, x0, y0, x1, y1))
        if inside:
            return 0.0
    return best


@njit(cache=True, inline="always")
def _segment_distance(px, py, x0, y0, x1, y1):  # pragma: no cover - compiled
    dx, dy = x1 - x0, y1 - y0
    length2 = dx * dx + dy * dy
    s = 0.0 if length2 == 0.0 else min(max(((px - x0) * dx + (py - y0) * dy) / length2, 0.0), 1.0)
    return math.hypot(px - (x0 + s * dx), py - (y0 + s * dy))


@njit(cache=True)
def distances(circles, edges, starts, velocity, points, times, out):  # pragma: no cover
    """``out[n]``: :func:`obstacle_distance` of point n at time n."""
    for n in range(points.shape[0]):
        out[n] = obstacle_distance(
            circles, edges, starts, velocity, points[n, 0], points[n, 1], times[n]
        )
