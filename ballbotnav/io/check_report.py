"""The ``check-domains`` report: the per-policy table and the JSON document
(``schemas/check.schema.json``) of a placement's static check and, when run, its Monte Carlo
verification, and why the check fails."""

from __future__ import annotations

from ballbotnav.execution.convergence import ConvergenceCheck
from ballbotnav.execution.verification import Verification
from ballbotnav.planning.coverage import Coverage
from ballbotnav.planning.diagnosis import LinkDiagnosis
from ballbotnav.planning.plan import DomainCheck, Plan

__all__ = ["check_document", "check_failures", "check_table"]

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
_MC_COLUMNS = (
    "samples",
    "converged",
    "left_outer",
    "fell",
    "rate",
    "lower",
    "upper",
    "verdict",
    "worst_time",
)


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _mc_cells(mc: ConvergenceCheck | None) -> tuple[str, ...]:
    if mc is None:
        return ("-",) * len(_MC_COLUMNS)
    worst = "-" if mc.worst_time is None else f"{mc.worst_time:.1f}"
    return (
        str(mc.samples),
        str(mc.converged),
        str(mc.left_outer),
        str(mc.fell),
        f"{mc.rate:.3f}",
        f"{mc.lower:.3f}",
        f"{mc.upper:.3f}",
        mc.verdict,
        worst,
    )


def _why_not_lines(diagnoses: list[LinkDiagnosis]) -> list[str]:
    if not diagnoses:
        return []
    lines = ["", "why not (worst corner of G(from) in D(to), the term it breaks, the change):"]
    lines += [
        f"  {d.source} -> {d.target} ({d.distance:.2f} m): gauge {d.gauge:.3f}, {d.term}; "
        f"{d.change}"
        for d in diagnoses
    ]
    return lines


def check_table(
    plan: Plan,
    rows: list[DomainCheck],
    verification: Verification | None = None,
    diagnoses: list[LinkDiagnosis] | None = None,
    coverage: Coverage | None = None,
) -> list[str]:
    """The readable report: one table row per policy (with the Monte Carlo columns after a
    check), then the start, goal, sequence, its certificate, the coverage of the free space
    (when measured) and the missing links."""
    mc = verification.mc if verification is not None else None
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
    if verification is not None:
        lines.append(verification.describe())
    lines.append(f"start covered by: {start}")
    lines.append(f"goal covered by:  {goal}")
    if plan.success:
        lines.append(f"sequence: {' -> '.join(plan.path)} (cost {plan.cost:.2f} m)")
    else:
        lines.append(f"sequence: none ({plan.message})")
    sequence = verification.sequence if verification is not None else None
    if sequence is not None:
        lines.append(sequence.text())
    certificate = verification.certificate if verification is not None else None
    if certificate is not None:
        lines.append(
            f"union bound (secondary): P(every policy of the sequence converges) >= "
            f"{certificate.lower:.3f} at {certificate.confidence:g} confidence"
        )
    if coverage is not None:
        lines.append(coverage.describe())
    return lines + _why_not_lines(diagnoses or [])


def check_document(
    plan: Plan,
    rows: list[DomainCheck],
    map_path: str,
    policies_path: str,
    *,
    strict: bool,
    verification: Verification | None = None,
    diagnoses: list[LinkDiagnosis] | None = None,
    coverage: Coverage | None = None,
) -> dict:
    """The ``--json`` document (``schemas/check.schema.json``); ``coverage`` is null unless
    measured (``--coverage``)."""
    domains = [r.to_document() for r in rows]
    if verification is not None:
        for entry in domains:
            result = verification.mc.get(entry["id"])
            entry["mc"] = None if result is None else result.to_document()
    certificate = verification.certificate if verification is not None else None
    failures = check_failures(plan, rows, strict=strict, verification=verification)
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
        "min_rate": verification.settings.min_rate if verification is not None else None,
        "sampling": verification.to_document() if verification is not None else None,
        "sequence": None
        if verification is None or verification.sequence is None
        else verification.sequence.to_document(),
        "certificate": None if certificate is None else certificate.to_document(),
        "coverage": None if coverage is None else coverage.to_document(),
        "why_not": [d.to_document() for d in diagnoses or []],
        "failures": failures,
        "ok": not failures,
    }


def check_failures(
    plan: Plan,
    rows: list[DomainCheck],
    *,
    strict: bool,
    verification: Verification | None = None,
) -> list[str]:
    """Why the check fails, in words (empty when it passes)."""
    failures = [] if plan.success else [f"no plan: {plan.message}"]
    if verification is not None:
        weak = [
            f"{c.id} ({c.verdict}, {c.converged}/{c.samples}, lower {c.lower:.3f})"
            for c in verification.mc.values()
            if c.verdict != "verified"
        ]
        if weak:
            settings = verification.settings
            failures.append(
                f"{len(weak)} policies not verified to converge in at least "
                f"{settings.min_rate:.0%} of runs at {settings.confidence:g} "
                "confidence: " + ", ".join(weak)
            )
        sequence = verification.sequence
        if sequence is not None and sequence.verdict != "verified":
            failures.append(
                f"the whole navigation is {sequence.verdict}: {sequence.reached} of "
                f"{sequence.runs} runs reached the goal, P(reach) >= {sequence.lower:.3f}, "
                f"{sequence.target:g} asked"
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
