"""``ballbotnav place MAP``: place verified control policies on a map, write the policy file
and a drawing of the placement."""

from __future__ import annotations

from pathlib import Path

import click

from ballbotnav.cli.options import FiniteRange, robot_option, seed_option
from ballbotnav.errors import BallbotnavError, InputError
from ballbotnav.io.files import atomic_write
from ballbotnav.io.maps import load_map
from ballbotnav.io.robot import load_robot
from ballbotnav.planning.placement import Placement, place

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
        lines.append(
            f"verified with {r.samples} samples each in {r.rounds} round(s): worst "
            f"{w.id} {w.converged}/{w.samples}"
        )
    return lines


def _load(map_path: str, robot_path: str | None):
    """The map and robot, every problem in both reported at once."""
    problems = []
    world = robot = None
    try:
        world = load_map(map_path)
    except InputError as exc:
        problems.extend(exc.problems)
    try:
        robot = load_robot(robot_path)
    except InputError as exc:
        problems.extend(exc.problems)
    if problems:
        raise InputError(problems)
    return world, robot


@click.command("place")
@click.argument("map_path", metavar="MAP")
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Policy file to write [default: ./<map name>-policies.yaml].",
)
@robot_option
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
def place_command(
    map_path: str,
    output: Path | None,
    robot_path: str | None,
    speed: float | None,
    verify: int,
    seed: int,
    no_plots: bool,
) -> None:
    """Place control policies from the map's start to its goal and write the policy file.

    Exit 0 when the placement links the start to the goal, 1 when none can (no file is
    written; the reason and where are said on stderr), 2 on bad input.
    """
    world, robot = _load(map_path, robot_path)
    placement = place(world, robot, speed=speed, verify=verify, seed=seed)
    output = output or Path(f"{world.name}-policies.yaml")
    text = placement.to_yaml()
    figure = None
    if not no_plots:
        from ballbotnav.viz.placement import plot_placement

        figure = plot_placement(placement)
    drawing = output.with_suffix(".png")
    try:
        atomic_write(output, text)
        if figure is not None:
            from ballbotnav.viz.figures import save_figure

            save_figure(figure, drawing)
    except OSError as exc:
        raise BallbotnavError(f"cannot write {output}: {exc.strerror or exc}") from None
    for line in describe_placement(placement):
        click.echo(line)
    click.echo(f"wrote {output}" + ("" if figure is None else f", {drawing}"))
