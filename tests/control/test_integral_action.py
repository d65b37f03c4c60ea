"""The balancing PID's integral term (Eq. 14) against a constant disturbance, checked against
the statics of the model.

A constant horizontal force F on the body's centre of mass at the upright pose, held as the
generalized force ``Q = J^T F = [r F, (r + l) F]`` in one plane (the centre of mass moves by
``r dtheta + (r + l) dphi``), with the robot held at a fixed reference, has one equilibrium: at
rest the equations of motion reduce to the balance of generalized forces. Gravity does not
depend on the ball's roll angle theta, so the drive must supply ``tau = -r F`` whatever the
controller. In the lean's row, gravity ``-m_b g l sin(phi)`` (potential ``m_b g l cos(phi)``)
balances ``(r + l) F``: ``phi = -asin((r + l) F / (m_b g l))``.

A PD balancing loop can only produce that torque from a lean error: at rest
``tau = beta_p (phi - phi_des)``, a steady error of ``-r F / beta_p``. The integral term of
Eq. 14 supplies the torque instead (``beta_i * integral = tau``) and drives the error to zero.
The slowest closed-loop pole with the default gains is near -0.04 rad/s, so the run lasts
150 s (six time constants; a fraction of a second of compiled simulation).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ballbotnav.control.controllers import ClosedLoopState, Reference, run_closed_loop
from ballbotnav.control.policy import PolicyPlanner
from ballbotnav.dynamics.model import Ballbot, RobotParams

PARAMS = RobotParams.default()
R, L = PARAMS.ball_radius, PARAMS.com_height
WEIGHT = PARAMS.body_mass * PARAMS.gravity
FORCE = 10.0  # [N]
SETTLE = 150.0  # [s]
# Robot 0 is pushed toward +x, robot 1 toward -y: both planes of the controller at once.
# Generalized forces [theta_x, theta_y, phi_x, phi_y] of those pushes at the upright pose.
PUSHES = np.array(
    [[R * FORCE, 0.0, (R + L) * FORCE, 0.0], [0.0, -R * FORCE, 0.0, -(R + L) * FORCE]]
)
PLANE = (0, 1)  # the plane each robot is pushed in
SIGN = np.array([1.0, -1.0])  # the push's sign in that plane


def _equilibrium_lean(force: float) -> float:
    """The lean phi at rest under the generalized force of a push ``force`` at the upright
    pose: ``-m_b g l sin(phi) = (r + l) force`` (the lean's row of the statics)."""
    return -math.asin((R + L) * force / (WEIGHT * L))


def _settle(balance_i: float) -> tuple[ClosedLoopState, np.ndarray, np.ndarray, Ballbot]:
    """Hold both robots at the origin under their pushes for ``SETTLE`` seconds; returns the
    final state, the last step's lean error and torque in each robot's pushed plane."""
    bot = Ballbot(replace(PARAMS, gains=replace(PARAMS.gains, balance_i=balance_i)))
    state = ClosedLoopState.at_rest(np.zeros((2, 4)))
    reference = Reference.hold(np.zeros((2, 2)), PolicyPlanner(bot).k_hat)
    force = PUSHES
    steps = round(SETTLE / PARAMS.control_dt)
    run_closed_loop(bot, state, reference, steps - 1, force=force)
    log = run_closed_loop(bot, state, reference, 1, force=force, record=True)
    rows = np.arange(2)
    lean = log.y[rows, -1, 2 + np.array(PLANE)]
    error = lean - log.phi_des[rows, -1, PLANE]
    tau = log.tau[rows, -1, PLANE]
    return state, error, tau, bot


def test_the_statics_hold_at_the_settled_state() -> None:
    """Whatever the controller, the robot settles where the statics say: at rest, the drive
    torque ``-r F`` and the lean of the gravity-push balance."""
    state, _, tau, _ = _settle(PARAMS.gains.balance_i)
    assert np.abs(state.y[:, 4:]).max() < 1e-4  # at rest (ball creeping < 0.02 mm/s)
    np.testing.assert_allclose(tau, -R * FORCE * SIGN, rtol=1e-4)
    lean = state.y[np.arange(2), 2 + np.array(PLANE)]
    np.testing.assert_allclose(lean, SIGN * _equilibrium_lean(FORCE), rtol=1e-4)
    # The other plane is untouched.
    assert np.abs(state.y[[0, 1], [3, 2]]).max() < 1e-9


def test_a_pd_balancing_loop_keeps_the_lean_error_the_statics_predict() -> None:
    """Without integral action (beta_i = 0) the lean error settles at ``tau / beta_p`` with
    ``tau = -r F``: the offset the integral term exists to remove."""
    _, error, tau, _ = _settle(0.0)
    np.testing.assert_allclose(tau, -R * FORCE * SIGN, rtol=1e-6)
    np.testing.assert_allclose(error, -R * FORCE * SIGN / PARAMS.gains.balance_p, rtol=1e-6)


def test_the_integral_term_removes_the_steady_lean_error() -> None:
    """With the default PID the lean error decays to zero and the integrator alone supplies
    the torque the statics need (Eq. 14: ``beta_i * integral = tau``). A switched-off
    integrator leaves the PD offset ``r F / beta_p`` (about 0.12 deg)."""
    state, error, tau, bot = _settle(PARAMS.gains.balance_i)
    pd_offset = R * FORCE / PARAMS.gains.balance_p
    # exp(-0.04 * 150) = 0.25 %: allow 2 % of the PD offset.
    assert np.abs(error).max() < 0.02 * pd_offset, error
    supplied = bot.params.gains.balance_i * state.integral[np.arange(2), PLANE]
    np.testing.assert_allclose(supplied, -R * FORCE * SIGN, rtol=0.02)
    np.testing.assert_allclose(supplied, tau, rtol=0.02)


@pytest.mark.parametrize("balance_i", [10.0, 40.0])
def test_the_integrator_accumulates_the_lean_error_over_time(balance_i: float) -> None:
    """The integrator is the time integral of the lean error ``q_s - q_s^d``: over a short
    recorded run it equals the sum of the recorded errors times the control step."""
    bot = Ballbot(replace(PARAMS, gains=replace(PARAMS.gains, balance_i=balance_i)))
    state = ClosedLoopState.at_rest(np.zeros((2, 4)))
    reference = Reference.hold(np.zeros((2, 2)), PolicyPlanner(bot).k_hat)
    force = PUSHES
    log = run_closed_loop(bot, state, reference, 400, force=force, record=True)
    error = log.y[..., 2:4] - log.phi_des
    np.testing.assert_allclose(
        state.integral, error.sum(axis=1) * PARAMS.control_dt, rtol=1e-9, atol=1e-15
    )
    assert np.abs(state.integral[np.arange(2), PLANE]).min() > 1e-5
