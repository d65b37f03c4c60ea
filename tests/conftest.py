"""Fixtures shared by the whole suite: the default robot, its model and its planners.

All are session-scoped (built once; frozen or stateless, so sharing them is safe), which
also lets hypothesis tests use them."""

from __future__ import annotations

import pytest

from ballbotnav.control.policy import PolicyPlanner
from ballbotnav.control.shape_planner import ShapePlanner
from ballbotnav.dynamics.model import Ballbot, RobotParams


@pytest.fixture(scope="session")
def params() -> RobotParams:
    """The default robot parameters (the paper's ballbot, ``RobotParams.default()``)."""
    return RobotParams.default()


@pytest.fixture(scope="session")
def bot(params: RobotParams) -> Ballbot:
    """The 3D ballbot model of the default robot."""
    return Ballbot(params)


@pytest.fixture(scope="session")
def shape_planner(bot: Ballbot) -> ShapePlanner:
    """The optimal shape trajectory planner (Eq. 9-13) of the default robot."""
    return ShapePlanner(bot)


@pytest.fixture(scope="session")
def policy_planner(bot: Ballbot) -> PolicyPlanner:
    """The per-policy reference planner of the default robot (its ``k_hat`` is computed
    once, here)."""
    return PolicyPlanner(bot)
