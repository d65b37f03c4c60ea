"""The domain shapes placement chooses from: the measured paper shape, scaled down.

The paper placement's flow shape (``maps/paper-policies.yaml``: h 1 m, ellipsoid ``[0.6, 0.4,
0.4, 0.45]``, outer_scale 1.75, goal set ``[0.08, 0.08]``, 0.35 m/s; stop policies a_du 0.6 and
outer_scale 2.0, start policies a_du 0.5) is measured to converge. A narrow place gets the same
shape scaled by k < 1: positions (h, a_u, a_v), velocity half-widths and the exit speed all by
k, so the lateral speed a lateral offset needs to be corrected still fits (``a_dv >= a_v`` per
metre and per m/s) and the braking distance shrinks with the domain. The goal set scales by k
too, so that a goal set lies as deep in the next domain at every scale (the prepares margin,
and a stop's goal set in the policy leaving it, do not depend on k); whether the smaller shapes
still converge is measured, not assumed (``--verify``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ballbotnav.geometry.policy_spec import POLICY_DEFAULTS, PolicySpec

__all__ = ["LEVELS", "ROLES", "Shape", "shape", "spec"]

LEVELS = (1.0, 0.85, 0.7, 0.6, 0.5, 0.42, 0.35, 0.3)
"""Scale factors k, largest first; level i is ``LEVELS[i]``."""

ROLES = {"flow": 0.4, "start": 0.5, "leave": 0.6, "stop": 0.6}
"""Along-axis velocity half-width a_du at k = 1 [m/s]: a flow policy between flow policies;
one that leaves from rest, which must hold a state a whole exit
speed below its goal velocity (from the start state itself, 0.5 as measured; after a stop,
from its whole goal set, 0.6); and a stop policy, which must brake from the exit speed."""

_PAPER = {"cone_length": 1.0, "a_u": 0.6, "a_v": 0.4, "a_dv": 0.45}
_GOAL_SET, _OUTER_SCALE = POLICY_DEFAULTS.goal_set, POLICY_DEFAULTS.outer_scale
"""The paper shape's goal set and outer scale are the built-in defaults (the goal set's
velocity half-width in proportion to its position half-width, scaled with the exit speed)."""
_STOP_OUTER_SCALE = 2.0
"""A stop brakes from the exit speed while an entering lean settles: with the flow shape's
1.75 the doorway's goal stop converged in 0.94 of leaning runs, with 2.0 (the bundled paper
stops') in all."""


@dataclass(frozen=True)
class Shape:
    """One domain shape: level ``level`` of :data:`LEVELS` in a role of :data:`ROLES`."""

    level: int
    role: str
    cone_length: float
    ellipsoid: tuple[float, float, float, float]
    speed: float
    outer_scale: float
    goal_set: tuple[float, float]

    @property
    def scale(self) -> float:
        """The factor k."""
        return LEVELS[self.level]

    @property
    def outer_half_width(self) -> float:
        """Half-width of the outer footprint, ``outer_scale * a_v`` [m]."""
        return self.outer_scale * self.ellipsoid[1]


def _r(value: float) -> float:
    return round(value, 3)


def shape(level: int, role: str, top_speed: float) -> Shape:
    """The shape of ``level`` in ``role``, the exit speed scaled from ``top_speed`` [m/s]."""
    k = LEVELS[level]
    eps = _r(_GOAL_SET[0] * k)
    return Shape(
        level=level,
        role=role,
        cone_length=_r(_PAPER["cone_length"] * k),
        ellipsoid=(
            _r(_PAPER["a_u"] * k),
            _r(_PAPER["a_v"] * k),
            _r(ROLES[role] * k * top_speed / 0.35),
            _r(_PAPER["a_dv"] * k * top_speed / 0.35),
        ),
        speed=0.0 if role == "stop" else _r(top_speed * k),
        outer_scale=_STOP_OUTER_SCALE if role == "stop" else _OUTER_SCALE,
        goal_set=(eps, _r(eps * (_GOAL_SET[1] / _GOAL_SET[0]) * top_speed / 0.35)),
    )


def spec(policy_id: str, tip: tuple[float, float], heading: float, form: Shape) -> PolicySpec:
    """The policy of ``form`` with its tip at ``tip`` [m], ``heading`` [rad].

    Positions are rounded to millimetres and headings to hundredths of a degree here, before
    any check, so that the policy checked is the policy written.
    """
    degrees = round(math.degrees(heading), 2)
    degrees = (degrees + 180.0) % 360.0 - 180.0 or 0.0
    return PolicySpec(
        id=policy_id,
        kind="stop" if form.role == "stop" else "flow",
        goal=(_r(tip[0]) + 0.0, _r(tip[1]) + 0.0),
        heading=round(degrees, 2),
        speed=form.speed,
        ellipsoid=form.ellipsoid,
        cone_length=form.cone_length,
        outer_scale=form.outer_scale,
        goal_set=form.goal_set,
    )
