"""``ballbotnav check-domains MAP POLICIES``: per-policy diagnosis of a placement: static (links,
collisions, coverage, why a link is missing) and, with ``--samples``, verified by Monte Carlo
simulation of each kept policy with confidence bounds."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click

from ballbotnav.cli.options import (
    FiniteRange,
    ProgressLine,
    robot_option,
    scenario_arguments,
    seed_option,
)
from ballbotnav.dynamics.model import Ballbot
from ballbotnav.errors import BallbotnavError
from ballbotnav.execution.convergence import (
    DEFAULT_LEAN,
    ConvergenceCheck,
    SequenceCertificate,
    certify_sequence,
    verify_domains,
)
from ballbotnav.execution.montecarlo import DaskEngine, Engine, InProcessEngine
from ballbotnav.execution.statistics import SequentialRule
from ballbotnav.io.cache import ResultCache, default_cache_dir
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.diagnosis import LinkDiagnosis, why_not
from ballbotnav.planning.plan import DomainCheck, Plan, check_plan, plan_navigation

__all__ = ["MAX_SAMPLES", "Verification", "check_document", "check_domains_command", "check_table"]

MAX_SAMPLES = 100_000
"""Most samples per policy a run may ask for: at about 10 ms a sample here, 100 000 samples
of 25 policies already take a working week."""
_SECONDS_PER_SAMPLE = 0.01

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


@dataclass(frozen=True)
class Verification:
    """The Monte Carlo settings of a run and its results (``mc`` by policy id)."""

    samples: int | None
    max_samples: int
    seed: int
    confidence: float
    min_rate: float
    lean: tuple[float, float] | None
    mc: dict[str, ConvergenceCheck]
    certificate: SequenceCertificate | None

    @property
    def rule(self) -> SequentialRule:
        if self.samples is None:
            return SequentialRule(self.confidence, self.min_rate, self.max_samples)
        return SequentialRule.fixed(self.samples, self.confidence, self.min_rate)

    def to_document(self) -> dict[str, Any]:
        return {
            "samples": "auto" if self.samples is None else self.samples,
            "max_samples": self.max_samples if self.samples is None else self.samples,
            "seed": self.seed,
            "confidence": self.confidence,
            "level": self.rule.level,
            "looks": list(self.rule.schedule),
            "min_rate": self.min_rate,
            "lean": None
            if self.lean is None
            else {"lean_deg": self.lean[0], "lean_rate_deg_s": self.lean[1]},
        }

    def describe(self) -> str:
        if self.samples is None:
            how = (
                f"--samples auto: looks at {', '.join(map(str, self.rule.schedule))} samples, "
                f"bounds at {self.rule.level:.4f} per look for {self.confidence:g} overall"
            )
        else:
            how = f"{self.samples} samples per policy, bounds at confidence {self.confidence:g}"
        shape = (
            "upright"
            if self.lean is None
            else f"lean uniform in ±{self.lean[0]:g}° and ±{self.lean[1]:g}°/s per axis"
        )
        return (
            f"Monte Carlo: {how}; {shape}; seed {self.seed}; verified: lower >= {self.min_rate:g}"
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
) -> list[str]:
    """The readable report: one table row per policy (with the Monte Carlo columns after a
    check), then the start, goal, sequence, its certificate and the missing links."""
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
    certificate = verification.certificate if verification is not None else None
    if certificate is not None:
        lines.append(
            f"certificate: P(every policy of the sequence converges) >= {certificate.lower:.3f} "
            f"at {certificate.confidence:g} confidence"
        )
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
) -> dict:
    """The ``--json`` document (``schemas/check.schema.json``)."""
    domains = [r.to_document() for r in rows]
    if verification is not None:
        for entry in domains:
            result = verification.mc.get(entry["id"])
            entry["mc"] = None if result is None else result.to_document()
    certificate = verification.certificate if verification is not None else None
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
        "min_rate": verification.min_rate if verification is not None else None,
        "sampling": verification.to_document() if verification is not None else None,
        "certificate": None if certificate is None else certificate.to_document(),
        "why_not": [d.to_document() for d in diagnoses or []],
        "ok": not _failures(plan, rows, strict=strict, verification=verification),
    }


def _failures(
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
            failures.append(
                f"{len(weak)} policies not verified to converge in at least "
                f"{verification.min_rate:.0%} of runs at {verification.confidence:g} "
                "confidence: " + ", ".join(weak)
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


class _Samples(click.ParamType):
    """``auto`` or a whole number of samples in ``[0, MAX_SAMPLES]``."""

    name = "N|auto"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if value is None or value == "auto" or isinstance(value, int):
            number = value
        else:
            try:
                number = int(str(value), 10)
            except ValueError:
                self.fail(f"{value!r} is neither a whole number nor 'auto'", param, ctx)
        if isinstance(number, int) and not 0 <= number <= MAX_SAMPLES:
            hours = number * _SECONDS_PER_SAMPLE / 3600.0
            self.fail(
                f"{number} is not in 0..{MAX_SAMPLES} (at about {_SECONDS_PER_SAMPLE * 1e3:g} ms "
                f"a sample, {number} samples of one policy would take {hours:.3g} h); "
                "use --samples auto to draw only what the verdict needs",
                param,
                ctx,
            )
        return number


class _Lean(click.ParamType):
    """``DEG,DEG_PER_S``: half-widths of the sampled lean and lean rate."""

    name = "DEG,DEG_PER_S"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, tuple):
            return value
        try:
            lean, rate = (float(v) for v in str(value).split(","))
        except ValueError:
            self.fail(f"{value!r} is not two numbers DEG,DEG_PER_S", param, ctx)
        if not (math.isfinite(lean) and math.isfinite(rate) and lean >= 0 and rate >= 0):
            self.fail(f"{value!r}: both must be finite and not negative", param, ctx)
        if lean >= 30.0 or rate > 360.0:
            self.fail(f"{value!r}: at most 30° (a fall) and 360°/s", param, ctx)
        return (lean, rate)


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
Below the table: the start and goal coverage, the sequence and, after a Monte Carlo
check, its certificate (a lower bound on the probability that every policy on it
converges); then, for each kept policy with no successor (with --links: every pair of
policies whose goals lie within reach that does not link), the nearest candidate next
domains, the worst corner of the goal set, the term it breaks and the change that would
make the link.

Exit 0 when a sequence exists (with --strict: and no domain is removed or useless) and
every sampled policy is verified, 1 otherwise, 2 on bad input.
"""

_EXAMPLE = """\b
Example (verify every kept policy, sampling until each is decided, on 2 local workers):
  ballbotnav check-domains maps/paper.yaml maps/paper-policies.yaml --samples auto --workers 2
"""


@click.command("check-domains", help=_HELP, epilog=_EXAMPLE)
@scenario_arguments
@robot_option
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
    "--samples",
    type=_Samples(),
    default=0,
    show_default=True,
    help="Monte Carlo samples per kept policy, or 'auto' (sequential, until each policy is "
    "verified or refuted); 0: static check only.",
)
@click.option(
    "--max-samples",
    type=click.IntRange(1, MAX_SAMPLES),
    default=2000,
    show_default=True,
    help="With --samples auto: most samples per policy.",
)
@seed_option("Seed of the samples.")
@click.option(
    "--confidence",
    type=FiniteRange(0.0, 1.0, min_open=True, max_open=True),
    default=0.95,
    show_default=True,
    help="Confidence of the bounds (with auto: over all its looks).",
)
@click.option(
    "--min-rate",
    type=FiniteRange(0.0, 1.0),
    default=0.95,
    show_default=True,
    help="Convergence probability a policy must be verified to reach.",
)
@click.option(
    "--lean",
    type=_Lean(),
    default=None,
    help=f"Half-widths of the sampled body lean [deg] and lean rate [deg/s] per axis "
    f"[default: {DEFAULT_LEAN[0]:g},{DEFAULT_LEAN[1]:g}].",
)
@click.option("--upright", is_flag=True, help="Sample upright, not rotating bodies.")
@click.option(
    "--workers",
    type=click.IntRange(1, 256),
    default=None,
    help="Run the samples on a local Dask cluster of N processes.",
)
@click.option(
    "--scheduler",
    metavar="ADDR",
    default=None,
    help="Run the samples on the Dask cluster of this scheduler (tcp://host:8786).",
)
@click.option(
    "--cache",
    "cache_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Directory of cached results [default: the user's cache dir, $XDG_CACHE_HOME/ballbotnav].",
)
@click.option("--no-cache", is_flag=True, help="Neither read nor write cached results.")
def check_domains_command(
    map_path: str,
    policies_path: str,
    robot_path: str | None,
    as_json: bool,
    strict: bool,
    links: bool,
    samples: int | str,
    max_samples: int,
    seed: int,
    confidence: float,
    min_rate: float,
    lean: tuple[float, float] | None,
    upright: bool,
    workers: int | None,
    scheduler: str | None,
    cache_dir: Path | None,
    no_cache: bool,
) -> None:
    if upright and lean is not None:
        raise click.UsageError("--upright and --lean exclude each other")
    if workers is not None and scheduler is not None:
        raise click.UsageError("--workers and --scheduler exclude each other")
    if no_cache and cache_dir is not None:
        raise click.UsageError("--cache and --no-cache exclude each other")
    scenario = load_scenario(map_path, policies_path, robot_path)
    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    rows = check_plan(plan)
    kept = [d for d in plan.domains if d.id in plan.graph]
    successors = {
        d.id: (1 if d.id in plan.goal_domains else plan.graph.out_degree(d.id)) for d in kept
    }
    diagnoses = why_not(kept, successors, links=links)
    verification = None
    if samples != 0:
        engine: Engine = (
            InProcessEngine()
            if workers is None and scheduler is None
            else DaskEngine(workers=workers, scheduler=scheduler)
        )
        cache = None if no_cache else ResultCache(cache_dir or default_cache_dir())
        verification = _verify(
            plan,
            Ballbot(scenario.robot),
            samples=None if samples == "auto" else int(samples),
            max_samples=max_samples,
            seed=seed,
            confidence=confidence,
            min_rate=min_rate,
            lean=None if upright else (lean or DEFAULT_LEAN),
            engine=engine,
            cache=cache,
        )
    if as_json:
        document = check_document(
            plan,
            rows,
            map_path,
            policies_path,
            strict=strict,
            verification=verification,
            diagnoses=diagnoses,
        )
        click.echo(json.dumps(document, indent=2, allow_nan=False))
    else:
        for line in check_table(plan, rows, verification, diagnoses):
            click.echo(line)
    failures = _failures(plan, rows, strict=strict, verification=verification)
    if failures:
        raise BallbotnavError("; ".join(failures))


def _verify(plan: Plan, bot: Ballbot, *, engine: Any, **settings: Any) -> Verification:
    """The Monte Carlo check of every kept policy, with a progress line over the blocks."""
    kept = [d for d in plan.domains if d.id in plan.graph]
    progress = ProgressLine(enabled=sys.stderr.isatty())
    try:
        with engine:
            checks = verify_domains(
                bot,
                kept,
                engine=engine,
                progress=lambda done, total: progress.show(
                    f"verifying domains: {done}/{total} blocks of samples"
                ),
                **settings,
            )
    finally:
        progress.close()
    mc = {c.id: c for c in checks}
    certificate = certify_sequence(plan.path, mc, settings["confidence"]) if plan.success else None
    keep = ("samples", "max_samples", "seed", "confidence", "min_rate", "lean")
    return Verification(mc=mc, certificate=certificate, **{k: settings[k] for k in keep})
