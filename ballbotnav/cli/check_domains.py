"""``ballbotnav check-domains MAP POLICIES``: per-policy diagnosis of a placement: static (links,
collisions, coverage, why a link is missing) and, with ``--samples``, verified by Monte Carlo
simulation of each kept policy with confidence bounds. The report itself is
:mod:`ballbotnav.io.check_report`; the library is imported when the command runs."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from ballbotnav.cli.options import (
    FiniteRange,
    query_options,
    quiet_option,
    robot_option,
    scenario_arguments,
    seed_option,
)

if TYPE_CHECKING:
    from ballbotnav.dynamics.model import Ballbot
    from ballbotnav.io.check_report import Verification
    from ballbotnav.planning.plan import Plan

__all__ = ["DEFAULT_LEAN_TEXT", "MAX_SAMPLES", "check_domains_command"]

MAX_SAMPLES = 100_000
"""Most samples per policy a run may ask for: at about 1 ms a sample here, 100 000 samples
of 25 policies already take 40 minutes (more for longer policies)."""
_SECONDS_PER_SAMPLE = 0.001  # bench_check.py: 1.0-1.4 ms a sample of a paper policy
DEFAULT_LEAN_TEXT = "1,2"
"""``execution.convergence.DEFAULT_LEAN`` as the help shows it (without importing it)."""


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
        if isinstance(number, int) and number < 0:
            self.fail(f"{number} is negative: give a count of samples, or 'auto'", param, ctx)
        if isinstance(number, int) and number > MAX_SAMPLES:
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

Example (verify every kept policy, sampling until each is decided, on 2 local workers):

\b
    ballbotnav check-domains maps/paper.yaml maps/paper-policies.yaml --samples auto --workers 2
"""


@click.command("check-domains", help=_HELP)
@scenario_arguments
@robot_option
@query_options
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
    help="Half-widths of the sampled body lean [deg] and lean rate [deg/s] per axis "
    f"[default: {DEFAULT_LEAN_TEXT}].",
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
@quiet_option
def check_domains_command(
    map_path: str,
    policies_path: str,
    robot_path: str | None,
    start: tuple[float, ...] | None,
    goal: tuple[float, ...] | None,
    unknown: str | None,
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
    quiet: bool,
) -> None:
    from ballbotnav.io.scenario import load_scenario

    if upright and lean is not None:
        raise click.UsageError("--upright and --lean exclude each other")
    if workers is not None and scheduler is not None:
        raise click.UsageError("--workers and --scheduler exclude each other")
    if no_cache and cache_dir is not None:
        raise click.UsageError("--cache and --no-cache exclude each other")
    scenario = load_scenario(
        map_path, policies_path, robot_path, start=start, goal=goal, unknown=unknown
    )
    # After the files: a bad one is reported without importing the compiled library.
    from ballbotnav.dynamics.model import Ballbot
    from ballbotnav.errors import BallbotnavError, InputError
    from ballbotnav.execution.convergence import DEFAULT_LEAN
    from ballbotnav.execution.montecarlo import ClusterError, DaskEngine, Engine, InProcessEngine
    from ballbotnav.io.cache import ResultCache, default_cache_dir
    from ballbotnav.io.check_report import check_document, check_failures, check_table
    from ballbotnav.planning.diagnosis import why_not
    from ballbotnav.planning.plan import check_plan, plan_navigation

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
        try:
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
                quiet=quiet,
            )
        except ClusterError as exc:
            # An address to correct, or the extra to install: bad input, not a failed check
            # (exit 1 would say that the verification ran and failed).
            if exc.address is None and not exc.missing:
                raise
            option = "--scheduler" if scheduler is not None else "--workers"
            raise InputError.single(option, "", str(exc)) from None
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
        lines = [json.dumps(document, indent=2, allow_nan=False)]
    else:
        lines = check_table(plan, rows, verification, diagnoses)
    if not quiet:
        click.echo("\n".join(lines))
    failures = check_failures(plan, rows, strict=strict, verification=verification)
    if failures:
        raise BallbotnavError("; ".join(failures))


def _verify(plan: Plan, bot: Ballbot, *, engine: Any, quiet: bool, **settings: Any) -> Verification:
    """The Monte Carlo check of every kept policy, with a progress bar over the blocks."""
    from ballbotnav.cli.progress import Progress
    from ballbotnav.execution.convergence import certify_sequence, verify_domains
    from ballbotnav.io.check_report import Verification

    kept = [d for d in plan.domains if d.id in plan.graph]
    with Progress(len(kept), "verifying", unit="policies", hidden=quiet) as bar, engine:
        checks = verify_domains(
            bot,
            kept,
            engine=engine,
            progress=lambda done, total: bar.update_to(done * len(kept) / max(total, 1)),
            **settings,
        )
    mc = {c.id: c for c in checks}
    certificate = certify_sequence(plan.path, mc, settings["confidence"]) if plan.success else None
    keep = ("samples", "max_samples", "seed", "confidence", "min_rate", "lean")
    return Verification(mc=mc, certificate=certificate, **{k: settings[k] for k in keep})
