"""The per-policy control stack on the 3D model: planners plus PD tracking and PID balancing."""

from __future__ import annotations

import math

import numpy as np

from ballbotnav.control.controllers import ClosedLoopState, run_closed_loop
from ballbotnav.control.policy import PolicyPlanner, goal_boundary
from ballbotnav.dynamics.model import Ballbot, RobotParams, ball_position


def _run(planner: PolicyPlanner, q0: np.ndarray, goal_xy: np.ndarray, extra: float) -> tuple:
    state = ClosedLoopState.at_rest(q0)
    ref, ok = planner.plan(state.y, goal_boundary(goal_xy, [0.0, 0.0]), 0.0)
    assert ok.all()
    steps = round((ref.duration.max() + extra) / planner.bot.params.control_dt)
    log = run_closed_loop(planner.bot, state, ref, steps, record=True)
    return state, log, ref


def test_diagonal_rest_to_rest_bezier_is_tracked(
    params: RobotParams, policy_planner: PolicyPlanner
) -> None:
    goal = np.array([[5 / math.sqrt(2), 5 / math.sqrt(2)]])
    state, log, _ = _run(policy_planner, np.zeros((1, 4)), goal, extra=4.0)
    pos = ball_position(log.y[0, :, :4], params.ball_radius)
    err = np.linalg.norm(pos - log.x_des[0], axis=1)
    assert err.max() <= 0.05
    final = ball_position(state.y[0, :4], params.ball_radius)
    assert np.linalg.norm(final - goal[0]) <= 0.01
    assert np.degrees(np.abs(log.y[0, :, 2:4]).max()) <= 10.0
    # It really moved the whole way, monotonically along the diagonal.
    along = pos @ np.array([1, 1]) / math.sqrt(2)
    assert along[-1] > 4.95 and np.diff(along).min() > -2e-3


def test_recovers_upright_from_an_initial_lean(
    bot: Ballbot, params: RobotParams, policy_planner: PolicyPlanner
) -> None:
    lean = math.radians(3.0)
    q0 = np.array([[-lean, -lean, lean, lean]])  # ball at the origin, body leaning 3 deg in x and y
    state = ClosedLoopState.at_rest(q0)
    ref, _ = policy_planner.plan(state.y, goal_boundary(np.zeros((1, 2)), [0.0, 0.0]), 0.0)
    log = run_closed_loop(bot, state, ref, round(15.0 / params.control_dt), record=True)
    drift = np.linalg.norm(ball_position(log.y[0, :, :4], params.ball_radius), axis=1)
    assert drift.max() < 0.5
    assert np.abs(state.y[0, 2:4]).max() < math.radians(0.1)
    assert np.abs(state.y[0, 6:8]).max() < 1e-3


def test_batch_runs_equal_single_runs(bot: Ballbot, policy_planner: PolicyPlanner) -> None:
    q0 = np.zeros((3, 4))
    goals = np.array([[1.0, 0.0], [0.0, -2.0], [0.5, 0.5]])
    state = ClosedLoopState.at_rest(q0)
    ref, _ = policy_planner.plan(state.y, goal_boundary(goals, [0.0, 0.0]), 0.0)
    run_closed_loop(bot, state, ref, 500)
    for i in range(3):
        single = ClosedLoopState.at_rest(q0[i : i + 1])
        ref_i, _ = policy_planner.plan(single.y, goal_boundary(goals[i : i + 1], [0.0, 0.0]), 0.0)
        run_closed_loop(bot, single, ref_i, 500)
        np.testing.assert_allclose(single.y[0], state.y[i], rtol=1e-6, atol=1e-9)


def test_flow_through_reaches_the_exit_velocity(
    bot: Ballbot, params: RobotParams, policy_planner: PolicyPlanner
) -> None:
    state = ClosedLoopState.at_rest(np.zeros((1, 4)))
    ref, ok = policy_planner.plan(state.y, goal_boundary([[2.0, 1.0]], [0.3, 0.0]), 0.0)
    assert ok.all()
    run_closed_loop(bot, state, ref, round((ref.duration[0] + 2.0) / params.control_dt))
    vel = params.ball_radius * (state.y[0, 4:6] + state.y[0, 6:8])
    np.testing.assert_allclose(vel, [0.3, 0.0], atol=0.01)


def test_torque_limit_is_respected(params: RobotParams) -> None:
    from dataclasses import replace

    limited = Ballbot(replace(params, torque_limit=0.5))
    state = ClosedLoopState.at_rest(np.zeros((1, 4)))
    ref, _ = PolicyPlanner(limited).plan(state.y, goal_boundary([[1.0, 1.0]], [0.0, 0.0]), 0.0)
    log = run_closed_loop(limited, state, ref, 300, record=True)
    assert np.abs(log.tau).max() <= 0.5 + 1e-12
    assert np.abs(log.tau).max() == 0.5
