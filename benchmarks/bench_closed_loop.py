"""Speed of the closed loop (3D model + controllers) beside MuJoCo's ``mj_step``, same robot.

Steps :func:`ballbotnav.control.controllers.run_closed_loop` (PD tracking, PID balancing, RK4 at the
control step) for batches of 1, 100 and 10 000 robots, each tracking a rest-to-rest Bezier
trajectory with its optimal shape gain (Eq. 11), and MuJoCo's ``mj_step`` on the robot of
:func:`ballbotnav.testing.mujoco_model.mjcf` (one ball-floor contact) at the control step and at
1 ms, with MuJoCo's default integrator (Euler), ``implicitfast`` and RK4. Both run on one thread;
the rates are in state-steps per second (robots times steps, per second of wall time), best of
three, numba compilation excluded. MuJoCo steps one state at a time, so its rate does not
depend on the batch size; it is stepped in C (``mj_step(..., nstep=n)``), with no Python
between steps.

Targets (issue 2, Sec. 7), against the faster of MuJoCo's Euler and implicitfast: batch 10 000
at least 10 times MuJoCo's rate, batch 1 at least a third of it.

Run: ``python benchmarks/bench_closed_loop.py`` (about half a minute).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import mujoco
import numpy as np

from ballbotnav.control.controllers import ClosedLoopState, Reference, run_closed_loop
from ballbotnav.control.policy import PolicyPlanner, goal_boundary
from ballbotnav.dynamics.model import Ballbot, RobotParams
from ballbotnav.testing.mujoco_model import mjcf, mujoco_state

BATCHES = (1, 100, 10_000)
STATE_STEPS = 1_500_000  # per timing of the closed loop
MUJOCO_STEPS = {"Euler": 200_000, "implicitfast": 200_000, "RK4": 50_000}
REPEATS = 3
N_REFERENCES = 16  # distinct trajectories, cycled over the batch


def references(bot: Ballbot) -> Reference:
    """Rest-to-rest references from the origin to goals 2 to 5 m away in all directions."""
    k = np.arange(N_REFERENCES)
    angle, distance = 2 * math.pi * k / N_REFERENCES, 2.0 + 3.0 * (k % 4) / 3
    goals = distance[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    start = ClosedLoopState.at_rest(np.zeros((N_REFERENCES, 4)))
    ref, feasible = PolicyPlanner(bot).plan(start.y, goal_boundary(goals, [0.0, 0.0]), 0.0)
    assert feasible.all()
    return ref


def tiled(ref: Reference, batch: int) -> Reference:
    """The first ``batch`` references of ``ref`` repeated cyclically."""
    rows = np.arange(batch) % len(ref.duration)
    return Reference(
        *(
            np.ascontiguousarray(a[rows])
            for a in (ref.coefficients, ref.duration, ref.start, ref.gain)
        )
    )


def closed_loop_run(bot: Ballbot, ref: Reference, batch: int) -> tuple[Callable[[], None], int]:
    """A timed run of the closed loop on ``batch`` robots and its number of state-steps.

    Each call of the run steps episodes from rest along the references (at most their
    duration, fewer steps for large batches to keep the total at STATE_STEPS), as a user steps
    them.
    """
    dt = bot.params.control_dt
    refs = tiled(ref, batch)
    episode = min(round(ref.duration.max() / dt), math.ceil(STATE_STEPS / batch))
    calls = math.ceil(STATE_STEPS / (batch * episode))
    run_closed_loop(bot, ClosedLoopState.at_rest(np.zeros((batch, 4))), refs, 2)  # compile

    def run() -> None:
        for _ in range(calls):
            run_closed_loop(bot, ClosedLoopState.at_rest(np.zeros((batch, 4))), refs, episode)

    return run, batch * episode * calls


def mujoco_run(
    params: RobotParams, timestep: float, integrator: str
) -> tuple[Callable[[], None], int]:
    """A timed run of ``mj_step`` on the robot upright at rest, balanced on its ball, and its
    number of steps."""
    model = mujoco.MjModel.from_xml_string(mjcf(params, timestep, integrator=integrator))
    data = mujoco.MjData(model)
    qpos, qvel = mujoco_state(np.zeros(4), np.zeros(4), params)
    n = MUJOCO_STEPS[integrator]

    def run() -> None:
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_step(model, data, nstep=n)
        assert data.ncon == 1, "the ball should stay on the floor"

    return run, n


def rates(runs: dict[str, tuple[Callable[[], None], int]]) -> dict[str, float]:
    """Steps per second of each run, best of REPEATS. The runs take turns, so that a change in
    the machine's load (it may be shared) affects them alike and their ratios little."""
    best = dict.fromkeys(runs, math.inf)
    for _ in range(REPEATS):
        for name, (run, _) in runs.items():
            start = time.perf_counter()
            run()
            best[name] = min(best[name], time.perf_counter() - start)
    return {name: steps / best[name] for name, (_, steps) in runs.items()}


def main() -> None:
    params = RobotParams.default()
    bot = Ballbot(params)
    dt = params.control_dt
    ref = references(bot)
    runs = {f"batch {batch}": closed_loop_run(bot, ref, batch) for batch in BATCHES}
    columns = [(integrator, timestep) for integrator in MUJOCO_STEPS for timestep in (dt, 1e-3)]
    names = [f"{integrator} {timestep * 1e3:g} ms" for integrator, timestep in columns]
    for name, (integrator, timestep) in zip(names, columns, strict=True):
        runs[name] = mujoco_run(params, timestep, integrator)
    measured = rates(runs)

    print(f"ballbotnav closed loop, RK4 at the control step {dt * 1e3:g} ms (one thread)")
    for batch in BATCHES:
        print(f"  batch {batch:>6}: {measured[f'batch {batch}']:12,.0f} state-steps/s")
    print("MuJoCo mj_step, same robot (one thread)")
    for name in names:
        print(f"  {name:>18}: {measured[name]:12,.0f} steps/s")
    print("Ratio closed loop / MuJoCo")
    print("  batch " + "".join(f"{name:>18}" for name in names))
    for batch in BATCHES:
        loop = measured[f"batch {batch}"]
        print(f"  {batch:>5} " + "".join(f"{loop / measured[name]:18.2f}" for name in names))

    fastest = max(measured[n] for n, (i, _) in zip(names, columns, strict=True) if i != "RK4")
    for batch, target in ((10_000, 10.0), (1, 1 / 3)):
        ratio = measured[f"batch {batch}"] / fastest
        verdict = "met" if ratio >= target else "MISSED"
        print(
            f"Target batch {batch}: >= {target:.3g} x the faster of MuJoCo's Euler and "
            f"implicitfast: {ratio:.2f} x, {verdict}"
        )


if __name__ == "__main__":
    main()
