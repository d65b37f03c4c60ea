"""Occupancy grids: a map as a SLAM system saves it, cell by cell (the ROS map_server format,
read by :mod:`ballbotnav.io.map_server`).

A grid is an image: ``cells[row, col]`` with row 0 the image's *top* row, each cell
:attr:`Cell.FREE`, :attr:`Cell.OCCUPIED` or :attr:`Cell.UNKNOWN`. Where it lies in the world
is its :class:`GridTransform`, the one object that maps cells to the world and back (as
rasterio's affine transform does for a raster): nothing else does arithmetic on row and
column indices. As in map_server, the origin ``(x0, y0, yaw)`` is the pose of the lower-left
corner of the lower-left cell, and the grid is rotated by ``yaw`` about it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Cell", "GridTransform", "OccupancyGrid"]


class Cell(IntEnum):
    """What a cell holds (``uint8`` values of :attr:`OccupancyGrid.cells`)."""

    FREE = 0
    OCCUPIED = 1
    UNKNOWN = 2


@dataclass(frozen=True)
class GridTransform:
    """Cells to the world and back.

    The *grid frame* has its origin at the lower-left corner of the lower-left cell, ``u``
    along the columns and ``v`` up the rows, in metres: cell ``(row, col)`` covers
    ``u`` in ``[col, col + 1) * resolution`` and ``v`` in ``[rows - 1 - row, rows - row) *
    resolution``. The world is the grid frame rotated by ``yaw`` and moved to ``origin``.

    Attributes
    ----------
    resolution : float
        Side of a cell [m].
    origin : tuple of float
        World position of the lower-left corner of the lower-left cell [m].
    yaw : float
        Rotation of the grid about ``origin`` [rad], counter-clockwise.
    shape : tuple of int
        ``(rows, cols)`` of the image.
    """

    resolution: float
    origin: tuple[float, float]
    yaw: float
    shape: tuple[int, int]

    @property
    def _rotation(self) -> NDArray[np.float64]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s], [s, c]])

    def to_grid(self, points: ArrayLike) -> NDArray[np.float64]:
        """World points (..., 2) in the grid frame ``(u, v)`` [m], (..., 2)."""
        offset = np.asarray(points, dtype=float) - np.asarray(self.origin)
        return offset @ self._rotation  # R^T applied to each row vector

    def from_grid(self, uv: ArrayLike) -> NDArray[np.float64]:
        """Grid-frame points ``(u, v)`` (..., 2) in the world [m], (..., 2)."""
        return np.asarray(uv, dtype=float) @ self._rotation.T + np.asarray(self.origin)

    def cell_of(self, points: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """The ``(row, col)`` indices of the cells holding world points (...); indices
        outside ``[0, rows) x [0, cols)`` mean the point lies off the image."""
        uv = self.to_grid(points) / self.resolution
        col = np.floor(uv[..., 0]).astype(np.intp)
        row = self.shape[0] - 1 - np.floor(uv[..., 1]).astype(np.intp)
        return row, col

    def cell_centres(self, row: ArrayLike, col: ArrayLike) -> NDArray[np.float64]:
        """World positions of the centres of cells ``(row, col)`` (broadcast), (..., 2)."""
        row, col = np.broadcast_arrays(np.asarray(row, float), np.asarray(col, float))
        u = (col + 0.5) * self.resolution
        v = (self.shape[0] - row - 0.5) * self.resolution
        return self.from_grid(np.stack([u, v], axis=-1))

    @property
    def size(self) -> tuple[float, float]:
        """Width and height of the image in the grid frame [m]."""
        return self.shape[1] * self.resolution, self.shape[0] * self.resolution

    @property
    def corners(self) -> NDArray[np.float64]:
        """The image's four corners in the world, counter-clockwise from the origin, (4, 2)."""
        w, h = self.size
        return self.from_grid(np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """The world rectangle ``(xmin, ymin, xmax, ymax)`` that holds the whole image."""
        c = self.corners
        xmin, ymin = c.min(axis=0)
        xmax, ymax = c.max(axis=0)
        return float(xmin), float(ymin), float(xmax), float(ymax)


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """An occupancy grid (validated; see :func:`ballbotnav.io.map_server.load_occupancy_grid`).

    Attributes
    ----------
    cells : ndarray of uint8, shape (rows, cols)
        :class:`Cell` values, row 0 the image's top row.
    transform : GridTransform
    source : str
        The file it was read from (for messages).
    """

    cells: NDArray[np.uint8]
    transform: GridTransform
    source: str = ""

    def __post_init__(self) -> None:
        cells = np.array(self.cells, dtype=np.uint8)
        if cells.ndim != 2 or cells.shape != tuple(self.transform.shape):
            raise ValueError(f"cells of shape {cells.shape} for a grid of {self.transform.shape}")
        cells.setflags(write=False)
        object.__setattr__(self, "cells", cells)

    @property
    def resolution(self) -> float:
        """Side of a cell [m]."""
        return self.transform.resolution

    def blocked(self, *, unknown_free: bool = False) -> NDArray[np.bool_]:
        """Cells the robot's disc must not touch: the occupied ones and, unless
        ``unknown_free``, the unknown ones (a robot must not plan through space nobody has
        seen), shape (rows, cols)."""
        if unknown_free:
            return self.cells == Cell.OCCUPIED
        return self.cells != Cell.FREE

    def counts(self) -> dict[str, int]:
        """How many cells are free, occupied and unknown."""
        values = np.bincount(self.cells.reshape(-1), minlength=3)
        return {c.name.lower(): int(values[c]) for c in Cell}
