r"""The ballbot as a MuJoCo model: the independent engine the 3D model is checked against.

:func:`mjcf` writes the MJCF of the robot of a
:class:`~ballbotnav.dynamics.params.RobotParams`; the other functions convert between the
project's state ``(q, qd)`` and MuJoCo's ``(qpos, qvel)`` and give the drive torque to apply.
This module is test support (the independent engine of ``tests/``), not part of the runtime
pipeline; it only writes text and does array arithmetic, so it imports without MuJoCo (a
test-only dependency)::

    import mujoco
    model = mujoco.MjModel.from_xml_string(mjcf(params, 1e-4))

The model
---------
* The floor is a plane; the ball a sphere of radius ``r`` with its mass and inertia set
  explicitly. Contacts have ``condim=3`` (no slip, friction coefficient 2, far above the
  0.05 the test motions need), made nearly rigid (see :func:`mjcf`).
* The body's frame origin is the ball centre; its centre of mass is ``l`` above it along the
  body's z axis, with the roll/pitch/yaw inertia about the centre of mass. The ball hangs
  from the body on a ball joint at that origin, so body and ball share the centre and the
  ball turns freely relative to the body.
* ``yaw="free"`` (the default) puts the body on a free joint: it may tilt about the ball centre
  in both planes and also yaw, which the project's model forbids. ``yaw="held"`` carries it
  instead on slides in x, y, z and two hinges, about y (angle ``phi_x``) and then about the
  body's -x (``phi_y``), i.e. exactly ``R = R_y(phi_x) R_x(-phi_y)`` of the project's model:
  the same configuration space, with MuJoCo's own dynamics and rolling contact.
* The drive is a torque pair applied each step through ``xfrc_applied``: :func:`drive_torque`
  on the ball, its opposite on the body.

Why ``condim=3`` and not 4 or 6: the project's model assumes the ball does not spin about the
vertical. In MuJoCo, with ``condim=3``, it may. But for a sphere (isotropic inertia) that spin is
exactly decoupled from everything else: a spin about the vertical through the contact point
moves the contact point not at all, causes no gyroscopic torque and reaches the body through no
joint (the ball joint passes no torque). It changes nothing in ``q``; only the vertical part
of the drive torque spins the ball. Torsional friction (``condim=4``) would stop the spin too,
but as one more soft constraint in the elliptic cone of the tangential friction the rolling
relies on; the lean agrees with ``condim=3`` to 2e-6 either way. Rolling friction
(``condim=6``) would resist the rolling itself, which the model does not.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ballbotnav.dynamics.params import RobotParams

__all__ = [
    "BALL",
    "BODY",
    "body_yaw",
    "drive_torque",
    "mjcf",
    "mujoco_state",
    "state_from_mujoco",
]

BODY = "body"
"""Name of the robot's body (and of its free joint) in the MJCF."""
BALL = "ball"
"""Name of the ball's body (and of its ball joint) in the MJCF."""

Yaw = Literal["free", "held"]

_FRICTION = 2.0  # sliding friction coefficient of the ball on the floor


def mjcf(
    params: RobotParams, timestep: float, *, yaw: Yaw = "free", integrator: str = "RK4"
) -> str:
    """MJCF XML of the robot rolling on a floor.

    Parameters
    ----------
    params : RobotParams
        The robot (drive friction is not modelled: the drive is the applied torque alone).
    timestep : float
        MuJoCo's step [s].
    yaw : {"free", "held"}
        Body on a free joint, or on slides and the two lean hinges of the project's model (see
        the module docstring).
    integrator : str
        MuJoCo's integrator: ``"RK4"`` for comparisons; ``"Euler"``, ``"implicitfast"`` ...

    Returns
    -------
    str

    Notes
    -----
    Contacts are made nearly rigid because their softness enters the kinematics. The ball
    rolls about the contact point, so a ball sunk into the floor by ``d`` rolls with radius
    ``r - d``. And MuJoCo's soft friction lets the contact creep in proportion to ``1 - d_imp``
    (``d_imp`` the impedance). Hence ``solref = (2 timestep, 1)``, the stiffest time constant
    MuJoCo accepts without clamping it (critical damping), and an impedance of 0.99 to 0.999.
    The sinking scales with the time constant squared: the ball sinks 0.2 micrometres at a
    5e-4 s step and 3 at 2e-3 s (with MuJoCo's default contact, 2.7 mm).
    """
    if yaw not in ("free", "held"):
        raise ValueError(f"yaw must be 'free' or 'held', got {yaw!r}")
    if not timestep > 0:
        raise ValueError(f"timestep must be positive, got {timestep}")
    p = params
    ixx, iyy, izz = p.body_inertia
    iw = p.ball_inertia
    if yaw == "free":
        joints = f'<freejoint name="{BODY}"/>'
    else:
        joints = "\n".join(
            [
                '<joint name="x" type="slide" axis="1 0 0"/>',
                '      <joint name="y" type="slide" axis="0 1 0"/>',
                '      <joint name="z" type="slide" axis="0 0 1"/>',
                # MuJoCo applies a body's joints in order, each about the axis as turned by the
                # ones before: first R_y(phi_x), then R_x(-phi_y) about the tilted x axis.
                '      <joint name="phi_x" type="hinge" axis="0 1 0"/>',
                '      <joint name="phi_y" type="hinge" axis="-1 0 0"/>',
            ]
        )
    return f"""<mujoco model="ballbot">
  <option timestep="{timestep!r}" gravity="0 0 {-p.gravity!r}" integrator="{integrator}"
          cone="elliptic"/>
  <default>
    <geom condim="3" friction="{_FRICTION!r} 0 0" solref="{2 * timestep!r} 1"
          solimp="0.99 0.999 0.001"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1"/>
    <body name="{BODY}" pos="0 0 {p.ball_radius!r}">
      {joints}
      <inertial pos="0 0 {p.com_height!r}" mass="{p.body_mass!r}"
                diaginertia="{ixx!r} {iyy!r} {izz!r}"/>
      <body name="{BALL}">
        <joint name="{BALL}" type="ball"/>
        <inertial pos="0 0 0" mass="{p.ball_mass!r}" diaginertia="{iw!r} {iw!r} {iw!r}"/>
        <geom name="{BALL}" type="sphere" size="{p.ball_radius!r}"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def drive_torque(tau: np.ndarray, phi_x: np.ndarray) -> np.ndarray:
    r"""World-frame torque on the ball (its opposite on the body) equivalent to ``tau``.

    Parameters
    ----------
    tau : array (..., 2)
        The project's drive torques, generalized forces on ``theta`` [N m].
    phi_x : array (...)
        The body's lean in the x-z plane [rad].

    Returns
    -------
    array (..., 3)

    Notes
    -----
    A torque pair ``T`` on the ball and ``-T`` on the body has the generalized force
    ``Q_i = T . d(w_ball - w_body)/d(qd_i)``. In the project's model the ball turns at
    ``w_ball = (-(dtheta_y + dphi_y), dtheta_x + dphi_x, 0)`` and the body at
    ``w_body = dphi_x e_y - dphi_y R_y(phi_x) e_x``, so ``Q = (tau, 0, 0)`` requires

    .. math::

        T = \tau_x e_y - \tau_y \frac{e_x + R_y(\phi_x) e_x}{1 + \cos\phi_x}
          = (-\tau_y,\ \tau_x,\ \tau_y \tan(\phi_x / 2)):

    ``tau_x`` about the world y axis, and ``tau_y`` about the bisector of the world x axis and
    the body's pitched x axis. So ``tau_x > 0`` spins the ball toward +x and the body's top
    toward -x. The vertical part, second order in the lean, is what makes the generalized
    force on ``phi_y`` vanish when the body is pitched.
    """
    tau = np.asarray(tau, dtype=float)
    phi_x = np.asarray(phi_x, dtype=float)
    return np.stack([-tau[..., 1], tau[..., 0], tau[..., 1] * np.tan(phi_x / 2)], axis=-1)


def _lean_quaternion(phi_x: np.ndarray, phi_y: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) of ``R_y(phi_x) R_x(-phi_y)``, shape (..., 4)."""
    ca, sa = np.cos(phi_x / 2), np.sin(phi_x / 2)
    cb, sb = np.cos(-phi_y / 2), np.sin(-phi_y / 2)
    return np.stack([ca * cb, ca * sb, sa * cb, -sa * sb], axis=-1)


def _rotation(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (w, x, y, z)."""
    w, x, y, z = np.moveaxis(np.asarray(quat, dtype=float), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _body_rate(dphi_x, dphi_y, phi_y):
    """Body angular velocity in body axes, ``(-dphi_y, dphi_x cos phi_y, dphi_x sin phi_y)``."""
    return np.stack([-dphi_y, dphi_x * np.cos(phi_y), dphi_x * np.sin(phi_y)], axis=-1)


def mujoco_state(
    q: np.ndarray, qd: np.ndarray, params: RobotParams, *, yaw: Yaw = "free"
) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's ``(qpos, qvel)`` of the model of :func:`mjcf` in the project's state ``(q, qd)``.

    The ball touches the floor without sinking in and rolls without slip; its orientation is
    the body's (the project's model does not track it). Shapes (..., 4) in, (..., nq) and
    (..., nv) out: (11, 9) for ``yaw="free"``, (9, 8) for ``"held"``.
    """
    q, qd = np.broadcast_arrays(np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
    r = params.ball_radius
    px, py, dpx, dpy = q[..., 2], q[..., 3], qd[..., 2], qd[..., 3]
    pos = r * (q[..., 0:2] + q[..., 2:4])
    vel = r * (qd[..., 0:2] + qd[..., 2:4])
    zero = np.zeros_like(px)
    rot = _rotation(_lean_quaternion(px, py))
    w_body = _body_rate(dpx, dpy, py)
    w_ball = np.stack([-vel[..., 1] / r, vel[..., 0] / r, zero], axis=-1)
    # The ball joint's velocity is the ball's rate relative to the body in the ball's axes,
    # which are the body's at the identity relative orientation set here.
    w_rel = np.einsum("...ji,...j->...i", rot, w_ball) - w_body
    identity = np.stack([np.ones_like(px), zero, zero, zero], axis=-1)
    if yaw == "free":
        qpos = np.concatenate(
            [pos, np.full_like(px, r)[..., None], _lean_quaternion(px, py), identity], axis=-1
        )
        qvel = np.concatenate([vel, zero[..., None], w_body, w_rel], axis=-1)
    else:
        qpos = np.concatenate([pos, zero[..., None], q[..., 2:4], identity], axis=-1)
        qvel = np.concatenate([vel, zero[..., None], qd[..., 2:4], w_rel], axis=-1)
    return qpos, qvel


def state_from_mujoco(
    qpos: np.ndarray, qvel: np.ndarray, params: RobotParams, *, yaw: Yaw = "free"
) -> tuple[np.ndarray, np.ndarray]:
    """The project's ``(q, qd)`` of a MuJoCo state of the model of :func:`mjcf`.

    The lean comes from the body's z axis ``z_b = (sin phi_x cos phi_y, sin phi_y, cos phi_x cos
    phi_y)``, which a yaw of the free body leaves alone, so ``phi_x = atan2(z_bx, z_bz)`` and
    ``phi_y = asin(z_by)``; the lean rates from ``dz_b/dt = w x z_b``. The ball angles follow
    from the ball centre ``(x, y)``: ``theta = (x, y) / r - phi``. Shapes (..., nq), (..., nv)
    in, (..., 4) out.
    """
    qpos, qvel = np.asarray(qpos, dtype=float), np.asarray(qvel, dtype=float)
    r = params.ball_radius
    pos, vel = qpos[..., 0:2], qvel[..., 0:2]
    if yaw == "free":
        rot = _rotation(qpos[..., 3:7])
        z = rot[..., :, 2]
        zdot = np.cross(np.einsum("...ij,...j->...i", rot, qvel[..., 3:6]), z)
        h = np.hypot(z[..., 0], z[..., 2])
        phi = np.stack([np.arctan2(z[..., 0], z[..., 2]), np.arctan2(z[..., 1], h)], axis=-1)
        hdot = (z[..., 0] * zdot[..., 0] + z[..., 2] * zdot[..., 2]) / h
        dphi = np.stack(
            [
                (z[..., 2] * zdot[..., 0] - z[..., 0] * zdot[..., 2]) / h**2,
                h * zdot[..., 1] - z[..., 1] * hdot,
            ],
            axis=-1,
        )
    else:
        phi, dphi = qpos[..., 3:5], qvel[..., 3:5]
    q = np.concatenate([pos / r - phi, phi], axis=-1)
    qd = np.concatenate([vel / r - dphi, dphi], axis=-1)
    return q, qd


def body_yaw(qpos: np.ndarray) -> np.ndarray:
    """Yaw ``psi`` [rad] of the free body (``yaw="free"``), shape (...,): its orientation is
    ``R_y(phi_x) R_x(-phi_y) R_z(psi)``, and the project's model has ``psi = 0``."""
    rot = _rotation(np.asarray(qpos, dtype=float)[..., 3:7])
    return np.arctan2(rot[..., 1, 0], rot[..., 1, 1])
