"""Map files: the workspace, its obstacles, the start state and the goal (Sec. V).

An obstacle is static, or moving at a constant velocity (a translation: its shape at time t
is its shape at t = 0 moved by ``velocity * t``). A map file (YAML,
``schemas/map.schema.json``) is validated by the schema and then by the checks a schema
cannot express: ordered and plausible bounds, start and goal inside the bounds and outside
every obstacle (moving ones where they are at t = 0), simple polygons, unique obstacle ids.
A map may be drawn on an occupancy grid (``occupancy``), and a bare ROS map_server YAML is a
map too (:mod:`ballbotnav.io.map_server`): a grid with no start or goal, which the command
line gives. Every problem is reported at once.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.validation import explain_validity

from ballbotnav.errors import InputError, Problem
from ballbotnav.execution.disturbances import Disturbances, Push, SensorNoise
from ballbotnav.geometry.grid_field import CELL_NAMES, GridField
from ballbotnav.geometry.obstacle_field import WALL, Bounds, ObstacleField
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.occupancy import OccupancyGrid
from ballbotnav.geometry.polygon_field import PolygonField
from ballbotnav.geometry.world import DEFAULT_GOAL_TOLERANCE, Map, Waypoint
from ballbotnav.io.files import blocked_by, duplicate_ids, load_yaml, read_bytes, validate
from ballbotnav.io.map_server import (
    is_map_server_document,
    load_occupancy_grid,
    occupancy_from_document,
)

__all__ = [
    "LARGEST_MAP",
    "LARGEST_RADIUS",
    "QUERY_FIELDS",
    "load_map",
    "load_map_scenario",
    "map_from_document",
    "point_problems",
    "query_problems",
    "read_map_document",
]

LARGEST_MAP = 2000.0
"""Longest side of a plausible map [m]: a ballbot's workspace is a building or a campus."""

LARGEST_RADIUS = 2.0
"""Largest plausible robot radius [m] (ten times the CMU ballbot's)."""

QUERY_FIELDS = ("start.position", "goal.position")
"""The map file's fields of the start and the goal."""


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


def read_map_document(
    doc: Any, source: str, *, unknown: str | None = None
) -> tuple[Map, Disturbances]:
    """Validate a parsed map document (schema, then semantics) and build the
    :class:`~ballbotnav.geometry.world.Map` and the disturbances of its ``scenario`` section
    (what ``ballbotnav simulate`` disturbs runs with).

    The document is a ballbotnav map, or a bare ROS map_server YAML (an occupancy grid with no
    start or goal: :func:`~ballbotnav.io.map_server.is_map_server_document`). A ballbotnav
    map either has ``bounds`` or draws its workspace from an occupancy grid
    (``occupancy: {map: GRID.yaml, unknown: obstacle}``, the path relative to the map file),
    its named obstacles added to the grid's. ``unknown`` (``obstacle`` or ``free``) overrides
    what the grid's unknown cells are (``--unknown``).

    The semantic checks run on every part the schema accepted, so one pass reports every
    problem: bounds order and plausibility (a map in centimetres is named as such), simple
    polygons, unique ids, start and goal inside the bounds and outside the obstacles and the
    grid's blocked cells (moving obstacles at t = 0).

    Raises
    ------
    InputError
        Listing every problem, each naming ``source`` and the field.
    """
    if is_map_server_document(doc):
        grid = occupancy_from_document(doc, source)
        field = GridField(grid, unknown_free=unknown == "free")
        return _grid_map(field, Path(source).stem), Disturbances()
    problems = validate(doc, "map", source)
    blocked = blocked_by(problems)
    if blocked(""):
        raise InputError(problems)
    grid = None
    if "occupancy" in doc and not blocked("occupancy"):
        grid, grid_problems = _occupancy(doc["occupancy"], source)
        problems.extend(grid_problems)
    bounds = None
    if grid is not None:
        bounds = grid.transform.bounds
    elif not blocked("bounds") and "bounds" in doc:
        bounds = _bounds(doc["bounds"], doc.get("robot_radius"), source, problems)
    if not blocked("robot_radius") and "robot_radius" in doc:
        problems.extend(_radius_problems(float(doc["robot_radius"]), source))
    obstacles = _obstacles(doc, source, blocked, problems)
    scenario = doc.get("scenario", {})
    if not blocked("scenario.random_pushes.force"):
        lo, hi = scenario.get("random_pushes", {}).get("force", Disturbances.push_force)
        if lo > hi:
            message = f"needs lo <= hi, got [{lo:g}, {hi:g}]"
            problems.append(Problem(source, "scenario.random_pushes.force", message))
    section = {} if blocked("occupancy") else doc.get("occupancy", {})
    unknown = unknown or section.get("unknown", "obstacle")
    static = [o for o in obstacles if not o.moving]
    grid_field = None
    if grid is not None:
        grid_field = GridField(grid, unknown_free=unknown == "free", obstacles=static)
    field = grid_field or PolygonField(static, bounds)
    points = {f: _position(doc, f) for f in QUERY_FIELDS if not blocked(f)}
    via = [] if blocked("waypoints") else doc.get("waypoints", [])
    points |= {f"waypoints[{k}].position": w["position"] for k, w in enumerate(via)}
    moving = [o for o in obstacles if o.moving]
    radius = None if blocked("robot_radius") else doc.get("robot_radius")
    problems += point_problems(points, bounds, field, moving, source, radius=radius)
    if problems:
        raise InputError(problems)
    start, goal = doc.get("start"), doc.get("goal")
    world = Map(
        name=doc.get("name", Path(source).stem),
        bounds=bounds,
        start_position=None if start is None else np.array(start["position"], dtype=float),
        start_velocity=np.array((start or {}).get("velocity", [0.0, 0.0]), dtype=float),
        goal_position=None if goal is None else np.array(goal["position"], dtype=float),
        goal_tolerance=float((goal or {}).get("tolerance", DEFAULT_GOAL_TOLERANCE)),
        obstacles=tuple(obstacles),
        robot_radius=doc.get("robot_radius"),
        occupancy=grid_field,
        waypoints=tuple(
            Waypoint((float(w["position"][0]), float(w["position"][1])), bool(w.get("stop")))
            for w in via
        ),
    )
    return world, _disturbances(scenario)


def _position(doc: dict[str, Any], field: str) -> Any:
    """The value of ``start.position`` or ``goal.position`` (None when not given)."""
    part, key = field.split(".")
    return doc.get(part, {}).get(key)


def _grid_map(field: GridField, name: str) -> Map:
    """A bare occupancy grid as a map: its bounds, no start, no goal."""
    return Map(
        name=name,
        bounds=field.bounds,
        start_position=None,
        start_velocity=np.zeros(2),
        goal_position=None,
        occupancy=field,
    )


def _occupancy(section: dict[str, Any], source: str) -> tuple[OccupancyGrid | None, list[Problem]]:
    """The occupancy grid a map file names (relative to its folder), or its problems."""
    path = Path(section["map"])
    if not path.is_absolute():
        path = Path(source).parent / path
    try:
        # A grid file that cannot be read is this file's field's problem; one that can
        # speaks for itself.
        read_bytes(path, named_in=(source, "occupancy.map"), shown_as=section["map"])
        return load_occupancy_grid(path), []
    except InputError as exc:
        return None, list(exc.problems)


def _bounds(values: Any, radius: Any, source: str, problems: list[Problem]) -> Bounds | None:
    """Ordered, plausible bounds, or None with the problem added."""
    xmin, ymin, xmax, ymax = (float(v) for v in values)
    if not (xmin < xmax and ymin < ymax):
        message = "must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax"
        problems.append(Problem(source, "bounds", message))
        return None
    side = max(xmax - xmin, ymax - ymin)
    if side > LARGEST_MAP:
        message = (
            f"the map spans {side:g} m, more than any ballbot's workspace ({LARGEST_MAP:g} m): "
            f"is it in {_unit(side / LARGEST_MAP)}? ballbotnav's maps are in metres"
        )
        problems.append(Problem(source, "bounds", message))
    return xmin, ymin, xmax, ymax


def _unit(factor: float) -> str:
    """The unit a length too large by ``factor`` was likely given in."""
    return "millimetres" if factor > 30.0 else "centimetres"


def _radius_problems(radius: float, source: str) -> list[Problem]:
    """The robot radius of a map file, if implausible for a ballbot."""
    if radius > LARGEST_RADIUS:
        message = (
            f"{radius:g} m is no ballbot's radius (the CMU ballbot's is 0.185 m, at most "
            f"{LARGEST_RADIUS:g} m here): is the map in {_unit(radius / 0.185 / 10)}? "
            "ballbotnav's maps are in metres"
        )
        return [Problem(source, "robot_radius", message)]
    return []


def _obstacles(
    doc: dict[str, Any], source: str, blocked, problems: list[Problem]
) -> list[Obstacle]:
    """The valid obstacles of a schema-checked document (problems of the others added)."""
    obstacles: list[Obstacle] = []
    ids: list[tuple[str, str]] = []
    items = [] if blocked("obstacles", inner=False) else doc.get("obstacles", [])
    for index, item in enumerate(items):
        field = f"obstacles[{index}]"
        if isinstance(item, dict) and not blocked(f"{field}.id"):
            # An obstacle with another bad field still has an id that may repeat.
            ids.append((field, item.get("id", str(index))))
        if blocked(field):
            continue
        obstacle = _obstacle(item, index)
        if isinstance(obstacle, str):
            problems.append(Problem(source, f"{field}.polygon", obstacle))
        else:
            obstacles.append(obstacle)
    problems.extend(duplicate_ids(ids, source))
    return obstacles


def query_problems(
    world: Map, source: str, *, radius: float | None = None, fields: tuple[str, str] = QUERY_FIELDS
) -> list[Problem]:
    """What is wrong with a map's start and goal (:func:`point_problems` on them); ``fields``
    name the two in the messages (the file's fields, or the command line's ``--start`` and
    ``--goal``)."""
    points = dict(zip(fields, (world.start_position, world.goal_position), strict=True))
    return point_problems(
        points, world.bounds, world.field, world.moving_obstacles, source, radius=radius
    )


def point_problems(
    points: dict[str, Any],
    bounds: Bounds | None,
    field: ObstacleField,
    moving: Sequence[Obstacle],
    source: str,
    *,
    radius: float | None = None,
) -> list[Problem]:
    """What is wrong with positions (by field name; None: not given): each must lie inside
    the bounds and, with ``radius``, the robot's disc there must clear every wall, static
    obstacle and blocked grid cell (occupied, or unknown unless unknown space is free);
    without it, the point itself must. Moving obstacles count where they are at t = 0."""
    problems = []
    for name, point in points.items():
        if point is None:
            continue
        x, y = (float(v) for v in point)
        if bounds is not None and not (bounds[0] <= x <= bounds[2] and bounds[1] <= y <= bounds[3]):
            problems.append(Problem(source, name, f"lies outside the bounds {list(bounds)}"))
            continue
        reach = radius or 0.0
        gaps, names = field.near(np.array([[x, y]]), reach)
        gap, nearest = float(gaps[0]), names[0]
        # Without a radius only the point counts (the bounds are checked above).
        touching = gap < radius if radius is not None else gap == 0.0
        hit = [nearest] if touching and (radius is not None or nearest != WALL) else []
        hit += [o.id for o in moving if o.distance([x, y]) <= reach]
        if not hit:
            continue
        if radius is None:
            message = f"lies inside {_things(hit)}"
        else:
            message = (
                f"the robot's disc (radius {radius:g} m) there overlaps {_things(hit)} by "
                f"{radius - max(gap, 0.0):.3f} m"
            )
        problems.append(Problem(source, name, message))
    return problems


def _things(names: list[str]) -> str:
    """Obstacle ids and cell kinds as a message names them."""
    named = [n if n in (WALL, *CELL_NAMES.values()) else f"obstacle {n}" for n in names]
    return ", ".join(named)


def map_from_document(doc: Any, source: str) -> Map:
    """The :class:`~ballbotnav.geometry.world.Map` of a parsed map document (see
    :func:`read_map_document`)."""
    return read_map_document(doc, source)[0]


def load_map(path: str | os.PathLike[str], role: str = "MAP", *, unknown: str | None = None) -> Map:
    """Load and validate a map file (a ballbotnav map or a map_server grid's YAML: see
    :func:`read_map_document`); ``role`` names the argument in the message about an empty
    path.

    Raises
    ------
    InputError
        Every problem found, each naming the file and the field.
    """
    return load_map_scenario(path, role, unknown=unknown)[0]


def load_map_scenario(
    path: str | os.PathLike[str], role: str = "MAP", *, unknown: str | None = None
) -> tuple[Map, Disturbances]:
    """Load and validate a map file: its map and its ``scenario`` section's disturbances
    (``role``, ``unknown``: as for :func:`load_map`).

    Raises
    ------
    InputError
        Every problem found, each naming the file and the field.
    """
    return read_map_document(load_yaml(path, role), str(path), unknown=unknown)
