"""A simulated run's output files, written together: what ``ballbotnav simulate`` writes.

:func:`write_run` writes ``trajectory.csv``, ``summary.json``, the figures (``paths.png``,
``positions.png``, ``body_angles.png``, ``prepares.png``) and, if asked, the animation
(``run.gif``, ``run.mp4`` with ffmpeg) into a directory, all of them or none
(:class:`~ballbotnav.io.outputs.OutputSet`): an error half way leaves the directory as it was.
"""

from __future__ import annotations

import os
from pathlib import Path

from ballbotnav.errors import BallbotnavError
from ballbotnav.execution.simulation import (
    CSV_RATE,
    Simulation,
    csv_every,
    summary_document,
    trajectory_table,
)
from ballbotnav.io.files import json_text, write_csv
from ballbotnav.io.outputs import OutputSet
from ballbotnav.viz.canvas import png_bytes
from ballbotnav.viz.paths_figure import plot_paths
from ballbotnav.viz.prepares_figure import plot_prepares
from ballbotnav.viz.time_plots import plot_body_angles, plot_positions

__all__ = ["RUN_FILES", "write_run"]

RUN_FILES = (
    "trajectory.csv",
    "summary.json",
    "prepares.png",
    "paths.png",
    "positions.png",
    "body_angles.png",
    "run.gif",
    "run.mp4",
)
"""Every file a run may write to its directory: an earlier run's that this one does not
write (its figures, before ``plots=False``) are removed with the new set, so that the
directory never mixes two runs; other files in it stay."""


def write_run(
    sim: Simulation,
    directory: str | os.PathLike[str],
    *,
    every: int | None = None,
    plots: bool = True,
    animate: bool = False,
    map_path: str | None = None,
    policies_path: str | None = None,
) -> list[Path]:
    """Write a simulated run's files into ``directory`` (created if needed), all or none.

    Parameters
    ----------
    every : int, optional
        Keep every ``every``-th control step in ``trajectory.csv`` (1: every one); by default
        :data:`~ballbotnav.execution.simulation.CSV_RATE` rows a second (every 10th step at
        500 Hz). The final state is always the last row.
    plots : bool
        Write the figures (``paths.png``, ``positions.png``, ``body_angles.png`` and
        ``prepares.png``; a run without a plan has only ``prepares.png``).
    animate : bool
        Write ``run.gif`` too (and ``run.mp4`` when ``ffmpeg`` is on the PATH).
    map_path, policies_path : str, optional
        The files ``summary.json`` names (default: the scenario's, see
        :func:`~ballbotnav.execution.simulation.summary_document`).

    Returns
    -------
    list of Path
        The files written, in the order they were made.

    Raises
    ------
    BallbotnavError
        When the run diverged (its state is no longer finite: no summary can be written).
    OSError
        When the files cannot be written; ``directory`` is then as it was.
    """
    if every is None:
        every = csv_every(CSV_RATE, sim.robot.control_rate)
    if every < 1:
        raise ValueError(f"every must be at least 1, got {every}")
    summary = summary_document(sim, map_path=map_path, policies_path=policies_path)
    try:
        summary_text = json_text(summary)
    except ValueError:
        raise BallbotnavError("the simulation diverged: its state is no longer finite") from None
    with OutputSet(directory, RUN_FILES) as out:
        write_csv(out.staged("trajectory.csv"), *trajectory_table(sim, every))
        out.write("summary.json", summary_text)
        if plots:
            out.write("prepares.png", png_bytes(plot_prepares(sim.plan)))
            if sim.execution is not None:
                out.write("paths.png", png_bytes(plot_paths(sim)))
                out.write("positions.png", png_bytes(plot_positions(sim)))
                out.write("body_angles.png", png_bytes(plot_body_angles(sim)))
        if animate and sim.execution is not None:
            from ballbotnav.viz.animation import animate_run

            for name, data in animate_run(sim).items():
                out.write(name, data)
    return out.paths
