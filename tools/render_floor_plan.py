"""Render a floor plan as a SLAM-like ROS map_server occupancy grid (issue 16).

A plan is polygons in metres: walls (axis-aligned, with doorways), furniture, the area the
robot scanned and shadowed regions inside it. :func:`render` draws it cell by cell (a cell
belongs to a polygon when its centre lies inside) as ``map_saver`` writes a map, free 254,
occupied 0 and unknown 205 (``occupied_thresh`` 0.65, ``free_thresh`` 0.196), with the flaws
of a laser map, drawn from ``seed``:

- single-cell speckle: occupied specks in free space (never in a doorway), and a few free
  specks deep inside the thick walls, where occupied cells enclose them;
- ragged walls: along their length, runs of edge cells one cell in or one cell out; only the
  outermost layer of a wall moves, so a wall at least three cells thick never opens (render
  refuses a resolution at which the thinnest wall is under 3.5 cells); where the outer face
  of an exterior wall moves in, the cell is unknown (nobody scanned it from outside);
- unknown space outside the scanned area and in the shadowed regions.

Plans: :func:`office` (20 x 12 m at 5 cm: rooms on both sides of a corridor), :func:`warehouse`
(1006 x 1674 px at 3 cm, shelving aisles, for benchmarks) and :func:`campus` (2000 x 2000 px at
5 cm: six buildings joined by walled walkways). Pure numpy (Pillow only for ``--preview``),
well under a second a plan: the same plan, resolution and seed give the same bytes.

Usage::

    python tools/render_floor_plan.py office maps/grids/office [--seed N] [--preview]

writes ``maps/grids/office.pgm`` (P5) and ``maps/grids/office.yaml`` (the image named
relative to it); ``--preview`` also writes ``office.png`` to look at.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

FREE, OCCUPIED, UNKNOWN = 254, 0, 205
"""Grey levels as map_saver writes them."""

OCCUPIED_THRESH, FREE_THRESH = 0.65, 0.196
"""The thresholds written in the YAML: ROS 1 map_saver's (Nav2's writes free_thresh 0.25,
which reads its own unknown grey, occupancy 50/255 = 0.196, as free)."""

SPECKLE = 4e-4
"""Chance that a free cell is an occupied speck."""

WALL_SPECKLE = 0.01
"""Chance that a cell deep inside a wall (two cells from its faces) is a free speck."""

RAGGED = 0.3
"""Chance that a run of a wall's edge cells moves one cell in, and (apart) one cell out."""

RAGGED_RUN = 0.2
"""Length of those runs [m]."""

DEFAULT_SEED = 16

Point = tuple[float, float]
Polygon = tuple[Point, ...]


def box(x0: float, y0: float, x1: float, y1: float) -> Polygon:
    """The rectangle ``[x0, x1] x [y0, y1]`` [m]."""
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def disc(cx: float, cy: float, r: float, sides: int = 32) -> Polygon:
    """A regular polygon of ``sides`` sides inscribed in the circle of centre (cx, cy)."""
    angles = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
    return tuple((cx + r * math.cos(a), cy + r * math.sin(a)) for a in angles)


def turned(polygon: Polygon, degrees: float) -> Polygon:
    """A polygon rotated about its vertices' mean."""
    cx = sum(p[0] for p in polygon) / len(polygon)
    cy = sum(p[1] for p in polygon) / len(polygon)
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return tuple(
        (cx + c * (x - cx) - s * (y - cy), cy + s * (x - cx) + c * (y - cy)) for x, y in polygon
    )


@dataclass(frozen=True)
class FloorPlan:
    """A floor plan in metres (the world frame of the rendered map).

    Attributes
    ----------
    name, description : str
    extent : tuple of float
        ``(xmin, ymin, xmax, ymax)`` of the image [m]; ``(xmin, ymin)`` is the map's origin.
    resolution : float
        The plan's own resolution [m a cell] (:func:`render` may be given another).
    walls : tuple of Polygon
        Axis-aligned wall rectangles (occupied; their outer layer ragged).
    doors : tuple of Polygon
        The openings of the doorways (free; no speck is put there).
    furniture : tuple of Polygon
        Occupied, drawn as they are.
    scanned : tuple of Polygon
        What the robot saw: free unless something else is there; outside it unknown.
    shadows : tuple of Polygon
        Unknown where it would be free (nobody saw behind the cabinet).
    rooms : tuple of (str, Polygon)
        Named interiors (between the walls' faces).
    start, goal : Point or None
        A start and a goal for a scenario on this plan, in different rooms.
    """

    name: str
    description: str
    extent: tuple[float, float, float, float]
    resolution: float
    walls: tuple[Polygon, ...]
    doors: tuple[Polygon, ...]
    furniture: tuple[Polygon, ...]
    scanned: tuple[Polygon, ...]
    shadows: tuple[Polygon, ...] = ()
    rooms: tuple[tuple[str, Polygon], ...] = ()
    start: Point | None = None
    goal: Point | None = None

    @property
    def thinnest_wall(self) -> float:
        """The smallest side of any wall rectangle [m]."""
        return min(min(_span(w)) for w in self.walls)


def _span(polygon: Polygon) -> tuple[float, float]:
    xs, ys = [p[0] for p in polygon], [p[1] for p in polygon]
    return max(xs) - min(xs), max(ys) - min(ys)


class _Walls:
    """Collects wall rectangles and doorway openings."""

    def __init__(self) -> None:
        self.walls: list[Polygon] = []
        self.doors: list[Polygon] = []

    def add(
        self,
        a: Point,
        b: Point,
        thickness: float,
        doors: Iterable[tuple[float, float]] = (),
        extend: bool = True,
    ) -> None:
        """A wall centred on the axis-aligned segment a-b, with doorways ``(centre, width)``
        along it (centre: the x of a horizontal wall, the y of a vertical one). ``extend``
        carries the wall half its thickness past both ends, so that walls meeting at a
        corner join."""
        horizontal = a[1] == b[1]
        if not horizontal and a[0] != b[0]:
            raise ValueError(f"walls are axis-aligned: {a} to {b}")
        lo, hi = sorted((a[0], b[0]) if horizontal else (a[1], b[1]))
        half = thickness / 2
        if extend:
            lo, hi = lo - half, hi + half
        across = a[1] if horizontal else a[0]
        cuts = sorted((c - w / 2, c + w / 2) for c, w in doors)
        start = lo
        for open_lo, open_hi in [*cuts, (hi, hi)]:
            if open_lo > start:
                self._piece(horizontal, start, open_lo, across, half)
            if open_hi > open_lo:
                self._door(horizontal, open_lo, open_hi, across, half)
            start = max(start, open_hi)

    def _rect(self, horizontal: bool, lo: float, hi: float, across: float, half: float) -> Polygon:
        if horizontal:
            return box(lo, across - half, hi, across + half)
        return box(across - half, lo, across + half, hi)

    def _piece(self, horizontal: bool, lo: float, hi: float, across: float, half: float) -> None:
        self.walls.append(self._rect(horizontal, lo, hi, across, half))

    def _door(self, horizontal: bool, lo: float, hi: float, across: float, half: float) -> None:
        self.doors.append(self._rect(horizontal, lo, hi, across, half))


# --------------------------------------------------------------------------------------------
# Rendering


class _Raster:
    """Cell-centre rasterisation of polygons on the grid of a plan's extent."""

    def __init__(self, extent: tuple[float, float, float, float], resolution: float) -> None:
        xmin, ymin, xmax, ymax = extent
        self.xmin, self.ymin, self.resolution = xmin, ymin, resolution
        self.shape = (round((ymax - ymin) / resolution), round((xmax - xmin) / resolution))

    def _cols(self, x0: float, x1: float) -> tuple[int, int]:
        """Columns whose centres lie in [x0, x1)."""
        a = math.ceil((x0 - self.xmin) / self.resolution - 0.5)
        b = math.ceil((x1 - self.xmin) / self.resolution - 0.5)
        return max(a, 0), min(b, self.shape[1])

    def _rows(self, y0: float, y1: float) -> tuple[int, int]:
        """Rows (from the top) whose centres lie in [y0, y1)."""
        rows = self.shape[0]
        a = math.ceil((y0 - self.ymin) / self.resolution - 0.5)  # first from the bottom
        b = math.ceil((y1 - self.ymin) / self.resolution - 0.5)
        return max(rows - b, 0), min(rows - a, rows)

    def mask(self, polygons: Iterable[Polygon]) -> NDArray[np.bool_]:
        out = np.zeros(self.shape, dtype=bool)
        for polygon in polygons:
            xs = [p[0] for p in polygon]
            ys = [p[1] for p in polygon]
            c0, c1 = self._cols(min(xs), max(xs))
            r0, r1 = self._rows(min(ys), max(ys))
            if c0 >= c1 or r0 >= r1:
                continue
            if _is_box(polygon):
                out[r0:r1, c0:c1] = True
                continue
            x = self.xmin + (np.arange(c0, c1) + 0.5) * self.resolution
            y = self.ymin + (self.shape[0] - np.arange(r0, r1) - 0.5) * self.resolution
            out[r0:r1, c0:c1] |= _inside(polygon, x[None, :], y[:, None])
        return out


def _is_box(polygon: Polygon) -> bool:
    if len(polygon) != 4:
        return False
    xs = {round(p[0], 12) for p in polygon}
    ys = {round(p[1], 12) for p in polygon}
    return len(xs) == 2 and len(ys) == 2


def _inside(polygon: Polygon, x: NDArray, y: NDArray) -> NDArray[np.bool_]:
    """Even-odd test of points (x, y) (broadcast) against a polygon."""
    inside = np.zeros(np.broadcast_shapes(x.shape, y.shape), dtype=bool)
    for (x1, y1), (x2, y2) in zip(polygon, (*polygon[1:], polygon[0]), strict=True):
        if y1 == y2:
            continue
        crosses = (y1 > y) != (y2 > y)
        at = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (x < at)
    return inside


def _grow(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Dilation by the 3 x 3 square (the eight neighbours)."""
    rows, cols = mask.shape
    padded = np.pad(mask, 1)
    out = np.zeros_like(mask)
    for dr in range(3):
        for dc in range(3):
            out |= padded[dr : dr + rows, dc : dc + cols]
    return out


def _shrink(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Erosion by the 3 x 3 square: the cells whose eight neighbours are all in the mask."""
    return ~_grow(~mask)


def _runs(rng: np.random.Generator, shape: tuple[int, int], p: float, run: int) -> NDArray:
    """Random blocks of ``run`` x ``run`` cells, each set with chance ``p`` (shifted by a
    random phase, so that runs do not line up with the walls' ends)."""
    rows, cols = shape
    dr, dc = (int(v) for v in rng.integers(0, run, size=2))
    coarse = rng.random((rows // run + 2, cols // run + 2)) < p
    fine = np.repeat(np.repeat(coarse, run, axis=0), run, axis=1)
    return fine[dr : dr + rows, dc : dc + cols]


def render(
    plan: FloorPlan, resolution: float | None = None, seed: int = DEFAULT_SEED
) -> tuple[NDArray[np.uint8], dict]:
    """The plan as a map_server image, row 0 the top row, and its YAML document.

    Raises
    ------
    ValueError
        When the thinnest wall would be under 3.5 cells thick (its ragged edges could then
        open it).
    """
    resolution = plan.resolution if resolution is None else float(resolution)
    if plan.thinnest_wall < 3.5 * resolution:
        finest = plan.thinnest_wall / 3.5
        raise ValueError(
            f"walls {plan.thinnest_wall:g} m thick need a resolution of at most {finest:.3g} m"
        )
    rng = np.random.default_rng(seed)
    raster = _Raster(plan.extent, resolution)
    scanned = raster.mask(plan.scanned)
    walls = raster.mask(plan.walls) & scanned
    doors = raster.mask(plan.doors) & ~walls
    furniture = raster.mask(plan.furniture) & scanned & ~walls
    shadows = raster.mask(plan.shadows)

    core = _shrink(walls)
    deep = _shrink(core)
    run = max(1, round(RAGGED_RUN / resolution))
    ragged_in = walls & ~core & _runs(rng, raster.shape, RAGGED, run)
    outside = _grow(walls) & ~walls & scanned & ~furniture & ~shadows
    ragged_out = outside & _runs(rng, raster.shape, RAGGED, run)
    occupied = (walls & ~ragged_in) | ragged_out | furniture
    # A wall's outer face (the side nobody scanned from) is unknown where it moves in.
    unseen = ragged_in & ~_grow(scanned & ~walls & ~furniture & ~ragged_out)
    free = scanned & ~occupied & ~unseen
    free &= ~(shadows & ~walls)
    specks = free & ~doors & (rng.random(raster.shape) < SPECKLE)
    holes = deep & (rng.random(raster.shape) < WALL_SPECKLE)
    occupied = (occupied | specks) & ~holes
    free = (free & ~specks) | holes

    pixels = np.full(raster.shape, UNKNOWN, dtype=np.uint8)
    pixels[free] = FREE
    pixels[occupied] = OCCUPIED
    document = {
        "image": f"{plan.name}.pgm",
        "mode": "trinary",
        "resolution": resolution,
        "origin": [float(plan.extent[0]), float(plan.extent[1]), 0.0],
        "negate": 0,
        "occupied_thresh": OCCUPIED_THRESH,
        "free_thresh": FREE_THRESH,
    }
    return pixels, document


# --------------------------------------------------------------------------------------------
# Plans

EXTERIOR = 0.3  # m, exterior walls
INTERIOR = 0.2  # m, partitions
DOOR = 1.2  # m, doorways between rooms (>= 1.0 m after ragged jambs and any speck)


def office() -> FloorPlan:
    """A 20 x 12 m office floor: a 2 m corridor along its length, three rooms south of it
    (lab, meeting room, kitchen; the meeting room and the kitchen also share a door) and four
    offices north of it, every room with a 1.2 m door on the corridor; benches, desks, a round
    table and a tall cabinet with an unseen corner behind it. 5 cm cells, origin (-0.5, -0.5).
    """
    w = _Walls()
    t, e = INTERIOR, EXTERIOR
    # Exterior: the building is [0, 20] x [0, 12], its walls inside that outline.
    w.add((e / 2, e / 2), (20 - e / 2, e / 2), e)
    w.add((e / 2, 12 - e / 2), (20 - e / 2, 12 - e / 2), e)
    w.add((e / 2, e / 2), (e / 2, 12 - e / 2), e)
    w.add((20 - e / 2, e / 2), (20 - e / 2, 12 - e / 2), e)
    # The corridor y in [5.1, 6.9], between walls at y = 5 and y = 7.
    # Walls meeting another run into it (to its centre line), so that they join.
    south_doors = [(4.0, DOOR), (11.0, DOOR), (17.0, DOOR)]
    north_doors = [(2.5, DOOR), (7.5, DOOR), (12.5, DOOR), (17.5, DOOR)]
    w.add((e / 2, 5.0), (20 - e / 2, 5.0), t, doors=south_doors, extend=False)
    w.add((e / 2, 7.0), (20 - e / 2, 7.0), t, doors=north_doors, extend=False)
    # South rooms: lab | meeting | kitchen; the meeting room opens to the kitchen too.
    w.add((8.0, e / 2), (8.0, 5.0), t, extend=False)
    w.add((14.0, e / 2), (14.0, 5.0), t, doors=[(2.5, DOOR)], extend=False)
    # North offices.
    for x in (5.0, 10.0, 15.0):
        w.add((x, 7.0), (x, 12 - e / 2), t, extend=False)
    s = 7.0 + t / 2
    rooms = (
        ("lab", box(e, e, 8.0 - t / 2, 5.0 - t / 2)),
        ("meeting", box(8.0 + t / 2, e, 14.0 - t / 2, 5.0 - t / 2)),
        ("kitchen", box(14.0 + t / 2, e, 20 - e, 5.0 - t / 2)),
        ("corridor", box(e, 5.0 + t / 2, 20 - e, 7.0 - t / 2)),
        ("office-1", box(e, s, 5.0 - t / 2, 12 - e)),
        ("office-2", box(5.0 + t / 2, s, 10.0 - t / 2, 12 - e)),
        ("office-3", box(10.0 + t / 2, s, 15.0 - t / 2, 12 - e)),
        ("office-4", box(15.0 + t / 2, s, 20 - e, 12 - e)),
    )
    furniture = (
        box(1.0, 1.0, 2.0, 3.5),  # lab benches
        box(5.0, 0.9, 7.2, 1.8),
        disc(11.0, 2.3, 0.9),  # meeting table
        box(14.6, 0.3, 19.7, 0.9),  # kitchen counter
        box(18.9, 2.6, 19.7, 3.4),  # fridge
        box(1.2, 10.6, 3.0, 11.4),  # desks, one per office (office-2's turned)
        turned(box(6.4, 10.2, 8.2, 11.0), 20.0),
        box(11.4, 10.8, 13.2, 11.6),
        box(16.0, 9.4, 16.6, 11.7),  # office-4: a tall cabinet...
        disc(9.5, 6.65, 0.2),  # a plant in the corridor
    )
    shadows = (box(16.6, 10.4, 18.2, 11.7),)  # ...and the corner behind it, never seen
    return FloorPlan(
        name="office",
        description=(
            "An office floor from a SLAM run: seven rooms off a 2 m corridor, 1.2 m doors, "
            "ragged walls, speckle and unseen space"
        ),
        extent=(-0.5, -0.5, 20.5, 12.5),
        resolution=0.05,
        walls=tuple(w.walls),
        doors=tuple(w.doors),
        furniture=furniture,
        scanned=(box(0.0, 0.0, 20.0, 12.0),),
        shadows=shadows,
        rooms=rooms,
        start=(3.5, 2.5),
        goal=(13.0, 9.0),
    )


def warehouse() -> FloorPlan:
    """A 30 x 50 m warehouse at 3 cm (1006 x 1674 px): two blocks of double shelving racks
    (2 m deep, 16 m long) with 2.6 m aisles and a 4 m cross aisle, a loading area with pallets
    along the south wall and an office in the north-west corner."""
    w = _Walls()
    e, t = EXTERIOR, INTERIOR
    x0, y0, x1, y1 = 0.3, 0.3, 29.88, 49.92  # outer faces of the exterior walls
    w.add((x0 + e / 2, y0 + e / 2), (x1 - e / 2, y0 + e / 2), e)
    w.add((x0 + e / 2, y1 - e / 2), (x1 - e / 2, y1 - e / 2), e)
    w.add((x0 + e / 2, y0 + e / 2), (x0 + e / 2, y1 - e / 2), e)
    w.add((x1 - e / 2, y0 + e / 2), (x1 - e / 2, y1 - e / 2), e)
    # The office: [x0 + e, 9] x [44, y1 - e], its door on the east wall.
    w.add((9.0, 44.0 - t / 2), (9.0, y1 - e / 2), t, doors=[(47.0, DOOR)], extend=False)
    w.add((x0 + e / 2, 44.0), (9.0 + t / 2, 44.0), t, extend=False)
    racks = []
    for left in np.arange(3.0, 27.0, 4.6):
        for bottom in (7.0, 26.5):
            racks.append(box(float(left), bottom, float(left) + 2.0, bottom + 16.0))
    pallets = [box(2.0 + 3.2 * k, 1.5, 3.2 + 3.2 * k, 2.7) for k in range(0, 8, 2)]
    pallets += [box(4.0, 44.5, 6.0, 45.5)]  # the office's desk
    shadows = (box(28.0, 0.6, 29.6, 3.0),)  # behind the last pallet, never seen
    return FloorPlan(
        name="warehouse",
        description="A 30 x 50 m warehouse: two blocks of shelving aisles, a loading area",
        extent=(0.0, 0.0, 30.18, 50.22),
        resolution=0.03,
        walls=tuple(w.walls),
        doors=tuple(w.doors),
        furniture=(*racks, *pallets, box(26.5, 1.0, 28.0, 2.4)),
        scanned=(box(x0, y0, x1, y1),),
        shadows=shadows,
        rooms=(("office", box(x0 + e, 44.0 + t / 2, 9.0 - t / 2, y1 - e)),),
    )


def _building(
    w: _Walls, x0: float, y0: float, x1: float, y1: float, entries: str
) -> tuple[list[tuple[str, Polygon]], list[Polygon]]:
    """A building on [x0, x1] x [y0, y1]: two 2.4 m corridors crossing at its centre and two
    rooms in each quarter, each with a table and a door on the north-south corridor; its
    exterior walls open (2.4 m, the corridors' width) at the middle of each side in
    ``entries`` (letters of "nesw")."""
    e, t, half = EXTERIOR, INTERIOR, 1.2
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    sides = {
        "s": ((x0 + e / 2, y0 + e / 2), (x1 - e / 2, y0 + e / 2), cx),
        "n": ((x0 + e / 2, y1 - e / 2), (x1 - e / 2, y1 - e / 2), cx),
        "w": ((x0 + e / 2, y0 + e / 2), (x0 + e / 2, y1 - e / 2), cy),
        "e": ((x1 - e / 2, y0 + e / 2), (x1 - e / 2, y1 - e / 2), cy),
    }
    for side, (a, b, at) in sides.items():
        w.add(a, b, e, doors=[(at, 2 * half)] if side in entries else [])
    rooms: list[tuple[str, Polygon]] = []
    furniture: list[Polygon] = []
    for east in (False, True):
        sign = 1 if east else -1
        xw = cx + sign * (half + t / 2)  # the north-south corridor's wall on this side
        outer = x1 - e / 2 if east else x0 + e / 2  # into the exterior wall
        room_x = sorted((cx + sign * (half + t), x1 - e if east else x0 + e))
        for north in (False, True):
            # This quarter's span along the corridor, exterior wall to cross corridor.
            ya, yb = (cy + half, y1 - e / 2) if north else (y0 + e / 2, cy - half)
            yc = cy + half + t / 2 if north else cy - half - t / 2  # the cross corridor's wall
            lo, hi = (cy + half + t, y1 - e) if north else (y0 + e, cy - half - t)
            mid = (lo + hi) / 2
            spans = ((lo, mid - t / 2), (mid + t / 2, hi))
            doors = [((a + b) / 2, DOOR) for a, b in spans]
            w.add((xw, ya), (xw, yb), t, doors=doors, extend=False)
            w.add((outer, yc), (cx + sign * half, yc), t, extend=False)
            w.add((outer, mid), (xw, mid), t, extend=False)
            for a, b in spans:
                room = box(room_x[0], a, room_x[1], b)
                rooms.append((f"room-{len(rooms)}", room))
                mx, my = (room_x[0] + room_x[1]) / 2, (a + b) / 2
                furniture.append(box(mx - 1.2, my - 0.5, mx + 1.2, my + 0.5))
    return rooms, furniture


def campus() -> FloorPlan:
    """A 100 x 100 m campus at 5 cm (2000 x 2000 px): six 24 x 32 m buildings in two rows of
    three, each with crossing corridors and eight rooms, joined by 2.4 m walled walkways; the
    ground between them was never scanned (unknown)."""
    w = _Walls()
    columns = ((5.0, 29.0), (38.0, 62.0), (71.0, 95.0))
    rows_ = ((8.0, 40.0), (58.0, 90.0))
    rooms: list[tuple[str, Polygon]] = []
    furniture: list[Polygon] = []
    scanned: list[Polygon] = []
    for j, (y0, y1) in enumerate(rows_):
        for i, (x0, x1) in enumerate(columns):
            entries = ("w" if i > 0 else "") + ("e" if i < 2 else "") + ("n" if j == 0 else "s")
            inside, things = _building(w, x0, y0, x1, y1, entries)
            rooms += [(f"b{j}{i}-{name}", poly) for name, poly in inside]
            furniture += things
            scanned.append(box(x0, y0, x1, y1))
    t, half = INTERIOR, 1.2
    for y0, y1 in rows_:  # east-west walkways between neighbours
        cy = (y0 + y1) / 2
        for (_, xa), (xb, _) in itertools.pairwise(columns):
            for side in (-1, 1):
                w.add((xa, cy + side * (half + t / 2)), (xb, cy + side * (half + t / 2)), t)
            scanned.append(box(xa, cy - half - t, xb, cy + half + t))
    for x0, x1 in columns:  # north-south walkways between the rows
        cx = (x0 + x1) / 2
        ya, yb = rows_[0][1], rows_[1][0]
        for side in (-1, 1):
            w.add((cx + side * (half + t / 2), ya), (cx + side * (half + t / 2), yb), t)
        scanned.append(box(cx - half - t, ya, cx + half + t, yb))
    shadows = (box(6.0, 9.0, 9.0, 12.0), box(90.0, 86.0, 94.5, 89.5))
    return FloorPlan(
        name="campus",
        description="A 100 x 100 m campus: six buildings joined by walled walkways",
        extent=(0.0, 0.0, 100.0, 100.0),
        resolution=0.05,
        walls=tuple(w.walls),
        doors=tuple(w.doors),
        furniture=tuple(furniture),
        scanned=tuple(scanned),
        shadows=shadows,
        rooms=tuple(rooms),
    )


PLANS: dict[str, Callable[[], FloorPlan]] = {
    "office": office,
    "warehouse": warehouse,
    "campus": campus,
}


# --------------------------------------------------------------------------------------------
# Files


def pgm_bytes(pixels: NDArray[np.uint8], resolution: float) -> bytes:
    """A P5 PGM as map_saver writes it (a CREATOR comment, maxval 255)."""
    rows, cols = pixels.shape
    header = (
        f"P5\n# CREATOR: tools/render_floor_plan.py {resolution:.3f} m/pix\n{cols} {rows}\n255\n"
    )
    return header.encode("ascii") + np.ascontiguousarray(pixels, dtype=np.uint8).tobytes()


def yaml_text(document: dict, plan: FloorPlan, seed: int, command: str) -> str:
    """The map_server YAML, in map_saver's key order, under a comment saying what it is."""
    x, y, yaw = document["origin"]
    return (
        f"# {plan.description}.\n"
        f"# Rendered (seed {seed}) by: {command}\n"
        f"image: {document['image']}\n"
        f"mode: {document['mode']}\n"
        f"resolution: {document['resolution']!r}\n"
        f"origin: [{x!r}, {y!r}, {yaw!r}]\n"
        f"negate: {document['negate']}\n"
        f"occupied_thresh: {document['occupied_thresh']!r}\n"
        f"free_thresh: {document['free_thresh']!r}\n"
    )


def write(plan: FloorPlan, stem: Path, seed: int, resolution: float | None, preview: bool) -> None:
    """Write ``STEM.pgm`` and ``STEM.yaml`` (and ``STEM.png`` with ``preview``)."""
    pixels, document = render(plan, resolution, seed)
    stem.parent.mkdir(parents=True, exist_ok=True)
    document["image"] = f"{stem.name}.pgm"
    command = f"python tools/render_floor_plan.py {plan.name} {stem.as_posix()}"
    if seed != DEFAULT_SEED:
        command += f" --seed {seed}"
    if resolution is not None:
        command += f" --resolution {resolution:g}"
    stem.with_suffix(".pgm").write_bytes(pgm_bytes(pixels, document["resolution"]))
    stem.with_suffix(".yaml").write_text(yaml_text(document, plan, seed, command))
    if preview:
        from PIL import Image

        Image.fromarray(pixels, "L").save(stem.with_suffix(".png"))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Render a floor plan as a SLAM-like map_server grid (PGM + YAML)."
    )
    parser.add_argument("plan", choices=sorted(PLANS))
    parser.add_argument("stem", type=Path, help="output path without suffix, e.g. maps/grids/x")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help="the flaws' random seed")
    parser.add_argument("--resolution", type=float, help="m a cell (default: the plan's)")
    parser.add_argument("--preview", action="store_true", help="also write STEM.png")
    args = parser.parse_args(argv)
    try:
        write(PLANS[args.plan](), args.stem, args.seed, args.resolution, args.preview)
    except ValueError as exc:
        parser.error(str(exc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
