"""The end-to-end check of a placement: whole navigations from the start, by Monte Carlo.

Each run is what ``simulate`` does, from the start state perturbed within the entry lean box
(the body's lean and lean rate drawn uniformly per axis, the ball where the start says), with
the scenario's sensor noise and disturbances when it has any, by the same executor with the
same replanning. A run *succeeds* when it ends ``reached``. The check draws blocks of runs
on an engine (:mod:`ballbotnav.execution.montecarlo`: in-process, a Dask cluster, with the
result cache) and decides by the sequential rule of the per-policy check
(:class:`~ballbotnav.execution.statistics.SequentialRule`: exact Clopper-Pearson bounds with a
Bonferroni split over a fixed schedule of looks): ``verified`` when the lower bound on the
probability of reaching the goal is at least the target, ``refuted`` when the upper bound is
below it, else ``undecided``. This is the figure that says what a user can expect of the
whole placement; the union bound over the per-policy checks
(:class:`~ballbotnav.execution.convergence.SequenceCertificate`) is only a secondary one.

A block of runs is a pure function of its fields: its stream is seeded from the seed, the
``sequence`` purpose and the block's index, so the result is the same on any engine and any
number of workers.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ballbotnav.dynamics.model import upright_states
from ballbotnav.execution.check_settings import DEFAULT_LEAN, DEFAULT_TARGET
from ballbotnav.execution.disturbances import Disturbances
from ballbotnav.execution.executor import ExecutionOptions
from ballbotnav.execution.montecarlo import Engine, InProcessEngine, ResultStore
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.statistics import SequentialRule, clopper_pearson, verdict
from ballbotnav.planning.plan import Plan
from ballbotnav.planning.tour import plan_tour

__all__ = [
    "DEFAULT_TARGET",
    "SEQUENCE_RUNS",
    "NavigationBlock",
    "SequenceCheck",
    "check_sequence",
    "run_navigation_block",
]


SEQUENCE_RUNS = (25, 200)
"""The sequential rule's first look and most runs: 50 runs that all reach the goal verify
0.9 at 95 % confidence (the schedule 25, 50, 100, 200, four looks)."""

_BLOCK = 25
"""Runs per task: one executor batch."""

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class SequenceCheck:
    """The end-to-end check's result: ``reached`` of ``runs`` whole navigations reached the
    goal; exact one-sided bounds ``lower``, ``upper`` on that probability at confidence
    ``level`` (per look, for ``confidence`` overall); the ``verdict`` against ``target``;
    the other runs by outcome (``failures``)."""

    runs: int
    reached: int
    lower: float
    upper: float
    verdict: str
    target: float
    confidence: float
    level: float
    failures: dict[str, int]

    def to_document(self) -> dict[str, Any]:
        """The ``sequence`` entry of ``check.json``."""
        return {
            "runs": self.runs,
            "reached": self.reached,
            "lower": self.lower,
            "upper": self.upper,
            "verdict": self.verdict,
            "target": self.target,
            "confidence": self.confidence,
            "failures": dict(sorted(self.failures.items())),
        }

    def text(self) -> str:
        """The check in one line."""
        failed = ", ".join(f"{n} {k}" for k, n in sorted(self.failures.items()))
        return (
            f"end to end: {self.reached} of {self.runs} runs reached the goal"
            + (f" ({failed})" if failed else "")
            + f"; P(reach) in [{self.lower:.3f}, {self.upper:.3f}] at {self.confidence:g}: "
            f"{self.verdict} against {self.target:g}"
        )


@dataclass(frozen=True, eq=False)
class NavigationBlock:
    """One task: ``count`` whole navigations of ``scenario``, block ``index`` of the runs.

    ``lean`` (rad, rad/s) is the half-width box of the start's body lean and lean rate (None:
    upright); ``disturbances`` the scenario's; ``options`` the executor's limits.
    """

    scenario: Scenario
    index: int
    count: int
    seed: int
    lean: tuple[float, float] | None
    disturbances: Disturbances
    options: ExecutionOptions

    def rng(self) -> np.random.Generator:
        """The block's own stream, seeded from ``(seed, "sequence", block index)``."""
        purpose = int.from_bytes(hashlib.sha256(b"sequence").digest()[:8], "little")
        return np.random.default_rng([self.seed % 2**64, purpose, self.index])

    def key_fields(self) -> dict[str, Any]:
        """Everything that decides the block's result (for the cache key)."""
        world = self.scenario.map
        return {
            "map": _map_fields(world),
            "policies": [vars(p) for p in self.scenario.policies],
            "robot": self.scenario.robot,
            "block": [self.index, self.count],
            "seed": self.seed,
            "lean": None if self.lean is None else list(self.lean),
            "disturbances": self.disturbances,
            "options": self.options,
        }


def _map_fields(world: Any) -> dict[str, Any]:
    """What decides a navigation in a map: its geometry, start, waypoints and goal."""
    fields: dict[str, Any] = {
        "bounds": list(world.bounds),
        "start": world.start_state.tolist(),
        "goal": [*world.goal_position.tolist(), world.goal_tolerance],
        "robot_radius": world.robot_radius,
        **(
            {"waypoints": [[*w.position, w.stop] for w in world.waypoints]}
            if world.waypoints
            else {}
        ),
        "obstacles": [
            [o.id, o.kind, o.core.wkt, o.inflation, list(o.velocity)] for o in world.obstacles
        ],
    }
    if world.occupancy is not None:
        cells = np.ascontiguousarray(world.occupancy.blocked)
        fields["grid"] = [
            hashlib.sha256(cells.tobytes()).hexdigest(),
            list(cells.shape),
            world.occupancy.transform.resolution,
            list(world.occupancy.transform.origin),
            world.occupancy.transform.yaw,
        ]
    return fields


@functools.lru_cache(maxsize=4)
def _plan(scenario: Scenario) -> Plan:
    """One plan per scenario and process (a worker reuses it across its blocks)."""
    return plan_tour(scenario.map, scenario.policies, scenario.robot)


def run_navigation_block(block: NavigationBlock) -> dict[str, int]:
    """Run one block of whole navigations (a task): the count of each outcome."""
    from ballbotnav.execution.simulation import navigate

    rng = block.rng()
    world, robot = block.scenario.map, block.scenario.robot
    starts = upright_states(np.repeat(world.start_state[None], block.count, 0), robot.ball_radius)
    if block.lean is not None:
        lean, rate = block.lean
        phi = rng.uniform(-lean, lean, size=(block.count, 2))
        phi_rate = rng.uniform(-rate, rate, size=(block.count, 2))
        # The ball stays where the start says: theta takes up the lean (x = r (theta + phi)).
        starts[:, 2:4], starts[:, 0:2] = phi, starts[:, 0:2] - phi
        starts[:, 6:8], starts[:, 4:6] = phi_rate, starts[:, 4:6] - phi_rate
    seed = int(rng.integers(2**32))
    outcomes = navigate(
        block.scenario, _plan(block.scenario), starts, block.disturbances, seed, block.options
    )
    return dict(Counter(str(o) for o in outcomes))


def check_sequence(
    scenario: Scenario,
    *,
    target: float = DEFAULT_TARGET,
    confidence: float = 0.95,
    runs: tuple[int, int] = SEQUENCE_RUNS,
    seed: int = 0,
    lean: tuple[float, float] | None = DEFAULT_LEAN,
    disturbances: Disturbances | None = None,
    options: ExecutionOptions | None = None,
    engine: Engine | None = None,
    cache: ResultStore | None = None,
    progress: Progress | None = None,
) -> SequenceCheck:
    """The end-to-end check of a scenario's plan (see the module notes).

    Parameters
    ----------
    target : float
        The probability of reaching the goal ``verified`` asks for (a lower bound at least
        this); ``refuted`` when the upper bound is below it.
    runs : (int, int)
        The sequential rule's first look and most runs (looks at first, 2 first, ... ).
    lean : (deg, deg/s) or None
        Half-widths of the start's body lean and lean rate box per axis; None: upright.
    disturbances : Disturbances, optional
        Pushes, sensor noise and model error of every run (default: the scenario's).

    Returns
    -------
    SequenceCheck
        The same for any engine, any number of workers and with or without a cache.
    """
    first, most = runs
    rule = SequentialRule(confidence=confidence, min_rate=target, max_samples=most, first=first)
    lean_rad = None if lean is None else (math.radians(lean[0]), math.radians(lean[1]))
    options = options or ExecutionOptions()
    disturbances = scenario.disturbances if disturbances is None else disturbances
    engine = engine or InProcessEngine()
    counts: Counter[str] = Counter()
    done = 0
    for look in rule.schedule:
        blocks = [
            NavigationBlock(
                scenario, k, min(_BLOCK, look - k * _BLOCK), seed, lean_rad, disturbances, options
            )
            for k in range(done // _BLOCK, math.ceil(look / _BLOCK))
        ]
        for result in _run(engine, cache, blocks):
            counts.update(result)
            if progress is not None:
                progress(sum(counts.values()), most)
        done = look
        if rule.decide(counts["reached"], done) != "undecided":
            break
    reached = counts.pop("reached", 0)
    lower, upper = (float(b) for b in clopper_pearson(reached, done, rule.level))
    return SequenceCheck(
        runs=done,
        reached=reached,
        lower=lower,
        upper=upper,
        verdict=verdict(lower, upper, target),
        target=target,
        confidence=confidence,
        level=rule.level,
        failures=dict(counts),
    )


def _run(engine: Engine, cache: ResultStore | None, blocks: list[NavigationBlock]):
    """Each block's outcome counts: from the cache where it holds them, else run."""
    todo, keys = [], {}
    for block in blocks:
        key = None if cache is None else cache.key("navigation-block", block.key_fields())
        cached = None if key is None else cache.get(key)
        if isinstance(cached, dict) and all(isinstance(v, int) for v in cached.values()):
            yield cached
            continue
        keys[block] = key
        todo.append(block)
    if not todo:
        return
    engine.submit(run_navigation_block, todo)
    for block, result in engine.completed():
        if cache is not None:
            cache.put(keys[block], result)
        yield result
