"""Loading a navigation problem's inputs together: map, policies, robot (every problem in every
file reported at once)."""

from __future__ import annotations

import os
from typing import Any

from ballbotnav.errors import InputError, Problem
from ballbotnav.execution.scenario import Scenario
from ballbotnav.io.maps import load_map_scenario
from ballbotnav.io.policies import load_policies
from ballbotnav.io.robot import load_robot

__all__ = ["load_scenario"]


def load_scenario(
    map_path: str | os.PathLike[str],
    policies_path: str | os.PathLike[str],
    robot_path: str | os.PathLike[str] | None = None,
    *,
    roles: tuple[str, str, str] = ("MAP", "POLICIES", "--robot"),
) -> Scenario:
    """Load a map, a policy-placement file and an optional robot file.

    ``roles`` name the three arguments in the message about an empty path (by default the
    command line's: ``MAP``, ``POLICIES`` and ``--robot``).

    Raises
    ------
    InputError
        Every problem in every file (all files are read even when one is bad).
    """
    problems: list[Problem] = []
    loaded: list[Any] = []
    for loader, path, role in zip(
        (load_map_scenario, load_policies, load_robot),
        (map_path, policies_path, robot_path),
        roles,
        strict=True,
    ):
        try:
            loaded.append(loader(path, role))
        except InputError as exc:
            problems.extend(exc.problems)
    if problems:
        raise InputError(problems)
    (world, disturbances), policies, robot = loaded
    return Scenario(map=world, policies=policies, robot=robot, disturbances=disturbances)
