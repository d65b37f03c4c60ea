"""The obstacle field of a polygon map: polygons (with holes) and circles, exactly.

Queries go through one STRtree over the obstacles' cores, built once: the nearest core by an
STRtree query bounds the answer, and one more query within that bound (plus the largest
circle radius) finds the exact nearest surface. A circle is kept as a centre and a radius, so
distances to it are exact. For the executor's loop the field is indexed by square buckets
(:meth:`PolygonField.kernel`): each bucket lists the circles and the polygon edges within the
cutoff of it, so a point's distance costs what its neighbourhood holds, whatever the number of
obstacles on the map.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from ballbotnav.geometry.obstacle_field import (
    WALL,
    Bounds,
    FootprintCheck,
    Nearest,
    ObstacleField,
    bounds_distance,
)
from ballbotnav.geometry.obstacles import Obstacle

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

    from ballbotnav.geometry.obstacle_kernels import PolygonKernel, StaticKernel

__all__ = ["PolygonField"]

_CIRCLE_SEGMENTS = 16
"""Quarter-circle segments of a grown obstacle's round corners (the free region)."""

_UPPER_SAMPLES = 4
"""Points on the obstacles nearest to a footprint that bound its gap from above."""
_SAMPLE_SPACING = 0.5
_MAX_SAMPLES = 200_000
"""Points on the obstacles' outlines at most this far apart [m], and at most this many."""
_MARGIN = 1e-9
"""Relative margin of the bounds that select the obstacles measured exactly."""

_BUCKET = 0.5
"""Side of the executor's buckets [m], widened on large maps to keep at most
:data:`_MAX_BUCKETS`."""
_MAX_BUCKETS = 1 << 21


class PolygonField(ObstacleField):
    """Static polygon and circle obstacles and the bounds' walls (moving obstacles are left
    out: they are asked where they are at a time).

    Parameters
    ----------
    obstacles : sequence of Obstacle
        The map's obstacles; the moving ones are ignored.
    bounds : tuple of float, optional
        The workspace; None: no walls.
    """

    def __init__(self, obstacles: Sequence[Obstacle], bounds: Bounds | None = None) -> None:
        self.obstacles: tuple[Obstacle, ...] = tuple(o for o in obstacles if not o.moving)
        self.bounds = bounds
        self._cores = np.array([o.core for o in self.obstacles], dtype=object)
        self._inflation = np.array([o.inflation for o in self.obstacles], dtype=float)
        self._grow = float(self._inflation.max()) if len(self._inflation) else 0.0
        self._tree = shapely.STRtree(self._cores) if len(self._cores) else None
        self._regions: dict[float, shapely.Geometry] = {}
        self._kernels: dict[float, StaticKernel] = {}

    @cached_property
    def digest(self) -> str:
        """Over the bounds and each static obstacle's id, kind, core (WKB) and inflation,
        numbers to the bit."""
        walls = "none" if self.bounds is None else ",".join(float(b).hex() for b in self.bounds)
        digest = hashlib.sha256(walls.encode())
        for o in self.obstacles:
            digest.update(repr((o.id, o.kind, float(o.inflation).hex())).encode("utf-8"))
            digest.update(shapely.to_wkb(o.core))
        return digest.hexdigest()

    @classmethod
    def from_shapes(
        cls, shapes: Sequence[shapely.Geometry], bounds: Bounds | None = None
    ) -> PolygonField:
        """The field of plain shapely polygons (named by their index)."""
        return cls([Obstacle(str(k), "polygon", p) for k, p in enumerate(shapes)], bounds)

    # -- distances -------------------------------------------------------------------------

    def _surface(self, geometries: NDArray[np.object_]) -> NDArray[np.float64]:
        """Exact distance from each geometry to the nearest obstacle's surface (0 when they
        meet; inf without obstacles)."""
        out = np.full(len(geometries), np.inf)
        if self._tree is None or not len(geometries):
            return out
        near, obstacle = self._tree.query_nearest(geometries)
        np.minimum.at(out, near, self._gap(geometries, near, obstacle))
        if self._grow > 0.0:
            # A farther core with a larger radius may still be nearer: it is within this.
            near, obstacle = self._tree.query(
                geometries, predicate="dwithin", distance=out + self._grow
            )
            np.minimum.at(out, near, self._gap(geometries, near, obstacle))
        return out

    def _gap(self, geometries, near, obstacle) -> NDArray[np.float64]:
        gap = shapely.distance(geometries[near], self._cores[obstacle]) - self._inflation[obstacle]
        return np.maximum(gap, 0.0)

    def distance(self, points: ArrayLike) -> NDArray[np.float64]:
        points = np.asarray(points, dtype=float)
        flat = points.reshape(-1, 2)
        gap = np.minimum(bounds_distance(self.bounds, flat), self._surface(shapely.points(flat)))
        return gap.reshape(points.shape[:-1])

    def segment_distance(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
        a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
        shape = a.shape[:-1]
        a, b = a.reshape(-1, 2), b.reshape(-1, 2)
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        # Each wall's distance is linear along a segment: the least is at an end.
        walls = np.minimum(bounds_distance(self.bounds, a), bounds_distance(self.bounds, b))
        return np.minimum(walls, self._surface(lines)).reshape(shape)

    # -- footprints ------------------------------------------------------------------------

    def footprints_clear(self, footprints: NDArray[np.object_], radius: float) -> NDArray[np.bool_]:
        n = len(footprints)
        box = shapely.bounds(footprints).reshape(n, 4)
        clear = self._walls(box) >= radius
        if self._tree is not None and n:
            near, obstacle = self._tree.query(
                footprints, predicate="dwithin", distance=radius + self._grow
            )
            hit = self._gap(footprints, near, obstacle) <= radius
            clear[near[hit]] = False
        return clear

    def _walls(self, box: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance from bounding boxes (n, 4) to the walls (negative beyond them)."""
        if self.bounds is None:
            return np.full(len(box), np.inf)
        xmin, ymin, xmax, ymax = self.bounds
        sides = [box[:, 0] - xmin, box[:, 1] - ymin, xmax - box[:, 2], ymax - box[:, 3]]
        return np.min(np.stack(sides), axis=0)

    def check_footprints(self, footprints: NDArray[np.object_], radius: float) -> FootprintCheck:
        """Circles are tested exactly; footprints are polygons (containing the exact
        projection of D', see :func:`~ballbotnav.geometry.domains.footprint_coords`).

        The answer is the exact one (each gap is shapely's distance to the nearest obstacle),
        found without an STRtree nearest query (seconds for 10^5 polygons): a point sampled
        on the obstacles near each footprint bounds its gap from above, the bounding boxes
        bound every obstacle's gap from below, and only the obstacles whose lower bound is
        within the upper one (or within the radius, for the touches) are measured exactly.
        """
        n = len(footprints)
        box = shapely.bounds(footprints).reshape(n, 4)
        walls = self._walls(box)
        touches: list[tuple[str, ...]] = [()] * n
        surface = np.full(n, np.inf)
        if self._tree is not None and n:
            polygons = shapely.get_type_id(footprints) == shapely.GeometryType.POLYGON
            if not polygons.all() or shapely.is_empty(footprints).any():
                return self._check_by_tree(footprints, radius, walls)
            near, obstacle = self._candidates(footprints, box, radius)
            gap = self._gap(footprints, near, obstacle)
            np.minimum.at(surface, near, gap)
            hit = gap <= radius
            order = np.lexsort((obstacle[hit], near[hit]))
            k_hit, o_hit = near[hit][order].tolist(), obstacle[hit][order].tolist()
            for k, o in zip(k_hit, o_hit, strict=True):
                touches[k] += (self.obstacles[o].id,)
        return FootprintCheck(
            touches=tuple(touches), gap=np.minimum(walls, surface), in_bounds=walls >= radius
        )

    def _check_by_tree(
        self, footprints: NDArray[np.object_], radius: float, walls: NDArray[np.float64]
    ) -> FootprintCheck:
        """:meth:`check_footprints` through the STRtree's own queries (any geometries)."""
        n = len(footprints)
        touches: list[list[int]] = [[] for _ in range(n)]
        near, obstacle = self._tree.query(
            footprints, predicate="dwithin", distance=radius + self._grow
        )
        hit = self._gap(footprints, near, obstacle) <= radius
        for k, o in sorted(zip(near[hit].tolist(), obstacle[hit].tolist(), strict=True)):
            touches[k].append(o)
        return FootprintCheck(
            touches=tuple(tuple(self.obstacles[o].id for o in t) for t in touches),
            gap=np.minimum(walls, self._surface(footprints)),
            in_bounds=walls >= radius,
        )

    def _candidates(
        self, geometries: NDArray[np.object_], box: NDArray[np.float64], radius: float
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(geometry, obstacle) pairs that hold, for each geometry, every obstacle whose gap
        may be its least or at most ``radius``.

        Any point of an obstacle bounds its gap from above (the distance to the point less
        the inflation); the distance between bounding boxes bounds every gap from below. A
        pair is kept when its lower bound is within the geometry's upper bound (or within
        ``radius``), with a margin far above rounding: more pairs than needed, never fewer.
        """
        samples, owner, sample_tree, core_box = self._samples
        # The first vertex of each footprint, against the points sampled on the obstacles.
        coords, index = shapely.get_coordinates(geometries, return_index=True)
        first = coords[np.searchsorted(index, np.arange(len(geometries)))]
        k = min(_UPPER_SAMPLES, len(samples))
        dist, index = sample_tree.query(first, k=k)
        dist, index = dist.reshape(len(first), k), index.reshape(len(first), k)
        upper = np.min(dist - self._inflation[owner[index]], axis=1)
        reach = np.maximum(np.maximum(upper, 0.0), radius)
        reach += _MARGIN * (1.0 + reach + np.abs(box).max(axis=1))
        grown = (reach + self._grow)[:, None] * np.array([-1.0, -1.0, 1.0, 1.0])
        near, obstacle = self._tree.query(shapely.box(*(box + grown).T))
        a, b = box[near], core_box[obstacle]
        dx = np.maximum(np.maximum(b[:, 0] - a[:, 2], a[:, 0] - b[:, 2]), 0.0)
        dy = np.maximum(np.maximum(b[:, 1] - a[:, 3], a[:, 1] - b[:, 3]), 0.0)
        lower = np.hypot(dx, dy) - self._inflation[obstacle]
        keep = lower <= reach[near]
        return near[keep], obstacle[keep]

    @cached_property
    def _samples(self) -> tuple[NDArray[np.float64], NDArray[np.intp], cKDTree, NDArray]:
        """Points on the obstacles (circle centres, and points along every polygon ring at
        most :data:`_SAMPLE_SPACING` apart, or more on a very long outline), the obstacle of
        each, a KD-tree over them, and the obstacles' bounding boxes."""
        from scipy.spatial import cKDTree  # not on the way of a file's errors

        points, owner = [], []
        rings = []
        for k, o in enumerate(self.obstacles):
            if o.kind == "circle":
                points.append(np.array([[o.core.x, o.core.y]]))
                owner.append(np.array([k]))
            else:
                for ring in [o.core.exterior, *o.core.interiors]:
                    rings.append((k, np.asarray(ring.coords, dtype=float)))
        length = sum(float(np.hypot(*np.diff(xy, axis=0).T).sum()) for _, xy in rings)
        spacing = max(_SAMPLE_SPACING, length / _MAX_SAMPLES)
        for k, xy in rings:
            a, b = xy[:-1], xy[1:]
            steps = np.maximum(np.ceil(np.hypot(*(b - a).T) / spacing), 1).astype(int)
            edge = np.repeat(np.arange(len(a)), steps)
            t = (np.arange(len(edge)) - np.repeat(np.cumsum(steps) - steps, steps)) / steps[edge]
            points.append(a[edge] + t[:, None] * (b - a)[edge])
            owner.append(np.full(len(edge), k))
        samples = np.concatenate(points)
        return samples, np.concatenate(owner), cKDTree(samples), shapely.bounds(self._cores)

    # -- the free region -------------------------------------------------------------------

    def free_region(self, radius: float) -> shapely.Geometry:
        """The bounds shrunk by the radius less the obstacles grown by it (the configuration
        space of a disc). Round corners of the grown obstacles are polygons whose edges lie
        outside the exact offset curve (vertices pushed out by ``1/cos``), so the region never
        holds a point where the disc would touch an obstacle."""
        if radius not in self._regions:
            if self.bounds is None:
                raise ValueError("an unbounded field has no free region")
            xmin, ymin, xmax, ymax = self.bounds
            region = shapely.box(xmin + radius, ymin + radius, xmax - radius, ymax - radius)
            if xmax - xmin <= 2 * radius or ymax - ymin <= 2 * radius:
                region = shapely.Polygon()
            grow = 1.0 / math.cos(math.pi / (4 * _CIRCLE_SEGMENTS))
            grown = [
                o.core.buffer((o.inflation + radius) * grow, quad_segs=_CIRCLE_SEGMENTS)
                for o in self.obstacles
            ]
            if grown:
                region = region.difference(shapely.union_all(grown))
            self._regions[radius] = shapely.normalize(region)
        return self._regions[radius]

    def nearest(self, points: ArrayLike) -> Nearest:
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        n = len(points)
        best = bounds_distance(self.bounds, points)
        names = [WALL] * n
        near = _wall_points(self.bounds, points) if self.bounds is not None else points.copy()
        if self._tree is not None:
            spots = shapely.points(points)
            gap = self._surface(spots)
            # The nearest surface (within rounding of the least gap) and its obstacle.
            reach = gap + self._grow + 1e-9
            index, obstacle = self._tree.query(spots, predicate="dwithin", distance=reach)
            exact = self._gap(spots, index, obstacle)
            for k, o, g in zip(index.tolist(), obstacle.tolist(), exact.tolist(), strict=True):
                if g <= gap[k] + 1e-12 and g < best[k]:
                    best[k] = g
                    names[k] = self.obstacles[o].id
                    near[k] = _surface_point(self.obstacles[o], points[k])
        return Nearest(tuple(names), near)

    # -- the executor's index --------------------------------------------------------------

    def kernel(self, cutoff: float) -> StaticKernel:
        if cutoff not in self._kernels:
            from ballbotnav.geometry.obstacle_kernels import GridKernel, StaticKernel

            no_grid = GridKernel(
                np.zeros((0, 0), dtype=np.float32),
                np.zeros((0, 0), dtype=bool),
                (0.0, 0.0, 1.0, 0.0, 1.0, 0, 0),
                (0.0, 0.0),
                0.0,
            )
            self._kernels[cutoff] = StaticKernel(self._buckets(float(cutoff)), no_grid)
        return self._kernels[cutoff]

    def _buckets(self, cutoff: float) -> PolygonKernel:
        """The bucket index (see :class:`~ballbotnav.geometry.obstacle_kernels.PolygonKernel`)."""
        from ballbotnav.geometry.obstacle_kernels import PolygonKernel

        inf = math.inf
        walls = self.bounds if self.bounds is not None else (-inf, -inf, inf, inf)
        circles = np.array(
            [[o.core.x, o.core.y, o.inflation] for o in self.obstacles if o.kind == "circle"]
        ).reshape(-1, 3)
        polygons = [o for o in self.obstacles if o.kind != "circle"]
        edges, owner = _edges(polygons)
        if not len(circles) and not len(edges):
            empty = np.zeros(0, dtype=np.int64)
            return PolygonKernel(
                (0.0, 0.0, 1.0, 0, 0), walls, cutoff, np.zeros(0, dtype=bool), np.zeros((0, 2)),
                np.zeros(1, dtype=np.int64), empty, circles, np.zeros(1, dtype=np.int64),
                np.zeros(0, dtype=bool), np.zeros(1, dtype=np.int64), empty, edges,
            )  # fmt: skip
        lo = np.min(np.vstack([circles[:, :2] - circles[:, 2:], edges[:, :2], edges[:, 2:]]), 0)
        hi = np.max(np.vstack([circles[:, :2] + circles[:, 2:], edges[:, :2], edges[:, 2:]]), 0)
        lo, hi = lo - cutoff, hi + cutoff
        size = max(_BUCKET, math.sqrt(float(np.prod(hi - lo)) / _MAX_BUCKETS))
        nx, ny = (int(v) for v in np.maximum(np.ceil((hi - lo) / size), 1))
        boxes = shapely.box(
            *(lo[:, None] + size * np.stack(np.divmod(np.arange(nx * ny), nx)[::-1])),
            *(lo[:, None] + size * (1 + np.stack(np.divmod(np.arange(nx * ny), nx)[::-1]))),
        )
        # A reference point per bucket, off its centre by an odd fraction so that it lies on
        # no edge of a map drawn on round numbers.
        reference = shapely.get_coordinates(shapely.centroid(boxes)) + size * np.array(
            [1.234567e-3, 7.654321e-4]
        )
        circle_start, circle_index = self._near_circles(boxes, circles, cutoff)
        entries = self._near_edges(boxes, edges, owner, cutoff)
        entry_bucket, entry_polygon, edge_start, edge_index = entries
        inside = shapely.contains_xy(
            np.array([p.core for p in polygons], dtype=object)[entry_polygon],
            reference[entry_bucket, 0],
            reference[entry_bucket, 1],
        )
        entry_start = np.searchsorted(entry_bucket, np.arange(nx * ny + 1))
        full = np.zeros(nx * ny, dtype=bool)
        if polygons:
            tree = shapely.STRtree([p.core for p in polygons])
            bucket, _ = tree.query(boxes, predicate="within")
            full[bucket] = True
        return PolygonKernel(
            (float(lo[0]), float(lo[1]), float(size), nx, ny), walls, cutoff, full, reference,
            circle_start, circle_index, circles, entry_start.astype(np.int64), inside,
            edge_start, edge_index, edges,
        )  # fmt: skip

    @staticmethod
    def _near_circles(boxes, circles, cutoff):
        """Per bucket, the circles whose surface comes within the cutoff of it (CSR)."""
        if not len(circles):
            return np.zeros(len(boxes) + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
        tree = shapely.STRtree(shapely.points(circles[:, :2]))
        bucket, circle = tree.query(
            boxes, predicate="dwithin", distance=cutoff + circles[:, 2].max()
        )
        far = shapely.distance(boxes[bucket], shapely.points(circles[circle, :2]))
        keep = far - circles[circle, 2] <= cutoff
        bucket, circle = bucket[keep], circle[keep]
        order = np.lexsort((circle, bucket))
        start = np.searchsorted(bucket[order], np.arange(len(boxes) + 1))
        return start.astype(np.int64), circle[order].astype(np.int64)

    @staticmethod
    def _near_edges(boxes, edges, owner, cutoff):
        """The (bucket, polygon) entries with the polygon's edges within the cutoff of the
        bucket, sorted by bucket then polygon, and each entry's edges (CSR)."""
        if not len(edges):
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty, np.zeros(1, dtype=np.int64), empty
        tree = shapely.STRtree(shapely.linestrings(edges.reshape(-1, 2, 2)))
        bucket, edge = tree.query(boxes, predicate="dwithin", distance=cutoff)
        order = np.lexsort((edge, owner[edge], bucket))
        bucket, edge = bucket[order], edge[order]
        polygon = owner[edge]
        first = np.r_[True, (bucket[1:] != bucket[:-1]) | (polygon[1:] != polygon[:-1])]
        starts = np.flatnonzero(first)
        edge_start = np.r_[starts, len(edge)].astype(np.int64)
        return bucket[starts], polygon[starts], edge_start, edge.astype(np.int64)


def _edges(polygons: Sequence[Obstacle]) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Every ring's edges ``[x0, y0, x1, y1]`` (E, 4) and the polygon each belongs to."""
    rows, owner = [], []
    for k, o in enumerate(polygons):
        for ring in [o.core.exterior, *o.core.interiors]:
            xy = np.asarray(ring.coords, dtype=float)
            rows.append(np.concatenate([xy[:-1], xy[1:]], axis=1))
            owner.append(np.full(len(xy) - 1, k))
    if not rows:
        return np.zeros((0, 4)), np.zeros(0, dtype=np.intp)
    return np.concatenate(rows), np.concatenate(owner)


def _wall_points(bounds: Bounds, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The nearest point of the walls to each point (n, 2)."""
    xmin, ymin, xmax, ymax = bounds
    x, y = points[:, 0], points[:, 1]
    gaps = np.stack([x - xmin, y - ymin, xmax - x, ymax - y], axis=1)
    side = np.argmin(gaps, axis=1)
    near = points.copy()
    near[side == 0, 0], near[side == 1, 1] = xmin, ymin
    near[side == 2, 0], near[side == 3, 1] = xmax, ymax
    return near


def _surface_point(obstacle: Obstacle, point: NDArray[np.float64]) -> NDArray[np.float64]:
    """The point of the obstacle's surface nearest to ``point`` (the point itself inside)."""
    if obstacle.kind == "circle":
        centre = np.array([obstacle.core.x, obstacle.core.y])
        away = point - centre
        length = float(np.hypot(*away))
        if length <= obstacle.inflation:
            return point.copy()
        return centre + obstacle.inflation * away / length
    line = shapely.shortest_line(shapely.Point(point), obstacle.core)
    return np.asarray(line.coords[1], dtype=float)
