"""The coverage figure of ``check-domains --coverage``: which of the free space the kept
domains hold at rest, and which they leave uncovered."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.geometry.domains import DomainArrays
from ballbotnav.viz.canvas import (
    COLORS,
    LEGEND_WIDTH,
    fit_legends,
    legend_beside,
    literal,
    new_axes,
)
from ballbotnav.viz.map_layers import draw_map, draw_tips, map_view

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ballbotnav.geometry.domains import Domain
    from ballbotnav.geometry.world import Map
    from ballbotnav.planning.coverage import Coverage

__all__ = ["COVERAGE_COLORS", "plot_coverage"]

COVERAGE_COLORS = {"covered": "#2ca02c", "uncovered": "#d62728"}
"""Covered free space green, uncovered red."""

_ALPHA = 0.55
"""Opacity of the coverage layer over the map."""


def plot_coverage(
    coverage: Coverage,
    world: Map,
    kept: Sequence[Domain],
    *,
    ax: Axes | None = None,
) -> Figure:
    """The map (an occupancy grid as its background image, obstacles as usual) with the free
    lattice cells some kept D holds at rest in green and the free cells left uncovered in
    red; the kept domains' inner footprints outlined and their goals marked, the share in the
    title and the legend beside the map."""
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import to_rgba

    view = map_view(world)
    ax = new_axes(ax, bounds=view, extra_width=LEGEND_WIDTH)
    draw_map(ax, world, robot_radius=coverage.radius, view=view)
    image = np.zeros((*coverage.free.shape, 4))
    image[coverage.covered] = to_rgba(COVERAGE_COLORS["covered"], _ALPHA)
    image[coverage.uncovered] = to_rgba(COVERAGE_COLORS["uncovered"], _ALPHA)
    if image.size:
        half = 0.5 * coverage.spacing
        extent = (
            coverage.x[0] - half,
            coverage.x[-1] + half,
            coverage.y[0] - half,
            coverage.y[-1] + half,
        )
        ax.imshow(image, origin="lower", extent=extent, interpolation="nearest", zorder=0.5)
    if kept:
        outlines = DomainArrays.from_domains(list(kept)).footprint_vertices(outer=False)
        ax.add_collection(
            PolyCollection(
                outlines,
                facecolors="none",
                edgecolors=COLORS["domain"],
                linewidths=0.6,
                zorder=2,
                label="kept D (footprint)",
                rasterized=len(kept) > 2000,
            )
        )
        draw_tips(ax, list(kept), COLORS["edge"], zorder=6)
    free, covered = coverage.free_count, coverage.covered_count
    for kind, count in (("covered", covered), ("uncovered", free - covered)):
        share = f" ({100.0 * count / free:.1f} %)" if free else ""
        words = "at rest in some kept D" if kind == "covered" else "in no kept D at rest"
        # An empty patch: the legend's entry for the image's colour.
        ax.fill([], [], color=to_rgba(COVERAGE_COLORS[kind], _ALPHA), label=f"free, {words}{share}")
    legend_beside(ax)
    share = "no free space" if coverage.share is None else f"{100.0 * coverage.share:.1f} %"
    ax.set_title(
        literal(
            f"{world.name}: coverage {share} of the free space\n"
            f"(disc centres at {coverage.spacing:.3g} m, r = {coverage.radius:g} m)"
        ),
        fontsize=10,
    )
    fit_legends(ax, view)
    return ax.figure
