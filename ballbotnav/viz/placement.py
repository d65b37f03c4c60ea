"""The drawing of a placement (``ballbotnav place``): the free space of the robot's centre,
the roadmap, the route and the placed footprints (inner filled, outer outlined)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.geometry.domains import Domain
from ballbotnav.viz.canvas import (
    COLORS,
    fit_legends,
    legend_beside,
    literal,
    new_axes,
    place_labels,
)
from ballbotnav.viz.map_layers import draw_footprints, draw_map, map_view, markers

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ballbotnav.placement.placer import Placement

__all__ = ["plot_placement"]

_FREE = "#e8f2e0"
_ROADMAP = "#b0b0b0"


def _draw_free_space(ax: Axes, placement: Placement) -> None:
    import shapely
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    for k, part in enumerate(shapely.get_parts(placement.space.region)):
        rings = [part.exterior, *part.interiors]
        vertices = np.concatenate([np.asarray(r.coords) for r in rings])
        codes = np.concatenate(
            [[Path.MOVETO] + [Path.LINETO] * (len(r.coords) - 2) + [Path.CLOSEPOLY] for r in rings]
        )
        ax.add_patch(
            PathPatch(
                Path(vertices, codes),
                facecolor=_FREE,
                edgecolor="#9dc183",
                linewidth=0.6,
                alpha=0.7,
                zorder=0.5,  # over an occupancy grid's image
                label="free space of the centre" if k == 0 else None,
            )
        )


def _draw_roadmap(ax: Axes, placement: Placement) -> None:
    from matplotlib.collections import LineCollection

    edges = placement.roadmap.edges()
    if len(edges):
        ax.add_collection(
            LineCollection(edges, colors=_ROADMAP, linewidths=0.4, zorder=1, label="roadmap")
        )
    route = placement.route.points
    ax.plot(route[:, 0], route[:, 1], color=COLORS["path"], lw=1.4, zorder=4, label="route")


def plot_placement(placement: Placement, *, ax: Axes | None = None) -> Figure:
    """Free space, roadmap, route, placed domains (numbered in route order), start, goal."""
    world = placement.space.world
    view = map_view(world)
    ax = new_axes(ax, bounds=view)
    _draw_free_space(ax, placement)
    _draw_roadmap(ax, placement)
    domains = [Domain.from_policy(p) for p in placement.policies]
    draw_footprints(ax, domains, color=COLORS["domain"], zorder=3, label="placed domains")
    labels = []
    for d in domains:
        x, y = d.goal_position
        marker = "s" if d.kind == "stop" else "o"
        ax.plot(x, y, marker, ms=3, color=COLORS["path"], zorder=5)
        labels.append(
            ax.annotate(
                literal(d.id), (x, y), fontsize=6, xytext=(2, 2), textcoords="offset points"
            )
        )
    labels = draw_map(ax, world, robot_radius=placement.space.radius, view=view) + labels
    r = placement.report
    ax.set_title(
        f"{world.name}: {r.count} policies placed ({r.stops} stop), route {r.route_length:.1f} m,"
        f" narrowest {r.narrowest_width:.2f} m",
        fontsize=8,
    )
    legend_beside(ax)
    fit_legends(ax, view)
    place_labels(ax, labels, avoid=markers(world))
    return ax.figure
