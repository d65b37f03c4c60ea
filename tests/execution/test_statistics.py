"""Exact binomial bounds, verdicts, the sequential rule's error rate and the sequence
certificate, on Bernoulli sources of known rate (no robot)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.stats import binomtest

from ballbotnav.execution.statistics import (
    SequentialRule,
    clopper_pearson,
    sequence_certificate,
    verdict,
)


@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
@pytest.mark.parametrize(("k", "n"), [(0, 10), (3, 10), (10, 10), (197, 200), (1, 2000), (50, 51)])
def test_bounds_are_scipys_exact_one_sided_intervals(k: int, n: int, confidence: float) -> None:
    lower, upper = clopper_pearson(k, n, confidence)
    low = binomtest(k, n, alternative="greater").proportion_ci(confidence, method="exact").low
    high = binomtest(k, n, alternative="less").proportion_ci(confidence, method="exact").high
    assert lower == pytest.approx(low, abs=1e-12)
    assert upper == pytest.approx(high, abs=1e-12)


def test_bounds_cover_the_true_rate_at_least_as_often_as_stated() -> None:
    rng = np.random.default_rng(0)
    for p in (0.5, 0.9, 0.97):
        k = rng.binomial(60, p, size=20000)
        lower, upper = clopper_pearson(k, 60, 0.95)
        assert (lower <= p).mean() >= 0.95
        assert (upper >= p).mean() >= 0.95


def test_verdicts() -> None:
    assert verdict(0.96, 1.0, 0.95) == "verified"
    assert verdict(0.95, 1.0, 0.95) == "verified"
    assert verdict(0.80, 0.94, 0.95) == "refuted"
    assert verdict(0.90, 0.99, 0.95) == "undecided"


def test_schedule_and_level() -> None:
    rule = SequentialRule(confidence=0.95, min_rate=0.95, max_samples=2000)
    assert rule.schedule == (100, 200, 400, 800, 1600, 2000)
    assert rule.level == pytest.approx(1 - 0.05 / 6)
    assert rule.next_look(100) == 200 and rule.next_look(2000) is None
    fixed = SequentialRule.fixed(200, 0.9, 0.95)
    assert fixed.schedule == (200,) and fixed.level == pytest.approx(0.9)
    assert SequentialRule(max_samples=60).schedule == (60,)


def _run(rule: SequentialRule, p: float, reps: int, rng: np.random.Generator) -> np.ndarray:
    """Verdicts of ``reps`` independent runs of the rule on a Bernoulli(p) source."""
    schedule = np.array(rule.schedule)
    increments = rng.binomial(np.diff(schedule, prepend=0), p, size=(reps, len(schedule)))
    successes = increments.cumsum(axis=1)
    lower, upper = clopper_pearson(successes, schedule, rule.level)
    decided = (lower >= rule.min_rate) | (upper < rule.min_rate)
    decided[:, -1] = True
    stop = decided.argmax(axis=1)
    rows = np.arange(reps)
    low, up = lower[rows, stop], upper[rows, stop]
    return np.where(
        low >= rule.min_rate, "verified", np.where(up < rule.min_rate, "refuted", "undecided")
    )


def _error_rate(rule: SequentialRule, p: float, reps: int = 20000) -> float:
    verdicts = _run(rule, p, reps, np.random.default_rng(int(p * 1e6)))
    wrong = "verified" if p < rule.min_rate else "refuted"
    return float((verdicts == wrong).mean())


@pytest.mark.parametrize("p", [0.90, 0.93, 0.945, 0.95, 0.955, 0.97])
def test_sequential_rule_keeps_its_confidence_over_all_looks(p: float) -> None:
    """Whatever the true rate, a wrong verdict comes in at most 1 - C of the runs (20000 runs:
    the standard error at 0.05 is 0.0015)."""
    rule = SequentialRule(confidence=0.95, min_rate=0.95, max_samples=2000)
    assert _error_rate(rule, p) <= 0.05


@dataclass(frozen=True)
class _Naive(SequentialRule):
    """The same looks without the split: confidence C at every look."""

    @property
    def level(self) -> float:
        return self.confidence


def test_looking_repeatedly_without_the_split_breaks_the_confidence() -> None:
    """What the test above guards against: at a true rate equal to the required one, the
    naive rule refutes the policy far more often than 5 % of the time."""
    assert _error_rate(_Naive(confidence=0.95, min_rate=0.95, max_samples=2000), 0.95) > 0.05


def test_a_perfect_policy_is_verified_at_the_first_look_and_a_good_one_later() -> None:
    rule = SequentialRule()
    assert rule.decide(100, 100) == "verified"
    assert rule.decide(99, 100) == "undecided"
    verdicts = _run(rule, 0.99, 2000, np.random.default_rng(1))
    assert (verdicts == "verified").mean() > 0.9


def test_sequence_certificate_is_the_union_bound_over_the_sequence() -> None:
    assert sequence_certificate([]) == 1.0
    one = sequence_certificate([(100, 100, 0.95)])
    assert one == pytest.approx(float(clopper_pearson(100, 100, 0.95)[0]))
    # Two policies: each bound at half the error, failures add.
    two = sequence_certificate([(100, 100, 0.95), (200, 200, 0.95)])
    expected = (
        1 - (1 - clopper_pearson(100, 100, 0.975)[0]) - (1 - clopper_pearson(200, 200, 0.975)[0])
    )
    assert two == pytest.approx(float(expected))
    assert sequence_certificate([(10, 100, 0.95), (10, 100, 0.95)]) == 0.0
    # It holds: over many draws of true rates 0.99 for 5 policies, P(all) = 0.99^5 is above
    # the certificate in at least 95 % of the runs.
    rng = np.random.default_rng(2)
    k = rng.binomial(400, 0.99, size=(1000, 5))
    certs = [sequence_certificate([(int(c), 400, 0.95) for c in row]) for row in k]
    assert (np.array(certs) <= 0.99**5).mean() >= 0.95
