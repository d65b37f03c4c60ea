r"""Balancing and tracking control (paper Sec. III-B, Fig. 2) and the compiled closed loop.

Per control step, in each vertical plane (x and y independently):

.. math::

    q_s^c &= \gamma_p (x - x^d) + \gamma_d (\dot x - \dot x^d)
        && \text{(tracking PD, Eq. 15)} \\
    q_s^d &= q_s^p + q_s^c, \qquad \dot q_s^d = \dot q_s^p \\
    \tau &= \beta_p (q_s - q_s^d) + \beta_i \textstyle\int (q_s - q_s^d)\,dt
        + \beta_d (\dot q_s - \dot q_s^d)  && \text{(balancing PID, Eq. 14)}

with the planned shape ``q_s^p = K xdd^d / r``, ``qd_s^p = K xddd^d / r`` of the optimal shape
planner (the external variable being the rolling angle ``x / r``). The tracking errors are
taken on the ball position (metres), so ``gamma`` is in rad/m; the compensation's rate is not
differentiated (it would need the ball's acceleration), so ``qd_s^d`` is the planned rate.
The torque is saturated at the robot's torque limit and held over the step (zero-order hold)
while the model is integrated by RK4.

:func:`control_torque` is one control step of one robot, the kernel the hybrid executor's
compiled loop (:mod:`ballbotnav.execution.loop`) runs; :func:`run_closed_loop` steps a batch
of robots with it, each with its own reference trajectory, for the tests and benchmarks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ballbotnav.control.bezier import BezierTrajectory, power_basis
from ballbotnav.dynamics.model import Ballbot, rk4_into

__all__ = [
    "ClosedLoopState",
    "Reference",
    "StepLog",
    "control_gains",
    "control_torque",
    "record_step",
    "run_closed_loop",
]


@dataclass(frozen=True)
class Reference:
    """Reference trajectories of a batch: the desired ball motion and its shape gain.

    ``coefficients`` (B, 8, 2) power basis of the Bezier curve in ``s = (t - start) /
    duration``; ``duration`` and ``start`` (B,) [s]; ``gain`` (B, 2, 2) the planner's ``K``
    mapping rolling acceleration [rad/s^2] to lean [rad].
    """

    coefficients: np.ndarray
    duration: np.ndarray
    start: np.ndarray
    gain: np.ndarray

    @classmethod
    def from_trajectory(
        cls, trajectory: BezierTrajectory, start: np.ndarray, gain: np.ndarray
    ) -> Reference:
        """The reference of Bezier trajectories starting at times ``start`` with gains ``K``."""
        B = len(trajectory)
        return cls(
            np.ascontiguousarray(trajectory.coefficients),
            np.ascontiguousarray(trajectory.duration, dtype=float),
            np.ascontiguousarray(np.broadcast_to(np.asarray(start, float), (B,))),
            np.ascontiguousarray(np.broadcast_to(np.asarray(gain, float), (B, 2, 2))),
        )

    @classmethod
    def hold(cls, positions: np.ndarray, gain: np.ndarray) -> Reference:
        """References that stay at ``positions`` (B, 2) at rest."""
        positions = np.atleast_2d(np.asarray(positions, float))
        B = positions.shape[0]
        coefficients = np.zeros((B, 8, 2))
        coefficients[:, 0] = positions
        return cls(
            coefficients,
            np.ones(B),
            np.zeros(B),
            np.ascontiguousarray(np.broadcast_to(np.asarray(gain, float), (B, 2, 2))),
        )

    def positions(self, s: np.ndarray) -> np.ndarray:
        """Desired ball positions (B, ns, 2) at the fractions ``s`` (ns,) of each duration."""
        return np.einsum(
            "sj,bjd->bsd", power_basis(np.asarray(s, float), 0)[:, 0], self.coefficients
        )

    def take(self, rows: np.ndarray) -> Reference:
        """The references of ``rows``, in that order."""
        return Reference(
            self.coefficients[rows], self.duration[rows], self.start[rows], self.gain[rows]
        )

    def replace_rows(self, rows: np.ndarray, other: Reference) -> Reference:
        """A copy with the references of ``rows`` taken from ``other`` (same length as rows)."""
        fields = [a.copy() for a in (self.coefficients, self.duration, self.start, self.gain)]
        for f, o in zip(
            fields, (other.coefficients, other.duration, other.start, other.gain), strict=True
        ):
            f[rows] = o
        return Reference(*fields)


@dataclass
class ClosedLoopState:
    """Mutable state of a batch of controlled robots: ``y = [q, qd]`` (B, 8), the balancing
    integrator (B, 2) and the time (B,) [s]."""

    y: np.ndarray
    integral: np.ndarray
    t: np.ndarray

    @classmethod
    def at_rest(
        cls, q: np.ndarray, qd: np.ndarray | None = None, t: float = 0.0
    ) -> ClosedLoopState:
        """Robots at configurations ``q`` (B, 4) with rates ``qd`` (zero by default)."""
        q = np.atleast_2d(np.asarray(q, float))
        qd = np.zeros_like(q) if qd is None else np.atleast_2d(np.asarray(qd, float))
        y = np.ascontiguousarray(np.concatenate([q, np.broadcast_to(qd, q.shape)], axis=1))
        return cls(y, np.zeros((len(y), 2)), np.full(len(y), float(t)))


@dataclass(frozen=True)
class StepLog:
    """What :func:`run_closed_loop` records per step (B, n, ...): the state at the start of the
    step ``y`` (8), the applied torque ``tau`` (2), the desired lean ``phi_des`` (2) and the
    desired ball position and velocity ``x_des`` (2) and ``v_des`` (2)."""

    y: np.ndarray
    tau: np.ndarray
    phi_des: np.ndarray
    x_des: np.ndarray
    v_des: np.ndarray


@njit(cache=True, inline="always")
def _reference(c, T, tr, d):  # pragma: no cover - compiled
    """Desired ball position, velocity, acceleration and jerk along axis ``d`` at ``tr`` s into
    the reference; past its duration the reference moves on at its final velocity."""
    s = min(max(tr / T, 0.0), 1.0)
    p = v = a = j = 0.0
    for k in range(7, -1, -1):
        p = p * s + c[k, d]
    for k in range(7, 0, -1):
        v = v * s + k * c[k, d]
    for k in range(7, 1, -1):
        a = a * s + k * (k - 1) * c[k, d]
    for k in range(7, 2, -1):
        j = j * s + k * (k - 1) * (k - 2) * c[k, d]
    v /= T
    if tr > T:
        return p + v * (tr - T), v, 0.0, 0.0
    return p, v, a / (T * T), j / (T * T * T)


@njit(cache=True, inline="always")
def _balance(
    r, gains, tau_limit, dt, y, noise, integ, K, d, x_d, v_d, acc, jerk
):  # pragma: no cover - compiled
    """Axis ``d``'s torque and desired lean (Eqs. 14-15); updates its integrator."""
    bp, bi, bd, gp, gd = gains[0], gains[1], gains[2], gains[3], gains[4]
    phi_p = (K[d, 0] * acc[0] + K[d, 1] * acc[1]) / r
    dphi_p = (K[d, 0] * jerk[0] + K[d, 1] * jerk[1]) / r
    # The controller sees the measured state: the true one plus sensor noise.
    th, ph = y[d] + noise[d], y[2 + d] + noise[2 + d]
    dth, dph = y[4 + d] + noise[4 + d], y[6 + d] + noise[6 + d]
    xb = r * (th + ph)
    vb = r * (dth + dph)
    phi_des = phi_p + gp * (xb - x_d) + gd * (vb - v_d)
    err = ph - phi_des
    integ[d] += err * dt
    u = bp * err + bi * integ[d] + bd * (dph - dphi_p)
    if tau_limit > 0.0:
        u = min(max(u, -tau_limit), tau_limit)
    return u, phi_des


@njit(cache=True, inline="always")
def control_torque(
    r, gains, tau_limit, dt, y, noise, integ, coef, T, tr, K
):  # pragma: no cover - compiled
    """One control step of one robot in state ``y`` (8,) measured with ``noise`` (8,), ``tr`` s
    into its reference ``(coef, T, K)`` (Eqs. 14-15); updates the balancing integrator
    ``integ`` (2,). Returns the step's signals in the layout of :class:`StepLog`: the torque
    (2), the desired lean (2), the desired ball position (2) and velocity (2)."""
    x0, v0, a0, j0 = _reference(coef, T, tr, 0)
    x1, v1, a1, j1 = _reference(coef, T, tr, 1)
    acc, jerk = (a0, a1), (j0, j1)
    tau0, phi0 = _balance(r, gains, tau_limit, dt, y, noise, integ, K, 0, x0, v0, acc, jerk)
    tau1, phi1 = _balance(r, gains, tau_limit, dt, y, noise, integ, K, 1, x1, v1, acc, jerk)
    return tau0, tau1, phi0, phi1, x0, x1, v0, v1


@njit(cache=True, inline="always")
def record_step(y, u, ly, lu):  # pragma: no cover - compiled
    """Write one step's state ``y`` to ``ly`` (8,) and its signals ``u`` (the 8 values
    :func:`control_torque` returns) to ``lu`` (8,)."""
    for i in range(8):
        ly[i] = y[i]
        lu[i] = u[i]


@njit(cache=True)
def _closed_loop(
    p, fr, gains, tau_limit, dt, y, integ, t, coef, dur, t0, K, force, noise, run, steps, ly, lu
):  # pragma: no cover - compiled
    record = ly.shape[1] > 0
    for n in range(y.shape[0]):
        if not run[n]:
            continue
        cur, z, ig, c, k, f = y[n], noise[n], integ[n], coef[n], K[n], force[n]
        for step in range(steps):
            u = control_torque(p[0], gains, tau_limit, dt, cur, z, ig, c, dur[n], t[n] - t0[n], k)
            if record:
                record_step(cur, u, ly[n, step], lu[n, step])
            rk4_into(p, fr, cur, (u[0], u[1]), f, dt, cur)
            t[n] += dt


def control_gains(bot: Ballbot) -> tuple[float, float, float, float, float]:
    """The controller gains ``(beta_p, beta_i, beta_d, gamma_p, gamma_d)`` of a robot."""
    g = bot.params.gains
    return tuple(float(v) for v in (g.balance_p, g.balance_i, g.balance_d, g.track_p, g.track_d))


def run_closed_loop(
    bot: Ballbot,
    state: ClosedLoopState,
    reference: Reference,
    steps: int,
    *,
    force: np.ndarray | None = None,
    noise: np.ndarray | None = None,
    mask: np.ndarray | None = None,
    record: bool = False,
    gains_of: Ballbot | None = None,
) -> StepLog | None:
    """Advance every robot of ``state`` (in place) by ``steps`` control steps, each tracking its
    reference with the PD tracking and PID balancing controllers (Eqs. 14-15).

    ``force`` (B, 4) are extra generalized forces held over the call (e.g. a push); ``noise``
    (B, 8) is added to the state the controllers measure (held over the call); robots where
    ``mask`` (B,) is false are left as they are. ``bot`` is the simulated robot; the
    controller's gains and limits are those of ``gains_of`` (default ``bot``), so a
    controller tuned for a nominal model can drive a perturbed one. With ``record`` the
    per-step signals are returned as a :class:`StepLog` (NaN for masked robots).
    """
    rp = (gains_of or bot).params
    B = state.y.shape[0]
    gains = control_gains(gains_of or bot)
    force = (
        np.zeros((B, 4))
        if force is None
        else np.ascontiguousarray(np.broadcast_to(force, (B, 4)), float)
    )
    n_log = steps if record else 0
    ly, lu = np.full((B, n_log, 8), np.nan), np.full((B, n_log, 8), np.nan)
    run = np.ones(B, dtype=bool) if mask is None else np.ascontiguousarray(mask, dtype=bool)
    noise = np.zeros((B, 8)) if noise is None else np.ascontiguousarray(noise, dtype=float)
    _closed_loop(
        bot.p,
        bot.friction,
        gains,
        rp.torque_limit or 0.0,
        rp.control_dt,
        state.y,
        state.integral,
        state.t,
        reference.coefficients,
        reference.duration,
        reference.start,
        reference.gain,
        force,
        noise,
        run,
        int(steps),
        ly,
        lu,
    )
    if not record:
        return None
    return StepLog(ly, lu[..., 0:2], lu[..., 2:4], lu[..., 4:6], lu[..., 6:8])
