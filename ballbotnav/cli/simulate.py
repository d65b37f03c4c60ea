"""``ballbotnav simulate [MAP POLICIES]``: plan, execute on the 3D ballbot, write the results."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from ballbotnav.cli.library import link_options, linked
from ballbotnav.cli.options import (
    FiniteRange,
    Numbers,
    cache_options,
    output_option,
    path_argument,
    query_options,
    quiet_option,
    robot_option,
    seed_option,
    via_option,
    writing_to,
)
from ballbotnav.cli.progress import Progress

if TYPE_CHECKING:
    from ballbotnav.dynamics.params import RobotParams
    from ballbotnav.execution.disturbances import Disturbances, Push, SensorNoise
    from ballbotnav.execution.scenario import Scenario
    from ballbotnav.execution.simulation import Simulation

__all__ = ["simulate_command"]

MAX_EVERY = 10**9
"""The largest ``--every`` (anything larger keeps the first step only, as this does)."""


def _push(t: float, fx: float, fy: float, duration: float) -> Push:
    from ballbotnav.execution.disturbances import MAX_PUSH_FORCE, Push

    if t < 0 or duration <= 0:
        raise ValueError("needs T >= 0 and DUR > 0")
    if max(abs(fx), abs(fy)) > MAX_PUSH_FORCE:
        raise ValueError(f"needs |FX|, |FY| <= {MAX_PUSH_FORCE:g} N")
    return Push(t, fx, fy, duration)


def _force_range(lo: float, hi: float) -> tuple[float, float]:
    from ballbotnav.execution.disturbances import MAX_PUSH_FORCE

    if not 0 <= lo <= hi <= MAX_PUSH_FORCE:
        raise ValueError(f"needs 0 <= LO <= HI <= {MAX_PUSH_FORCE:g} N")
    return lo, hi


def _noise(angle: float, rate: float) -> SensorNoise:
    from ballbotnav.execution.disturbances import MAX_SENSOR_NOISE, SensorNoise

    if not (0 <= angle <= MAX_SENSOR_NOISE[0] and 0 <= rate <= MAX_SENSOR_NOISE[1]):
        limits = "SIGMA_ANGLE <= {:g} rad, SIGMA_RATE <= {:g} rad/s".format(*MAX_SENSOR_NOISE)
        raise ValueError(f"needs non-negative standard deviations, {limits}")
    return SensorNoise(angle, rate)


class _CsvRate(click.ParamType):
    """``full`` (every control step: None) or a finite rate > 0 [Hz]."""

    name = "HZ|full"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if value is None or isinstance(value, float):
            return value
        if str(value).strip().lower() == "full":
            return "full"
        try:
            rate = float(value)
        except ValueError:
            rate = math.nan
        if not (math.isfinite(rate) and 0 < rate <= 1e6):
            self.fail(f"expected a rate in Hz (> 0) or 'full', got {value!r}", param, ctx)
        return rate


RATE = _CsvRate()
PUSH = Numbers("T,FX,FY,DUR", 4, _push)
NOISE = Numbers("SIGMA_ANGLE,SIGMA_RATE", 2, _noise)
FORCE_RANGE = Numbers("LO,HI", 2, _force_range)


def _given(ctx: click.Context, name: str) -> bool:
    """Whether the option ``name`` was given on the command line (not left at its default)."""
    return ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT


@click.command("simulate")
@path_argument("map_path", "[MAP", required=False)
@path_argument("policies_path", "POLICIES]", required=False)
@output_option
@robot_option
@query_options
@via_option
@click.option(
    "--duration",
    type=FiniteRange(min=0.0, min_open=True),
    default=None,
    help="Longest simulated time [s].  [default: long enough for the route: the plan's "
    "cost over 0.1 m/s, at least 300, at most what the 1 GiB recording budget allows]",
)
@click.option(
    "--csv-rate",
    type=RATE,
    default=None,
    metavar="HZ|full",
    help="Rows a second in trajectory.csv (full: every control step; the final state "
    "always).  [default: 50]",
)
@click.option(
    "--every",
    type=click.IntRange(1, MAX_EVERY),
    default=None,
    metavar="N",
    help="Keep every N-th control step in trajectory.csv instead (1: every step).",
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
    type=click.IntRange(min=0),
    default=0,
    help="Add N pushes of random direction, magnitude (--push-force) and time (seeded).",
)
@click.option(
    "--push-force",
    type=FORCE_RANGE,
    default=None,
    metavar="LO,HI",
    help="Magnitude range [N] of the random pushes (0.5 s each).  [default: 10,40]",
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
    default=None,
    metavar="S",
    help="Horizon [s] over which moving obstacles block the domains they sweep.  [default: 5]",
)
@click.option(
    "--no-scenario",
    is_flag=True,
    help="Ignore the map's scenario section (its pushes, noise and model error).",
)
@click.option(
    "--animate",
    is_flag=True,
    help="Also write run.gif (run.mp4 too when ffmpeg is on the PATH): the run from above.",
)
@click.option("--no-plots", is_flag=True, help="Skip the figures.")
@cache_options
@quiet_option
@click.pass_context
def simulate_command(
    ctx: click.Context,
    map_path: str | None,
    policies_path: str | None,
    output: Path,
    robot_path: str | None,
    start: tuple[float, ...] | None,
    goal: tuple[float, ...] | None,
    unknown: str | None,
    via: tuple[tuple[float, float, bool], ...],
    duration: float | None,
    csv_rate: float | str | None,
    every: int | None,
    seed: int,
    push_specs: tuple[Push, ...],
    random_pushes: int,
    push_force: tuple[float, float] | None,
    sensor_noise: SensorNoise | None,
    model_error: float,
    look_ahead: float | None,
    no_scenario: bool,
    animate: bool,
    no_plots: bool,
    cache_dir: Path | None,
    no_cache: bool,
    cache_limit: int,
    quiet: bool,
) -> None:
    """Plan the policy sequence and simulate the 3D ballbot executing it.

    With no MAP and POLICIES, runs the bundled paper scenario. The disturbances are the map's
    `scenario` section (unless --no-scenario), each entry replaced by its option when one is
    given. Writes DIR/trajectory.csv (50 rows a second, the final state last; --csv-rate full
    for every control step), DIR/summary.json and the figures paths.png,
    positions.png, body_angles.png and prepares.png (with --animate, run.gif too), all or
    none of them. A run whose recording would need more than 1 GiB is refused up front.
    Exit 0 when the goal is reached, 1 for any other outcome, 2 on bad input.

    Example (the moving-obstacle scenario, pushed at 20 s, animated):

    \b
        ballbotnav simulate maps/moving.yaml maps/moving-policies.yaml \\
            --push 20,20,0,0.5 --animate -o out
    """
    from ballbotnav.io.scenario import load_scenario

    if csv_rate is not None and every is not None:
        raise click.UsageError("--csv-rate and --every exclude each other")
    links = link_options(cache_dir, no_cache, cache_limit)
    map_path, policies_path = _scenario_paths(map_path, policies_path)
    scenario = load_scenario(
        map_path, policies_path, robot_path, start=start, goal=goal, unknown=unknown, via=via
    )
    # After the files: a bad one is reported without importing the compiled library.
    from ballbotnav.execution.executor import ExecutionOptions
    from ballbotnav.execution.modes import Outcome
    from ballbotnav.execution.simulation import (
        CSV_RATE,
        csv_every,
        navigation_options,
        simulate,
    )
    from ballbotnav.viz.run_outputs import write_run

    if every is None:
        rate = None if csv_rate == "full" else CSV_RATE if csv_rate is None else csv_rate
        every = csv_every(rate, scenario.robot.control_rate)
    if duration is not None:  # a given one is checked before any work
        _check_cost(duration, every, scenario.robot)
    scenario, plan = linked(scenario, links, quiet=quiet)
    if duration is None:  # as long as the route needs, within the memory budget
        from ballbotnav.execution.cost import RunCost

        longest = RunCost(1.0, scenario.robot.control_rate).longest_simulation(every)
        duration = min(navigation_options(plan).duration, longest)
    disturbances = _disturbances(ctx, scenario, no_scenario=no_scenario)
    if look_ahead is None:
        look_ahead = ExecutionOptions.look_ahead
    options = ExecutionOptions(duration=duration, look_ahead=look_ahead)
    with Progress(duration, "simulating", unit="s", hidden=quiet) as bar:
        sim = simulate(
            scenario,
            options,
            disturbances=disturbances,
            seed=seed,
            progress=lambda t, policy: bar.update_to(t, f"policy {policy}"),
            plan=plan,
        )
        bar.finish(sim.outcome.label)
    with writing_to(output):
        write_run(sim, output, every=every, plots=not no_plots, animate=animate)
    if not quiet:
        _report(sim, output)
    if not sim.plan.success:
        raise sim.plan.no_plan_error()
    if sim.outcome is not Outcome.REACHED:
        from ballbotnav.errors import BallbotnavError

        raise BallbotnavError(f"the robot did not reach the goal: {sim.outcome.label}")


def _scenario_paths(map_path: str | None, policies_path: str | None) -> tuple[str, str]:
    """MAP and POLICIES as given, or the bundled paper scenario's when neither is."""
    from ballbotnav.errors import InputError
    from ballbotnav.io.bundled import bundled_scenario

    if (map_path is None) != (policies_path is None):
        raise InputError.single(
            "simulate",
            "POLICIES",
            "give both MAP and POLICIES, or neither (a map without policies: 'ballbotnav place"
            " MAP' places them)",
        )
    if map_path is None or policies_path is None:
        return tuple(str(p) for p in bundled_scenario("paper").paths)
    return map_path, policies_path


def _check_cost(duration: float, every: int, robot: RobotParams) -> None:
    """Refuse, before any work, a run whose recording and trajectory file would not fit in
    the memory budget (:class:`~ballbotnav.execution.cost.RunCost`), saying what it would
    cost and how to shorten it."""
    from ballbotnav.execution.cost import MEMORY_BUDGET, RunCost

    cost = RunCost(duration, robot.control_rate)
    need = cost.simulation_memory(every)
    if need <= MEMORY_BUDGET:
        return
    raise click.BadParameter(
        f"{cost}, about {need / 2**30:.3g} GiB of recording (at most "
        f"{MEMORY_BUDGET / 2**30:g} GiB): give a --duration of at most "
        f"{cost.longest_simulation(every):.4g} s"
        + ("" if every > 1 else " (a little more with a lower --csv-rate)"),
        param_hint="'--duration'",
    )


def _disturbances(ctx: click.Context, scenario: Scenario, *, no_scenario: bool) -> Disturbances:
    """The map's scenario section (unless ``no_scenario``), each entry replaced by its
    option when one was given."""
    from ballbotnav.execution.disturbances import MAX_RANDOM_PUSHES, Disturbances

    params = ctx.params
    if params["random_pushes"] > MAX_RANDOM_PUSHES:
        raise click.BadParameter(
            f"{params['random_pushes']} is more than {MAX_RANDOM_PUSHES}",
            param_hint="'--random-pushes'",
        )
    given = Disturbances() if no_scenario else scenario.disturbances
    pushes = params["push_specs"]
    return Disturbances(
        pushes=pushes if pushes else given.pushes,
        **{
            name: params[name] if _given(ctx, name) else getattr(given, name)
            for name in ("random_pushes", "push_force", "sensor_noise", "model_error")
        },
    )


def _report(sim: Simulation, output: Path) -> None:
    click.echo(f"outcome: {sim.outcome.label}")
    if sim.plan.success:
        click.echo(f"planned: {' -> '.join(sim.plan.path)}")
    ex = sim.execution
    executed = [] if ex is None else ex.executed[0]
    if executed != list(sim.plan.path):
        replans = int(ex.replans[0]) if ex is not None else 0
        click.echo(f"ran:     {' -> '.join(executed)} ({replans} replan{'s' * (replans != 1)})")
    max_lean = 0.0 if ex is None else math.degrees(float(ex.max_lean[0]))
    duration = 0.0 if ex is None else float(ex.end_time[0])
    click.echo(
        f"goal error {sim.goal_error:.3f} m, max lean {max_lean:.1f} deg, "
        f"simulated {duration:.1f} s in {sim.wall_time:.1f} s"
    )
    click.echo(f"wrote {output}/")
