"""``ballbotnav plan MAP POLICIES``: the policy sequence, ``plan.json`` and two figures."""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from ballbotnav.cli.library import link_options, linked
from ballbotnav.cli.options import (
    cache_options,
    output_option,
    query_options,
    quiet_option,
    robot_option,
    scenario_arguments,
    via_option,
    write_outputs,
)

if TYPE_CHECKING:
    from ballbotnav.planning.plan import Plan

__all__ = ["describe_plan", "plan_command", "plan_json"]


logger = logging.getLogger(__name__)

SHOWN = 10
"""Removed domains (and path steps at each end) named on the terminal; the rest are counted."""


def describe_plan(plan: Plan, document: str = "plan.json") -> list[str]:
    """Lines summarizing a plan for the terminal: the sequence and the removed domains, each
    capped at a few names and counted beyond (``document`` holds them all)."""
    lines = []
    if plan.success:
        path = list(plan.path)
        if len(path) > 2 * SHOWN:
            hidden = len(path) - SHOWN - SHOWN // 2
            path = [*path[:SHOWN], f"({hidden} more)", *path[-(SHOWN // 2) :]]
        lines.append(
            f"plan: {' -> '.join(path)} ({len(plan.path)} policies, cost {plan.cost:.2f} m)"
        )
    removed = plan.removed
    if removed:
        causes = []
        for pid in removed[:SHOWN]:
            s = plan.screening_of(pid)
            why = [*s.collides, *([] if s.in_bounds else ["bounds"])]
            causes.append(f"{pid} ({', '.join(why)})")
        more = len(removed) - SHOWN
        tail = f", ... and {more} more; see {document}" if more > 0 else ""
        lines.append(f"removed {len(removed)} of {len(plan.ids)}: {', '.join(causes)}{tail}")
    return lines


@contextmanager
def _timed(phase: str) -> Iterator[None]:
    """Log how long the block took (``time: PHASE S s``, at debug level: ``-vv``)."""
    start = time.perf_counter()
    yield
    logger.debug("time: %s %.3f s", phase, time.perf_counter() - start)


def plan_json(document: dict[str, Any]) -> str:
    """``plan.json``'s text: a field a line, each value on its line without indentation
    inside (a list of 10^4 removed ids stays one line), and the graph's nodes and edges a
    row a line. Raises ValueError for a NaN or an infinity (JSON has none)."""

    def dump(value: Any) -> str:
        return json.dumps(value, allow_nan=False)

    fields = []
    for key, value in document.items():
        if key == "graph":
            parts = []
            for name, rows in value.items():
                body = ",".join(f"\n      {dump(row)}" for row in rows)
                end = "\n    ]" if rows else "]"
                parts.append(f"    {dump(name)}: [{body}{end}")
            fields.append(f"  {dump(key)}: {{\n" + ",\n".join(parts) + "\n  }")
        else:
            fields.append(f"  {dump(key)}: {dump(value)}")
    return "{\n" + ",\n".join(fields) + "\n}\n"


@click.command("plan")
@scenario_arguments
@output_option
@robot_option
@query_options
@via_option
@click.option("--no-plots", is_flag=True, help="Skip plan.png and prepares.png.")
@click.option(
    "--graph",
    "with_graph",
    is_flag=True,
    help="Write the prepares graph (its nodes and edges) into plan.json too.",
)
@cache_options
@quiet_option
def plan_command(
    map_path: str,
    policies_path: str,
    output: Path,
    robot_path: str | None,
    start: tuple[float, ...] | None,
    goal: tuple[float, ...] | None,
    unknown: str | None,
    via: tuple[tuple[float, float, bool], ...],
    no_plots: bool,
    with_graph: bool,
    cache_dir: Path | None,
    no_cache: bool,
    cache_limit: int,
    quiet: bool,
) -> None:
    """Plan the sequence of control policies from the map's start to its goal.

    Writes DIR/plan.json (the sequence, its costs, the domains removed and what removed
    them; with --graph the prepares graph too), DIR/plan.png (workspace, domains, sequence)
    and DIR/prepares.png (the prepares graph), all or none of them. The screening and the
    prepares links are kept in the cache (--cache, --no-cache): a later plan on the same
    policies and map reads them. Exit 0 with a plan, 1 without, 2 on bad input.

    Example (the bundled maps: see 'ballbotnav maps'):

    \b
        ballbotnav plan maps/paper.yaml maps/paper-policies.yaml -o out
    """
    from ballbotnav.io.scenario import load_scenario

    options = link_options(cache_dir, no_cache, cache_limit)
    with _timed("load"):
        scenario = load_scenario(
            map_path, policies_path, robot_path, start=start, goal=goal, unknown=unknown, via=via
        )
    _, plan = linked(scenario, options, quiet=quiet)
    with write_outputs(output, ("plan.json", "plan.png", "prepares.png")) as out:
        with _timed("write"):
            document = plan.to_document(map_path, policies_path, graph=with_graph)
            out.write("plan.json", plan_json(document))
        if not no_plots:
            from ballbotnav.viz.canvas import png_bytes
            from ballbotnav.viz.plan_figure import plot_plan
            from ballbotnav.viz.prepares_figure import plot_prepares

            with _timed("plan.png"):
                out.write("plan.png", png_bytes(plot_plan(plan)))
            with _timed("prepares.png"):
                out.write("prepares.png", png_bytes(plot_prepares(plan)))
    if not quiet:
        for line in describe_plan(plan, str(out.directory / "plan.json")):
            click.echo(line)
        click.echo(f"wrote {', '.join(str(p) for p in out.paths)}")
    if not plan.success:
        raise plan.no_plan_error()
