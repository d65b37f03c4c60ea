r"""The optimal shape trajectory planner (paper Sec. III-A, Eqs. 9-13).

The shape equations of Eq. 5 (the dynamic constraints, Eq. 7) tie the external acceleration
to the shape motion:

.. math::

    \ddot q_x = -M_{sx}(q_s)^{-1} \big( M_{ss}(q_s) \ddot q_s + h_s(q_s, \dot q_s) \big)
              = \Gamma(q_s, \dot q_s, \ddot q_s) \qquad \text{(Eq. 9)}.

A linear map ``K`` from the desired external acceleration to the shape, chosen by

.. math::

    K_{q_x} = \arg\min_K \big\lVert \Gamma(K \ddot q_x^d, K \dddot q_x^d, K q_x^{d(4)})
              - \ddot q_x^d \big\rVert_2^2 \qquad \text{(Eq. 11)},

gives the planned shape trajectories ``(q_s^p, qd_s^p, qdd_s^p) = K (qdd_x^d, qddd_x^d,
q_x^d(4))``. The least-squares search starts at ``K_hat = K_hat_qs^-1`` of Eq. 13, the
Jacobian linearization at the origin of the steady-lean map ``qdd_x = -M_sx^-1 G_s`` (Eq. 12).

The external trajectory comes from the Bezier planner as a ball position ``x(t)``, so the
planner takes as its external variable the ball's rolling angle ``psi = theta + phi = x / r``
(the ball angle in the world rather than relative to the body; M depends on neither). Its
constraint is Eq. 9 shifted by the shape acceleration, ``psi_dd = Gamma + qdd_s``. At rest in a
steady lean both coincide, so Eq. 12-13 and ``K_hat`` are the same in either variable.
"""

from __future__ import annotations

import logging

import numpy as np
from numba import njit

from ballbotnav.dynamics import _generated as gen
from ballbotnav.dynamics.model import Ballbot

__all__ = ["ShapePlanner"]

logger = logging.getLogger(__name__)

# Levenberg-Marquardt iterations of the Eq. 11 fit; it converges in 5 to 15.
_LM_ITERATIONS = 60


class ShapePlanner:
    """Shape trajectory planning for a ballbot model (batched over trajectories)."""

    def __init__(self, bot: Ballbot) -> None:
        self.bot = bot

    def gamma(self, qs: np.ndarray, qds: np.ndarray, qdds: np.ndarray) -> np.ndarray:
        """``Gamma(q_s, qd_s, qdd_s)`` of Eq. 9: the external (theta) acceleration (..., 2)."""
        qs, qds, qdds = np.broadcast_arrays(*(np.asarray(a, float) for a in (qs, qds, qdds)))
        flat = [np.ascontiguousarray(a.reshape(-1, 2)) for a in (qs, qds, qdds)]
        out = np.empty((len(flat[0]), 2))
        _gamma_rows(self.bot.p, *flat, out)
        return out.reshape(qs.shape)

    def rolling_acceleration(self, qs: np.ndarray, qds: np.ndarray, qdds: np.ndarray) -> np.ndarray:
        """``psi_dd = Gamma(q_s, qd_s, qdd_s) + qdd_s``, the rolling acceleration (..., 2)."""
        return self.gamma(qs, qds, qdds) + np.asarray(qdds, float)

    def k_hat(self, step: float = 1e-6) -> np.ndarray:
        """``K_hat_qx`` (2, 2) of Eq. 13: the inverse of the Jacobian at ``q_s = 0`` of the
        steady-lean acceleration ``-M_sx^-1 G_s`` (Eq. 12), by central differences."""
        eye = np.eye(2) * step
        zero = np.zeros((2, 2))
        k_qs = (self.gamma(eye, zero, zero) - self.gamma(-eye, zero, zero)).T / (2 * step)
        return np.linalg.inv(k_qs)

    def residual(
        self, K: np.ndarray, acc: np.ndarray, jerk: np.ndarray, snap: np.ndarray
    ) -> np.ndarray:
        """Eq. 11 residual ``psi_dd(K a, K j, K s) - a`` on sampled desired derivatives.

        ``K`` (B, 2, 2); ``acc, jerk, snap`` (B, nt, 2) of the rolling angle psi; returns
        (B, nt, 2).
        """
        Kt = np.swapaxes(K, -1, -2)
        qs, qds, qdds = (d @ Kt for d in (acc, jerk, snap))
        return self.rolling_acceleration(qs, qds, qdds) - acc

    def optimal_gain(
        self,
        acc: np.ndarray,
        jerk: np.ndarray,
        snap: np.ndarray,
        initial: np.ndarray | None = None,
    ) -> np.ndarray:
        """``K_qx`` of Eq. 11 for each trajectory of a batch, by nonlinear least squares.

        Parameters
        ----------
        acc, jerk, snap : array (B, nt, 2)
            Second to fourth derivatives of the desired rolling angle ``psi = x / r`` sampled
            over each trajectory [rad/s^k].
        initial : array (2, 2) or (B, 2, 2), optional
            Start of the search; ``K_hat`` (Eq. 13) by default.

        Returns
        -------
        array (B, 2, 2)

        Notes
        -----
        Each trajectory is its own small problem (four unknowns), solved by Levenberg-Marquardt
        with a damping per trajectory, all trajectories at once: one trust region shared by
        the batch (a single stacked ``least_squares`` problem) converges far more slowly.
        Parameters are scaled by ``K_hat``; the Jacobian is by forward differences. A
        trajectory is finished once an accepted step lowers its cost by at most a relative
        1e-10, or once a step ``dx`` in the scaled parameters ``x`` has
        ``max |dx| <= 1e-8 (1 + max |x|)``; from then on its ``x`` is left unchanged, so its
        ``K`` does not depend on the rest of the batch. Trajectories not finished within
        ``_LM_ITERATIONS`` iterations return their last accepted ``K`` and a warning is logged.
        Where the trajectory leaves part of ``K`` undetermined (a straight line excites one
        direction only), a vanishing penalty (weight 1e-3 of the acceleration's norm) picks the
        minimizer nearest ``initial``.
        """
        acc, jerk, snap = (np.asarray(a, float) for a in (acc, jerk, snap))
        B = acc.shape[0]
        k0 = self.k_hat() if initial is None else np.asarray(initial, float)
        scale = float(np.abs(self.k_hat()).max())
        x0 = np.broadcast_to(k0, (B, 2, 2)).reshape(B, 4) / scale
        weight = 1e-3 * np.linalg.norm(acc.reshape(B, -1), axis=1)[:, None]
        fit = _Fit(self, acc, jerk, snap, x0, weight, scale)
        rows = np.arange(B)
        # Finished rows are frozen (and no longer evaluated), so each trajectory's K is
        # what it would be fitted alone.
        for _ in range(_LM_ITERATIONS):
            rows = rows[~fit.step(rows)]
            if not rows.size:
                break
        if rows.size:
            logger.warning(
                "Eq. 11 fit: %d of %d trajectories not converged after %d Levenberg-Marquardt "
                "iterations",
                rows.size,
                B,
                _LM_ITERATIONS,
            )
        return fit.x.reshape(B, 2, 2) * scale

    @staticmethod
    def plan(
        K: np.ndarray, acc: np.ndarray, jerk: np.ndarray, snap: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """Planned shape trajectories ``(q_s^p, qd_s^p, qdd_s^p) = K (acc, jerk, snap)``."""
        return tuple(np.einsum("...ij,...tj->...ti", K, d) for d in (acc, jerk, snap))


@njit(cache=True)
def _gamma_rows(p, qs, qds, qdds, out):  # pragma: no cover - compiled
    """Eq. 9 at each row of ``qs, qds, qdds`` (N, 2): ``-M_sx^-1 (M_ss qdd_s + h_s)`` from the
    shape rows of Eq. 5, the 2 x 2 system solved in closed form (a batched LAPACK solve of
    so small a system cost four times the rows themselves)."""
    for n in range(qs.shape[0]):
        px, py = qs[n, 0], qs[n, 1]
        _, _, m02, m03, _, m12, m13, m22, m23, m33 = gen.mass_upper(p, px, py)
        _, _, h2, h3 = gen.bias(p, px, py, qds[n, 0], qds[n, 1])
        r0 = m22 * qdds[n, 0] + m23 * qdds[n, 1] + h2
        r1 = m23 * qdds[n, 0] + m33 * qdds[n, 1] + h3
        # M_sx = [[m02, m12], [m03, m13]]: the shape rows' coupling to the external angles.
        det = m02 * m13 - m12 * m03
        out[n, 0] = -(m13 * r0 - m12 * r1) / det
        out[n, 1] = -(m02 * r1 - m03 * r0) / det


class _Fit:
    """State of the batched Levenberg-Marquardt fit of Eq. 11 (see
    :meth:`ShapePlanner.optimal_gain`): scaled gains ``x`` (B, 4), residuals, costs and
    dampings per trajectory."""

    STEP = 1e-7  # forward-difference step of the Jacobian, in the scaled parameters

    def __init__(self, planner, acc, jerk, snap, x0, weight, scale) -> None:
        self.planner, self.acc, self.jerk, self.snap = planner, acc, jerk, snap
        self.x0, self.weight, self.scale = x0, weight, scale
        self.x = x0.copy()
        self.res = self.residual(np.arange(len(x0)), self.x)
        self.cost = np.einsum("bm,bm->b", self.res, self.res)
        self.damping = np.full(len(x0), 1e-3)

    def residual(self, rows: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Stacked fit residual and penalty (n, 2 nt + 4) of trajectories ``rows`` at ``x``."""
        K = x.reshape(-1, 2, 2) * self.scale
        fit = self.planner.residual(K, self.acc[rows], self.jerk[rows], self.snap[rows])
        penalty = self.weight[rows] * (x - self.x0[rows])
        return np.concatenate([fit.reshape(len(rows), -1), penalty], axis=1)

    def step(self, rows: np.ndarray) -> np.ndarray:
        """One damped Gauss-Newton step of trajectories ``rows``, accepted where it lowers
        the cost; returns which of them have converged."""
        x, res, cost, damping = self.x[rows], self.res[rows], self.cost[rows], self.damping[rows]
        n = len(rows)
        # The four Jacobian probes of every row in one evaluation.
        probes = (x[None] + self.STEP * np.eye(4)[:, None, :]).reshape(4 * n, 4)
        diff = (self.residual(np.tile(rows, 4), probes).reshape(4, n, -1) - res) / self.STEP
        jac = np.ascontiguousarray(np.moveaxis(diff, 0, -1))
        normal = np.einsum("bmi,bmj->bij", jac, jac)
        grad = np.einsum("bmi,bm->bi", jac, res)
        diag = np.einsum("bii->bi", normal)
        damped = normal + (damping[:, None] * diag + 1e-15)[..., None] * np.eye(4)
        delta = -np.linalg.solve(damped, grad[..., None])[..., 0]
        trial = x + delta
        trial_res = self.residual(rows, trial)
        trial_cost = np.einsum("bm,bm->b", trial_res, trial_res)
        better = trial_cost < cost
        x = np.where(better[:, None], trial, x)
        self.x[rows], self.res[rows] = x, np.where(better[:, None], trial_res, res)
        self.cost[rows] = np.where(better, trial_cost, cost)
        self.damping[rows] = np.where(better, damping / 3.0, damping * 4.0)
        converged = better & (cost - trial_cost <= 1e-10 * cost)
        small = np.abs(delta).max(axis=1) <= 1e-8 * (1.0 + np.abs(x).max(axis=1))
        return converged | small
