"""Speed of the main job (issue 11): ``simulate`` on the paper scenario in-process against
MuJoCo stepping the same robot from a Python loop, the whole ``simulate --no-plots`` command,
and the Monte Carlo check of every kept paper policy.

Targets: simulate in-process at most 4x MuJoCo's time for the same number of control steps
(MuJoCo's ``mj_step`` from a Python loop that sets the drive torque each step, the least a
Python-driven simulation of this robot pays); ``python -m ballbotnav simulate --no-plots``
under 2 s wall; the Monte Carlo check (25 policies x 200 samples) under 8 s. Everything is
measured in this one run (best of a few repetitions for the short ones). The machine is
shared, so each time is given as wall and CPU time (this process's, or the command's); the
ratio against MuJoCo uses CPU time, which other users' load does not inflate. Nothing here
is asserted.

Run: ``python benchmarks/bench_simulate.py [SAMPLES]``.
"""

from __future__ import annotations

import logging
import resource
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

from ballbotnav.control.policy import PolicyPlanner
from ballbotnav.dynamics.model import Ballbot
from ballbotnav.execution.convergence import check_convergence
from ballbotnav.execution.simulation import simulate
from ballbotnav.io.files import data_path
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.plan import plan_navigation
from ballbotnav.testing.mujoco_model import BALL, BODY, drive_torque, mjcf

_REPEAT = 3


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _best(run, repeat: int = _REPEAT, cpu=time.process_time) -> tuple[float, float]:
    """Shortest wall and CPU times [s] of ``repeat`` calls of ``run()``."""
    times = []
    for _ in range(repeat):
        wall, used = time.perf_counter(), cpu()
        run()
        times.append((time.perf_counter() - wall, cpu() - used))
    return min(t[0] for t in times), min(t[1] for t in times)


class _TimedPlanner:
    """A :class:`PolicyPlanner` that adds up the CPU time its ``plan`` calls take (planning
    the activations: the duration search and the Eq. 11 fit)."""

    def __init__(self, planner: PolicyPlanner) -> None:
        self.inner, self.seconds = planner, 0.0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def plan(self, *args: Any, **kwargs: Any) -> Any:
        used = time.process_time()
        try:
            return self.inner.plan(*args, **kwargs)
        finally:
            self.seconds += time.process_time() - used


def _mujoco_seconds(params, steps: int) -> tuple[float, float]:
    """Wall time of MuJoCo stepping the robot ``steps`` control steps from a Python loop,
    setting the drive torque pair each step."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(mjcf(params, params.control_dt, yaw="held"))
    data = mujoco.MjData(model)
    ball, body = model.body(BALL).id, model.body(BODY).id
    torque = drive_torque(np.array([0.01, -0.01]), 0.0)

    def run() -> None:
        mujoco.mj_resetData(model, data)
        for _ in range(steps):
            data.xfrc_applied[ball, 3:] = torque
            data.xfrc_applied[body, 3:] = -torque
            mujoco.mj_step(model, data)

    return _best(run)


def _cli_seconds() -> tuple[float, float]:
    """Wall and CPU time of the whole ``python -m ballbotnav simulate --no-plots`` command."""
    with tempfile.TemporaryDirectory() as out:
        command = [sys.executable, "-m", "ballbotnav", "simulate", "-o", out, "-q", "--no-plots"]
        subprocess.run(command, check=True)  # warm the compiled caches
        return _best(lambda: subprocess.run(command, check=True), cpu=_children_cpu)


def main() -> None:
    samples = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    logging.disable(logging.WARNING)
    scenario = load_scenario(
        data_path("maps", "paper.yaml"), data_path("maps", "paper-policies.yaml")
    )
    sim = simulate(scenario)  # compile
    steps = int(sim.execution.steps[0])
    ours = _best(lambda: simulate(scenario))
    theirs = _mujoco_seconds(scenario.robot, steps)
    print(
        f"simulate (paper, in-process, recording), {steps} steps: {ours[0]:.3f} s wall, "
        f"{ours[1]:.3f} s CPU; MuJoCo from a Python loop {theirs[0]:.3f} s wall, "
        f"{theirs[1]:.3f} s CPU -> {ours[1] / theirs[1]:.2f}x its CPU time (target <= 4x)"
    )
    cli = _cli_seconds()
    print(
        f"python -m ballbotnav simulate --no-plots: {cli[0]:.2f} s wall, {cli[1]:.2f} s CPU "
        "(target < 2 s)"
    )

    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    # Seeded like the CLI: a stream per policy, by its index in the file.
    kept = [
        (i, d)
        for i, (d, s) in enumerate(zip(plan.domains, plan.screening, strict=True))
        if not s.removed
    ]
    bot = Ballbot(scenario.robot)
    planner = _TimedPlanner(PolicyPlanner(bot))
    start, used = time.perf_counter(), time.process_time()
    checks = [
        check_convergence(bot, domain, samples, np.random.default_rng([0, index]), planner=planner)
        for index, domain in kept
    ]
    wall, used = time.perf_counter() - start, time.process_time() - used
    rates = [c.rate for c in checks]
    print(
        f"monte carlo ({len(kept)} policies x {samples} samples): {wall:.2f} s wall, "
        f"{used:.2f} s CPU (target < 8 s); min rate {min(rates):.3f}; planning the "
        f"activations {planner.seconds:.2f} s CPU of it"
    )


if __name__ == "__main__":
    main()
