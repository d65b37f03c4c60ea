"""Obstacles: simple polygons (holes allowed) and circles, static or moving at a constant
velocity, and the moving ones as the arrays the executor's loop takes."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from ballbotnav.geometry.obstacle_kernels import MovingKernel

__all__ = ["Obstacle", "moving_kernel"]


@dataclass(frozen=True)
class Obstacle:
    """An obstacle: a simple polygon, or a circle kept exact as a centre and a radius.

    ``core`` is the polygon itself, or the circle's centre point with ``inflation`` its
    radius, so that the distance from any geometry to the obstacle is
    ``distance(geometry, core) - inflation`` (clipped at 0) without approximating circles.
    ``core`` and :attr:`shape` are where the obstacle is at t = 0; a moving obstacle
    (``velocity`` not zero) translates at ``velocity`` [m/s] from there.
    """

    id: str
    kind: str
    core: shapely.Geometry
    inflation: float = 0.0
    velocity: tuple[float, float] = (0.0, 0.0)

    @property
    def moving(self) -> bool:
        """Whether the obstacle moves (its velocity is not zero)."""
        return self.velocity != (0.0, 0.0)

    @property
    def shape(self) -> shapely.Geometry:
        """The obstacle at t = 0 as a polygon (circles approximated by 64 edges, for
        drawing)."""
        if self.kind == "circle":
            return self.core.buffer(self.inflation, quad_segs=16)
        return self.core

    def offset(self, t: ArrayLike) -> NDArray[np.float64]:
        """How far the obstacle has moved at times ``t`` (...): ``velocity * t``, (..., 2) [m]."""
        return np.asarray(t, dtype=float)[..., None] * np.asarray(self.velocity)

    def core_at(self, t: float) -> shapely.Geometry:
        """``core`` where the obstacle is at time ``t`` [s] (with ``inflation``, the
        obstacle itself)."""
        return self._moved(self.core, t)

    def shape_at(self, t: float) -> shapely.Geometry:
        """:attr:`shape` where the obstacle is at time ``t`` [s] (for drawing)."""
        return self._moved(self.shape, t)

    def _moved(self, geometry: shapely.Geometry, t: float) -> shapely.Geometry:
        return shapely.transform(geometry, lambda xy: xy + self.offset(t))

    def swept_core(self, t0: float, t1: float) -> shapely.Geometry:
        """A core that holds ``core_at(t)`` for every t in [t0, t1]: the convex hull of the
        cores at both ends (for a translation it holds every position in between; exact for
        circles and convex polygons, conservative otherwise). Grown by ``inflation``, it is
        the region the obstacle sweeps."""
        return shapely.convex_hull(shapely.union(self.core_at(t0), self.core_at(t1)))

    def comes_within(self, points: ArrayLike, t: float, reach: float) -> NDArray[np.bool_]:
        """Whether the obstacle, at any time from ``t`` [s] on, comes within ``reach`` [m] of
        each of the points (..., 2)."""
        points = np.asarray(points, dtype=float)
        speed = math.hypot(*self.velocity)
        if speed == 0.0:
            return self.distance(points, t) < reach
        core = self.core_at(t)
        xmin, ymin, xmax, ymax = shapely.bounds(core).tolist()
        corners = np.array([[xmin, ymin], [xmin, ymax], [xmax, ymin], [xmax, ymax]])
        # Once the obstacle has moved further than this from where it is at t, every point
        # of it is further than ``reach`` from the point.
        far = np.linalg.norm(points[..., None, :] - corners, axis=-1).max(axis=-1)
        far += reach + self.inflation
        # The points moving back along the obstacle's track is the obstacle moving forward.
        back = points - np.asarray(self.velocity) / speed * far[..., None]
        rays = shapely.linestrings(np.stack([points, back], axis=-2))
        return shapely.distance(core, rays) - self.inflation < reach

    def clearance(self, geometry: shapely.Geometry) -> float:
        """Distance [m] from a geometry to the obstacle at t = 0 (0 if they meet); exact for
        circles."""
        return max(float(shapely.distance(self.core, geometry)) - self.inflation, 0.0)

    def distance(self, points: ArrayLike, t: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Distance [m] from points (..., 2) to the obstacle where it is at times ``t``
        (broadcast against ``points[..., 0]``); 0 inside it. Exact for circles."""
        points = np.asarray(points, dtype=float)
        # Moving the points back by the obstacle's offset is moving the obstacle forward.
        here = points - self.offset(np.broadcast_to(t, points.shape[:-1]))
        gap = shapely.distance(self.core, shapely.points(here)) - self.inflation
        return np.maximum(gap, 0.0)


def moving_kernel(obstacles: Sequence[Obstacle]) -> MovingKernel:
    """Moving obstacles as arrays (:class:`~ballbotnav.geometry.obstacle_kernels.MovingKernel`):
    circles by centre, radius and velocity, polygons by the edges of every ring (holes
    included), positions at t = 0."""
    from ballbotnav.geometry.obstacle_kernels import MovingKernel

    circles, rings, velocity = [], [], []
    for o in obstacles:
        if o.kind == "circle":
            circles.append([o.core.x, o.core.y, o.inflation, *o.velocity])
            continue
        edges = []
        for ring in [o.core.exterior, *o.core.interiors]:
            xy = np.asarray(ring.coords, dtype=float)
            edges.append(np.concatenate([xy[:-1], xy[1:]], axis=1))
        rings.append(np.concatenate(edges))
        velocity.append(o.velocity)
    starts = np.cumsum([0, *(len(r) for r in rings)]).astype(np.int64)
    return MovingKernel(
        np.array(circles, dtype=float).reshape(-1, 5),
        np.concatenate(rings).reshape(-1, 4) if rings else np.zeros((0, 4)),
        starts,
        np.array(velocity, dtype=float).reshape(-1, 2),
    )
