"""Checking a policy's domain by simulation: the asymptotic-convergence claim of Sec. IV-B.

A policy's domain D is meant to be one from which the policy takes the robot to its goal set
G without leaving the outer domain D'. It is tested by Monte Carlo: states drawn uniformly in
D are run through the policy alone, as one batch of the hybrid executor, and each ends
``reached`` (in G), ``lost`` (left D' first), ``fell``, ``diverged`` (the model's state
became meaningless) or ``timeout``.

D is a projection of the robot's 8D state onto the ball's ``(x, y, vx, vy)``; a robot enters a
domain with the lean and lean rate its previous policy left it with. So the samples also draw
the shape state: the body's lean and lean rate uniform in a box per axis (``lean``), or
upright and not rotating (``lean=None``), at the sampled ball position and velocity.

:func:`verify_domains` is the whole check: exact confidence bounds and a verdict per policy
(:mod:`ballbotnav.execution.statistics`), a fixed sample count or the sequential rule,
blocks of samples run by an engine (:mod:`ballbotnav.execution.montecarlo`) and cached
(a :class:`~ballbotnav.execution.montecarlo.ResultStore` such as
:class:`ballbotnav.io.cache.ResultCache`). :func:`check_convergence` checks one domain from one
stream.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ballbotnav.control.policy import PolicyPlanner
from ballbotnav.dynamics.model import Ballbot, upright_states
from ballbotnav.dynamics.params import RobotParams
from ballbotnav.execution.check_settings import DEFAULT_LEAN, CheckSettings
from ballbotnav.execution.executor import ExecutionOptions, execute
from ballbotnav.execution.modes import Outcome
from ballbotnav.execution.montecarlo import (
    BLOCK_SIZE,
    Block,
    BlockResult,
    Engine,
    InProcessEngine,
    ResultStore,
)
from ballbotnav.execution.montecarlo import block_bounds as _block_bounds
from ballbotnav.execution.statistics import (
    SequentialRule,
    clopper_pearson,
    sequence_certificate,
    verdict,
)
from ballbotnav.geometry.domains import Domain

__all__ = [
    "DEFAULT_LEAN",
    "DEFAULT_OPTIONS",
    "CheckSettings",
    "ConvergenceCheck",
    "SequenceCertificate",
    "certify_sequence",
    "check_convergence",
    "run_block",
    "sample_states",
    "verify_domains",
]

DEFAULT_OPTIONS = ExecutionOptions(duration=60.0)
"""A policy run alone gets 60 s of simulated time to reach its goal set."""

Progress = Callable[[int, int], None]
"""``progress(done, total)``: blocks of samples completed (cached ones included) so far."""


@dataclass(frozen=True)
class ConvergenceCheck:
    """Monte Carlo result for one policy.

    ``converged`` of ``samples`` runs reached G, ``left_outer`` left D' first, ``fell`` fell
    (or diverged);
    ``rate`` = converged / samples; ``worst_time`` the longest time to reach G [s] (None if
    none did). ``lower`` and ``upper`` are the exact one-sided bounds on the convergence
    probability at confidence ``level`` (the stated confidence, or the per-look share of it
    under the sequential rule); ``verdict`` is ``verified`` (lower >= the required rate),
    ``refuted`` (upper < it) or ``undecided``.
    """

    id: str
    samples: int
    converged: int
    left_outer: int
    fell: int
    rate: float
    worst_time: float | None
    lower: float = 0.0
    upper: float = 1.0
    verdict: str = "undecided"
    level: float = 0.95

    @classmethod
    def from_counts(
        cls,
        policy_id: str,
        result: BlockResult,
        *,
        level: float,
        min_rate: float,
    ) -> ConvergenceCheck:
        """The check of ``result``'s counts with bounds at confidence ``level``."""
        lower, upper = (float(b) for b in clopper_pearson(result.converged, result.count, level))
        return cls(
            id=policy_id,
            samples=result.count,
            converged=result.converged,
            left_outer=result.left_outer,
            fell=result.fell,
            rate=result.converged / result.count if result.count else 0.0,
            worst_time=result.worst_time,
            lower=lower,
            upper=upper,
            verdict=verdict(lower, upper, min_rate),
            level=level,
        )

    def to_document(self) -> dict[str, Any]:
        """The ``mc`` entry of ``schemas/check.schema.json``."""
        return {
            "samples": self.samples,
            "converged": self.converged,
            "left_outer": self.left_outer,
            "fell": self.fell,
            "rate": self.rate,
            "lower": self.lower,
            "upper": self.upper,
            "verdict": self.verdict,
            "worst_time": self.worst_time,
        }


def sample_states(
    domain: Domain,
    n: int,
    rng: np.random.Generator,
    ball_radius: float,
    lean: tuple[float, float] | None,
) -> NDArray[np.float64]:
    """Robot states (n, 8) whose ball state is uniform in D.

    ``lean = (a, b)`` [rad, rad/s]: the body's lean ``phi`` uniform in ``[-a, a]`` and its
    rate in ``[-b, b]`` per axis, the ball angles chosen so that the ball's position and
    velocity are the sampled ones (``x = r (theta + phi)``); None: upright, not rotating.
    """
    external = domain.sample(n, rng)
    y = upright_states(external, ball_radius)
    if lean is not None:
        phi = rng.uniform(-lean[0], lean[0], size=(n, 2))
        phi_rate = rng.uniform(-lean[1], lean[1], size=(n, 2))
        y[:, 2:4], y[:, 0:2] = phi, y[:, 0:2] - phi
        y[:, 6:8], y[:, 4:6] = phi_rate, y[:, 4:6] - phi_rate
    return y


def _counts(
    bot: Ballbot, domain: Domain, states: NDArray[np.float64], **kwargs: Any
) -> BlockResult:
    run = execute(bot, [domain], states, **kwargs)
    reached = run.outcome == Outcome.REACHED
    return BlockResult(
        count=len(states),
        converged=int(reached.sum()),
        left_outer=int((run.outcome == Outcome.LOST).sum()),
        fell=int(((run.outcome == Outcome.FELL) | (run.outcome == Outcome.DIVERGED)).sum()),
        worst_time=float(run.end_time[reached].max()) if reached.any() else None,
    )


def check_convergence(
    bot: Ballbot,
    domain: Domain,
    samples: int,
    rng: np.random.Generator,
    *,
    options: ExecutionOptions | None = None,
    planner: PolicyPlanner | None = None,
    lean: tuple[float, float] | None = None,
    confidence: float = 0.95,
    min_rate: float = 0.95,
) -> ConvergenceCheck:
    """Run the policy of ``domain`` from ``samples`` states drawn from ``rng``, uniformly in
    its D (upright by default; ``lean`` as in :func:`sample_states`), as one batch; bounds at
    ``confidence`` and the verdict against ``min_rate``."""
    states = sample_states(domain, samples, rng, bot.params.ball_radius, lean)
    result = _counts(bot, domain, states, options=options or DEFAULT_OPTIONS, planner=planner)
    return ConvergenceCheck.from_counts(domain.id, result, level=confidence, min_rate=min_rate)


@functools.lru_cache(maxsize=4)
def _robot(params: RobotParams) -> tuple[Ballbot, PolicyPlanner]:
    """One model and planner per parameter set and process (a worker reuses them)."""
    bot = Ballbot(params)
    return bot, PolicyPlanner(bot)


def run_block(block: Block) -> BlockResult:
    """Run one block of samples: a pure function of the block's fields (a task)."""
    bot, planner = _robot(block.params)
    states = sample_states(
        block.domain, block.count, block.rng(), block.params.ball_radius, block.lean
    )
    return _counts(bot, block.domain, states, options=block.options, planner=planner)


def _merge(results: Sequence[BlockResult]) -> BlockResult:
    times = [r.worst_time for r in results if r.worst_time is not None]
    return BlockResult(
        count=sum(r.count for r in results),
        converged=sum(r.converged for r in results),
        left_outer=sum(r.left_outer for r in results),
        fell=sum(r.fell for r in results),
        worst_time=max(times) if times else None,
    )


class _Runner:
    """Runs blocks through an engine, reading and filling the cache: a cached block is done
    at once, the others as the engine finishes them."""

    def __init__(self, engine: Engine, cache: ResultStore | None, progress: Progress | None):
        self.engine, self.cache, self.progress = engine, cache, progress
        self.done = self.total = self.pending = 0
        self.ready: deque[tuple[Block, BlockResult]] = deque()
        self.keys: dict[Block, str] = {}

    def submit(self, blocks: Sequence[Block]) -> None:
        """Queue ``blocks`` (their results come out of :meth:`completed`)."""
        self.total += len(blocks)
        todo = []
        for block in blocks:
            key = (
                ""
                if self.cache is None
                else self.cache.key("convergence-block", block.key_fields())
            )
            cached = self._cached(key)
            if cached is None:
                self.keys[block] = key
                todo.append(block)
            else:
                self.ready.append((block, cached))
        if todo:
            self.pending += len(todo)
            self.engine.submit(run_block, todo)

    def completed(self) -> Iterator[tuple[Block, BlockResult]]:
        """Each submitted block with its result, blocks submitted meanwhile included. An
        interrupted run (an error, a progress callback that raises) leaves the engine
        with nothing of it pending."""
        try:
            while self.ready or self.pending:
                if self.ready:
                    yield self._finished(*self.ready.popleft())
                    continue
                delivered = False
                for block, result in self.engine.completed():
                    delivered, self.pending = True, self.pending - 1
                    if self.cache is not None:
                        self.cache.put(self.keys.pop(block), result.to_document())
                    yield self._finished(block, result)
                    if self.ready:
                        break  # the engine's iterator resumes where it stopped
                if not delivered and not self.ready:
                    raise RuntimeError(f"the engine finished with {self.pending} blocks undone")
        except BaseException:
            self.engine.cancel()
            raise

    def _cached(self, key: str) -> BlockResult | None:
        document = None if self.cache is None else self.cache.get(key)
        if document is None:
            return None
        try:
            return BlockResult.from_document(document)
        except (KeyError, TypeError, ValueError):
            return None

    def _finished(self, block: Block, result: BlockResult) -> tuple[Block, BlockResult]:
        self.done += 1
        if self.progress is not None:
            self.progress(self.done, self.total)
        return block, result


class _Looks:
    """The sequential rule's looks at every policy, each policy going on to its next look
    as soon as its own blocks are in (whatever the others' state): a policy's verdict
    depends on its own blocks alone, so the order the blocks finish in changes nothing."""

    def __init__(self, domains: Sequence[Domain], rule: SequentialRule, block_size: int, make):
        self.domains, self.rule, self.make = domains, rule, make
        self.bounds = _block_bounds(rule.schedule, block_size)
        self.results: list[dict[int, BlockResult]] = [{} for _ in domains]
        self.target = [rule.schedule[0] if self.bounds else 0 for _ in domains]
        self.policy: dict[Block, int] = {}

    def first(self) -> list[Block]:
        """The blocks of every policy's first look."""
        return [b for k in range(len(self.domains)) for b in self._blocks(k)]

    def add(self, block: Block, result: BlockResult) -> list[Block]:
        """Record a finished block; the blocks of its policy's next look when this one is
        complete and leaves the policy undecided."""
        k = self.policy.pop(block)
        self.results[k][block.index] = result
        if len(self.results[k]) < self._count(self.target[k]):
            return []
        merged = self.merged(k)
        nxt = self.rule.next_look(merged.count)
        if self.rule.decide(merged.converged, merged.count) != "undecided" or nxt is None:
            return []
        self.target[k] = nxt
        return self._blocks(k)

    def merged(self, k: int) -> BlockResult:
        """Policy k's counts over its blocks so far."""
        return _merge([self.results[k][b] for b in sorted(self.results[k])])

    def _count(self, target: int) -> int:
        return sum(stop <= target for _, stop in self.bounds)

    def _blocks(self, k: int) -> list[Block]:
        have, blocks = len(self.results[k]), []
        for b in range(have, self._count(self.target[k])):
            start, stop = self.bounds[b]
            block = self.make(self.domains[k], b, stop - start)
            self.policy[block] = k
            blocks.append(block)
        return blocks


def verify_domains(
    bot: Ballbot,
    domains: Sequence[Domain],
    *,
    samples: int | None = None,
    max_samples: int = 2000,
    seed: int = 0,
    confidence: float = 0.95,
    min_rate: float = 0.95,
    lean: tuple[float, float] | None = DEFAULT_LEAN,
    options: ExecutionOptions | None = None,
    engine: Engine | None = None,
    cache: ResultStore | None = None,
    progress: Progress | None = None,
    block_size: int = BLOCK_SIZE,
) -> list[ConvergenceCheck]:
    """The Monte Carlo check of every domain, with exact bounds and a verdict each.

    Parameters
    ----------
    samples : int or None
        Samples per policy; None: the sequential rule
        (:class:`~ballbotnav.execution.statistics.SequentialRule`) draws up to
        ``max_samples`` until the policy is verified or refuted at ``confidence`` overall.
    seed : int
        Block ``k`` of policy ``p`` draws from a stream seeded from ``(seed, p's id, k)``.
    confidence, min_rate : float
        A policy is ``verified`` when its lower bound is at least ``min_rate``.
    lean : (deg, deg/s) or None
        Half-widths of the uniform lean and lean-rate box per axis; None: upright.
    engine : Engine, optional
        Where the blocks run (default in this process). Each policy's next look is
        submitted as soon as its own look is complete.
    cache : ResultStore, optional
        Blocks already computed are read from it; new ones stored in it.
    progress : callable, optional
        ``progress(done, total)`` after each block.
    block_size : int
        Samples per task (part of what decides a result: blocks draw their own streams).

    Returns
    -------
    list of ConvergenceCheck
        One per domain, in order. The result is the same for any engine, any number of
        workers and with or without a cache.
    """
    if samples is None:
        rule = SequentialRule(confidence=confidence, min_rate=min_rate, max_samples=max_samples)
    else:
        rule = SequentialRule.fixed(samples, confidence, min_rate)
    lean_rad = None if lean is None else (math.radians(lean[0]), math.radians(lean[1]))
    settings = (seed, lean_rad, bot.params, options or DEFAULT_OPTIONS)
    looks = _Looks(domains, rule, block_size, lambda d, b, n: Block(d, b, n, *settings))
    runner = _Runner(engine or InProcessEngine(), cache, progress)
    runner.submit(looks.first())
    for block, result in runner.completed():
        runner.submit(looks.add(block, result))
    return [
        ConvergenceCheck.from_counts(d.id, looks.merged(k), level=rule.level, min_rate=min_rate)
        for k, d in enumerate(domains)
    ]


@dataclass(frozen=True)
class SequenceCertificate:
    """A lower bound ``lower`` on the probability that every policy of ``path`` converges
    from its domain, holding with probability ``confidence``
    (:func:`~ballbotnav.execution.statistics.sequence_certificate`)."""

    path: tuple[str, ...]
    lower: float
    confidence: float

    def to_document(self) -> dict[str, Any]:
        """The ``certificate`` entry of ``check.json`` and ``plan.json``."""
        return {
            "path": list(self.path),
            "lower": self.lower,
            "confidence": self.confidence,
            "method": "union bound over the policies' Clopper-Pearson lower bounds",
        }


def certify_sequence(
    path: Sequence[str], checks: Mapping[str, ConvergenceCheck], confidence: float
) -> SequenceCertificate:
    """The certificate of ``path`` from the checks of its policies (each must be in
    ``checks``); ``confidence`` is the one the checks were run at."""
    counts = [(checks[p].converged, checks[p].samples, checks[p].level) for p in path]
    return SequenceCertificate(tuple(path), sequence_certificate(counts), confidence)
