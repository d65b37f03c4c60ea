"""The compiled duration search of :func:`ballbotnav.control.bezier.plan_trajectories` against
the same search written with the array functions it replaces (Sec. IV-C)."""

from __future__ import annotations

import numpy as np

from ballbotnav.control import bezier
from ballbotnav.control.bezier import (
    control_points,
    plan_trajectories,
    sampled_derivatives,
    trajectory_cost,
)

L = np.array([[0.05, 1.1], [-1.1, 0.02]])
LIMIT = 0.3
SAMPLES = 65


def _cases(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Moving, accelerating starts within the lean limit and goals with an exit velocity."""
    start = rng.normal(size=(n, 4, 2)) * np.array([2.0, 0.8, 0.08, 0.1])[None, :, None]
    goal = np.zeros((n, 4, 2))
    goal[:, 0] = rng.normal(size=(n, 2))
    goal[:, 1] = 0.3 * rng.normal(size=(n, 2))
    return start, goal


def _reference(start, goal, T, constraint=None):
    """Cost, peak lean and violation (B, nT) by control points, sampled derivatives and
    :func:`trajectory_cost` (NaN read as +inf)."""
    points = control_points(start[:, None], goal[:, None], T)
    d = sampled_derivatives(points, T, np.linspace(0.0, 1.0, SAMPLES))
    cost = trajectory_cost(d, goal[:, None, 0, :], T)
    lean = np.linalg.norm(np.einsum("ij,bnsj->bnsi", L, d[..., 2, :]), axis=-1).max(-1)
    violation = np.zeros_like(lean) if constraint is None else constraint(d)
    return tuple(np.where(np.isnan(a), np.inf, a) for a in (cost, lean, violation))


def _outside_disc(d: np.ndarray) -> np.ndarray:
    """How far a sampled trajectory leaves the disc of radius 2.5 about the origin."""
    return np.maximum(np.linalg.norm(d[..., 0, :], axis=-1).max(-1) - 2.5, 0.0)


def test_compiled_cost_and_lean_match_the_array_formulas() -> None:
    start, goal = _cases(np.random.default_rng(0), 40)
    T = np.broadcast_to(np.geomspace(0.3, 60.0, 64), (40, 64))
    Lb = np.ascontiguousarray(np.broadcast_to(L, (40, 2, 2)))
    got = bezier._assess(start, goal, T, Lb, SAMPLES, _outside_disc)
    for a, b in zip(got, _reference(start, goal, T, _outside_disc), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_a_nan_start_reads_as_infinite_cost_and_lean() -> None:
    start, goal = _cases(np.random.default_rng(1), 2)
    start[1, 2, 0] = np.nan
    T = np.broadcast_to(np.geomspace(0.3, 60.0, 8), (2, 8))
    cost, lean, _ = bezier._assess(start, goal, T, np.broadcast_to(L, (2, 2, 2)).copy(), 9, None)
    assert np.isfinite(cost[0]).all() and np.isfinite(lean[0]).all()
    assert np.isinf(cost[1]).all() and np.isinf(lean[1]).all()


def test_chosen_duration_is_the_argmin_of_the_coarse_then_fine_grid() -> None:
    rng = np.random.default_rng(2)
    start, goal = _cases(rng, 60)
    for constraint in (None, _outside_disc):
        traj, feasible = plan_trajectories(
            start, goal, lean_of_acceleration=L, lean_limit=LIMIT, constraint=constraint
        )
        grid = np.broadcast_to(np.geomspace(0.3, 60.0, 64), (60, 64))
        ratio = (60.0 / 0.3) ** (1.0 / 63)
        centre = grid[np.arange(60), _argmin(*_reference(start, goal, grid, constraint))[0]]
        fine = np.clip(centre[:, None] * ratio ** np.linspace(-1, 1, 17), 0.3, 60.0)
        best, ok = _argmin(*_reference(start, goal, fine, constraint))
        np.testing.assert_array_equal(traj.duration, fine[np.arange(60), best])
        np.testing.assert_array_equal(feasible, ok)
        assert feasible.any() and (constraint is None or not feasible.all())


def _argmin(cost, lean, violation):
    """Best candidate by the documented tiers, written out row by row."""
    best, ok = [], []
    for c, ln, v in zip(cost, lean, violation, strict=True):
        feasible = (ln <= LIMIT) & (v == 0.0)
        if feasible.any():
            i = int(np.argmin(np.where(feasible, c, np.inf)))
        elif (ln <= LIMIT).any():
            i = int(np.argmin(np.where(ln <= LIMIT, v, np.inf)))
        else:
            i = int(np.argmin(ln))
        best.append(i)
        ok.append(bool(feasible[i]))
    return np.array(best), np.array(ok)


def test_positions_alone_are_the_positions_of_the_full_evaluation() -> None:
    """``order=0`` (positions only) once raised IndexError: coasting past T needs the end
    velocity, so it must still be computed."""
    from ballbotnav.control.bezier import BezierTrajectory

    rng = np.random.default_rng(3)
    trajectory = BezierTrajectory(rng.normal(size=(2, 8, 2)), np.array([1.0, 2.5]))
    t = np.array([0.0, 0.7, 1.0, 2.0, 3.0])
    full = trajectory.evaluate(t, order=3)
    assert trajectory.evaluate(t, order=0).shape == (2, 5, 1, 2)
    assert np.array_equal(trajectory.evaluate(t, order=0)[..., 0, :], full[..., 0, :])
    assert np.array_equal(trajectory.evaluate(t, order=1), full[..., :2, :])
