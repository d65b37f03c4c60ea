"""The map_server loader fuzzed as an attacker would: random bytes as the image, PGM, PNG and
BMP headers with mutated dimensions, depths and maxvals over truncated or random data, and
mutated map_server YAMLs (hostile literals, damaged text, hostile image paths).

Whatever the input, loading succeeds or raises an InputError whose problems each name the
YAML, fit on one short line and are distinct; never another exception or a warning, never a
hang, and no image past MAX_CELLS is ever decoded (nothing huge is allocated for it).
"""

from __future__ import annotations

import json
import signal
import struct
import tracemalloc
import warnings
import zlib
from contextlib import contextmanager
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import ImageFile

from ballbotnav.errors import InputError
from ballbotnav.geometry.occupancy import Cell
from ballbotnav.io.map_server import MAX_CELLS, load_occupancy_grid

SETTINGS = settings(
    max_examples=150,
    deadline=5000,  # ms per example; the alarm below catches a real hang
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
PEAK = 64 * 2**20  # bytes traced (Python and numpy) while loading one fuzzed image...
PER_CELL = 16  # ... and per cell of an image decoded: its float shade, mask, cells, temporaries


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz-images")


def _ring(signum, frame):
    raise TimeoutError("the loader blocked for 10 s")


@contextmanager
def guarded():
    """A 10 s alarm, warnings as errors, and a record of every image Pillow decodes."""
    decoded: list[tuple[int, int]] = []
    real_load = ImageFile.ImageFile.load

    def load(self):
        decoded.append(self.size)
        return real_load(self)

    previous = signal.signal(signal.SIGALRM, _ring)
    signal.alarm(10)
    try:
        with warnings.catch_warnings(), mock.patch.object(ImageFile.ImageFile, "load", load):
            warnings.simplefilter("error")
            yield decoded
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _load_image(folder: Path, name: str, data: bytes) -> None:
    """Write ``data`` as the image of a map_server YAML and load it: it loads, or fails only
    as an InputError on the image field; no image past the cell limit is decoded."""
    (folder / name).write_bytes(data)
    path = folder / "grid.yaml"
    path.write_text(f"image: {name}\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.196\n")
    tracemalloc.start()
    try:
        with guarded() as decoded:
            try:
                grid = load_occupancy_grid(path)
            except InputError as exc:
                lines = [str(p) for p in exc.problems]
                assert len(lines) == 1, lines
                (problem,) = exc.problems
                assert (problem.source, problem.field) == (str(path), "image"), lines
                assert "\n" not in lines[0] and len(lines[0]) < 400, lines
            else:
                assert 0 < grid.cells.size <= MAX_CELLS
                assert set(np.unique(grid.cells).tolist()) <= {int(c) for c in Cell}
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert all(w * h <= MAX_CELLS for w, h in decoded), decoded
    # A header alone allocates nothing for its size; a decoded image (up to MAX_CELLS, which
    # a valid 5000 x 5000 header with interlaced data reaches) costs a bounded amount a cell.
    assert peak < PEAK + PER_CELL * sum(w * h for w, h in decoded), (peak, decoded)


MAGIC = [
    b"",
    b"\x89PNG\r\n\x1a\n",
    b"BM",
    b"P1",
    b"P2",
    b"P3",
    b"P4",
    b"P5",
    b"P6",
    b"Pf",
    b"GIF89a",
]


@SETTINGS
@given(prefix=st.sampled_from(MAGIC), body=st.binary(max_size=4096))
def test_random_bytes_as_the_image(folder, prefix, body):
    _load_image(folder, "random.img", prefix + body)


DIMENSIONS = st.one_of(
    st.integers(1, 40),  # small and valid: the decoders get to run
    st.integers(1, 40),
    st.integers(-3, 0),
    st.sampled_from([5000, 5001, 25_000_000, 2**31 - 1, 2**31, 2**32 - 1, 10**10]),
)


@st.composite
def pnm(draw):
    """A PBM/PGM/PPM: its magic, comments, dimensions and maxval (some absurd), then data of
    the right size, cut short or random."""
    magic = draw(st.sampled_from([b"P1", b"P2", b"P3", b"P4", b"P5", b"P6"]))
    width, height = draw(DIMENSIONS), draw(DIMENSIONS)
    maxval = draw(
        st.one_of(
            st.sampled_from([255, 255, 65535, 1, 2, 100, 256, 510]),
            st.sampled_from([0, 65536, -1, 10**12]),
        )
    )
    comment = draw(st.sampled_from([b"", b"", b"# CREATOR: fuzz\n", b"#", b"# no end"]))
    header = magic + b"\n" + comment + b"%d %d\n" % (width, height)
    if magic not in (b"P1", b"P4"):
        header += b"%d\n" % maxval
    cells = max(width, 0) * max(height, 0)
    channels = 3 if magic in (b"P3", b"P6") else 1
    if cells * channels <= 4096:
        if magic in (b"P1", b"P2", b"P3"):
            top = 1 if magic == b"P1" else max(1, min(maxval, 65535))
            values = draw(st.lists(st.integers(0, top + 1), max_size=cells * channels + 2))
            data = b" ".join(b"%d" % v for v in values)
        else:
            size = (cells + 7) // 8 if magic == b"P4" else cells * channels
            size *= 2 if maxval > 255 and magic != b"P4" else 1
            data = draw(st.sampled_from([b"\xfe" * size, b"\x00" * size, b"\xcd" * size, b""]))
            data = data[: draw(st.integers(0, len(data)))] if draw(st.booleans()) else data
    else:
        data = draw(st.binary(max_size=512))
    return header + data


@SETTINGS
@given(data=pnm())
def test_pnm_headers_with_mutated_dimensions_and_maxval(folder, data):
    _load_image(folder, "fuzz.pgm", data)


def _chunk(kind: bytes, data: bytes, crc: bool = True) -> bytes:
    check = zlib.crc32(kind + data) if crc else 0
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", check)


@st.composite
def png(draw):
    """A PNG with any IHDR (depth, colour type and size), perhaps a palette and a tRNS, and an
    IDAT of inflated zeros or random bytes, whole or cut."""
    width, height = draw(DIMENSIONS), draw(DIMENSIONS)
    width, height = max(width, 0) % 2**32, max(height, 0) % 2**32
    valid = [(8, 0), (16, 0), (1, 0), (8, 2), (16, 2), (8, 3), (4, 3), (8, 4), (8, 6)]
    depth, colour = draw(
        st.one_of(
            st.sampled_from(valid),
            st.tuples(st.sampled_from([1, 2, 4, 8, 16, 0, 3, 32]), st.integers(0, 7)),
        )
    )
    interlace = draw(st.sampled_from([0, 0, 1, 2]))
    out = b"\x89PNG\r\n\x1a\n"
    out += _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, interlace))
    if draw(st.booleans()):
        out += _chunk(b"PLTE", draw(st.binary(max_size=48)))
    if draw(st.booleans()):
        out += _chunk(b"tRNS", draw(st.binary(max_size=8)))
    raw = min(width * height * 8 + height, 20_000)
    payload = draw(st.sampled_from([b"\0" * raw, b"\xff" * raw, b""]))
    idat = zlib.compress(payload) if draw(st.booleans()) else draw(st.binary(max_size=256))
    idat = idat[: draw(st.integers(0, len(idat)))] if draw(st.booleans()) else idat
    out += _chunk(b"IDAT", idat, crc=draw(st.integers(0, 3)) > 0)
    if draw(st.booleans()):
        out += _chunk(b"IEND", b"")
    return out


@SETTINGS
@given(data=png())
def test_png_headers_with_mutated_dimensions_and_depths(folder, data):
    _load_image(folder, "fuzz.png", data)


@st.composite
def bmp(draw):
    """A BMP with any BITMAPINFOHEADER (negative height: top-down), bit count and
    compression, and pixel data of the right size, cut short or random."""
    width, height = draw(DIMENSIONS), draw(st.one_of(DIMENSIONS, st.integers(-40, -1)))
    width = max(-(2**31), min(width, 2**31 - 1))
    height = max(-(2**31), min(height, 2**31 - 1))
    bits = draw(st.sampled_from([1, 4, 8, 16, 24, 32, 0, 7, 64]))
    compression = draw(st.sampled_from([0, 0, 1, 2, 3, 4, 5, 6, 99]))
    colours = draw(st.sampled_from([0, 2, 16, 256, 2**20]))
    info = struct.pack(
        "<IiiHHIIiiII", 40, width, height, 1, bits, compression, 0, 2835, 2835, colours, 0
    )
    palette = draw(st.binary(max_size=1024)) if bits <= 8 else b""
    row = ((abs(width) * bits + 31) // 32) * 4
    size = min(row * abs(height), 8192)
    pixels = draw(st.sampled_from([b"\0" * size, b"\xfe" * size, b""]))
    pixels = pixels[: draw(st.integers(0, len(pixels)))] if draw(st.booleans()) else pixels
    offset = 14 + len(info) + len(palette)
    header = b"BM" + struct.pack("<IHHI", offset + len(pixels), 0, 0, offset)
    return header + info + palette + pixels


@SETTINGS
@given(data=bmp())
def test_bmp_headers_with_mutated_dimensions_and_depths(folder, data):
    _load_image(folder, "fuzz.bmp", data)


# --------------------------------------------------------------------------------------------
# The YAML

BASE = {
    "image": "ok.pgm",
    "resolution": 0.05,
    "origin": [-1.0, -2.0, 0.3],
    "negate": 0,
    "occupied_thresh": 0.65,
    "free_thresh": 0.196,
    "mode": "trinary",
}
LITERALS = [
    "1" + "0" * 400,
    "-" + "9" * 400,
    "9" * 5000,
    "1e400",
    "-.inf",
    ".nan",
    "0x" + "f" * 300,
    "0",
    "-1",
    "1e-400",
    "true",
    "null",
    "~",
    "'" + "x" * 100_000 + "'",
    "2024-01-01",
    "[" * 60 + "]" * 60,
    "{a: 1, a: 2}",
    "&x [*x]",
    "!!python/object:os.system ls",
    "*undefined",
    "{<<: 5}",
    "[]",
    "{}",
    "''",
    # hostile image paths
    "/dev/zero",
    "/proc/self/mem",
    ".",
    "/",
    "'ok.pgm\\0'",
    '"ok.pgm\\x00"',
    "'" + "../" * 500 + "ok.pgm'",
    "/etc/hostname",
    # harmless ones: the document may well load
    "0.1",
    "1",
    "Raw",
    "scale",
    "false",
    "[0, 0, 0]",
]
PLACEHOLDER = "@@HOSTILE@@"


def _paths(node, path=()):
    yield path
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*path, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _paths(value, (*path, index))


def _replace(document, path, value):
    if not path:
        return value
    copy = json.loads(json.dumps(document))
    target = copy
    for part in path[:-1]:
        target = target[part]
    target[path[-1]] = value
    return copy


@st.composite
def mutated(draw):
    """A map_server YAML with one node made hostile (or a key dropped), perhaps damaged as
    text."""
    doc = dict(BASE)
    if draw(st.booleans()):
        doc.pop(draw(st.sampled_from(sorted(doc))))
    if draw(st.integers(0, 9)) == 0:
        return yaml.safe_dump(doc, sort_keys=False)
    path = draw(st.sampled_from(list(_paths(doc))))
    literal = draw(st.sampled_from(LITERALS))
    flow = draw(st.booleans())
    text = yaml.safe_dump(
        _replace(doc, path, PLACEHOLDER), default_flow_style=flow, sort_keys=False, width=1 << 20
    )
    text = text.replace(PLACEHOLDER, literal)
    damage = draw(st.sampled_from(["none", "none", "duplicate", "cut", "insert"]))
    if damage == "duplicate" and not flow:
        text += text.splitlines()[0] + "\n"
    elif damage == "cut" and text:
        start = draw(st.integers(0, len(text) - 1))
        text = text[:start] + text[start + draw(st.integers(1, 20)) :]
    elif damage == "insert" and text:
        start = draw(st.integers(0, len(text)))
        junk = draw(st.sampled_from(["&a ", "*a ", "- ", ": ", "{", "]", "\t", "\x00", "\n  "]))
        text = text[:start] + junk + text[start:]
    return text


@SETTINGS
@given(text=mutated())
def test_mutated_map_server_yamls_fail_only_as_input_errors(folder, text):
    (folder / "ok.pgm").write_bytes(b"P5\n4 3\n255\n" + bytes([0, 254, 205, 254] * 3))
    path = folder / "grid.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    with guarded() as decoded:
        try:
            grid = load_occupancy_grid(path)
        except InputError as exc:
            lines = [str(p) for p in exc.problems]
            assert lines and all(p.source == str(path) for p in exc.problems), lines
            assert all("\n" not in line and len(line) < 400 for line in lines), lines
            assert len(set(lines)) == len(lines), lines
        else:
            assert grid.cells.shape == (3, 4)
    assert all(w * h <= MAX_CELLS for w, h in decoded), decoded
