"""Loading a navigation problem's inputs together: map, policies, robot (every problem in every
file reported at once), and whether the policies were placed for this map."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from ballbotnav.errors import InputError, Problem
from ballbotnav.execution.scenario import Scenario
from ballbotnav.io.files import load_yaml, quote, validate
from ballbotnav.io.maps import read_map_document
from ballbotnav.io.policies import read_policies_document
from ballbotnav.io.robot import load_robot

__all__ = ["load_scenario"]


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


def load_scenario(
    map_path: str | os.PathLike[str],
    policies_path: str | os.PathLike[str],
    robot_path: str | os.PathLike[str] | None = None,
    *,
    roles: tuple[str, str, str] = ("MAP", "POLICIES", "--robot"),
) -> Scenario:
    """Load a map, a policy-placement file and an optional robot file.

    ``roles`` name the three arguments in the messages about an empty path and swapped
    arguments (by default the command line's: ``MAP``, ``POLICIES`` and ``--robot``).

    A policy file that names the map it was placed for (``map``, as ``ballbotnav place``
    writes it) is refused with a map of another name; one that names none is taken as it is.

    Raises
    ------
    InputError
        Every problem in every file (all files are read even when one is bad); one problem
        only when the map and the policy file were given the wrong way round.
    """
    map_problems: list[Problem] = []
    policy_problems: list[Problem] = []
    map_doc, read_map = _read(map_path, roles[0], read_map_document, map_problems)
    policies_doc, read_policies = _read(
        policies_path, roles[1], read_policies_document, policy_problems
    )
    if map_problems and policy_problems and _swapped(map_doc, policies_doc):
        raise InputError.single(
            os.fspath(map_path),
            "",
            f"this is a policy file, and {roles[1]} ({os.fspath(policies_path)}) a map: were "
            f"{roles[0]} and {roles[1]} swapped? ({roles[0]} comes first)",
        )
    problems = map_problems + policy_problems
    if read_map is not None and read_policies is not None:
        world, placed_for = read_map[0], read_policies[1]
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
    try:
        robot = load_robot(robot_path, roles[2])
    except InputError as exc:
        problems.extend(exc.problems)
    if problems:
        raise InputError(problems)
    (world, disturbances), (policies, _) = read_map, read_policies
    return Scenario(
        map=world,
        policies=policies,
        robot=robot,
        disturbances=disturbances,
        map_path=os.fspath(map_path),
        policies_path=os.fspath(policies_path),
    )
