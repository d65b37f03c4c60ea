r"""The ballbot's equations of motion (paper Sec. II) and a fixed-step integrator.

Conventions: ``q = [theta_x, theta_y, phi_x, phi_y]``; ``phi_x > 0`` tilts the body's top
toward +x (rotation about y, the x-z plane); ``theta_x`` is the ball's rotation relative to the
body in that plane, so the ball centre is ``x = r (theta_x + phi_x)``, ``y = r (theta_y +
phi_y)``; ``tau = [tau_x, tau_y]`` are the drive torques, the generalized forces on ``theta``.
The equations have the shape-accelerated form of Eq. 5,

.. math::

    M(q_s) \ddot q + h(q_s, \dot q_s) = [\tau, 0]^T, \qquad h = C(q, \dot q) \dot q + G(q),

with the 3D model derived symbolically by ``tools/derive_dynamics.py`` (a rigid body on a
rigid ball, no slip, no yaw). :class:`PlanarBallbot` is the planar model of IJRR 2014
(Eqs. 1-5), to which the 3D model reduces in each vertical plane.

Every function takes arrays with leading batch dimensions: ``q`` and ``qd`` of shape
``(..., 4)``, ``tau`` of shape ``(..., 2)``; one state and ten thousand run through the same
compiled kernels.

References
----------
U. Nagarajan, G. Kantor, R. Hollis, "The ballbot: an omnidirectional balancing mobile robot",
IJRR 33(6), 2014.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ballbotnav.dynamics import _generated as gen
from ballbotnav.dynamics.params import RobotParams

__all__ = [
    "Ballbot",
    "PlanarBallbot",
    "RobotParams",
    "ball_position",
    "ball_velocity",
    "external_state",
    "push_generalized_force",
    "upright_states",
]

_COULOMB_WIDTH = 0.05  # rad/s


def ball_position(q: np.ndarray, r: float) -> np.ndarray:
    """Ball-centre position ``r (theta + phi)`` [m], shape (..., 2)."""
    q = np.asarray(q, dtype=float)
    return r * (q[..., 0:2] + q[..., 2:4])


def ball_velocity(qd: np.ndarray, r: float) -> np.ndarray:
    """Ball-centre velocity ``r (dtheta + dphi)`` [m/s], shape (..., 2)."""
    return ball_position(qd, r)


def external_state(y: np.ndarray, r: float) -> np.ndarray:
    """Ball position and velocity ``[x, y, vx, vy]`` (..., 4) of robot states ``y`` (..., 8)."""
    return np.concatenate([ball_position(y[..., :4], r), ball_velocity(y[..., 4:], r)], axis=-1)


def upright_states(external: np.ndarray, r: float) -> np.ndarray:
    """Robot states (N, 8), upright and not rotating, at ball states ``[x, y, vx, vy]`` (N, 4):
    the inverse of :func:`external_state` for an upright body."""
    external = np.atleast_2d(np.asarray(external, float))
    y = np.zeros((external.shape[0], 8))
    y[:, 0:2] = external[:, 0:2] / r
    y[:, 4:6] = external[:, 2:4] / r
    return y


@njit(cache=True, inline="always")
def push_generalized_force(r, l, px, py, fx, fy):  # pragma: no cover - compiled
    """Generalized force (4-tuple) of a horizontal force ``(fx, fy)`` [N] on the body's centre
    of mass at lean ``(px, py)``: ``J(q)^T F`` (see :meth:`Ballbot.push_force`)."""
    cx, sx, cy, sy = math.cos(px), math.sin(px), math.cos(py), math.sin(py)
    return r * fx, r * fy, (r + l * cx * cy) * fx, -l * sx * sy * fx + (r + l * cy) * fy


@njit(cache=True)
def _mass(p, px, py, out):  # pragma: no cover - compiled
    m00, m01, m02, m03, m11, m12, m13, m22, m23, m33 = gen.mass_upper(p, px, py)
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = m00, m01, m02, m03
    out[1, 0], out[1, 1], out[1, 2], out[1, 3] = m01, m11, m12, m13
    out[2, 0], out[2, 1], out[2, 2], out[2, 3] = m02, m12, m22, m23
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = m03, m13, m23, m33


@njit(cache=True, inline="always")
def _drive_friction(fr, w):  # pragma: no cover - compiled
    """Viscous plus Coulomb friction torque opposing the relative rate ``w`` (fr = [on, b, c]).

    The Coulomb step is smoothed over 0.05 rad/s: a sharper step is too stiff for RK4 at the
    control step (its rate, about (c / width) (M^-1)_00, must stay well under 2.8 / dt).
    """
    if fr[0] == 0.0:
        return 0.0
    return fr[1] * w + fr[2] * math.tanh(w / _COULOMB_WIDTH)


@njit(cache=True, inline="always")
def _accel(p, fr, px, py, dtx, dty, dpx, dpy, t0, t1, f0, f1, f2, f3):  # pragma: no cover
    """Accelerations ``(ddtheta_x, ddtheta_y, ddphi_x, ddphi_y)`` of one state, as scalars.

    ``M qdd = b`` is solved by 2x2 blocks, ``M = [[A, B], [B^T, C]]`` (theta and phi): ``A^-1``
    by Cramer's rule, then the Schur complement ``S = C - B^T A^-1 B``. Exact for any
    symmetric positive definite M, and all in registers.
    """
    m00, m01, m02, m03, m11, m12, m13, m22, m23, m33 = gen.mass_upper(p, px, py)
    h0, h1, h2, h3 = gen.bias(p, px, py, dpx, dpy)
    b0 = t0 - _drive_friction(fr, dtx) + f0 - h0
    b1 = t1 - _drive_friction(fr, dty) + f1 - h1
    b2 = f2 - h2
    b3 = f3 - h3
    det_a = m00 * m11 - m01 * m01
    i00, i01, i11 = m11 / det_a, -m01 / det_a, m00 / det_a
    e02, e12 = i00 * m02 + i01 * m12, i01 * m02 + i11 * m12  # A^-1 B
    e03, e13 = i00 * m03 + i01 * m13, i01 * m03 + i11 * m13
    g0, g1 = i00 * b0 + i01 * b1, i01 * b0 + i11 * b1  # A^-1 b_theta
    s22 = m22 - (m02 * e02 + m12 * e12)
    s23 = m23 - (m02 * e03 + m12 * e13)
    s33 = m33 - (m03 * e03 + m13 * e13)
    c2 = b2 - (m02 * g0 + m12 * g1)
    c3 = b3 - (m03 * g0 + m13 * g1)
    det_s = s22 * s33 - s23 * s23
    a2 = (s33 * c2 - s23 * c3) / det_s
    a3 = (s22 * c3 - s23 * c2) / det_s
    return g0 - e02 * a2 - e03 * a3, g1 - e12 * a2 - e13 * a3, a2, a3


@njit(cache=True)
def accel_into(p, fr, y, tau, force, out):  # pragma: no cover - compiled
    """Accelerations (4,) of one state ``y = [q, qd]`` (8,) under drive torques ``tau`` (2,)
    and extra generalized forces ``force`` (4,), written to ``out``."""
    px, py, dtx, dty, dpx, dpy = y[2], y[3], y[4], y[5], y[6], y[7]
    out[0], out[1], out[2], out[3] = _accel(
        p, fr, px, py, dtx, dty, dpx, dpy, tau[0], tau[1], force[0], force[1], force[2], force[3]
    )


@njit(cache=True, inline="always")
def rk4_into(p, fr, y, tau, force, dt, out):  # pragma: no cover - compiled
    """One classical Runge-Kutta step of length ``dt`` with ``tau`` (2) and ``force`` (4) held
    constant (zero-order hold, as a digital controller applies them); ``out`` may be ``y``.
    Vectors may be arrays or tuples."""
    t0, t1, f0, f1, f2, f3 = tau[0], tau[1], force[0], force[1], force[2], force[3]
    q0, q1, q2, q3, v0, v1, v2, v3 = y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7]
    h = 0.5 * dt
    # k1..k4: the rates at the stage states (positions advance with the previous velocities).
    a0, a1, a2, a3 = _accel(p, fr, q2, q3, v0, v1, v2, v3, t0, t1, f0, f1, f2, f3)
    w0, w1, w2, w3 = v0 + h * a0, v1 + h * a1, v2 + h * a2, v3 + h * a3
    b0, b1, b2, b3 = _accel(p, fr, q2 + h * v2, q3 + h * v3, w0, w1, w2, w3, t0, t1, f0, f1, f2, f3)
    u0, u1, u2, u3 = v0 + h * b0, v1 + h * b1, v2 + h * b2, v3 + h * b3
    c0, c1, c2, c3 = _accel(p, fr, q2 + h * w2, q3 + h * w3, u0, u1, u2, u3, t0, t1, f0, f1, f2, f3)
    z0, z1, z2, z3 = v0 + dt * c0, v1 + dt * c1, v2 + dt * c2, v3 + dt * c3
    d0, d1, d2, d3 = _accel(
        p, fr, q2 + dt * u2, q3 + dt * u3, z0, z1, z2, z3, t0, t1, f0, f1, f2, f3
    )
    s = dt / 6.0
    out[0] = q0 + s * (v0 + 2.0 * w0 + 2.0 * u0 + z0)
    out[1] = q1 + s * (v1 + 2.0 * w1 + 2.0 * u1 + z1)
    out[2] = q2 + s * (v2 + 2.0 * w2 + 2.0 * u2 + z2)
    out[3] = q3 + s * (v3 + 2.0 * w3 + 2.0 * u3 + z3)
    out[4] = v0 + s * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
    out[5] = v1 + s * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
    out[6] = v2 + s * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
    out[7] = v3 + s * (a3 + 2.0 * b3 + 2.0 * c3 + d3)


@njit(cache=True)
def _batch_mass(p, q, out):  # pragma: no cover - compiled
    for n in range(q.shape[0]):
        _mass(p, q[n, 2], q[n, 3], out[n])


@njit(cache=True)
def _batch_bias(p, q, qd, out):  # pragma: no cover - compiled
    for n in range(q.shape[0]):
        out[n, 0], out[n, 1], out[n, 2], out[n, 3] = gen.bias(
            p, q[n, 2], q[n, 3], qd[n, 2], qd[n, 3]
        )


@njit(cache=True)
def _batch_accel(p, fr, y, tau, force, out):  # pragma: no cover - compiled
    for n in range(y.shape[0]):
        accel_into(p, fr, y[n], tau[n], force[n], out[n])


@njit(cache=True)
def _batch_rk4(p, fr, y, tau, force, dt, steps, out):  # pragma: no cover - compiled
    for n in range(y.shape[0]):
        for i in range(8):
            out[n, i] = y[n, i]
        for _ in range(steps):
            rk4_into(p, fr, out[n], tau[n], force[n], dt, out[n])


@njit(cache=True)
def _batch_energy(p, q, qd, out):  # pragma: no cover - compiled
    for n in range(q.shape[0]):
        ke, pe = gen.energy(p, q[n, 2], q[n, 3], qd[n, 0], qd[n, 1], qd[n, 2], qd[n, 3])
        out[n] = ke + pe


def _flat(a: np.ndarray, width: int, name: str) -> np.ndarray:
    """``a`` as a C-contiguous float array of shape (N, width)."""
    a = np.asarray(a, dtype=float)
    if a.shape[-1:] != (width,):
        raise ValueError(f"{name} must have shape (..., {width}), got {a.shape}")
    return np.ascontiguousarray(a.reshape(-1, width))


@dataclass(frozen=True)
class Ballbot:
    """The 3D ballbot model (paper Sec. II-B) of a robot with the given parameters.

    Examples
    --------
    >>> bot = Ballbot(RobotParams.default())
    >>> bot.mass_matrix(np.zeros(4)).shape
    (4, 4)
    """

    params: RobotParams

    @property
    def p(self) -> tuple[float, ...]:
        """Parameter vector ``(r, m_w, I_w, m_b, I_xx, I_yy, I_zz, l, g)`` of the kernels (a
        tuple: compiled code passes it without reference counting)."""
        rp = self.params
        return tuple(
            float(v)
            for v in (
                rp.ball_radius,
                rp.ball_mass,
                rp.ball_inertia,
                rp.body_mass,
                *rp.body_inertia,
                rp.com_height,
                rp.gravity,
            )
        )

    @property
    def friction(self) -> tuple[float, float, float]:
        """Friction vector ``(enabled, viscous, coulomb)`` of the kernels."""
        rp = self.params
        return float(rp.friction), float(rp.viscous_friction), float(rp.coulomb_friction)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """The inertia matrix M(q) of Eq. 2, shape (..., 4, 4); it depends on ``phi`` only."""
        qf = _flat(q, 4, "q")
        out = np.empty((qf.shape[0], 4, 4))
        _batch_mass(self.p, qf, out)
        return out.reshape(*np.shape(q)[:-1], 4, 4)

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The bias ``h(q, qd) = C(q, qd) qd + G(q)`` of Eq. 4, shape (..., 4) (no friction)."""
        qf, qdf = np.broadcast_arrays(np.asarray(q, float), np.asarray(qd, float))
        shape = qf.shape[:-1]
        qf, qdf = _flat(qf, 4, "q"), _flat(qdf, 4, "qd")
        out = np.empty((qf.shape[0], 4))
        _batch_bias(self.p, qf, qdf, out)
        return out.reshape(*shape, 4)

    def accelerations(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        tau: np.ndarray,
        force: np.ndarray | None = None,
    ) -> np.ndarray:
        """Accelerations ``qdd = M^-1 ([tau - f(dtheta), 0] + force - h)`` (Eq. 2 and 5).

        ``f`` is the optional drive friction; ``force`` (..., 4) are extra generalized forces
        (e.g. a push on the body), zero by default.
        """
        y, tau_b, force_b, shape = self._broadcast(q, qd, tau, force)
        out = np.empty((y.shape[0], 4))
        _batch_accel(self.p, self.friction, y, tau_b, force_b, out)
        return out.reshape(*shape, 4)

    def step(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        tau: np.ndarray,
        dt: float | None = None,
        *,
        steps: int = 1,
        force: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Integrate ``steps`` RK4 steps of ``dt`` (default: the control step) with the torques
        held constant; returns the new ``(q, qd)`` with the input's leading shape."""
        dt = self.params.control_dt if dt is None else float(dt)
        y, tau_b, force_b, shape = self._broadcast(q, qd, tau, force)
        out = np.empty_like(y)
        _batch_rk4(self.p, self.friction, y, tau_b, force_b, dt, int(steps), out)
        out = out.reshape(*shape, 8)
        return out[..., :4], out[..., 4:]

    def energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Total mechanical energy T + V [J], shape (...,) (V = 0 with the body's centre of mass
        at the ball centre's height)."""
        qf, qdf = np.broadcast_arrays(np.asarray(q, float), np.asarray(qd, float))
        shape = qf.shape[:-1]
        out = np.empty(int(np.prod(shape, dtype=int)))
        _batch_energy(self.p, _flat(qf, 4, "q"), _flat(qdf, 4, "qd"), out)
        return out.reshape(shape)

    def com_velocity(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Horizontal velocity (..., 2) [m/s] of the body's centre of mass, ``J(q) qd``."""
        return np.einsum("...ij,...j->...i", self._com_jacobian(q), np.asarray(qd, float))

    def push_force(self, q: np.ndarray, force: np.ndarray) -> np.ndarray:
        """Generalized force (..., 4) of a horizontal force ``force`` (..., 2) [N] on the body's
        centre of mass: ``J(q)^T F``, with J the Jacobian of its horizontal position."""
        return np.einsum("...ij,...i->...j", self._com_jacobian(q), np.asarray(force, float))

    def _com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian (..., 2, 4) of the centre of mass's horizontal position
        ``r (theta + phi) + l (sin phi_x cos phi_y, sin phi_y)`` (the body frame of
        ``tools/derive_dynamics.py``)."""
        q = np.asarray(q, float)
        r, l = self.params.ball_radius, self.params.com_height
        cx, sx, cy, sy = np.cos(q[..., 2]), np.sin(q[..., 2]), np.cos(q[..., 3]), np.sin(q[..., 3])
        jac = np.zeros((*q.shape[:-1], 2, 4))
        jac[..., 0, 0] = jac[..., 1, 1] = r
        jac[..., 0, 2] = r + l * cx * cy
        jac[..., 0, 3] = -l * sx * sy
        jac[..., 1, 3] = r + l * cy
        return jac

    def _broadcast(self, q, qd, tau, force):
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        tau = np.asarray(tau, float)
        force = np.zeros(4) if force is None else np.asarray(force, float)
        shape = np.broadcast_shapes(q.shape[:-1], qd.shape[:-1], tau.shape[:-1], force.shape[:-1])
        y = np.concatenate(
            [np.broadcast_to(q, (*shape, 4)), np.broadcast_to(qd, (*shape, 4))], axis=-1
        )
        return (
            _flat(y, 8, "state"),
            _flat(np.broadcast_to(tau, (*shape, 2)), 2, "tau"),
            _flat(np.broadcast_to(force, (*shape, 4)), 4, "force"),
            shape,
        )


@dataclass(frozen=True)
class PlanarBallbot:
    r"""The planar ballbot of IJRR 2014 (Eqs. 1-5) in one vertical plane.

    With ``q = [theta, phi]``,

    .. math::

        M = \begin{bmatrix} \alpha & \alpha + \beta\cos\phi \\
            \alpha + \beta\cos\phi & \alpha + \gamma + 2\beta\cos\phi \end{bmatrix},\quad
        C\dot q = \begin{bmatrix} -\beta\sin\phi\,\dot\phi^2 \\ -\beta\sin\phi\,\dot\phi^2
        \end{bmatrix},\quad
        G = \begin{bmatrix} 0 \\ -\beta g \sin\phi / r \end{bmatrix},

    ``alpha = I_w + (m_w + m_b) r^2``, ``beta = m_b r l``, ``gamma = I_b + m_b l^2``, where
    ``I_b`` is the body's pitch inertia for the x-z plane (``plane="xz"``) or its roll inertia
    for the y-z plane (``plane="yz"``).
    """

    params: RobotParams
    plane: str = "xz"

    @property
    def constants(self) -> tuple[float, float, float]:
        """``(alpha, beta, gamma)`` of IJRR 2014 Eq. 2."""
        rp = self.params
        r, l = rp.ball_radius, rp.com_height
        inertia = rp.body_inertia[1] if self.plane == "xz" else rp.body_inertia[0]
        alpha = rp.ball_inertia + (rp.ball_mass + rp.body_mass) * r**2
        return alpha, rp.body_mass * r * l, inertia + rp.body_mass * l**2

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), shape (..., 2, 2)."""
        alpha, beta, gamma = self.constants
        c = np.cos(np.asarray(q, float)[..., 1])
        m01 = alpha + beta * c
        return np.stack(
            [
                np.stack([np.full_like(c, alpha), m01], -1),
                np.stack([m01, alpha + gamma + 2 * beta * c], -1),
            ],
            -2,
        )

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``C(q, qd) qd + G(q)``, shape (..., 2)."""
        _, beta, _ = self.constants
        phi = np.asarray(q, float)[..., 1]
        dphi = np.asarray(qd, float)[..., 1]
        cor = -beta * np.sin(phi) * dphi**2
        grav = -beta * self.params.gravity * np.sin(phi) / self.params.ball_radius
        return np.stack([cor, cor + grav], -1)

    def linearization(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)`` of the model linearized about upright rest, state ``[theta, phi, dtheta,
        dphi]``, input ``tau`` (no friction)."""
        alpha, beta, gamma = self.constants
        m0 = np.array([[alpha, alpha + beta], [alpha + beta, alpha + gamma + 2 * beta]])
        stiffness = np.array(
            [[0.0, 0.0], [0.0, -beta * self.params.gravity / self.params.ball_radius]]
        )
        minv = np.linalg.inv(m0)
        a = np.zeros((4, 4))
        a[:2, 2:] = np.eye(2)
        a[2:, :2] = -minv @ stiffness
        b = np.zeros((4, 1))
        b[2:, 0] = minv @ np.array([1.0, 0.0])
        return a, b

    def unstable_pole(self) -> float:
        """Closed-form open-loop unstable pole ``sqrt(alpha beta g / (r (alpha gamma -
        beta^2)))`` [rad/s] of the linearization."""
        alpha, beta, gamma = self.constants
        rp = self.params
        return math.sqrt(alpha * beta * rp.gravity / (rp.ball_radius * (alpha * gamma - beta**2)))
