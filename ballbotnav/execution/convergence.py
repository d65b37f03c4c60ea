"""Checking a policy's domain by simulation: the asymptotic-convergence claim of Sec. IV-B.

A policy's domain D is meant to be one from which the policy takes the robot to its goal set
G without leaving the outer domain D'. :func:`check_convergence` tests it by Monte Carlo:
states drawn uniformly in D (upright, at the sampled ball position and velocity) are run
through the policy alone, as one batch of the hybrid executor, and each ends ``reached``
(in G), ``lost`` (left D' first), ``fell`` or ``timeout``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ballbotnav.control.policy import PolicyPlanner
from ballbotnav.dynamics.model import Ballbot
from ballbotnav.execution.executor import ExecutionOptions, execute, upright_states
from ballbotnav.geometry.domains import Domain

__all__ = ["ConvergenceCheck", "check_convergence"]


@dataclass(frozen=True)
class ConvergenceCheck:
    """Monte Carlo result for one policy: how many of ``samples`` runs reached G
    (``converged``), left D' first (``left_outer``) or fell; ``rate`` = converged / samples;
    ``worst_time`` the longest time to reach G [s] (None if none did)."""

    id: str
    samples: int
    converged: int
    left_outer: int
    fell: int
    rate: float
    worst_time: float | None

    def to_document(self) -> dict[str, Any]:
        """The ``mc`` entry of ``schemas/check.schema.json``."""
        return {
            "samples": self.samples,
            "converged": self.converged,
            "left_outer": self.left_outer,
            "fell": self.fell,
            "rate": self.rate,
            "worst_time": self.worst_time,
        }


def check_convergence(
    bot: Ballbot,
    domain: Domain,
    samples: int,
    rng: np.random.Generator,
    *,
    options: ExecutionOptions | None = None,
    planner: PolicyPlanner | None = None,
) -> ConvergenceCheck:
    """Run the policy of ``domain`` from ``samples`` states drawn uniformly in its D."""
    options = options or ExecutionOptions(duration=60.0)
    states = upright_states(domain.sample(samples, rng), bot.params.ball_radius)
    run = execute(bot, [domain], states, options=options, planner=planner)
    reached = run.outcome == "reached"
    return ConvergenceCheck(
        id=domain.id,
        samples=samples,
        converged=int(reached.sum()),
        left_outer=int((run.outcome == "lost").sum()),
        fell=int((run.outcome == "fell").sum()),
        rate=float(reached.mean()) if samples else 0.0,
        worst_time=float(run.end_time[reached].max()) if reached.any() else None,
    )
