"""Verifying placed policies by simulation: the Monte Carlo check of ``check-domains``.

Each policy runs alone from ``samples`` states drawn uniformly in its inner domain D, upright,
from the streams ``check-domains --samples N --seed S --upright`` draws for a policy of that
id, so the written file's check reproduces these numbers. Upright because that is what the
smallest shapes hold: with ``check-domains``' default lean box (±1°, ±2°/s, twice what the
bundled runs show at their switches) the shapes a failed round falls back to converge in
0.80-0.94 of the runs (the first round's shapes pass it on the bundled maps but one).
:func:`verdict` is the one place that decides whether a policy passes: its exact
(Clopper-Pearson) bounds at 95 % confidence against a rate of :data:`MIN_RATE` say
``verified``, ``refuted`` or ``undecided``; a policy passes unless it is refuted or converged
in fewer than :data:`MIN_RATE` of its runs. A passed policy that is still undecided at
``samples`` runs is reported as such (``check-domains --samples auto`` decides it).
"""

from __future__ import annotations

from dataclasses import dataclass

from ballbotnav.dynamics.model import Ballbot
from ballbotnav.execution.convergence import verify_domains
from ballbotnav.geometry.domains import Domain

__all__ = ["MIN_RATE", "Verdict", "verdict"]

MIN_RATE = 0.95
"""Convergence rate a policy needs (the default ``--min-rate`` of ``check-domains``)."""


@dataclass(frozen=True)
class Verdict:
    """Whether a policy passed, with the measured ``converged`` of ``samples`` runs, the
    exact one-sided bounds of its rate and the check's verdict on them."""

    id: str
    passed: bool
    converged: int
    samples: int
    lower: float = 0.0
    upper: float = 1.0
    status: str = "undecided"

    @property
    def rate(self) -> float:
        """``converged / samples``."""
        return self.converged / self.samples if self.samples else 0.0


def verdict(bot: Ballbot, domain: Domain, samples: int, seed: int) -> Verdict:
    """Run the Monte Carlo check of ``domain`` (drawn from the streams of its id) and judge
    it (see the module notes)."""
    (check,) = verify_domains(
        bot, [domain], samples=samples, seed=seed, min_rate=MIN_RATE, lean=None
    )
    return Verdict(
        id=domain.id,
        passed=check.verdict != "refuted" and check.rate >= MIN_RATE,
        converged=check.converged,
        samples=check.samples,
        lower=check.lower,
        upper=check.upper,
        status=check.verdict,
    )
