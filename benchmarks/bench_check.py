"""Speed of the verification: ``ballbotnav check-domains --samples auto`` on the paper placement,
in-process and on a LocalCluster of 2 workers, with the samples drawn per policy.

Target (issue 10): under 60 s in-process on this machine. The machine is shared, so the times
are also given against a baseline measured in the same run: the executor alone running one
batch of 100 upright samples of one policy (``check_convergence``), scaled to the samples the
check drew. No cache is read or written.

Run: ``python benchmarks/bench_check.py [--no-cluster]``.
"""

from __future__ import annotations

import json
import logging
import sys
import time

import numpy as np
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.control.policy import PolicyPlanner
from ballbotnav.dynamics.model import Ballbot
from ballbotnav.execution.convergence import check_convergence
from ballbotnav.io.files import data_path
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.plan import plan_navigation

_BASELINE_SAMPLES = 100


def _check(files: list[str], *extra: str) -> tuple[float, dict]:
    args = ["check-domains", *files, "--samples", "auto", "--json", "--no-cache", *extra]
    start = time.perf_counter()
    result = CliRunner().invoke(cli, args)
    wall = time.perf_counter() - start
    return wall, json.loads(result.stdout)


def _baseline(files: list[str]) -> float:
    """Seconds per sample of the executor alone on one batch of the first kept policy."""
    scenario = load_scenario(*files)
    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    domain = plan.sequence[0]
    bot = Ballbot(scenario.robot)
    planner = PolicyPlanner(bot)
    check_convergence(bot, domain, 2, np.random.default_rng(0), planner=planner)  # warm up
    start = time.perf_counter()
    check_convergence(bot, domain, _BASELINE_SAMPLES, np.random.default_rng(1), planner=planner)
    return (time.perf_counter() - start) / _BASELINE_SAMPLES


def _report(label: str, wall: float, document: dict, per_sample: float) -> None:
    kept = [d for d in document["domains"] if d["mc"] is not None]
    drawn = [d["mc"]["samples"] for d in kept]
    verdicts = {
        v: sum(d["mc"]["verdict"] == v for d in kept) for v in ("verified", "refuted", "undecided")
    }
    floor = per_sample * sum(drawn)
    print(
        f"{label}: {wall:.1f} s for {len(kept)} policies, {sum(drawn)} samples "
        f"(per policy {min(drawn)}-{max(drawn)}, median {int(np.median(drawn))}); "
        f"{wall / floor:.2f}x the baseline's {floor:.1f} s; verdicts {verdicts}; "
        f"certificate {document['certificate'] and round(document['certificate']['lower'], 3)}"
    )


def main() -> None:
    logging.disable(logging.WARNING)
    files = [str(data_path("maps", "paper.yaml")), str(data_path("maps", "paper-policies.yaml"))]
    per_sample = _baseline(files)
    print(f"baseline: {per_sample * 1e3:.1f} ms a sample (one batch of {_BASELINE_SAMPLES})")
    wall, document = _check(files)
    _report("in-process", wall, document, per_sample)
    if "--no-cluster" not in sys.argv:
        wall2, document2 = _check(files, "--workers", "2")
        _report("2 workers ", wall2, document2, per_sample)
        same = [d["mc"] for d in document["domains"]] == [d["mc"] for d in document2["domains"]]
        print(f"2 workers / in-process: {wall2 / wall:.2f}; identical results: {same}")


if __name__ == "__main__":
    main()
