"""``ballbotnav simulate [MAP POLICIES]``: plan, execute on the 3D ballbot, write the results."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ballbotnav.cli.options import (
    FiniteRange,
    ProgressLine,
    output_option,
    robot_option,
    seed_option,
)
from ballbotnav.errors import BallbotnavError, InputError
from ballbotnav.execution.disturbances import (
    MAX_PUSH_FORCE,
    MAX_RANDOM_PUSHES,
    MAX_SENSOR_NOISE,
    Disturbances,
    Push,
    SensorNoise,
)
from ballbotnav.execution.executor import ExecutionOptions
from ballbotnav.execution.simulation import simulate, summary_document, trajectory_table
from ballbotnav.io.files import atomic_write, data_path, json_text, write_csv
from ballbotnav.io.scenario import load_scenario

__all__ = ["simulate_command"]


class _Numbers(click.ParamType):
    """A comma-separated list of ``count`` finite numbers, converted by ``build``."""

    def __init__(self, name: str, count: int, build: Callable[..., Any]) -> None:
        self.name, self.count, self.build = name, count, build

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if not isinstance(value, str):
            return value
        try:
            numbers = [float(v) for v in value.split(",")]
        except ValueError:
            numbers = []
        if len(numbers) != self.count or not all(math.isfinite(v) for v in numbers):
            self.fail(f"expected {self.count} comma-separated numbers ({self.name}), got {value!r}")
        try:
            return self.build(*numbers)
        except ValueError as exc:
            self.fail(f"{value!r}: {exc}")


def _push(t: float, fx: float, fy: float, duration: float) -> Push:
    if t < 0 or duration <= 0:
        raise ValueError("needs T >= 0 and DUR > 0")
    if max(abs(fx), abs(fy)) > MAX_PUSH_FORCE:
        raise ValueError(f"needs |FX|, |FY| <= {MAX_PUSH_FORCE:g} N")
    return Push(t, fx, fy, duration)


def _force_range(lo: float, hi: float) -> tuple[float, float]:
    if not 0 <= lo <= hi <= MAX_PUSH_FORCE:
        raise ValueError(f"needs 0 <= LO <= HI <= {MAX_PUSH_FORCE:g} N")
    return lo, hi


def _noise(angle: float, rate: float) -> SensorNoise:
    if not (0 <= angle <= MAX_SENSOR_NOISE[0] and 0 <= rate <= MAX_SENSOR_NOISE[1]):
        limits = "SIGMA_ANGLE <= {:g} rad, SIGMA_RATE <= {:g} rad/s".format(*MAX_SENSOR_NOISE)
        raise ValueError(f"needs non-negative standard deviations, {limits}")
    return SensorNoise(angle, rate)


PUSH = _Numbers("T,FX,FY,DUR", 4, _push)
NOISE = _Numbers("SIGMA_ANGLE,SIGMA_RATE", 2, _noise)
FORCE_RANGE = _Numbers("LO,HI", 2, _force_range)


def _given(ctx: click.Context, name: str) -> bool:
    """Whether the option ``name`` was given on the command line (not left at its default)."""
    return ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT


@click.command("simulate")
@click.argument("map_path", metavar="[MAP", required=False)
@click.argument("policies_path", metavar="POLICIES]", required=False)
@output_option
@robot_option
@click.option(
    "--duration",
    type=FiniteRange(min=0.0, min_open=True),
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
@click.option(
    "--push",
    "push_specs",
    type=PUSH,
    multiple=True,
    metavar="T,FX,FY,DUR",
    help="Push the body: FX, FY [N] on its centre of mass from T for DUR [s]. Repeatable.",
)
@click.option(
    "--random-pushes",
    type=click.IntRange(0, MAX_RANDOM_PUSHES),
    default=0,
    help="Add N pushes of random direction, magnitude (--push-force) and time (seeded).",
)
@click.option(
    "--push-force",
    type=FORCE_RANGE,
    default="10,40",
    show_default=True,
    metavar="LO,HI",
    help="Magnitude range [N] of the random pushes (0.5 s each).",
)
@click.option(
    "--sensor-noise",
    type=NOISE,
    default=None,
    metavar="SIGMA_ANGLE,SIGMA_RATE",
    help="Gaussian noise [rad, rad/s] on the measured angles and rates (seeded).",
)
@click.option(
    "--model-error",
    type=FiniteRange(0.0, 0.9),
    default=0.0,
    metavar="FRACTION",
    help="Perturb the simulated robot's masses, inertias and COM height by up to FRACTION.",
)
@click.option(
    "--look-ahead",
    type=FiniteRange(min=0.0),
    default=ExecutionOptions.look_ahead,
    show_default=True,
    metavar="S",
    help="Horizon [s] over which moving obstacles block the domains they will sweep.",
)
@click.option(
    "--no-scenario",
    is_flag=True,
    help="Ignore the map's scenario section (its pushes, noise and model error).",
)
@click.option("--no-plots", is_flag=True, help="Skip the figures.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors.")
@click.pass_context
def simulate_command(
    ctx: click.Context,
    map_path: str | None,
    policies_path: str | None,
    output: Path,
    robot_path: str | None,
    duration: float,
    every: int,
    seed: int,
    push_specs: tuple[Push, ...],
    random_pushes: int,
    push_force: tuple[float, float],
    sensor_noise: SensorNoise | None,
    model_error: float,
    look_ahead: float,
    no_scenario: bool,
    no_plots: bool,
    quiet: bool,
) -> None:
    """Plan the policy sequence and simulate the 3D ballbot executing it.

    With no MAP and POLICIES, runs the bundled paper scenario. The disturbances are the map's
    `scenario` section (unless --no-scenario), each entry replaced by its option when one is
    given. Writes
    DIR/trajectory.csv, DIR/summary.json and the figures paths.png, positions.png,
    body_angles.png and prepares.png. Exit 0 when the goal is reached, 1 for any other
    outcome, 2 on bad input.
    """
    if (map_path is None) != (policies_path is None):
        raise InputError.single("simulate", "POLICIES", "give both MAP and POLICIES, or neither")
    if map_path is None or policies_path is None:
        map_path = str(data_path("maps", "paper.yaml"))
        policies_path = str(data_path("maps", "paper-policies.yaml"))
    scenario = load_scenario(map_path, policies_path, robot_path)
    given = Disturbances() if no_scenario else scenario.disturbances
    disturbances = Disturbances(
        pushes=push_specs if push_specs else given.pushes,
        random_pushes=random_pushes if _given(ctx, "random_pushes") else given.random_pushes,
        push_force=push_force if _given(ctx, "push_force") else given.push_force,
        sensor_noise=sensor_noise if _given(ctx, "sensor_noise") else given.sensor_noise,
        model_error=model_error if _given(ctx, "model_error") else given.model_error,
    )
    started = time.perf_counter()
    progress = ProgressLine(enabled=not quiet and sys.stderr.isatty())
    try:
        sim = simulate(
            scenario,
            ExecutionOptions(duration=duration, look_ahead=look_ahead),
            disturbances=disturbances,
            seed=seed,
            progress=progress,
        )
    finally:
        progress.close()
    wall_time = time.perf_counter() - started
    header, rows = trajectory_table(sim, every)
    summary = summary_document(
        sim, map_path=map_path, policies_path=policies_path, seed=seed, wall_time=wall_time
    )
    figures = {}
    if not no_plots:
        from ballbotnav.viz import figures as fig

        figures = {output / "prepares.png": fig.plot_prepares(sim.plan)}
        if sim.execution is not None:
            figures |= {
                output / "paths.png": fig.plot_paths(sim),
                output / "positions.png": fig.plot_positions(sim),
                output / "body_angles.png": fig.plot_body_angles(sim),
            }
    try:
        summary_text = json_text(summary)
    except ValueError:
        raise BallbotnavError("the simulation diverged: its state is no longer finite") from None
    try:
        write_csv(output / "trajectory.csv", header, rows)
        atomic_write(output / "summary.json", summary_text)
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
