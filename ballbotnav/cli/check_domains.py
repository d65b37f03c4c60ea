"""``ballbotnav check-domains MAP POLICIES``: per-policy diagnosis of a placement: static (links,
collisions, coverage, why a link is missing) and, with ``--samples``, verified by Monte Carlo
simulation of each kept policy with confidence bounds. The report itself is
:mod:`ballbotnav.io.check_report`; the library is imported when the command runs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from ballbotnav.cli.library import linked
from ballbotnav.cli.options import (
    DEFAULT_OUTPUT,
    check_settings,
    pop_verification,
    query_options,
    quiet_option,
    robot_option,
    scenario_arguments,
    verification_engine,
    verification_options,
    via_option,
    write_outputs,
)

if TYPE_CHECKING:
    from ballbotnav.execution.convergence import CheckSettings
    from ballbotnav.execution.scenario import Scenario
    from ballbotnav.execution.verification import Verification
    from ballbotnav.geometry.domains import Domain
    from ballbotnav.planning.coverage import Coverage
    from ballbotnav.planning.plan import Plan

__all__ = ["check_domains_command"]

_HELP = """Check a policy placement: collisions, prepares links, coverage of start and goal,
why links are missing, and (with --samples) whether each kept policy converges.

\b
The table has one row per policy:
  id, type       the policy and whether it stops (stop) or flows through (flow)
  removed, by    removed by collision filtering, and by which obstacles or the bounds
  clearance      gap [m] from its outer footprint (D', grown by the robot radius) to the
                 nearest static obstacle; negative when it collides or leaves the bounds
                 (then by how much it overshoots them)
  prepares       how many kept domains its goal set G lies in (its possible successors)
  prepared_by    how many kept domains have their goal set in its inner domain D
  reachable      some start domain leads to it
  reaches_goal   it leads to a goal domain
\b
With --samples, each kept policy runs alone from states drawn uniformly in D (the body's
lean and lean rate drawn too, see --lean):
  samples        runs drawn (with auto: until decided, at most --max-samples)
  converged      runs that reached G without leaving D'
  left_outer     runs that left D' first
  fell           runs that fell
  rate           converged / samples
  lower, upper   exact (Clopper-Pearson) one-sided bounds on the convergence probability
  verdict        verified (lower >= --min-rate), refuted (upper < it) or undecided
  worst_time     longest time to reach G [s]
\b
Below the table: the start and goal coverage, the sequence and, after a Monte Carlo check,
the end-to-end check (whole navigations from the start, leaning within the same box, with
the map's disturbances, until the probability of reaching the goal is verified to be at
least --sequence-target or refuted) and, as a secondary figure, the union bound over the
sequence's policies; then, for each kept policy with no successor (with --links: every
pair of policies whose goals lie within reach that does not link), the nearest candidate
next domains, the worst corner of the goal set, the term it breaks and the change that
would make the link.

\b
With --coverage, the share of the free space (the disc centres that keep the robot's disc
clear of every obstacle and inside the bounds, on a lattice of --spacing) whose at-rest
state (x, y, 0, 0) lies in some kept policy's inner domain D, and DIR/coverage.png (unless
--no-plots): the free space covered and left uncovered. It runs no simulation (--samples
adds the Monte Carlo check as without it). Coverage is a report, not a verdict: it never
changes the exit status.

Exit 0 when a sequence exists (with --strict: and no domain is removed or useless) and,
with --samples, every sampled policy and the whole navigation are verified; 1 otherwise,
2 on bad input.

Example (verify every kept policy, sampling until each is decided, on 2 local workers):

\b
    ballbotnav check-domains maps/paper.yaml maps/paper-policies.yaml --samples auto --workers 2
"""


@click.command("check-domains", help=_HELP)
@scenario_arguments
@robot_option
@query_options
@via_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead.")
@click.option(
    "--strict",
    is_flag=True,
    help="Also fail when a domain is removed or lies on no start-to-goal chain.",
)
@click.option(
    "--links",
    is_flag=True,
    help="Explain every missing link between policies whose goals lie within reach.",
)
@click.option(
    "--coverage",
    "with_coverage",
    is_flag=True,
    help="Report the share of the free space that some kept D holds at rest, and write "
    "DIR/coverage.png (a report: the exit status stays the check's).",
)
@click.option(
    "--spacing",
    type=click.FloatRange(0.001, 10.0),
    default=None,
    help="With --coverage: the lattice spacing [m] [default: 0.05, wider on maps beyond "
    "2500 m² to keep at most 10^6 points].",
)
@click.option(
    "-o",
    "--output",
    "output",
    metavar="DIR",
    default=None,
    help=f"With --coverage: where coverage.png goes (created if needed) [default: "
    f"{DEFAULT_OUTPUT}].",
)
@click.option("--no-plots", is_flag=True, help="With --coverage: skip coverage.png.")
@verification_options(
    samples_default=0,
    samples_help="Monte Carlo samples per kept policy, or 'auto' (sequential, until each "
    "policy is verified or refuted); 0: static check only.",
)
@quiet_option
def check_domains_command(
    map_path: str,
    policies_path: str,
    robot_path: str | None,
    start: tuple[float, ...] | None,
    goal: tuple[float, ...] | None,
    unknown: str | None,
    via: tuple[tuple[float, float, bool], ...],
    as_json: bool,
    strict: bool,
    links: bool,
    with_coverage: bool,
    spacing: float | None,
    output: str | None,
    no_plots: bool,
    quiet: bool,
    **verification: Any,
) -> None:
    from ballbotnav.io.scenario import load_scenario

    options = pop_verification(verification)
    figure_dir = _figure_dir(output, spacing, with_coverage=with_coverage, no_plots=no_plots)
    scenario = load_scenario(
        map_path, policies_path, robot_path, start=start, goal=goal, unknown=unknown, via=via
    )
    scenario, plan = linked(scenario, options, quiet=quiet or as_json)
    # After the files: a bad one is reported without importing the compiled library.
    from ballbotnav.errors import BallbotnavError
    from ballbotnav.io.check_report import check_document, check_failures, check_table
    from ballbotnav.planning.diagnosis import why_not
    from ballbotnav.planning.plan import check_plan

    rows = check_plan(plan)
    kept = [d for d in plan.domains if d.id in plan.graph]
    successors = {
        d.id: (1 if d.id in plan.goal_domains else plan.graph.out_degree(d.id)) for d in kept
    }
    diagnoses = why_not(kept, successors, links=links)
    # Before the Monte Carlo check: a lattice too fine for the map is said at once.
    coverage = _coverage(plan, spacing) if with_coverage else None
    settings = check_settings(options)
    verification = None
    if settings is not None:
        verification = _verify(scenario, plan, settings, options, quiet=quiet)
    if as_json:
        document = check_document(
            plan,
            rows,
            map_path,
            policies_path,
            strict=strict,
            verification=verification,
            diagnoses=diagnoses,
            coverage=coverage,
        )
        lines = [json.dumps(document, indent=2, allow_nan=False)]
    else:
        lines = check_table(plan, rows, verification, diagnoses, coverage)
    if coverage is not None and figure_dir is not None:
        written = _write_coverage_figure(coverage, plan, kept, figure_dir)
        if not as_json:
            lines.append(f"wrote {written}")
    if not quiet:
        click.echo("\n".join(lines))
    failures = check_failures(plan, rows, strict=strict, verification=verification)
    if failures:
        raise BallbotnavError("; ".join(failures))


def _verify(
    scenario: Scenario, plan: Plan, settings: CheckSettings, options: dict[str, Any], *, quiet: bool
) -> Verification:
    """The Monte Carlo check of every kept policy and of the whole navigation, with a
    progress bar."""
    from ballbotnav.cli.progress import Progress
    from ballbotnav.execution.verification import verify_plan

    with (
        Progress(1.0, "verifying", hidden=quiet) as bar,
        verification_engine(options) as (
            engine,
            cache,
        ),
    ):
        return verify_plan(
            scenario,
            plan,
            settings,
            target=options["sequence_target"],
            engine=engine,
            cache=cache,
            progress=bar.update_to,
        )


def _figure_dir(
    output: str | None, spacing: float | None, *, with_coverage: bool, no_plots: bool
) -> Path | None:
    """Where coverage.png goes (checked before any work), None when no figure is asked for;
    the options of --coverage without it are a usage error."""
    from ballbotnav.errors import InputError
    from ballbotnav.io.outputs import check_output_dir

    if not with_coverage:
        given = [
            name
            for name, value in (("-o/--output", output), ("--spacing", spacing))
            if value is not None
        ] + (["--no-plots"] if no_plots else [])
        if given:
            raise click.UsageError(f"{', '.join(given)} go with --coverage")
        return None
    if no_plots:
        return None
    try:
        return check_output_dir(DEFAULT_OUTPUT if output is None else output)
    except InputError as exc:
        raise click.BadParameter(str(exc.problems[0]), param_hint="'-o' / '--output'") from None


def _coverage(plan: Plan, spacing: float | None) -> Coverage:
    """The coverage of the free space by the kept domains' D at rest (a lattice too fine for
    the map is a bad --spacing)."""
    from ballbotnav.errors import PlanningError
    from ballbotnav.planning.coverage import free_space_coverage

    try:
        return free_space_coverage(
            plan.map.field, plan.kept_arrays, plan.robot_radius, spacing=spacing
        )
    except PlanningError as exc:
        raise click.BadParameter(str(exc), param_hint="'--spacing'") from None


def _write_coverage_figure(
    coverage: Coverage, plan: Plan, kept: list[Domain], directory: Path
) -> Path:
    """DIR/coverage.png; returns its path."""
    from ballbotnav.viz.canvas import png_bytes
    from ballbotnav.viz.coverage_figure import plot_coverage

    with write_outputs(directory, ("coverage.png",)) as out:
        out.write("coverage.png", png_bytes(plot_coverage(coverage, plan.map, kept)))
    return out.directory / "coverage.png"
