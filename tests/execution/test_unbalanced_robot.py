"""The robot-file check that the controller balances the robot (an unstable pole of the
linearized closed loop) agrees with the nonlinear 3D model under the compiled executor."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ballbotnav.dynamics.model import Ballbot, upright_states
from ballbotnav.dynamics.params import RobotParams
from ballbotnav.execution.executor import ExecutionOptions, execute
from ballbotnav.execution.modes import Outcome
from ballbotnav.geometry.domains import Domain
from ballbotnav.io.robot import closed_loop_poles

STOP = Domain(
    id="S",
    kind="stop",
    goal_position=np.array([1.0, 0.0]),
    heading=0.0,
    speed=0.0,
    semi_axes=np.array([0.6, 0.4, 0.6, 0.45]),
    cone_length=1.0,
    outer_scale=2.0,
    goal_set=(0.08, 0.08),
)


@pytest.mark.parametrize(
    "change",
    [
        {},
        {"gains": {"balance_p": 5.0}},
        {"gains": {"track_p": -1.0}},
        {"body_mass": 5.0, "com_height": 3.0},
    ],
    ids=["default", "weak-balance", "tracking-wrong-way", "tall-light-body"],
)
def test_an_unstable_closed_loop_pole_means_the_robot_cannot_hold_itself_up(
    params: RobotParams, change
):
    gains = replace(params.gains, **change.get("gains", {}))
    robot = replace(params, gains=gains, **{k: v for k, v in change.items() if k != "gains"})
    unstable = closed_loop_poles(robot).real.max() > 0.0
    # At rest 0.3 m behind the tip, leaning 0.5 deg: a balanced robot stops at the tip.
    start = upright_states([0.7, 0.05, 0.0, 0.0], robot.ball_radius)
    start[0, 2] = math.radians(0.5)
    start[0, 0] -= start[0, 2]
    run = execute(Ballbot(robot), [STOP], start, options=ExecutionOptions(duration=20.0))
    assert (run.outcome[0] == Outcome.REACHED) == (not unstable), run.outcome[0]
    assert unstable == bool(change)
