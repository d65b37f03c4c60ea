"""Bezier external trajectories (Eqs. 16-17, Sec. IV-C) and the shape planner (Eqs. 9-13)."""

from __future__ import annotations

import logging
from math import comb

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ballbotnav.control import shape_planner as shape_planner_module
from ballbotnav.control.bezier import (
    BezierTrajectory,
    Constraint,
    control_points,
    plan_trajectories,
    sampled_derivatives,
    trajectory_cost,
)
from ballbotnav.control.shape_planner import ShapePlanner
from ballbotnav.dynamics.model import PlanarBallbot, RobotParams


@pytest.fixture(scope="module")
def lean_map(shape_planner: ShapePlanner, params: RobotParams) -> np.ndarray:
    """The default robot's steady lean per unit of ball acceleration (2, 2): ``K_hat_qx / r``
    (Eq. 13), the ``lean_of_acceleration`` of the trajectory planner."""
    return shape_planner.k_hat() / params.ball_radius


vec = st.tuples(st.floats(-2, 2), st.floats(-2, 2))


def _bernstein(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Eq. 16-17 evaluated literally."""
    n = points.shape[0] - 1
    b = np.stack([comb(n, i) * s**i * (1 - s) ** (n - i) for i in range(n + 1)], axis=-1)
    return b @ points


@settings(max_examples=50, deadline=None)
@given(st.lists(vec, min_size=8, max_size=8), st.floats(0.5, 20))
def test_boundary_conditions_hold(rows: list[tuple[float, float]], duration: float) -> None:
    arr = np.array(rows)
    start, goal = arr[:4][None], arr[4:][None]
    goal[0, 2:] = 0.0
    traj = BezierTrajectory(control_points(start, goal, np.array([duration])), np.array([duration]))
    d = traj.evaluate(np.array([0.0, duration]), order=3)[0]
    scale = np.abs(arr).max() + 1
    np.testing.assert_allclose(d[0], start[0], atol=1e-9 * scale / min(duration, 1) ** 3)
    np.testing.assert_allclose(d[1], goal[0], atol=1e-9 * scale / min(duration, 1) ** 3)


def test_power_basis_matches_bernstein_form_and_derivatives_match_differences() -> None:
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(1, 8, 2))
    traj = BezierTrajectory(pts, np.array([2.0]))
    t = np.linspace(0, 2, 41)
    d = traj.evaluate(t, order=4)[0]
    np.testing.assert_allclose(d[:, 0], _bernstein(pts[0], t / 2.0), atol=1e-12)
    h = 1e-4
    for k in range(1, 5):
        lo, hi = traj.evaluate(t[1:-1] - h, order=k)[0], traj.evaluate(t[1:-1] + h, order=k)[0]
        np.testing.assert_allclose(
            (hi[:, k - 1] - lo[:, k - 1]) / (2 * h), d[1:-1, k], rtol=1e-5, atol=1e-5
        )


def test_beyond_duration_the_trajectory_coasts_at_final_velocity() -> None:
    start, goal = np.zeros((1, 4, 2)), np.zeros((1, 4, 2))
    goal[0, 0], goal[0, 1] = [1.0, 2.0], [0.3, 0.0]
    traj = BezierTrajectory(control_points(start, goal, np.array([4.0])), np.array([4.0]))
    d = traj.evaluate(np.array([6.0]), order=3)[0, 0]
    np.testing.assert_allclose(d, [[1.6, 2.0], [0.3, 0.0], [0, 0], [0, 0]], atol=1e-12)


def test_cost_is_the_summed_area_objective() -> None:
    """For a straight rest-to-rest move the velocity area is the distance travelled."""
    start, goal = np.zeros((1, 4, 2)), np.zeros((1, 4, 2))
    goal[0, 0] = [3.0, 0.0]
    T = np.array([5.0])
    traj = BezierTrajectory(control_points(start, goal, T), T)
    derivs = traj.evaluate(np.linspace(0, 5, 2001), order=3)
    dense = trajectory_cost(derivs, goal[:, 0], T)
    t = np.linspace(0, 5, 2001)
    vel_area = np.trapezoid(np.abs(derivs[0, :, 1, 0]), t)
    assert vel_area == pytest.approx(3.0, rel=1e-6)
    manual = sum(
        np.trapezoid(np.abs(v), t)
        for v in (
            derivs[0, :, 0, 0] - 3.0,
            derivs[0, :, 1, 0],
            derivs[0, :, 2, 0],
            derivs[0, :, 3, 0],
        )
    )
    assert dense[0] == pytest.approx(manual, rel=1e-5)


def test_duration_minimizes_cost_subject_to_lean_limit(
    params: RobotParams, lean_map: np.ndarray
) -> None:
    start, goal = np.zeros((2, 4, 2)), np.zeros((2, 4, 2))
    goal[:, 0] = [[3.0, 3.0], [0.5, 0.0]]
    traj, feasible = plan_trajectories(
        start, goal, lean_of_acceleration=lean_map, lean_limit=params.lean_limit
    )
    assert feasible.all()
    s = np.linspace(0, 1, 201)
    for b in range(2):
        T = traj.duration[b]
        d = traj.evaluate(s * T, order=3)[b]
        lean = np.linalg.norm(d[:, 2] @ lean_map.T, axis=-1).max()
        assert lean <= params.lean_limit * 1.01
        # No feasible duration nearby is cheaper.
        for factor in (0.97, 1.03, 1.2):
            Tn = np.array([T * factor])
            alt = BezierTrajectory(control_points(start[b : b + 1], goal[b : b + 1], Tn), Tn)
            da = alt.evaluate(s * Tn, order=3)
            lean_alt = np.linalg.norm(da[0, :, 2] @ lean_map.T, axis=-1).max()
            if lean_alt <= params.lean_limit:
                assert (
                    trajectory_cost(da, goal[b : b + 1, 0], Tn)[0]
                    >= trajectory_cost(d[None], goal[b : b + 1, 0], np.array([T]))[0] * 0.999
                )
    # The long move is lean-limited: a shorter one would lean too much.
    assert traj.duration[0] > traj.duration[1]


def test_constraint_callback_restricts_the_duration(lean_map: np.ndarray) -> None:
    start, goal = np.zeros((1, 4, 2)), np.zeros((1, 4, 2))
    goal[0, 0] = [2.0, 0.0]
    free, _ = plan_trajectories(start, goal, lean_of_acceleration=lean_map, lean_limit=1.0)

    def slow(derivs: np.ndarray) -> np.ndarray:
        return np.maximum(np.abs(derivs[..., 1, 0]).max(axis=-1) - 0.2, 0.0)

    limited, ok = plan_trajectories(
        start, goal, lean_of_acceleration=lean_map, lean_limit=1.0, constraint=slow
    )
    assert ok.all() and limited.duration[0] > free.duration[0]
    peak = np.abs(limited.evaluate(np.linspace(0, limited.duration[0], 400), 1)[0, :, 1, 0]).max()
    assert peak <= 0.2


def test_without_a_feasible_duration_the_plan_strays_least(lean_map: np.ndarray) -> None:
    """A constraint no candidate meets: the duration of least violation is taken, and the
    plan is reported infeasible."""
    start, goal = np.zeros((2, 4, 2)), np.zeros((2, 4, 2))
    goal[:, 0] = [[2.0, 0.0], [0.0, 1.0]]
    wanted = np.array([7.3, 12.0])

    def stray(derivs: np.ndarray) -> np.ndarray:
        # A rest-to-rest curve of this degree peaks at 35/16 distance / T: ask for the peak of
        # T = wanted, plus a violation that never vanishes.
        peak = np.linalg.norm(derivs[..., 1, :], axis=-1).max(axis=-1)
        target = np.array([2.0, 1.0])[:, None] * 35 / 16 / wanted[:, None]
        return np.abs(peak - target) + 1e-3

    traj, feasible = plan_trajectories(
        start, goal, lean_of_acceleration=lean_map, lean_limit=1.0, constraint=stray
    )
    assert not feasible.any()
    np.testing.assert_allclose(traj.duration, wanted, rtol=0.01)


def _rest_to_rest_duration(derivs: np.ndarray, distance: np.ndarray) -> np.ndarray:
    """Durations (B, nT) of sampled rest-to-rest moves over ``distance`` (B,), read off the
    peak speed 35/16 distance / T of this degree (the midpoint is a sample)."""
    peak = np.linalg.norm(derivs[..., 1, :], axis=-1).max(axis=-1)
    return 35 / 16 * distance[:, None] / peak


def _rest_to_rest(goals: list[list[float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start and goal states (B, 4, 2) of rest-to-rest moves from the origin, and distances."""
    start, goal = np.zeros((len(goals), 4, 2)), np.zeros((len(goals), 4, 2))
    goal[:, 0] = goals
    return start, goal, np.linalg.norm(goal[:, 0], axis=-1)


def _index(derivs: np.ndarray) -> np.ndarray:
    return np.broadcast_to(1.0 + np.arange(derivs.shape[1]), derivs.shape[:2])


def _reverse_index(derivs: np.ndarray) -> np.ndarray:
    return np.broadcast_to(100.0 - np.arange(derivs.shape[1]), derivs.shape[:2])


def test_huge_violations_still_pick_the_least_violating_duration(lean_map: np.ndarray) -> None:
    """Violations of any size rank by size: none saturates into a tie."""
    start, goal, distance = _rest_to_rest([[2.0, 0.0], [0.0, 1.0]])
    wanted = np.array([7.3, 12.0])

    def far(derivs: np.ndarray) -> np.ndarray:
        T = _rest_to_rest_duration(derivs, distance)
        return 1e6 * np.abs(T - wanted[:, None]) + 1e3

    traj, feasible = plan_trajectories(
        start, goal, lean_of_acceleration=lean_map, lean_limit=1.0, constraint=far
    )
    assert not feasible.any()
    np.testing.assert_allclose(traj.duration, wanted, rtol=0.01)

    # Least violation at the last candidate of every call: the longest duration allowed.
    traj, feasible = plan_trajectories(
        start,
        goal,
        lean_of_acceleration=lean_map,
        lean_limit=1.0,
        constraint=_reverse_index,
    )
    assert not feasible.any()
    np.testing.assert_array_equal(traj.duration, 60.0)


def test_a_nan_violation_is_never_chosen_over_a_number(lean_map: np.ndarray) -> None:
    start, goal, distance = _rest_to_rest([[2.0, 0.0], [0.0, 1.0]])

    def patchy(derivs: np.ndarray) -> np.ndarray:
        T0, T1 = _rest_to_rest_duration(derivs, distance)
        # Row 0: undefined below 20 s, least violation just above. Row 1: undefined except
        # for an acceptable band of [5, 6] s.
        row0 = np.where(T0 < 20.0, np.nan, 1.0 + T0)
        row1 = np.where((T1 >= 5.0) & (T1 <= 6.0), 0.0, np.nan)
        return np.stack([row0, row1])

    traj, feasible = plan_trajectories(
        start, goal, lean_of_acceleration=lean_map, lean_limit=1.0, constraint=patchy
    )
    np.testing.assert_array_equal(feasible, [False, True])
    assert 20.0 <= traj.duration[0] <= 20.0 * 1.02  # within a step of the refined grid
    assert 5.0 <= traj.duration[1] <= 6.0


@pytest.mark.parametrize("duration_range", [(0.3, 60.0), (0.5, 4.0)])
@pytest.mark.parametrize(
    ("lean_limit", "constraint"),
    [
        (1e9, _index),  # pushed to the shortest duration
        (1e9, _reverse_index),  # pushed to the longest
        (1e-9, None),  # no lean is small enough: the longest, of least lean
        (1e9, None),  # unconstrained
    ],
)
def test_every_returned_duration_lies_within_the_range(
    duration_range: tuple[float, float],
    lean_limit: float,
    constraint: Constraint | None,
    lean_map: np.ndarray,
) -> None:
    start, goal, _ = _rest_to_rest([[2.0, 0.0], [0.0, 0.01], [-3.0, 4.0]])
    traj, _ = plan_trajectories(
        start,
        goal,
        lean_of_acceleration=lean_map,
        lean_limit=lean_limit,
        constraint=constraint,
        duration_range=duration_range,
    )
    lo, hi = duration_range
    assert np.all((traj.duration >= lo) & (traj.duration <= hi))


def test_sampled_derivatives_agree_with_evaluate() -> None:
    rng = np.random.default_rng(4)
    points, T = rng.normal(size=(3, 5, 8, 2)), rng.uniform(0.5, 4.0, size=(3, 5))
    s = np.linspace(0.0, 1.0, 9)
    fast = sampled_derivatives(points, T, s, order=4)
    assert fast.shape == (3, 5, 9, 5, 2)
    traj = BezierTrajectory(points.reshape(15, 8, 2), T.reshape(15))
    slow = traj.evaluate(s[None, :] * T.reshape(15, 1), order=4).reshape(3, 5, 9, 5, 2)
    np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-9)
    # Position is Eq. 16 itself.
    np.testing.assert_allclose(fast[1, 2, :, 0], _bernstein(points[1, 2], s), atol=1e-12)


def test_k_hat_matches_the_planar_closed_form(
    params: RobotParams, shape_planner: ShapePlanner
) -> None:
    """Eq. 12-13, planar: a steady lean phi gives thetadd = beta g phi / (r (alpha + beta))."""
    alpha, beta, _ = PlanarBallbot(params).constants
    k_qs = beta * params.gravity / (params.ball_radius * (alpha + beta))
    np.testing.assert_allclose(shape_planner.k_hat(), np.eye(2) / k_qs, rtol=1e-6)


def test_gamma_satisfies_the_dynamic_constraint(shape_planner: ShapePlanner) -> None:
    """Eq. 9 is the shape rows of Eq. 5 solved for the external acceleration."""
    rng = np.random.default_rng(4)
    qs, qds, qdds = rng.normal(size=(3, 10, 2)) * [[0.2], [1.0], [2.0]][0]
    acc_x = shape_planner.gamma(qs, qds, qdds)
    q = np.concatenate([np.zeros_like(qs), qs], axis=-1)
    qd = np.concatenate([np.zeros_like(qs), qds], axis=-1)
    bot = shape_planner.bot
    shape_rows = (
        np.einsum("nij,nj->ni", bot.mass_matrix(q)[:, 2:, :], np.concatenate([acc_x, qdds], -1))
        + bot.bias(q, qd)[:, 2:]
    )
    np.testing.assert_allclose(shape_rows, 0.0, atol=1e-10)


def _diagonal_profile(planner: ShapePlanner) -> tuple[np.ndarray, ...]:
    params = planner.bot.params
    r = params.ball_radius
    start, goal = np.zeros((1, 4, 2)), np.zeros((1, 4, 2))
    goal[0, 0] = [2.0, 1.0]
    traj, _ = plan_trajectories(
        start, goal, lean_of_acceleration=planner.k_hat() / r, lean_limit=params.lean_limit
    )
    d = traj.evaluate(np.linspace(0, traj.duration[0], 101), order=4) / r
    return d[..., 2, :], d[..., 3, :], d[..., 4, :]


def test_optimal_gain_beats_k_hat_on_a_non_constant_acceleration(
    shape_planner: ShapePlanner,
) -> None:
    acc, jerk, snap = _diagonal_profile(shape_planner)
    k_hat = shape_planner.k_hat()[None]
    k_opt = shape_planner.optimal_gain(acc, jerk, snap)
    err_hat = np.sum(shape_planner.residual(k_hat, acc, jerk, snap) ** 2)
    err_opt = np.sum(shape_planner.residual(k_opt, acc, jerk, snap) ** 2)
    assert err_opt < 0.8 * err_hat


def test_k_hat_is_optimal_for_a_constant_acceleration(shape_planner: ShapePlanner) -> None:
    acc = np.full((1, 50, 2), [0.4, -0.2])
    zero = np.zeros_like(acc)
    k_opt = shape_planner.optimal_gain(acc, zero, zero)
    np.testing.assert_allclose(k_opt, shape_planner.k_hat()[None], rtol=2e-3, atol=1e-6)


def test_optimal_gain_is_the_least_squares_minimizer_scipy_finds(
    shape_planner: ShapePlanner,
) -> None:
    """The batched Levenberg-Marquardt fit against an independent solver on Eq. 11."""
    from scipy.optimize import least_squares

    acc, jerk, snap = _diagonal_profile(shape_planner)
    k_opt = shape_planner.optimal_gain(acc, jerk, snap)
    scale = float(np.abs(shape_planner.k_hat()).max())
    x0 = shape_planner.k_hat().ravel() / scale
    weight = 1e-3 * np.linalg.norm(acc)

    def fun(x: np.ndarray) -> np.ndarray:
        fit = shape_planner.residual(x.reshape(1, 2, 2) * scale, acc, jerk, snap).ravel()
        return np.concatenate([fit, weight * (x - x0)])

    ref = least_squares(fun, x0, xtol=1e-12, ftol=1e-12, gtol=1e-12).x
    ours = k_opt[0].ravel() / scale
    assert np.sum(fun(ours) ** 2) <= np.sum(fun(ref) ** 2) * (1 + 1e-6)
    np.testing.assert_allclose(ours, ref, atol=1e-4 * np.abs(ref).max())


def test_batched_gain_equals_individual_gains(shape_planner: ShapePlanner) -> None:
    acc, jerk, snap = _diagonal_profile(shape_planner)
    batch = shape_planner.optimal_gain(
        np.concatenate([acc, 0.5 * acc]),
        np.concatenate([jerk, 0.5 * jerk]),
        np.concatenate([snap, 0.5 * snap]),
    )
    np.testing.assert_allclose(
        batch[0], shape_planner.optimal_gain(acc, jerk, snap)[0], rtol=1e-3, atol=5e-6
    )
    np.testing.assert_allclose(
        batch[1],
        shape_planner.optimal_gain(0.5 * acc, 0.5 * jerk, 0.5 * snap)[0],
        rtol=1e-3,
        atol=5e-6,
    )


def _profiles(
    planner: ShapePlanner, goals: list[list[float]], start_velocities: list[list[float]]
) -> tuple[np.ndarray, ...]:
    """Desired rolling-angle derivatives (B, 101, 2) of lean-limited moves from the origin of
    the planner's robot."""
    params = planner.bot.params
    r = params.ball_radius
    start, goal = np.zeros((len(goals), 4, 2)), np.zeros((len(goals), 4, 2))
    goal[:, 0], start[:, 1] = goals, start_velocities
    traj, _ = plan_trajectories(
        start, goal, lean_of_acceleration=planner.k_hat() / r, lean_limit=params.lean_limit
    )
    t = np.linspace(0.0, 1.0, 101)[None, :] * traj.duration[:, None]
    d = traj.evaluate(t, order=4) / r
    return d[..., 2, :], d[..., 3, :], d[..., 4, :]


def test_a_gain_does_not_depend_on_the_rest_of_the_batch(shape_planner: ShapePlanner) -> None:
    """Each trajectory's fit stops on its own, so batching changes no bit of its K."""
    acc, jerk, snap = _profiles(
        shape_planner,
        [[2.0, 1.0], [0.3, -1.5], [-1.0, 0.2], [0.0, 0.5]],
        [[0.0, 0.0], [0.4, 0.1], [0.0, 0.0], [-0.2, 0.3]],
    )
    batch = shape_planner.optimal_gain(acc, jerk, snap)
    for b in range(acc.shape[0]):
        alone = shape_planner.optimal_gain(acc[b : b + 1], jerk[b : b + 1], snap[b : b + 1])[0]
        np.testing.assert_allclose(batch[b], alone, rtol=1e-15, atol=0.0)


def test_an_unfinished_fit_is_reported(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture, shape_planner: ShapePlanner
) -> None:
    acc, jerk, snap = _diagonal_profile(shape_planner)
    with caplog.at_level(logging.WARNING, logger=shape_planner_module.__name__):
        shape_planner.optimal_gain(acc, jerk, snap)
    assert not caplog.records
    monkeypatch.setattr(shape_planner_module, "_LM_ITERATIONS", 1)
    with caplog.at_level(logging.WARNING, logger=shape_planner_module.__name__):
        shape_planner.optimal_gain(acc, jerk, snap)
    assert [r.levelno for r in caplog.records] == [logging.WARNING]
    assert "1 of 1 trajectories not converged" in caplog.records[0].getMessage()
