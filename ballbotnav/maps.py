"""Map files: the workspace, its obstacles, the start state and the goal (Sec. V).

An obstacle is static, or moving at a constant velocity (a translation: its shape at time t
is its shape at t = 0 moved by ``velocity * t``). A map file (YAML,
``schemas/map.schema.json``) is validated by the schema and then by the checks a schema
cannot express: ordered bounds, start and goal inside the bounds and outside every obstacle
(moving ones where they are at t = 0), simple polygons, unique obstacle ids. Every problem is
reported at once.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.validation import explain_validity

from ballbotnav.disturbances import Disturbances, Push, SensorNoise
from ballbotnav.errors import InputError, Problem
from ballbotnav.fileio import blocked_by, duplicate_ids, load_yaml, validate

__all__ = ["DEFAULT_GOAL_TOLERANCE", "Map", "Obstacle", "load_map", "map_from_document"]

DEFAULT_GOAL_TOLERANCE = 0.05
"""Default ``goal.tolerance`` [m]."""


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

    def distance(self, points: ArrayLike, t: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Distance [m] from points (..., 2) to the obstacle where it is at times ``t``
        (broadcast against ``points[..., 0]``); 0 inside it. Exact for circles."""
        points = np.asarray(points, dtype=float)
        # Moving the points back by the obstacle's offset is moving the obstacle forward.
        here = points - self.offset(np.broadcast_to(t, points.shape[:-1]))
        gap = shapely.distance(self.core, shapely.points(here)) - self.inflation
        return np.maximum(gap, 0.0)


@dataclass(frozen=True, eq=False)
class Map:
    """A navigation problem's workspace (validated; see :func:`load_map`).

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
    disturbances : Disturbances
        The file's ``scenario`` section: what ``ballbotnav simulate`` disturbs runs with.
    """

    name: str
    bounds: tuple[float, float, float, float]
    start_position: NDArray[np.float64]
    start_velocity: NDArray[np.float64]
    goal_position: NDArray[np.float64]
    goal_tolerance: float = DEFAULT_GOAL_TOLERANCE
    obstacles: tuple[Obstacle, ...] = ()
    robot_radius: float | None = None
    disturbances: Disturbances = dataclasses.field(default_factory=Disturbances)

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

    def obstacle(self, obstacle_id: str) -> Obstacle:
        """The obstacle with this id (KeyError if none)."""
        for obstacle in self.obstacles:
            if obstacle.id == obstacle_id:
                return obstacle
        raise KeyError(obstacle_id)


def _obstacle(doc: dict[str, Any], index: int) -> Obstacle | str:
    """The obstacle of a schema-valid entry, or what is wrong with its polygon."""
    oid = doc.get("id", str(index))
    vx, vy = (float(v) for v in doc.get("velocity", (0.0, 0.0)))
    velocity = (vx, vy)
    if "circle" in doc:
        circle = doc["circle"]
        return Obstacle(
            oid, "circle", shapely.Point(circle["center"]), float(circle["radius"]), velocity
        )
    points = doc["polygon"]
    if points[0] == points[-1]:
        points = points[:-1]
    if len(points) < 3:
        return "needs at least 3 points (the closing point repeats the first)"
    polygon = shapely.Polygon(points)
    if not polygon.is_valid:
        # explain_validity says e.g. "Self-intersection[5 5]".
        why = re.sub(r"\[(\S+) (\S+)\]$", r" at (\1, \2)", explain_validity(polygon))
        return f"not a simple polygon: {why.lower()}"
    if polygon.area <= 0.0:
        return "not a simple polygon: it has no area"
    return Obstacle(oid, "polygon", polygon, velocity=velocity)


def _disturbances(doc: dict[str, Any]) -> Disturbances:
    """The disturbances of a schema-valid ``scenario`` section."""
    pushes = tuple(
        Push(float(p["t"]), float(p["force"][0]), float(p["force"][1]), float(p["duration"]))
        for p in doc.get("pushes", [])
    )
    random = doc.get("random_pushes", {})
    lo, hi = (float(v) for v in random.get("force", Disturbances.push_force))
    noise = doc.get("sensor_noise")
    return Disturbances(
        pushes=pushes,
        random_pushes=int(random.get("count", 0)),
        push_force=(lo, hi),
        sensor_noise=None if noise is None else SensorNoise(noise["angle"], noise["rate"]),
        model_error=float(doc.get("model_error", 0.0)),
    )


def map_from_document(doc: Any, source: str) -> Map:
    """Validate a parsed map document (schema, then semantics) and build the :class:`Map`.

    The semantic checks run on every part the schema accepted, so one pass reports every
    problem: bounds order, simple polygons, unique ids, start and goal inside the bounds and
    outside the obstacles (moving ones at t = 0).

    Raises
    ------
    InputError
        Listing every problem, each naming ``source`` and the field.
    """
    problems = validate(doc, "map", source)
    blocked = blocked_by(problems)
    if blocked(""):
        raise InputError(problems)
    bounds = None
    if not blocked("bounds"):
        xmin, ymin, xmax, ymax = (float(v) for v in doc["bounds"])
        if xmin < xmax and ymin < ymax:
            bounds = (xmin, ymin, xmax, ymax)
        else:
            message = "must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax"
            problems.append(Problem(source, "bounds", message))
    obstacles: list[Obstacle] = []
    ids: list[tuple[str, str]] = []
    items = [] if blocked("obstacles", inner=False) else doc.get("obstacles", [])
    for index, item in enumerate(items):
        field = f"obstacles[{index}]"
        if blocked(field):
            continue
        obstacle = _obstacle(item, index)
        if isinstance(obstacle, str):
            problems.append(Problem(source, f"{field}.polygon", obstacle))
        else:
            obstacles.append(obstacle)
        ids.append((field, item.get("id", str(index))))
    problems.extend(duplicate_ids(ids, source))
    scenario = doc.get("scenario", {})
    if not blocked("scenario.random_pushes.force"):
        lo, hi = scenario.get("random_pushes", {}).get("force", Disturbances.push_force)
        if lo > hi:
            message = f"needs lo <= hi, got [{lo:g}, {hi:g}]"
            problems.append(Problem(source, "scenario.random_pushes.force", message))
    for field in ("start.position", "goal.position"):
        if blocked(field):
            continue
        part, key = field.split(".")
        x, y = (float(v) for v in doc[part][key])
        if bounds is not None and not (bounds[0] <= x <= bounds[2] and bounds[1] <= y <= bounds[3]):
            problems.append(Problem(source, field, f"lies outside the bounds {list(bounds)}"))
        hit = [o.id for o in obstacles if o.distance([x, y]) == 0.0]
        if hit:
            problems.append(Problem(source, field, f"lies inside obstacle {', '.join(hit)}"))
    if problems:
        raise InputError(problems)
    return Map(
        name=doc.get("name", Path(source).stem),
        bounds=bounds,
        start_position=np.array(doc["start"]["position"], dtype=float),
        start_velocity=np.array(doc["start"].get("velocity", [0.0, 0.0]), dtype=float),
        goal_position=np.array(doc["goal"]["position"], dtype=float),
        goal_tolerance=float(doc["goal"].get("tolerance", DEFAULT_GOAL_TOLERANCE)),
        obstacles=tuple(obstacles),
        robot_radius=doc.get("robot_radius"),
        disturbances=_disturbances(scenario),
    )


def load_map(path: str | os.PathLike[str]) -> Map:
    """Load and validate a map file (schema ``map``, then the semantic checks).

    Raises
    ------
    InputError
        Every problem found, each naming the file and the field.
    """
    return map_from_document(load_yaml(path), str(path))
