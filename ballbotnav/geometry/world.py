"""The world a robot navigates: the workspace (bounds, static obstacles or an occupancy grid,
moving obstacles) with its obstacle field, the start state and the goal (paper Sec. V)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ballbotnav.geometry.obstacles import Obstacle

if TYPE_CHECKING:
    from ballbotnav.dynamics.params import RobotParams
    from ballbotnav.geometry.grid_field import GridField
    from ballbotnav.geometry.obstacle_field import ObstacleField

__all__ = ["DEFAULT_GOAL_TOLERANCE", "PASS_TOLERANCE", "Map", "MapTarget", "Waypoint"]

DEFAULT_GOAL_TOLERANCE = 0.05
"""Default ``goal.tolerance`` [m]."""


PASS_TOLERANCE = 0.3
"""A waypoint the robot flows through is visited by a policy whose goal (its tip, passed at
speed) lies this close to it [m]."""


@dataclass(frozen=True)
class Waypoint:
    """A point a tour visits on its way to the goal [m]: stopping there (``stop``: a stop
    policy whose goal lies within the goal tolerance of it) or flowing through it (a policy
    of either kind whose goal lies within :data:`PASS_TOLERANCE` of it)."""

    position: tuple[float, float]
    stop: bool = False

    @property
    def tolerance(self) -> float | None:
        """How close the visiting policy's goal must be [m] (None: the map's goal
        tolerance, for a stop)."""
        return None if self.stop else PASS_TOLERANCE


@dataclass(frozen=True)
class MapTarget:
    """The navigation goal: the ball within ``tolerance`` [m] of ``position``."""

    position: np.ndarray
    tolerance: float


@dataclass(frozen=True, eq=False)
class Map:
    """A navigation problem's workspace (validated; see :func:`~ballbotnav.io.maps.load_map`).

    Attributes
    ----------
    name : str
    bounds : tuple of float
        ``(xmin, ymin, xmax, ymax)`` [m]: walls (an occupancy grid's are its image's edges,
        these its bounding rectangle).
    start_position, start_velocity : ndarray, shape (2,)
        The start state [m, m/s]; the position is None when the file gives none (a bare
        occupancy grid: the command line's ``--start`` gives it).
    goal_position : ndarray, shape (2,)
        Where the robot must come to rest [m]; None when the file gives none (``--goal``).
    goal_tolerance : float
        Stop policies whose goal is this close to ``goal_position`` serve the goal [m].
    obstacles : tuple of Obstacle
        Static and moving named obstacles, in file order (a grid's cells are not among them).
    robot_radius : float or None
        The map's robot radius [m]; None means the robot's body radius.
    occupancy : GridField or None
        The occupancy grid the map is drawn on, as its obstacle field (the named static
        obstacles in it); None for a polygon map.
    waypoints : tuple of Waypoint
        Points to visit in order on the way to the goal (a tour); none by default.
    """

    name: str
    bounds: tuple[float, float, float, float]
    start_position: NDArray[np.float64] | None
    start_velocity: NDArray[np.float64]
    goal_position: NDArray[np.float64] | None
    goal_tolerance: float = DEFAULT_GOAL_TOLERANCE
    obstacles: tuple[Obstacle, ...] = ()
    robot_radius: float | None = None
    occupancy: GridField | None = None
    waypoints: tuple[Waypoint, ...] = ()

    def disc_radius(self, robot: RobotParams) -> float:
        """The radius [m] of the robot's disc, which collision checks and clearances use: the
        map's ``robot_radius``, else the robot's body radius."""
        return robot.body_radius if self.robot_radius is None else float(self.robot_radius)

    @property
    def start_state(self) -> NDArray[np.float64]:
        """The start state ``[x, y, vx, vy]``."""
        return np.concatenate([self.start_position, self.start_velocity])

    @property
    def static_obstacles(self) -> tuple[Obstacle, ...]:
        """The named obstacles that do not move, in file order."""
        return tuple(o for o in self.obstacles if not o.moving)

    @property
    def moving_obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles that move, in file order."""
        return tuple(o for o in self.obstacles if o.moving)

    @cached_property
    def field(self) -> ObstacleField:
        """The walls and static obstacles every layer asks
        (:mod:`~ballbotnav.geometry.obstacle_field`): the occupancy grid's, or a polygon field
        of the static obstacles within the bounds; built once."""
        if self.occupancy is not None:
            return self.occupancy
        from ballbotnav.geometry.polygon_field import PolygonField

        return PolygonField(self.static_obstacles, self.bounds)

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
