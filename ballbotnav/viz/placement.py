"""The drawing of a placement (``ballbotnav place``): the free space of the robot's centre,
the roadmap, the routes tried with their binding passages and the placed footprints (inner
filled, outer outlined); or, for a placement that failed, what it tried and why not."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.geometry.domains import Domain
from ballbotnav.viz.canvas import (
    COLORS,
    fit_legends,
    legend_beside,
    literal,
    new_axes,
    outlined,
    place_labels,
)
from ballbotnav.viz.map_layers import draw_footprints, draw_map, map_view, markers

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Text

    from ballbotnav.placement.library import Library
    from ballbotnav.placement.placer import Placement, PlacementError, RouteAttempt
    from ballbotnav.planning.freespace import FreeSpace
    from ballbotnav.planning.roadmap import Roadmap

__all__ = ["plot_failure", "plot_library", "plot_placement"]

_FREE = "#e8f2e0"
_ROADMAP = "#b0b0b0"


def _draw_free_space(ax: Axes, space: FreeSpace) -> None:
    import shapely
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    for k, part in enumerate(shapely.get_parts(space.region)):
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


def _draw_roadmap(ax: Axes, roadmap: Roadmap) -> None:
    from matplotlib.collections import LineCollection

    edges = roadmap.edges()
    if len(edges):
        ax.add_collection(
            LineCollection(edges, colors=_ROADMAP, linewidths=0.4, zorder=1, label="roadmap")
        )


def _draw_attempts(ax: Axes, attempts: Sequence[RouteAttempt]) -> list[Text]:
    """The routes tried: the one placed blue, the rejected ones red and dashed, numbered at
    their binding passage, which is drawn across (wall to wall) with its width."""
    labels = []
    rejected = False
    for number, attempt in enumerate(attempts, start=1):
        points = attempt.route.points
        placed = attempt.reason is None
        style = (
            {"color": COLORS["path"], "lw": 1.4, "zorder": 4, "label": "route"}
            if placed
            else {
                "color": COLORS["removed"],
                "lw": 1.0,
                "ls": "--",
                "zorder": 4,
                "label": None if rejected else "route tried, rejected",
            }
        )
        rejected |= not placed
        ax.plot(points[:, 0], points[:, 1], **style)
        passage = attempt.passage
        (ax0, ay0), (bx, by) = passage.side_points
        ax.plot([ax0, bx], [ay0, by], "-", color=COLORS["removed"] if not placed else "#555555",
                lw=1.6, zorder=6)  # fmt: skip
        text = f"{number}: {passage.width:.2f} m" + ("" if placed else f" ({attempt.reason})")
        labels.append(
            ax.annotate(
                literal(text),
                passage.where,
                xytext=(4, -10),
                textcoords="offset points",
                fontsize=7,
                color=COLORS["removed"] if not placed else "#333333",
                path_effects=outlined(),
                zorder=12,
            )
        )
    return labels


def _drawing(
    space: FreeSpace,
    roadmap: Roadmap | None,
    attempts: Sequence[RouteAttempt],
    domains: Sequence[Domain],
    title: str,
    ax: Axes | None,
    stations: np.ndarray | None = None,
) -> Figure:
    """The drawing; with ``stations`` (S, 2), a library's: its stations marked and named
    S0, S1, ... instead of every domain."""
    world = space.world
    view = map_view(world)
    ax = new_axes(ax, bounds=view)
    _draw_free_space(ax, space)
    if roadmap is not None:
        _draw_roadmap(ax, roadmap)
    labels = _draw_attempts(ax, attempts)
    draw_footprints(ax, domains, color=COLORS["domain"], zorder=3, label="placed domains")
    for d in domains:
        x, y = d.goal_position
        marker = "s" if d.kind == "stop" else "o"
        ax.plot(x, y, marker, ms=3, color=COLORS["path"], zorder=5)
        if stations is None:
            labels.append(
                ax.annotate(
                    literal(d.id), (x, y), fontsize=6, xytext=(2, 2), textcoords="offset points"
                )
            )
    for k, (x, y) in enumerate([] if stations is None else stations.tolist()):
        name = "station" if k == 0 else None
        ax.plot(x, y, "D", ms=6, mfc="white", mec="black", zorder=7, label=name)
        labels.append(
            ax.annotate(
                f"S{k}",
                (x, y),
                fontsize=7,
                xytext=(4, 4),
                textcoords="offset points",
                path_effects=outlined(),
                zorder=12,
            )
        )
    labels = draw_map(ax, world, robot_radius=space.radius, view=view) + labels
    ax.set_title(literal(title), fontsize=8)
    legend_beside(ax)
    fit_legends(ax, view)
    place_labels(ax, labels, avoid=markers(world))
    return ax.figure


def plot_placement(placement: Placement, *, ax: Axes | None = None) -> Figure:
    """Free space, roadmap, the routes tried (the placed one and the rejected ones, each with
    its binding passage), placed domains (named in route order), start, goal."""
    r = placement.report
    title = (
        f"{placement.space.world.name}: {r.count} policies placed ({r.stops} stop), route "
        f"{r.route_length:.1f} m, narrowest {r.narrowest.width:.2f} m"
    )
    domains = [Domain.from_policy(p) for p in placement.policies]
    return _drawing(placement.space, placement.roadmap, placement.attempts, domains, title, ax)


def plot_failure(error: PlacementError, *, ax: Axes | None = None) -> Figure:
    """What a failed placement tried (``error.space`` must be set): the free space, the
    roadmap, every route tried with its binding passage and why it was rejected."""
    world = error.space.world
    # A library's failure tries no route: it found no corridor between its stations.
    tried = f", {len(error.attempts)} route(s) tried" if error.attempts else ""
    title = f"{world.name}: no placement ({error.reason}){tried}"
    return _drawing(error.space, error.roadmap, error.attempts, (), title, ax)


def plot_library(library: Library, *, ax: Axes | None = None) -> Figure:
    """Free space, roadmap, the library's domains and its stations (named S0, S1, ...)."""
    r = library.report
    world = library.roadmap.space.world
    title = (
        f"{world.name}: policy library, {r.count} policies on {r.placed} of {r.ways} ways "
        f"between {r.stations} stations"
    )
    domains = [Domain.from_policy(p) for p in library.policies]
    space = library.roadmap.space
    return _drawing(
        space, library.roadmap, (), domains, title, ax, stations=library.stations.positions
    )
