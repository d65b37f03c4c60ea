"""Occupancy grids on the command line (issue 16): a bare map_server grid with --start and
--goal, a scenario file drawn on a grid, unknown space, and a placed run checked against the
image itself, independently of the placer's geometry."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from click.testing import CliRunner
from PIL import Image

from ballbotnav.cli import cli

RES = 0.05
SIZE = (100, 160)  # rows, cols: 5 m x 8 m
FREE, OCCUPIED, UNKNOWN = 254, 0, 205


def _image() -> np.ndarray:
    """Two rooms joined by a 1.2 m door, walls 0.2 m thick, a speckle, unknown space in the
    east room's north-east corner. Row 0 is the top (y = 5 m)."""
    img = np.full(SIZE, FREE, dtype=np.uint8)
    wall = int(0.2 / RES)
    img[:wall], img[-wall:], img[:, :wall], img[:, -wall:] = OCCUPIED, OCCUPIED, OCCUPIED, OCCUPIED

    def rows(y0: float, y1: float) -> slice:
        return slice(SIZE[0] - round(y1 / RES), SIZE[0] - round(y0 / RES))

    def cols(x0: float, x1: float) -> slice:
        return slice(round(x0 / RES), round(x1 / RES))

    img[rows(0.0, 1.9), cols(3.9, 4.1)] = OCCUPIED
    img[rows(3.1, 5.0), cols(3.9, 4.1)] = OCCUPIED
    img[rows(3.6, 4.8), cols(6.6, 7.8)] = UNKNOWN
    img[rows(1.0, 1.05), cols(2.0, 2.05)] = OCCUPIED  # one speckle cell
    return img


@pytest.fixture(scope="module")
def grid(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("grid")
    Image.fromarray(_image()).save(folder / "rooms.pgm")
    (folder / "rooms.yaml").write_text(
        "image: rooms.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return folder / "rooms.yaml"


def _blocked_squares(unknown_blocks: bool = True) -> shapely.Geometry:
    """The blocked cells read from the image by Nav2's rules, written out here on their own."""
    occupancy = 1.0 - _image() / 255.0
    blocked = occupancy >= 0.65
    if unknown_blocks:
        blocked |= occupancy > 0.196
    r, c = np.nonzero(blocked)
    y0 = (SIZE[0] - 1 - r) * RES
    x0 = c * RES
    boxes = shapely.box(x0, y0, x0 + RES, y0 + RES)
    outside = shapely.box(-100, -100, 108, 105).difference(shapely.box(0, 0, 8, 5))
    return shapely.union_all([*boxes, outside])


def _run(*args: str) -> object:
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_a_placed_run_on_a_grid_keeps_its_disc_off_every_blocked_cell(grid, tmp_path) -> None:
    policies = tmp_path / "rooms-policies.yaml"
    query = ["--start", "1.0,2.5", "--goal", "6.5,1.5"]
    placed = _run("place", grid, *query, "--samples", "0", "-o", policies, "--no-plots", "-q")
    assert placed.exit_code == 0, placed.output
    out = tmp_path / "out"
    ran = _run("simulate", grid, policies, *query, "-o", out, "--no-plots", "-q")
    assert ran.exit_code == 0, ran.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "reached"
    with open(out / "trajectory.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    xy = np.array([[float(r["x"]), float(r["y"])] for r in rows])
    assert xy[:, 0].min() < 3.0 and xy[:, 0].max() > 5.0  # it went through the door
    gaps = shapely.distance(_blocked_squares(), shapely.points(xy))
    assert gaps.min() >= summary["robot_radius"]
    # min_clearance is what the image says, to the grid's exactness near obstacles.
    assert summary["min_clearance"] == pytest.approx(gaps.min() - summary["robot_radius"], abs=1e-3)


def test_a_bare_grid_needs_a_start_and_a_goal(grid) -> None:
    result = _run("plan", grid, Path(__file__).parents[2] / "maps" / "paper-policies.yaml")
    assert result.exit_code == 2
    assert result.stderr.splitlines() == [
        f"error: {grid}: start: missing: a bare occupancy grid has none, give --start X,Y",
        f"error: {grid}: goal: missing: a bare occupancy grid has none, give --goal X,Y",
    ]


def test_a_start_in_unknown_space_is_refused_unless_unknown_is_free(grid, tmp_path) -> None:
    args = ["place", grid, "--start", "7.2,4.2", "--goal", "6.5,1.5", "--samples", "0", "-q"]
    refused = _run(*args, "-o", tmp_path / "a.yaml")
    assert refused.exit_code == 2
    assert refused.stderr.strip() == (
        f"error: {grid}: --start: the robot's disc (radius 0.185 m) there overlaps unknown "
        "space by 0.185 m"
    )
    assert not (tmp_path / "a.yaml").exists()
    allowed = _run(*args, "--unknown", "free", "-o", tmp_path / "b.yaml", "--no-plots")
    assert allowed.exit_code == 0, allowed.output


def test_a_scenario_drawn_on_a_grid_adds_its_named_obstacles(grid, tmp_path) -> None:
    scenario = tmp_path / "rooms-scenario.yaml"
    scenario.write_text(
        f"name: rooms\noccupancy: {{map: {grid}}}\nstart: {{position: [1.0, 2.5]}}\n"
        "goal: {position: [6.5, 1.5]}\n"
        "obstacles:\n  - {id: chair, polygon: [[2.0, 3.5], [2.4, 3.5], [2.4, 3.9], [2.0, 3.9]]}\n"
    )
    policies = tmp_path / "p.yaml"
    policies.write_text(
        "defaults: {ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1.0, speed: 0.3}\n"
        "policies:\n  - {id: ON_CHAIR, type: flow, goal: [2.6, 3.7], heading: 0}\n"
        "  - {id: CLEAR, type: flow, goal: [2.9, 2.5], heading: 0}\n"
    )
    result = _run("check-domains", scenario, policies, "--json")
    assert result.exit_code == 1  # no plan: the start is covered by nothing
    rows = {row["id"]: row for row in json.loads(result.stdout)["domains"]}
    assert rows["ON_CHAIR"]["collides"] == ["chair"] and rows["ON_CHAIR"]["removed"]
    assert not rows["CLEAR"]["removed"] and rows["CLEAR"]["clearance"] > 0.0
    # The chair blocks the start too.
    moved = _run("plan", scenario, policies, "--start", "2.2,3.7", "--no-plots")
    assert moved.exit_code == 2 and "overlaps obstacle chair" in moved.stderr


def test_a_map_in_centimetres_is_refused_before_any_work(tmp_path) -> None:
    world = tmp_path / "cm.yaml"
    world.write_text(
        "bounds: [0, 0, 1500, 1000]\nrobot_radius: 18.5\nstart: {position: [100, 100]}\n"
        "goal: {position: [1400, 900]}\n"
    )
    result = _run("place", world, "-o", tmp_path / "x.yaml")
    assert result.exit_code == 2
    assert result.stderr.strip() == (
        f"error: {world}: robot_radius: 18.5 m is no ballbot's radius (the CMU ballbot's is "
        "0.185 m, at most 2 m here): is the map in centimetres? ballbotnav's maps are in metres"
    )


def _png_header(width: int, height: int) -> bytes:
    """A PNG whose header says ``width`` x ``height`` px (no pixel data)."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = struct.pack(">I", zlib.crc32(kind + data))
        return struct.pack(">I", len(data)) + kind + data + crc

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IEND", b"")


GOOD = "resolution: 0.05\norigin: [0.0, 0.0, 0.0]\nfree_thresh: 0.196\n"
BAD_GRIDS = [
    # (id, image file to make, YAML text, field, message start)
    ("missing image", None, "image: none.pgm\n" + GOOD, "image", "cannot read none.pgm"),
    ("truncated PGM", "short", "image: g.pgm\n" + GOOD, "image",
     "cannot read g.pgm: damaged PGM data"),
    ("directory", "dir", "image: g.pgm\n" + GOOD, "image", "cannot read g.pgm: not a regular"),
    ("FIFO", "fifo", "image: g.pgm\n" + GOOD, "image", "cannot read g.pgm: not a regular"),
    ("resolution 0", "ok", "image: g.pgm\nresolution: 0\norigin: [0, 0, 0]\n", "resolution",
     "must be > 0"),
    ("resolution 10 m", "ok", "image: g.pgm\nresolution: 10\norigin: [0, 0, 0]\n", "resolution",
     "10 m a cell is coarser than the robot"),
    ("resolution 0.1 mm", "ok", "image: g.pgm\nresolution: 0.0001\norigin: [0, 0, 0]\n",
     "resolution", "0.0001 m a cell is finer than any SLAM map"),
    ("10^5 x 10^5 px", "huge", "image: g.png\n" + GOOD, "image",
     "100000 x 100000 px (1e+10 cells) would need about 400 GB"),
    ("NaN origin", "ok", "image: g.pgm\nresolution: 0.05\norigin: [0, .nan, 0]\n", "origin[1]",
     "must be a finite number"),
    ("thresholds out of order", "ok", "image: g.pgm\n" + GOOD.replace("0.196", "0.7"),
     "free_thresh", "must be below occupied_thresh"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("image", "text", "field", "message"), [b[1:] for b in BAD_GRIDS], ids=[b[0] for b in BAD_GRIDS]
)
@pytest.mark.parametrize("command", ["place", "simulate"])
def test_a_bad_grid_is_one_line_exit_2_and_no_output(
    tmp_path, command, image, text, field, message
) -> None:
    import os

    folder = tmp_path / "maps"
    folder.mkdir()
    pgm = folder / "g.pgm"
    if image == "ok":
        Image.fromarray(_image()).save(pgm)
    elif image == "short":
        Image.fromarray(_image()).save(pgm)
        pgm.write_bytes(pgm.read_bytes()[:-500])
    elif image == "dir":
        pgm.mkdir()
    elif image == "fifo":
        os.mkfifo(pgm)
    elif image == "huge":
        (folder / "g.png").write_bytes(_png_header(100_000, 100_000))
    grid = folder / "g.yaml"
    grid.write_text(text)
    query = ["--start", "1.0,2.5", "--goal", "6.5,1.5"]
    out = tmp_path / "out"
    if command == "place":
        result = _run("place", grid, *query, "-o", out / "p.yaml", "--samples", "0")
    else:
        policies = Path(__file__).parents[2] / "maps" / "paper-policies.yaml"
        result = _run("simulate", grid, policies, *query, "-o", out)
    assert result.exit_code == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"error: {grid}: {field}: {message}"), lines[0]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["maps"]  # no staging left either
