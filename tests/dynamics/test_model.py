"""Physics of the 3D model: conservation, reduction to the planar model, linearization."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ballbotnav.dynamics.model import Ballbot, PlanarBallbot, RobotParams, ball_position


def test_free_motion_conserves_energy_over_one_second(bot: Ballbot, params: RobotParams) -> None:
    q = np.array([0.0, 0.0, 0.05, 0.05])
    qd = np.zeros(4)
    e0 = bot.energy(q, qd)
    energies = []
    for _ in range(int(1.0 / params.control_dt)):
        q, qd = bot.step(q, qd, np.zeros(2))
        energies.append(bot.energy(q, qd))
    assert abs(q[2]) > 0.5, "the body should have fallen far in 1 s"
    assert np.max(np.abs(np.array(energies) - e0)) / abs(e0) < 1e-6


def test_energy_changes_by_the_work_of_the_drive_torque(bot: Ballbot) -> None:
    """dE/dt = tau . dtheta: the torque's power is the only source of energy."""
    q, qd = np.array([0.0, 0.0, 0.02, -0.01]), np.array([0.1, -0.2, 0.05, 0.0])
    tau = np.array([1.5, -0.7])
    dt = 1e-4
    work = 0.0
    e0 = bot.energy(q, qd)
    for _ in range(2000):
        q1, qd1 = bot.step(q, qd, tau, dt)
        work += dt * tau @ (0.5 * (qd[:2] + qd1[:2]))
        q, qd = q1, qd1
    assert bot.energy(q, qd) - e0 == pytest.approx(work, rel=1e-5)


planar_states = st.tuples(
    st.floats(-3, 3), st.floats(-0.6, 0.6), st.floats(-3, 3), st.floats(-2, 2), st.floats(-20, 20)
)


@settings(max_examples=60, deadline=None)
@given(planar_states)
def test_3d_model_reduces_to_planar_model_in_xz(
    bot: Ballbot, params: RobotParams, state: tuple[float, ...]
) -> None:
    theta, phi, dtheta, dphi, tau = state
    planar = PlanarBallbot(params, "xz")
    q, qd = np.array([theta, 0, phi, 0]), np.array([dtheta, 0, dphi, 0])
    m3, h3 = bot.mass_matrix(q), bot.bias(q, qd)
    mp, hp = (
        planar.mass_matrix(np.array([theta, phi])),
        planar.bias(np.array([theta, phi]), np.array([dtheta, dphi])),
    )
    np.testing.assert_allclose(m3[np.ix_([0, 2], [0, 2])], mp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(h3[[0, 2]], hp, rtol=0, atol=1e-12)
    acc = bot.accelerations(q, qd, np.array([tau, 0.0]))
    acc_p = np.linalg.solve(mp, np.array([tau, 0.0]) - hp)
    np.testing.assert_allclose(acc[[0, 2]], acc_p, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(acc[[1, 3]], 0.0, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(planar_states)
def test_3d_model_reduces_to_planar_model_in_yz_with_roll_inertia(
    bot: Ballbot, params: RobotParams, state: tuple[float, ...]
) -> None:
    theta, phi, dtheta, dphi, tau = state
    planar = PlanarBallbot(params, "yz")
    q, qd = np.array([0, theta, 0, phi]), np.array([0, dtheta, 0, dphi])
    acc = bot.accelerations(q, qd, np.array([0.0, tau]))
    mp = planar.mass_matrix(np.array([theta, phi]))
    hp = planar.bias(np.array([theta, phi]), np.array([dtheta, dphi]))
    np.testing.assert_allclose(
        acc[[1, 3]], np.linalg.solve(mp, np.array([tau, 0.0]) - hp), rtol=1e-12, atol=1e-12
    )
    np.testing.assert_allclose(acc[[0, 2]], 0.0, atol=1e-12)


def test_planes_use_pitch_and_roll_inertia(bot: Ballbot, params: RobotParams) -> None:
    """Changing the roll inertia changes only y-z motion, the pitch inertia only x-z motion."""
    bot_roll = Ballbot(replace(params, body_inertia=(20.0, 12.48, 0.66)))
    q = np.array([[0, 0, 0.1, 0], [0, 0, 0, 0.1]])
    base, changed = (
        bot.accelerations(q, np.zeros(4), np.zeros(2)),
        bot_roll.accelerations(q, np.zeros(4), np.zeros(2)),
    )
    np.testing.assert_allclose(base[0], changed[0], rtol=1e-14)
    assert abs(changed[1, 3]) < abs(base[1, 3]) * 0.8


def test_linearized_unstable_pole_matches_closed_form(params: RobotParams) -> None:
    planar = PlanarBallbot(params)
    a, _ = planar.linearization()
    poles = np.linalg.eigvals(a).real
    assert poles.max() == pytest.approx(planar.unstable_pole(), rel=1e-9)
    assert planar.unstable_pole() == pytest.approx(4.95, abs=0.01)


def test_linearization_matches_finite_differences_of_the_3d_model(
    bot: Ballbot, params: RobotParams
) -> None:
    a, b = PlanarBallbot(params).linearization()
    eps = 1e-6
    jac = np.zeros((4, 4))
    for i in range(4):
        dx = np.zeros(4)
        dx[i] = eps

        def f(x: np.ndarray) -> np.ndarray:
            acc = bot.accelerations(
                np.array([x[0], 0, x[1], 0]), np.array([x[2], 0, x[3], 0]), np.zeros(2)
            )
            return acc[[0, 2]]

        jac[2:, i] = (f(dx) - f(-dx)) / (2 * eps)
    np.testing.assert_allclose(jac[2:], a[2:], rtol=1e-6)
    tau_eps = 1e-3
    acc = bot.accelerations(np.zeros(4), np.zeros(4), np.array([tau_eps, 0]))
    np.testing.assert_allclose(acc[[0, 2]] / tau_eps, b[2:, 0], rtol=1e-9)


def test_mass_matrix_is_symmetric_positive_definite_and_independent_of_theta(bot: Ballbot) -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.8, 0.8, size=(50, 4))
    m = bot.mass_matrix(q)
    np.testing.assert_allclose(m, np.swapaxes(m, -1, -2))
    assert np.all(np.linalg.eigvalsh(m) > 0)
    shifted = q.copy()
    shifted[:, :2] += 10.0
    np.testing.assert_array_equal(bot.mass_matrix(shifted), m)


def test_batch_shapes_and_batch_equals_single(bot: Ballbot) -> None:
    rng = np.random.default_rng(1)
    q, qd, tau = (
        rng.normal(size=(3, 5, 4)) * 0.1,
        rng.normal(size=(3, 5, 4)),
        rng.normal(size=(3, 5, 2)),
    )
    assert bot.mass_matrix(q).shape == (3, 5, 4, 4)
    assert bot.bias(q, qd).shape == (3, 5, 4)
    acc = bot.accelerations(q, qd, tau)
    assert acc.shape == (3, 5, 4)
    np.testing.assert_array_equal(acc[2, 3], bot.accelerations(q[2, 3], qd[2, 3], tau[2, 3]))
    q1, qd1 = bot.step(q, qd, tau)
    assert q1.shape == qd1.shape == (3, 5, 4)
    np.testing.assert_array_equal(q1[1, 2], bot.step(q[1, 2], qd[1, 2], tau[1, 2])[0])


def test_equations_of_motion_hold(bot: Ballbot) -> None:
    """M qdd + h = [tau, 0] for the returned accelerations (Eq. 2 and 5)."""
    rng = np.random.default_rng(2)
    q, qd, tau = (
        rng.normal(size=(20, 4)) * 0.3,
        rng.normal(size=(20, 4)),
        rng.normal(size=(20, 2)) * 5,
    )
    acc = bot.accelerations(q, qd, tau)
    lhs = np.einsum("nij,nj->ni", bot.mass_matrix(q), acc) + bot.bias(q, qd)
    np.testing.assert_allclose(lhs, np.concatenate([tau, np.zeros((20, 2))], axis=1), atol=1e-10)


def test_rk4_is_fourth_order(bot: Ballbot) -> None:
    q0, qd0 = np.array([0.0, 0.0, 0.1, -0.05]), np.zeros(4)

    def final(dt: float) -> np.ndarray:
        return bot.step(q0, qd0, np.array([0.5, 0.2]), dt, steps=round(0.5 / dt))[0]

    ref = final(1e-4)
    e1, e2 = np.abs(final(0.01) - ref).max(), np.abs(final(0.005) - ref).max()
    assert 12 < e1 / e2 < 20


def test_viscous_friction_dissipates_energy(bot: Ballbot, params: RobotParams) -> None:
    damped = Ballbot(replace(params, friction=True))
    q, qd = np.array([0.0, 0.0, 0.0, 0.0]), np.array([2.0, -1.0, 0.0, 0.0])
    e0 = damped.energy(q, qd)
    q, qd = damped.step(q, qd, np.zeros(2), steps=200)
    assert damped.energy(q, qd) < e0 - 1e-3
    assert bot.energy(
        *bot.step(np.zeros(4), np.array([2.0, -1.0, 0, 0]), np.zeros(2), steps=200)
    ) == pytest.approx(e0, rel=1e-9)


def test_ball_position_convention(bot: Ballbot) -> None:
    q = np.array([1.0, -2.0, 0.1, 0.2])
    np.testing.assert_allclose(ball_position(q, 0.1), [0.11, -0.18])
    # A lean toward +x with no drive makes the body fall toward +x.
    q1, _ = bot.step(np.array([0, 0, 0.05, 0]), np.zeros(4), np.zeros(2), steps=50)
    assert q1[2] > 0.05 and math.isclose(q1[3], 0.0, abs_tol=1e-15)


def test_push_force_does_the_work_of_the_push(bot: Ballbot) -> None:
    """A horizontal force F on the centre of mass changes the energy by the integral of
    F . v_com, and in free motion it accelerates the system's momentum by F."""
    push = np.array([20.0, -10.0])
    q, qd = np.array([0.0, 0.0, 0.03, 0.02]), np.array([0.5, 0.0, 0.0, -0.1])
    dt, work = 2e-4, 0.0
    e0 = bot.energy(q, qd)
    for _ in range(1500):
        force = bot.push_force(q, push)
        v0 = bot.com_velocity(q, qd)
        q1, qd1 = bot.step(q, qd, np.zeros(2), dt, force=force)
        work += dt * push @ (0.5 * (v0 + bot.com_velocity(q1, qd1)))
        q, qd = q1, qd1
    assert bot.energy(q, qd) - e0 == pytest.approx(work, rel=1e-4)


def test_com_jacobian_matches_finite_differences(bot: Ballbot, params: RobotParams) -> None:
    rng = np.random.default_rng(5)
    q, qd = rng.normal(size=4) * 0.3, rng.normal(size=4)
    r, l = params.ball_radius, params.com_height

    def com(q: np.ndarray) -> np.ndarray:
        return r * (q[:2] + q[2:]) + l * np.array([np.sin(q[2]) * np.cos(q[3]), np.sin(q[3])])

    h = 1e-6
    numeric = (com(q + h * qd) - com(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(bot.com_velocity(q, qd), numeric, rtol=1e-7)
