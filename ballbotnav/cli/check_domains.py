"""``ballbotnav check-domains MAP POLICIES``: per-policy diagnosis of a placement, static and,
with ``--samples``, by Monte Carlo simulation of each kept policy."""

from __future__ import annotations

import json
import sys

import click
import numpy as np

from ballbotnav.cli.options import (
    FiniteRange,
    ProgressLine,
    robot_option,
    scenario_arguments,
    seed_option,
)
from ballbotnav.control.policy import PolicyPlanner
from ballbotnav.dynamics.model import Ballbot
from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import BallbotnavError
from ballbotnav.execution.convergence import ConvergenceCheck, check_convergence
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.plan import DomainCheck, Plan, check_plan, plan_navigation

__all__ = ["check_document", "check_domains_command", "check_table"]

_COLUMNS = (
    "id",
    "type",
    "removed",
    "by",
    "clearance",
    "prepares",
    "prepared_by",
    "reachable",
    "reaches_goal",
)
_MC_COLUMNS = ("mc_rate", "converged", "left_outer", "fell", "worst_time")


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _mc_cells(mc: ConvergenceCheck | None) -> tuple[str, ...]:
    if mc is None:
        return ("-",) * len(_MC_COLUMNS)
    worst = "-" if mc.worst_time is None else f"{mc.worst_time:.1f}"
    return (f"{mc.rate:.3f}", str(mc.converged), str(mc.left_outer), str(mc.fell), worst)


def check_table(
    plan: Plan, rows: list[DomainCheck], mc: dict[str, ConvergenceCheck] | None = None
) -> list[str]:
    """The readable report: one table row per policy (with the Monte Carlo columns when
    ``mc`` is given), then the start, goal and sequence."""
    cells = [
        (
            r.id,
            r.kind,
            _yes(r.removed),
            ", ".join([*r.collides, *([] if r.in_bounds else ["bounds"])]) or "-",
            "-" if r.clearance is None else f"{r.clearance:.3f}",
            str(r.prepares),
            str(r.prepared_by),
            _yes(r.reachable),
            _yes(r.reaches_goal),
            *(_mc_cells(mc.get(r.id)) if mc is not None else ()),
        )
        for r in rows
    ]
    header = (*_COLUMNS, *(_MC_COLUMNS if mc is not None else ()))
    widths = [max(len(c) for c in column) for column in zip(header, *cells, strict=False)]
    lines = [
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
        for row in [header, *cells]
    ]
    start = ", ".join(plan.start_domains) or "NOT COVERED"
    goal = ", ".join(plan.goal_domains) or "NOT COVERED"
    lines.append("")
    lines.append(f"start covered by: {start}")
    lines.append(f"goal covered by:  {goal}")
    if plan.success:
        lines.append(f"sequence: {' -> '.join(plan.path)} (cost {plan.cost:.2f} m)")
    else:
        lines.append(f"sequence: none ({plan.message})")
    return lines


def check_document(
    plan: Plan,
    rows: list[DomainCheck],
    map_path: str,
    policies_path: str,
    *,
    strict: bool,
    mc: dict[str, ConvergenceCheck] | None = None,
    min_rate: float = 0.95,
) -> dict:
    """The ``--json`` document (``schemas/check.schema.json``)."""
    domains = [r.to_document() for r in rows]
    if mc is not None:
        for entry in domains:
            result = mc.get(entry["id"])
            entry["mc"] = None if result is None else result.to_document()
    return {
        "map": map_path,
        "policies": policies_path,
        "robot_radius": plan.robot_radius,
        "strict": strict,
        "domains": domains,
        "start_domains": list(plan.start_domains),
        "goal_domains": list(plan.goal_domains),
        "path_exists": plan.success,
        "path": list(plan.path),
        "reason": plan.reason,
        "min_rate": min_rate if mc is not None else None,
        "ok": not _failures(plan, rows, strict=strict, mc=mc, min_rate=min_rate),
    }


def _failures(
    plan: Plan,
    rows: list[DomainCheck],
    *,
    strict: bool,
    mc: dict[str, ConvergenceCheck] | None = None,
    min_rate: float = 0.95,
) -> list[str]:
    """Why the check fails, in words (empty when it passes)."""
    failures = [] if plan.success else [f"no plan: {plan.message}"]
    weak = [f"{c.id} ({c.rate:.2f})" for c in (mc or {}).values() if c.rate < min_rate]
    if weak:
        failures.append(
            f"{len(weak)} policies converge in fewer than {min_rate:.0%} of the samples: "
            + ", ".join(weak)
        )
    if strict:
        removed = [r.id for r in rows if r.removed]
        useless = [r.id for r in rows if r.useless]
        if removed:
            failures.append(f"--strict: {len(removed)} domains removed ({', '.join(removed)})")
        if useless:
            failures.append(
                f"--strict: {len(useless)} kept domains lie on no chain from the start to the "
                f"goal ({', '.join(useless)})"
            )
    return failures


@click.command("check-domains")
@scenario_arguments
@robot_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead.")
@click.option(
    "--strict",
    is_flag=True,
    help="Also fail when a domain is removed or lies on no start-to-goal chain.",
)
@click.option(
    "--samples",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Monte Carlo samples per kept policy (0: static check only).",
)
@seed_option("Seed of the samples.")
@click.option(
    "--min-rate",
    type=FiniteRange(0.0, 1.0),
    default=0.95,
    show_default=True,
    help="Convergence rate below which a policy fails the Monte Carlo check.",
)
def check_domains_command(
    map_path: str,
    policies_path: str,
    robot_path: str | None,
    as_json: bool,
    strict: bool,
    samples: int,
    seed: int,
    min_rate: float,
) -> None:
    """Check a policy placement: collisions, prepares links, coverage of start and goal.

    With --samples N, each kept policy also runs alone from N states drawn uniformly in its
    inner domain D; a policy whose share of runs reaching its goal set without leaving D'
    is below --min-rate fails. Exit 0 when a sequence exists (with --strict: and no domain
    is removed or useless) and every sampled policy passes, 1 otherwise, 2 on bad input.
    """
    scenario = load_scenario(map_path, policies_path, robot_path)
    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    rows = check_plan(plan)
    mc = _monte_carlo(plan, rows, scenario.robot, samples, seed) if samples else None
    if as_json:
        document = check_document(
            plan, rows, map_path, policies_path, strict=strict, mc=mc, min_rate=min_rate
        )
        click.echo(json.dumps(document, indent=2, allow_nan=False))
    else:
        for line in check_table(plan, rows, mc):
            click.echo(line)
    failures = _failures(plan, rows, strict=strict, mc=mc, min_rate=min_rate)
    if failures:
        raise BallbotnavError("; ".join(failures))


def _monte_carlo(
    plan: Plan, rows: list[DomainCheck], robot: RobotParams, samples: int, seed: int
) -> dict[str, ConvergenceCheck]:
    """The Monte Carlo check of every kept policy; each draws from its own seeded stream
    (``[seed, index in the file]``), so results do not depend on which others are checked."""
    bot = Ballbot(robot)
    planner = PolicyPlanner(bot)
    progress = ProgressLine(enabled=sys.stderr.isatty())
    results = {}
    try:
        for index, (domain, row) in enumerate(zip(plan.domains, rows, strict=True)):
            if row.removed:
                continue
            progress.show(f"checking {domain.id} by simulation ({samples} samples)")
            rng = np.random.default_rng([seed, index])
            results[domain.id] = check_convergence(bot, domain, samples, rng, planner=planner)
    finally:
        progress.close()
    return results
