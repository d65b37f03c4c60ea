"""The prepares graph (paper Fig. 4b), laid out at the policies' goals, the path highlighted."""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.viz.canvas import (
    COLORS,
    LABELS_UP_TO,
    LEGEND_WIDTH,
    fit_legends,
    legend_beside,
    literal,
    new_axes,
)
from ballbotnav.viz.map_layers import draw_grid

if TYPE_CHECKING:
    from collections.abc import Hashable

    import networkx as nx
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ballbotnav.planning.plan import Plan

__all__ = [
    "plot_prepares",
]


_ARROWS_UP_TO = 2000
"""Above this many edges, the prepares graph is drawn with plain lines (arrows are slow)."""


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

    labelled = len(nodes) <= LABELS_UP_TO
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
    ax = new_axes(ax, bounds=plan.map.bounds, extra_width=LEGEND_WIDTH)
    graph = plan.graph
    position = _spread(graph)
    if plan.map.occupancy is not None:
        draw_grid(ax, plan.map.occupancy, alpha=0.25)
    for obstacle in plan.map.obstacles:
        xy = np.asarray(obstacle.shape.exterior.coords)
        ax.fill(xy[:, 0], xy[:, 1], color=COLORS["obstacle"], alpha=0.15, zorder=0)
    _prepares_links(ax, plan, position)
    _prepares_nodes(ax, plan, position)
    _prepares_key(ax)
    legend_beside(ax)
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
    fit_legends(ax, plan.map.bounds)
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
