"""``ballbotnav place MAP``: place verified control policies on a map, write the policy file
and a drawing of the placement."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from ballbotnav.cli.options import (
    FiniteRange,
    check_settings,
    path_argument,
    pop_verification,
    query_options,
    quiet_option,
    robot_option,
    verification_engine,
    verification_options,
    write_outputs,
)

if TYPE_CHECKING:
    from ballbotnav.execution.verification import Verification
    from ballbotnav.placement.library import Library
    from ballbotnav.placement.placer import Placement, PlacementError

__all__ = ["describe_library", "describe_placement", "place_command"]


def describe_placement(placement: Placement) -> list[str]:
    """Lines summarizing a placement for the terminal."""
    r = placement.report
    lines = [
        f"placed {r.count} policies ({r.flows} flow, {r.stops} stop) along {r.route_length:.2f}"
        f" m; narrowest passage {r.narrowest.text()}"
    ]
    for number, attempt in enumerate(placement.attempts[:-1], start=1):
        lines.append(f"  {attempt.text(number)}")
    v = r.verification
    if v is not None:
        lines.append(_checked(v, r.rounds))
        if v.sequence is not None:
            lines.append(v.sequence.text())
    return lines


def _checked(v: Verification, rounds: int) -> str:
    """The verification of a placement in a line: the policies verified and the worst."""
    w = v.worst
    verified = sum(c.verdict == "verified" for c in v.mc.values())
    return (
        f"checked as check-domains --samples auto checks, in {rounds} round(s): "
        f"{verified} of {len(v.mc)} verified (worst {w.id} {w.converged}/{w.samples}, "
        f"lower bound {w.lower:.3f})"
    )


def _policy_file(ctx: click.Context, param: click.Parameter, value: str | None) -> Path | None:
    """``-o FILE`` checked before any work: not empty, and its directory writable."""
    from ballbotnav.errors import InputError
    from ballbotnav.io.outputs import check_output_dir

    if value is None:
        return None
    if not value.strip():
        raise click.BadParameter("empty path", ctx=ctx, param=param)
    path = Path(value)
    if path.is_dir():
        raise click.BadParameter(f"{value} is a directory: give a file name", ctx=ctx, param=param)
    try:
        check_output_dir(path.parent)
    except InputError as exc:
        raise click.BadParameter(str(exc.problems[0]), ctx=ctx, param=param) from None
    return path


@click.command("place")
@path_argument("map_path", "MAP")
@click.option(
    "-o",
    "--output",
    metavar="FILE",
    default=None,
    callback=_policy_file,
    help="Policy file to write [default: ./<map name>-policies.yaml].",
)
@robot_option
@query_options
@click.option(
    "--speed",
    type=FiniteRange(min=0.05, max=1.0),
    default=None,
    help="Exit speed of the full-size flow policies, m/s [default: 0.35].",
)
@verification_options(
    samples_default="auto",
    samples_help="Monte Carlo samples per placed policy, or 'auto' (as check-domains --samples "
    "auto: until each is verified or refuted); 0: no verification.",
)
@click.option(
    "--cover",
    is_flag=True,
    help="Place a policy library over the whole map instead (flows both ways along every "
    "corridor between its junctions and dead ends; no start or goal): plan, simulate and "
    "check-domains link any --start and --goal to it.",
)
@click.option("--no-plots", is_flag=True, help="Skip the drawing <FILE stem>.png.")
@click.option("--force", is_flag=True, help="Replace the policy file and drawing if they exist.")
@quiet_option
def place_command(
    map_path: str,
    output: Path | None,
    robot_path: str | None,
    start: tuple[float, ...] | None,
    goal: tuple[float, ...] | None,
    unknown: str | None,
    speed: float | None,
    cover: bool,
    no_plots: bool,
    force: bool,
    quiet: bool,
    **verification: Any,
) -> None:
    """Place control policies from the map's start to its goal and write the policy file.

    Up to four routes are tried, soonest first, each only through passages the narrowest
    domain fits. Every placed policy is checked as check-domains --samples auto checks it
    (leaning entries, the same engines and cache), and then whole navigations from the start
    (end to end: the probability of reaching the goal verified against --sequence-target);
    failed policies are replaced by smaller ones, or the next route is tried.

    Exit 0 when a placement links the start to the goal and is verified, 1 when none can:
    no policy file is written, the drawing shows the routes tried and their binding
    passages, and stderr says what stopped each; 2 on bad input. The policy file and its
    drawing are written together or not at all; an existing policy file or drawing (a
    hand-made one, say) is replaced only with --force.

    Example (then plan, simulate or check the placed file):

    \b
        ballbotnav place maps/doorway.yaml -o doorway-policies.yaml
        ballbotnav simulate maps/doorway.yaml doorway-policies.yaml
    """
    from ballbotnav.io.scenario import load_world

    options = pop_verification(verification)
    if cover and (start is not None or goal is not None):
        raise click.UsageError(
            "--cover places a library over the whole map, for any start and goal: give "
            "--start and --goal to plan, simulate or check-domains with the library instead"
        )
    world, _, robot = load_world(
        map_path, robot_path, start=start, goal=goal, unknown=unknown, required=not cover
    )
    output = output or Path(f"{world.name}-{'library' if cover else 'policies'}.yaml")
    drawing = output.with_suffix(".png")
    existing = [str(path) for path in (output, drawing) if path.exists() or path.is_symlink()]
    if existing and not force:
        raise click.UsageError(
            f"{' and '.join(existing)} exist{'s' * (len(existing) == 1)}: give --force to "
            "replace the policy file and its drawing, or -o another file"
        )
    # After the files: errors stay fast.
    if cover:
        from ballbotnav.placement.library import place_library
        from ballbotnav.viz.placement import plot_library

        library = _placed(place_library, world, robot, speed, options, output, drawing, no_plots)
        _write(library, plot_library, describe_library, output, drawing, no_plots, quiet)
        return
    from ballbotnav.placement.placer import place
    from ballbotnav.viz.placement import plot_placement

    placement = _placed(
        place, world, robot, speed, options, output, drawing, no_plots,
        target=options["sequence_target"],
    )  # fmt: skip
    _write(placement, plot_placement, describe_placement, output, drawing, no_plots, quiet)


def _placed(
    placer: Any,
    world: Any,
    robot: Any,
    speed: float | None,
    options: dict[str, Any],
    output: Path,
    drawing: Path,
    no_plots: bool,
    **extra: Any,
) -> Any:
    """``placer(world, robot, ...)`` (``place`` or ``place_library``), verified with the
    options' settings, engine and cache. When nothing can be placed, the drawing of what it
    looked on is written (unless ``no_plots``) before the error goes on."""
    from ballbotnav.placement.placer import PlacementError

    with verification_engine(options) as (engine, cache):
        try:
            return placer(
                world,
                robot,
                speed=speed,
                verify=check_settings(options),
                engine=engine,
                cache=cache,
                **extra,
            )
        except PlacementError as exc:
            if not no_plots and exc.space is not None:
                _write_failure(exc, output, drawing)
            raise


def _write(
    placed: Any,
    plot: Any,
    describe: Any,
    output: Path,
    drawing: Path,
    no_plots: bool,
    quiet: bool,
) -> None:
    """Write the policy file of ``placed`` (a placement or a library) and its drawing
    (``plot(placed)``) together, then say what was placed (``describe(placed)``)."""
    with write_outputs(output.parent, (output.name, drawing.name)) as out:
        out.write(output.name, placed.to_yaml())
        if not no_plots:
            from ballbotnav.viz.canvas import png_bytes

            out.write(drawing.name, png_bytes(plot(placed)))
    if not quiet:
        for line in describe(placed):
            click.echo(line)
        click.echo(f"wrote {output}" + ("" if no_plots else f", {drawing}"))


def describe_library(library: Library) -> list[str]:
    """Lines summarizing a library placement for the terminal."""
    r = library.report
    lines = [
        f"placed a library of {r.count} policies ({r.flows} flow, {r.stops} stop) on {r.placed} "
        f"of {r.ways} ways ({r.length:.1f} m) between {r.stations} stations; {r.connected} "
        "stations reach each other",
        *(f"  left out {why}" for why in r.left_out),
    ]
    if r.verification is not None:
        lines.append(_checked(r.verification, r.rounds))
    return lines


def _write_failure(error: PlacementError, output: Path, drawing: Path) -> None:
    """Write the drawing of a failed placement (what it tried); the policy file of an
    earlier run goes with it, so that the two never disagree."""
    from ballbotnav.viz.canvas import png_bytes
    from ballbotnav.viz.placement import plot_failure

    with write_outputs(output.parent, (output.name, drawing.name)) as out:
        out.write(drawing.name, png_bytes(plot_failure(error)))
    click.echo(f"wrote {drawing} (what was tried and why not)", err=True)
