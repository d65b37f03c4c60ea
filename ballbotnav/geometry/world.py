"""The world a robot navigates: the workspace bounds, its obstacles (static or moving at a
constant velocity), the start state and the goal (paper Sec. V)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

__all__ = ["DEFAULT_GOAL_TOLERANCE", "Map", "MapTarget", "Obstacle", "ObstacleGeometry"]

DEFAULT_GOAL_TOLERANCE = 0.05
"""Default ``goal.tolerance`` [m]."""


@dataclass(frozen=True)
class MapTarget:
    """The navigation goal: the ball within ``tolerance`` [m] of ``position``."""

    position: np.ndarray
    tolerance: float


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


@dataclass(frozen=True, eq=False)
class ObstacleGeometry:
    """Obstacles as arrays, exactly: circles as centre and radius, polygons by their edges.

    ``circles`` (C, 5) rows ``[cx, cy, radius, vx, vy]``; ``edges`` (E, 4) rows ``[x0, y0,
    x1, y1]`` of every polygon's exterior ring, polygon k owning rows ``starts[k]`` to
    ``starts[k + 1]``; ``polygon_velocity`` (P, 2). Positions are at t = 0; each obstacle
    translates at its velocity.
    :func:`~ballbotnav.geometry.obstacle_kernels.obstacle_distance` is the distance from a
    point to the nearest of them, for the compiled executor and the clearance of a recorded
    run alike.
    """

    circles: NDArray[np.float64]
    edges: NDArray[np.float64]
    starts: NDArray[np.int64]
    polygon_velocity: NDArray[np.float64]

    @classmethod
    def from_obstacles(cls, obstacles: Sequence[Obstacle | shapely.Geometry]) -> ObstacleGeometry:
        """The geometry of obstacles (or of plain shapely polygons, static)."""
        circles, rings, velocity = [], [], []
        for o in obstacles:
            if isinstance(o, Obstacle) and o.kind == "circle":
                circles.append([o.core.x, o.core.y, o.inflation, *o.velocity])
                continue
            polygon = o.core if isinstance(o, Obstacle) else o
            xy = np.asarray(polygon.exterior.coords, dtype=float)
            rings.append(np.concatenate([xy[:-1], xy[1:]], axis=1))
            velocity.append(o.velocity if isinstance(o, Obstacle) else (0.0, 0.0))
        starts = np.cumsum([0, *(len(r) for r in rings)]).astype(np.int64)
        return cls(
            np.array(circles, dtype=float).reshape(-1, 5),
            np.concatenate(rings).reshape(-1, 4) if rings else np.zeros((0, 4)),
            starts,
            np.array(velocity, dtype=float).reshape(-1, 2),
        )

    @property
    def arrays(self) -> tuple[NDArray[np.float64], ...]:
        """The arrays :func:`~ballbotnav.geometry.obstacle_kernels.obstacle_distance` takes."""
        return self.circles, self.edges, self.starts, self.polygon_velocity

    def distance(self, points: ArrayLike, t: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Distance [m] from points (N, 2) to the nearest obstacle at times ``t`` (N,); 0
        inside one, inf without obstacles."""
        points = np.ascontiguousarray(np.atleast_2d(points), dtype=float)
        times = np.ascontiguousarray(np.broadcast_to(t, points.shape[:1]), dtype=float)
        from ballbotnav.geometry.obstacle_kernels import distances

        out = np.empty(len(points))
        distances(*self.arrays, points, times, out)
        return out


@dataclass(frozen=True, eq=False)
class Map:
    """A navigation problem's workspace (validated; see :func:`~ballbotnav.io.maps.load_map`).

    Attributes
    ----------
    name : str
    bounds : tuple of float
        ``(xmin, ymin, xmax, ymax)`` [m].
    start_position, start_velocity : ndarray, shape (2,)
        The start state [m, m/s].
    goal_position : ndarray, shape (2,)
        Where the robot must come to rest [m].
    goal_tolerance : float
        Stop policies whose goal is this close to ``goal_position`` serve the goal [m].
    obstacles : tuple of Obstacle
        Static and moving, in file order.
    robot_radius : float or None
        The map's robot radius [m]; None means the robot's body radius.
    """

    name: str
    bounds: tuple[float, float, float, float]
    start_position: NDArray[np.float64]
    start_velocity: NDArray[np.float64]
    goal_position: NDArray[np.float64]
    goal_tolerance: float = DEFAULT_GOAL_TOLERANCE
    obstacles: tuple[Obstacle, ...] = ()
    robot_radius: float | None = None

    @property
    def start_state(self) -> NDArray[np.float64]:
        """The start state ``[x, y, vx, vy]``."""
        return np.concatenate([self.start_position, self.start_velocity])

    @property
    def static_obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles that do not move, in file order."""
        return tuple(o for o in self.obstacles if not o.moving)

    @property
    def moving_obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles that move, in file order."""
        return tuple(o for o in self.obstacles if o.moving)

    @cached_property
    def static_geometry(self) -> ObstacleGeometry:
        """The static obstacles' exact geometry, built once."""
        return ObstacleGeometry.from_obstacles(self.static_obstacles)

    @property
    def target(self) -> MapTarget:
        """The navigation goal: the goal position within the goal tolerance."""
        return MapTarget(np.asarray(self.goal_position, float), self.goal_tolerance)

    def obstacle(self, obstacle_id: str) -> Obstacle:
        """The obstacle with this id (KeyError if none)."""
        for obstacle in self.obstacles:
            if obstacle.id == obstacle_id:
                return obstacle
        raise KeyError(obstacle_id)
