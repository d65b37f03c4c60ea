"""The obstacle field: a map's walls and static obstacles, built once, asked by every layer.

Screening domains, the free space and its roadmap, placement, rest points, the executor's
collision test, the clearances reported and the figures all ask the same object, so they
cannot disagree. The workspace bounds are walls: a point off them is inside an obstacle.
Two implementations answer alike on the same geometry:

- :class:`~ballbotnav.geometry.polygon_field.PolygonField`: polygons (holes included) and
  circles, exactly, through an STRtree and, for the executor, a bucket index;
- :class:`~ballbotnav.geometry.grid_field.GridField`: an occupancy grid, through the exact
  distance transform of its blocked cells on a lattice of half-cells; its distances are lower
  bounds within 0.36 of a cell of the exact ones (never more), so a disc it calls clear is.

Moving obstacles are not part of the field: they are few and are asked where they are at a
time (:class:`~ballbotnav.geometry.world.Obstacle`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from ballbotnav.geometry.obstacle_kernels import StaticKernel

__all__ = [
    "Bounds",
    "FootprintCheck",
    "Nearest",
    "ObstacleField",
    "bounds_distance",
    "within_reach",
]

Bounds = tuple[float, float, float, float]
"""``(xmin, ymin, xmax, ymax)`` [m]."""

WALL = "the bounds"
"""What :meth:`ObstacleField.nearest` calls the walls of the bounds."""

_MARCH_STEPS = 200
_MARCH_EPS = 1e-4
"""Ray marching (:meth:`ObstacleField.ray_free_length`): most steps, and the clearance [m]
at which a ray has arrived."""


def bounds_distance(bounds: Bounds | None, points: ArrayLike) -> NDArray[np.float64]:
    """Distance from points (..., 2) to the walls of ``bounds`` (0 on or off them; inf
    without bounds)."""
    points = np.asarray(points, dtype=float)
    if bounds is None:
        return np.full(points.shape[:-1], np.inf)
    xmin, ymin, xmax, ymax = bounds
    x, y = points[..., 0], points[..., 1]
    gap = np.minimum(np.minimum(x - xmin, y - ymin), np.minimum(xmax - x, ymax - y))
    return np.maximum(gap, 0.0)


def within_reach(
    gap: NDArray[np.float64], names: Sequence[str], reach: float
) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """:meth:`ObstacleField.near`'s answer from every point's distance and nearest name: kept
    where the distance is at most ``reach``, inf and "" beyond."""
    within = np.asarray(gap) <= reach
    return np.where(within, gap, np.inf), tuple(
        n if w else "" for n, w in zip(names, within.tolist(), strict=True)
    )


@dataclass(frozen=True)
class FootprintCheck:
    """What a field says of footprints (polygons) grown by a radius r.

    Attributes
    ----------
    touches : tuple of tuple of str
        Per footprint, the named obstacles (or grid cell kinds) its grown copy touches.
    gap : ndarray, shape (n,)
        Distance [m] from each footprint to the nearest obstacle or wall; negative by how
        far a footprint reaches beyond the bounds.
    in_bounds : ndarray of bool, shape (n,)
        Whether the grown footprint stays inside the bounds (keeps r from the walls).
    """

    touches: tuple[tuple[str, ...], ...]
    gap: NDArray[np.float64]
    in_bounds: NDArray[np.bool_]


@dataclass(frozen=True)
class Nearest:
    """Per point, the nearest obstacle's name (a named obstacle's id, :data:`WALL`, or the
    kind of grid cells) and the nearest point of it, (n, 2) [m]."""

    names: tuple[str, ...]
    points: NDArray[np.float64]


class ObstacleField(ABC):
    """A map's walls and static obstacles (see the module notes).

    Attributes
    ----------
    bounds : tuple of float or None
        The workspace ``(xmin, ymin, xmax, ymax)`` [m], whose outside is blocked; None for an
        unbounded field (a policy checked alone).
    """

    bounds: Bounds | None

    @property
    @abstractmethod
    def digest(self) -> str:
        """A SHA-256 (hex) of everything that decides the field's answers: two fields with
        one digest answer alike (what a result computed on the field is cached under)."""

    @abstractmethod
    def distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Distance [m] from points (..., 2) to the nearest obstacle or wall, (...); 0 inside
        one or off the bounds (a lower bound for a grid)."""

    def clearance(self, points: ArrayLike, radius: float) -> NDArray[np.float64]:
        """The gap a disc of ``radius`` [m] keeps at points (..., 2): :meth:`distance` less
        the radius; negative where the disc touches an obstacle or a wall."""
        return self.distance(points) - radius

    @abstractmethod
    def segment_distance(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
        """Smallest distance [m] from the segments a -> b ((..., 2) each, broadcast) to an
        obstacle or wall, (...)."""

    def segments_clear(self, a: ArrayLike, b: ArrayLike, threshold: ArrayLike) -> NDArray[np.bool_]:
        """Whether the segments a -> b ((..., 2) each) keep at least ``threshold`` [m] (...)
        from every obstacle and wall; exact here, a subclass may answer False a little
        early (never True too soon)."""
        return self.segment_distance(a, b) >= np.asarray(threshold, dtype=float)

    @abstractmethod
    def footprints_clear(self, footprints: NDArray[np.object_], radius: float) -> NDArray[np.bool_]:
        """Whether each footprint (shapely polygons, (n,)) grown by ``radius`` [m] touches no
        obstacle and stays inside the bounds: the removal test, :meth:`check_footprints`'s
        decision without its report (and cheaper)."""

    @abstractmethod
    def check_footprints(self, footprints: NDArray[np.object_], radius: float) -> FootprintCheck:
        """The :class:`FootprintCheck` of shapely polygons (n,) grown by ``radius`` [m]."""

    @abstractmethod
    def free_region(self, radius: float) -> shapely.Geometry:
        """Where the centre of a disc of ``radius`` [m] may be: a polygon (or several) whose
        points keep the disc off every obstacle and wall (built once per radius)."""

    @abstractmethod
    def nearest(self, points: ArrayLike) -> Nearest:
        """The nearest obstacle or wall of each point (n, 2) and the nearest point of it."""

    def near(self, points: ArrayLike, reach: float) -> tuple[NDArray[np.float64], tuple[str, ...]]:
        """For each point (n, 2), the distance [m] to the nearest obstacle or wall and its
        name (as :meth:`nearest` names it) where that distance is at most ``reach``; inf and
        "" beyond: what checking a start or a goal needs, which a field may answer more
        cheaply than :meth:`distance` everywhere."""
        gap = self.distance(np.asarray(points, dtype=float).reshape(-1, 2))
        return within_reach(gap, self.nearest(points).names, reach)

    @abstractmethod
    def kernel(self, cutoff: float) -> StaticKernel:
        """The field for the executor's compiled loop
        (:func:`~ballbotnav.geometry.obstacle_kernels.static_distance`), exact up to
        ``cutoff`` [m] (built once per cutoff)."""

    @property
    def extent(self) -> Bounds:
        """The rectangle to draw: the bounds."""
        if self.bounds is None:
            raise ValueError("an unbounded field has no extent")
        return self.bounds

    def ray_free_length(
        self, points: ArrayLike, directions: ArrayLike, radius: float
    ) -> NDArray[np.float64]:
        """How far [m] a disc of ``radius`` moves from each point (n, 2) along its unit
        direction (n, 2) before it touches an obstacle or a wall (0 where it already does).

        Sphere tracing: each step moves by the clearance there, which no obstacle can be
        nearer than; it ends when the clearance falls below 0.1 mm (or after 200 steps, where
        the length so far is a lower bound).
        """
        here = np.array(points, dtype=float).reshape(-1, 2)
        way = np.asarray(directions, dtype=float).reshape(-1, 2)
        length = np.zeros(len(here))
        if not len(here):
            return length
        reach = math.inf
        if self.bounds is not None:
            xmin, ymin, xmax, ymax = self.bounds
            reach = math.hypot(xmax - xmin, ymax - ymin)
        moving = np.ones(len(here), dtype=bool)
        for _ in range(_MARCH_STEPS):
            gap = self.clearance(here[moving], radius)
            step = np.where(gap > _MARCH_EPS, gap, 0.0)
            index = np.flatnonzero(moving)
            here[index] += way[index] * step[:, None]
            length[index] += step
            moving[index] = (gap > _MARCH_EPS) & (length[index] < reach)
            if not moving.any():
                break
        return length
