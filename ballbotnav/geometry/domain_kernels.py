"""The domain tests of :mod:`ballbotnav.geometry.domains` compiled for one state at a time: what
the executor's loop, the prepares links and the batched gauge and goal-set tests run.

They live apart from the domains so that only code that runs them imports numba: a plan whose
screening and links come from the cache reads the domains and loads no compiler (numba's
import and start take about 0.6 s of a command's second). :func:`inside_kernel` is
:func:`~ballbotnav.geometry.domains.inside_formula` itself, compiled; numpy evaluates the same
function on arrays.
"""

from __future__ import annotations

import math

from numba import njit

from ballbotnav.geometry.domains import inside_formula

__all__ = [
    "gauge_kernel",
    "gauge_rows",
    "in_goal_kernel",
    "in_goal_rows",
    "inside_domain",
    "inside_kernel",
    "local_kernel",
    "outer_and_goal",
]

inside_kernel = njit(cache=True)(inside_formula)
"""Whether one local state lies in the ice-cream hypercone
(:func:`~ballbotnav.geometry.domains.inside_local`)."""


@njit(cache=True)
def gauge_kernel(l0, l1, l2, l3, a0, a1, a2, a3, h):  # pragma: no cover - compiled
    """The gauge of one local state (see :func:`~ballbotnav.geometry.domains.gauge_local`)."""
    e = -l0 - h
    q2 = (l1 / a1) * (l1 / a1) + (l2 / a2) * (l2 / a2) + (l3 / a3) * (l3 / a3)
    if e >= 0.0:
        return math.sqrt((e / a0) * (e / a0) + q2)
    return math.sqrt(q2) - e / h


@njit(cache=True)
def in_goal_kernel(l0, l1, l2, l3, eps_p, eps_v):  # pragma: no cover - compiled
    """Whether one local state lies in the goal-set box (see
    :func:`~ballbotnav.geometry.domains.in_goal_local`)."""
    return abs(l0) <= eps_p and abs(l1) <= eps_p and abs(l2) <= eps_v and abs(l3) <= eps_v


@njit(cache=True)
def gauge_rows(local, axes, h, out):  # pragma: no cover - compiled
    """``out[n]``: the gauge of local state n in the domain of row n."""
    for n in range(local.shape[0]):
        s, a = local[n], axes[n]
        out[n] = gauge_kernel(s[0], s[1], s[2], s[3], a[0], a[1], a[2], a[3], h[n])


@njit(cache=True)
def in_goal_rows(local, eps, out):  # pragma: no cover - compiled
    """``out[n]``: whether local state n lies in the goal set of row n."""
    for n in range(local.shape[0]):
        s = local[n]
        out[n] = in_goal_kernel(s[0], s[1], s[2], s[3], eps[n, 0], eps[n, 1])


@njit(cache=True, inline="always")
def local_kernel(d, x, y, vx, vy):  # pragma: no cover - compiled
    """One state ``(x, y, vx, vy)`` in the frame of the domain record ``d`` (see
    :func:`~ballbotnav.geometry.domains.to_local`)."""
    c, s = d.cos, d.sin
    dx, dy = x - d.goal_position[0], y - d.goal_position[1]
    dvx, dvy = vx - d.goal_velocity[0], vy - d.goal_velocity[1]
    return dx * c + dy * s, -dx * s + dy * c, dvx * c + dvy * s, -dvx * s + dvy * c


@njit(cache=True, inline="always")
def inside_domain(d, x, y, vx, vy):  # pragma: no cover - compiled
    """Whether one state lies in the inner domain D of the domain record ``d``."""
    l0, l1, l2, l3 = local_kernel(d, x, y, vx, vy)
    a = d.semi_axes
    return inside_kernel(l0, l1, l2, l3, a[0], a[1], a[2], a[3], d.cone_length)


@njit(cache=True, inline="always")
def outer_and_goal(d, x, y, vx, vy):  # pragma: no cover - compiled
    """Whether one state lies in D' and in G of the domain record ``d``."""
    l0, l1, l2, l3 = local_kernel(d, x, y, vx, vy)
    a, eps = d.semi_axes, d.goal_set
    limit = 1.0 + (d.outer_scale - 1.0)
    outer = gauge_kernel(l0, l1, l2, l3, a[0], a[1], a[2], a[3], d.cone_length) - limit <= 0.0
    return outer, in_goal_kernel(l0, l1, l2, l3, eps[0], eps[1])
