"""The obstacle field of an occupancy grid: distances as lookups, whatever the number of blobs.

The blocked cells (occupied, and unknown unless the map says unknown space is free, and the
cells any named obstacle of the scenario touches) are closed squares; the image's edge is a
wall. Their distance is computed once, exactly, on the *lattice* of half-cells: the points
``(i h, j h)`` of the grid frame with ``h`` half a cell. A closed square whose corners lie on
the lattice has, for every lattice point, its nearest point on the lattice too, so the
Euclidean distance transform of the blocked lattice points
(:func:`scipy.ndimage.distance_transform_edt`) is the exact distance from each lattice point to
the blocked squares. Any other point p is answered from its nearest lattice point g (a
distance is 1-Lipschitz, and ``|p - g| <= h / sqrt 2``): ``d(g) - |p - g| <= d(p) <= d(g) +
|p - g|``. Where the lower bound is below a cutoff (near obstacles, where it matters) the
blocked cells within the upper bound are searched and the distance is exact; beyond the
cutoff the lower bound is the answer, within ``sqrt 2 h`` (0.71 of a cell) of the truth and
never above it. So a blocked cell is never shrunk, a single-cell speckle is an obstacle, and
a disc the field calls clear is clear. The lattice is cropped to the free cells (everything
beyond them is blocked). Queries run compiled (:mod:`ballbotnav.geometry.obstacle_kernels`),
the same code for the executor's loop and for everything else.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Sequence
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from ballbotnav.geometry.obstacle_field import (
    FootprintCheck,
    Nearest,
    ObstacleField,
    within_reach,
)
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.occupancy import Cell, OccupancyGrid

if TYPE_CHECKING:
    from ballbotnav.geometry.obstacle_kernels import StaticKernel

__all__ = ["CELL_NAMES", "GridField"]

CELL_NAMES = {Cell.OCCUPIED: "occupied cells", Cell.UNKNOWN: "unknown space"}
"""What a blocked grid cell is called in messages (named obstacles go by their ids)."""

_NAMED = 3
"""Cell kinds from here on are the named obstacles (kind ``_NAMED + k`` is obstacle k)."""

_EPS = 1e-6
"""Taken off every lattice distance [m], so that rounding to float32 never overstates one."""

EXACT_BELOW = 2.0
"""Distances below this [m] are exact; beyond it they are lower bounds (see the module
notes). The executor's kernel uses its own cutoff, the robot's radius and a margin."""


class GridField(ObstacleField):
    """An occupancy grid's blocked cells, walled in by the image's edge.

    Parameters
    ----------
    grid : OccupancyGrid
    unknown_free : bool
        Treat unknown cells as free (``--unknown free``); by default they are obstacles: a
        robot must not plan through space nobody has seen.
    obstacles : sequence of Obstacle
        Named static obstacles added to the grid's (every cell one of them touches is
        blocked); moving ones are ignored.
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        *,
        unknown_free: bool = False,
        obstacles: Sequence[Obstacle] = (),
    ) -> None:
        self.grid = grid
        self.unknown_free = unknown_free
        self.obstacles: tuple[Obstacle, ...] = tuple(o for o in obstacles if not o.moving)
        self.transform = grid.transform
        self.bounds = self.transform.bounds
        blocked = grid.blocked(unknown_free=unknown_free)
        kinds = np.where(blocked, grid.cells, Cell.FREE).astype(np.int32)
        for k, obstacle in enumerate(self.obstacles):
            rows, cols = self._cells_touching(obstacle)
            kinds[rows, cols] = _NAMED + k
            blocked[rows, cols] = True
        self.kinds = kinds
        """Per cell (image order): :class:`Cell` FREE, OCCUPIED or UNKNOWN, or
        ``3 + k`` where named obstacle k lies."""
        self.blocked = blocked
        self._regions: dict[float, shapely.Geometry] = {}
        self._kernels: dict[float, StaticKernel] = {}

    @cached_property
    def digest(self) -> str:
        """Over the grid's frame, its blocked cells, the kind of each and the named obstacles'
        ids (which the kinds of their cells point to), numbers to the bit."""
        t = self.transform
        frame = [float(v).hex() for v in (t.resolution, *t.origin, t.yaw)]
        digest = hashlib.sha256(repr((frame, tuple(t.shape))).encode())
        digest.update(np.ascontiguousarray(self.blocked, dtype=bool).tobytes())
        digest.update(np.ascontiguousarray(self.kinds, dtype=np.int32).tobytes())
        digest.update(repr([o.id for o in self.obstacles]).encode("utf-8"))
        return digest.hexdigest()

    @property
    def resolution(self) -> float:
        """Side of a cell [m]."""
        return self.transform.resolution

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """What a figure shows: the cells somebody has seen (free or occupied) and half a
        metre round them, within the image (a SLAM map is mostly unknown space)."""
        rows, cols = np.nonzero(self.grid.cells != Cell.UNKNOWN)
        if not len(rows):
            return self.bounds
        corners = self._squares(
            np.array([rows.min(), rows.max()]), np.array([cols.min(), cols.max()])
        )
        xmin, ymin, xmax, ymax = shapely.bounds(shapely.union_all(corners)).tolist()
        b = self.bounds
        m = 0.5
        return (max(xmin - m, b[0]), max(ymin - m, b[1]), min(xmax + m, b[2]), min(ymax + m, b[3]))

    @property
    def slack(self) -> float:
        """How much less than the exact distance a query beyond :data:`EXACT_BELOW` may
        answer, at most [m] (``sqrt 2`` half-cells)."""
        return math.sqrt(2.0) * 0.5 * self.resolution

    # -- building ---------------------------------------------------------------------------

    def _cells_touching(self, obstacle: Obstacle) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """The (row, col) of every cell whose closed square meets the obstacle."""
        t = self.transform
        rows_total, cols_total = t.shape
        box = np.asarray(shapely.bounds(obstacle.core.buffer(obstacle.inflation)))
        corners = t.to_grid(
            [[box[0], box[1]], [box[2], box[1]], [box[2], box[3]], [box[0], box[3]]]
        )
        lo = np.floor(corners.min(axis=0) / t.resolution).astype(int) - 1
        hi = np.ceil(corners.max(axis=0) / t.resolution).astype(int) + 1
        cols = np.arange(max(lo[0], 0), min(hi[0], cols_total))
        up = np.arange(max(lo[1], 0), min(hi[1], rows_total))  # rows counted from the bottom
        if not len(cols) or not len(up):
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
        cc, uu = np.meshgrid(cols, up)
        cc, uu = cc.reshape(-1), uu.reshape(-1)
        squares = shapely.polygons(
            t.from_grid(
                np.stack(
                    [
                        np.stack([cc + a, uu + b], axis=-1) * t.resolution
                        for a, b in ((0, 0), (1, 0), (1, 1), (0, 1))
                    ],
                    axis=1,
                )
            )
        )
        near = shapely.distance(squares, obstacle.core) <= obstacle.inflation
        return (rows_total - 1 - uu[near]).astype(np.intp), cc[near].astype(np.intp)

    @cached_property
    def _lattice(self) -> tuple[NDArray[np.float32], int, int]:
        """The exact distance on the cropped lattice of half-cells and the lattice index of
        its first point ``(i0, j0)`` (see the module notes)."""
        from scipy.ndimage import distance_transform_edt

        rows, cols = self.transform.shape
        up = self.blocked[::-1]  # row 0 the bottom one: v grows with the index
        free_rows, free_cols = np.nonzero(~up)
        if not len(free_rows):
            return np.zeros((1, 1), dtype=np.float32), 0, 0
        # One ring of blocked cells round the free ones (or the image's edge) is enough:
        # nothing beyond it can be nearer to a free point.
        r0, r1 = max(free_rows.min() - 1, 0), min(free_rows.max() + 1, rows - 1)
        c0, c1 = max(free_cols.min() - 1, 0), min(free_cols.max() + 1, cols - 1)
        window = up[r0 : r1 + 1, c0 : c1 + 1]
        nr, nc = window.shape
        # Each cell fills the 2 x 2 lattice points at its lower-left; its closed square also
        # holds the points on its upper and right edges, shared with its neighbours.
        own = np.zeros((2 * nr + 1, 2 * nc + 1), dtype=bool)
        own[: 2 * nr, : 2 * nc] = np.repeat(np.repeat(window, 2, axis=0), 2, axis=1)
        closed = own.copy()
        closed[1:] |= own[:-1]
        closed[:, 1:] |= own[:, :-1]
        closed[1:, 1:] |= own[:-1, :-1]
        i0, j0 = 2 * c0, 2 * r0
        # The image's edge is a wall.
        if j0 == 0:
            closed[0] = True
        if i0 == 0:
            closed[:, 0] = True
        if r1 == rows - 1:
            closed[-1] = True
        if c1 == cols - 1:
            closed[:, -1] = True
        h = 0.5 * self.resolution
        exact = distance_transform_edt(~closed, sampling=h)
        return np.maximum(exact - _EPS, 0.0).astype(np.float32), i0, j0

    def _frame(self) -> tuple[float, float, float, float, float, int, int]:
        _, i0, j0 = self._lattice
        t = self.transform
        return (*t.origin, math.cos(t.yaw), math.sin(t.yaw), 0.5 * t.resolution, i0, j0)

    # -- distances -------------------------------------------------------------------------

    def distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Exact below :data:`EXACT_BELOW`, a lower bound within :attr:`slack` beyond."""
        from ballbotnav.geometry.obstacle_kernels import grid_distances

        points = np.asarray(points, dtype=float)
        flat = np.ascontiguousarray(points.reshape(-1, 2))
        out = np.empty(len(flat))
        grid_distances(self.kernel(EXACT_BELOW).grid, flat, out)
        return out.reshape(points.shape[:-1])

    def segment_distance(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
        """A lower bound: the least distance at points every quarter cell along each
        segment, less the eighth of a cell a point between two of them may be nearer."""
        a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
        shape = a.shape[:-1]
        a, b = a.reshape(-1, 2), b.reshape(-1, 2)
        step = 0.25 * self.resolution
        count = np.maximum(np.ceil(np.hypot(*(b - a).T) / step).astype(np.int64), 1) + 1
        owner = np.repeat(np.arange(len(a)), count)
        first = np.repeat(np.cumsum(count) - count, count)
        s = ((np.arange(owner.size) - first) / (count[owner] - 1))[:, None]
        samples = a[owner] + s * (b[owner] - a[owner])
        least = np.full(len(a), np.inf)
        np.minimum.at(least, owner, self.distance(samples))
        return np.maximum(least - 0.5 * step, 0.0).reshape(shape)

    def segments_clear(self, a: ArrayLike, b: ArrayLike, threshold: ArrayLike) -> NDArray[np.bool_]:
        """By sphere tracing (cheap in open space); False within an eighth of a cell of the
        threshold, never True too soon."""
        from ballbotnav.geometry.obstacle_kernels import grid_segments_clear

        a, b, threshold = np.broadcast_arrays(
            np.asarray(a, dtype=float),
            np.asarray(b, dtype=float),
            np.asarray(threshold, dtype=float)[..., None],
        )
        shape = a.shape[:-1]
        out = np.empty(int(np.prod(shape)), dtype=bool)
        grid_segments_clear(
            self.kernel(EXACT_BELOW).grid,
            a.reshape(-1, 2).copy(),
            b.reshape(-1, 2).copy(),
            threshold[..., 0].reshape(-1).copy(),
            out,
        )
        return out.reshape(shape)

    # -- footprints ------------------------------------------------------------------------

    def footprints_clear(self, footprints: NDArray[np.object_], radius: float) -> NDArray[np.bool_]:
        """A footprint is clear when its outline keeps the radius (sphere tracing along its
        edges, which may say no within an eighth of a cell of it), no blocked cell lies inside
        it and it keeps the radius and that eighth from the image's edges."""
        n = len(footprints)
        if not n:
            return np.zeros(0, dtype=bool)
        coords, owner = shapely.get_coordinates(
            shapely.get_exterior_ring(footprints), return_index=True
        )
        clear = self._walls(coords, owner, n) >= radius + 0.125 * self.resolution
        edge = owner[:-1] == owner[1:]
        ok = self.segments_clear(coords[:-1][edge], coords[1:][edge], radius)
        np.logical_and.at(clear, owner[:-1][edge], ok)
        for k in np.flatnonzero(clear).tolist():
            clear[k] = not self._holds_blocked(footprints[k])
        return clear

    def check_footprints(self, footprints: NDArray[np.object_], radius: float) -> FootprintCheck:
        """Whether each footprint is removed is :meth:`footprints_clear`'s answer; its gap is
        the least distance along its outline (sampled every quarter cell, less the eighth of a
        cell a point between samples may be nearer; at least the radius for a clear one, which
        the tracing certified), 0 when a blocked cell lies inside it; the cells it touches are
        found exactly, as squares."""
        n = len(footprints)
        clear = self.footprints_clear(footprints, radius)
        rings = shapely.segmentize(shapely.get_exterior_ring(footprints), 0.25 * self.resolution)
        coords, owner = shapely.get_coordinates(rings, return_index=True)
        gap = np.full(n, np.inf)
        np.minimum.at(gap, owner, self.distance(coords))
        gap = np.maximum(gap - 0.125 * self.resolution, 0.0)
        walls = self._walls(coords, owner, n)
        in_bounds = walls >= radius + 0.125 * self.resolution
        touches = []
        for k in range(n):
            if clear[k]:
                gap[k] = max(gap[k], radius)
                touches.append(())
                continue
            if gap[k] > 0.0 and self._holds_blocked(footprints[k]):
                gap[k] = 0.0  # a blocked cell inside the footprint
            gap[k] = min(gap[k], radius)
            names = self._touching(footprints[k], radius + 0.25 * self.resolution)
            if not names and in_bounds[k]:
                names = (CELL_NAMES[Cell.OCCUPIED],)
            touches.append(names)
        return FootprintCheck(
            touches=tuple(touches), gap=np.minimum(gap, walls), in_bounds=in_bounds
        )

    def _walls(self, coords: NDArray[np.float64], owner: NDArray[np.intp], n: int):
        """Each polygon's distance to the image's edges, from its vertices (n,)."""
        uv = self.transform.to_grid(coords)
        width, height = self.transform.size
        low, high = np.full((n, 2), np.inf), np.full((n, 2), -np.inf)
        np.minimum.at(low, owner, uv)
        np.maximum.at(high, owner, uv)
        return np.min(np.c_[low, width - high[:, 0], height - high[:, 1]], axis=1)

    @cached_property
    def _summed(self) -> NDArray[np.int64]:
        """Prefix sums of the blocked cells, (rows + 1, cols + 1): a window's count in O(1)."""
        summed = np.zeros((self.blocked.shape[0] + 1, self.blocked.shape[1] + 1), dtype=np.int64)
        summed[1:, 1:] = np.cumsum(np.cumsum(self.blocked, axis=0), axis=1)
        return summed

    def _holds_blocked(self, polygon: shapely.Geometry) -> bool:
        """Whether a blocked cell lies inside a polygon whose outline touches none (then its
        centre does)."""
        rows, cols = self._blocked_near(polygon, 0.0)
        if not len(rows):
            return False
        centres = self.transform.cell_centres(rows, cols)
        return bool(shapely.contains_xy(polygon, centres[:, 0], centres[:, 1]).any())

    def _touching(self, geometry: shapely.Geometry, reach: float) -> tuple[str, ...]:
        """Names of the blocked cells within ``reach`` of a geometry, in map order: named
        obstacles first, then cell kinds."""
        rows, cols = self._blocked_near(geometry, reach)
        if not len(rows):
            return ()
        squares = self._squares(rows, cols)
        near = shapely.distance(squares, geometry) <= reach
        kinds = sorted(set(self.kinds[rows[near], cols[near]].tolist()))
        named = [self.obstacles[k - _NAMED].id for k in kinds if k >= _NAMED]
        return (*named, *(CELL_NAMES[Cell(k)] for k in kinds if k < _NAMED))

    def _blocked_near(self, geometry: shapely.Geometry, reach: float):
        """(row, col) of the blocked cells whose squares may lie within ``reach`` of the
        geometry (those in its grid-frame bounding box grown by it)."""
        t = self.transform
        uv = t.to_grid(shapely.get_coordinates(geometry))
        lo = np.floor((uv.min(axis=0) - reach) / t.resolution).astype(int) - 1
        hi = np.ceil((uv.max(axis=0) + reach) / t.resolution).astype(int) + 1
        rows_total, cols_total = t.shape
        c0, c1 = max(lo[0], 0), min(hi[0], cols_total)
        u0, u1 = max(lo[1], 0), min(hi[1], rows_total)
        if c0 >= c1 or u0 >= u1:
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
        r0, r1 = rows_total - u1, rows_total - u0
        summed = self._summed
        if summed[r1, c1] - summed[r0, c1] - summed[r1, c0] + summed[r0, c0] == 0:
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
        rows, cols = np.nonzero(self.blocked[r0:r1, c0:c1])
        return rows + r0, cols + c0

    def _squares(self, rows: NDArray[np.intp], cols: NDArray[np.intp]) -> NDArray[np.object_]:
        """The cells' squares as world polygons."""
        t = self.transform
        up = t.shape[0] - 1 - rows
        corners = np.stack(
            [np.stack([cols + a, up + b], axis=-1) for a, b in ((0, 0), (1, 0), (1, 1), (0, 1))],
            axis=1,
        )
        return shapely.polygons(t.from_grid(corners * t.resolution))

    # -- the free region -------------------------------------------------------------------

    def free_region(self, radius: float) -> shapely.Geometry:
        """The region where the lattice distance is at least the radius plus half a cell
        (filled contours of the lattice, :mod:`contourpy`): the extra half cell covers the
        straight edges the contours draw between lattice points."""
        if radius not in self._regions:
            import contourpy

            lattice, i0, j0 = self._lattice
            h = 0.5 * self.resolution
            nj, ni = lattice.shape
            level = radius + h
            if nj < 2 or ni < 2 or float(lattice.max()) <= level:
                self._regions[radius] = shapely.Polygon()
                return self._regions[radius]
            u, v = (np.arange(ni) + i0) * h, (np.arange(nj) + j0) * h
            generator = contourpy.contour_generator(
                u, v, lattice, fill_type=contourpy.FillType.OuterOffset
            )
            points, offsets = generator.filled(level, float(lattice.max()) + 1.0)
            polygons = []
            for xy, cuts in zip(points, offsets, strict=True):
                rings = [self.transform.from_grid(xy[a:b]) for a, b in itertools.pairwise(cuts)]
                polygons.append(shapely.Polygon(rings[0], rings[1:]))
            region = shapely.make_valid(shapely.union_all(polygons))
            region = shapely.simplify(region, 0.25 * self.resolution)
            self._regions[radius] = shapely.normalize(region)
        return self._regions[radius]

    def nearest(self, points: ArrayLike) -> Nearest:
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        names, near = [], np.array(points, copy=True)
        for k, (point, d) in enumerate(zip(points, self.distance(points), strict=True)):
            spot = shapely.Point(point)
            rows, cols = self._blocked_near(spot, d + 2 * self.resolution)
            if not len(rows):
                names.append(CELL_NAMES[Cell.OCCUPIED])
                continue
            squares = self._squares(rows, cols)
            best = int(np.argmin(shapely.distance(squares, spot)))
            names.append(self._name(rows[best], cols[best]))
            near[k] = shapely.get_coordinates(shapely.shortest_line(spot, squares[best]))[1]
        return Nearest(tuple(names), near)

    def near(self, points: ArrayLike, reach: float) -> tuple[NDArray[np.float64], tuple[str, ...]]:
        """Exact, from the blocked cells within ``reach`` of each point and the image's edge
        (0 off the image; the edge is named as :meth:`nearest` names it, occupied cells):
        without the lattice, whose distance transform a command that only checks its start
        and goal need not compute."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        t = self.transform
        rows_total, cols_total = t.shape
        u, v = t.to_grid(points).T
        width, height = cols_total * t.resolution, rows_total * t.resolution
        gap = np.maximum(np.minimum(np.minimum(u, v), np.minimum(width - u, height - v)), 0.0)
        names = [CELL_NAMES[Cell.OCCUPIED]] * len(points)
        for k, point in enumerate(points):
            spot = shapely.Point(point)
            rows, cols = self._blocked_near(spot, reach)
            if len(rows):
                d = shapely.distance(self._squares(rows, cols), spot)
                best = int(np.argmin(d))
                if d[best] < gap[k]:
                    gap[k], names[k] = float(d[best]), self._name(rows[best], cols[best])
        return within_reach(gap, names, reach)

    def _name(self, row: int, col: int) -> str:
        """What the blocked cell ``(row, col)`` is called: its named obstacle's id, or its
        kind (:data:`CELL_NAMES`)."""
        kind = int(self.kinds[row, col])
        return self.obstacles[kind - _NAMED].id if kind >= _NAMED else CELL_NAMES[Cell(kind)]

    # -- the executor's lattice ------------------------------------------------------------

    def kernel(self, cutoff: float) -> StaticKernel:
        """The lattice and the blocked cells, exact below ``cutoff``."""
        from ballbotnav.geometry.obstacle_kernels import GridKernel, StaticKernel
        from ballbotnav.geometry.polygon_field import PolygonField

        if cutoff not in self._kernels:
            lattice, _, _ = self._lattice
            grid = GridKernel(
                np.ascontiguousarray(lattice),
                np.ascontiguousarray(self.blocked[::-1]),
                self._frame(),
                self.transform.size,
                float(cutoff),
            )
            self._kernels[cutoff] = StaticKernel(
                PolygonField((), None).kernel(cutoff).polygons, grid
            )
        return self._kernels[cutoff]
