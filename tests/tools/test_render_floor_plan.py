"""tools/render_floor_plan.py (issue 16): seeded and reproducible, and the office map it
renders (maps/grids/office) loads with its walls, rooms, doorways and unknown space where the
plan put them, its walls unbroken by their ragged edges, and the proposed scenario's start
and goal free, clear and a doorway apart."""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.path import Path as PolygonPath
from scipy import ndimage

from ballbotnav.geometry.occupancy import Cell
from ballbotnav.io.files import data_path
from ballbotnav.io.map_server import load_occupancy_grid

ROOT = Path(__file__).resolve().parents[2]


def _tool():
    spec = importlib.util.spec_from_file_location(
        "render_floor_plan", ROOT / "tools" / "render_floor_plan.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


rfp = _tool()
OFFICE_YAML = data_path("maps") / "grids" / "office.yaml"
EIGHT = np.ones((3, 3), dtype=bool)


@pytest.fixture(scope="module")
def office():
    return rfp.office()


@pytest.fixture(scope="module")
def grid():
    return load_occupancy_grid(OFFICE_YAML)


@pytest.fixture(scope="module")
def centres(grid):
    """World position of every cell's centre, (rows, cols, 2)."""
    return grid.transform.cell_centres(*np.indices(grid.cells.shape))


def inside(centres, polygons):
    """Cells whose centres lie inside any of the polygons, a micrometre clear of its edges
    (computed here, not by the tool; a centre exactly on an edge is either side)."""
    xs, ys = centres[0, :, 0], centres[:, 0, 1]  # the maps here have no yaw
    mask = np.zeros(centres.shape[:2], dtype=bool)
    shifts = [(1e-6, 0), (-1e-6, 0), (0, 1e-6), (0, -1e-6)]
    for polygon in polygons:
        (x0, y0), (x1, y1) = np.min(polygon, axis=0), np.max(polygon, axis=0)
        cols = np.flatnonzero((xs > x0) & (xs < x1))
        rows = np.flatnonzero((ys > y0) & (ys < y1))
        if not len(cols) or not len(rows):
            continue
        window = centres[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1].reshape(-1, 2)
        path = PolygonPath(polygon)
        hit = np.logical_and.reduce([path.contains_points(window + shift) for shift in shifts])
        mask[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1] |= hit.reshape(len(rows), len(cols))
    return mask


def clearance(grid, centres, point):
    """Distance from a point to the nearest blocked (occupied or unknown) cell's square."""
    blocked = centres[grid.blocked()]
    return float(np.min(np.linalg.norm(blocked - np.asarray(point), axis=1))) - grid.resolution / 2


# --------------------------------------------------------------------------------------------
# Reproducible


@pytest.mark.parametrize(
    ("name", "shape"),
    [("office", (260, 420)), ("warehouse", (1674, 1006)), ("campus", (2000, 2000))],
)
def test_the_same_seed_gives_the_same_bytes(name, shape):
    plan = rfp.PLANS[name]()
    started = time.perf_counter()
    first, document = rfp.render(plan, seed=3)
    elapsed = time.perf_counter() - started
    again, same = rfp.render(plan, seed=3)
    other, _ = rfp.render(plan, seed=4)
    assert first.shape == shape and first.dtype == np.uint8
    assert first.tobytes() == again.tobytes() and document == same
    assert first.tobytes() != other.tobytes()
    assert set(np.unique(first).tolist()) == {rfp.OCCUPIED, rfp.UNKNOWN, rfp.FREE}
    assert elapsed < 10  # about 0.1-0.5 s here: numpy, no per-cell Python
    assert document == {
        "image": f"{name}.pgm",
        "mode": "trinary",
        "resolution": plan.resolution,
        "origin": [plan.extent[0], plan.extent[1], 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }


def test_the_committed_office_map_is_the_tools_output(office):
    pixels, document = rfp.render(office, seed=rfp.DEFAULT_SEED)
    assert OFFICE_YAML.with_suffix(".pgm").read_bytes() == rfp.pgm_bytes(pixels, 0.05)
    command = "python tools/render_floor_plan.py office maps/grids/office"
    expected = rfp.yaml_text(document, office, rfp.DEFAULT_SEED, command)
    assert OFFICE_YAML.read_text() == expected


def test_the_command_line_writes_the_pgm_and_the_yaml(tmp_path, grid):
    stem = tmp_path / "out" / "floor"
    assert rfp.main(["office", str(stem), "--preview"]) == 0
    assert "image: floor.pgm\n" in stem.with_suffix(".yaml").read_text()
    assert stem.with_suffix(".pgm").read_bytes().startswith(b"P5\n# CREATOR: ")
    assert stem.with_suffix(".png").is_file()
    assert np.array_equal(load_occupancy_grid(stem.with_suffix(".yaml")).cells, grid.cells)


def test_a_resolution_too_coarse_for_the_walls_is_refused(office):
    with pytest.raises(
        ValueError, match=r"walls 0\.2 m thick need a resolution of at most 0\.0571"
    ):
        rfp.render(office, resolution=0.1)


# --------------------------------------------------------------------------------------------
# The office map, as loaded


def test_the_office_loads_as_the_plan_says(grid):
    assert grid.cells.shape == (260, 420)
    assert grid.transform.origin == (-0.5, -0.5) and grid.resolution == 0.05
    assert grid.transform.bounds == pytest.approx((-0.5, -0.5, 20.5, 12.5))


def test_walls_are_where_the_plan_put_them(office, grid, centres):
    walls = inside(centres, office.walls)
    occupied = grid.cells == Cell.OCCUPIED
    core = ndimage.binary_erosion(walls, EIGHT)
    deep = ndimage.binary_erosion(core, EIGHT)
    # Only the outer layer is ragged: the layer under it is whole, and only the deep inside
    # of the thick exterior walls holds free specks.
    assert occupied[core & ~deep].all()
    assert occupied[core].mean() > 0.99
    edge = walls & ~core
    assert 0.55 < occupied[edge].mean() < 0.85  # runs moved in, at RAGGED = 0.3
    # ...and runs moved out: occupied cells just outside the walls' faces, never further.
    around = ndimage.binary_dilation(walls, EIGHT) & ~walls
    assert 0.1 < occupied[around].mean() < 0.4
    furniture = inside(centres, office.furniture)
    beyond = ~ndimage.binary_dilation(walls | furniture, EIGHT)
    assert occupied[beyond].mean() < 0.001  # speckle only


def test_furniture_is_occupied_and_rooms_are_mostly_free(office, grid, centres):
    furniture = inside(centres, office.furniture)
    assert (grid.cells[furniture] == Cell.OCCUPIED).all()
    shadows = inside(centres, office.shadows)
    for name, room in office.rooms:
        interior = inside(centres, [room])
        away = interior & ~ndimage.binary_dilation(
            ~interior | furniture | shadows, EIGHT, iterations=2
        )
        free = grid.cells[away] == Cell.FREE
        assert free.mean() > 0.995, name
        assert away.sum() > 1000, name


def test_unknown_outside_the_scanned_area_and_in_the_shadow(office, grid, centres):
    scanned = inside(centres, office.scanned)
    assert (grid.cells[~scanned] == Cell.UNKNOWN).all()
    walls = inside(centres, office.walls)
    furniture = inside(centres, office.furniture)
    shadow = inside(centres, office.shadows) & ~walls & ~furniture
    assert shadow.sum() > 500 and (grid.cells[shadow] == Cell.UNKNOWN).all()
    # Where an exterior wall's outer face moved in, nobody saw it: unknown, not free.
    outside = ndimage.binary_dilation(~scanned, EIGHT)
    outer_face = walls & outside & ~ndimage.binary_dilation(scanned & ~walls, EIGHT)
    assert Cell.FREE not in grid.cells[outer_face]
    assert Cell.UNKNOWN in grid.cells[outer_face]


def test_speckle_in_free_space_and_free_specks_deep_in_the_walls(office, grid, centres):
    walls = inside(centres, office.walls)
    furniture = inside(centres, office.furniture)
    open_space = ~ndimage.binary_dilation(walls | furniture, EIGHT) & inside(
        centres, office.scanned
    )
    specks = open_space & (grid.cells == Cell.OCCUPIED)
    assert 10 <= specks.sum() <= 100
    count = ndimage.label(specks, EIGHT)[1]
    assert count == specks.sum()  # single cells, apart
    holes = (
        walls
        & (grid.cells == Cell.FREE)
        & ndimage.binary_erosion(ndimage.binary_erosion(walls, EIGHT), EIGHT)
    )
    assert 1 <= holes.sum() <= 50


def _free_components(grid, closed=None):
    free = grid.cells == Cell.FREE
    if closed is not None:
        free &= ~closed
    return ndimage.label(free, EIGHT)[0]


def test_no_wall_has_a_gap_rooms_meet_only_at_their_doors(office, grid, centres):
    """With the doorways closed (their openings and one cell round them), no 8-connected
    free path leads from any room to another: the ragged edges and the free specks opened
    no wall. With them open, every room is reachable from every other."""
    doors = ndimage.binary_dilation(inside(centres, office.doors), EIGHT)
    closed = _free_components(grid, doors)
    opened = _free_components(grid)
    seen_closed, seen_open = set(), set()
    for name, room in office.rooms:
        interior = inside(centres, [room]) & (grid.cells == Cell.FREE) & ~doors
        labels = np.unique(closed[interior])
        labels = labels[labels > 0]
        # The room's free cells are one region (a speck may cut off nothing bigger than a cell).
        biggest = max(labels, key=lambda k: np.count_nonzero(closed[interior] == k))
        assert np.count_nonzero(closed[interior] == biggest) > 0.99 * interior.sum(), name
        assert biggest not in seen_closed, name
        seen_closed.add(biggest)
        seen_open.update(np.unique(opened[interior]).tolist())
    assert len(seen_open - {0}) == 1


def test_doorways_stay_at_least_a_metre_wide(office, grid, centres):
    free = grid.cells == Cell.FREE
    for door in office.doors:
        (x0, y0), (x1, y1) = door[0], door[2]
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        along_x = (x1 - x0) > (y1 - y0)
        steps = np.arange(-1.0, 1.0, grid.resolution / 2)
        points = [(cx + s, cy) if along_x else (cx, cy + s) for s in steps]
        row, col = grid.transform.cell_of(np.array(points))
        edges = np.flatnonzero(np.diff(np.r_[0, free[row, col].astype(int), 0])).reshape(-1, 2)
        widest = (edges[:, 1] - edges[:, 0]).max() * grid.resolution / 2  # samples: half cells
        assert widest >= 1.0, door


def test_the_proposed_start_and_goal(office, grid, centres):
    """For maps/office.yaml: free, at least 0.6 m from any wall, speck or unknown cell, in
    different rooms, joined by space the robot fits through (0.3 m clear of everything) only
    through a doorway."""
    start, goal = office.start, office.goal
    assert (start, goal) == ((3.5, 2.5), (13.0, 9.0))
    t = grid.transform
    for point in (start, goal):
        row, col = t.cell_of(np.array(point))
        assert grid.cells[row, col] == Cell.FREE
        assert clearance(grid, centres, point) >= 0.6, point
    rooms = [name for name, room in office.rooms if PolygonPath(room).contains_point(start)]
    rooms += [name for name, room in office.rooms if PolygonPath(room).contains_point(goal)]
    assert rooms == ["lab", "office-3"]
    clear = ndimage.distance_transform_edt(~grid.blocked()) * grid.resolution >= 0.3
    doors = ndimage.binary_dilation(inside(centres, office.doors), EIGHT)
    for space, joined in ((clear, True), (clear & ~doors, False)):
        labels = ndimage.label(space, EIGHT)[0]
        a, b = labels[t.cell_of(np.array(start))], labels[t.cell_of(np.array(goal))]
        assert a > 0 and b > 0 and bool(a == b) is joined


@pytest.mark.parametrize("name", ["warehouse", "campus"])
def test_the_benchmark_plans_load(tmp_path, name):
    plan = rfp.PLANS[name]()
    rfp.write(plan, tmp_path / name, rfp.DEFAULT_SEED, None, False)
    grid = load_occupancy_grid(tmp_path / f"{name}.yaml")
    centres = grid.transform.cell_centres(*np.indices(grid.cells.shape))
    furniture = inside(centres, plan.furniture)
    assert (grid.cells[furniture] == Cell.OCCUPIED).all()
    counts = grid.counts()
    assert min(counts.values()) > 1000, counts
