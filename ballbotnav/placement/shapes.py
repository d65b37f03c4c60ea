"""The domain shapes placement chooses from: the measured paper shape, scaled down.

The paper placement's flow shape (``maps/paper-policies.yaml``: h 1 m, ellipsoid ``[0.6, 0.4,
0.4, 0.45]``, outer_scale 1.75, goal set ``[0.08, 0.08]``, 0.35 m/s; stop policies a_du 0.6 and
outer_scale 2.0, start policies a_du 0.5) is measured to converge. A narrow place gets the same
shape scaled by k < 1: positions (h, a_u, a_v), velocity half-widths and the exit speed all by
k, so the lateral speed a lateral offset needs to be corrected still fits (``a_dv >= a_v`` per
metre and per m/s) and the braking distance shrinks with the domain. The goal set scales by k
too, so that a goal set lies as deep in the next domain at every scale (the prepares margin,
and a stop's goal set in the policy leaving it, do not depend on k); whether the smaller shapes
still converge is measured, not assumed (``place`` verifies every policy it places).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ballbotnav.geometry.policy_spec import POLICY_DEFAULTS, PolicySpec

__all__ = [
    "END_LEVELS",
    "LEVELS",
    "ROLES",
    "WAY_LEVELS",
    "Shape",
    "role_levels",
    "shape",
    "spec",
]

WAY_LEVELS = (1.0, 0.85, 0.7, 0.6, 0.5, 0.42, 0.35, 0.3)
"""Scale factors k of the shapes placed anywhere, largest first."""

END_LEVELS = (0.25, 0.2, 0.15, 0.1)
"""Scale factors k of the end shapes, placed only near the start and the goal, where a robot
close to a wall must leave or arrive: round (a_u = a_v = 0.2 k), short (h = k) and with a
wider outer domain (:data:`END_OUTER_SCALE`). A flow policy must meet its goal set while the
lean it entered with settles, which takes a goal set of 2 cm (:data:`END_GOAL_SET`), and the
policy after it must hold that set: so flows take only k 0.2 of them, and the robot
hops from a start (or to a goal) closer to a wall in stop policies, which meet their goal set
at rest, however long the lean takes to settle (:func:`role_levels`). At k 0.1 a stop's outer
footprint reaches 0.08 m beside its axis and behind its cap's centre (where the robot rests
before it), and 0.3 m ahead of its tip (the outer cone is the inner one scaled about the
cap's centre)."""

LEVELS = WAY_LEVELS + END_LEVELS
"""Every scale factor; level i is ``LEVELS[i]``, the end shapes' after the way's."""


def role_levels(role: str) -> tuple[int, ...]:
    """The levels a shape of ``role`` may have: every level for a stop; for the flows the
    way's and k 0.2's, the one end shape whose goal set the way's shapes hold and that
    converges as often as they do (:data:`END_GOAL_SET`)."""
    if role == "stop":
        return tuple(range(len(LEVELS)))
    return (*range(len(WAY_LEVELS)), LEVELS.index(0.2))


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
WAY_MARGIN = 0.14
"""Least room D' leaves beside D of a flow shape, ``(outer_scale - 1) a_v`` [m]: the lean a
robot enters with moves it by centimetres whatever the shape's size, so the outer scale grows
above the paper's 1.75 below k 0.5 (1.83 at k 0.42, 2.17 at k 0.3). Measured with the
default lean box, 400 runs each: k 0.42 converged in 390 with 1.75 and 397 with 2.25, k 0.3 in
381 with 1.75 and 394 with 2.25."""

_END = {"a_u": 0.2, "a_v": 0.2}
END_OUTER_SCALE = 4.0
END_GOAL_SET = 0.02
"""The entering lean moves the ball by centimetres whatever the domain's size. Scaled as the
way's shapes, k 0.1 converged in 56-65 % of 200 leaning runs (a goal set of 8 mm, the outer
domain 1.75 times D). Round with an outer scale of 4, the stops converged in 400 of 400 at
every end scale with the way's goal set (0.08 k); the flows in 79-94 % with it, and with a
goal set of 2 cm in 396-397 of 400 at k 0.2 but 382-383 at k 0.25 (``tools/end_shapes.py``)."""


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
    def end(self) -> bool:
        """Whether this is an end shape (:data:`END_LEVELS`)."""
        return self.level >= len(WAY_LEVELS)

    @property
    def outer_half_width(self) -> float:
        """Half-width of the outer footprint, ``outer_scale * a_v`` [m]."""
        return self.outer_scale * self.ellipsoid[1]


def _r(value: float) -> float:
    return round(value, 3)


def shape(level: int, role: str, top_speed: float) -> Shape:
    """The shape of ``level`` in ``role``, the exit speed scaled from ``top_speed`` [m/s]."""
    k = LEVELS[level]
    end = level >= len(WAY_LEVELS)
    position = _END if end else _PAPER
    eps = _r(max(_GOAL_SET[0] * k, END_GOAL_SET if end and role != "stop" else 0.0))
    if end:
        outer = END_OUTER_SCALE
    elif role == "stop":
        outer = _STOP_OUTER_SCALE
    else:
        outer = _r(max(_OUTER_SCALE, 1.0 + WAY_MARGIN / (_PAPER["a_v"] * k)))
    return Shape(
        level=level,
        role=role,
        cone_length=_r(_PAPER["cone_length"] * k),
        ellipsoid=(
            _r(position["a_u"] * k),
            _r(position["a_v"] * k),
            _r(ROLES[role] * k * top_speed / 0.35),
            _r(_PAPER["a_dv"] * k * top_speed / 0.35),
        ),
        speed=0.0 if role == "stop" else _r(top_speed * k),
        outer_scale=outer,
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
