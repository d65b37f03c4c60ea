"""Robustness under random pushes (issue 5): the paper scenario, each run pushed once with a
seeded random force of 10-40 N for 0.5 s at a random time and direction, all runs as one
batch of the hybrid executor with replanning. Prints the share that reach the goal (target
>= 95 %), collisions and falls, and the wall time against the same batch unpushed.

Run: ``python benchmarks/bench_pushes.py [RUNS] [SEED]``.
"""

from __future__ import annotations

import logging
import sys
import time

import numpy as np

from ballbotnav.dynamics.model import upright_states
from ballbotnav.execution.disturbances import random_pushes
from ballbotnav.execution.simulation import execute_plan
from ballbotnav.io.files import data_path
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.plan import plan_navigation


def run_batch(runs: int, seed: int, *, pushed: bool = True) -> tuple[np.ndarray, float]:
    """Outcomes (runs,) of the pushed paper scenario and the wall time of the batch."""
    scenario = load_scenario(
        data_path("maps", "paper.yaml"), data_path("maps", "paper-policies.yaml")
    )
    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    rng = np.random.default_rng(seed)
    pushes = [
        random_pushes(1, (10.0, 40.0), (1.0, 40.0), rng) if pushed else [] for _ in range(runs)
    ]
    start = np.repeat(upright_states(scenario.map.start_state, scenario.robot.ball_radius), runs, 0)
    began = time.perf_counter()
    result = execute_plan(scenario, plan, start, pushes=pushes)
    return result.outcome, time.perf_counter() - began


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 100
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    logging.disable(logging.WARNING)
    baseline, base_wall = run_batch(runs, seed, pushed=False)
    outcome, wall = run_batch(runs, seed)
    counts = {k.label: int((outcome == k).sum()) for k in sorted(set(outcome))}
    print(
        f"{runs} pushed runs (seed {seed}): reached {counts.get('reached', 0) / runs:.0%}, "
        f"collisions {counts.get('collision', 0)}, falls {counts.get('fell', 0)}; {counts}"
    )
    unpushed = {k.label: int((baseline == k).sum()) for k in sorted(set(baseline))}
    print(f"unpushed batch: {unpushed}")
    print(f"wall {wall:.1f} s, {wall / base_wall:.2f}x the unpushed batch ({base_wall:.1f} s)")


if __name__ == "__main__":
    main()
