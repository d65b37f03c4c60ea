"""``ballbotnav simulate [MAP POLICIES]``: plan, execute on the 3D ballbot, write the results."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

from ballbotnav.cli.options import ProgressLine, output_option, robot_option, seed_option
from ballbotnav.errors import BallbotnavError, InputError
from ballbotnav.executor import ExecutionOptions
from ballbotnav.fileio import data_path, write_csv, write_json
from ballbotnav.search import load_scenario
from ballbotnav.simulation import simulate, summary_document, trajectory_table

__all__ = ["simulate_command"]


@click.command("simulate")
@click.argument("map_path", metavar="[MAP", required=False)
@click.argument("policies_path", metavar="POLICIES]", required=False)
@output_option
@robot_option
@click.option(
    "--duration",
    type=click.FloatRange(min=0.0, min_open=True),
    default=300.0,
    show_default=True,
    help="Longest simulated time [s].",
)
@click.option(
    "--every",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Keep every N-th control step in trajectory.csv.",
)
@seed_option("Seed of every random choice (recorded in summary.json).")
@click.option("--no-plots", is_flag=True, help="Skip the figures.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors.")
def simulate_command(
    map_path: str | None,
    policies_path: str | None,
    output: Path,
    robot_path: str | None,
    duration: float,
    every: int,
    seed: int,
    no_plots: bool,
    quiet: bool,
) -> None:
    """Plan the policy sequence and simulate the 3D ballbot executing it.

    With no MAP and POLICIES, runs the bundled paper scenario. Writes DIR/trajectory.csv,
    DIR/summary.json and the figures paths.png, positions.png, body_angles.png and
    prepares.png. Exit 0 when the goal is reached, 1 for any other outcome, 2 on bad input.
    """
    if (map_path is None) != (policies_path is None):
        raise InputError.single("simulate", "POLICIES", "give both MAP and POLICIES, or neither")
    if map_path is None or policies_path is None:
        map_path = str(data_path("maps", "paper.yaml"))
        policies_path = str(data_path("maps", "paper-policies.yaml"))
    scenario = load_scenario(map_path, policies_path, robot_path)
    started = time.perf_counter()
    progress = ProgressLine(enabled=not quiet and sys.stderr.isatty())
    try:
        sim = simulate(scenario, ExecutionOptions(duration=duration), progress=progress)
    finally:
        progress.close()
    wall_time = time.perf_counter() - started
    header, rows = trajectory_table(sim, every)
    summary = summary_document(
        sim, map_path=map_path, policies_path=policies_path, seed=seed, wall_time=wall_time
    )
    figures = {}
    if not no_plots:
        from ballbotnav import figures as fig

        figures = {output / "prepares.png": fig.plot_prepares(sim.plan)}
        if sim.execution is not None:
            figures |= {
                output / "paths.png": fig.plot_paths(sim),
                output / "positions.png": fig.plot_positions(sim),
                output / "body_angles.png": fig.plot_body_angles(sim),
            }
    try:
        write_csv(output / "trajectory.csv", header, rows)
        write_json(output / "summary.json", summary)
        for path, figure in figures.items():
            fig.save_figure(figure, path)
    except OSError as exc:
        raise BallbotnavError(f"cannot write to {output}: {exc.strerror or exc}") from None
    if not quiet:
        click.echo(f"outcome: {sim.outcome}")
        if sim.plan.success:
            click.echo(f"planned: {' -> '.join(sim.plan.path)}")
        click.echo(
            f"goal error {summary['goal_error']:.3f} m, "
            f"max lean {summary['max_lean_deg']:.1f} deg, "
            f"simulated {summary['duration']:.1f} s in {wall_time:.1f} s"
        )
        click.echo(f"wrote {output}/")
    if not sim.plan.success:
        raise sim.plan.no_plan_error()
    if sim.outcome != "reached":
        raise BallbotnavError(f"the robot did not reach the goal: {sim.outcome}")
