"""Verifying a plan by simulation: every kept policy alone (the convergence claim of Sec. IV-B,
:mod:`ballbotnav.execution.convergence`) and whole navigations from the start (the end-to-end
check, :mod:`ballbotnav.execution.sequence_check`). ``check-domains --samples`` and ``place``
both verify through :func:`verify_plan`, with the same settings, engines and cache, so that
they give one verdict on one file."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ballbotnav.dynamics.model import Ballbot
from ballbotnav.dynamics.params import RobotParams
from ballbotnav.execution.convergence import (
    CheckSettings,
    ConvergenceCheck,
    SequenceCertificate,
    certify_sequence,
    verify_domains,
)
from ballbotnav.execution.montecarlo import Engine, InProcessEngine, ResultStore
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.sequence_check import DEFAULT_TARGET, SequenceCheck, check_sequence
from ballbotnav.execution.simulation import navigation_options
from ballbotnav.execution.statistics import SequentialRule
from ballbotnav.geometry.domains import Domain
from ballbotnav.planning.plan import Plan

__all__ = ["Verification", "verify_plan", "verify_policies"]

Progress = Callable[[float], None]
"""``progress(fraction)``: how much of the verification is done, 0 to 1."""


@dataclass(frozen=True)
class Verification:
    """A verification's settings and results: each kept policy's check (``mc`` by policy
    id), the union bound over the path's checks (``certificate``, a secondary figure) and
    the end-to-end check of whole navigations (``sequence``; None without a plan or when not
    asked for)."""

    settings: CheckSettings
    mc: dict[str, ConvergenceCheck]
    certificate: SequenceCertificate | None
    sequence: SequenceCheck | None = None

    @property
    def rule(self) -> SequentialRule:
        return self.settings.rule

    def to_document(self) -> dict[str, Any]:
        """The ``sampling`` entry of ``check.json``."""
        return self.settings.to_document()

    def describe(self) -> str:
        return self.settings.describe()

    @property
    def worst(self) -> ConvergenceCheck | None:
        """The policy check with the lowest rate (by id among equals; None without any)."""
        return min(self.mc.values(), key=lambda c: (c.rate, c.id), default=None)

    @property
    def verified(self) -> bool:
        """Every policy verified, and the whole navigation too when it was checked."""
        policies = all(c.verdict == "verified" for c in self.mc.values())
        return policies and (self.sequence is None or self.sequence.verdict == "verified")


def verify_policies(
    robot: RobotParams,
    domains: Sequence[Domain],
    settings: CheckSettings,
    *,
    engine: Engine | None = None,
    cache: ResultStore | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Verification:
    """Verify every one of ``domains`` alone (no plan, no end-to-end check: a policy library
    has no start or goal), as :func:`verify_plan` verifies a plan's kept policies;
    ``progress(done, total)`` after each block of samples."""
    checks = verify_domains(
        Ballbot(robot),
        domains,
        engine=engine or InProcessEngine(),
        cache=cache,
        progress=progress,
        **settings.kwargs(),
    )
    return Verification(settings, {c.id: c for c in checks}, None)


def verify_plan(
    scenario: Scenario,
    plan: Plan,
    settings: CheckSettings,
    *,
    target: float | None = DEFAULT_TARGET,
    engine: Engine | None = None,
    cache: ResultStore | None = None,
    progress: Progress | None = None,
) -> Verification:
    """Verify every kept policy of ``plan`` and, with a ``target`` and a path, the whole
    navigation (lower bound on reaching the goal at least ``target`` for ``verified``).

    The engine is used as it is (a :class:`~ballbotnav.execution.montecarlo.DaskEngine` must
    already be entered). The result is the same on any engine, with or without a cache.
    """
    engine = engine or InProcessEngine()
    kept = [d for d in plan.domains if d.id in plan.graph]
    whole = target is not None and plan.success
    share = 0.8 if whole else 1.0

    def policies_done(done: int, total: int) -> None:
        if progress is not None:
            progress(share * done / max(total, 1))

    mc = verify_policies(
        scenario.robot, kept, settings, engine=engine, cache=cache, progress=policies_done
    ).mc
    certificate = certify_sequence(plan.path, mc, settings.confidence) if plan.success else None
    sequence = None
    if whole:

        def runs_done(done: int, total: int) -> None:
            if progress is not None:
                progress(share + (1.0 - share) * done / max(total, 1))

        sequence = check_sequence(
            scenario,
            target=target,
            confidence=settings.confidence,
            seed=settings.seed,
            lean=settings.lean,
            options=navigation_options(plan),
            engine=engine,
            cache=cache,
            progress=runs_done,
        )
    return Verification(settings, mc, certificate, sequence)
