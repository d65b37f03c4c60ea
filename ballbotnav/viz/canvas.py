"""The canvas every figure is drawn on: the palette, Agg figures that pyplot does not track,
map-shaped figure sizes, legends beside the map, literal text and byte-reproducible PNGs.

Every plot function of :mod:`ballbotnav.viz` takes ``ax=None`` (a new figure is made, without
pyplot, on the Agg canvas), draws, and returns the figure; nothing is ever shown.
:func:`save_figure` writes a PNG atomically and byte-reproducibly.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.io.files import atomic_write

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


__all__ = [
    "COLORS",
    "DPI",
    "LABELS_UP_TO",
    "LEGEND_WIDTH",
    "fit_legends",
    "labelled_arrow",
    "legend_beside",
    "literal",
    "map_figsize",
    "new_axes",
    "new_figure",
    "outlined",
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
}
"""The palette shared by every figure."""


DPI = 120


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
) -> None:
    """An arrow from ``tail`` to ``head`` with a ``label`` in its colour (placed by the
    annotation keywords ``text``: where and how the label is drawn)."""
    ax.annotate(
        "",
        head,
        xytext=tail,
        arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.5},
        zorder=zorder,
    )
    ax.annotate(label, color=color, zorder=zorder, **text)


def png_bytes(figure: Figure) -> bytes:
    """A figure as PNG bytes, identical for identical figures (no timestamp, no version)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    return buffer.getvalue()


def save_figure(figure: Figure, path: str | os.PathLike[str]) -> None:
    """Write a figure as PNG, atomically and byte-identically for identical figures."""
    atomic_write(path, png_bytes(figure))
