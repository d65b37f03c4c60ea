"""map_server occupancy grids (issue 16): the YAML's validation, Nav2's pixel rules mode by
mode, every image format on a grid of known geometry, where cells lie in the world, and every
bad file refused with one line naming the YAML, the field and what is wrong."""

from __future__ import annotations

import math
import os
import re
import signal
import struct
import tracemalloc
import warnings
import zlib
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from ballbotnav.errors import InputError
from ballbotnav.geometry.occupancy import Cell
from ballbotnav.io.files import read_bytes
from ballbotnav.io.map_server import (
    MAX_CELLS,
    MapServerParams,
    is_map_server_document,
    load_occupancy_grid,
    map_server_params,
    occupancy_from_document,
    occupancy_from_pixels,
    read_image,
)

F, O, U = int(Cell.FREE), int(Cell.OCCUPIED), int(Cell.UNKNOWN)


def params(**kw) -> MapServerParams:
    return MapServerParams(image=Path("unused.pgm"), resolution=0.05, origin=(0, 0, 0), **kw)


def problems_of(call, *args):
    with pytest.raises(InputError) as info:
        call(*args)
    return [(p.source, p.field, p.message) for p in info.value.problems]


def yaml_file(folder: Path, image: str = "x.pgm", extra: str = "", name: str = "x.yaml") -> Path:
    """A map_server YAML; free_thresh 0.196 unless ``extra`` gives one (ROS 1 map_saver's, so
    that grey 205 stays unknown)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    if "free_thresh" not in extra:
        extra += "free_thresh: 0.196\n"
    path.write_text(f"image: {image}\nresolution: 0.05\norigin: [0, 0, 0]\n{extra}")
    return path


def png(width: int, height: int, idat: bytes = b"", depth: int = 8, color: int = 0) -> bytes:
    """A PNG written chunk by chunk (any IHDR, however large)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    header = struct.pack(">IIBBBBB", width, height, depth, color, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")
    )


# --------------------------------------------------------------------------------------------
# Nav2's rules, one pixel at a time


def test_trinary_thresholds_a_pixels_darkness():
    shade = np.array([[1.0, 0.9, 0.75, 0.5, 0.35, 0.2, 0.0]])
    # occupancy = 1 - shade: 0, 0.1, 0.25 (= free_thresh), 0.5, 0.65 (= occupied_thresh), ...
    cells = occupancy_from_pixels(shade, np.ones_like(shade, bool), params())
    assert cells.tolist() == [[F, F, F, U, O, O, O]]
    assert cells.dtype == np.uint8 and cells.shape == shade.shape


def test_negate_makes_white_occupied():
    shade = np.array([[1.0, 0.9, 0.75, 0.5, 0.35, 0.2, 0.0]])
    cells = occupancy_from_pixels(shade, np.ones_like(shade, bool), params(negate=True))
    assert cells.tolist() == [[O, O, O, U, U, F, F]]


def test_scale_mode_keeps_three_states_as_trinary():
    shade = np.linspace(0.0, 1.0, 101)[None, :]
    opaque = np.ones_like(shade, bool)
    scale = occupancy_from_pixels(shade, opaque, params(mode="scale"))
    assert np.array_equal(scale, occupancy_from_pixels(shade, opaque, params()))
    assert set(np.unique(scale).tolist()) == {F, O, U}


def test_a_pixel_exactly_at_a_threshold_takes_its_side():
    """Grey levels whose occupancy equals a threshold exactly (in real numbers; float32 and
    1 - shade round them either way) count as at it; one level further they do not."""
    p = params(occupied_thresh=0.6, free_thresh=0.2)  # 0.6 = 153/255, 0.2 = 51/255
    grey = np.array([[204, 205, 203, 102, 101, 103]], dtype=np.float32)
    # occupancy 51/255 = 0.2, 50/255, 52/255, 153/255 = 0.6, 154/255, 152/255
    cells = occupancy_from_pixels(grey / 255, np.ones(grey.shape, bool), p)
    assert cells.tolist() == [[F, F, U, O, O, U]]
    negated = occupancy_from_pixels(
        (255 - grey) / 255,
        np.ones(grey.shape, bool),
        params(occupied_thresh=0.6, free_thresh=0.2, negate=True),
    )
    assert negated.tolist() == cells.tolist()


def test_thresholds_at_zero_and_one():
    shade = np.array([[0.0, 1.0, 0.5]])
    opaque = np.ones(shade.shape, bool)
    cells = occupancy_from_pixels(shade, opaque, params(occupied_thresh=1.0, free_thresh=0.0))
    assert cells.tolist() == [[O, F, U]]  # only pure black is occupied, only pure white free


@pytest.mark.parametrize("mode", ["trinary", "scale", "raw"])
@pytest.mark.parametrize("negate", [False, True])
def test_a_pixel_not_fully_opaque_is_unknown_in_every_mode(mode, negate):
    shade = np.array([[0.0, 0.05, 0.0, 0.05]])  # known in every mode when opaque
    opaque = np.array([[False, False, True, True]])
    cells = occupancy_from_pixels(shade, opaque, params(mode=mode, negate=negate))
    assert cells[0, :2].tolist() == [U, U]
    assert U not in cells[0, 2:].tolist()


@pytest.mark.parametrize("negate", [False, True])
def test_raw_reads_the_grey_level_as_percent(negate):
    levels = [0, 1, 25, 26, 64, 65, 100, 101, 205, 254, 255]
    shade = np.array([levels], dtype=np.float32) / 255
    cells = occupancy_from_pixels(
        shade, np.ones(shade.shape, bool), params(mode="raw", negate=negate)
    )
    # 0-25 % free (25 = free_thresh), 26-64 % unknown, 65-100 % occupied, above 100 unknown.
    assert cells.tolist() == [[F, F, F, U, U, O, O, U, U, U, U]]


def _reference(level: int, opaque: bool, p: MapServerParams) -> int:
    """The rules of the module's docstring for one 8-bit grey level, in exact arithmetic
    (the thresholds as the decimals they are written as)."""
    if not opaque:
        return U
    if p.mode == "raw":
        if level > 100:
            return U
        occupancy = Fraction(level, 100)
    else:
        occupancy = Fraction(level, 255) if p.negate else Fraction(255 - level, 255)
    if occupancy >= Fraction(repr(p.occupied_thresh)):
        return O
    if occupancy <= Fraction(repr(p.free_thresh)):
        return F
    return U


def test_the_vectorized_rules_agree_with_an_exact_pixel_by_pixel_reference():
    """Every 8-bit level, opaque or not, under thresholds some of which some levels meet
    exactly (0.2 = 51/255, 0.6 = 153/255, 0.25 and 0.65 in raw mode)."""
    levels = np.tile(np.arange(256), 2).reshape(2, 256)
    shade = (levels / 255).astype(np.float32)
    opaque = np.ones(levels.shape, dtype=bool)
    opaque[1, ::3] = False
    for mode in ("trinary", "scale", "raw"):
        for negate in (False, True):
            for free, occupied in ((0.25, 0.65), (0.196, 0.65), (0.2, 0.6), (0.49, 0.51)):
                p = params(mode=mode, negate=negate, free_thresh=free, occupied_thresh=occupied)
                cells = occupancy_from_pixels(shade, opaque, p)
                expected = [
                    [_reference(int(v), bool(a), p) for v, a in zip(rv, ra, strict=True)]
                    for rv, ra in zip(levels, opaque, strict=True)
                ]
                assert cells.tolist() == expected, (mode, negate, free, occupied)


# --------------------------------------------------------------------------------------------
# The YAML


def test_defaults_and_the_image_relative_to_the_yaml(tmp_path):
    doc = {"image": "grid.pgm", "resolution": 0.05, "origin": [-10, -10, 0]}
    got = map_server_params(doc, str(tmp_path / "maps" / "x.yaml"))
    assert got == MapServerParams(
        image=tmp_path / "maps" / "grid.pgm",
        resolution=0.05,
        origin=(-10.0, -10.0, 0.0),
        negate=False,
        occupied_thresh=0.65,
        free_thresh=0.25,
        mode="trinary",
    )
    absolute = map_server_params({**doc, "image": "/data/g.png"}, "maps/x.yaml")
    assert absolute.image == Path("/data/g.png")


@pytest.mark.parametrize(
    ("value", "expected"), [(0, False), (1, True), (True, True), (False, False)]
)
def test_negate_as_nav2_reads_it(value, expected):
    doc = {"image": "g.pgm", "resolution": 0.05, "origin": [0, 0, 0], "negate": value}
    assert map_server_params(doc, "x.yaml").negate is expected


@pytest.mark.parametrize("mode", ["trinary", "Scale", "RAW"])
def test_the_mode_in_any_letter_case(mode):
    doc = {"image": "g.pgm", "resolution": 0.05, "origin": [0, 0, 0], "mode": mode}
    assert map_server_params(doc, "x.yaml").mode == mode.lower()


def test_other_keys_are_ignored_as_nav2_ignores_them():
    doc = {"image": "g.pgm", "resolution": 0.05, "origin": [0, 0, 0], "elevation_image": "e.pgm"}
    assert map_server_params(doc, "x.yaml").resolution == 0.05


BASE = {"image": "g.pgm", "resolution": 0.05, "origin": [0, 0, 0]}
UNIT = "is the resolution in another unit? map_server's is metres per cell"
BAD_FIELDS = [
    ({"resolution": 0}, "resolution", "must be > 0, got 0"),
    ({"resolution": -0.05}, "resolution", "must be > 0, got -0.05"),
    (
        {"resolution": 0.0001},
        "resolution",
        f"0.0001 m a cell is finer than any SLAM map: {UNIT}",
    ),
    ({"resolution": 5}, "resolution", f"5 m a cell is coarser than the robot: {UNIT}"),
    ({"resolution": "5cm"}, "resolution", "expected number, got string"),
    ({"origin": [0, 0]}, "origin", "needs exactly 3 values, got 2"),
    ({"origin": [0, 0, 0, 0]}, "origin", "needs exactly 3 values, got 4"),
    ({"origin": [0, math.nan, 0]}, "origin[1]", "must be a finite number"),
    ({"origin": [0, 0, math.inf]}, "origin[2]", "must be a finite number"),
    ({"origin": [2e6, 0, 0]}, "origin[0]", "must be <= 1000000, got 2000000.0"),
    (
        {"free_thresh": 0.7},
        "free_thresh",
        "must be below occupied_thresh (0.65, the default), got 0.7",
    ),
    (
        {"free_thresh": 0.5, "occupied_thresh": 0.5},
        "free_thresh",
        "must be below occupied_thresh (0.5), got 0.5",
    ),
    ({"occupied_thresh": 1.5}, "occupied_thresh", "must be <= 1, got 1.5"),
    ({"free_thresh": -0.1}, "free_thresh", "must be >= 0, got -0.1"),
    ({"mode": "ternary"}, "mode", "must be one of trinary, scale, raw, got 'ternary'"),
    ({"mode": 3}, "mode", "expected string, got number"),
    ({"negate": 2}, "negate", "must be one of 0, 1, true, false, got 2"),
    ({"negate": "yes!"}, "negate", "must be one of 0, 1, true, false, got 'yes!'"),
    ({"image": ""}, "image", "must not be empty"),
    ({"image": 7}, "image", "expected string, got number"),
]


@pytest.mark.parametrize(
    ("change", "field", "message"), BAD_FIELDS, ids=[c[2][:40] for c in BAD_FIELDS]
)
def test_each_bad_field_is_one_line(change, field, message):
    assert problems_of(map_server_params, {**BASE, **change}, "m.yaml") == [
        ("m.yaml", field, message)
    ]


def test_missing_fields_and_not_a_mapping():
    assert problems_of(map_server_params, {"negate": 0}, "m.yaml") == [
        ("m.yaml", "image", "missing required field"),
        ("m.yaml", "origin", "missing required field"),
        ("m.yaml", "resolution", "missing required field"),
    ]
    assert problems_of(map_server_params, [1, 2], "m.yaml") == [
        ("m.yaml", "", "expected mapping, got list")
    ]


def test_every_problem_of_a_bad_yaml_at_once(tmp_path):
    path = tmp_path / "maps" / "x.yaml"
    path.parent.mkdir()
    path.write_text(
        "image: nowhere.pgm\nresolution: 0.0001\norigin: [0, .nan]\nnegate: 2\n"
        "free_thresh: 0.9\nmode: Fancy\nmode_b: ignored\n"
    )
    s = str(path)
    assert problems_of(load_occupancy_grid, path) == [
        (s, "negate", "must be one of 0, 1, true, false, got 2"),
        (s, "origin", "needs exactly 3 values, got 2"),
        (s, "origin[1]", "must be a finite number"),
        (s, "resolution", f"0.0001 m a cell is finer than any SLAM map: {UNIT}"),
        (s, "free_thresh", "must be below occupied_thresh (0.65, the default), got 0.9"),
        (s, "mode", "must be one of trinary, scale, raw, got 'Fancy'"),
        (s, "image", "cannot read nowhere.pgm: No such file or directory"),
    ]


def test_a_bad_yaml_with_a_bad_image_reports_both(tmp_path):
    folder = tmp_path / "maps"
    path = yaml_file(folder, "big.png", "free_thresh: 0.9\n")
    (folder / "big.png").write_bytes(png(100_000, 100_000))
    assert [p[1] for p in problems_of(load_occupancy_grid, path)] == ["free_thresh", "image"]
    # The image's header is read, its pixels are not: a bad YAML costs no decoding.


def test_is_map_server_document():
    assert is_map_server_document({"image": "m.pgm", "resolution": 0.05})
    assert not is_map_server_document({"bounds": [0, 0, 1, 1], "start": {}, "goal": {}})
    assert not is_map_server_document({"image": "m.pgm"})
    assert not is_map_server_document(["image", "resolution"])
    assert not is_map_server_document(None)


# --------------------------------------------------------------------------------------------
# Images of known geometry, in every format

# A 12 x 16 grid (rows x cols): occupied border, free room, an unknown block, a black box.
GEOMETRY = np.full((12, 16), F, dtype=np.uint8)
GEOMETRY[[0, -1], :] = O
GEOMETRY[:, [0, -1]] = O
GEOMETRY[2:5, 9:14] = U
GEOMETRY[7:10, 3:6] = O
GREY = np.choose(GEOMETRY, [254, 0, 205]).astype(np.uint8)  # map_saver's levels


def p2(grey: np.ndarray, maxval: int = 255) -> bytes:
    """A plain (P2) PGM written by hand, with a comment, values wrapped over lines."""
    rows, cols = grey.shape
    lines = ["P2", "# CREATOR: test", f"{cols} {rows}", str(maxval)]
    values = [str(int(v)) for v in grey.reshape(-1)]
    lines += [" ".join(values[i : i + 17]) for i in range(0, len(values), 17)]
    return ("\n".join(lines) + "\n").encode()


def p5(grey: np.ndarray, maxval: int = 255) -> bytes:
    rows, cols = grey.shape
    header = f"P5\n# CREATOR: test 0.050 m/pix\n{cols} {rows}\n{maxval}\n".encode()
    data = grey.astype(">u2" if maxval > 255 else np.uint8).tobytes()
    return header + data


def _palette(index: np.ndarray, greys: list[int]) -> Image.Image:
    """A palette ("P") image of the given indices into a palette of greys."""
    image = Image.frombytes("P", index.shape[::-1], index.astype(np.uint8).tobytes())
    image.putpalette([v for g in greys for v in (g, g, g)])
    return image


def _grey16(grey8: np.ndarray) -> np.ndarray:
    return grey8.astype(np.uint32) * 257  # 0 -> 0, 255 -> 65535


def _image_bytes(kind: str) -> tuple[str, bytes | Image.Image]:
    g = GREY
    rgb = np.stack([g, g, g], axis=-1)
    if kind == "pgm-p5":
        return "m.pgm", p5(g)
    if kind == "pgm-p2":
        return "m.pgm", p2(g)
    if kind == "pgm-p5-16":
        return "m.pgm", p5(_grey16(g), 65535)
    if kind == "pgm-p2-16":
        return "m.pgm", p2(_grey16(g), 65535)
    if kind == "pgm-p5-maxval-510":
        return "m.pgm", p5(g.astype(np.uint32) * 2, 510)
    if kind == "png-L":
        return "m.png", Image.fromarray(g)
    if kind == "png-I16":
        return "m.png", Image.fromarray(_grey16(g).astype(np.uint16))
    if kind == "png-RGB":
        return "m.png", Image.fromarray(rgb)
    if kind == "png-P":
        return "m.png", _palette(
            np.unique(g, return_inverse=True)[1].reshape(g.shape), [0, 205, 254]
        )
    if kind == "bmp-L":
        return "m.bmp", Image.fromarray(g)
    if kind == "bmp-RGB":
        return "m.bmp", Image.fromarray(rgb)
    raise AssertionError(kind)


FORMATS = [
    "pgm-p5",
    "pgm-p2",
    "pgm-p5-16",
    "pgm-p2-16",
    "pgm-p5-maxval-510",
    "png-L",
    "png-I16",
    "png-RGB",
    "png-P",
    "bmp-L",
    "bmp-RGB",
]


@pytest.mark.parametrize("kind", FORMATS)
def test_every_format_gives_the_geometry(tmp_path, kind):
    name, content = _image_bytes(kind)
    if isinstance(content, Image.Image):
        content.save(tmp_path / name)
    else:
        (tmp_path / name).write_bytes(content)
    grid = load_occupancy_grid(yaml_file(tmp_path, name))
    assert grid.cells.tolist() == GEOMETRY.tolist()
    assert grid.transform.shape == GEOMETRY.shape


def test_negated_grid(tmp_path):
    (tmp_path / "m.pgm").write_bytes(p5(255 - GREY))
    grid = load_occupancy_grid(yaml_file(tmp_path, "m.pgm", "negate: 1\n"))
    assert grid.cells.tolist() == GEOMETRY.tolist()


def test_raw_grid(tmp_path):
    raw = np.choose(GEOMETRY, [0, 100, 255]).astype(np.uint8)  # map_saver's raw levels
    (tmp_path / "m.pgm").write_bytes(p5(raw))
    grid = load_occupancy_grid(yaml_file(tmp_path, "m.pgm", "mode: raw\n"))
    assert grid.cells.tolist() == GEOMETRY.tolist()


def test_nav2s_default_free_thresh_reads_map_savers_unknown_as_free_and_says_so(tmp_path, caplog):
    """Nav2's map_saver writes free_thresh 0.25 beside unknown grey 205 (occupancy 0.196):
    Nav2 loads those cells as free, so does the loader, and it logs a warning."""
    (tmp_path / "m.pgm").write_bytes(p5(GREY))
    with caplog.at_level("WARNING", logger="ballbotnav.io.map_server"):
        grid = load_occupancy_grid(yaml_file(tmp_path, "m.pgm", "free_thresh: 0.25\n"))
    assert grid.cells.tolist() == np.where(GEOMETRY == U, F, GEOMETRY).tolist()
    (record,) = caplog.records
    assert record.getMessage() == (
        f"{tmp_path / 'x.yaml'}: free_thresh 0.25 reads the 15 cells of grey 205 (map_saver's"
        " unknown) as free space, as Nav2 does; ROS 1 map_saver's free_thresh, 0.196, keeps"
        " them unknown"
    )
    caplog.clear()
    with caplog.at_level("WARNING", logger="ballbotnav.io.map_server"):
        grid = load_occupancy_grid(yaml_file(tmp_path, "m.pgm"))
    assert grid.counts()["unknown"] == 15 and not caplog.records


@pytest.mark.parametrize("kind", ["LA", "RGBA", "P"])
def test_transparent_pixels_are_unknown(tmp_path, kind):
    """A free room drawn with alpha: its transparent half is unknown, whatever its colour."""
    grey = np.full((6, 8), 254, dtype=np.uint8)
    grey[:, 0] = 0  # a wall, opaque
    alpha = np.full(grey.shape, 255, dtype=np.uint8)
    alpha[:, 4:] = 0
    alpha[0, 2] = 254  # not fully opaque either
    if kind == "LA":
        image = Image.fromarray(np.stack([grey, alpha], axis=-1))
    elif kind == "RGBA":
        image = Image.fromarray(np.stack([grey, grey, grey, alpha], axis=-1))
    else:  # a palette whose entry 2 is transparent
        index = np.where(alpha == 255, np.where(grey == 0, 0, 1), 2)
        image = _palette(index, [0, 254, 254])
    image.save(tmp_path / "m.png", **({"transparency": 2} if kind == "P" else {}))
    assert Image.open(tmp_path / "m.png").mode == kind
    cells = load_occupancy_grid(yaml_file(tmp_path, "m.png")).cells
    expected = np.where(alpha == 255, np.where(grey == 0, O, F), U)
    assert cells.tolist() == expected.tolist()


def test_colour_is_the_mean_of_its_channels_as_nav2_takes_it(tmp_path):
    """Pure red, green and blue all have mean 85 (occupancy 0.667: occupied), where pure
    green's luma (150, occupancy 0.41) would be unknown; cyan's mean is 170 (occupancy 0.333:
    unknown)."""
    colours = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255], [0, 255, 255], [255, 255, 255]]])
    Image.fromarray(colours.astype(np.uint8)).save(tmp_path / "m.png")
    cells = load_occupancy_grid(yaml_file(tmp_path, "m.png")).cells
    assert cells.tolist() == [[O, O, O, U, F]]


def test_sixteen_bits_are_read_at_sixteen_bits(tmp_path):
    """Around occupied_thresh 0.65 (shade 0.35 = 22937.25 / 65535) one 16-bit level decides;
    both levels are the same 8-bit grey (89)."""
    levels = np.array([[22937, 22938]], dtype=np.uint16)
    Image.fromarray(levels).save(tmp_path / "m.png")
    (tmp_path / "m.pgm").write_bytes(p5(levels, 65535))
    for name in ("m.png", "m.pgm"):
        shade, _ = read_image(tmp_path / name, str(tmp_path / "x.yaml"))
        assert shade[0].tolist() == pytest.approx([22937 / 65535, 22938 / 65535], abs=1e-7)
        assert load_occupancy_grid(yaml_file(tmp_path, name)).cells.tolist() == [[O, U]]


def test_read_image_returns_shade_and_opacity(tmp_path):
    grey = np.array([[0, 51, 255]], dtype=np.uint8)
    alpha = np.array([[255, 0, 255]], dtype=np.uint8)
    Image.fromarray(np.stack([grey, alpha], axis=-1)).save(tmp_path / "m.png")
    shade, opaque = read_image(tmp_path / "m.png", str(tmp_path / "x.yaml"))
    assert shade.dtype == np.float32 and opaque.dtype == bool
    assert shade[0].tolist() == pytest.approx([0.0, 0.2, 1.0])
    assert opaque.tolist() == [[True, False, True]]


# --------------------------------------------------------------------------------------------
# Where the cells lie


def test_row_zero_is_the_top_of_the_image(tmp_path):
    grey = np.full((3, 4), 254, dtype=np.uint8)
    grey[0, 0] = 0  # top-left pixel
    (tmp_path / "m.pgm").write_bytes(p5(grey))
    grid = load_occupancy_grid(yaml_file(tmp_path, "m.pgm"))
    assert grid.cells[0, 0] == O and grid.cells.sum() == O
    # With origin (0, 0) the top-left pixel is the one at the top of the map (largest y).
    centre = grid.transform.cell_centres(0, 0)
    assert centre.tolist() == pytest.approx([0.025, 3 * 0.05 - 0.025])


def test_the_tb3_origin_convention(tmp_path):
    """map_server's origin is the lower-left corner of the lower-left pixel (as the TurtleBot3
    sandbox's 384 x 384 px at 5 cm, origin (-10, -10, 0)): that pixel covers
    [-10, -9.95] x [-10, -9.95]."""
    grey = np.full((384, 384), 205, dtype=np.uint8)
    grey[-1, 0] = 0
    grey[0, -1] = 254
    (tmp_path / "tb3.pgm").write_bytes(p5(grey))
    path = tmp_path / "tb3.yaml"
    path.write_text(
        "image: tb3.pgm\nresolution: 0.050000\norigin: [-10.000000, -10.000000, 0.000000]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    grid = load_occupancy_grid(path)
    t = grid.transform
    assert grid.cells[-1, 0] == O and grid.cells[0, -1] == F
    assert t.cell_centres(383, 0).tolist() == pytest.approx([-9.975, -9.975])
    assert t.bounds == pytest.approx((-10.0, -10.0, 9.2, 9.2))
    row, col = t.cell_of([[-9.999, -9.999], [9.199, 9.199]])
    assert row.tolist() == [383, 0] and col.tolist() == [0, 383]
    assert grid.counts() == {"free": 1, "occupied": 1, "unknown": 384 * 384 - 2}


@pytest.mark.parametrize("yaw", [0.0, 0.3, -1.2, math.pi / 2])
def test_with_yaw_a_known_pixel_lands_where_the_transform_says(tmp_path, yaw):
    rows, cols, res, x0, y0 = 5, 7, 0.1, 2.0, -1.0
    grey = np.full((rows, cols), 254, dtype=np.uint8)
    grey[1, 5] = 0  # the one occupied pixel: row 1 from the top, column 5
    (tmp_path / "m.pgm").write_bytes(p5(grey))
    path = tmp_path / "m.yaml"
    path.write_text(f"image: m.pgm\nresolution: {res}\norigin: [{x0}, {y0}, {yaw!r}]\n")
    grid = load_occupancy_grid(path)
    # By hand: the pixel's centre in the grid frame, rotated by yaw about the origin.
    u, v = (5 + 0.5) * res, (rows - 1 - 1 + 0.5) * res
    expected = [
        x0 + u * math.cos(yaw) - v * math.sin(yaw),
        y0 + u * math.sin(yaw) + v * math.cos(yaw),
    ]
    centre = grid.transform.cell_centres(1, 5)
    assert centre.tolist() == pytest.approx(expected)
    row, col = grid.transform.cell_of(centre)
    assert grid.cells[row, col] == O
    assert grid.transform.yaw == yaw and grid.transform.origin == (x0, y0)


# --------------------------------------------------------------------------------------------
# Bad images: one line each, on the YAML's image field


@pytest.fixture
def alarm():
    """Fail, instead of hanging the run, when a call blocks for 10 s (e.g. opening a FIFO)."""

    def ring(signum, frame):
        raise TimeoutError("the call blocked")

    previous = signal.signal(signal.SIGALRM, ring)
    signal.alarm(10)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def test_a_missing_image(tmp_path):
    path = yaml_file(tmp_path / "maps")
    assert problems_of(load_occupancy_grid, path) == [
        (str(path), "image", "cannot read x.pgm: No such file or directory")
    ]


def test_a_missing_image_on_the_command_line_form(tmp_path, monkeypatch):
    """The brief's example, from the folder above maps/: `maps/x.yaml: image: ...`."""
    monkeypatch.chdir(tmp_path)
    yaml_file(tmp_path / "maps")
    with pytest.raises(InputError) as info:
        load_occupancy_grid("maps/x.yaml")
    assert str(info.value) == "maps/x.yaml: image: cannot read x.pgm: No such file or directory"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs and SIGALRM")
def test_image_paths_that_are_not_regular_files_are_refused_before_opening(tmp_path, alarm):
    folder = tmp_path / "maps"
    folder.mkdir()
    os.mkfifo(folder / "fifo.pgm")
    (folder / "dir.pgm").mkdir()
    cases = [
        ("fifo.pgm", "cannot read fifo.pgm: not a regular file (a FIFO)"),
        ("dir.pgm", "cannot read dir.pgm: not a regular file (a directory)"),
        ("/dev/zero", "cannot read /dev/zero: not a regular file (a character device)"),
    ]
    for image, message in cases:
        path = yaml_file(folder, image)
        assert problems_of(load_occupancy_grid, path) == [(str(path), "image", message)]


@pytest.mark.skipif(not os.path.exists("/proc/self/mem"), reason="needs Linux's /proc")
def test_an_image_that_cannot_be_read():
    """/proc/self/mem is a "regular" file that gives EIO when read at offset 0."""
    assert problems_of(read_image, "/proc/self/mem", "m.yaml") == [
        ("m.yaml", "image", "cannot read /proc/self/mem: Input/output error")
    ]


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads any file")
def test_an_image_without_read_permission(tmp_path):
    image = tmp_path / "x.pgm"
    image.write_bytes(p5(GREY))
    image.chmod(0)
    path = yaml_file(tmp_path)
    assert problems_of(load_occupancy_grid, path) == [
        (str(path), "image", "cannot read x.pgm: Permission denied")
    ]


def test_read_bytes_refuses_past_its_limit_and_names_the_referring_field(tmp_path):
    image = tmp_path / "x.pgm"
    image.write_bytes(b"P5" + b"\0" * 98)
    assert read_bytes(image, limit=100) == image.read_bytes()
    with pytest.raises(InputError) as info:
        read_bytes(image, "image", 99, named_in=("m.yaml", "image"), shown_as="x.pgm")
    assert (
        str(info.value)
        == "m.yaml: image: cannot read x.pgm: file too large (100 bytes; at most 99)"
    )
    with pytest.raises(InputError) as info:
        read_bytes(image, limit=99)
    assert str(info.value) == f"{image}: file too large (100 bytes; at most 99)"


GARBLED = [
    ("e.pgm", b"", "cannot read e.pgm: an empty file, not a PNG, PGM or BMP image"),
    ("g.pgm", b"hello world", "cannot read g.pgm: not a PNG, PGM or BMP image"),
    ("g.png", b"GIF89a" + b"\0" * 20, "cannot read g.png: not a PNG, PGM or BMP image"),
    ("z.pgm", b"P5\n0 5\n255\n", "0 x 5 px: an image without pixels"),
    ("z.png", png(7, 0), "7 x 0 px: an image without pixels"),
]


@pytest.mark.parametrize(("name", "data", "message"), GARBLED, ids=[g[0] for g in GARBLED])
def test_empty_and_garbage_images(tmp_path, name, data, message):
    (tmp_path / name).write_bytes(data)
    path = yaml_file(tmp_path, name)
    assert problems_of(load_occupancy_grid, path) == [(str(path), "image", message)]


def test_a_jpeg_or_gif_is_not_decoded(tmp_path):
    Image.fromarray(GREY).save(tmp_path / "m.gif")
    Image.fromarray(GREY).save(tmp_path / "m.jpg")
    for name in ("m.gif", "m.jpg"):
        path = yaml_file(tmp_path, name)
        assert problems_of(load_occupancy_grid, path) == [
            (str(path), "image", f"cannot read {name}: not a PNG, PGM or BMP image")
        ]


# The decoder's own words (Pillow's) stand in the parentheses.
DAMAGED = [
    ("t.pgm", p5(GREY)[:-30], r"cannot read t\.pgm: damaged PGM data \(.*truncated.*\)"),
    ("t2.pgm", p2(GREY)[:-40], r"cannot read t2\.pgm: damaged PGM data \(.+\)"),
    (
        "m0.pgm",
        b"P5\n3 3\n0\n" + b"\0" * 9,
        r"cannot read m0\.pgm: a damaged PGM header \(.*maxval.*\)",
    ),
    (
        "m9.pgm",
        b"P5\n3 3\n70000\n" + b"\0" * 18,
        r"cannot read m9\.pgm: a damaged PGM header \(.*maxval.*\)",
    ),
    ("h.pgm", b"P5\n3", r"cannot read h\.pgm: a damaged PGM header \(.+\)"),
    (
        "v.pgm",
        p2(GREY).replace(b" 254 ", b" 999 ", 1),
        r"cannot read v\.pgm: damaged PGM data \(.+\)",
    ),
    ("b.png", png(4, 4, b"not zlib"), r"cannot read b\.png: damaged PNG data \(.+\)"),
    (
        "c.png",
        b"\x89PNG\r\n\x1a\n" + b"\0" * 30,
        r"cannot read c\.png: a damaged PNG header \(.+\)",
    ),
    ("d.bmp", b"BM" + b"\xff" * 60, r"cannot read d\.bmp: a damaged BMP header \(.+\)"),
]


@pytest.mark.parametrize(("name", "data", "pattern"), DAMAGED, ids=[d[0] for d in DAMAGED])
def test_truncated_and_damaged_images_name_the_image(tmp_path, name, data, pattern):
    (tmp_path / name).write_bytes(data)
    path = yaml_file(tmp_path, name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ((source, field, message),) = problems_of(load_occupancy_grid, path)
    assert (source, field) == (str(path), "image")
    assert re.fullmatch(pattern, message), message
    assert "\n" not in message and len(message) < 200


HUGE = [
    (
        "huge.png",
        png(100_000, 100_000),
        "100000 x 100000 px (1e+10 cells) would need about 400 GB to plan on (about 40 bytes"
        " a cell); at most 25000000 cells",
    ),
    (
        "huge.pgm",
        b"P5\n6000 5000\n255\n",
        "6000 x 5000 px (3e+07 cells) would need about 1.2 GB to plan on (about 40 bytes a"
        " cell); at most 25000000 cells",
    ),
    (
        "huge.bmp",
        b"BM"
        + struct.pack("<IHHIIiiHHIIiiII", 0, 0, 0, 54, 40, 30000, 30000, 1, 8, 0, 0, 0, 0, 0, 0),
        "30000 x 30000 px (9e+08 cells) would need about 36 GB to plan on (about 40 bytes a"
        " cell); at most 25000000 cells",
    ),
    (
        "widest.png",
        png(2**31 - 1, 2**31 - 1),
        "2147483647 x 2147483647 px (4.61e+18 cells) would need about 1.84e+11 GB to plan on"
        " (about 40 bytes a cell); at most 25000000 cells",
    ),
]


@pytest.mark.parametrize(("name", "data", "message"), HUGE, ids=[h[0] for h in HUGE])
def test_images_past_the_cell_limit_are_refused_from_their_header(tmp_path, name, data, message):
    """No pixel decoded, nothing large allocated, and Pillow's decompression-bomb error or
    warning (above 89 and 179 million pixels) never reaches the user."""
    (tmp_path / name).write_bytes(data)
    path = yaml_file(tmp_path, name)
    tracemalloc.start()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert problems_of(load_occupancy_grid, path) == [(str(path), "image", message)]
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 8 * 2**20


def test_a_compression_bomb_is_refused_before_it_is_inflated(tmp_path):
    """400 kB of PNG that would inflate to 400 million pixels (400 MB)."""
    rows = 20_000
    idat = zlib.compress(b"\0" * (rows + 1) * 1000, 9) * 1  # only its header matters
    (tmp_path / "bomb.png").write_bytes(png(20_000, rows, idat))
    path = yaml_file(tmp_path, "bomb.png")
    tracemalloc.start()
    try:
        ((_, field, message),) = problems_of(load_occupancy_grid, path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert field == "image" and message.startswith("20000 x 20000 px (4e+08 cells)")
    assert peak < 8 * 2**20


def test_an_image_just_within_the_limit_loads(tmp_path):
    """Shaped to MAX_CELLS exactly (5000 x 5000): accepted."""
    (tmp_path / "m.pgm").write_bytes(b"P5\n5000 5000\n255\n" + b"\xfe" * 25_000_000)
    grid = load_occupancy_grid(yaml_file(tmp_path, "m.pgm"))
    assert grid.cells.shape == (5000, 5000) and grid.counts()["free"] == MAX_CELLS


def test_occupancy_from_document_needs_the_yaml_source_for_the_image(tmp_path):
    (tmp_path / "m.pgm").write_bytes(p5(GREY))
    doc = {"image": "m.pgm", "resolution": 0.1, "origin": [1, 2, 0], "free_thresh": 0.196}
    grid = occupancy_from_document(doc, str(tmp_path / "any.yaml"))
    assert grid.cells.tolist() == GEOMETRY.tolist()
    assert grid.resolution == 0.1 and grid.source == str(tmp_path / "any.yaml")


def test_a_grid_path_too_long_to_open_is_named_by_its_two_ends(tmp_path: Path) -> None:
    """Found by the loaders' fuzzing: a 400-character grid path was echoed whole."""
    from ballbotnav.io.maps import load_map

    name = "a" * 200 + "b" * 200
    scenario = tmp_path / "m.yaml"
    scenario.write_text(f"occupancy: {{map: {name}}}\n")
    with pytest.raises(InputError) as caught:
        load_map(scenario)
    (line,) = [str(p) for p in caught.value.problems if p.field == "occupancy.map"]
    assert len(line) < 200 + len(str(scenario))
    assert "aaaa..." in line and "...bbbb" in line
