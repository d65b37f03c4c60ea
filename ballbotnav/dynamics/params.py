"""Robot parameters: the physical constants, the controller gains and the planning limits.

:meth:`RobotParams.default` is the CMU ballbot (Nagarajan, Kantor & Hollis, "The ballbot: an
omnidirectional balancing mobile robot", IJRR 2014, Table I). A robot file (YAML, validated
by ``schemas/robot.schema.json``) overrides any subset of the defaults.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

__all__ = ["ControllerGains", "RobotParams"]


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the balancing PID (Eq. 14) and the tracking PD (Eq. 15), the same in x and y.

    ``balance_p, balance_i, balance_d`` are beta_p [N m/rad], beta_i [N m/(rad s)] and
    beta_d [N m s/rad] acting on the lean error ``q_s - q_s^d``; ``track_p, track_d`` are
    gamma_p [rad/m] and gamma_d [rad s/m] acting on the ball position and velocity error
    ``x - x^d``. Positive ``balance_*`` and negative ``track_*`` are stabilizing: a lean
    toward +x is corrected by driving the ball toward +x, and a ball that lags behind its
    reference is corrected by leaning toward it.

    The defaults come from an LQR design on the linearized planar model of the default robot
    (state weights 10, 1, 1, 0.1 on ball position, lean, ball velocity and lean rate, torque
    weight 1e-3), whose full-state feedback maps exactly onto this cascade, plus a small
    integral gain: closed-loop poles near -17, -3.3 +/- 1.4j, -1.9 and -0.04 rad/s. The
    closed-loop tests check them on the nonlinear 3D model.
    """

    balance_p: float = 500.0
    balance_i: float = 20.0
    balance_d: float = 160.0
    track_p: float = -0.2
    track_d: float = -0.22


@dataclass(frozen=True)
class RobotParams:
    """Physical and control parameters of a ballbot (SI units, radians).

    Attributes
    ----------
    ball_radius, ball_mass, ball_inertia
        r [m], m_w [kg], I_w [kg m^2] of the ball.
    body_mass, body_inertia, com_height
        m_b [kg]; (I_xx, I_yy, I_zz) [kg m^2] about the body's centre of mass (roll, pitch,
        yaw); l [m], the height of the body's centre of mass above the ball centre.
    body_radius
        Radius of the body's footprint used for collision checks [m].
    gravity
        g [m/s^2].
    friction, viscous_friction, coulomb_friction
        Drive friction on theta (viscous [N m s/rad], Coulomb [N m]); applied only when
        ``friction`` is true (off by default, as in the paper's simulations).
    control_rate
        Controller and integrator rate [Hz].
    torque_limit
        Saturation of each drive torque [N m], or None for none.
    lean_limit
        Largest lean the planners may ask for [rad].
    gains
        The controller gains.
    """

    ball_radius: float = 0.1058
    ball_mass: float = 2.44
    ball_inertia: float = 0.0174
    body_mass: float = 51.66
    body_inertia: tuple[float, float, float] = (12.59, 12.48, 0.66)
    com_height: float = 0.69
    body_radius: float = 0.185
    gravity: float = 9.81
    friction: bool = False
    viscous_friction: float = 3.68
    coulomb_friction: float = 3.82
    control_rate: float = 500.0
    torque_limit: float | None = None
    lean_limit: float = math.radians(5.0)
    gains: ControllerGains = field(default_factory=ControllerGains)

    @classmethod
    def default(cls) -> RobotParams:
        """The CMU ballbot of IJRR 2014, Table I, with the default gains."""
        return cls()

    @property
    def control_dt(self) -> float:
        """Control (and integration) step [s]."""
        return 1.0 / self.control_rate

    def to_document(self) -> dict[str, Any]:
        """The parameters in the robot-file layout (for summaries and round trips)."""
        g = self.gains
        return {
            "ball": {
                "radius": self.ball_radius,
                "mass": self.ball_mass,
                "inertia": self.ball_inertia,
            },
            "body": {
                "mass": self.body_mass,
                "inertia": list(self.body_inertia),
                "com_height": self.com_height,
                "radius": self.body_radius,
            },
            "gravity": self.gravity,
            "friction": {
                "enabled": self.friction,
                "viscous": self.viscous_friction,
                "coulomb": self.coulomb_friction,
            },
            "control": {
                "rate": self.control_rate,
                "torque_limit": self.torque_limit,
                "lean_limit_deg": math.degrees(self.lean_limit),
                "gains": {
                    "balance": {"p": g.balance_p, "i": g.balance_i, "d": g.balance_d},
                    "tracking": {"p": g.track_p, "d": g.track_d},
                },
            },
        }
