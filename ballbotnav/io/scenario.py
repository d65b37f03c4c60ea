"""Loading a navigation problem's inputs together: map, policies, robot, and the start and goal
the command line may give (every problem in every file reported at once).

A map file may leave out its start and goal (a bare occupancy grid has neither); the command
line's ``--start X,Y[,VX,VY]`` and ``--goal X,Y`` give or replace them. Either way they are
checked as file fields are, once the robot is known: inside the bounds, and the robot's disc
there clear of every wall, obstacle and blocked grid cell.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import InputError, Problem
from ballbotnav.execution.disturbances import Disturbances
from ballbotnav.execution.scenario import Scenario
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map
from ballbotnav.io.maps import QUERY_FIELDS, load_map_scenario, query_problems
from ballbotnav.io.policies import load_policies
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
    if problems:
        raise InputError(problems)
    return world


def _load(
    map_path: str | os.PathLike[str],
    policies_path: str | os.PathLike[str] | None,
    robot_path: str | os.PathLike[str] | None,
    query: dict[str, Any],
    roles: tuple[str, str, str],
) -> tuple[Map, Disturbances, tuple[PolicySpec, ...] | None, RobotParams]:
    """The map, the policies (None without a path), the robot and the start and goal, every
    problem of every file reported together, in the order of the arguments."""
    problems: list[Problem] = []
    world = disturbances = policies = robot = None
    try:
        world, disturbances = load_map_scenario(map_path, roles[0], unknown=query["unknown"])
    except InputError as exc:
        problems.extend(exc.problems)
    if policies_path is not None:
        try:
            policies = load_policies(policies_path, roles[1])
        except InputError as exc:
            problems.extend(exc.problems)
    try:
        robot = load_robot(robot_path, roles[2])
    except InputError as exc:
        problems.extend(exc.problems)
    if world is not None:
        try:
            world = with_query(
                world,
                str(map_path),
                start=query["start"],
                goal=query["goal"],
                robot=robot,
                required=query["required"],
            )
        except InputError as exc:
            problems.extend(exc.problems)
    if problems:
        raise InputError(problems)
    return world, disturbances, policies, robot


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
) -> Scenario:
    """Load a map, a policy-placement file and an optional robot file, the start and goal
    given or replaced as :func:`load_world` does (both required).

    ``roles`` name the three arguments in the message about an empty path (by default the
    command line's: ``MAP``, ``POLICIES`` and ``--robot``).

    Raises
    ------
    InputError
        Every problem in every file (all files are read even when one is bad).
    """
    query = {"start": start, "goal": goal, "unknown": unknown, "required": True}
    world, disturbances, policies, robot = _load(map_path, policies_path, robot_path, query, roles)
    return Scenario(map=world, policies=policies, robot=robot, disturbances=disturbances)
