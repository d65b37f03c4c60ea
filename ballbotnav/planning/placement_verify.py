"""Verifying placed policies by simulation: the Monte Carlo check of ``check-domains``.

Each policy runs alone from ``samples`` states drawn uniformly in its inner domain D, from
the stream ``[seed, index in the file]`` that ``ballbotnav check-domains --samples N --seed
S`` uses, so the written file's check reproduces these numbers. :func:`verdict` is the one
place that decides whether a policy passes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ballbotnav.control.policy import PolicyPlanner
from ballbotnav.dynamics.model import Ballbot
from ballbotnav.execution.convergence import check_convergence
from ballbotnav.geometry.domains import Domain

__all__ = ["MIN_RATE", "Verdict", "verdict"]

MIN_RATE = 0.95
"""Convergence rate a policy needs (the default ``--min-rate`` of ``check-domains``)."""


@dataclass(frozen=True)
class Verdict:
    """Whether a policy passed, with the measured ``converged`` of ``samples`` runs."""

    id: str
    passed: bool
    converged: int
    samples: int

    @property
    def rate(self) -> float:
        """``converged / samples``."""
        return self.converged / self.samples if self.samples else 0.0


def verdict(
    bot: Ballbot,
    planner: PolicyPlanner,
    domain: Domain,
    index: int,
    samples: int,
    seed: int,
) -> Verdict:
    """Run the Monte Carlo check of ``domain`` (the ``index``-th policy of the file) and
    judge it: it passes when at least :data:`MIN_RATE` of the runs converge."""
    rng = np.random.default_rng([seed, index])
    check = check_convergence(bot, domain, samples, rng, planner=planner)
    return Verdict(
        id=domain.id,
        passed=check.rate >= MIN_RATE,
        converged=check.converged,
        samples=check.samples,
    )
