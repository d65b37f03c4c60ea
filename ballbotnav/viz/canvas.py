"""The canvas every figure is drawn on: the palette, Agg figures that pyplot does not track,
map-shaped figure sizes, legends beside the map, literal text and byte-reproducible PNGs.

Every plot function of :mod:`ballbotnav.viz` takes ``ax=None`` (a new figure is made, without
pyplot, on the Agg canvas), draws, and returns the figure; nothing is ever shown.
:func:`save_figure` writes a PNG atomically and byte-reproducibly.
"""

from __future__ import annotations

import functools
import io
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.io.files import atomic_write

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Text


__all__ = [
    "COLORS",
    "DPI",
    "LABELS_UP_TO",
    "LEGEND_WIDTH",
    "distinct_colors",
    "fit_legends",
    "labelled_arrow",
    "legend_beside",
    "literal",
    "map_figsize",
    "new_axes",
    "new_figure",
    "outlined",
    "place_labels",
    "png_bytes",
    "save_figure",
]


COLORS = {
    "obstacle": "#4d4d4d",
    "domain": "#7f9fbf",
    "path": "#1f77b4",
    "removed": "#d62728",
    "start": "#2ca02c",
    "goal": "#ff7f0e",
    "edge": "#9a9a9a",
    "moving": "#9467bd",
    "robot": "#e377c2",
}
"""The palette shared by every figure."""


DPI = 120


def _lab(rgb: np.ndarray) -> np.ndarray:
    """CIELAB (D65) of sRGB colours (n, 3): distances in it are colour differences as seen."""
    linear = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    to_xyz = np.array(
        [[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]
    )
    xyz = linear @ to_xyz.T / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[:, 1] - 16, 500 * (f[:, 0] - f[:, 1]), 200 * (f[:, 1] - f[:, 2])], 1)


def _candidates(hues: int) -> np.ndarray:
    """Colours (n, 3) a key may use: ``hues`` hues at a few saturations and values, neither
    too light to see on white nor greyish (grey is station keeping's)."""
    from matplotlib.colors import hsv_to_rgb

    h, s, v = np.meshgrid(
        np.arange(hues) / hues, [0.5, 0.75, 1.0], [0.45, 0.65, 0.85, 1.0], indexing="ij"
    )
    rgb = hsv_to_rgb(np.stack([h, s, v], -1).reshape(-1, 3))
    lab = _lab(rgb)
    return rgb[(lab[:, 0] > 30) & (lab[:, 0] < 85) & (np.hypot(lab[:, 1], lab[:, 2]) > 25)]


@functools.lru_cache(maxsize=8)
def distinct_colors(count: int) -> tuple[tuple[float, float, float, float], ...]:
    """``count`` colours that look different: tab10's (but its grey, station keeping's),
    then tab20's lighter ones; past those 18, each next colour is the candidate farthest (in
    CIELAB) from every colour taken so far, so that no two look alike (pairs differ by 16 or
    more up to 40 colours, where 2.3 is barely seen; golden-ratio hues of one colour map
    came round to 5.8 at 19). A colour does not depend on ``count`` (the first n are the
    same for any count); none repeats."""
    from matplotlib import colormaps

    dark, light = colormaps["tab10"], colormaps["tab20"]
    palette = [dark(k) for k in range(10) if k != 7]
    palette += [light(2 * k + 1) for k in range(10) if k != 7]
    chosen = [tuple(float(c) for c in p) for p in palette[:count]]
    taken = _lab(np.array([c[:3] for c in chosen])) if chosen else np.zeros((0, 3))
    for hues in (72, 360, 1440, 5760):
        if len(chosen) >= count:
            break
        rgb = _candidates(hues)
        lab = _lab(rgb)
        gap = np.full(len(rgb), np.inf)
        for t in taken:
            gap = np.minimum(gap, np.linalg.norm(lab - t, axis=1))
        while len(chosen) < count and np.isfinite(gap).any() and gap.max() > 0:
            k = int(np.argmax(gap))
            chosen.append((*(float(c) for c in rgb[k]), 1.0))
            taken = np.vstack([taken, lab[k]])
            gap = np.minimum(gap, np.linalg.norm(lab - lab[k], axis=1))
    return tuple(chosen)


LEGEND_WIDTH = 1.9
"""Inches beside a map figure for its legend."""


LABELS_UP_TO = 200
"""Above this many policies, ids are not written next to them (they would be unreadable)."""


def literal(text: object) -> str:
    """``text`` as matplotlib should draw it, character for character: an id such as
    ``$x$`` would otherwise be parsed as mathtext (and a malformed one, ``$\\frac$``,
    would make the figure fail to render)."""
    return str(text).replace("$", r"\$")


def map_figsize(
    bounds: Sequence[float], *, side: float = 7.5, extra_width: float = 0.0
) -> tuple[float, float]:
    """A figure size whose axes take the map's aspect ratio: ``side`` inches along the
    map's longer side, plus room for the axis labels and title and ``extra_width`` inches
    (a legend beside the map)."""
    xmin, ymin, xmax, ymax = bounds
    width, height = xmax - xmin, ymax - ymin
    scale = side / max(width, height)
    return (width * scale + 0.9 + extra_width, height * scale + 0.8)


def new_axes(
    ax: Axes | None,
    figsize: tuple[float, float] = (7.5, 7.5),
    *,
    bounds: Sequence[float] | None = None,
    extra_width: float = 0.0,
) -> Axes:
    """``ax`` itself, or the axes of a new Agg figure that pyplot does not track (shaped
    like the map when its ``bounds`` are given, see :func:`map_figsize`)."""
    if ax is not None:
        return ax
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if bounds is not None:
        figsize = map_figsize(bounds, extra_width=extra_width)
    figure = Figure(figsize=figsize, dpi=DPI, layout="constrained")
    figure.map_figure = bounds is not None
    FigureCanvasAgg(figure)
    return figure.add_subplot()


def new_figure(rows: int, figsize: tuple[float, float]) -> tuple[Figure, list[Axes]]:
    """A new Agg figure (untracked by pyplot) with ``rows`` axes sharing the time axis."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=figsize, dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(rows, 1, sharex=True)
    return figure, list(np.atleast_1d(axes))


def legend_beside(ax: Axes, *, loc: str = "outside right upper", **kwargs: object) -> None:
    """The axes' legend beside the map (on the figure), so that it hides nothing."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.figure.legend(handles, labels, loc=loc, fontsize=8, framealpha=0.9, **kwargs)


def fit_legends(ax: Axes, bounds: Sequence[float]) -> None:
    """Widen the figure so that the map keeps its size and aspect and the legends beside
    it fit whole (their width measured as drawn). Only for a figure made here (by
    :func:`new_axes`, marked by ``map_figure``): a caller's own figure keeps its size."""
    figure = ax.figure
    if not getattr(figure, "map_figure", False):
        return
    legends = figure.legends
    if not legends:
        return
    renderer = figure.canvas.get_renderer()
    widest = max(legend.get_window_extent(renderer).width for legend in legends) / figure.dpi
    width, height = map_figsize(bounds)
    figure.set_size_inches(width + widest + 0.3, height)


def outlined(color: str = "white", width: float = 2.5) -> list:
    """A halo round text, so that it stays legible over any background."""
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=width, foreground=color)]


def labelled_arrow(
    ax: Axes, tail: np.ndarray, head: np.ndarray, color: str, zorder: float, label: str, **text
) -> Text:
    """An arrow from ``tail`` to ``head`` with a ``label`` in its colour (placed by the
    annotation keywords ``text``: where and how the label is drawn); returns the label."""
    ax.annotate(
        "",
        head,
        xytext=tail,
        arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.5},
        zorder=zorder,
    )
    return ax.annotate(label, color=color, zorder=zorder, **text)


_STEPS = (0, 1, -1, 2, -2, 3, -3, 4, -4)
"""Candidate shifts of a label, in steps of its own size (see :func:`place_labels`)."""
_PAD = 2.0
"""Points kept between two labels."""


def place_labels(
    ax: Axes,
    labels: Sequence[Text],
    *,
    avoid: Sequence[tuple[float, float]] = (),
    avoid_radius: float = 7.0,
) -> None:
    """Move the ``labels`` (texts and annotations of ``ax``) so that none overlaps another.

    Labels are placed in order, each where it was drawn if that is free, else at the nearest
    free place among shifts by whole label heights (stacked above or below) and half label
    widths, staying inside the axes where it can; one that finds no free place takes the one
    it overlaps least. ``avoid`` are data points (markers: the start, the goal) that no label
    may cover, within ``avoid_radius`` points. Call it last, once the figure has its final
    size (a map figure's: after :func:`fit_legends`): the placement is measured as drawn.
    The labels leave the layout (a label moved past the axes' edge does not shrink them).
    """
    labels = [t for t in labels if t.get_visible() and t.get_text()]
    if not labels:
        return
    figure = ax.figure
    for label in labels:
        label.set_in_layout(False)
    figure.canvas.draw()  # the final layout: where everything is, in pixels
    renderer = figure.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    pad = _PAD * figure.dpi / 72
    reach = avoid_radius * figure.dpi / 72
    taken = [
        (x - reach, y - reach, x + reach, y + reach)
        for x, y in (ax.transData.transform(p) for p in avoid)
    ]
    steps = np.array([(i, j) for j in _STEPS for i in _STEPS], dtype=float)
    for label in labels:
        box = label.get_window_extent(renderer)
        shifts = steps * [box.width / 2 + pad, box.height + pad]
        shifts = shifts[np.argsort(np.hypot(*shifts.T), kind="stable")]
        boxes = np.array([box.x0, box.y0, box.x1, box.y1]) + np.tile(shifts, 2)
        overlap = _overlap(boxes, np.array(taken).reshape(-1, 4), pad)
        inside = (
            (boxes[:, 0] >= frame.x0)
            & (boxes[:, 1] >= frame.y0)
            & (boxes[:, 2] <= frame.x1)
            & (boxes[:, 3] <= frame.y1)
        )
        free = np.flatnonzero((overlap == 0) & inside)
        if free.size == 0:
            free = np.flatnonzero(overlap == 0)
        best = free[0] if free.size else int(np.argmin(overlap + (~inside) * overlap.max()))
        if best:
            _shift(label, shifts[best])
        taken.append(tuple(boxes[best]))


def _overlap(boxes: np.ndarray, taken: np.ndarray, pad: float) -> np.ndarray:
    """The area (n,) each box (n, 4) shares with the ``taken`` ones (m, 4), each grown by
    ``pad``."""
    if not len(taken):
        return np.zeros(len(boxes))
    w = np.minimum(boxes[:, None, 2], taken[None, :, 2] + pad) - np.maximum(
        boxes[:, None, 0], taken[None, :, 0] - pad
    )
    h = np.minimum(boxes[:, None, 3], taken[None, :, 3] + pad) - np.maximum(
        boxes[:, None, 1], taken[None, :, 1] - pad
    )
    return (np.clip(w, 0, None) * np.clip(h, 0, None)).sum(axis=1)


def _shift(label: Text, pixels: np.ndarray) -> None:
    """Move a text (or an annotation's text) by ``pixels`` on the canvas, in the
    coordinates it is placed in (data, or points from its anchor)."""
    transform = label.get_transform()
    at = transform.transform(label.get_position())
    label.set_position(tuple(transform.inverted().transform(at + pixels)))


def png_bytes(figure: Figure) -> bytes:
    """A figure as PNG bytes, identical for identical figures (no timestamp, no version)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    return buffer.getvalue()


def save_figure(figure: Figure, path: str | os.PathLike[str]) -> None:
    """Write a figure as PNG, atomically and byte-identically for identical figures."""
    atomic_write(path, png_bytes(figure))
