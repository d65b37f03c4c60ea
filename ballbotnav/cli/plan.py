"""``ballbotnav plan MAP POLICIES``: the policy sequence, ``plan.json`` and two figures."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from ballbotnav.cli.options import (
    output_option,
    query_options,
    quiet_option,
    robot_option,
    scenario_arguments,
    write_outputs,
)

if TYPE_CHECKING:
    from ballbotnav.planning.plan import Plan

__all__ = ["describe_plan", "plan_command"]


def describe_plan(plan: Plan) -> list[str]:
    """Lines summarizing a plan for the terminal: the sequence and the removed domains."""
    lines = []
    if plan.success:
        lines.append(
            f"plan: {' -> '.join(plan.path)} ({len(plan.path)} policies, cost {plan.cost:.2f} m)"
        )
    screening = {s.id: s for s in plan.screening}
    if plan.removed:
        causes = []
        for pid in plan.removed:
            s = screening[pid]
            why = [*s.collides, *([] if s.in_bounds else ["bounds"])]
            causes.append(f"{pid} ({', '.join(why)})")
        lines.append(f"removed {len(plan.removed)} of {len(plan.domains)}: {', '.join(causes)}")
    return lines


@click.command("plan")
@scenario_arguments
@output_option
@robot_option
@query_options
@click.option("--no-plots", is_flag=True, help="Skip plan.png and prepares.png.")
@quiet_option
def plan_command(
    map_path: str,
    policies_path: str,
    output: Path,
    robot_path: str | None,
    start: tuple[float, ...] | None,
    goal: tuple[float, ...] | None,
    unknown: str | None,
    no_plots: bool,
    quiet: bool,
) -> None:
    """Plan the sequence of control policies from the map's start to its goal.

    Writes DIR/plan.json, DIR/plan.png (workspace, domains, sequence) and DIR/prepares.png
    (the prepares graph), all or none of them. Exit 0 with a plan, 1 without, 2 on bad
    input.

    Example (the bundled maps: see 'ballbotnav maps'):

    \b
        ballbotnav plan maps/paper.yaml maps/paper-policies.yaml -o out
    """
    from ballbotnav.io.files import json_text
    from ballbotnav.io.scenario import load_scenario

    scenario = load_scenario(
        map_path, policies_path, robot_path, start=start, goal=goal, unknown=unknown
    )
    from ballbotnav.planning.plan import plan_navigation  # after the files: errors stay fast

    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    with write_outputs(output, ("plan.json", "plan.png", "prepares.png")) as out:
        out.write("plan.json", json_text(plan.to_document(map_path, policies_path)))
        if not no_plots:
            from ballbotnav.viz.canvas import png_bytes
            from ballbotnav.viz.plan_figure import plot_plan
            from ballbotnav.viz.prepares_figure import plot_prepares

            out.write("plan.png", png_bytes(plot_plan(plan)))
            out.write("prepares.png", png_bytes(plot_prepares(plan)))
    if not quiet:
        for line in describe_plan(plan):
            click.echo(line)
        click.echo(f"wrote {', '.join(str(p) for p in out.paths)}")
    if not plan.success:
        raise plan.no_plan_error()
