"""The executed ball path among the obstacles (paper Fig. 5): each policy in its colour, the
switches, pushes, replans and the moving obstacles over the run."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.execution.modes import Outcome
from ballbotnav.viz.canvas import (
    COLORS,
    LEGEND_WIDTH,
    distinct_colors,
    fit_legends,
    labelled_arrow,
    legend_beside,
    literal,
    new_axes,
    outlined,
    place_labels,
)
from ballbotnav.viz.map_layers import draw_footprints, draw_map, map_view, markers
from ballbotnav.viz.signals import run_signals

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Text

    from ballbotnav.execution.disturbances import Push
    from ballbotnav.execution.simulation import Simulation
    from ballbotnav.geometry.obstacles import Obstacle

__all__ = [
    "plot_paths",
]


_MOVING_SNAPSHOTS = 4
"""Positions of a moving obstacle drawn over a run without replans (besides t = 0 and the
closest one)."""


_HOLDING = "#808080"
"""Colour of the ball path while no policy is active (station keeping)."""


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
    world = sim.plan.map
    sig = run_signals(sim)
    xy, pol = sig["ext"][:, :2], sig["policy"]
    moving = world.moving_obstacles
    closest = [_closest(o, sig["t"], xy, sim.plan.robot_radius) for o in moving]
    # The view holds each moving obstacle where it started and where it came closest.
    nearest = [o.shape_at(sig["t"][k]) for o, (k, _) in zip(moving, closest, strict=True)]
    view = map_view(world, nearest)
    ax = new_axes(ax, bounds=view, extra_width=LEGEND_WIDTH)
    labels = draw_map(ax, world, robot_radius=sim.plan.robot_radius, view=view)
    colour, tips = _draw_policies(ax, sim, xy, pol)
    replans = [e.t for e in sim.execution.events[0] if e.kind in ("replan", "recover", "wait")]
    # A moving obstacle is drawn where it was when the robot replanned or waited, so that the
    # two can be matched by their time labels; evenly over the run if it never did.
    snapshots = replans or list(np.linspace(0.0, sig["t"][-1], _MOVING_SNAPSHOTS + 1)[1:])
    times = []
    for obstacle, near in zip(moving, closest, strict=True):
        times += _draw_moving(ax, obstacle, sig["t"], xy, sim.plan.robot_radius, snapshots, near)
    dt = sim.robot.control_dt
    switches = [_step_at(s.t, xy, dt) for s in sim.execution.switches[0][1:]]
    if switches:
        ax.plot(*xy[switches].T, "o", color="black", markersize=3.5, zorder=9, label="switch")
    ax.plot(*xy[-1], "X", color="black", markersize=8, zorder=10, label="end")
    pushes = _draw_pushes(ax, sim.pushes, xy, dt)
    events = _draw_replans(ax, replans, xy, dt)
    legend_beside(ax, loc="outside right lower")
    _policy_key(ax, colour, holding=bool((pol < 0).any()))
    summary = sim.outcome.label
    if sim.outcome is Outcome.REACHED:
        summary += f" in {sim.execution.end_time[0]:.1f} s"
    ran = sim.execution.executed[0]
    count = f"{len(set(ran))} policies" + (
        f" ({len(ran)} activations)" if len(set(ran)) != len(ran) else ""
    )
    ax.set_title(literal(f"{world.name}: {summary}, {count}"), fontsize=10)
    fit_legends(ax, view)
    # Obstacle ids first (they stay where they are drawn), then the policies, pushes, events.
    diamonds = [tuple(xy[_step_at(t, xy, dt)]) for t in replans]
    place_labels(ax, [*labels, *tips, *pushes, *events, *times], avoid=[*markers(world), *diamonds])
    return ax.figure


def _step_at(t: float, xy: np.ndarray, dt: float) -> int:
    """The index into a run's positions ``xy`` (recorded every ``dt`` [s]) at time ``t``
    [s]: the last one for a time past the end."""
    return min(round(t / dt), len(xy) - 1)


def _draw_pushes(ax: Axes, pushes: Sequence[Push], xy: np.ndarray, dt: float) -> list[Text]:
    """Each push as a red arrow (1 cm per 0.5 N) ending where the ball (at ``xy``, every
    ``dt`` [s]) was when it began, labelled at its tail with its time and force; returns
    the labels."""
    labels = []
    for n, push in enumerate(pushes):
        where = xy[_step_at(push.t, xy, dt)]
        tail = where - 0.02 * np.array([push.fx, push.fy])
        label = labelled_arrow(
            ax, tail, where, COLORS["removed"], 11,
            f"{push.t:.1f} s, {np.hypot(push.fx, push.fy):.0f} N",
            xy=tail, fontsize=7, ha="center", va="center", path_effects=outlined(),
        )  # fmt: skip
        labels.append(label)
        ax.plot([], [], color=COLORS["removed"], label="push" if n == 0 else None)
    return labels


def _draw_replans(ax: Axes, times: Sequence[float], xy: np.ndarray, dt: float) -> list[Text]:
    """Red diamonds where the ball (at ``xy``, every ``dt`` [s]) was when the robot
    replanned, recovered or began to wait, with the time below them; returns the labels."""
    labels = []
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
        label = ax.annotate(
            f"{t:.1f} s",
            where,
            xytext=(0, -8),
            textcoords="offset points",
            ha="center",
            va="top",
            fontsize=7,
            color=COLORS["removed"],
            path_effects=outlined(width=2.0),
            zorder=11,
        )
        labels.append(label)
    return labels


def _draw_policies(
    ax: Axes, sim: Simulation, xy: np.ndarray, pol: np.ndarray
) -> tuple[dict[str, tuple[float, ...]], list[Text]]:
    """Each policy that was active in its colour: footprints, id at the tip and the
    stretch of the path ``xy`` it was active for (``pol``: index into the executed sequence
    per step, -1 while station keeping); planned policies that never ran in grey. Returns
    the colour of each policy that was active, in the order they ran, and the ids drawn."""
    from matplotlib.collections import LineCollection

    sequence = list(sim.execution.sequence)
    active = [sequence[k] for k in np.unique(pol) if k >= 0]
    ran = list(dict.fromkeys([*sim.execution.executed[0], *active]))
    palette = distinct_colors(len(ran))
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
    labels = []
    for pid in [*unused, *ran]:
        domain = sim.plan.domain(pid)
        tint = colour.get(pid, _HOLDING)
        if pid in colour:
            draw_footprints(
                ax, [domain], color=tint, inner_alpha=0.18, outer_style="-", linewidth=0.7
            )
        label = ax.annotate(
            literal(pid),
            domain.goal_position,
            xytext=(0, 6),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=7,
            fontweight="bold",
            color=tint,
            path_effects=outlined(width=2.0),
            zorder=12,
        )
        labels.append(label)
    segments = np.stack([xy[:-1], xy[1:]], axis=1)
    ax.add_collection(
        LineCollection(
            segments,
            colors=[colour[sequence[k]] if k >= 0 else _HOLDING for k in pol[:-1]],
            linewidths=2.2,
            zorder=8,
        )
    )
    return colour, labels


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


def _closest(
    obstacle: Obstacle, t: np.ndarray, xy: np.ndarray, robot_radius: float
) -> tuple[int, float]:
    """The step at which a moving obstacle came closest to the robot's disc (ball positions
    ``xy`` (n, 2) at times ``t`` (n,)) and the gap [m] then."""
    gap = obstacle.distance(xy, t) - robot_radius
    k = int(np.argmin(gap))
    return k, float(gap[k])


def _draw_moving(
    ax: Axes,
    obstacle: Obstacle,
    t: np.ndarray,
    xy: np.ndarray,
    robot_radius: float,
    snapshots: Sequence[float],
    closest: tuple[int, float],
) -> list[Text]:
    """A moving obstacle over a run whose ball positions ``xy`` (n, 2) were at times ``t``
    (n,): its track, outlines at the times ``snapshots`` [s] and where it came closest to
    the robot (``closest``: the step and the gap, :func:`_closest`); returns the time
    labels."""
    import shapely
    from matplotlib.patches import Circle, Polygon

    color = COLORS["moving"]
    start = np.asarray(obstacle.shape.centroid.coords[0])
    track = start + obstacle.offset(np.array([0.0, t[-1]]))
    ax.plot(track[:, 0], track[:, 1], ":", color=color, linewidth=1.0, zorder=3)
    labels = []
    for when in snapshots:
        outline = np.asarray(obstacle.shape_at(when).exterior.coords)
        ax.add_patch(
            Polygon(outline, closed=True, fill=False, edgecolor=color, linewidth=0.7, zorder=3)
        )
        label = ax.annotate(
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
        labels.append(label)
    k, gap = closest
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
            label=literal(f"{obstacle.id} closest: {gap:.2f} m at {t[k]:.1f} s"),
        )
    )
    ax.add_patch(
        Circle(xy[k], robot_radius, fill=False, edgecolor="black", linestyle="--", zorder=9)
    )
    # The gap itself, from the robot's centre to the obstacle's nearest point.
    gap_line = shapely.shortest_line(shapely.Point(xy[k]), obstacle.shape_at(t[k]))
    line = np.asarray(gap_line.coords)
    ax.plot(line[:, 0], line[:, 1], "--", color="black", linewidth=0.7, zorder=9)
    return labels
