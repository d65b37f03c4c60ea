"""A simulated run against time: ball positions (paper Fig. 6) and body lean angles (Fig. 7),
desired and actual."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.viz.canvas import COLORS, new_figure
from ballbotnav.viz.signals import run_signals

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ballbotnav.execution.simulation import Simulation

__all__ = [
    "plot_body_angles",
    "plot_positions",
]


def _mark_switches(ax: Axes, sim: Simulation) -> None:
    """The policy switches as grey lines and the pushes applied as red bands."""
    for switch in sim.execution.switches[0][1:]:
        ax.axvline(switch.t, color="#bbbbbb", linewidth=0.6, zorder=0)
    for push in sim.applied_pushes:
        ax.axvspan(push.t, push.t + push.duration, color="#d62728", alpha=0.15, lw=0, zorder=0)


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
    figure, axes = new_figure(2 + extra_rows, (8.0, 5.5 + 2.2 * extra_rows))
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
