"""Speed of the main job: ``ballbotnav simulate`` on the paper scenario (figures included) and
the Monte Carlo check of every kept paper policy.

Targets (issue 4): simulate under 10 s wall, the Monte Carlo check at 200 samples under 60 s.
The machine is shared, so each timing is also given against a baseline measured in the same
run: the model alone stepping the same number of states open loop (``Ballbot.step``), which
is the floor any simulation of this length must pay.

Run: ``python benchmarks/bench_simulate.py [SAMPLES]``.
"""

from __future__ import annotations

import json
import logging
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.control.policy import PolicyPlanner
from ballbotnav.dynamics.model import Ballbot
from ballbotnav.execution.convergence import check_convergence
from ballbotnav.io.files import data_path
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.plan import plan_navigation


def _open_loop_seconds(bot: Ballbot, states: int, steps: int) -> float:
    """Wall time of the bare model stepping ``states`` robots ``steps`` times in one call."""
    q, qd = np.zeros((states, 4)), np.zeros((states, 4))
    bot.step(q[:1], qd[:1], np.zeros(2))  # compile
    start = time.perf_counter()
    bot.step(q, qd, np.zeros(2), steps=steps)
    return time.perf_counter() - start


def main() -> None:
    samples = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    logging.disable(logging.WARNING)
    paper, policies = (
        str(data_path("maps", "paper.yaml")),
        str(data_path("maps", "paper-policies.yaml")),
    )
    scenario = load_scenario(paper, policies)
    bot = Ballbot(scenario.robot)
    CliRunner().invoke(cli, ["simulate", "-o", tempfile.mkdtemp(), "-q", "--no-plots"])  # warm up

    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        result = CliRunner().invoke(cli, ["simulate", "-o", out, "-q"])
        wall = time.perf_counter() - start
        summary = (Path(out) / "summary.json").read_text()
    steps = json.loads(summary)["steps"]
    floor = _open_loop_seconds(bot, 1, steps)
    print(
        f"simulate (paper, with figures): {wall:6.2f} s wall, exit {result.exit_code}, "
        f"{steps} steps; target 10 s -> {wall / 10:.2f} of budget; "
        f"{wall / floor:.0f}x the bare model's {floor:.3f} s"
    )

    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    # Seeded like the CLI: a stream per policy, by its index in the file.
    kept = [
        (i, d)
        for i, (d, s) in enumerate(zip(plan.domains, plan.screening, strict=True))
        if not s.removed
    ]
    planner = PolicyPlanner(bot)
    start = time.perf_counter()
    checks = [
        check_convergence(bot, domain, samples, np.random.default_rng([0, index]), planner=planner)
        for index, domain in kept
    ]
    wall = time.perf_counter() - start
    rates = [c.rate for c in checks]
    # Baseline: the bare model stepping every batch for as long as its slowest converged run.
    longest = [round((c.worst_time or 0.0) / bot.params.control_dt) for c in checks]
    floor = sum(_open_loop_seconds(bot, samples, max(n, 1)) for n in longest)
    print(
        f"monte carlo ({len(kept)} policies x {samples} samples): {wall:6.2f} s wall; "
        f"target 60 s -> {wall / 60:.2f} of budget; min rate {min(rates):.3f}; "
        f"{wall / floor:.0f}x the bare model stepping the same states"
    )


if __name__ == "__main__":
    main()
