"""Loading a navigation problem's inputs together: map, policies, robot, and the start and goal
the command line may give (every problem in every file reported at once), and whether the
policies were placed for this map.

A map file may leave out its start and goal (a bare occupancy grid has neither); the command
line's ``--start X,Y[,VX,VY]`` and ``--goal X,Y`` give or replace them. Either way they are
checked as file fields are, once the robot is known: inside the bounds, and the robot's disc
there clear of every wall, obstacle and blocked grid cell.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import InputError, Problem
from ballbotnav.execution.disturbances import Disturbances
from ballbotnav.execution.scenario import Scenario
from ballbotnav.geometry.world import Map, Waypoint
from ballbotnav.io.files import load_yaml, quote, validate
from ballbotnav.io.maps import QUERY_FIELDS, point_problems, query_problems, read_map_document
from ballbotnav.io.policies import PolicyDocument, read_policies_document
from ballbotnav.io.robot import load_robot

__all__ = ["load_scenario", "load_world", "with_query"]

_OPTIONS = ("--start", "--goal")


def with_query(
    world: Map,
    source: str,
    *,
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    robot: RobotParams | None = None,
    required: bool = True,
    via: Sequence[tuple[float, float, bool]] = (),
) -> Map:
    """``world`` with the start ``(x, y)`` or ``(x, y, vx, vy)`` and the goal ``(x, y)`` given
    (the file's kept where None), checked: both present when ``required``, inside the bounds,
    and the robot's disc (the map's ``robot_radius``, else ``robot``'s body radius) clear of
    every obstacle there. ``source`` is the map file the problems name.

    Raises
    ------
    InputError
        Every problem, named by the file's field or the command line's option.
    """
    changes: dict[str, Any] = {}
    if start is not None:
        changes["start_position"] = np.array(start[:2], dtype=float)
        changes["start_velocity"] = np.array(start[2:] if len(start) > 2 else (0.0, 0.0))
    if goal is not None:
        changes["goal_position"] = np.array(goal[:2], dtype=float)
    if via:
        changes["waypoints"] = tuple(
            Waypoint((float(x), float(y)), bool(stop)) for x, y, stop in via
        )
    world = dataclasses.replace(world, **changes) if changes else world
    problems = []
    points = (world.start_position, world.goal_position)
    for point, field, option in zip(points, QUERY_FIELDS, _OPTIONS, strict=True):
        if required and point is None:
            where = field.split(".")[0]
            if world.occupancy is not None and world.occupancy.grid.source == source:
                message = f"missing: a bare occupancy grid has none, give {option} X,Y"
            else:
                message = f"missing: give it in the map file ({where}: position) or {option} X,Y"
            problems.append(Problem(source, where, message))
    fields = tuple(
        option if given is not None else field
        for given, field, option in zip((start, goal), QUERY_FIELDS, _OPTIONS, strict=True)
    )
    radius = world.disc_radius(robot or RobotParams.default())
    problems += query_problems(world, source, radius=radius, fields=fields)
    if via:
        points = {f"--via {x:g},{y:g}": (x, y) for x, y, _ in via}
        problems += point_problems(
            points, world.bounds, world.field, world.moving_obstacles, source, radius=radius
        )
    if problems:
        raise InputError(problems)
    return world


def _read(
    path: str | os.PathLike[str], role: str, build: Callable[[Any, str], Any], problems: list
) -> tuple[Any, Any]:
    """The parsed document of ``path`` (None if unreadable) and what ``build`` makes of it
    (None if it is refused), their problems added to ``problems``."""
    try:
        document = load_yaml(path, role)
    except InputError as exc:
        problems.extend(exc.problems)
        return None, None
    try:
        return document, build(document, os.fspath(path))
    except InputError as exc:
        problems.extend(exc.problems)
        return document, None


def _swapped(map_doc: Any, policies_doc: Any) -> bool:
    """Whether the map argument holds a policy file and the policies argument a map."""
    return (
        map_doc is not None
        and policies_doc is not None
        and not validate(map_doc, "policies", "")
        and not validate(policies_doc, "map", "")
    )


def _load(
    map_path: str | os.PathLike[str],
    policies_path: str | os.PathLike[str] | None,
    robot_path: str | os.PathLike[str] | None,
    query: dict[str, Any],
    roles: tuple[str, str, str],
) -> tuple[Map, Disturbances, PolicyDocument | None, RobotParams]:
    """The map, the policy file (None without a path), the robot and the start and goal, every
    problem of every file reported together, in the order of the arguments; one problem only
    when the map and the policy file were given the wrong way round."""
    map_problems: list[Problem] = []
    policy_problems: list[Problem] = []
    build = functools.partial(read_map_document, unknown=query["unknown"])
    map_doc, read_map = _read(map_path, roles[0], build, map_problems)
    read_policies = None
    if policies_path is not None:
        policies_doc, read_policies = _read(
            policies_path, roles[1], read_policies_document, policy_problems
        )
        if map_problems and policy_problems and _swapped(map_doc, policies_doc):
            raise InputError.single(
                os.fspath(map_path),
                "",
                f"this is a policy file, and {roles[1]} ({os.fspath(policies_path)}) a map: "
                f"were {roles[0]} and {roles[1]} swapped? ({roles[0]} comes first)",
            )
    problems = map_problems + policy_problems
    if read_map is not None and read_policies is not None:
        world, placed_for = read_map[0], read_policies.map
        if placed_for is not None and placed_for != world.name:
            problems.append(
                Problem(
                    os.fspath(policies_path),
                    "map",
                    f"placed for map {quote(placed_for)}, not {quote(world.name)} (the name of "
                    f"{os.fspath(map_path)}): place policies for it with 'ballbotnav place "
                    f"{os.fspath(map_path)}'",
                )
            )
    robot = None
    try:
        robot = load_robot(robot_path, roles[2])
    except InputError as exc:
        problems.extend(exc.problems)
    world = None
    if read_map is not None:
        try:
            world = with_query(
                read_map[0],
                os.fspath(map_path),
                start=query["start"],
                goal=query["goal"],
                robot=robot,
                required=query["required"],
                via=query.get("via", ()),
            )
        except InputError as exc:
            problems.extend(exc.problems)
    if problems:
        raise InputError(problems)
    return world, read_map[1], read_policies, robot


def load_world(
    map_path: str | os.PathLike[str],
    robot_path: str | os.PathLike[str] | None = None,
    *,
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    unknown: str | None = None,
    required: bool = True,
    roles: tuple[str, str] = ("MAP", "--robot"),
) -> tuple[Map, Disturbances, RobotParams]:
    """Load a map (with its scenario section's disturbances) and an optional robot file, and
    set the start and goal (:func:`with_query`; ``required``: both must be there); ``unknown``
    (``obstacle`` or ``free``) says what an occupancy grid's unknown cells are, ``roles`` name
    the arguments in the message about an empty path.

    Raises
    ------
    InputError
        Every problem in both files and in the start and goal.
    """
    query = {"start": start, "goal": goal, "unknown": unknown, "required": required}
    world, disturbances, _, robot = _load(
        map_path, None, robot_path, query, (roles[0], "", roles[1])
    )
    return world, disturbances, robot


def load_scenario(
    map_path: str | os.PathLike[str],
    policies_path: str | os.PathLike[str],
    robot_path: str | os.PathLike[str] | None = None,
    *,
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    unknown: str | None = None,
    roles: tuple[str, str, str] = ("MAP", "POLICIES", "--robot"),
    via: Sequence[tuple[float, float, bool]] = (),
) -> Scenario:
    """Load a map, a policy-placement file and an optional robot file, the start and goal
    given or replaced as :func:`load_world` does (both required).

    ``roles`` name the three arguments in the messages about an empty path and swapped
    arguments (by default the command line's: ``MAP``, ``POLICIES`` and ``--robot``);
    ``via``, waypoints ``(x, y, stop)``, replace the map's (checked as the start is).

    A policy file that names the map it was placed for (``map``, as ``ballbotnav place``
    writes it) is refused with a map of another name; one that names none is taken as it is.

    Raises
    ------
    InputError
        Every problem in every file (all files are read even when one is bad); one problem
        only when the map and the policy file were given the wrong way round.
    """
    query = {"start": start, "goal": goal, "unknown": unknown, "required": True, "via": via}
    world, disturbances, document, robot = _load(map_path, policies_path, robot_path, query, roles)
    return Scenario(
        map=world,
        policies=document.policies,
        library=document.library,
        robot=robot,
        disturbances=disturbances,
        map_path=os.fspath(map_path),
        policies_path=os.fspath(policies_path),
    )
