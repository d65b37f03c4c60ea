"""``ballbotnav check-domains MAP POLICIES``: per-policy diagnosis of a placement (static)."""

from __future__ import annotations

import json

import click

from ballbotnav.cli.options import robot_option, scenario_arguments
from ballbotnav.errors import BallbotnavError
from ballbotnav.search import DomainCheck, Plan, check_plan, load_scenario, plan_navigation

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


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def check_table(plan: Plan, rows: list[DomainCheck]) -> list[str]:
    """The readable report: one table row per policy, then the start, goal and sequence."""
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
        )
        for r in rows
    ]
    widths = [max(len(c) for c in column) for column in zip(_COLUMNS, *cells, strict=False)]
    lines = [
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
        for row in [_COLUMNS, *cells]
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
    plan: Plan, rows: list[DomainCheck], map_path: str, policies_path: str, *, strict: bool
) -> dict:
    """The ``--json`` document (``schemas/check.schema.json``)."""
    return {
        "map": map_path,
        "policies": policies_path,
        "robot_radius": plan.robot_radius,
        "strict": strict,
        "domains": [r.to_document() for r in rows],
        "start_domains": list(plan.start_domains),
        "goal_domains": list(plan.goal_domains),
        "path_exists": plan.success,
        "path": list(plan.path),
        "reason": plan.reason,
        "ok": not _failures(plan, rows, strict=strict),
    }


def _failures(plan: Plan, rows: list[DomainCheck], *, strict: bool) -> list[str]:
    """Why the check fails, in words (empty when it passes)."""
    failures = [] if plan.success else [f"no plan: {plan.message}"]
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
def check_domains_command(
    map_path: str, policies_path: str, robot_path: str | None, as_json: bool, strict: bool
) -> None:
    """Check a policy placement: collisions, prepares links, coverage of start and goal.

    Exit 0 when a sequence exists (with --strict: and no domain is removed or useless),
    1 otherwise, 2 on bad input.
    """
    scenario = load_scenario(map_path, policies_path, robot_path)
    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    rows = check_plan(plan)
    if as_json:
        document = check_document(plan, rows, map_path, policies_path, strict=strict)
        click.echo(json.dumps(document, indent=2, allow_nan=False))
    else:
        for line in check_table(plan, rows):
            click.echo(line)
    failures = _failures(plan, rows, strict=strict)
    if failures:
        raise BallbotnavError("; ".join(failures))
