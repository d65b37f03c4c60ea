"""The free space of the robot's centre: where its disc clears every wall and static obstacle.

The robot is a disc of radius r (the map's ``robot_radius``, else the robot's body radius).
Its centre may go where the disc touches no static obstacle and stays inside the bounds (the
configuration space of a disc). Everything is asked of the map's obstacle field
(:mod:`ballbotnav.geometry.obstacle_field`), a polygon map's or an occupancy grid's alike.
Moving obstacles are left out, as in the collision filtering of
:mod:`ballbotnav.planning.prepares`: they are handled during execution. The *clearance* of a
point is the gap the disc keeps there, its distance to the nearest obstacle or wall less r.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from ballbotnav.geometry.obstacle_field import ObstacleField
from ballbotnav.geometry.world import Map

__all__ = ["FreeSpace", "free_space"]


@dataclass(frozen=True, eq=False)
class FreeSpace:
    """The free space of a disc's centre in a map.

    Attributes
    ----------
    world : Map
    radius : float
        The robot's radius r [m].
    region : shapely.Geometry
        Where the centre may be (a polygon, or several when the obstacles cut the map), as
        the field draws it (:meth:`~ballbotnav.geometry.obstacle_field.ObstacleField.free_region`).
    """

    world: Map
    radius: float
    region: shapely.Geometry

    @property
    def field(self) -> ObstacleField:
        """The map's obstacle field."""
        return self.world.field

    def clearance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Gap the disc keeps at points ``(..., 2)`` [m]: distance to the nearest static
        obstacle or wall, less r; negative where the disc collides."""
        return self.field.clearance(points, self.radius)

    def segment_clearance(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
        """Smallest clearance along segments from ``a`` to ``b`` (``(..., 2)`` each) [m];
        negative for a segment on which the disc collides."""
        return self.field.segment_distance(a, b) - self.radius

    def segments_clear(self, a: ArrayLike, b: ArrayLike, need: ArrayLike) -> NDArray[np.bool_]:
        """Whether the disc keeps a clearance of at least ``need`` [m] all along the segments
        from ``a`` to ``b`` (cheaper than :meth:`segment_clearance` on a grid)."""
        return self.field.segments_clear(a, b, np.asarray(need, dtype=float) + self.radius)

    def passage_width(self, points: ArrayLike) -> NDArray[np.float64]:
        """Width [m] of the passage through points ``(n, 2)`` of the free space: across it
        along the line from the nearest obstacle or wall through the point to the first one
        beyond, wall to wall (the disc's clearance on both sides and its diameter). A point by
        one wall in an open hall has the hall's width, not twice its distance to that wall."""
        return self._across(points)[0]

    def passage(self, point: ArrayLike) -> tuple[float, tuple[str, str], tuple[tuple, tuple]]:
        """The width [m] of the passage through one point (as :meth:`passage_width`), the
        obstacles (or walls) that make it, the nearest one and the first beyond, and their
        nearest points."""
        here = np.asarray(point, dtype=float).reshape(1, 2)
        width, far = self._across(here)
        nearest = self.field.nearest(np.concatenate([here, far]))
        a, b = (tuple(float(v) for v in p) for p in nearest.points)
        return float(width[0]), (nearest.names[0], nearest.names[1]), (a, b)

    def _across(self, points: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Widths across points (n, 2), and where each line across meets the far side."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        near = self.field.nearest(points).points
        away = points - near
        first = np.linalg.norm(away, axis=1)
        direction = away / np.where(first > 0.0, first, 1.0)[:, None]
        beyond = self.field.ray_free_length(points, direction, self.radius)
        far = points + direction * (beyond + self.radius)[:, None]
        gap = np.maximum(self.clearance(points), 0.0)
        return np.where(first > 0.0, gap + beyond, 0.0) + 2.0 * self.radius, far

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether the centre may be at points ``(..., 2)``: the disc there touches nothing."""
        return self.clearance(points) >= 0.0

    def component(self, point: ArrayLike) -> shapely.Geometry | None:
        """The connected part of the free region that holds ``point`` (None if none)."""
        spot = shapely.Point(np.asarray(point, dtype=float))
        for part in shapely.get_parts(self.region):
            if part.covers(spot):
                return part
        return None


def free_space(world: Map, radius: float) -> FreeSpace:
    """The free space of a disc of ``radius`` [m] in ``world`` (static obstacles only)."""
    return FreeSpace(world=world, radius=radius, region=world.field.free_region(radius))
