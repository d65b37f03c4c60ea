"""The plan (paper Fig. 4a/5 without the trajectory): every domain's footprints, the removed
ones and the planned sequence."""

from __future__ import annotations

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
    outlined,
    place_labels,
)
from ballbotnav.viz.map_layers import draw_footprints, draw_map, draw_tips, map_view, markers

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Text

    from ballbotnav.planning.plan import Plan

__all__ = [
    "plot_plan",
]


def plot_plan(plan: Plan, *, ax: Axes | None = None) -> Figure:
    """The workspace with every domain's footprints and the planned sequence (Fig. 4a, 5).

    Kept domains are drawn grey-blue (inner D filled, outer D' dashed), removed ones red and
    dotted, the sequence blue, numbered in execution order and named, joined start-to-goal by
    a line through the goals. The figure takes the map's aspect ratio, the legend beside it.
    """
    view = map_view(plan.map)
    ax = new_axes(ax, bounds=view, extra_width=LEGEND_WIDTH)
    labels = draw_map(ax, plan.map, robot_radius=plan.robot_radius, view=view)
    _draw_plan_domains(ax, plan)
    labels += _draw_route(ax, plan)
    if len(plan.domains) <= LABELS_UP_TO:
        labels += _label_off_path(ax, plan)
    legend_beside(ax)
    ax.set_title(literal(f"{plan.map.name}: {_plan_summary(plan)}"), fontsize=10)
    fit_legends(ax, view)
    place_labels(ax, labels, avoid=markers(plan.map))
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
    draw_tips(ax, kept + dropped, COLORS["edge"], zorder=6)
    draw_tips(ax, sequence, COLORS["path"], zorder=7)


def _draw_route(ax: Axes, plan: Plan) -> list[Text]:
    """The planned sequence as a line from the start through its goals, each goal numbered
    in execution order and named; returns the labels."""
    sequence = list(plan.sequence)
    if not sequence:
        return []
    route = np.array([plan.map.start_position] + [d.goal_position for d in sequence])
    ax.plot(route[:, 0], route[:, 1], "-", color=COLORS["path"], linewidth=1.5, alpha=0.8, zorder=8)
    return [
        ax.annotate(
            literal(f"{k} {d.id}"),
            d.goal_position,
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=8,
            color=COLORS["path"],
            fontweight="bold",
            path_effects=outlined(width=2.0),
            zorder=10,
        )
        for k, d in enumerate(sequence, start=1)
    ]


def _label_off_path(ax: Axes, plan: Plan) -> list[Text]:
    """The ids of the domains off the planned path beside their goals (removed ones red);
    returns the labels."""
    on_path, removed = set(plan.path), set(plan.removed)
    return [
        ax.annotate(
            literal(d.id),
            d.goal_position,
            xytext=(4, -10),
            textcoords="offset points",
            fontsize=7,
            color=COLORS["removed"] if d.id in removed else "#555555",
            zorder=10,
        )
        for d in plan.domains
        if d.id not in on_path
    ]


def _plan_summary(plan: Plan) -> str:
    """The plan in a few words, for the title: its length, cost and removed domains, or why
    there is none."""
    if not plan.success:
        return f"no plan ({plan.reason})"
    return (
        f"{len(plan.path)} policies, cost {plan.cost:.2f} m"
        f" — {len(set(plan.removed))} of {len(plan.domains)} domains removed"
    )
