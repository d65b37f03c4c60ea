"""``ballbotnav place MAP``: place verified control policies on a map, write the policy file
and a drawing of the placement."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from ballbotnav.cli.options import (
    FiniteRange,
    path_argument,
    query_options,
    quiet_option,
    robot_option,
    seed_option,
    write_outputs,
)

if TYPE_CHECKING:
    from ballbotnav.placement.placer import Placement

__all__ = ["describe_placement", "place_command"]


def describe_placement(placement: Placement) -> list[str]:
    """Lines summarizing a placement for the terminal."""
    r = placement.report
    lines = [
        f"placed {r.count} policies ({r.flows} flow, {r.stops} stop) along {r.route_length:.2f}"
        f" m; narrowest passage {r.narrowest_width:.2f} m at "
        f"({r.narrowest_at[0]:.2f}, {r.narrowest_at[1]:.2f})"
    ]
    if r.worst is not None:
        w = r.worst
        verified = sum(v.status == "verified" for v in r.verdicts)
        rest = (
            ""
            if verified == len(r.verdicts)
            else " (the rest undecided: check-domains --samples auto decides them)"
        )
        lines.append(
            f"checked with {r.samples} samples each in {r.rounds} round(s): worst "
            f"{w.id} {w.converged}/{w.samples}; {verified} of {len(r.verdicts)} verified at "
            f"95 %{rest}"
        )
    return lines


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
@click.option(
    "--verify",
    type=click.IntRange(min=0, max=100_000),
    default=100,
    show_default=True,
    help="Monte Carlo samples per placed policy (0: no verification).",
)
@seed_option("Seed of the verification samples.")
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
    verify: int,
    seed: int,
    no_plots: bool,
    force: bool,
    quiet: bool,
) -> None:
    """Place control policies from the map's start to its goal and write the policy file.

    Exit 0 when the placement links the start to the goal, 1 when none can (no file is
    written; the reason and where are said on stderr), 2 on bad input. The policy file and
    its drawing are written together or not at all; an existing policy file or drawing (a
    hand-made one, say) is replaced only with --force.

    Example (then plan, simulate or check the placed file):

    \b
        ballbotnav place maps/doorway.yaml -o doorway-policies.yaml
        ballbotnav simulate maps/doorway.yaml doorway-policies.yaml
    """
    from ballbotnav.io.scenario import load_world

    world, _, robot = load_world(map_path, robot_path, start=start, goal=goal, unknown=unknown)
    output = output or Path(f"{world.name}-policies.yaml")
    drawing = output.with_suffix(".png")
    existing = [str(path) for path in (output, drawing) if path.exists() or path.is_symlink()]
    if existing and not force:
        raise click.UsageError(
            f"{' and '.join(existing)} exist{'s' * (len(existing) == 1)}: give --force to "
            "replace the policy file and its drawing, or -o another file"
        )
    from ballbotnav.placement.placer import place  # after the files: errors stay fast

    placement = place(world, robot, speed=speed, verify=verify, seed=seed)
    with write_outputs(output.parent, (output.name, drawing.name)) as out:
        out.write(output.name, placement.to_yaml())
        if not no_plots:
            from ballbotnav.viz.canvas import png_bytes
            from ballbotnav.viz.placement import plot_placement

            out.write(drawing.name, png_bytes(plot_placement(placement)))
    if not quiet:
        for line in describe_placement(placement):
            click.echo(line)
        click.echo(f"wrote {output}" + ("" if no_plots else f", {drawing}"))
