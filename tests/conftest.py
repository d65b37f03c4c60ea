"""Fixtures shared by the whole suite: the default robot and its model."""

from __future__ import annotations

import pytest

from ballbotnav.dynamics.model import Ballbot, RobotParams


@pytest.fixture(scope="session")
def params() -> RobotParams:
    """The default robot parameters (the paper's ballbot, ``RobotParams.default()``); frozen,
    so one instance serves every test (session-scoped, hence usable in hypothesis tests)."""
    return RobotParams.default()


@pytest.fixture(scope="session")
def bot(params: RobotParams) -> Ballbot:
    """The 3D ballbot model of the default robot (a frozen dataclass, shared by all tests)."""
    return Ballbot(params)
