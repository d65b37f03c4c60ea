"""ROS map_server occupancy grids: the YAML that ``map_saver`` writes beside its image, as
Nav2's ``map_io`` loads it, read into an :class:`~ballbotnav.geometry.occupancy.OccupancyGrid`.

Two steps, kept apart as in Nav2: :func:`map_server_params` validates the YAML into
:class:`MapServerParams` (Nav2's ``LoadParameters``), then :func:`read_image` reads the image
and :func:`occupancy_from_pixels` turns its pixels into cells. A pixel's *shade* is its grey
level over the largest one, in [0, 1] (for colour, the mean of red, green and blue, as Nav2
takes it); its *occupancy* is ``1 - shade`` (``shade`` when ``negate``); then

- ``trinary`` (the default) and ``scale``: occupancy >= ``occupied_thresh`` is occupied,
  <= ``free_thresh`` free, anything between unknown. Nav2's ``scale`` keeps the values
  between as costs from 0 to 100; ballbotnav's cells have three states, so they are unknown.
- ``raw``: ``round(shade * 255)`` is the occupancy in percent (``negate`` does not apply):
  0 to 100 are thresholded as ``percent / 100`` the same way, above 100 is unknown.
- In every mode a pixel that is not fully opaque (alpha < 255) is unknown.

Where this differs from Nav2's loader (which compares strictly, ``occupied_thresh < occ``
and ``occ < free_thresh``, and in ``trinary`` averages the alpha into the shade), it is on
purpose: a pixel exactly at a threshold takes the threshold's side, as ``map_saver``
writes them (so ``occupied_thresh: 1`` still makes black occupied), and a transparent pixel
is never taken for free space. Occupancies within :data:`THRESHOLD_TOLERANCE` of a threshold
count as at it, so that float rounding (``1 - 0.8`` is not 0.2) does not decide.

map_saver writes unknown cells grey 205, an occupancy of 0.196: ROS 1's map_saver wrote
``free_thresh: 0.196`` beside them, which keeps them unknown, but Nav2's writes 0.25, which
reads them as free (in Nav2 as here). The loader keeps the rules and logs a warning naming
how many such cells became free.

Every input may be hostile. The image path is refused if it is not a regular file before it
is opened (:func:`~ballbotnav.io.files.read_bytes`); only PNG, PGM/PBM/PPM and BMP are
decoded, by Pillow; the image's dimensions are checked from its header before a pixel is
decoded (at most :data:`MAX_CELLS` cells); Pillow's own decompression-bomb check and
warnings never reach the user, and any decoding failure is one line naming the image.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ballbotnav.errors import InputError, Problem
from ballbotnav.geometry.occupancy import Cell, GridTransform, OccupancyGrid
from ballbotnav.io.files import MAX_FILE_BYTES, blocked_by, load_yaml, quote, read_bytes, validate

if TYPE_CHECKING:
    from PIL import Image as PILImage

logger = logging.getLogger(__name__)

__all__ = [
    "BYTES_PER_CELL",
    "DEFAULT_FREE_THRESH",
    "DEFAULT_OCCUPIED_THRESH",
    "MAX_CELLS",
    "MAX_RESOLUTION",
    "MIN_RESOLUTION",
    "MODES",
    "SAVER_UNKNOWN",
    "THRESHOLD_TOLERANCE",
    "MapServerParams",
    "is_map_server_document",
    "load_occupancy_grid",
    "map_server_params",
    "occupancy_from_document",
    "occupancy_from_pixels",
    "read_image",
]

MAX_CELLS = 25_000_000
"""Largest grid read, in cells (5000 x 5000: 250 x 250 m at 5 cm)."""

BYTES_PER_CELL = 40
"""Memory a cell costs to plan on, roughly [bytes]: the decoded pixels, the cells, the
blocked mask and the distance transforms that clearances are taken from. An estimate, for the
message that refuses an image past :data:`MAX_CELLS`."""

MIN_RESOLUTION = 0.005
"""Finest plausible resolution [m a cell]: SLAM maps are 1-10 cm a cell; finer is most likely
a resolution written in another unit (millimetres, or cells per metre)."""

MAX_RESOLUTION = 0.5
"""Coarsest plausible resolution [m a cell]: a cell wider than the robot cannot say where it
fits."""

DEFAULT_OCCUPIED_THRESH = 0.65
"""``occupied_thresh`` when the YAML has none (what map_saver writes)."""

DEFAULT_FREE_THRESH = 0.25
"""``free_thresh`` when the YAML has none (what Nav2's map_saver writes)."""

MODES = ("trinary", "scale", "raw")
"""The values of ``mode`` (any letter case, as Nav2 reads them)."""

THRESHOLD_TOLERANCE = 2.0**-20
"""An occupancy this close to a threshold counts as at it (about 1e-6: float rounding,
well under one 16-bit grey level, 1.5e-5)."""

SAVER_UNKNOWN = 205
"""The grey level map_saver writes for unknown cells (occupancy 50/255 = 0.196): unknown
only while ``free_thresh`` is below that (ROS 1's map_saver wrote 0.196; Nav2's writes 0.25,
which reads those cells as free, in Nav2 as here)."""


@dataclass(frozen=True)
class MapServerParams:
    """A map_server YAML, validated (Nav2's ``LoadParameters``).

    Attributes
    ----------
    image : Path
        The image file (resolved against the YAML's folder unless absolute).
    resolution : float
        Side of a cell [m].
    origin : tuple of float
        ``(x, y, yaw)``: the lower-left corner of the lower-left pixel [m] and the grid's
        rotation about it [rad].
    negate : bool
        White is occupied and black free.
    occupied_thresh, free_thresh : float
        Occupancies at or above, and at or below, which a pixel is occupied, and free.
    mode : str
        ``trinary``, ``scale`` or ``raw`` (lower case).
    """

    image: Path
    resolution: float
    origin: tuple[float, float, float]
    negate: bool = False
    occupied_thresh: float = DEFAULT_OCCUPIED_THRESH
    free_thresh: float = DEFAULT_FREE_THRESH
    mode: str = "trinary"


def is_map_server_document(doc: Any) -> bool:
    """Whether a parsed YAML document is a map_server grid (a mapping with ``image`` and
    ``resolution``) rather than a ballbotnav map (which has ``bounds``)."""
    return isinstance(doc, dict) and "image" in doc and "resolution" in doc


def _image_path(doc: dict[str, Any], source: str) -> Path:
    image = Path(doc["image"])
    return image if image.is_absolute() else Path(source).parent / image


def _check(doc: Any, source: str) -> tuple[list[Problem], Callable[..., bool]]:
    """Every problem of a map_server document (schema, then semantics), and the test of
    which fields have one."""
    problems = validate(doc, "map_server", source)
    blocked = blocked_by(problems)
    if blocked(""):
        return problems, blocked
    if not blocked("resolution"):
        resolution = float(doc["resolution"])
        unit = "is the resolution in another unit? map_server's is metres per cell"
        if resolution < MIN_RESOLUTION:
            message = f"{resolution:g} m a cell is finer than any SLAM map: {unit}"
            problems.append(Problem(source, "resolution", message))
        elif resolution > MAX_RESOLUTION:
            message = f"{resolution:g} m a cell is coarser than the robot: {unit}"
            problems.append(Problem(source, "resolution", message))
    if not blocked("free_thresh") and not blocked("occupied_thresh"):
        free = float(doc.get("free_thresh", DEFAULT_FREE_THRESH))
        occupied = float(doc.get("occupied_thresh", DEFAULT_OCCUPIED_THRESH))
        if not free < occupied:
            default = "" if "occupied_thresh" in doc else ", the default"
            message = f"must be below occupied_thresh ({occupied:g}{default}), got {free:g}"
            problems.append(Problem(source, "free_thresh", message))
    if not blocked("mode") and "mode" in doc and doc["mode"].lower() not in MODES:
        message = f"must be one of {', '.join(MODES)}, got {quote(doc['mode'])}"
        problems.append(Problem(source, "mode", message))
    return problems, blocked


def map_server_params(doc: Any, source: str) -> MapServerParams:
    """Validate a parsed map_server YAML document (``schemas/map_server.schema.json``, then
    ``free_thresh < occupied_thresh``, a plausible resolution and a known mode).

    The origin's three numbers are checked by the schema (count, range) and the reader (a
    NaN or an infinity is ``must be a finite number``).

    Raises
    ------
    InputError
        Every problem at once, each naming ``source`` and the field.
    """
    problems, _ = _check(doc, source)
    if problems:
        raise InputError(problems)
    x, y, yaw = (float(v) for v in doc["origin"])
    return MapServerParams(
        image=_image_path(doc, source),
        resolution=float(doc["resolution"]),
        origin=(x, y, yaw),
        negate=bool(doc.get("negate", False)),
        occupied_thresh=float(doc.get("occupied_thresh", DEFAULT_OCCUPIED_THRESH)),
        free_thresh=float(doc.get("free_thresh", DEFAULT_FREE_THRESH)),
        mode=str(doc.get("mode", "trinary")).lower(),
    )


def occupancy_from_pixels(
    shade: ArrayLike, opaque: ArrayLike, params: MapServerParams
) -> NDArray[np.uint8]:
    """The :class:`~ballbotnav.geometry.occupancy.Cell` of each pixel, by the rules of the
    module's docstring (``params``' mode, negate and thresholds; its image is not read).

    Parameters
    ----------
    shade : array_like of float, shape (rows, cols)
        Brightness in [0, 1] (0 black, 1 white).
    opaque : array_like of bool, shape (rows, cols)
        Whether each pixel is fully opaque (alpha 255); the others are unknown.
    """
    shade = np.asarray(shade, dtype=np.float32)
    known = np.asarray(opaque, dtype=bool)
    if params.mode == "raw":
        percent = np.rint(shade * np.float32(255))
        known = known & (percent >= 0) & (percent <= 100)
        occupancy = percent / np.float32(100)
    else:
        occupancy = shade if params.negate else np.float32(1) - shade
    cells = np.full(occupancy.shape, Cell.UNKNOWN, dtype=np.uint8)
    # Free first: when the thresholds lie within the tolerance of each other, occupied wins.
    cells[known & (occupancy <= params.free_thresh + THRESHOLD_TOLERANCE)] = Cell.FREE
    cells[known & (occupancy >= params.occupied_thresh - THRESHOLD_TOLERANCE)] = Cell.OCCUPIED
    return cells


class _RefusedError(Exception):
    """The image cannot be used, whatever its pixels: ``args[0]`` is the message."""


_MAGIC = {
    b"\x89PNG\r\n\x1a\n": "PNG",
    b"BM": "BMP",
    **{b"P%d" % k: ("PBM", "PGM", "PPM")[(k - 1) % 3] for k in range(1, 7)},  # plain, raw
}
_FORMATS = "a PNG, PGM or BMP image"


@cache
def _reader(kind: str) -> type[PILImage.Image]:
    """Pillow's reader of one format, refusing from the header an empty image or one past
    :data:`MAX_CELLS` (Pillow reads only the header on opening, the pixels on ``load``;
    ``Image.open`` is not used: its decompression-bomb limit, far above ours, would refuse
    the largest images without saying their size)."""
    from PIL import BmpImagePlugin, PngImagePlugin, PpmImagePlugin

    base = {
        "PNG": PngImagePlugin.PngImageFile,
        "BMP": BmpImagePlugin.BmpImageFile,
    }.get(kind, PpmImagePlugin.PpmImageFile)

    class Checked(base):  # type: ignore[misc, valid-type]
        def _open(self) -> None:
            super()._open()
            cols, rows = self.size
            if cols <= 0 or rows <= 0:
                raise _RefusedError(f"{cols} x {rows} px: an image without pixels")
            cells = cols * rows
            if cells > MAX_CELLS:
                memory = cells * BYTES_PER_CELL / 1e9
                raise _RefusedError(
                    f"{cols} x {rows} px ({cells:.3g} cells) would need about {memory:.3g} GB"
                    f" to plan on (about {BYTES_PER_CELL} bytes a cell); at most {MAX_CELLS}"
                    " cells"
                )

    return Checked


def _shown(path: Path, source: str) -> str:
    """The image as the YAML names it: relative to the YAML's folder when inside it (quoted
    when it holds a control character, and cut to a few dozen characters)."""
    shown = str(path)
    with contextlib.suppress(ValueError):  # not inside the folder: as it is
        shown = str(path.relative_to(Path(source).parent))
    return shown if shown.isprintable() and len(shown) <= 80 else quote(shown)


def _why(exc: BaseException) -> str:
    """A decoder's complaint on one short line (Pillow words some in bytes)."""
    arg = exc.args[0] if len(exc.args) == 1 else None
    text = arg.decode("ascii", "replace") if isinstance(arg, bytes) else str(exc)
    text = " ".join(text.split()) or type(exc).__name__
    return text if len(text) <= 80 else text[:77] + "..."


def _open_image(path: Path, source_yaml: str) -> tuple[PILImage.Image, str, str]:
    """The image, opened (its header read and checked, no pixel decoded), its name as the
    messages give it and its format.

    Raises
    ------
    InputError
        On the YAML's ``image`` field.
    """
    from PIL import Image

    shown = _shown(path, source_yaml)

    def refuse(message: str) -> InputError:
        return InputError.single(source_yaml, "image", message)

    data = read_bytes(
        path, "image", MAX_FILE_BYTES, named_in=(source_yaml, "image"), shown_as=shown
    )
    if not data:
        raise refuse(f"cannot read {shown}: an empty file, not {_FORMATS}")
    kind = next((k for magic, k in _MAGIC.items() if data.startswith(magic)), None)
    if kind is None:
        raise refuse(f"cannot read {shown}: not {_FORMATS}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        warnings.simplefilter("error", Image.DecompressionBombWarning)
        try:
            image = _reader(kind)(io.BytesIO(data), shown)
        except _RefusedError as exc:
            raise refuse(exc.args[0]) from None
        except Exception as exc:  # a hostile file may make any decoder fail in any way
            raise refuse(f"cannot read {shown}: a damaged {kind} header ({_why(exc)})") from None
    return image, shown, kind


def _pixels(image: PILImage.Image) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """Shade and opacity of a decoded image, by its Pillow mode."""
    mode = image.mode
    if mode in ("P", "PA"):  # a palette, perhaps with transparency: as colours
        image, mode = image.convert("RGBA"), "RGBA"
    elif mode == "1":
        image, mode = image.convert("L"), "L"
    pixels = np.asarray(image)
    if mode in ("I;16", "I;16B", "I;16L", "I;16N", "I"):  # 16-bit grey (PGM past 255 is "I")
        shade = np.clip(pixels, 0, 65535).astype(np.float32) / np.float32(65535)
        return shade, np.ones(shade.shape, dtype=bool)
    if mode == "L":
        return pixels.astype(np.float32) / np.float32(255), np.ones(pixels.shape, dtype=bool)
    if mode == "LA":
        shade = pixels[..., 0].astype(np.float32) / np.float32(255)
        return shade, pixels[..., 1] == 255
    if mode in ("RGB", "RGBA", "RGBX"):
        total = pixels[..., :3].sum(axis=-1, dtype=np.uint16)
        shade = total.astype(np.float32) / np.float32(3 * 255)
        if mode == "RGBA":
            return shade, pixels[..., 3] == 255
        return shade, np.ones(shade.shape, dtype=bool)
    raise _RefusedError(f"{mode} pixels: not a grey, colour or palette image")


def read_image(
    path: str | os.PathLike[str], source_yaml: str
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """The pixels of a map_server image: PGM (P2 and P5, 8 and 16 bit; also PBM and PPM),
    PNG (grey, grey and alpha, RGB, RGBA, palette with transparency, 16-bit grey) or BMP.

    Returns
    -------
    shade : ndarray of float32, shape (rows, cols)
        Brightness in [0, 1], row 0 the image's top row; colour as the mean of R, G and B.
    opaque : ndarray of bool, shape (rows, cols)
        Alpha 255 (every pixel of an image without alpha).

    Raises
    ------
    InputError
        On ``source_yaml``'s ``image`` field, naming the image: a path that is not a
        regular file (refused before it is opened), a missing, unreadable, empty, truncated
        or garbled image, or one past :data:`MAX_CELLS` (refused from its header, before any
        pixel is decoded).
    """
    from PIL import Image

    image, shown, kind = _open_image(Path(path), source_yaml)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        warnings.simplefilter("error", Image.DecompressionBombWarning)
        try:
            image.load()
            return _pixels(image)
        except _RefusedError as exc:
            message = f"{shown}: {exc.args[0]}"
        except MemoryError:
            message = f"cannot read {shown}: out of memory decoding it"
        except Exception as exc:  # a hostile file may make any decoder fail in any way
            message = f"cannot read {shown}: damaged {kind} data ({_why(exc)})"
        finally:
            image.close()
    raise InputError.single(source_yaml, "image", message)


def occupancy_from_document(doc: Any, source: str) -> OccupancyGrid:
    """The :class:`~ballbotnav.geometry.occupancy.OccupancyGrid` of a parsed map_server YAML
    document read from ``source`` (its image is found relative to ``source``'s folder).

    Raises
    ------
    InputError
        Every problem at once: the YAML's, and the image's when the YAML names one (a YAML
        with problems gets its image's header checked, not its pixels decoded).
    """
    problems, blocked = _check(doc, source)
    if problems:
        if not blocked("image"):
            try:
                _open_image(_image_path(doc, source), source)[0].close()
            except InputError as exc:
                problems.extend(exc.problems)
        raise InputError(problems)
    params = map_server_params(doc, source)
    shade, opaque = read_image(params.image, source)
    x, y, yaw = params.origin
    transform = GridTransform(params.resolution, (x, y), yaw, (shade.shape[0], shade.shape[1]))
    cells = occupancy_from_pixels(shade, opaque, params)
    _warn_unknown_read_as_free(shade, opaque, params, source)
    return OccupancyGrid(cells, transform, source)


def _warn_unknown_read_as_free(
    shade: NDArray[np.float32], opaque: NDArray[np.bool_], params: MapServerParams, source: str
) -> None:
    """Log a warning when ``free_thresh`` makes map_saver's unknown grey free (the Nav2
    map_saver default of 0.25 does): the rules are Nav2's, but a user should know."""
    if params.mode == "raw" or params.negate:
        return
    if params.free_thresh + THRESHOLD_TOLERANCE < 1 - SAVER_UNKNOWN / 255:
        return
    grey = np.abs(shade - np.float32(SAVER_UNKNOWN / 255)) < 1e-6
    count = int(np.count_nonzero(grey & opaque))
    if count:
        logger.warning(
            "%s: free_thresh %g reads the %d cells of grey %d (map_saver's unknown) as free"
            " space, as Nav2 does; ROS 1 map_saver's free_thresh, 0.196, keeps them unknown",
            source,
            params.free_thresh,
            count,
            SAVER_UNKNOWN,
        )


def load_occupancy_grid(path: str | os.PathLike[str], role: str = "MAP") -> OccupancyGrid:
    """Load a map_server YAML and its image (``role`` names the argument in the message
    about an empty path).

    Raises
    ------
    InputError
        Every problem found, each naming the YAML and the field (``image`` for the image's).
    """
    return occupancy_from_document(load_yaml(path, role), os.fspath(path))
