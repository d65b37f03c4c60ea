"""Map files: the workspace, its obstacles, the start state and the goal (Sec. V).

An obstacle is static, or moving at a constant velocity (a translation: its shape at time t
is its shape at t = 0 moved by ``velocity * t``). A map file (YAML,
``schemas/map.schema.json``) is validated by the schema and then by the checks a schema
cannot express: ordered bounds, start and goal inside the bounds and outside every obstacle
(moving ones where they are at t = 0), simple polygons, unique obstacle ids. Every problem is
reported at once.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.validation import explain_validity

from ballbotnav.errors import InputError, Problem
from ballbotnav.execution.disturbances import Disturbances, Push, SensorNoise
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.world import DEFAULT_GOAL_TOLERANCE, Map
from ballbotnav.io.files import blocked_by, duplicate_ids, load_yaml, validate

__all__ = ["load_map", "load_map_scenario", "map_from_document", "read_map_document"]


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


def read_map_document(doc: Any, source: str) -> tuple[Map, Disturbances]:
    """Validate a parsed map document (schema, then semantics) and build the
    :class:`~ballbotnav.geometry.world.Map` and the disturbances of its ``scenario`` section
    (what ``ballbotnav simulate`` disturbs runs with).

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
    world = Map(
        name=doc.get("name", Path(source).stem),
        bounds=bounds,
        start_position=np.array(doc["start"]["position"], dtype=float),
        start_velocity=np.array(doc["start"].get("velocity", [0.0, 0.0]), dtype=float),
        goal_position=np.array(doc["goal"]["position"], dtype=float),
        goal_tolerance=float(doc["goal"].get("tolerance", DEFAULT_GOAL_TOLERANCE)),
        obstacles=tuple(obstacles),
        robot_radius=doc.get("robot_radius"),
    )
    return world, _disturbances(scenario)


def map_from_document(doc: Any, source: str) -> Map:
    """The :class:`~ballbotnav.geometry.world.Map` of a parsed map document (see
    :func:`read_map_document`)."""
    return read_map_document(doc, source)[0]


def load_map(path: str | os.PathLike[str], role: str = "MAP") -> Map:
    """Load and validate a map file (schema ``map``, then the semantic checks); ``role`` names
    the argument in the message about an empty path.

    Raises
    ------
    InputError
        Every problem found, each naming the file and the field.
    """
    return map_from_document(load_yaml(path, role), str(path))


def load_map_scenario(path: str | os.PathLike[str], role: str = "MAP") -> tuple[Map, Disturbances]:
    """Load and validate a map file: its map and its ``scenario`` section's disturbances
    (``role``: as for :func:`load_map`).

    Raises
    ------
    InputError
        Every problem found, each naming the file and the field.
    """
    return read_map_document(load_yaml(path, role), str(path))
