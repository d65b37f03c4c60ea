"""Compiled distances to obstacles, for the executor's loop (one call per robot and step).

Three kernels, each a pure function of arrays built once per map:

- :func:`moving_distance`: obstacles moving at a constant velocity (few), exactly: circles as
  centre and radius, polygons by the edges of all their rings (a point inside by ray
  casting), at time ``t``;
- :func:`polygon_field_distance`: a :class:`~ballbotnav.geometry.polygon_field.PolygonField`
  through its bucket index (:class:`PolygonKernel`): a point looks only at the primitives
  listed in its bucket, so the cost does not grow with the number of obstacles; exact up to
  the kernel's ``cutoff`` (a point farther than that from every obstacle gets ``cutoff``);
- :func:`grid_field_distance`: a :class:`~ballbotnav.geometry.grid_field.GridField` through
  its distance lattice (:class:`GridKernel`): one lookup certifies a point farther than the
  cutoff; nearer, the few blocked cells within reach are searched and the distance is exact.

:func:`static_distance` is the distance the executor tests its robots against: the walls and
static obstacles of whichever field the map has. Kept apart from the field modules so that
loading a map, and reporting what is wrong with one, does not import numba.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = [
    "GridKernel",
    "MovingKernel",
    "ObstacleKernel",
    "PolygonKernel",
    "StaticKernel",
    "distances",
    "grid_distances",
    "grid_field_distance",
    "grid_segments_clear",
    "moving_distance",
    "obstacle_distance",
    "polygon_field_distance",
    "static_distance",
]


class MovingKernel(NamedTuple):
    """Moving obstacles as arrays: ``circles`` (C, 5) rows ``[cx, cy, radius, vx, vy]``;
    ``edges`` (E, 4) rows ``[x0, y0, x1, y1]`` of every ring of every polygon, polygon k owning
    rows ``starts[k]`` to ``starts[k + 1]``; ``velocity`` (P, 2). Positions at t = 0."""

    circles: NDArray[np.float64]
    edges: NDArray[np.float64]
    starts: NDArray[np.int64]
    velocity: NDArray[np.float64]


class PolygonKernel(NamedTuple):
    """A polygon field's bucket index.

    ``frame`` is ``(x0, y0, size, nx, ny)``: buckets of ``size`` m from ``(x0, y0)``, ``nx``
    by ``ny`` of them, bucket ``k = iy * nx + ix``. ``bounds`` ``(xmin, ymin, xmax, ymax)`` are
    walls (infinite without). Bucket k lists the circles ``circle_index[circle_start[k]:
    circle_start[k + 1]]`` (rows ``[cx, cy, radius]`` of ``circles``) and, per polygon near it,
    an entry e in ``entry_start[k]:entry_start[k + 1]``: whether the bucket's reference point
    ``reference[k]`` lies inside that polygon (``entry_inside[e]``) and the polygon's edges
    near the bucket, ``edge_index[edge_start[e]:edge_start[e + 1]]`` (rows ``[x0, y0, x1,
    y1]`` of ``edges``). ``full[k]``: the bucket lies inside an obstacle. Everything within
    ``cutoff`` of a bucket is listed in it.
    """

    frame: tuple[float, float, float, int, int]
    bounds: tuple[float, float, float, float]
    cutoff: float
    full: NDArray[np.bool_]
    reference: NDArray[np.float64]
    circle_start: NDArray[np.int64]
    circle_index: NDArray[np.int64]
    circles: NDArray[np.float64]
    entry_start: NDArray[np.int64]
    entry_inside: NDArray[np.bool_]
    edge_start: NDArray[np.int64]
    edge_index: NDArray[np.int64]
    edges: NDArray[np.float64]


class GridKernel(NamedTuple):
    """A grid field's distance lattice and blocked cells.

    ``distance[j, i]`` [m] is the exact distance from lattice point ``(i + i0, j + j0)``
    (grid frame ``u = i h``, ``v = j h``) to the nearest blocked cell or the image's edge;
    ``blocked[row, col]`` the blocked cells, row 0 the *bottom* one; ``frame`` is
    ``(ox, oy, cos yaw, sin yaw, h, i0, j0)`` and ``size`` the image's width and height [m].
    Below ``cutoff`` [m] a distance is exact (the blocked cells near the point are searched),
    beyond it a lower bound. Points off the lattice are blocked. An empty lattice means no
    grid.
    """

    distance: NDArray[np.float32]
    blocked: NDArray[np.bool_]
    frame: tuple[float, float, float, float, float, int, int]
    size: tuple[float, float]
    cutoff: float


class StaticKernel(NamedTuple):
    """The static part of a map for the loop: its polygon field and its grid field (either
    may be empty)."""

    polygons: PolygonKernel
    grid: GridKernel


class ObstacleKernel(NamedTuple):
    """Every obstacle of a run: the map's walls and static obstacles and the moving ones."""

    static: StaticKernel
    moving: MovingKernel


@njit(cache=True, inline="always")
def _segment_distance(px, py, x0, y0, x1, y1):  # pragma: no cover - compiled
    dx, dy = x1 - x0, y1 - y0
    length2 = dx * dx + dy * dy
    s = 0.0 if length2 == 0.0 else min(max(((px - x0) * dx + (py - y0) * dy) / length2, 0.0), 1.0)
    return math.hypot(px - (x0 + s * dx), py - (y0 + s * dy))


@njit(cache=True, inline="always")
def moving_distance(moving, x, y, t):  # pragma: no cover - compiled
    """Distance from the point ``(x, y)`` to the nearest moving obstacle at time ``t`` (0
    inside one, inf without any)."""
    circles, edges, starts, velocity = moving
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
def _bounds_distance(bounds, x, y):  # pragma: no cover - compiled
    xmin, ymin, xmax, ymax = bounds
    return max(min(x - xmin, y - ymin, xmax - x, ymax - y), 0.0)


@njit(cache=True, inline="always")
def _side(ax, ay, bx, by, px, py):  # pragma: no cover - compiled
    """Whether p lies strictly left of the line from a to b (half-open: on it is right)."""
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax) > 0.0


@njit(cache=True, inline="always")
def _crosses(px, py, rx, ry, x0, y0, x1, y1):  # pragma: no cover - compiled
    """Whether the edge crosses the segment from p to r (half-open at the ends, so that a
    chain of edges through a vertex on the segment is crossed once or not at all)."""
    return _side(x0, y0, x1, y1, px, py) != _side(x0, y0, x1, y1, rx, ry) and _side(
        px, py, rx, ry, x0, y0
    ) != _side(px, py, rx, ry, x1, y1)


@njit(cache=True, inline="always")
def polygon_field_distance(pk, x, y):  # pragma: no cover - compiled
    """Distance from ``(x, y)`` to the nearest wall or static obstacle of a polygon field (0
    inside one or off the bounds), exact below ``pk.cutoff``, ``pk.cutoff`` at most."""
    best = min(_bounds_distance(pk.bounds, x, y), pk.cutoff)
    if best <= 0.0:
        return 0.0
    x0, y0, size, nx, ny = pk.frame
    ix, iy = math.floor((x - x0) / size), math.floor((y - y0) / size)
    if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
        return best  # beyond every obstacle by more than the cutoff
    k = iy * nx + ix
    if pk.full[k]:
        return 0.0
    circles = pk.circles
    for n in range(pk.circle_start[k], pk.circle_start[k + 1]):
        c = pk.circle_index[n]
        best = min(best, max(math.hypot(x - circles[c, 0], y - circles[c, 1]) - circles[c, 2], 0.0))
    rx, ry = pk.reference[k, 0], pk.reference[k, 1]
    edges = pk.edges
    for e in range(pk.entry_start[k], pk.entry_start[k + 1]):
        # Inside the polygon iff the way to the reference point crosses its boundary an odd
        # number of times more or less than the reference point's own status says; every edge
        # that crosses the bucket is listed.
        inside = pk.entry_inside[e]
        for n in range(pk.edge_start[e], pk.edge_start[e + 1]):
            j = pk.edge_index[n]
            ax, ay, bx, by = edges[j, 0], edges[j, 1], edges[j, 2], edges[j, 3]
            best = min(best, _segment_distance(x, y, ax, ay, bx, by))
            if _crosses(x, y, rx, ry, ax, ay, bx, by):
                inside = not inside
        if inside:
            return 0.0
    return best


@njit(cache=True, inline="always")
def _square_distance(u, v, col, row, res):  # pragma: no cover - compiled
    """Distance from grid-frame ``(u, v)`` to the closed square of cell ``(row, col)`` (row
    counted from the bottom)."""
    du = max(col * res - u, u - (col + 1) * res, 0.0)
    dv = max(row * res - v, v - (row + 1) * res, 0.0)
    return math.hypot(du, dv)


@njit(cache=True, inline="always")
def grid_field_distance(gk, x, y):  # pragma: no cover - compiled
    """Distance from ``(x, y)`` to the nearest blocked cell or the image's edge (inf without
    a grid, 0 off the lattice): exact below the kernel's cutoff, beyond it the lower bound
    ``d(g) - |p - g|`` from the nearest lattice point g."""
    lattice = gk.distance
    nj, ni = lattice.shape
    if ni == 0:
        return np.inf
    ox, oy, c, s, h, i0, j0 = gk.frame
    dx, dy = x - ox, y - oy
    u, v = dx * c + dy * s, -dx * s + dy * c
    i, j = math.floor(u / h + 0.5), math.floor(v / h + 0.5)
    li, lj = i - i0, j - j0
    if li < 0 or lj < 0 or li >= ni or lj >= nj:
        return 0.0
    away = math.hypot(u - i * h, v - j * h)
    lower = lattice[lj, li] - away
    if lower >= gk.cutoff:
        return lower
    # The nearest blocked point lies between d(g) - |p - g| and d(g) + |p - g| from p: only
    # the cells of that thin ring (row by row, two runs of columns) can hold it.
    width, height = gk.size
    best = max(min(u, v, width - u, height - v), 0.0)
    # (The lattice is rounded down to float32: 0.1 mm more covers it.)
    outer = min(lattice[lj, li] + away + 1e-4, best + 1e-9)
    inner = max(lower - 1e-4, 0.0)
    res = 2.0 * h
    rows, cols = gk.blocked.shape
    r0 = max(math.floor((v - outer) / res), 0)
    r1 = min(math.floor((v + outer) / res), rows - 1)
    for row in range(r0, r1 + 1):
        dv = max(row * res - v, v - (row + 1) * res, 0.0)
        if dv > outer:
            continue
        reach = math.sqrt(outer * outer - dv * dv)
        free = math.sqrt(inner * inner - dv * dv) if inner > dv else 0.0
        c0 = max(math.floor((u - reach) / res), 0)
        c1 = min(math.floor((u + reach) / res), cols - 1)
        # Columns wholly within ``free`` of u hold no blocked cell (d(p) >= inner).
        f0 = math.floor((u - free) / res) + 1
        f1 = math.ceil((u + free) / res) - 2
        if f0 > f1:  # no column is wholly inside: one run
            f0, f1 = c1 + 1, c1
        for col in range(c0, min(c1, f0 - 1) + 1):
            if gk.blocked[row, col]:
                best = min(best, _square_distance(u, v, col, row, res))
        for col in range(max(c0, f1 + 1), c1 + 1):
            if gk.blocked[row, col]:
                best = min(best, _square_distance(u, v, col, row, res))
    return best


@njit(cache=True)
def grid_distances(gk, points, out):  # pragma: no cover - compiled
    """``out[n]``: :func:`grid_field_distance` of point n."""
    for n in range(points.shape[0]):
        out[n] = grid_field_distance(gk, points[n, 0], points[n, 1])


@njit(cache=True)
def grid_segments_clear(gk, a, b, threshold, out):  # pragma: no cover - compiled
    """``out[n]``: whether every point of the segment from ``a[n]`` to ``b[n]`` keeps at least
    ``threshold[n]`` from the grid's blocked cells and edges (False may also mean within an
    eighth of a cell of it). Sphere tracing: from a point at distance d, every point within
    ``d - threshold`` keeps the threshold, so the march steps that far; it steps at least a
    quarter cell, and then asks an eighth of a cell more of each point (a point between two
    steps is at most half a step from one of them)."""
    least = 0.5 * gk.frame[4]
    for n in range(a.shape[0]):
        ax, ay = a[n, 0], a[n, 1]
        dx, dy = b[n, 0] - ax, b[n, 1] - ay
        length = math.hypot(dx, dy)
        ux, uy = (dx / length, dy / length) if length > 0.0 else (0.0, 0.0)
        want = threshold[n] + 0.5 * least
        t, ok = 0.0, True
        while True:
            d = grid_field_distance(gk, ax + ux * t, ay + uy * t)
            if d < want:
                ok = False
                break
            if t >= length:
                break
            t = min(t + max(d - want, least), length)
        out[n] = ok


@njit(cache=True, inline="always")
def static_distance(static, x, y):  # pragma: no cover - compiled
    """Distance from ``(x, y)`` to the nearest wall or static obstacle of a map (see
    :class:`StaticKernel`)."""
    return min(
        polygon_field_distance(static.polygons, x, y), grid_field_distance(static.grid, x, y)
    )


@njit(cache=True, inline="always")
def obstacle_distance(obstacles, x, y, t):  # pragma: no cover - compiled
    """Distance from ``(x, y)`` to the nearest obstacle of an :class:`ObstacleKernel` at time
    ``t``: a wall, a static obstacle or a moving one where it is then (0 inside one)."""
    return min(static_distance(obstacles.static, x, y), moving_distance(obstacles.moving, x, y, t))


@njit(cache=True)
def distances(obstacles, points, times, out):  # pragma: no cover - compiled
    """``out[n]``: :func:`obstacle_distance` of point n at time n (what the loop tests)."""
    for n in range(points.shape[0]):
        out[n] = obstacle_distance(obstacles, points[n, 0], points[n, 1], times[n])
