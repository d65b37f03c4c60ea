"""Figures: the plan (paper Fig. 4a/5 without the trajectory), the prepares graph (Fig. 4b) and
a simulated run (Fig. 5-7: paths, positions and body angles against time).

Every plot function takes ``ax=None`` (a new figure is made, without pyplot, on the Agg
canvas), draws, and returns the figure; nothing is ever shown. :func:`save_figure` writes a
PNG atomically and byte-reproducibly. The building blocks (:func:`draw_map`,
:func:`draw_footprints`) are shared by the plot functions, planned and simulated alike.
"""

from __future__ import annotations

import io
import itertools
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.io.files import atomic_write

if TYPE_CHECKING:
    from collections.abc import Hashable

    import networkx as nx
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ballbotnav.execution.disturbances import Push
    from ballbotnav.execution.simulation import Simulation
    from ballbotnav.geometry.domains import Domain
    from ballbotnav.geometry.world import Map, Obstacle
    from ballbotnav.planning.plan import Plan

__all__ = [
    "COLORS",
    "draw_footprints",
    "draw_map",
    "literal",
    "map_figsize",
    "new_axes",
    "plot_body_angles",
    "plot_paths",
    "plot_plan",
    "plot_positions",
    "plot_prepares",
    "png_bytes",
    "run_signals",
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

_DPI = 120
_LEGEND_WIDTH = 1.9
"""Inches beside a map figure for its legend."""
_LABELS_UP_TO = 200
"""Above this many policies, ids are not written next to them (they would be unreadable)."""
_ARROWS_UP_TO = 2000
"""Above this many edges, the prepares graph is drawn with plain lines (arrows are slow)."""
_MOVING_ARROW = 4.0
"""A moving obstacle's arrow shows how far it goes in this many seconds."""
_MOVING_SNAPSHOTS = 4
"""Positions of a moving obstacle drawn over a run without replans (besides t = 0 and the
closest one)."""
_HOLDING = "#808080"
"""Colour of the ball path while no policy is active (station keeping)."""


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
    figure = Figure(figsize=figsize, dpi=_DPI, layout="constrained")
    figure.map_figure = bounds is not None
    FigureCanvasAgg(figure)
    return figure.add_subplot()


def _legend_beside(ax: Axes, *, loc: str = "outside right upper", **kwargs: object) -> None:
    """The axes' legend beside the map (on the figure), so that it hides nothing."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.figure.legend(handles, labels, loc=loc, fontsize=8, framealpha=0.9, **kwargs)


def _fit_legends(ax: Axes, bounds: Sequence[float]) -> None:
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


def _outlined(color: str = "white", width: float = 2.5) -> list:
    """A halo round text, so that it stays legible over any background."""
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=width, foreground=color)]


def png_bytes(figure: Figure) -> bytes:
    """A figure as PNG bytes, identical for identical figures (no timestamp, no version)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=_DPI, metadata={"Software": None})
    return buffer.getvalue()


def save_figure(figure: Figure, path: str | os.PathLike[str]) -> None:
    """Write a figure as PNG, atomically and byte-identically for identical figures."""
    atomic_write(path, png_bytes(figure))


def draw_map(ax: Axes, world: Map, *, robot_radius: float | None = None) -> None:
    """The workspace bounds, the obstacles (with ids), the start and the goal.

    A moving obstacle is drawn faint and dashed where it is at t = 0, with an arrow for the
    way it goes (its velocity over 4 s, labelled with its speed). With ``robot_radius``, the
    robot's disc is drawn at the start.
    """
    _draw_bounds(ax, world.bounds)
    for obstacle in world.obstacles:
        _draw_obstacle(ax, obstacle)
        if obstacle.moving:
            _draw_motion_arrow(ax, obstacle)
        _label_obstacle(ax, obstacle, world.bounds)
    _draw_start_and_goal(ax, world, robot_radius)
    _frame_map(ax, world.bounds)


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


def _labelled_arrow(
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


def _draw_motion_arrow(ax: Axes, obstacle: Obstacle) -> None:
    """A moving obstacle's way: an arrow from its centre along :data:`_MOVING_ARROW` seconds
    of its velocity, labelled with its speed."""
    centre = obstacle.shape.representative_point()
    base = np.array([centre.x, centre.y])
    tip = base + _MOVING_ARROW * np.asarray(obstacle.velocity)
    _labelled_arrow(
        ax, base, tip, COLORS["moving"], 4, f"{np.hypot(*obstacle.velocity):.2g} m/s",
        xy=(base + tip) / 2, xytext=(6, 0), textcoords="offset points", fontsize=8,
        va="center",
    )  # fmt: skip


def _draw_start_and_goal(ax: Axes, world: Map, robot_radius: float | None) -> None:
    """The start (a dot, with the robot's disc when ``robot_radius`` is given) and the goal
    (a star in its tolerance circle)."""
    from matplotlib.patches import Circle

    start, goal = tuple(world.start_position), tuple(world.goal_position)
    if robot_radius:
        disc = {"facecolor": COLORS["start"], "alpha": 0.35, "edgecolor": "none", "zorder": 5}
        ax.add_patch(Circle(start, robot_radius, **disc))
    marker = {"markeredgecolor": "black", "zorder": 9}
    ax.plot(*start, "o", color=COLORS["start"], markersize=8, label="start", **marker)
    ring = {"fill": False, "edgecolor": COLORS["goal"], "linewidth": 1.0, "zorder": 5}
    ax.add_patch(Circle(goal, max(world.goal_tolerance, 0.05), **ring))
    ax.plot(*goal, "*", color=COLORS["goal"], markersize=15, label="goal", **marker)


def _frame_map(ax: Axes, bounds: Sequence[float]) -> None:
    """Limits a little beyond the map's bounds, equal aspect, axis labels in metres."""
    xmin, ymin, xmax, ymax = bounds
    margin = 0.02 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - margin, xmax + margin)
    ax.set_ylim(ymin - margin, ymax + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


_THIN = 0.04
"""An obstacle narrower than this fraction of the map's longer side is labelled beside it."""


def _label_obstacle(ax: Axes, obstacle: Obstacle, bounds: Sequence[float]) -> None:
    """The obstacle's id in dark text with a white halo, above the paths: on the obstacle,
    or beside it when it is too thin or small to hold the text (a wall, a post), so that
    both stay visible."""
    xmin, ymin, xmax, ymax = obstacle.shape.bounds
    width, height = xmax - xmin, ymax - ymin
    thin = _THIN * max(bounds[2] - bounds[0], bounds[3] - bounds[1])
    style = {"fontsize": 10, "fontweight": "bold", "path_effects": _outlined(), "zorder": 12}
    centre = obstacle.shape.representative_point()
    if min(width, height) >= thin:
        ax.text(centre.x, centre.y, literal(obstacle.id), ha="center", va="center", **style)
    elif width < height:  # an upright wall or a post: to its right
        ax.annotate(
            literal(obstacle.id),
            (xmax, (ymin + ymax) / 2),
            xytext=(4, 0),
            textcoords="offset points",
            ha="left",
            va="center",
            **style,
        )
    else:  # a lying wall: above it
        ax.annotate(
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
    """Inner footprints filled and outer footprints outlined, as two collections."""
    from matplotlib.collections import PolyCollection

    if not domains:
        return
    inner = [np.asarray(d.footprint(outer=False).exterior.coords) for d in domains]
    outer = [np.asarray(d.footprint(outer=True).exterior.coords) for d in domains]
    ax.add_collection(
        PolyCollection(
            outer,
            facecolors="none",
            edgecolors=color,
            linestyles=outer_style,
            linewidths=linewidth,
            zorder=zorder,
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
        )
    )


def _tips(ax: Axes, domains: Sequence[Domain], color: str, zorder: float) -> None:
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


def plot_plan(plan: Plan, *, ax: Axes | None = None) -> Figure:
    """The workspace with every domain's footprints and the planned sequence (Fig. 4a, 5).

    Kept domains are drawn grey-blue (inner D filled, outer D' dashed), removed ones red and
    dotted, the sequence blue, numbered in execution order and named, joined start-to-goal by
    a line through the goals. The figure takes the map's aspect ratio, the legend beside it.
    """
    ax = new_axes(ax, bounds=plan.map.bounds, extra_width=_LEGEND_WIDTH)
    draw_map(ax, plan.map, robot_radius=plan.robot_radius)
    _draw_plan_domains(ax, plan)
    _draw_route(ax, plan)
    if len(plan.domains) <= _LABELS_UP_TO:
        _label_off_path(ax, plan)
    _legend_beside(ax)
    ax.set_title(literal(f"{plan.map.name}: {_plan_summary(plan)}"), fontsize=10)
    _fit_legends(ax, plan.map.bounds)
    return ax.figure


def _draw_plan_domains(ax: Axes, plan: Plan) -> None:
    """Every domain's footprints and goal: kept ones grey-blue, removed ones red and dotted,
    the planned sequence blue and above them."""
    on_path, removed = set(plan.path), set(plan.removed)
    kept = [d for d in plan.domains if d.id not in removed and d.id not in on_path]
    dropped = [d for d in plan.domains if d.id in removed]
    sequence = list(plan.sequence)
    draw_footprints(ax, kept, color=COLORS["domain"], inner_alpha=0.15, label="kept domain")
    draw_footprints(
        ax,
        dropped,
        color=COLORS["removed"],
        inner_alpha=0.12,
        outer_style=":",
        label="removed domain",
    )
    draw_footprints(
        ax,
        sequence,
        color=COLORS["path"],
        inner_alpha=0.3,
        outer_style="-",
        linewidth=1.0,
        zorder=2.5,
        label="planned sequence",
    )
    _tips(ax, kept + dropped, COLORS["edge"], zorder=6)
    _tips(ax, sequence, COLORS["path"], zorder=7)


def _draw_route(ax: Axes, plan: Plan) -> None:
    """The planned sequence as a line from the start through its goals, each goal numbered
    in execution order and named."""
    sequence = list(plan.sequence)
    if not sequence:
        return
    route = np.array([plan.map.start_position] + [d.goal_position for d in sequence])
    ax.plot(route[:, 0], route[:, 1], "-", color=COLORS["path"], linewidth=1.5, alpha=0.8, zorder=8)
    for k, d in enumerate(sequence, start=1):
        ax.annotate(
            literal(f"{k} {d.id}"),
            d.goal_position,
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=8,
            color=COLORS["path"],
            fontweight="bold",
            path_effects=_outlined(width=2.0),
            zorder=10,
        )


def _label_off_path(ax: Axes, plan: Plan) -> None:
    """The ids of the domains off the planned path beside their goals (removed ones red)."""
    on_path, removed = set(plan.path), set(plan.removed)
    for d in plan.domains:
        if d.id not in on_path:
            ax.annotate(
                literal(d.id),
                d.goal_position,
                xytext=(4, -10),
                textcoords="offset points",
                fontsize=7,
                color=COLORS["removed"] if d.id in removed else "#555555",
                zorder=10,
            )


def _plan_summary(plan: Plan) -> str:
    """The plan in a few words, for the title: its length, cost and removed domains, or why
    there is none."""
    if not plan.success:
        return f"no plan ({plan.reason})"
    return (
        f"{len(plan.path)} policies, cost {plan.cost:.2f} m"
        f" — {len(set(plan.removed))} of {len(plan.domains)} domains removed"
    )


def _spread(graph: nx.DiGraph, radius: float = 0.3) -> dict[Hashable, np.ndarray]:
    """Node positions at their goals; nodes sharing a goal are spread on a small circle."""
    groups: dict[tuple[float, float], list[Hashable]] = {}
    for node, p in graph.nodes(data="position"):
        groups.setdefault((round(p[0], 6), round(p[1], 6)), []).append(node)
    position = {}
    for p, nodes in groups.items():
        for k, node in enumerate(nodes):
            angle = 2 * np.pi * k / len(nodes) + np.pi / 4
            offset = radius * np.array([np.cos(angle), np.sin(angle)]) if len(nodes) > 1 else 0.0
            position[node] = np.asarray(p) + offset
    return position


def _arrow(
    ax: Axes, tail: np.ndarray, head: np.ndarray, *, color: str, width: float, zorder: float
) -> None:
    """An arrow between two nodes, stopping short of their markers."""
    from matplotlib.patches import FancyArrowPatch

    ax.add_patch(
        FancyArrowPatch(
            tail,
            head,
            arrowstyle="-|>",
            mutation_scale=6 + 4 * width,
            color=color,
            linewidth=width,
            shrinkA=5,
            shrinkB=5,
            zorder=zorder,
        )
    )


def _prepares_nodes(ax: Axes, plan: Plan, position: dict[Hashable, np.ndarray]) -> None:
    """The graph's nodes: flow policies as circles, stop policies as squares, filled by
    their role (start, goal, on the path), labelled with their ids when few enough."""
    nodes = list(plan.graph.nodes)
    if not nodes:
        return
    starts, goals, on_path = set(plan.start_domains), set(plan.goal_domains), set(plan.path)

    def face(n: Hashable) -> str:
        if n in starts:
            return COLORS["start"]
        if n in goals:
            return COLORS["goal"]
        return COLORS["path"] if n in on_path else "white"

    labelled = len(nodes) <= _LABELS_UP_TO
    kinds = {d.id: d.kind for d in plan.domains}
    for kind, marker in (("flow", "o"), ("stop", "s")):
        group = [n for n in nodes if kinds.get(n) == kind]
        if group:
            xy = np.array([position[n] for n in group])
            ax.scatter(
                xy[:, 0],
                xy[:, 1],
                s=60 if labelled else 4,
                marker=marker,
                c=[face(n) for n in group],
                edgecolors="black",
                linewidths=0.6,
                zorder=4,
            )
    if labelled:
        for n in nodes:
            ax.annotate(
                literal(n),
                position[n],
                xytext=(5, 4),
                textcoords="offset points",
                fontsize=7,
                zorder=5,
            )


def plot_prepares(plan: Plan, *, ax: Axes | None = None) -> Figure:
    """The prepares graph of the kept domains, laid out at their goals, path highlighted.

    An arrow i → j means i prepares j (Fig. 4b). Flow policies are circles, stop policies
    squares; start domains are green, goal domains orange, the planned path's links and
    nodes blue.
    """
    ax = new_axes(ax, bounds=plan.map.bounds, extra_width=_LEGEND_WIDTH)
    graph = plan.graph
    position = _spread(graph)
    for obstacle in plan.map.obstacles:
        xy = np.asarray(obstacle.shape.exterior.coords)
        ax.fill(xy[:, 0], xy[:, 1], color=COLORS["obstacle"], alpha=0.15, zorder=0)
    _prepares_links(ax, plan, position)
    _prepares_nodes(ax, plan, position)
    _prepares_key(ax)
    _legend_beside(ax)
    xmin, ymin, xmax, ymax = plan.map.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("goal x [m]")
    ax.set_ylabel("goal y [m]")
    removed = f" ({len(plan.removed)} removed, not shown)" if plan.removed else ""
    ax.set_title(
        f"prepares graph: {graph.number_of_nodes()} kept domains{removed},"
        f" {graph.number_of_edges()} links",
        fontsize=10,
    )
    _fit_legends(ax, plan.map.bounds)
    return ax.figure


def _prepares_links(ax: Axes, plan: Plan, position: dict[Hashable, np.ndarray]) -> None:
    """The graph's links: grey arrows (plain lines when there are too many for arrows),
    the planned path's links thick and blue above them."""
    from matplotlib.collections import LineCollection

    path_edges = list(itertools.pairwise(plan.path))
    on_route = set(path_edges)
    edges = [(a, b) for a, b in plan.graph.edges if (a, b) not in on_route]
    if len(edges) <= _ARROWS_UP_TO:
        for a, b in edges:
            _arrow(ax, position[a], position[b], color=COLORS["edge"], width=0.7, zorder=1)
    else:
        ax.add_collection(
            LineCollection(
                [(position[a], position[b]) for a, b in edges],
                colors=COLORS["edge"],
                linewidths=0.3,
                zorder=1,
            )
        )
    for a, b in path_edges:
        _arrow(ax, position[a], position[b], color=COLORS["path"], width=2.0, zorder=3)


def _prepares_key(ax: Axes) -> None:
    """Legend entries for the graph's markers and links (artists that draw nothing)."""
    for marker, color, label in (
        ("o", "white", "flow policy"),
        ("s", "white", "stop policy"),
        ("o", COLORS["start"], "start domain"),
        ("o", COLORS["goal"], "goal domain"),
        ("o", COLORS["path"], "on the path"),
    ):
        ax.plot([], [], marker, color=color, markeredgecolor="black", label=label)
    ax.plot([], [], "-", color=COLORS["path"], linewidth=2, label="planned path")
    ax.plot([], [], "-", color=COLORS["edge"], label="i prepares j (i → j)")


def _new_figure(rows: int, figsize: tuple[float, float]) -> tuple[Figure, list[Axes]]:
    """A new Agg figure (untracked by pyplot) with ``rows`` axes sharing the time axis."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=figsize, dpi=_DPI, layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(rows, 1, sharex=True)
    return figure, list(np.atleast_1d(axes))


def run_signals(sim: Simulation) -> dict[str, np.ndarray]:
    """Per-step signals of the run: time, ball state, angles, references, active policy."""
    from ballbotnav.dynamics.model import external_state

    ex = sim.execution
    n = int(ex.steps[0])
    y = ex.log.y[0, :n]
    return {
        "t": np.arange(n) * sim.robot.control_dt,
        "ext": external_state(y, sim.robot.ball_radius),
        "phi": y[:, 2:4],
        "phi_des": ex.log.phi_des[0, :n],
        "x_des": ex.log.x_des[0, :n],
        "policy": ex.policy[0, :n],
    }


def _policy_colors(count: int) -> list[tuple[float, ...]]:
    """``count`` distinct colours: tab10's, then tab20's lighter ones; for more policies than
    those 18, as many hues of a continuous map, taken in golden-ratio steps so that
    policies next to each other on a route differ (none repeats: the key stays unambiguous)."""
    from matplotlib import colormaps

    dark, light = colormaps["tab10"], colormaps["tab20"]
    # tab10's grey (7) is left out: grey is station keeping's.
    palette = [dark(k) for k in range(10) if k != 7]
    palette += [light(2 * k + 1) for k in range(10) if k != 7]
    if count <= len(palette):
        return palette[:count]
    hues = colormaps["turbo"]
    return [hues(0.05 + 0.9 * ((k * 0.618034) % 1.0)) for k in range(count)]


def _mark_switches(ax: Axes, sim: Simulation) -> None:
    """The policy switches as grey lines and the pushes applied as red bands."""
    for switch in sim.execution.switches[0][1:]:
        ax.axvline(switch.t, color="#bbbbbb", linewidth=0.6, zorder=0)
    for push in sim.applied_pushes:
        ax.axvspan(push.t, push.t + push.duration, color="#d62728", alpha=0.15, lw=0, zorder=0)


def plot_paths(sim: Simulation, *, ax: Axes | None = None) -> Figure:
    """The executed ball path among the obstacles (paper Fig. 5).

    Each policy that ran or was planned has a colour, and the key beside the map names
    them: its footprints (inner D filled, outer D' outlined) and the stretch of the ball's
    path it was active for are drawn in it, and its id is written at its domain's tip. The
    path is grey while station keeping. Also the switch points (black dots), the pushes
    (red arrows, 1 cm per 0.5 N, ending where the push began), the replans, recoveries and
    waits (red diamonds) and the final position. Each moving obstacle is drawn where it was
    at t = 0 (see :func:`draw_map`), along its track at a few times (outlines labelled with
    the time) and where it came closest to the robot (with the robot's disc at that time).
    """
    ax = new_axes(ax, bounds=sim.plan.map.bounds, extra_width=_LEGEND_WIDTH)
    draw_map(ax, sim.plan.map, robot_radius=sim.plan.robot_radius)
    sig = run_signals(sim)
    xy, pol = sig["ext"][:, :2], sig["policy"]
    colour = _draw_policies(ax, sim, xy, pol)
    replans = [e.t for e in sim.execution.events[0] if e.kind in ("replan", "recover", "wait")]
    # A moving obstacle is drawn where it was when the robot replanned or waited, so that the
    # two can be matched by their time labels; evenly over the run if it never did.
    snapshots = replans or list(np.linspace(0.0, sig["t"][-1], _MOVING_SNAPSHOTS + 1)[1:])
    for obstacle in sim.plan.map.moving_obstacles:
        _draw_moving(ax, obstacle, sig["t"], xy, sim.plan.robot_radius, snapshots)
    dt = sim.robot.control_dt
    switches = [_step_at(s.t, xy, dt) for s in sim.execution.switches[0][1:]]
    if switches:
        ax.plot(*xy[switches].T, "o", color="black", markersize=3.5, zorder=9, label="switch")
    ax.plot(*xy[-1], "X", color="black", markersize=8, zorder=10, label="end")
    _draw_pushes(ax, sim.pushes, xy, dt)
    _draw_replans(ax, replans, xy, dt)
    _legend_beside(ax, loc="outside right lower")
    _policy_key(ax, colour, holding=bool((pol < 0).any()))
    summary = sim.outcome
    if sim.outcome == "reached":
        summary += f" in {sim.execution.end_time[0]:.1f} s"
    ran = sim.execution.executed[0]
    count = f"{len(set(ran))} policies" + (
        f" ({len(ran)} activations)" if len(set(ran)) != len(ran) else ""
    )
    ax.set_title(literal(f"{sim.plan.map.name}: {summary}, {count}"), fontsize=10)
    _fit_legends(ax, sim.plan.map.bounds)
    return ax.figure


def _step_at(t: float, xy: np.ndarray, dt: float) -> int:
    """The index into a run's positions ``xy`` (recorded every ``dt`` [s]) at time ``t``
    [s]: the last one for a time past the end."""
    return min(round(t / dt), len(xy) - 1)


def _draw_pushes(ax: Axes, pushes: Sequence[Push], xy: np.ndarray, dt: float) -> None:
    """Each push as a red arrow (1 cm per 0.5 N) ending where the ball (at ``xy``, every
    ``dt`` [s]) was when it began, labelled at its tail with its time and force."""
    for n, push in enumerate(pushes):
        where = xy[_step_at(push.t, xy, dt)]
        tail = where - 0.02 * np.array([push.fx, push.fy])
        _labelled_arrow(
            ax, tail, where, COLORS["removed"], 11,
            f"{push.t:.1f} s, {np.hypot(push.fx, push.fy):.0f} N",
            xy=tail, fontsize=7, ha="center", va="center", path_effects=_outlined(),
        )  # fmt: skip
        ax.plot([], [], color=COLORS["removed"], label="push" if n == 0 else None)


def _draw_replans(ax: Axes, times: Sequence[float], xy: np.ndarray, dt: float) -> None:
    """Red diamonds where the ball (at ``xy``, every ``dt`` [s]) was when the robot
    replanned, recovered or began to wait, with the time below them (alternately lower, so
    that close ones stay apart)."""
    for n, t in enumerate(times):
        where = xy[_step_at(t, xy, dt)]
        ax.plot(
            *where,
            "D",
            color=COLORS["removed"],
            markersize=7,
            markeredgecolor="black",
            zorder=11,
            label="replan / recover / wait" if n == 0 else None,
        )
        ax.annotate(
            f"{t:.1f} s",
            where,
            xytext=(0, -8 - 8 * (n % 2)),
            textcoords="offset points",
            ha="center",
            va="top",
            fontsize=7,
            color=COLORS["removed"],
            zorder=11,
        )


def _draw_policies(
    ax: Axes, sim: Simulation, xy: np.ndarray, pol: np.ndarray
) -> dict[str, tuple[float, ...]]:
    """Each policy that was active in its colour: footprints, id at the tip and the
    stretch of the path ``xy`` it was active for (``pol``: index into the executed sequence
    per step, -1 while station keeping); planned policies that never ran in grey. Returns
    the colour of each policy that was active, in the order they ran."""
    from matplotlib.collections import LineCollection

    sequence = list(sim.execution.sequence)
    active = [sequence[k] for k in np.unique(pol) if k >= 0]
    ran = list(dict.fromkeys([*sim.execution.executed[0], *active]))
    palette = _policy_colors(len(ran))
    colour = {pid: palette[k] for k, pid in enumerate(ran)}
    unused = [pid for pid in dict.fromkeys(sim.plan.path) if pid not in colour]
    if unused:
        draw_footprints(
            ax,
            [sim.plan.domain(pid) for pid in unused],
            color=_HOLDING,
            inner_alpha=0.1,
            outer_style=":",
            linewidth=0.7,
            label="planned, not run",
        )
    for pid in [*unused, *ran]:
        domain = sim.plan.domain(pid)
        tint = colour.get(pid, _HOLDING)
        if pid in colour:
            draw_footprints(
                ax, [domain], color=tint, inner_alpha=0.18, outer_style="-", linewidth=0.7
            )
        ax.annotate(
            literal(pid),
            domain.goal_position,
            xytext=(0, 6),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=7,
            fontweight="bold",
            color=tint,
            path_effects=_outlined(width=2.0),
            zorder=12,
        )
    segments = np.stack([xy[:-1], xy[1:]], axis=1)
    ax.add_collection(
        LineCollection(
            segments,
            colors=[colour[sequence[k]] if k >= 0 else _HOLDING for k in pol[:-1]],
            linewidths=2.2,
            zorder=8,
        )
    )
    return colour


_ENTRY_HEIGHT = 0.19
"""Inches a legend entry takes at font size 8."""


def _policy_key(ax: Axes, colour: dict[str, tuple[float, ...]], *, holding: bool) -> None:
    """The colour key of the policies, beside the map above the other legend, in the
    order they ran; in as many columns as it takes for both to fit the figure's height."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, linewidth=3) for c in colour.values()]
    labels = [literal(pid) for pid in colour]
    if holding:
        handles.append(Line2D([], [], color=_HOLDING, linewidth=3))
        labels.append("station keeping")
    others = len(ax.get_legend_handles_labels()[0])
    room = ax.figure.get_figheight() - 0.6 - _ENTRY_HEIGHT * (others + 2)
    rows = max(3, int(room / _ENTRY_HEIGHT))
    ax.figure.legend(
        handles,
        labels,
        loc="outside right upper",
        fontsize=8,
        title="active policy",
        title_fontsize=8,
        ncols=-(-len(labels) // rows),
        framealpha=0.9,
    )


def _draw_moving(
    ax: Axes,
    obstacle: Obstacle,
    t: np.ndarray,
    xy: np.ndarray,
    robot_radius: float,
    snapshots: Sequence[float],
) -> None:
    """A moving obstacle over a run whose ball positions ``xy`` (n, 2) were at times ``t``
    (n,): its track, outlines at the times ``snapshots`` [s] and where it came closest to
    the robot."""
    import shapely
    from matplotlib.patches import Circle, Polygon

    color = COLORS["moving"]
    start = np.asarray(obstacle.shape.centroid.coords[0])
    track = start + obstacle.offset(np.array([0.0, t[-1]]))
    ax.plot(track[:, 0], track[:, 1], ":", color=color, linewidth=1.0, zorder=3)
    for when in snapshots:
        outline = np.asarray(obstacle.shape_at(when).exterior.coords)
        ax.add_patch(
            Polygon(outline, closed=True, fill=False, edgecolor=color, linewidth=0.7, zorder=3)
        )
        ax.annotate(
            f"{when:.1f} s",
            (outline[:, 0].max(), start[1] + obstacle.offset(when)[1]),
            xytext=(3, 0),
            textcoords="offset points",
            ha="left",
            va="center",
            fontsize=7,
            color=color,
            zorder=4,
        )
    gap = obstacle.distance(xy, t) - robot_radius
    k = int(np.argmin(gap))
    outline = np.asarray(obstacle.shape_at(t[k]).exterior.coords)
    ax.add_patch(
        Polygon(
            outline,
            closed=True,
            facecolor=color,
            alpha=0.8,
            edgecolor="black",
            linewidth=0.8,
            zorder=4,
            label=literal(f"{obstacle.id} closest: {gap[k]:.2f} m at {t[k]:.1f} s"),
        )
    )
    ax.add_patch(
        Circle(xy[k], robot_radius, fill=False, edgecolor="black", linestyle="--", zorder=9)
    )
    # The gap itself, from the robot's centre to the obstacle's nearest point.
    gap_line = shapely.shortest_line(shapely.Point(xy[k]), obstacle.shape_at(t[k]))
    line = np.asarray(gap_line.coords)
    ax.plot(line[:, 0], line[:, 1], "--", color="black", linewidth=0.7, zorder=9)


def _desired_and_actual(
    sim: Simulation,
    desired: np.ndarray,
    actual: np.ndarray,
    names: tuple[str, str],
    unit: str,
    title: str,
    *,
    extra_rows: int = 0,
) -> tuple[Figure, list[Axes]]:
    """Two stacked time plots (x and y components), desired dashed over actual, with the
    policy switches as vertical lines, and ``extra_rows`` empty axes below them."""
    figure, axes = _new_figure(2 + extra_rows, (8.0, 5.5 + 2.2 * extra_rows))
    t = run_signals(sim)["t"]
    for k, (ax, name) in enumerate(zip(axes, names, strict=False)):
        ax.plot(t, actual[:, k], "-", color=COLORS["path"], linewidth=2.2, label=f"{name} actual")
        ax.plot(
            t,
            desired[:, k],
            "--",
            color=COLORS["goal"],
            linewidth=1.2,
            zorder=3,
            label=f"{name} desired",
        )
        ax.set_ylabel(f"{name} [{unit}]")
    for ax in axes:
        _mark_switches(ax, sim)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    marks = "grey lines: policy switches" + (", red: pushes" if sim.applied_pushes else "")
    axes[0].set_title(f"{title} ({marks})", fontsize=10)
    return figure, axes


def plot_positions(sim: Simulation) -> Figure:
    """Ball position x and y against time, desired and actual (paper Fig. 6), and under
    them the tracking error ``|p - p_des|``."""
    sig = run_signals(sim)
    actual, desired = sig["ext"][:, :2], sig["x_des"]
    figure, axes = _desired_and_actual(
        sim, desired, actual, ("x", "y"), "m", "Ball position", extra_rows=1
    )
    error = np.hypot(*(actual - desired).T)
    axes[2].plot(sig["t"], error, "-", color=COLORS["removed"], linewidth=1.5, label="|p - p_des|")
    axes[2].set_ylabel("tracking error [m]")
    axes[2].set_ylim(bottom=0.0)
    for ax in axes:
        ax.legend(loc="upper left", fontsize=8)
    return figure


def plot_body_angles(sim: Simulation) -> Figure:
    """Body lean angles phi_x and phi_y against time, desired and actual (paper Fig. 7),
    with the robot's lean limit (the largest lean the planners ask for) on either side."""
    sig = run_signals(sim)
    figure, axes = _desired_and_actual(
        sim,
        np.degrees(sig["phi_des"]),
        np.degrees(sig["phi"]),
        ("phi_x", "phi_y"),
        "deg",
        "Body lean angles",
    )
    limit = np.degrees(sim.robot.lean_limit)
    for ax in axes:
        for sign in (1, -1):
            ax.axhline(
                sign * limit,
                color=COLORS["removed"],
                linestyle=":",
                linewidth=1.2,
                label=f"lean limit ±{limit:g}°" if sign > 0 else None,
            )
        ax.legend(loc="upper left", fontsize=8)
    return figure
