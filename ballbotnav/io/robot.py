"""Robot files (YAML, ``schemas/robot.schema.json``): any subset of the default robot's
parameters (:class:`~ballbotnav.dynamics.params.RobotParams`)."""

from __future__ import annotations

import math
import os
from dataclasses import replace
from typing import Any

from ballbotnav.dynamics.params import ControllerGains, RobotParams
from ballbotnav.errors import InputError, Problem
from ballbotnav.io.files import load_document

__all__ = ["load_robot", "robot_from_document"]


def robot_from_document(doc: dict[str, Any], source: str = "<robot>") -> RobotParams:
    """Build parameters from a validated robot document; absent fields keep the defaults."""
    base = RobotParams.default()
    ball, body = doc.get("ball", {}), doc.get("body", {})
    friction, control = doc.get("friction", {}), doc.get("control", {})
    gains_doc = control.get("gains", {})
    balance, tracking = gains_doc.get("balance", {}), gains_doc.get("tracking", {})
    g = base.gains
    gains = ControllerGains(
        balance_p=balance.get("p", g.balance_p),
        balance_i=balance.get("i", g.balance_i),
        balance_d=balance.get("d", g.balance_d),
        track_p=tracking.get("p", g.track_p),
        track_d=tracking.get("d", g.track_d),
    )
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
        gains=gains,
    )
    problems = []
    if params.lean_limit >= math.pi / 2:
        problems.append(Problem(source, "control.lean_limit_deg", "must be below 90"))
    if problems:
        raise InputError(problems)
    return params


def load_robot(path: str | os.PathLike[str] | None) -> RobotParams:
    """Load a robot file, or the default robot when ``path`` is None."""
    if path is None:
        return RobotParams.default()
    return robot_from_document(load_document(path, "robot"), str(path))
