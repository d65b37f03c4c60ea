"""The Eq. 11 fit of :meth:`ShapePlanner.optimal_gain` on batches whose trajectories converge
after very different numbers of iterations: finished trajectories drop out of the batch, and
that must change no bit of anyone's gain, while each gain stays the least-squares minimizer
an independent solver finds."""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from ballbotnav.control.bezier import plan_trajectories, sampled_derivatives
from ballbotnav.control.shape_planner import ShapePlanner


def _mixed_batch(planner: ShapePlanner) -> tuple[np.ndarray, ...]:
    """Rolling-angle derivatives (6, 81, 2) for the planner's robot: a constant acceleration
    (done at once), straight lines, curved moves from rest and from a moving start."""
    params = planner.bot.params
    r = params.ball_radius
    rng = np.random.default_rng(5)
    start, goal = np.zeros((5, 4, 2)), np.zeros((5, 4, 2))
    goal[:, 0] = [[2.0, 0.0], [1.5, 1.0], [-0.5, 2.0], [0.2, -0.3], [3.0, -2.0]]
    start[2:, 1] = rng.normal(size=(3, 2)) * 0.5
    goal[4, 1] = [0.3, 0.1]
    traj, _ = plan_trajectories(
        start, goal, lean_of_acceleration=planner.k_hat() / r, lean_limit=params.lean_limit
    )
    d = sampled_derivatives(traj.points, traj.duration, np.linspace(0.0, 1.0, 81), 4) / r
    acc, jerk, snap = d[..., 2, :], d[..., 3, :], d[..., 4, :]
    constant = np.full((1, 81, 2), [0.4, -0.2])
    return (
        np.concatenate([constant, acc]),
        np.concatenate([np.zeros_like(constant), jerk]),
        np.concatenate([np.zeros_like(constant), snap]),
    )


def test_each_gain_of_a_mixed_batch_is_bitwise_its_gain_alone(shape_planner: ShapePlanner) -> None:
    acc, jerk, snap = _mixed_batch(shape_planner)
    batch = shape_planner.optimal_gain(acc, jerk, snap)
    for b in range(len(acc)):
        alone = shape_planner.optimal_gain(acc[b : b + 1], jerk[b : b + 1], snap[b : b + 1])
        np.testing.assert_array_equal(batch[b], alone[0])


def test_each_gain_of_a_mixed_batch_is_the_minimizer_scipy_finds(
    shape_planner: ShapePlanner,
) -> None:
    acc, jerk, snap = _mixed_batch(shape_planner)
    batch = shape_planner.optimal_gain(acc, jerk, snap)
    scale = float(np.abs(shape_planner.k_hat()).max())
    x0 = shape_planner.k_hat().ravel() / scale
    for b in range(len(acc)):
        weight = 1e-3 * np.linalg.norm(acc[b])

        def fun(x: np.ndarray, b: int = b, weight: float = weight) -> np.ndarray:
            K = x.reshape(1, 2, 2) * scale
            fit = shape_planner.residual(K, acc[b : b + 1], jerk[b : b + 1], snap[b : b + 1])
            return np.concatenate([fit.ravel(), weight * (x - x0)])

        ref = least_squares(fun, x0, xtol=1e-12, ftol=1e-12, gtol=1e-12).x
        ours = batch[b].ravel() / scale
        assert np.sum(fun(ours) ** 2) <= np.sum(fun(ref) ** 2) * (1 + 1e-6) + 1e-20
        np.testing.assert_allclose(ours, ref, atol=1e-4 * np.abs(ref).max())


def test_gamma_is_eq_9_from_the_models_mass_matrix_and_bias(shape_planner: ShapePlanner) -> None:
    """The compiled shape rows give ``-M_sx^-1 (M_ss qdd_s + h_s)`` built from the full
    model's M(q) and h(q, qd) at ``q = (0, q_s)``, to rounding (they solve the 2 x 2 system in
    closed form, the reference by LAPACK)."""
    rng = np.random.default_rng(7)
    qs, qds, qdds = (rng.normal(size=(3, 50, 2)) * scale for scale in (0.2, 0.5, 1.0))
    zeros = np.zeros_like(qs)
    q = np.concatenate([zeros, qs], axis=-1)
    m = shape_planner.bot.mass_matrix(q)
    h = shape_planner.bot.bias(q, np.concatenate([zeros, qds], axis=-1))
    rhs = np.einsum("...ij,...j->...i", m[..., 2:, 2:], qdds) + h[..., 2:]
    expected = -np.linalg.solve(m[..., 2:, :2], rhs[..., None])[..., 0]
    np.testing.assert_allclose(shape_planner.gamma(qs, qds, qdds), expected, rtol=1e-12, atol=0)
    assert shape_planner.gamma(qs[0, 0], qds[0, 0], qdds[0, 0]).shape == (2,)
