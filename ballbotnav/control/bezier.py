r"""Bezier external trajectories (paper Sec. IV-C, Eqs. 16-17) and the choice of their duration.

A trajectory from a start state to a goal state is the degree-7 Bezier curve

.. math::

    p(t) = \sum_{i=0}^{7} P_i \, b_{i,7}(t/T), \qquad
    b_{i,n}(s) = \binom{n}{i} s^i (1 - s)^{n-i},

whose eight control points ``P_i`` meet position, velocity, acceleration and jerk at both
ends (four conditions an end; the curve is a polynomial, so C^4 and smoother). The start may
be moving and accelerating (the robot's entering state); the goal may have a non-zero
velocity (flow-through policies) and has zero acceleration and jerk. For a fixed duration
``T`` the control points follow in closed form from the end-point derivatives of a Bezier
curve; :func:`plan_trajectories` chooses ``T``.

Everything is batched: boundary states of shape ``(B, 4, 2)`` (rows: position, velocity,
acceleration, jerk; columns: x, y) give ``B`` trajectories.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from math import comb

import numpy as np
from numba import njit

from ballbotnav.errors import PlanningError

__all__ = [
    "DEGREE",
    "BezierTrajectory",
    "control_points",
    "plan_trajectories",
    "power_basis",
    "sampled_derivatives",
    "trajectory_cost",
]

DEGREE = 7
_N = DEGREE

# Power-basis matrix: p(s) = sum_k s^k sum_i _TO_POWER[k, i] P_i.
_TO_POWER = np.array(
    [
        [
            comb(_N, i) * comb(_N - i, k - i) * (-1.0) ** (k - i) if k >= i else 0.0
            for i in range(_N + 1)
        ]
        for k in range(_N + 1)
    ]
)
# Falling factorials n!/(n-k)! of the end-point derivative formula d^k p/ds^k = n!/(n-k)! D^k P.
_FALLING = np.array([1.0, _N, _N * (_N - 1), _N * (_N - 1) * (_N - 2)])


def control_points(start: np.ndarray, goal: np.ndarray, duration: np.ndarray) -> np.ndarray:
    """Control points ``P_0..P_7`` (Eq. 16) meeting the boundary conditions for duration ``T``.

    Parameters
    ----------
    start, goal : array (..., 4, 2)
        ``[position, velocity, acceleration, jerk]`` at ``t = 0`` and ``t = T``.
    duration : array (...)
        ``T`` [s].

    Returns
    -------
    array (..., 8, 2)

    Notes
    -----
    The k-th derivative in ``s = t/T`` at ``s = 0`` is ``n!/(n-k)!`` times the k-th forward
    difference of ``P_0..P_k``, and at ``s = 1`` the k-th backward difference of
    ``P_n..P_{n-k}``; a derivative in ``t`` is ``T^-k`` times the one in ``s``.
    """
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    T = np.asarray(duration, float)[..., None]
    scale = T[..., None] ** np.arange(4)[:, None] / _FALLING[:, None]  # (..., 4, 1)
    ds, dg = start * scale, goal * scale  # k-th differences in s
    p0 = ds[..., 0, :]
    p1 = p0 + ds[..., 1, :]
    p2 = ds[..., 2, :] + 2 * p1 - p0
    p3 = ds[..., 3, :] + 3 * p2 - 3 * p1 + p0
    p7 = dg[..., 0, :]
    p6 = p7 - dg[..., 1, :]
    p5 = dg[..., 2, :] - p7 + 2 * p6
    p4 = p7 - 3 * p6 + 3 * p5 - dg[..., 3, :]
    return np.stack([p0, p1, p2, p3, p4, p5, p6, p7], axis=-2)


@dataclass(frozen=True)
class BezierTrajectory:
    """A batch of Bezier trajectories: control points (B, 8, 2) and durations (B,) [s].

    Past its duration a trajectory continues at its final velocity (zero acceleration), which
    is where a flow-through policy's goal state is heading.
    """

    points: np.ndarray
    duration: np.ndarray

    @property
    def coefficients(self) -> np.ndarray:
        """Power-basis coefficients in ``s = t/T``: ``p(s) = sum_k c_k s^k``, shape (B, 8, 2)."""
        return np.einsum("ki,...id->...kd", _TO_POWER, self.points)

    def evaluate(self, t: np.ndarray, order: int = 3) -> np.ndarray:
        """Position and time derivatives up to ``order`` (<= 4) at times ``t`` (B, nt) or (nt,).

        Returns an array (B, nt, order + 1, 2).
        """
        c = self.coefficients
        T = self.duration[:, None]
        t = np.broadcast_to(np.asarray(t, float), (c.shape[0], np.shape(t)[-1]))
        rows = max(order, 1)  # past T the position coasts at the end velocity
        basis = power_basis(np.clip(t / T, 0.0, 1.0), rows)  # (B, nt, K, 8)
        scale = T[..., None] ** -np.arange(rows + 1)  # (B, 1, K)
        out = np.einsum("btkj,bjd->btkd", basis, c) * scale[..., None]
        beyond = (t > T)[..., None]
        out[..., 0, :] += np.where(beyond, out[..., 1, :] * (t - T)[..., None], 0.0)
        out[..., 2:, :] = np.where(beyond[..., None], 0.0, out[..., 2:, :])
        return out[..., : order + 1, :]

    def __len__(self) -> int:
        return int(self.duration.shape[0])


def power_basis(s: np.ndarray, order: int) -> np.ndarray:
    """``d^k/ds^k s^j`` for ``k <= order``, ``j <= 7`` at ``s`` (...): shape (..., order + 1, 8)."""
    powers = np.arange(_N + 1)
    rows = []
    fall = np.ones(_N + 1)
    for k in range(order + 1):
        # d^k/ds^k of s^j is j!/(j-k)! s^(j-k).
        rows.append(fall * np.asarray(s)[..., None] ** np.maximum(powers - k, 0))
        fall = fall * (powers - k)
    return np.stack(rows, axis=-2)


def sampled_derivatives(
    points: np.ndarray, duration: np.ndarray, s: np.ndarray, order: int = 3
) -> np.ndarray:
    """Derivatives up to ``order`` of Bezier curves at the same fractions ``s`` (ns,) of
    their durations: control points (..., 8, 2) and durations (...) give (..., ns, order+1, 2).

    One matrix product with a basis shared by the whole batch, which is what makes the
    duration search and the Eq. 11 fit cheap; :meth:`BezierTrajectory.evaluate` does the
    same for arbitrary times.
    """
    basis = power_basis(np.asarray(s, float), order) @ _TO_POWER  # (ns, K, 8)
    ns, K = basis.shape[:2]
    points = np.asarray(points, float)
    batch = points.shape[:-2]
    # One large product (ns K, 8) x (8, batch * 2) instead of many small ones; einsum, not
    # @: BLAS rounds a column differently in a product of another width, and a robot's run
    # must not depend on its batch.
    flat = np.moveaxis(points, -2, 0).reshape(_N + 1, -1)
    out = np.einsum("mk,kn->mn", basis.reshape(ns * K, _N + 1), flat).reshape(ns, K, *batch, 2)
    out = np.moveaxis(out, (0, 1), (len(batch), len(batch) + 1))
    scale = np.asarray(duration, float)[..., None] ** -np.arange(K)  # (..., K)
    return out * scale[..., None, :, None]


def _simpson_weights(n: int) -> np.ndarray:
    """Composite Simpson weights on ``n`` (odd) equally spaced points of [0, 1]."""
    w = np.ones(n)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return w / (3.0 * (n - 1))


def trajectory_cost(
    derivs: np.ndarray, goal_position: np.ndarray, duration: np.ndarray
) -> np.ndarray:
    r"""The Sec. IV-C duration objective from samples of a trajectory on ``[0, T]``.

    .. math::

        J(T) = \int_0^T \big( \lVert p(t) - p_g \rVert + \lVert \dot p(t) \rVert
               + \lVert \ddot p(t) \rVert + \lVert \dddot p(t) \rVert \big)\, dt,

    the summed areas under the position-error, velocity, acceleration and jerk curves (SI
    units summed as numbers, as in the paper), by composite Simpson quadrature.

    ``derivs`` is (..., ns, 4, 2) on ``ns`` (odd) equally spaced times; ``goal_position``
    (..., 2); returns (...).
    """
    err = np.linalg.norm(derivs[..., 0, :] - goal_position[..., None, :], axis=-1)
    integrand = err + np.linalg.norm(derivs[..., 1:4, :], axis=-1).sum(axis=-1)
    return duration * np.einsum("...s,s->...", integrand, _simpson_weights(derivs.shape[-3]))


Constraint = Callable[[np.ndarray], np.ndarray]
"""``constraint(derivs)``: sampled trajectories (B, nT, ns, 4, 2) to violations (B, nT),
``0`` where a candidate is acceptable and growing with how far it strays otherwise."""

# Fine search: this many durations spanning one coarse grid step either side of the best.
_FINE = 17


@njit(cache=True, inline="always")
def _points_into(start, goal, t, pts):  # pragma: no cover - compiled
    """Control points (8, 2) of :func:`control_points` for one boundary pair (4, 2) and
    duration ``t``, by the same formula."""
    for j in range(2):
        s0, s1 = start[0, j], start[1, j] * (t / 7.0)
        s2, s3 = start[2, j] * (t**2.0 / 42.0), start[3, j] * (t**3.0 / 210.0)
        g0, g1 = goal[0, j], goal[1, j] * (t / 7.0)
        g2, g3 = goal[2, j] * (t**2.0 / 42.0), goal[3, j] * (t**3.0 / 210.0)
        pts[0, j] = s0
        pts[1, j] = s0 + s1
        pts[2, j] = s2 + 2 * pts[1, j] - s0
        pts[3, j] = s3 + 3 * pts[2, j] - 3 * pts[1, j] + s0
        pts[7, j] = g0
        pts[6, j] = g0 - g1
        pts[5, j] = g2 - g0 + 2 * pts[6, j]
        pts[4, j] = g0 - 3 * pts[6, j] + 3 * pts[5, j] - g3


@njit(cache=True, inline="always")
def _norm(x, y):  # pragma: no cover - compiled
    """``|(x, y)|`` as :func:`numpy.linalg.norm` computes it."""
    return math.sqrt(x * x + y * y)


@njit(cache=True)
def _assess_kernel(start, goal, T, basis, weights, L, derivs, cost, lean):  # pragma: no cover
    """Cost (:func:`trajectory_cost`) and peak lean ``max_t |L a(t)|`` (B, nT) of the
    candidate durations ``T`` (B, nT), NaN written as +inf; the sampled derivatives go to
    ``derivs`` (B, nT, ns, 4, 2) unless it is empty. ``basis`` (ns, 4, 8) maps control points
    to derivatives in ``s``; ``weights`` (ns,) are the quadrature weights on [0, 1].

    One candidate at a time, so nothing of size (B, nT, ns) is made unless asked for."""
    record = derivs.shape[0] > 0
    pts, d, inv = np.empty((8, 2)), np.empty((4, 2)), np.empty(4)
    for b in range(T.shape[0]):
        for c in range(T.shape[1]):
            t = T[b, c]
            _points_into(start[b], goal[b], t, pts)
            for k in range(4):
                inv[k] = t ** -float(k)
            total, peak = 0.0, 0.0
            for n in range(basis.shape[0]):
                for k in range(4):
                    for j in range(2):
                        acc = 0.0
                        for i in range(8):
                            acc += basis[n, k, i] * pts[i, j]
                        d[k, j] = acc * inv[k]
                        if record:
                            derivs[b, c, n, k, j] = d[k, j]
                err = _norm(d[0, 0] - goal[b, 0, 0], d[0, 1] - goal[b, 0, 1])
                rates = _norm(d[1, 0], d[1, 1]) + _norm(d[2, 0], d[2, 1]) + _norm(d[3, 0], d[3, 1])
                total += weights[n] * (err + rates)
                tilt = _norm(
                    L[b, 0, 0] * d[2, 0] + L[b, 0, 1] * d[2, 1],
                    L[b, 1, 0] * d[2, 0] + L[b, 1, 1] * d[2, 1],
                )
                # NaN propagates, as numpy's max does.
                peak = tilt if (tilt > peak or math.isnan(tilt)) else peak
            total *= t
            cost[b, c] = math.inf if math.isnan(total) else total
            lean[b, c] = math.inf if math.isnan(peak) else peak


def _assess(
    start: np.ndarray,
    goal: np.ndarray,
    T: np.ndarray,
    L: np.ndarray,
    samples: int,
    constraint: Constraint | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cost, peak lean and violation (B, nT) of candidate durations ``T`` (B, nT), each
    NaN read as +inf (a NaN must never look better than a number)."""
    s = np.linspace(0.0, 1.0, samples)
    basis = np.ascontiguousarray(power_basis(s, 3) @ _TO_POWER)
    shape = T.shape if constraint is None else (*T.shape, samples, 4, 2)
    derivs = np.empty((0,) * 5 if constraint is None else shape)
    cost, lean = np.empty(T.shape), np.empty(T.shape)
    _assess_kernel(
        start, goal, np.ascontiguousarray(T), basis, _simpson_weights(samples), L, derivs,
        cost, lean,
    )  # fmt: skip
    if constraint is None:
        return cost, lean, np.zeros_like(lean)
    violation = np.broadcast_to(np.asarray(constraint(derivs), float), lean.shape)
    return cost, lean, np.where(np.isnan(violation), np.inf, violation)


def _pick(
    cost: np.ndarray, lean: np.ndarray, violation: np.ndarray, lean_limit: float
) -> tuple[np.ndarray, np.ndarray]:
    """Index (B,) of the best candidate of each row, and whether it is feasible.

    Tiers: feasible (by cost), then within the lean limit (by violation), then the rest (by
    lean); a stable sort leaves ties to the shortest duration.
    """
    within = lean <= lean_limit
    feasible = within & (violation == 0.0)
    tier = np.where(feasible, 0, np.where(within, 1, 2))
    key = np.where(feasible, cost, np.where(within, violation, lean))
    best = np.lexsort((key, tier), axis=-1)[:, 0]
    return best, feasible[np.arange(len(best)), best]


def plan_trajectories(
    start: np.ndarray,
    goal: np.ndarray,
    *,
    lean_of_acceleration: np.ndarray,
    lean_limit: float,
    constraint: Constraint | None = None,
    duration_range: tuple[float, float] = (0.3, 60.0),
    samples: int = 65,
    candidates: int = 64,
) -> tuple[BezierTrajectory, np.ndarray]:
    """Bezier trajectories from ``start`` to ``goal`` with the duration of least cost.

    The duration ``T`` minimizes :func:`trajectory_cost` subject to the planned lean
    ``|L a(t)|`` staying within ``lean_limit`` at every sampled time, where ``L`` maps ball
    acceleration to lean (the planner's ``K / r``), and to the optional ``constraint`` having
    no violation. The search is a geometric grid of ``candidates`` durations over
    ``duration_range``, refined once on 17 durations spanning one grid step either side of the
    best one, clipped to ``duration_range`` (every returned duration lies in it); it is
    deterministic and vectorized over the batch.

    Candidates are ranked lexicographically: those meeting both constraints (lean within the
    limit and zero violation) by cost; if there are none, those within the lean limit by
    violation (the plan strays least); if there are none of those either, all by peak lean. A
    NaN cost, lean or violation counts as ``+inf``, so it is never preferred to a number; ties
    go to the shorter duration.

    Parameters
    ----------
    start, goal : array (B, 4, 2)
        Boundary ``[position, velocity, acceleration, jerk]``.
    lean_of_acceleration : array (2, 2) or (B, 2, 2)
        ``L``: lean [rad] per ball acceleration [m/s^2].
    lean_limit : float
        [rad].
    constraint : Constraint, optional
        ``constraint(derivs)`` with ``derivs`` (B, nT, ns, 4, 2) sampled trajectories returns
        (B, nT) violations, 0 where a candidate is acceptable (e.g. stays in a domain).

    Returns
    -------
    (BezierTrajectory, feasible)
        ``feasible`` (B,) says whether the returned duration meets every constraint.
    """
    start, goal = (np.ascontiguousarray(a, dtype=float) for a in (start, goal))
    if start.ndim != 3 or start.shape[1:] != (4, 2) or goal.shape != start.shape:
        raise PlanningError(
            f"start and goal must have shape (B, 4, 2), got {start.shape}, {goal.shape}"
        )
    B = start.shape[0]
    L = np.ascontiguousarray(np.broadcast_to(np.asarray(lean_of_acceleration, float), (B, 2, 2)))

    def best(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _pick(*_assess(start, goal, T, L, samples, constraint), lean_limit)

    lo, hi = duration_range
    grid = np.geomspace(lo, hi, candidates)
    centre = grid[best(np.broadcast_to(grid, (B, candidates)))[0]]
    steps = ((hi / lo) ** (1.0 / (candidates - 1))) ** np.linspace(-1.0, 1.0, _FINE)
    fine = np.clip(centre[:, None] * steps[None, :], lo, hi)
    index, feasible = best(fine)
    T = fine[np.arange(B), index]
    return BezierTrajectory(control_points(start, goal, T), T), feasible
