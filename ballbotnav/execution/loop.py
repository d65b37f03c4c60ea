"""The hybrid executor's compiled loop: every robot advanced until its next event.

One call of :func:`advance` steps the running robots of a batch, all at the same control
step, from step ``k0`` until ``k_stop`` or until the end of a step at which some robot
raised a :class:`~ballbotnav.execution.modes.Trigger` (or none is left running). Per robot
and step it applies the pushes and the sensor noise, computes the PD tracking and PID
balancing torques (Eqs. 14-15), integrates the model by RK4, records the step and then
concludes it (:func:`conclude`): the furthest domain of the path containing the measured
state, the outcomes (target, fall, divergence, collision with the walls and the obstacles)
and the stray and settled conditions of :mod:`ballbotnav.execution.modes`. Python handles
the triggers (planning, replanning) and resumes the conclusion where it stopped.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ballbotnav.control.controllers import control_torque, record_step
from ballbotnav.dynamics.model import push_generalized_force, rk4_into
from ballbotnav.execution.modes import Mode, Outcome, Trigger
from ballbotnav.geometry.domain_kernels import (
    gauge_kernel,
    in_goal_kernel,
    inside_domain,
    local_kernel,
    outer_and_goal,
)
from ballbotnav.geometry.obstacle_kernels import obstacle_distance

__all__ = [
    "MAX_RATE",
    "ROBOT",
    "Limits",
    "Plant",
    "Recording",
    "advance",
    "conclude",
    "final_row",
    "furthest",
    "robots",
    "strays",
]

MAX_RATE = 1.0e3
"""Largest angular rate [rad/s] of a physical state: beyond it (100 m/s for a 0.1 m ball)
the integration has diverged."""

# The members of modes.Mode, Trigger and Outcome the compiled code uses, as the plain ints
# numba freezes into it (module-level constants), taken from the enums.
_FOLLOWING, _RECOVERING, _WAITING, _DONE = (
    int(m) for m in (Mode.FOLLOWING, Mode.RECOVERING, Mode.WAITING, Mode.DONE)
)
_ENTERED, _STRAYED, _SETTLED, _WAYPOINT = (
    int(t) for t in (Trigger.ENTERED, Trigger.STRAYED, Trigger.SETTLED, Trigger.WAYPOINT)
)
_RUNNING, _REACHED, _FELL, _COLLISION, _DIVERGED = (
    int(o)
    for o in (Outcome.RUNNING, Outcome.REACHED, Outcome.FELL, Outcome.COLLISION, Outcome.DIVERGED)
)


ROBOT = np.dtype(
    [
        ("y", np.float64, (8,)),
        ("integ", np.float64, (2,)),
        ("t", np.float64),
        ("steps", np.int64),
        ("coef", np.float64, (8, 2)),
        ("dur", np.float64),
        ("t0", np.float64),
        ("K", np.float64, (2, 2)),
        ("active", np.int64),
        ("dom", np.int64),
        ("last", np.int64),
        ("mode", np.int8),
        ("seen", np.bool_),
        ("more", np.bool_),
        ("hold_until", np.float64),
        ("retry_at", np.float64),
        ("outcome", np.int8),
        ("end_time", np.float64),
        ("max_lean", np.float64),
        ("trigger", np.int8),
        ("nxt", np.int64),
        ("meas", np.float64, (8,)),
        ("ext", np.float64, (4,)),
        ("true", np.float64, (4,)),
        ("p", np.float64, (9,)),
        ("fr", np.float64, (3,)),
    ],
    align=True,
)
"""One robot of a batch, updated in place by the compiled loop and by Python.

``y`` (8) the state, ``integ`` (2) the balancing integrator, ``t`` [s] and ``steps``; the
reference ``coef`` (8, 2), ``dur``, ``t0``, ``K`` (2, 2); along its path (a row of the
batch's ``paths``, indices into the domains, -1 past its end) ``active`` (position), ``dom``
(its domain), ``last`` (position of the final one shown), ``more`` (a tour's path goes on
past it: a waypoint); ``mode``, ``seen`` (G of the active policy reached),
``hold_until`` (end of station keeping), ``retry_at``; ``outcome``,
``end_time``, ``max_lean``; ``trigger`` and ``nxt`` (the position entered); the measured
state ``meas`` (8) and the measured and true external states ``ext``, ``true`` (4) after the
last step; the simulated robot's kernel vectors ``p`` (9) and ``fr`` (3)
(:attr:`~ballbotnav.dynamics.model.Ballbot.p`, ``friction``: each robot has its own plant,
model error drawn per robot). The batch is an array of these records (a ``numpy.recarray``
in Python, so that ``rob.t`` is every robot's time): a record is a pointer into it, which
compiled code passes without the reference counting that each array argument costs."""


def robots(n: int) -> np.recarray:
    """A batch of ``n`` zeroed :data:`ROBOT` records."""
    return np.zeros(n, dtype=ROBOT).view(np.recarray)


class Plant(NamedTuple):
    """What every robot of a batch shares: the nominal robot's controller (``gains``,
    ``tau_limit``, 0 for none) at ``rate`` [Hz]; ``(r, l)`` of the nominal model for the
    pushes' generalized forces and ``r`` for the external state. The simulated robots
    (``p``, ``fr``) are each robot's record's. The vectors are tuples, passed without
    reference counting."""

    gains: tuple[float, ...]
    tau_limit: float
    rate: float
    r: float
    l: float


class Limits(NamedTuple):
    """The run's tests: the fall lean [rad], the arrival speed [m/s], the target ``(x, y,
    tolerance)`` (tolerance < 0: none, the final goal set counts) and the robot's radius."""

    fall_lean: float
    reach_speed: float
    target: tuple[float, float, float]
    radius: float


class Recording(NamedTuple):
    """Preallocated per-step signals: ``y`` and ``u`` (B, capacity, 8) in the layout of
    :func:`~ballbotnav.control.controllers.record_step`, ``policy`` (B, capacity) the active
    domain (-1 while station keeping or after the end). ``y`` has no columns (capacity 0
    rows are never written) when not recording."""

    y: NDArray[np.float64]
    u: NDArray[np.float64]
    policy: NDArray[np.int64]


@njit(cache=True)
def advance(
    plant, table, rob, paths, lim, obstacles, pushes, noise, noise_k0, rec, k0, k_stop
):  # pragma: no cover - compiled
    """Advance the running robots from step ``k0``; the step at which to resume."""
    record = rec.y.shape[1] > 0
    dt = 1.0 / plant.rate
    for k in range(k0, k_stop):
        raised = False
        running = False
        for b in range(rob.shape[0]):
            r = rob[b]
            if r.outcome != _RUNNING:
                continue
            running = True
            z = noise[k - noise_k0, b]
            u = control_torque(
                r.p[0], plant.gains, plant.tau_limit, dt, r.y, z, r.integ, r.coef, r.dur,
                r.t - r.t0, r.K,
            )  # fmt: skip
            if record:
                rec.policy[b, k] = r.dom if r.mode == _FOLLOWING else -1
                record_step(r.y, u, rec.y[b, k], rec.u[b, k])
            fx, fy = _push(pushes, b, r.t)
            _integrate(plant, r, z, u, fx, fy)
            if r.outcome == _RUNNING:
                raised |= conclude(table, paths, obstacles, lim, rob, b, 0) != 0
        if not running:
            return k
        if raised:
            return k + 1
    return k_stop


@njit(cache=True, inline="always")
def _push(pushes, b, t):  # pragma: no cover - compiled
    """The horizontal force [N] of robot b's pushes acting at time ``t``."""
    fx, fy = 0.0, 0.0
    for i in range(pushes.shape[1]):
        start, dur = pushes[b, i, 0], pushes[b, i, 3]
        if start <= t < start + dur:
            fx += pushes[b, i, 1]
            fy += pushes[b, i, 2]
    return fx, fy


@njit(cache=True, inline="always")
def _integrate(plant, r, z, u, fx, fy):  # pragma: no cover - compiled
    """Integrate robot record ``r`` over one control step under the torque of ``u`` and the
    push ``(fx, fy)``, then measure it with the noise ``z``; a state that left the physical
    range ends it ``diverged`` at the state before the step."""
    y, q, f = r.y, r.p, r.fr
    before = (y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7])
    force = push_generalized_force(plant.r, plant.l, y[2], y[3], fx, fy)
    # The robot's own plant, as tuples (registers, not arrays, in the kernels).
    p = (q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8])
    rk4_into(p, (f[0], f[1], f[2]), y, (u[0], u[1]), force, 1.0 / plant.rate, y)
    lean = math.hypot(y[2], y[3])
    if not _physical(y, lean):
        for i in range(8):
            y[i] = before[i]
        r.outcome, r.end_time, r.mode = _DIVERGED, r.t, _DONE
        return
    r.steps += 1
    # Time counts whole steps: no rounding error piles up over a long run.
    r.t = r.steps / plant.rate
    r.max_lean = max(r.max_lean, lean)
    m, a = r.meas, plant.r
    for i in range(8):
        m[i] = y[i] + z[i]
    r.true[0], r.true[1] = a * (y[0] + y[2]), a * (y[1] + y[3])
    r.true[2], r.true[3] = a * (y[4] + y[6]), a * (y[5] + y[7])
    # Switching and replanning go by what the robot measures; outcomes by the truth.
    r.ext[0], r.ext[1] = a * (m[0] + m[2]), a * (m[1] + m[3])
    r.ext[2], r.ext[3] = a * (m[4] + m[6]), a * (m[5] + m[7])


@njit(cache=True, inline="always")
def _physical(y, lean):  # pragma: no cover - compiled
    """Whether a state is one the model means: finite, leaning less than horizontal, its
    rates below :data:`MAX_RATE`."""
    for i in range(8):
        if not math.isfinite(y[i]):
            return False
    for i in range(4, 8):
        if abs(y[i]) > MAX_RATE:
            return False
    return lean < 0.5 * math.pi


@njit(cache=True, inline="always")
def conclude(table, paths, obstacles, lim, rob, b, phase):  # pragma: no cover - compiled
    """The tests at the end of robot b's step from ``phase`` on (0: switching, 1: outcomes
    and straying, 2: settling); sets and returns the first trigger raised (0 if none)."""
    r = rob[b]
    x, y, vx, vy = r.ext[0], r.ext[1], r.ext[2], r.ext[3]
    mode = r.mode
    r.trigger = 0
    if phase <= 0 and mode == _FOLLOWING:
        nxt = furthest(table, paths, b, x, y, vx, vy)
        if nxt > r.active:
            r.nxt = nxt
            r.trigger = _ENTERED
            return _ENTERED
    tx, ty, tol = lim.target
    true = r.true
    near = tol >= 0.0 and math.hypot(true[0] - tx, true[1] - ty) <= tol
    if phase <= 1:
        d = table[r.dom]
        in_outer, in_goal = outer_and_goal(d, x, y, vx, vy)
        gap = obstacle_distance(obstacles, true[0], true[1], r.t)
        if _ended(d, lim, r, near, gap):
            return 0
        r.seen |= in_goal
        finishing = r.seen and r.active == r.last
        if finishing and r.more and mode == _FOLLOWING:
            r.trigger = _WAYPOINT
            return _WAYPOINT
        astray = mode == _FOLLOWING and not (in_outer or in_goal or finishing)
        if astray and furthest(table, paths, b, x, y, vx, vy) < 0:
            r.trigger = _STRAYED
            return _STRAYED
    if (
        mode == _RECOVERING
        and math.hypot(vx, vy) < lim.reach_speed
        and r.t >= max(r.hold_until, r.retry_at)
        # Station keeping within the goal tolerance goes on until the robot is at rest.
        and not near
    ):
        r.trigger = _SETTLED
        return _SETTLED
    return 0


@njit(cache=True, inline="always")
def furthest(table, paths, b, x, y, vx, vy):  # pragma: no cover - compiled
    """The furthest position along robot b's path whose D contains the state, or -1."""
    best = -1
    for j in range(paths.shape[1]):
        k = paths[b, j]
        if k < 0:
            break
        if inside_domain(table[k], x, y, vx, vy):
            best = j
    return best


@njit(cache=True, inline="always")
def _ended(d, lim, r, near, gap):  # pragma: no cover - compiled
    """Whether robot record r's run ends here (reached, collision at obstacle distance
    ``gap`` or fell, the later ones overriding), recording its outcome; ``d`` is the record
    of its domain."""
    mode, true = r.mode, r.true
    final = r.active == r.last and mode == _FOLLOWING
    if lim.target[2] >= 0.0:
        # Station keeping that ends at rest within the tolerance has arrived too: near the
        # tip of the final cone no domain may contain a robot that stopped slightly aside.
        slow = math.hypot(true[2], true[3]) < lim.reach_speed
        arrived = (final or mode in (_RECOVERING, _WAITING)) and near and slow
    else:
        _, goal = outer_and_goal(d, true[0], true[1], true[2], true[3])
        arrived = final and goal
    outcome = _REACHED if arrived else _RUNNING
    if gap < lim.radius:
        outcome = _COLLISION
    if math.hypot(r.y[2], r.y[3]) > lim.fall_lean:
        outcome = _FELL
    if outcome == _RUNNING:
        return False
    r.outcome, r.end_time, r.mode = outcome, r.t, _DONE
    return True


@njit(cache=True)
def strays(table, new, derivs, margin, out):  # pragma: no cover - compiled
    """How far planned trajectories stray beyond D' less the plan margin before they reach
    G: ``derivs`` (B, nT, ns, >= 2, 2) sampled positions and velocities of robot b's nT
    candidates in domain ``new[b]``, the largest excess over the samples not in G (0 if
    none) written to ``out`` (B, nT); NaN if a sample is not finite."""
    for b in range(derivs.shape[0]):
        d = table[new[b]]
        a, h, eps = d.semi_axes, d.cone_length, d.goal_set
        limit = 1.0 + (1.0 - margin) * (d.outer_scale - 1.0)
        for c in range(derivs.shape[1]):
            worst = 0.0
            for n in range(derivs.shape[2]):
                p, v = derivs[b, c, n, 0], derivs[b, c, n, 1]
                l0, l1, l2, l3 = local_kernel(d, p[0], p[1], v[0], v[1])
                if in_goal_kernel(l0, l1, l2, l3, eps[0], eps[1]):
                    continue
                excess = gauge_kernel(l0, l1, l2, l3, a[0], a[1], a[2], a[3], h) - limit
                if math.isnan(excess):
                    worst = math.nan
                    break
                worst = max(worst, excess)
            out[b, c] = worst


@njit(cache=True)
def final_row(plant, rob, rec, b):  # pragma: no cover - compiled
    """Record robot b's final state as the row after its last step, with what the
    controller would command there (its integrator left as it is) and the last policy."""
    r = rob[b]
    k = r.steps
    u = control_torque(
        r.p[0], plant.gains, plant.tau_limit, 1.0 / plant.rate, r.y, np.zeros(8),
        r.integ.copy(), r.coef, r.dur, r.t - r.t0, r.K,
    )  # fmt: skip
    record_step(r.y, u, rec.y[b, k], rec.u[b, k])
    rec.policy[b, k] = rec.policy[b, k - 1] if k > 0 else -1
