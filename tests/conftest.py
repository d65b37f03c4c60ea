"""Fixtures shared by the whole suite: the default robot, its model and its planners.

All are session-scoped (built once; frozen or stateless, so sharing them is safe), which
also lets hypothesis tests use them."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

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


_PROBE = """
import atexit, sys
atexit.register(lambda: print("numba" in sys.modules, file=sys.stderr))
from ballbotnav.cli import main
sys.argv[0] = "ballbotnav"
main()
"""
"""Runs the command line in a fresh interpreter; its stderr's last word says whether numba
was loaded."""


@pytest.fixture(scope="session")
def cli_probe() -> Callable[..., tuple[subprocess.CompletedProcess[str], bool]]:
    """``cli_probe(*args)``: the command line run in a fresh interpreter (as a user runs it)
    and whether it loaded numba (whether it ran compiled code, or only read results)."""

    def run(*args: object) -> tuple[subprocess.CompletedProcess[str], bool]:
        done = subprocess.run(
            [sys.executable, "-c", _PROBE, *(str(a) for a in args)],
            cwd=Path(__file__).parents[1],
            capture_output=True,
            text=True,
            check=False,
        )
        words = done.stderr.split()
        return done, bool(words) and words[-1] == "True"

    return run
