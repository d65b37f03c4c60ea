"""How much of the free space a policy placement covers at rest (issue 18, item 4).

The free space is that of the robot's disc centre (:mod:`ballbotnav.planning.freespace`): the
points where a disc of the robot's radius clears every static obstacle and keeps inside the
bounds, which are walls, on a polygon map and an occupancy grid alike. A point p is
*covered* when the at-rest state ``(p, 0, 0)`` lies in the inner domain D of some kept policy:
a robot standing there can be handed to that policy.

The free space is sampled on a regular lattice, the centres of square cells of side
``spacing`` laid over the bounds (centred on them, so the lattice is the same on every run):
each lattice point stands for a cell of area ``spacing²``, and the share is the fraction of
free lattice points that are covered. A point is free when the obstacle field's distance
leaves the disc a gap greater than zero. The distance is the field's compiled one, the
executor's (:meth:`~ballbotnav.geometry.obstacle_field.ObstacleField.kernel`), exact up to a
cutoff just beyond the radius, which is all the test needs: on a grid that is one lookup for
a point in the open, ten times faster than the exact query of
:meth:`~ballbotnav.geometry.obstacle_field.ObstacleField.distance`, with the same answers. A
grid's distances beyond the cutoff are lower bounds, so a point called free is.

Membership is batched: every kept domain is tested only at the free lattice points inside
the bounding box of its inner footprint (which contains D's at-rest slice), all pairs of
points and domains at once through :func:`~ballbotnav.geometry.domains.inside_local`, in
chunks that bound the memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ballbotnav.errors import PlanningError
from ballbotnav.geometry.domains import DomainArrays, inside_local, to_local
from ballbotnav.geometry.obstacle_field import ObstacleField
from ballbotnav.geometry.obstacle_kernels import ObstacleKernel, distances
from ballbotnav.geometry.obstacles import moving_kernel

__all__ = [
    "DEFAULT_SPACING",
    "MAX_LATTICE_POINTS",
    "Coverage",
    "coverage_spacing",
    "free_space_coverage",
]

DEFAULT_SPACING = 0.05
"""Lattice spacing [m] by default: an occupancy grid's usual cell, a quarter of the ballbot's
radius."""

MAX_LATTICE_POINTS = 1_000_000
"""The default spacing widens on maps so large that it would give more lattice points than
this (beyond 2500 m² at 0.05 m), so that a check stays within seconds."""

_PAIRS_PER_CHUNK = 1_000_000
"""Point-domain pairs tested at once (some 150 MB of intermediate arrays)."""


def coverage_spacing(bounds: tuple[float, float, float, float]) -> float:
    """The default lattice spacing [m] over ``bounds``: :data:`DEFAULT_SPACING`, widened so
    that the lattice has at most :data:`MAX_LATTICE_POINTS` points."""
    xmin, ymin, xmax, ymax = bounds
    area = (xmax - xmin) * (ymax - ymin)
    return max(DEFAULT_SPACING, math.sqrt(area / MAX_LATTICE_POINTS))


@dataclass(frozen=True, eq=False)
class Coverage:
    """The free space's lattice and which of its points some kept D holds at rest.

    Attributes
    ----------
    spacing : float
        Distance between neighbouring lattice points [m].
    radius : float
        The robot's disc radius the free space is that of [m].
    x : ndarray, shape (nx,)
        The lattice's abscissae [m], increasing.
    y : ndarray, shape (ny,)
        Its ordinates [m], increasing.
    free : ndarray of bool, shape (ny, nx)
        Whether the lattice point ``(x[i], y[j])`` (at ``[j, i]``) is free.
    covered : ndarray of bool, shape (ny, nx)
        Whether it is free and its at-rest state lies in some kept D.
    ids : tuple of str
        The kept domains', in the order of ``per_domain``.
    per_domain : ndarray of int, shape (len(ids),)
        How many free lattice points each kept D holds at rest.
    """

    spacing: float
    radius: float
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    free: NDArray[np.bool_]
    covered: NDArray[np.bool_]
    ids: tuple[str, ...]
    per_domain: NDArray[np.int64]

    @property
    def free_count(self) -> int:
        """Free lattice points."""
        return int(np.count_nonzero(self.free))

    @property
    def covered_count(self) -> int:
        """Free lattice points covered at rest."""
        return int(np.count_nonzero(self.covered))

    @property
    def share(self) -> float | None:
        """Covered share of the free lattice points, in [0, 1]; None without free space."""
        free = self.free_count
        return None if free == 0 else self.covered_count / free

    @property
    def uncovered(self) -> NDArray[np.bool_]:
        """Free lattice points that no kept D holds at rest, shape (ny, nx)."""
        return self.free & ~self.covered

    def points(self, mask: NDArray[np.bool_]) -> NDArray[np.float64]:
        """The lattice points where ``mask`` (ny, nx) holds, shape (n, 2) [m], row by row."""
        rows, cols = np.nonzero(mask)
        return np.stack([self.x[cols], self.y[rows]], axis=-1)

    @property
    def idle(self) -> tuple[str, ...]:
        """Kept domains whose D holds no free lattice point at rest (a flow policy whose
        exit speed exceeds its velocity half-width ``a_du`` holds no state at rest)."""
        return tuple(i for i, n in zip(self.ids, self.per_domain.tolist(), strict=True) if n == 0)

    def to_document(self) -> dict[str, Any]:
        """The ``coverage`` entry of ``schemas/check.schema.json``."""
        share = self.share
        return {
            "share": share,
            "covered": self.covered_count,
            "free": self.free_count,
            "lattice": int(self.free.size),
            "spacing": self.spacing,
            "robot_radius": self.radius,
            "kept_domains": len(self.ids),
            "idle_domains": list(self.idle),
        }

    def describe(self) -> str:
        """One line for the terminal."""
        count = f"{self.covered_count:,} of {self.free_count:,}".replace(",", " ")
        where = f"disc centres at {self.spacing:.3g} m"
        if self.share is None:
            return f"coverage: no free space ({where}: no disc of {self.radius:g} m fits)"
        return (
            f"coverage: {100.0 * self.share:.1f} % of the free space ({count} {where}) "
            "lies at rest in some kept D"
        )


def free_space_coverage(
    field: ObstacleField,
    domains: DomainArrays,
    radius: float,
    *,
    spacing: float | None = None,
) -> Coverage:
    """The share of the free space whose at-rest states the inner domains D of ``domains``
    hold (see the module notes).

    Parameters
    ----------
    field : ObstacleField
        The map's obstacles and walls; it must have bounds.
    domains : DomainArrays
        The kept domains (N of them, possibly none).
    radius : float
        The robot's disc radius [m], ``>= 0``.
    spacing : float, optional
        The lattice spacing [m]; default :func:`coverage_spacing` of the bounds.

    Returns
    -------
    Coverage

    Raises
    ------
    PlanningError
        For an unbounded field, a negative or non-finite radius, or a spacing that is not a
        positive number or that gives more than ten times :data:`MAX_LATTICE_POINTS`.
    """
    if field.bounds is None:
        raise PlanningError("coverage needs a bounded workspace")
    if not (math.isfinite(radius) and radius >= 0.0):
        raise PlanningError(f"the robot radius must be finite and not negative, got {radius!r}")
    xmin, ymin, xmax, ymax = field.bounds
    step = coverage_spacing(field.bounds) if spacing is None else float(spacing)
    if not (math.isfinite(step) and step > 0.0):
        raise PlanningError(f"the lattice spacing must be a positive number, got {spacing!r}")
    x, y = _axis(xmin, xmax, step), _axis(ymin, ymax, step)
    if x.size * y.size > 10 * MAX_LATTICE_POINTS:
        raise PlanningError(
            f"a lattice spacing of {step:g} m gives {x.size * y.size} points over the bounds, "
            f"more than {10 * MAX_LATTICE_POINTS}"
        )
    free = _free(field, x, y, float(radius), step)
    covered, per_domain = _covered(domains, x, y, step, free)
    return Coverage(step, float(radius), x, y, free, covered, domains.ids, per_domain)


def _free(
    field: ObstacleField,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    radius: float,
    step: float,
) -> NDArray[np.bool_]:
    """Whether the disc of ``radius`` centred at each lattice point ``(x[i], y[j])`` keeps a
    gap greater than zero from every static obstacle and wall, shape (ny, nx)."""
    points = np.ascontiguousarray(np.stack(np.meshgrid(x, y), axis=-1).reshape(-1, 2))
    kernel = ObstacleKernel(field.kernel(radius + step), moving_kernel(()))
    out = np.empty(len(points))
    distances(kernel, points, np.zeros(len(points)), out)
    return (out > radius).reshape(len(y), len(x))


def _axis(low: float, high: float, step: float) -> NDArray[np.float64]:
    """Cell centres of side ``step`` across ``[low, high]``, the leftover split evenly at
    both ends (none when not even one cell fits)."""
    count = math.floor((high - low) / step + 1e-9)
    offset = low + 0.5 * ((high - low) - count * step) + 0.5 * step
    return offset + step * np.arange(count)


def _covered(
    domains: DomainArrays,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    step: float,
    free: NDArray[np.bool_],
) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
    """Which free lattice points some D holds at rest (ny, nx), and how many each D holds.

    Each domain is paired with the lattice points of its inner footprint's bounding box (its
    window, ``width`` columns from ``first``); the pairs of consecutive domains are built and
    tested together, at most :data:`_PAIRS_PER_CHUNK` at a time (a larger window alone).
    """
    covered = np.zeros(free.shape, dtype=bool)
    per_domain = np.zeros(len(domains), dtype=np.int64)
    if not len(domains) or not free.size:
        return covered, per_domain
    vertices = domains.footprint_vertices(outer=False)
    corner = np.array([x[0], y[0]])
    first = np.maximum(np.ceil((vertices.min(axis=1) - corner) / step).astype(np.int64), 0)
    last = np.minimum(
        np.floor((vertices.max(axis=1) - corner) / step).astype(np.int64), [x.size - 1, y.size - 1]
    )
    width = np.maximum(last[:, 0] - first[:, 0] + 1, 0)
    size = width * np.maximum(last[:, 1] - first[:, 1] + 1, 0)
    end = np.cumsum(size)
    begin = end - size
    start = 0
    while start < len(domains):
        stop = int(np.searchsorted(end, begin[start] + _PAIRS_PER_CHUNK, side="right"))
        chunk = np.arange(start, max(stop, start + 1))
        start = chunk[-1] + 1
        dom = np.repeat(chunk, size[chunk])
        within = np.arange(dom.size) - np.repeat(begin[chunk] - begin[chunk[0]], size[chunk])
        cols = first[dom, 0] + within % width[dom]
        rows = first[dom, 1] + within // width[dom]
        keep = free[rows, cols]
        dom, cols, rows = dom[keep], cols[keep], rows[keep]
        states = np.zeros((dom.size, 4))
        states[:, 0], states[:, 1] = x[cols], y[rows]
        local = to_local(
            states, domains.goal_position[dom], domains.goal_velocity[dom], domains.heading[dom]
        )
        inside = inside_local(local, domains.semi_axes[dom], domains.cone_length[dom])
        covered[rows[inside], cols[inside]] = True
        per_domain += np.bincount(dom[inside], minlength=len(domains))
    return covered, per_domain
