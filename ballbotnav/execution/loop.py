"""The hybrid executor's compiled loop: every robot advanced until its next event.

One call of :func:`advance` steps the running robots of a batch, all at the same control
step, from step ``k0`` until ``k_stop`` or until the end of a step at which some robot
raised a :class:`~ballbotnav.execution.modes.Trigger` (or none is left running). Per robot
and step it applies the pushes and the sensor noise, computes the PD tracking and PID
balancing torques (Eqs. 14-15), integrates the model by RK4, records the step and then
concludes it (:func:`conclude`): the furthest domain of the path containing the measured
state, the outcomes (target, fall, divergence, collision with the exact obstacle geometry)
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
from ballbotnav.dynamics.model import push_force_into, rk4_into
from ballbotnav.geometry.domains import (
    gauge_kernel,
    in_goal_kernel,
    inside_domain,
    local_kernel,
    outer_and_goal,
)
from ballbotnav.geometry.obstacle_kernels import obstacle_distance

__all__ = [
    "MAX_RATE",
    "Limits",
    "Plant",
    "Recording",
    "Robots",
    "advance",
    "conclude",
    "furthest",
    "strays",
]

MAX_RATE = 1.0e3
"""Largest angular rate [rad/s] of a physical state: beyond it (100 m/s for a 0.1 m ball)
the integration has diverged."""

# The values of modes.Mode, Trigger and Outcome the compiled code uses.
_FOLLOWING, _RECOVERING, _WAITING, _DONE = 1, 2, 3, 4
_ENTERED, _STRAYED, _SETTLED = 1, 2, 3
_RUNNING, _REACHED, _FELL, _COLLISION, _DIVERGED = 0, 1, 3, 4, 6


class Plant(NamedTuple):
    """The simulated robot (``p``, ``fr``: its kernel vectors) under the nominal robot's
    controller (``gains``, ``tau_limit``, 0 for none) at ``rate`` [Hz]; ``push`` ``(r, l)``
    of the nominal model for the pushes' generalized forces and ``r`` for the external state."""

    p: NDArray[np.float64]
    fr: NDArray[np.float64]
    gains: NDArray[np.float64]
    tau_limit: float
    rate: float
    r: float
    l: float


class Limits(NamedTuple):
    """The run's tests: the fall lean [rad], the arrival speed [m/s], the target ``[x, y,
    tolerance]`` (tolerance < 0: none, the final goal set counts) and the robot's radius."""

    fall_lean: float
    reach_speed: float
    target: NDArray[np.float64]
    radius: float


class Robots(NamedTuple):
    """The batch's state (B robots), updated in place by the compiled loop and by Python.

    ``y`` (B, 8), ``integ`` (B, 2), ``t`` [s] and ``steps``; the reference ``coef`` (B, 8,
    2), ``dur``, ``t0``, ``K`` (B, 2, 2); the path ``paths`` (B, L) (indices into the
    domains, -1 past its end), ``active`` (position along it), ``dom`` (its domain),
    ``last`` (position of the final one); ``mode``, ``seen`` (G of the active policy
    reached), ``hold_until`` (end of station keeping), ``retry_at``; ``outcome``,
    ``end_time``, ``max_lean``; ``trigger`` and ``nxt`` (the position entered); the
    measured state ``meas`` (B, 8) and the measured and true external states ``ext``,
    ``true`` (B, 4) after the last step.
    """

    y: NDArray[np.float64]
    integ: NDArray[np.float64]
    t: NDArray[np.float64]
    steps: NDArray[np.int64]
    coef: NDArray[np.float64]
    dur: NDArray[np.float64]
    t0: NDArray[np.float64]
    K: NDArray[np.float64]
    paths: NDArray[np.int64]
    active: NDArray[np.int64]
    dom: NDArray[np.int64]
    last: NDArray[np.int64]
    mode: NDArray[np.int8]
    seen: NDArray[np.bool_]
    hold_until: NDArray[np.float64]
    retry_at: NDArray[np.float64]
    outcome: NDArray[np.int8]
    end_time: NDArray[np.float64]
    max_lean: NDArray[np.float64]
    trigger: NDArray[np.int8]
    nxt: NDArray[np.int64]
    meas: NDArray[np.float64]
    ext: NDArray[np.float64]
    true: NDArray[np.float64]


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
    plant, table, rob, lim, obstacles, pushes, noise, noise_k0, rec, k0, k_stop
):  # pragma: no cover - compiled
    """Advance the running robots from step ``k0``; the step at which to resume."""
    record = rec.y.shape[1] > 0
    work = (np.empty((4, 2)), np.empty(2), np.empty(2), np.empty(4), np.empty(8))
    for k in range(k0, k_stop):
        raised = False
        running = False
        for b in range(rob.y.shape[0]):
            if rob.outcome[b] != _RUNNING:
                continue
            running = True
            if record:
                rec.policy[b, k] = rob.dom[b] if rob.mode[b] == _FOLLOWING else -1
            _step(plant, rob, lim, pushes, noise[k - noise_k0, b], rec, k, b, record, work)
            if rob.outcome[b] == _RUNNING:
                raised |= conclude(table, rob, lim, obstacles, b, 0) != 0
        if not running:
            return k
        if raised:
            return k + 1
    return k_stop


@njit(cache=True, inline="always")
def _step(plant, rob, lim, pushes, noise, rec, k, b, record, work):  # pragma: no cover
    """One control step of robot b; a state that left the physical range ends it
    ``diverged`` at the state before the step."""
    ref, tau, phi_des, force, before = work
    y = rob.y[b]
    fx, fy = 0.0, 0.0
    for i in range(pushes.shape[1]):
        t, dur = pushes[b, i, 0], pushes[b, i, 3]
        if t <= rob.t[b] < t + dur:
            fx += pushes[b, i, 1]
            fy += pushes[b, i, 2]
    push_force_into(plant.r, plant.l, y, fx, fy, force)
    control_torque(
        plant.p[0], plant.gains, plant.tau_limit, 1.0 / plant.rate, y, noise, rob.integ[b],
        rob.coef[b], rob.dur[b], rob.t[b] - rob.t0[b], rob.K[b], ref, tau, phi_des,
    )  # fmt: skip
    if record:
        record_step(y, tau, phi_des, ref, rec.y[b, k], rec.u[b, k])
    before[:] = y
    rk4_into(plant.p, plant.fr, y, tau, force, 1.0 / plant.rate, y)
    lean = math.hypot(y[2], y[3])
    if not _physical(y, lean):
        y[:] = before
        rob.outcome[b], rob.end_time[b], rob.mode[b] = _DIVERGED, rob.t[b], _DONE
        return
    rob.steps[b] += 1
    # Time counts whole steps: no rounding error piles up over a long run.
    rob.t[b] = rob.steps[b] / plant.rate
    rob.max_lean[b] = max(rob.max_lean[b], lean)
    r = plant.r
    m = rob.meas[b]
    for i in range(8):
        m[i] = y[i] + noise[i]
    rob.true[b, 0], rob.true[b, 1] = r * (y[0] + y[2]), r * (y[1] + y[3])
    rob.true[b, 2], rob.true[b, 3] = r * (y[4] + y[6]), r * (y[5] + y[7])
    # Switching and replanning go by what the robot measures; outcomes by the truth.
    rob.ext[b, 0], rob.ext[b, 1] = r * (m[0] + m[2]), r * (m[1] + m[3])
    rob.ext[b, 2], rob.ext[b, 3] = r * (m[4] + m[6]), r * (m[5] + m[7])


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
def conclude(table, rob, lim, obstacles, b, phase):  # pragma: no cover - compiled
    """The tests at the end of robot b's step from ``phase`` on (0: switching, 1: outcomes
    and straying, 2: settling); sets and returns the first trigger raised (0 if none)."""
    x, y, vx, vy = rob.ext[b, 0], rob.ext[b, 1], rob.ext[b, 2], rob.ext[b, 3]
    mode = rob.mode[b]
    rob.trigger[b] = 0
    if phase <= 0 and mode == _FOLLOWING:
        nxt = furthest(table, rob, b, x, y, vx, vy)
        if nxt > rob.active[b]:
            rob.nxt[b] = nxt
            rob.trigger[b] = _ENTERED
            return _ENTERED
    tx, ty, tol = lim.target[0], lim.target[1], lim.target[2]
    true = rob.true[b]
    near = tol >= 0.0 and math.hypot(true[0] - tx, true[1] - ty) <= tol
    if phase <= 1:
        in_outer, in_goal = outer_and_goal(table, rob.dom[b], x, y, vx, vy)
        if _ended(table, rob, lim, obstacles, b, near):
            return 0
        rob.seen[b] |= in_goal
        finishing = rob.seen[b] and rob.active[b] == rob.last[b]
        astray = mode == _FOLLOWING and not (in_outer or in_goal or finishing)
        if astray and furthest(table, rob, b, x, y, vx, vy) < 0:
            rob.trigger[b] = _STRAYED
            return _STRAYED
    if (
        mode == _RECOVERING
        and math.hypot(vx, vy) < lim.reach_speed
        and rob.t[b] >= max(rob.hold_until[b], rob.retry_at[b])
        # Station keeping within the goal tolerance goes on until the robot is at rest.
        and not near
    ):
        rob.trigger[b] = _SETTLED
        return _SETTLED
    return 0


@njit(cache=True, inline="always")
def furthest(table, rob, b, x, y, vx, vy):  # pragma: no cover - compiled
    """The furthest position along robot b's path whose D contains the state, or -1."""
    best = -1
    for j in range(rob.paths.shape[1]):
        k = rob.paths[b, j]
        if k < 0:
            break
        if inside_domain(table, k, x, y, vx, vy):
            best = j
    return best


@njit(cache=True, inline="always")
def _ended(table, rob, lim, obstacles, b, near):  # pragma: no cover - compiled
    """Whether robot b's run ends here (reached, collision or fell, the later ones
    overriding), recording its outcome."""
    mode, true = rob.mode[b], rob.true[b]
    final = rob.active[b] == rob.last[b] and mode == _FOLLOWING
    if lim.target[2] >= 0.0:
        # Station keeping that ends at rest within the tolerance has arrived too: near the
        # tip of the final cone no domain may contain a robot that stopped slightly aside.
        slow = math.hypot(true[2], true[3]) < lim.reach_speed
        arrived = (final or mode in (_RECOVERING, _WAITING)) and near and slow
    else:
        _, goal = outer_and_goal(table, rob.dom[b], true[0], true[1], true[2], true[3])
        arrived = final and goal
    outcome = _REACHED if arrived else _RUNNING
    circles, edges, starts, velocity = obstacles
    gap = obstacle_distance(circles, edges, starts, velocity, true[0], true[1], rob.t[b])
    if gap < lim.radius:
        outcome = _COLLISION
    if math.hypot(rob.y[b, 2], rob.y[b, 3]) > lim.fall_lean:
        outcome = _FELL
    if outcome == _RUNNING:
        return False
    rob.outcome[b], rob.end_time[b], rob.mode[b] = outcome, rob.t[b], _DONE
    return True


@njit(cache=True)
def strays(table, new, derivs, margin, out):  # pragma: no cover - compiled
    """How far planned trajectories stray beyond D' less the plan margin before they reach
    G: ``derivs`` (B, nT, ns, >= 2, 2) sampled positions and velocities of robot b's nT
    candidates in domain ``new[b]``, the largest excess over the samples not in G (0 if
    none) written to ``out`` (B, nT); NaN if a sample is not finite."""
    for b in range(derivs.shape[0]):
        k = new[b]
        a, h, eps = table.semi_axes[k], table.cone_length[k], table.goal_set[k]
        limit = 1.0 + (1.0 - margin) * (table.outer_scale[k] - 1.0)
        for c in range(derivs.shape[1]):
            worst = 0.0
            for n in range(derivs.shape[2]):
                p, v = derivs[b, c, n, 0], derivs[b, c, n, 1]
                l0, l1, l2, l3 = local_kernel(table, k, p[0], p[1], v[0], v[1])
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
    k = rob.steps[b]
    ref, tau, phi_des = np.empty((4, 2)), np.empty(2), np.empty(2)
    y = rob.y[b]
    control_torque(
        plant.p[0], plant.gains, plant.tau_limit, 1.0 / plant.rate, y, np.zeros(8),
        rob.integ[b].copy(), rob.coef[b], rob.dur[b], rob.t[b] - rob.t0[b], rob.K[b], ref,
        tau, phi_des,
    )  # fmt: skip
    record_step(y, tau, phi_des, ref, rec.y[b, k], rec.u[b, k])
    rec.policy[b, k] = rec.policy[b, k - 1] if k > 0 else -1
