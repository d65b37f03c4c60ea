"""Statistics of the Monte Carlo domain check: exact binomial bounds, verdicts, the sequential
stopping rule of ``--samples auto`` and the certificate of a policy sequence.

Everything here is a pure function of counts (successes out of trials), so it is tested on
Bernoulli sources of known rate, without a robot.

The bounds are the exact (Clopper-Pearson) one-sided bounds: with ``k`` successes in ``n``
trials, the lower bound at confidence ``1 - a`` is the ``a`` quantile of ``Beta(k, n - k + 1)``
and the upper bound the ``1 - a`` quantile of ``Beta(k + 1, n - k)``. Each holds with
probability at least ``1 - a`` whatever the true rate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

# The Beta quantile as scipy.special has it: scipy.stats.beta.ppf computes the same (bit for
# bit), but importing scipy.stats costs a command about a second.
from scipy.special import betaincinv

__all__ = [
    "VERDICTS",
    "SequentialRule",
    "clopper_pearson",
    "sequence_certificate",
    "verdict",
]

VERDICTS = ("verified", "refuted", "undecided")


def clopper_pearson(
    successes: ArrayLike, trials: ArrayLike, confidence: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact one-sided lower and upper bounds on a binomial rate.

    Parameters
    ----------
    successes, trials : array_like of int
        Counts, broadcast together; ``0 <= successes <= trials``.
    confidence : float
        Confidence ``1 - a`` of *each* one-sided bound, in (0, 1).

    Returns
    -------
    lower, upper : ndarray
        ``P(rate >= lower) >= confidence`` and ``P(rate <= upper) >= confidence``. With no
        trials the bounds are 0 and 1.
    """
    k = np.asarray(successes, dtype=float)
    n = np.asarray(trials, dtype=float)
    a = 1.0 - confidence
    with np.errstate(invalid="ignore", divide="ignore"):
        lower = np.where(k > 0, betaincinv(np.maximum(k, 1), n - k + 1, a), 0.0)
        upper = np.where(k < n, betaincinv(k + 1, np.maximum(n - k, 1), 1.0 - a), 1.0)
    return np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)


def verdict(lower: float, upper: float, min_rate: float) -> str:
    """``verified`` when ``lower >= min_rate``, ``refuted`` when ``upper < min_rate``, else
    ``undecided``."""
    if lower >= min_rate:
        return "verified"
    if upper < min_rate:
        return "refuted"
    return "undecided"


@dataclass(frozen=True)
class SequentialRule:
    """When to stop drawing samples for one policy (``--samples auto``).

    The rule looks at the counts after a fixed schedule of sample sizes, ``first``, ``2 first``,
    ``4 first``, ... up to ``max_samples`` (the last look at ``max_samples`` itself), K looks
    in all, and stops at the first look where the policy is decided.

    It keeps the stated confidence over all its looks by a **Bonferroni split over the fixed
    schedule**: each look uses one-sided Clopper-Pearson bounds at confidence ``1 - (1 - C)/K``.
    A wrong verdict (``verified`` while the true rate is below ``min_rate``, or ``refuted``
    while it is at least ``min_rate``) needs the corresponding bound to be wrong at the look
    where the rule stopped; by the union bound over the K looks that happens with probability
    at most ``K (1 - C) / K = 1 - C``, whatever the stopping time. The bounds reported after
    stopping are those of the last look, at that per-look confidence.

    A fixed ``samples`` count is the one-look case (K = 1): bounds at confidence C.
    """

    confidence: float = 0.95
    min_rate: float = 0.95
    max_samples: int = 2000
    first: int = 100

    @property
    def schedule(self) -> tuple[int, ...]:
        """Cumulative sample counts at the looks, increasing, ending at ``max_samples``."""
        looks = []
        n = min(self.first, self.max_samples)
        while n < self.max_samples:
            looks.append(n)
            n *= 2
        looks.append(self.max_samples)
        return tuple(looks)

    @property
    def level(self) -> float:
        """The confidence of each look's bounds, ``1 - (1 - C) / K``."""
        return 1.0 - (1.0 - self.confidence) / len(self.schedule)

    @classmethod
    def fixed(cls, samples: int, confidence: float, min_rate: float) -> SequentialRule:
        """One look at ``samples``."""
        return cls(confidence=confidence, min_rate=min_rate, max_samples=samples, first=samples)

    def bounds(self, successes: int, trials: int) -> tuple[float, float]:
        """The look's lower and upper bounds at :attr:`level`."""
        lower, upper = clopper_pearson(successes, trials, self.level)
        return float(lower), float(upper)

    def decide(self, successes: int, trials: int) -> str:
        """The verdict at a look (``undecided`` means: draw up to the next look, if any)."""
        return verdict(*self.bounds(successes, trials), self.min_rate)

    def next_look(self, trials: int) -> int | None:
        """The sample count of the first look after ``trials``; None after the last."""
        return next((n for n in self.schedule if n > trials), None)


def sequence_certificate(counts: Sequence[tuple[int, int, float]]) -> float:
    """Lower bound on the probability that every policy of a sequence converges.

    ``counts`` holds ``(converged, samples, level)`` for each policy on the sequence, with
    ``level`` the confidence its own bounds were computed at (:attr:`SequentialRule.level`).
    By the union bound, ``P(all converge) >= 1 - sum_i (1 - p_i)``; each ``p_i`` is replaced by
    its Clopper-Pearson lower bound at confidence ``1 - (1 - level_i) / m`` for the m policies
    (a Bonferroni split over the sequence), so that all m bounds, and hence the certificate,
    hold together with the confidence C each ``level_i`` was set for. Runs of different
    policies are independent, so the union bound is conservative. Clipped at 0; 1 for an
    empty sequence.
    """
    m = len(counts)
    if m == 0:
        return 1.0
    failure = 0.0
    for converged, samples, level in counts:
        lower, _ = clopper_pearson(converged, samples, 1.0 - (1.0 - level) / m)
        failure += 1.0 - float(lower)
    return max(0.0, 1.0 - failure) if math.isfinite(failure) else 0.0
