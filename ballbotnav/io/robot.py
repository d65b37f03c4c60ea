"""Robot files (YAML, ``schemas/robot.schema.json``): any subset of the default robot's
parameters (:class:`~ballbotnav.dynamics.params.RobotParams`).

The schema bounds every parameter to a physically sane range (docs/file-formats.md); the
semantic checks here refuse what the ranges alone let through: a lean limit of 90 degrees or
more, a robot whose controller does not balance it (the linearized closed loop about upright
has an unstable pole: every run would fall or diverge), and gains or friction that give the
closed loop a pole too fast for the fixed-step RK4 integrator at the control rate (a
simulation would diverge numerically, not fall).
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from typing import Any

import numpy as np

from ballbotnav.dynamics.params import ControllerGains, RobotParams
from ballbotnav.errors import InputError, Problem
from ballbotnav.io.files import load_document

__all__ = ["closed_loop_poles", "fastest_pole", "load_robot", "robot_from_document"]

_RK4_LIMIT = 2.785
"""RK4 is stable for a real ``lambda * dt`` down to about -2.785."""


def _closed_loop_matrix(params: RobotParams, plane: str) -> np.ndarray:
    """The planar model linearized about upright rest (with viscous drive friction when
    enabled) under the tracking PD (Eq. 15) and balancing PID (Eq. 14) of the controller,
    reference at rest: state ``[theta, phi, dtheta, dphi, integral of the lean error]``."""
    from ballbotnav.dynamics.model import PlanarBallbot  # numba: only once a file is valid

    bot = PlanarBallbot(params, plane)
    a, b = bot.linearization()
    alpha, beta, gamma = bot.constants
    g, r = params.gains, params.ball_radius
    if params.friction:
        minv = np.linalg.inv(
            np.array([[alpha, alpha + beta], [alpha + beta, alpha + gamma + 2 * beta]])
        )
        a[2:, 2] -= minv[:, 0] * params.viscous_friction
    # lean error e = phi - phi_des, phi_des = gp r (theta + phi) + gd r (dtheta + dphi)
    e = np.array([-g.track_p * r, 1 - g.track_p * r, -g.track_d * r, -g.track_d * r, 0.0])
    u = g.balance_p * e + np.array([0, 0, 0, g.balance_d, g.balance_i])
    closed = np.zeros((5, 5))
    closed[:4, :4] = a
    closed[:4, :] += b @ u[None, :]
    closed[4, :] = e
    return closed


def closed_loop_poles(params: RobotParams) -> np.ndarray:
    """The poles [rad/s] of the linearized closed loop of both planes (10, complex); all
    infinite when the parameters give no finite model."""
    poles = []
    with np.errstate(all="ignore"):
        for plane in ("xz", "yz"):
            try:
                matrix = _closed_loop_matrix(params, plane)
                if not np.isfinite(matrix).all():
                    return np.full(10, np.inf + 0j)
                poles.append(np.linalg.eigvals(matrix))
            except np.linalg.LinAlgError:  # a singular mass matrix: no model at all
                return np.full(10, np.inf + 0j)
    return np.concatenate(poles)


def fastest_pole(params: RobotParams) -> float:
    """The largest ``|lambda|`` [rad/s] over the closed-loop poles of both planes.

    RK4 with step ``dt`` follows a mode ``exp(lambda t)`` only while ``|lambda| dt`` stays
    below about 2.785 (its stability limit on the negative real axis; 2.83 on the imaginary
    one); past it the integration diverges where the robot would not, or a mode faster than
    a step is numerical noise.
    """
    worst = float(np.abs(closed_loop_poles(params)).max())
    return worst if math.isfinite(worst) else math.inf


def _gains(doc: dict[str, Any], base: ControllerGains) -> ControllerGains:
    gains_doc = doc.get("control", {}).get("gains", {})
    balance, tracking = gains_doc.get("balance", {}), gains_doc.get("tracking", {})
    return ControllerGains(
        balance_p=balance.get("p", base.balance_p),
        balance_i=balance.get("i", base.balance_i),
        balance_d=balance.get("d", base.balance_d),
        track_p=tracking.get("p", base.track_p),
        track_d=tracking.get("d", base.track_d),
    )


_GAIN_FIELDS = {
    "control.gains.balance.p": "balance_p",
    "control.gains.balance.i": "balance_i",
    "control.gains.balance.d": "balance_d",
    "control.gains.tracking.p": "track_p",
    "control.gains.tracking.d": "track_d",
}


def _changed_gains(doc: dict[str, Any]) -> dict[str, float]:
    """The gains and viscous friction the file sets, each as its (signed) ratio to the
    default."""
    gains = doc.get("control", {}).get("gains", {})
    default = ControllerGains()
    ratios = {}
    for field, name in _GAIN_FIELDS.items():
        group, key = field.split(".")[2:]
        if key in gains.get(group, {}):
            ratios[field] = gains[group][key] / getattr(default, name)
    if "friction" in doc and "viscous" in doc["friction"]:
        ratios["friction.viscous"] = doc["friction"]["viscous"] / RobotParams().viscous_friction
    return ratios


def _stiff_field(doc: dict[str, Any]) -> str:
    """The field to blame for an unstable integration: the given gain furthest from its
    default (relative), else the control rate."""
    ratios = {field: abs(ratio) for field, ratio in _changed_gains(doc).items()}
    if not ratios or ("rate" in doc.get("control", {}) and max(ratios.values()) <= 1):
        return "control.rate"
    return max(ratios, key=ratios.__getitem__)


def _with_default(params: RobotParams, field: str) -> RobotParams:
    """``params`` with one gain (or the viscous friction) back at its default."""
    if field == "friction.viscous":
        return replace(params, viscous_friction=RobotParams().viscous_friction)
    name = _GAIN_FIELDS[field]
    return replace(params, gains=replace(params.gains, **{name: getattr(ControllerGains(), name)}))


def _growth(poles: np.ndarray) -> float:
    """The rate [1/s] of the fastest growing closed-loop mode; 0 when none grows (real
    parts within rounding of zero count as none)."""
    growth = float(poles.real.max())
    return growth if growth > 1e-9 * float(np.abs(poles).max()) else 0.0


def _balances(params: RobotParams) -> bool:
    return _growth(closed_loop_poles(params)) == 0.0


def _unbalanced_field(doc: dict[str, Any], params: RobotParams) -> str:
    """The field to blame for a closed loop that does not balance: the changed gain whose
    default would balance the robot (the furthest from its default first; a flipped sign
    the furthest of all), else the changed gain furthest from its default, else the body
    or ball the file changes."""

    def distance(ratio: float) -> float:
        return abs(math.log(ratio)) if ratio > 0 else math.inf

    ratios = _changed_gains(doc)
    order = sorted(ratios, key=lambda field: -distance(ratios[field]))
    for field in order:
        if _balances(_with_default(params, field)):
            return field
    if order:
        return order[0]
    return next((f for f in ("body", "ball", "gravity") if f in doc), "control.gains")


def robot_from_document(doc: dict[str, Any], source: str = "<robot>") -> RobotParams:
    """Build parameters from a validated robot document; absent fields keep the defaults.

    Raises
    ------
    InputError
        When the lean limit is 90 degrees or more, when the controller does not balance the
        robot (an unstable closed-loop pole, :func:`closed_loop_poles`), or when RK4 at the
        control rate cannot integrate the closed loop (see :func:`fastest_pole`).
    """
    base = RobotParams.default()
    ball, body = doc.get("ball", {}), doc.get("body", {})
    friction, control = doc.get("friction", {}), doc.get("control", {})
    params = replace(
        base,
        ball_radius=ball.get("radius", base.ball_radius),
        ball_mass=ball.get("mass", base.ball_mass),
        ball_inertia=ball.get("inertia", base.ball_inertia),
        body_mass=body.get("mass", base.body_mass),
        body_inertia=tuple(body.get("inertia", base.body_inertia)),
        com_height=body.get("com_height", base.com_height),
        body_radius=body.get("radius", base.body_radius),
        gravity=doc.get("gravity", base.gravity),
        friction=friction.get("enabled", base.friction),
        viscous_friction=friction.get("viscous", base.viscous_friction),
        coulomb_friction=friction.get("coulomb", base.coulomb_friction),
        control_rate=control.get("rate", base.control_rate),
        torque_limit=control.get("torque_limit", base.torque_limit),
        lean_limit=math.radians(control.get("lean_limit_deg", math.degrees(base.lean_limit))),
        gains=_gains(doc, base.gains),
    )
    problems = []
    if params.lean_limit >= math.pi / 2:
        problems.append(Problem(source, "control.lean_limit_deg", "must be below 90"))
    poles = closed_loop_poles(params)
    pole = float(np.abs(poles).max())
    if not math.isfinite(pole):
        message = "these masses, inertias and lengths give no finite linearized model"
        problems.append(Problem(source, "body" if "body" in doc else "ball", message))
    elif not pole * params.control_dt <= _RK4_LIMIT:
        message = (
            f"the closed loop has a pole at {pole:.3g} rad/s, too fast for RK4 at"
            f" control.rate {params.control_rate:g} Hz (it needs a rate of at least"
            f" {pole / _RK4_LIMIT:.3g} Hz): lower the gains or the friction, or raise the rate"
        )
        problems.append(Problem(source, _stiff_field(doc), message))
    elif (growth := _growth(poles)) > 0.0:
        message = (
            f"the controller does not balance this robot: its closed loop about upright has an"
            f" unstable pole at +{growth:.3g} rad/s (a lean grows e-fold in {1 / growth:.2g} s)"
            ": retune control.gains for this body"
        )
        problems.append(Problem(source, _unbalanced_field(doc, params), message))
    if problems:
        raise InputError(problems)
    return params


def load_robot(path: str | os.PathLike[str] | None, role: str = "--robot") -> RobotParams:
    """Load a robot file, or the default robot when ``path`` is None; ``role`` names the
    argument in the message about an empty path.

    Raises
    ------
    InputError
        Every problem found, each naming the file and the field.
    """
    if path is None:
        return RobotParams.default()
    return robot_from_document(load_document(path, "robot", role), os.fspath(path))
