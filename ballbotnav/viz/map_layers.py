"""The layers a map figure is built from, planned and simulated alike: the workspace and its
obstacles, the start and the goal (:func:`draw_map`), and policy footprints and tips."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.geometry.domains import DomainArrays
from ballbotnav.geometry.occupancy import Cell
from ballbotnav.viz.canvas import COLORS, labelled_arrow, literal, outlined

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.text import Text

    from ballbotnav.geometry.domains import Domain
    from ballbotnav.geometry.grid_field import GridField
    from ballbotnav.geometry.obstacles import Obstacle
    from ballbotnav.geometry.world import Map

__all__ = [
    "GRID_SHADES",
    "draw_footprints",
    "draw_grid",
    "draw_map",
    "draw_tips",
    "map_view",
    "markers",
]


_MOVING_ARROW = 4.0
"""A moving obstacle's arrow shows how far it goes in this many seconds."""


def map_view(world: Map, shapes: Sequence[object] = ()) -> tuple[float, float, float, float]:
    """The region a map figure shows, ``(xmin, ymin, xmax, ymax)``: the map's extent (its
    bounds, or the part of an occupancy grid that was seen), each
    moving obstacle where it is at t = 0 with its arrow (it may start outside the bounds,
    entering later) and the shapely ``shapes`` (more of what the figure draws)."""
    xmin, ymin, xmax, ymax = world.field.extent
    boxes = [shape.bounds for shape in shapes]
    for obstacle in world.moving_obstacles:
        boxes.append(obstacle.shape_at(0.0).bounds)
        tip = _arrow_ends(obstacle)[1]
        boxes.append((tip[0], tip[1], tip[0], tip[1]))
    for x0, y0, x1, y1 in boxes:
        xmin, ymin, xmax, ymax = min(xmin, x0), min(ymin, y0), max(xmax, x1), max(ymax, y1)
    return (xmin, ymin, xmax, ymax)


def draw_map(
    ax: Axes,
    world: Map,
    *,
    robot_radius: float | None = None,
    view: Sequence[float] | None = None,
) -> list[Text]:
    """The workspace bounds (or the occupancy grid, as RViz shows one: occupied black,
    unknown grey, free white), the named obstacles (with ids; a grid's blobs go unlabelled),
    the start, a tour's waypoints (numbered in order) and the goal, framing ``view``
    (default :func:`map_view`: the bounds and where the moving obstacles start).
    Returns the labels drawn (the obstacles' ids, the moving ones' speeds, the waypoints'
    numbers), for
    :func:`~ballbotnav.viz.canvas.place_labels`.

    A moving obstacle is drawn faint and dashed where it is at t = 0, with an arrow for the
    way it goes (its velocity over 4 s, labelled with its speed). With ``robot_radius``, the
    robot's disc is drawn at the start.
    """
    if world.occupancy is not None:
        draw_grid(ax, world.occupancy)
    _draw_bounds(ax, world.bounds)
    ids, speeds = [], []
    for obstacle in world.obstacles:
        _draw_obstacle(ax, obstacle)
        if obstacle.moving:
            speeds.append(_draw_motion_arrow(ax, obstacle))
        ids.append(_label_obstacle(ax, obstacle, world.bounds))
    _draw_start_and_goal(ax, world, robot_radius)
    visits = _draw_waypoints(ax, world)
    _frame_map(ax, map_view(world) if view is None else view)
    return ids + speeds + visits


def markers(world: Map) -> list[tuple[float, float]]:
    """Where the start, waypoint and goal markers are (those the map has), which labels
    should not cover."""
    ends = [
        tuple(map(float, p)) for p in (world.start_position, world.goal_position) if p is not None
    ]
    return ends + [tuple(map(float, w.position)) for w in world.waypoints]


GRID_SHADES = {Cell.FREE: 1.0, Cell.OCCUPIED: 0.0, Cell.UNKNOWN: 0.8}
"""Grey levels of a grid's cells as drawn (RViz's and map_saver's: unknown is 205/255)."""


def draw_grid(ax: Axes, field: GridField, *, alpha: float = 1.0, zorder: float = 0.0) -> None:
    """An occupancy grid as an image under everything else, placed by its transform (its
    yaw included)."""
    from matplotlib.transforms import Affine2D

    t = field.transform
    shades = np.zeros(len(Cell))
    for cell, shade in GRID_SHADES.items():
        shades[cell] = shade
    width, height = t.size
    placed = Affine2D().rotate(t.yaw).translate(*t.origin) + ax.transData
    ax.imshow(
        shades[field.grid.cells],
        cmap="gray",
        vmin=0.0,
        vmax=1.0,
        extent=(0.0, width, 0.0, height),
        origin="upper",
        interpolation="nearest",
        alpha=alpha,
        zorder=zorder,
        transform=placed,
    )


def _draw_bounds(ax: Axes, bounds: Sequence[float]) -> None:
    """The workspace's outline."""
    from matplotlib.patches import Rectangle

    xmin, ymin, xmax, ymax = bounds
    ax.add_patch(
        Rectangle(
            (xmin, ymin),
            xmax - xmin,
            ymax - ymin,
            fill=False,
            edgecolor="black",
            linewidth=1.2,
            zorder=1,
        )
    )


def _draw_obstacle(ax: Axes, obstacle: Obstacle) -> None:
    """An obstacle's polygon: solid, or faint and dashed (and in the legend) if it moves,
    where it is at t = 0."""
    from matplotlib.patches import Polygon

    moving = obstacle.moving
    label = f"{obstacle.id} at t = 0 (arrow: {_MOVING_ARROW:g} s of motion)"
    ax.add_patch(
        Polygon(
            np.asarray(obstacle.shape.exterior.coords),
            closed=True,
            facecolor=COLORS["moving" if moving else "obstacle"],
            edgecolor="black",
            linestyle="--" if moving else "-",
            alpha=0.45 if moving else 1.0,
            linewidth=0.8,
            zorder=3,
            label=literal(label) if moving else None,
        )
    )


def _arrow_ends(obstacle: Obstacle) -> tuple[np.ndarray, np.ndarray]:
    """Where a moving obstacle's arrow starts (its centre at t = 0) and ends."""
    centre = obstacle.shape.representative_point()
    base = np.array([centre.x, centre.y])
    return base, base + _MOVING_ARROW * np.asarray(obstacle.velocity)


def _draw_motion_arrow(ax: Axes, obstacle: Obstacle) -> Text:
    """A moving obstacle's way: an arrow from its centre along :data:`_MOVING_ARROW` seconds
    of its velocity, labelled with its speed."""
    base, tip = _arrow_ends(obstacle)
    return labelled_arrow(
        ax, base, tip, COLORS["moving"], 4, f"{np.hypot(*obstacle.velocity):.2g} m/s",
        xy=(base + tip) / 2, xytext=(6, 0), textcoords="offset points", fontsize=8,
        va="center",
    )  # fmt: skip


def _draw_start_and_goal(ax: Axes, world: Map, robot_radius: float | None) -> None:
    """The start (a dot, with the robot's disc when ``robot_radius`` is given) and the goal
    (a star in its tolerance circle); neither for a map that has none (a bare grid's
    library)."""
    from matplotlib.patches import Circle

    marker = {"markeredgecolor": "black", "zorder": 9}
    if world.start_position is not None:
        start = tuple(world.start_position)
        if robot_radius:
            disc = {"facecolor": COLORS["start"], "alpha": 0.35, "edgecolor": "none", "zorder": 5}
            ax.add_patch(Circle(start, robot_radius, **disc))
        ax.plot(*start, "o", color=COLORS["start"], markersize=8, label="start", **marker)
    if world.goal_position is not None:
        goal = tuple(world.goal_position)
        ring = {"fill": False, "edgecolor": COLORS["goal"], "linewidth": 1.0, "zorder": 5}
        ax.add_patch(Circle(goal, max(world.goal_tolerance, 0.05), **ring))
        ax.plot(*goal, "*", color=COLORS["goal"], markersize=15, label="goal", **marker)


def _draw_waypoints(ax: Axes, world: Map) -> list[Text]:
    """A tour's waypoints: a filled diamond where the robot stops, a hollow one where it
    flows through, each numbered in the order it is visited. Returns the numbers."""
    labels = []
    for k, point in enumerate(world.waypoints, start=1):
        face = COLORS["goal"] if point.stop else "white"
        label = "waypoint (filled: stop)" if k == 1 else None
        ax.plot(*point.position, "D", ms=8, mfc=face, mec="black", zorder=9, label=label)
        labels.append(
            ax.annotate(
                str(k),
                point.position,
                xytext=(5, 5),
                textcoords="offset points",
                fontsize=8,
                fontweight="bold",
                path_effects=outlined(),
                zorder=12,
            )
        )
    return labels


def _frame_map(ax: Axes, bounds: Sequence[float]) -> None:
    """Limits a little beyond ``bounds`` (the view), equal aspect, axis labels in metres."""
    xmin, ymin, xmax, ymax = bounds
    margin = 0.02 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - margin, xmax + margin)
    ax.set_ylim(ymin - margin, ymax + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


RASTER_ABOVE = 2000
"""Footprints drawn as vectors at most; more are rasterised."""

_THIN = 0.04
"""An obstacle narrower than this fraction of the map's longer side is labelled beside it."""


def _label_obstacle(ax: Axes, obstacle: Obstacle, bounds: Sequence[float]) -> Text:
    """The obstacle's id in dark text with a white halo, above the paths: on the obstacle,
    or beside it when it is too thin or small to hold the text (a wall, a post), so that
    both stay visible."""
    xmin, ymin, xmax, ymax = obstacle.shape.bounds
    width, height = xmax - xmin, ymax - ymin
    thin = _THIN * max(bounds[2] - bounds[0], bounds[3] - bounds[1])
    style = {"fontsize": 10, "fontweight": "bold", "path_effects": outlined(), "zorder": 12}
    centre = obstacle.shape.representative_point()
    if min(width, height) >= thin:
        return ax.text(centre.x, centre.y, literal(obstacle.id), ha="center", va="center", **style)
    if width < height:  # an upright wall or a post: to its right
        return ax.annotate(
            literal(obstacle.id),
            (xmax, (ymin + ymax) / 2),
            xytext=(4, 0),
            textcoords="offset points",
            ha="left",
            va="center",
            **style,
        )
    # a lying wall: above it
    return ax.annotate(
        literal(obstacle.id),
        ((xmin + xmax) / 2, ymax),
        xytext=(0, 3),
        textcoords="offset points",
        ha="center",
        va="bottom",
        **style,
    )


def draw_footprints(
    ax: Axes,
    domains: Sequence[Domain],
    *,
    color: str,
    inner_alpha: float = 0.25,
    outer_style: str = "--",
    linewidth: float = 0.8,
    zorder: float = 2,
    label: str | None = None,
) -> None:
    """Inner footprints filled and outer footprints outlined, as two collections; the
    vertices of all of them computed at once, and rasterised past :data:`RASTER_ABOVE`
    footprints (10^5 vector outlines make a PNG slow to draw and no easier to read)."""
    from matplotlib.collections import PolyCollection

    if not domains:
        return
    arrays = DomainArrays.from_domains(list(domains))
    inner, outer = (arrays.footprint_vertices(outer=o) for o in (False, True))
    rasterized = len(domains) > RASTER_ABOVE
    ax.add_collection(
        PolyCollection(
            outer,
            facecolors="none",
            edgecolors=color,
            linestyles=outer_style,
            linewidths=linewidth,
            zorder=zorder,
            rasterized=rasterized,
        )
    )
    ax.add_collection(
        PolyCollection(
            inner,
            facecolors=color,
            edgecolors=color,
            alpha=inner_alpha,
            linewidths=linewidth * 0.6,
            zorder=zorder,
            label=label,
            rasterized=rasterized,
        )
    )


def draw_tips(ax: Axes, domains: Sequence[Domain], color: str, zorder: float) -> None:
    """Goal positions: arrows along the exit velocity for flow policies, squares for stops."""
    flows = [d for d in domains if d.kind == "flow"]
    stops = [d for d in domains if d.kind == "stop"]
    if flows:
        xy = np.array([d.goal_position for d in flows])
        uv = np.array([[np.cos(d.heading), np.sin(d.heading)] for d in flows])
        ax.quiver(
            xy[:, 0],
            xy[:, 1],
            uv[:, 0],
            uv[:, 1],
            color=color,
            angles="xy",
            scale_units="xy",
            scale=3.0,
            width=0.004,
            zorder=zorder,
        )
    if stops:
        xy = np.array([d.goal_position for d in stops])
        ax.plot(xy[:, 0], xy[:, 1], "s", color=color, markersize=5, zorder=zorder)
