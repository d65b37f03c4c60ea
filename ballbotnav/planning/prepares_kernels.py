"""The prepares test compiled (:func:`ballbotnav.planning.prepares.prepares_links`): for every
pair of goals near enough, whether the goal set of one lies in the inner domain of the other.
Apart from :mod:`~ballbotnav.planning.prepares` so that a plan whose links come from the cache
loads no compiler."""

from __future__ import annotations

import numpy as np
from numba import njit

from ballbotnav.geometry.domain_kernels import inside_kernel

__all__ = ["in_frame", "links_kernel", "prepares_kernel"]


@njit(cache=True, inline="always")
def in_frame(x, y, vx, vy, d, gp, gv, cos, sin, axes, h):  # pragma: no cover - compiled
    """Whether the state ``(x, y, vx, vy)`` lies in D(d), computed as
    :func:`~ballbotnav.geometry.domains.to_local` and ``inside_local`` compute it."""
    dp0, dp1 = x - gp[d, 0], y - gp[d, 1]
    dv0, dv1 = vx - gv[d, 0], vy - gv[d, 1]
    c, s = cos[d], sin[d]
    l0 = dp0 * c + dp1 * s
    l1 = -dp0 * s + dp1 * c
    l2 = dv0 * c + dv1 * s
    l3 = -dv0 * s + dv1 * c
    a = axes[d]
    return inside_kernel(l0, l1, l2, l3, a[0], a[1], a[2], a[3], h[d])


@njit(cache=True)
def prepares_kernel(i, j, gp, gv, cos, sin, axes, h, eps):  # pragma: no cover - compiled
    """``G(i) ⊂ D(j)``: the tip state of i in D(j) (cheap, and it rejects most pairs), then
    the 16 corners of G(i), each as :func:`~ballbotnav.geometry.domains.goal_set_corners`
    computes it."""
    if not in_frame(gp[i, 0], gp[i, 1], gv[i, 0], gv[i, 1], j, gp, gv, cos, sin, axes, h):
        return False
    ci, si = cos[i], sin[i]
    for su in (-1.0, 1.0):
        u0 = su * eps[i, 0]
        for sw in (-1.0, 1.0):
            u1 = sw * eps[i, 0]
            x = gp[i, 0] + u0 * ci - u1 * si
            y = gp[i, 1] + u0 * si + u1 * ci
            for svu in (-1.0, 1.0):
                u2 = svu * eps[i, 1]
                for svw in (-1.0, 1.0):
                    u3 = svw * eps[i, 1]
                    vx = gv[i, 0] + u2 * ci - u3 * si
                    vy = gv[i, 1] + u2 * si + u3 * ci
                    if not in_frame(x, y, vx, vy, j, gp, gv, cos, sin, axes, h):
                        return False
    return True


@njit(cache=True)
def links_kernel(cx, cy, gp, gv, cos, sin, axes, h, eps, radius):  # pragma: no cover - compiled
    """Every pair (i, j), i != j, with ``|p_i - p_j| <= radius[j]`` (the candidates) and
    ``G(i) ⊂ D(j)``. The rows are sorted by their cell ``(cx, cy)`` on a grid whose cells
    are at least the largest radius wide: each j looks at the goals in its cell and the
    eight around it. Returns the linked i, j and the number of candidates."""
    n = gp.shape[0]
    rows = cy.max() + 2
    key = cx * rows + cy
    out_i = np.empty(1024, dtype=np.int64)
    out_j = np.empty(1024, dtype=np.int64)
    found = 0
    candidates = 0
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    for j in range(n):
        if j == 0 or key[j] != key[j - 1]:
            # The three cells of each neighbouring column lie next to each other.
            for dx in range(3):
                column = (cx[j] + dx - 1) * rows
                lo[dx] = np.searchsorted(key, column + cy[j] - 1)
                hi[dx] = np.searchsorted(key, column + cy[j] + 1, side="right")
        for dx in range(3):
            for i in range(lo[dx], hi[dx]):
                if i == j:
                    continue
                ex, ey = gp[i, 0] - gp[j, 0], gp[i, 1] - gp[j, 1]
                if not np.sqrt(ex * ex + ey * ey) <= radius[j]:
                    continue
                candidates += 1
                if not prepares_kernel(i, j, gp, gv, cos, sin, axes, h, eps):
                    continue
                if found == len(out_i):
                    out_i = np.concatenate((out_i, np.empty_like(out_i)))
                    out_j = np.concatenate((out_j, np.empty_like(out_j)))
                out_i[found], out_j[found] = i, j
                found += 1
    return out_i[:found], out_j[:found], candidates
