"""A 12 x 8 m room for the figure tests: a thin wall, a small post, an upright wall and a
block, and ids that matplotlib would parse as mathtext."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from ballbotnav.execution.scenario import Scenario
from ballbotnav.io.scenario import load_scenario

ROOM = """\
name: room $12 \\times 8$
bounds: [0, 0, 12, 8]
start: {position: [3, 4]}
goal: {position: [8.2, 4]}
obstacles:
  - {id: "$W_1$", polygon: [[3, 6], [9, 6], [9, 6.1], [3, 6.1]]}
  - {id: post, circle: {center: [9.5, 2], radius: 0.1}}
  - {id: "$\\\\frac$", polygon: [[11, 1], [11.1, 1], [11.1, 7], [11, 7]]}
  - {id: block, polygon: [[1, 0.5], [2.5, 0.5], [2.5, 1.5], [1, 1.5]]}
"""
POLICIES = """\
defaults: {ellipsoid: [0.6, 0.5, 0.6, 0.45], cone_length: 1.0, speed: 0.3,
           goal_set: [0.05, 0.05]}
policies:
  - {id: "$F_1$", type: flow, goal: [4.2, 4], heading: 0}
  - {id: F2, type: flow, goal: [5.7, 4], heading: 0}
  - {id: "$\\\\frac", type: flow, goal: [7.2, 4], heading: 0}
  - {id: S, type: stop, goal: [8.2, 4], heading: 0, cone_length: 0.5,
     ellipsoid: [0.8, 0.5, 1.5, 1.0]}
"""


def _room(folder: Path, extra_policy: str = "") -> Scenario:
    world, policies = folder / "room.yaml", folder / "room-policies.yaml"
    world.write_text(ROOM)
    policies.write_text(POLICIES + extra_policy)
    return load_scenario(world, policies)


@pytest.fixture(scope="session")
def make_room() -> Callable[..., Scenario]:
    """``make_room(folder, extra_policy="")``: writes room.yaml and room-policies.yaml
    into ``folder`` (with one more policy line if given) and loads them."""
    return _room
