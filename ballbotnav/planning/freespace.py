"""The free space of the robot's centre: where its disc clears every static obstacle.

The robot is a disc of radius r (the map's ``robot_radius``, else the robot's body radius).
Its centre may go where the disc stays inside the workspace bounds and touches no static
obstacle: the bounds shrunk by r less the obstacles grown by r (the configuration space of
a disc). Moving obstacles are left out, as in the collision filtering of
:mod:`ballbotnav.planning.prepares`: they are handled during execution. The *clearance* of
a point is the gap the disc keeps there, its distance to the nearest obstacle or bound less r.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from ballbotnav.geometry.world import Map

__all__ = ["FreeSpace", "free_space"]

_CIRCLE_SEGMENTS = 16
"""Quarter-circle segments of a grown obstacle's round corners."""


@dataclass(frozen=True, eq=False)
class FreeSpace:
    """The free space of a disc's centre in a map.

    Attributes
    ----------
    world : Map
    radius : float
        The robot's radius r [m].
    region : shapely.Geometry
        Where the centre may be (a polygon, or several when the obstacles cut the map).
    """

    world: Map
    radius: float
    region: shapely.Geometry

    def clearance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Gap the disc keeps at points ``(..., 2)`` [m]: distance to the nearest static
        obstacle (exact for circles) or bound, less r; negative where the disc collides."""
        points = np.asarray(points, dtype=float)
        xmin, ymin, xmax, ymax = self.world.bounds
        gap = np.minimum.reduce(
            [
                points[..., 0] - xmin,
                points[..., 1] - ymin,
                xmax - points[..., 0],
                ymax - points[..., 1],
            ]
        )
        for obstacle in self.world.static_obstacles:
            inside = shapely.contains_xy(obstacle.core, points[..., 0], points[..., 1])
            gap = np.minimum(gap, np.where(inside, 0.0, obstacle.distance(points)))
        return gap - self.radius

    def segment_clearance(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
        """Smallest clearance along segments from ``a`` to ``b`` (``(..., 2)`` each) [m];
        negative for a segment that leaves the free space."""
        lines = shapely.linestrings(np.stack(np.broadcast_arrays(a, b), axis=-2))
        inside = shapely.covers(self.region, lines)
        gap = shapely.distance(self.region.boundary, lines)
        return np.where(inside, gap, -1.0)

    def passage_width(self, points: ArrayLike) -> NDArray[np.float64]:
        """Width [m] of the passage through points ``(n, 2)`` of the free space: across it
        along the line from the nearest obstacle or bound through the point to the first
        one beyond, the robot's disc included on both sides (``2 r`` more than the free
        space's own width there). A point by one wall in an open hall has the hall's width,
        not twice its distance to that wall."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        boundary = self.region.boundary
        spots = shapely.points(points)
        near = shapely.get_coordinates(shapely.shortest_line(boundary, spots)).reshape(-1, 2, 2)
        away = points - near[:, 0]
        first = np.linalg.norm(away, axis=1)
        xmin, ymin, xmax, ymax = self.world.bounds
        reach = math.hypot(xmax - xmin, ymax - ymin)
        direction = away / np.where(first > 0.0, first, 1.0)[:, None]
        rays = shapely.linestrings(np.stack([points, points + reach * direction], axis=1))
        beyond = shapely.distance(spots, shapely.intersection(rays, boundary))
        return np.where(first > 0.0, first + beyond, 0.0) + 2.0 * self.radius

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether the centre may be at points ``(..., 2)``."""
        points = np.asarray(points, dtype=float)
        return shapely.covers(self.region, shapely.points(points))

    def component(self, point: ArrayLike) -> shapely.Geometry | None:
        """The connected part of the free space that holds ``point`` (None if none)."""
        spot = shapely.Point(np.asarray(point, dtype=float))
        for part in shapely.get_parts(self.region):
            if part.covers(spot):
                return part
        return None


def free_space(world: Map, radius: float) -> FreeSpace:
    """The free space of a disc of ``radius`` [m] in ``world`` (static obstacles only).

    Round corners of the grown obstacles are polygons whose edges lie outside the exact
    offset curve (vertices pushed out by ``1/cos``), so the region never holds a point
    where the disc would collide.
    """
    xmin, ymin, xmax, ymax = world.bounds
    region = shapely.box(xmin + radius, ymin + radius, xmax - radius, ymax - radius)
    if xmax - xmin <= 2 * radius or ymax - ymin <= 2 * radius:
        region = shapely.Polygon()
    grow = 1.0 / math.cos(math.pi / (4 * _CIRCLE_SEGMENTS))
    grown = [
        o.core.buffer((o.inflation + radius) * grow, quad_segs=_CIRCLE_SEGMENTS)
        for o in world.static_obstacles
    ]
    if grown:
        region = region.difference(shapely.union_all(grown))
    return FreeSpace(world=world, radius=radius, region=shapely.normalize(region))
