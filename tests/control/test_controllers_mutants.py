"""The closed loop's interface where mutation testing found it unchecked: the control laws as
recorded (Eqs. 14-15 recomputed from the logged state), extra forces, sensor noise and masks,
the references (hold, take, replace_rows, positions against the Bezier curve), and the initial
state's rates, dtypes and shapes.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ballbotnav.control.bezier import BezierTrajectory, control_points
from ballbotnav.control.controllers import ClosedLoopState, Reference, run_closed_loop
from ballbotnav.control.policy import PolicyPlanner
from ballbotnav.dynamics.model import Ballbot, RobotParams, ball_position, ball_velocity


@pytest.fixture(scope="module")
def k(policy_planner: PolicyPlanner) -> np.ndarray:
    """The default robot's gain ``K_hat_qx`` (2, 2) of Eq. 13, that of every reference here."""
    return policy_planner.k_hat


def _leaning(n: int = 2) -> ClosedLoopState:
    """Robots at rest at different places, leaning differently (so every signal moves)."""
    q = np.array([[0.1, -0.2, 0.03, -0.02], [-0.3, 0.4, -0.01, 0.04]])[:n]
    return ClosedLoopState.at_rest(q, qd=np.array([[0.2, -0.1, 0.05, 0.0]]))


def test_recorded_signals_obey_the_control_laws(
    bot: Ballbot, params: RobotParams, k: np.ndarray
) -> None:
    """Eq. 15 (tracking PD, a held reference: no planned lean) and Eq. 14 (balancing PID, the
    integral being the running sum of lean errors) hold for every recorded step and plane."""
    r, dt, g = params.ball_radius, params.control_dt, params.gains
    state = _leaning()
    where = np.array([[0.5, -0.5], [1.0, 2.0]])
    log = run_closed_loop(bot, state, Reference.hold(where, k), 300, record=True)
    assert log.y.shape == (2, 300, 8)
    for name in ("tau", "phi_des", "x_des", "v_des"):
        assert getattr(log, name).shape == (2, 300, 2), name
    x, v = ball_position(log.y[..., :4], r), ball_velocity(log.y[..., 4:], r)
    np.testing.assert_array_equal(log.x_des, np.broadcast_to(where[:, None], x.shape))
    np.testing.assert_array_equal(log.v_des, 0.0)
    np.testing.assert_allclose(
        log.phi_des, g.track_p * (x - log.x_des) + g.track_d * v, rtol=1e-12, atol=1e-15
    )
    error = log.y[..., 2:4] - log.phi_des
    integral = np.cumsum(error, axis=1) * dt
    tau = g.balance_p * error + g.balance_i * integral + g.balance_d * log.y[..., 6:8]
    np.testing.assert_allclose(log.tau, tau, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(state.integral, integral[:, -1], rtol=1e-12)
    np.testing.assert_allclose(state.t, 300 * dt)


def test_without_record_nothing_is_returned_and_the_run_is_the_same(
    bot: Ballbot, k: np.ndarray
) -> None:
    a, b = _leaning(), _leaning()
    reference = Reference.hold(np.zeros((2, 2)), k)
    assert run_closed_loop(bot, a, reference, 50) is None
    run_closed_loop(bot, b, reference, 50, record=True)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.integral, b.integral)


def test_an_extra_force_is_applied_and_broadcast_to_the_batch(
    bot: Ballbot, params: RobotParams, k: np.ndarray
) -> None:
    """A generalized force on the ball's roll accelerates it as the model says."""
    reference = Reference.hold(np.zeros((2, 2)), k)
    force = np.array([0.0, 0.0, 0.0, 0.0])
    calm, pushed = (
        ClosedLoopState.at_rest(np.zeros((2, 4))),
        ClosedLoopState.at_rest(np.zeros((2, 4))),
    )
    run_closed_loop(bot, calm, reference, 1, force=force)
    force[0] = 2.0
    run_closed_loop(bot, pushed, reference, 1, force=force)
    np.testing.assert_array_equal(calm.y, 0.0)  # upright at its reference: nothing moves
    expected = bot.accelerations(np.zeros(4), np.zeros(4), np.zeros(2), force)
    # Over one step from rest, the rates grow by about the acceleration times the step.
    np.testing.assert_allclose(
        pushed.y[:, 4:], np.tile(expected * params.control_dt, (2, 1)), rtol=1e-3
    )


def test_sensor_noise_is_what_the_controller_sees(
    bot: Ballbot, params: RobotParams, k: np.ndarray
) -> None:
    """A constant bias on the measured ball angle makes the robot settle where it *believes*
    it is at its reference: the true ball position ends offset by minus the bias."""
    r = params.ball_radius
    bias = np.zeros((1, 8))
    bias[0, 0] = 0.5  # rad of ball roll in x
    state = ClosedLoopState.at_rest(np.zeros((1, 4)))
    run_closed_loop(bot, state, Reference.hold(np.zeros((1, 2)), k), 5000, noise=bias)
    x = ball_position(state.y[0, :4], r)
    np.testing.assert_allclose(x, [-0.5 * r, 0.0], atol=2e-3)


@pytest.mark.parametrize("frozen", [0, 1])
def test_masked_robots_are_left_as_they_are(frozen: int, bot: Ballbot, k: np.ndarray) -> None:
    state = _leaning()
    before = state.y.copy()
    mask = np.ones(2, dtype=bool)
    mask[frozen] = False
    log = run_closed_loop(
        bot, state, Reference.hold(np.zeros((2, 2)), k), 20, mask=mask, record=True
    )
    moving = 1 - frozen
    np.testing.assert_array_equal(state.y[frozen], before[frozen])
    assert state.t[frozen] == 0.0 and np.all(state.integral[frozen] == 0.0)
    assert np.isnan(log.y[frozen]).all() and not np.isnan(log.y[moving]).any()
    assert not np.array_equal(state.y[moving], before[moving])


def test_at_rest_keeps_the_given_rates_as_floats_with_a_two_plane_integrator(
    bot: Ballbot, k: np.ndarray
) -> None:
    state = ClosedLoopState.at_rest([[1, 2, 0, 0]], qd=[[1, 0, 0, 1]], t=3)
    assert state.y.dtype == np.float64 and state.y.shape == (1, 8)
    np.testing.assert_array_equal(state.y, [[1, 2, 0, 0, 1, 0, 0, 1]])
    assert state.integral.shape == (1, 2) and state.t.tolist() == [3.0]
    assert ClosedLoopState.at_rest([[1, 2, 0, 0]]).y.dtype == np.float64
    # A float state integrates: an integer one would truncate the first step to nothing.
    run_closed_loop(bot, state, Reference.hold(np.zeros((1, 2)), k), 1)
    assert state.y[0, 0] != 1.0


def test_hold_positions_take_and_replace_rows(k: np.ndarray) -> None:
    where = np.array([[0.0, 1.0], [2.0, -3.0], [4.0, 5.0]])
    held = Reference.hold(where, k)
    assert held.coefficients.shape == (3, 8, 2) and held.gain.shape == (3, 2, 2)
    s = np.linspace(0.0, 1.0, 5)
    np.testing.assert_array_equal(held.positions(s), np.broadcast_to(where[:, None], (3, 5, 2)))
    np.testing.assert_array_equal(held.duration, 1.0)
    np.testing.assert_array_equal(held.start, 0.0)
    taken = held.take(np.array([2, 0]))
    np.testing.assert_array_equal(taken.positions(s)[:, 0], where[[2, 0]])
    for name in ("coefficients", "duration", "start", "gain"):
        np.testing.assert_array_equal(getattr(taken, name), getattr(held, name)[[2, 0]])
    moved = Reference.hold(np.array([[9.0, 9.0], [8.0, 8.0]]), 2 * k)
    moved = replace(moved, duration=np.array([2.0, 3.0]), start=np.array([4.0, 5.0]))
    mixed = held.replace_rows(np.array([0, 2]), moved)
    np.testing.assert_array_equal(mixed.positions([0.0])[:, 0], [[9, 9], [2, -3], [8, 8]])
    np.testing.assert_array_equal(mixed.duration, [2.0, 1.0, 3.0])
    np.testing.assert_array_equal(mixed.start, [4.0, 0.0, 5.0])
    np.testing.assert_array_equal(mixed.gain, [2 * k, k, 2 * k])
    # The original is not changed.
    np.testing.assert_array_equal(held.positions([0.0])[:, 0], where)


@pytest.mark.parametrize("start", [0.0, 2.5])
def test_positions_follow_the_bezier_curve(start: float, k: np.ndarray) -> None:
    begin = np.zeros((2, 4, 2))
    goal = np.zeros((2, 4, 2))
    goal[:, 0] = [[1.0, 2.0], [-1.0, 0.5]]
    T = np.array([2.0, 4.0])
    trajectory = BezierTrajectory(control_points(begin, goal, T), T)
    reference = Reference.from_trajectory(trajectory, start, k)
    np.testing.assert_array_equal(reference.start, start)
    np.testing.assert_array_equal(reference.gain, [k, k])
    s = np.linspace(0.0, 1.0, 7)
    # order=1: evaluate(order=0) raises IndexError (bezier.py, reported).
    expected = trajectory.evaluate(s[None, :] * T[:, None], order=1)[..., 0, :]
    np.testing.assert_allclose(reference.positions(s), expected, atol=1e-12)


def test_the_torque_limit_holds_in_both_directions(params: RobotParams, k: np.ndarray) -> None:
    limited = Ballbot(replace(params, torque_limit=0.5))
    state = ClosedLoopState.at_rest(np.zeros((2, 4)))
    goal = np.zeros((2, 4, 2))
    goal[:, 0] = [[1.0, 1.0], [-1.0, -1.0]]
    T = np.array([1.5, 1.5])
    reference = Reference.from_trajectory(
        BezierTrajectory(control_points(np.zeros((2, 4, 2)), goal, T), T), 0.0, k
    )
    log = run_closed_loop(limited, state, reference, 300, record=True)
    assert log.tau.max() == 0.5 and log.tau.min() == -0.5


def test_before_its_start_a_reference_holds_its_first_point(bot: Ballbot, k: np.ndarray) -> None:
    """A reference that starts later holds its initial position at rest until then (the
    curve's parameter is clamped to [0, 1]; only past the end does it extrapolate)."""
    goal = np.zeros((1, 4, 2))
    goal[0, 0] = [1.0, -1.0]
    T = np.array([2.0])
    trajectory = BezierTrajectory(control_points(np.zeros((1, 4, 2)), goal, T), T)
    reference = Reference.from_trajectory(trajectory, 1.0, k)
    log = run_closed_loop(
        bot, ClosedLoopState.at_rest(np.zeros((1, 4))), reference, 400, record=True
    )
    np.testing.assert_array_equal(log.x_des[0, :500], 0.0)
    np.testing.assert_array_equal(log.v_des[0, :500], 0.0)
    np.testing.assert_array_equal(log.tau[0], 0.0)  # upright at rest at its reference


def test_the_control_laws_act_on_the_measured_state(
    bot: Ballbot, params: RobotParams, k: np.ndarray
) -> None:
    """With sensor noise (a constant bias on every measured coordinate), Eqs. 14-15 hold for
    the measured state y + noise, not the true one."""
    r, dt, g = params.ball_radius, params.control_dt, params.gains
    state = _leaning()
    noise = np.array([[0.01, -0.02, 0.003, -0.004, 0.05, -0.06, 0.007, -0.008]] * 2)
    log = run_closed_loop(
        bot, state, Reference.hold(np.zeros((2, 2)), k), 200, noise=noise, record=True
    )
    seen = log.y + noise[:, None, :]
    x, v = ball_position(seen[..., :4], r), ball_velocity(seen[..., 4:], r)
    np.testing.assert_allclose(log.phi_des, g.track_p * x + g.track_d * v, rtol=1e-12, atol=1e-15)
    error = seen[..., 2:4] - log.phi_des
    tau = g.balance_p * error + g.balance_i * np.cumsum(error, axis=1) * dt
    tau += g.balance_d * seen[..., 6:8]
    np.testing.assert_allclose(log.tau, tau, rtol=1e-9, atol=1e-12)
