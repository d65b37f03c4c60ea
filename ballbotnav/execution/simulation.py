"""The main job: plan a policy sequence for a scenario and execute it on the 3D ballbot.

:func:`simulate` runs the planner (:func:`~ballbotnav.planning.plan.plan_navigation`) and the
hybrid executor (:func:`~ballbotnav.execution.executor.execute`) for one robot;
:func:`trajectory_table` and :func:`summary_document` turn the result into the
``trajectory.csv`` and ``summary.json`` outputs (``schemas/summary.schema.json``).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ballbotnav.dynamics.model import Ballbot, external_state, upright_states
from ballbotnav.dynamics.params import RobotParams
from ballbotnav.execution.disturbances import (
    Disturbances,
    Push,
    SensorNoise,
    Stream,
    stream,
)
from ballbotnav.execution.executor import Execution, ExecutionOptions, Progress, execute
from ballbotnav.execution.modes import Outcome
from ballbotnav.execution.replanning import GraphReplanner
from ballbotnav.execution.scenario import Scenario
from ballbotnav.planning.plan import Plan
from ballbotnav.planning.tour import plan_tour

__all__ = [
    "CSV_RATE",
    "SLOWEST_RUN",
    "TRAJECTORY_COLUMNS",
    "Simulation",
    "csv_every",
    "execute_plan",
    "navigate",
    "navigation_options",
    "push_horizon",
    "simulate",
    "summary_document",
    "trajectory_table",
]

log = logging.getLogger(__name__)

TRAJECTORY_COLUMNS = (
    "t",
    "x",
    "y",
    "vx",
    "vy",
    "theta_x",
    "theta_y",
    "phi_x",
    "phi_y",
    "dtheta_x",
    "dtheta_y",
    "dphi_x",
    "dphi_y",
    "tau_x",
    "tau_y",
    "phi_x_des",
    "phi_y_des",
    "policy",
    "x_des",
    "y_des",
    "vx_des",
    "vy_des",
)


CSV_RATE = 50.0
"""Rows per simulated second [Hz] ``trajectory.csv`` keeps by default: every 10th step at
500 Hz (every step made 21.6 MB for a 104 s run), the final state always."""


def csv_every(rate: float | None, control_rate: float) -> int:
    """The steps between two rows of ``trajectory.csv`` for ``rate`` rows per second (None:
    every step) at ``control_rate`` [Hz]: the nearest whole number, at least 1."""
    if rate is None:
        return 1
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"a CSV rate must be a finite number > 0, got {rate!r}")
    return max(1, round(control_rate / rate))


@dataclass(frozen=True, eq=False)
class Simulation:
    """A planned and executed scenario: the plan, the execution (None without a plan), the
    limits and look-ahead it ran with, and the disturbances (``plant``: the simulated robot's
    parameters), drawn from ``seed``; ``wall_time`` [s] of planning and executing it."""

    scenario: Scenario
    plan: Plan
    execution: Execution | None
    options: ExecutionOptions = field(default_factory=ExecutionOptions)
    pushes: tuple[Push, ...] = ()
    sensor_noise: SensorNoise | None = None
    plant: RobotParams | None = None
    model_error: float = 0.0
    seed: int = 0
    wall_time: float = 0.0

    @property
    def outcome(self) -> Outcome:
        """How the run ended: :class:`~ballbotnav.execution.modes.Outcome` ``REACHED``,
        ``TIMEOUT``, ``FELL``, ``COLLISION``, ``LOST``, ``DIVERGED``, or ``NO_PLAN`` (its
        ``label`` is ``summary.json``'s ``outcome``)."""
        return Outcome.NO_PLAN if self.execution is None else self.execution.outcome[0]

    @property
    def robot(self) -> RobotParams:
        return self.scenario.robot

    @property
    def final_state(self) -> np.ndarray:
        """The ball's state ``(x, y, vx, vy)`` [m, m/s] at the end of the run (the start
        state without a plan): ``summary.json``'s ``final_state``. The robot's whole joint
        state is ``execution.final_state[0]``."""
        world = self.scenario.map
        if self.execution is None:
            return np.concatenate([world.start_position, world.start_velocity]).astype(float)
        return external_state(self.execution.final_state[0], self.robot.ball_radius)

    @property
    def goal_error(self) -> float:
        """Distance [m] from the ball's final position to the map's goal."""
        return float(np.linalg.norm(self.final_state[:2] - self.scenario.map.goal_position))

    @property
    def applied_pushes(self) -> tuple[Push, ...]:
        """The pushes that acted on the robot: those whose window ``[t, t + duration)``
        holds the start of one of its control steps (the compiled loop's test)."""
        ex = self.execution
        if ex is None:
            return ()
        steps, rate = int(ex.steps[0]), self.robot.control_rate
        return tuple(p for p in self.pushes if _first_step_in(p, rate) < steps)


def _first_step_in(push: Push, rate: float) -> float:
    """The first control step ``k`` whose start ``k / rate`` lies in the push's window
    (infinity when none does), by the same float arithmetic as the loop."""
    k = max(0, math.ceil(push.t * rate))
    while k > 0 and (k - 1) / rate >= push.t:
        k -= 1
    while k / rate < push.t:
        k += 1
    return k if k / rate < push.t + push.duration else math.inf


def execute_plan(scenario: Scenario, plan: Plan, starts: np.ndarray, **options: Any) -> Execution:
    """Run robots from ``starts`` (B, 8) through a plan's sequence in the scenario's world:
    its goal as the target, its obstacle field and moving obstacles, the plan's robot radius,
    replanning over the plan's prepares graph. ``options`` go to
    :func:`~ballbotnav.execution.executor.execute`."""
    world = scenario.map
    return execute(
        Ballbot(scenario.robot),
        plan.sequence,
        starts,
        target=world.target,
        field=world.field,
        moving_obstacles=world.moving_obstacles,
        robot_radius=plan.robot_radius,
        replanner=GraphReplanner(plan, (options.get("options") or ExecutionOptions()).reach_speed),
        fences=plan.fences,
        **options,
    )


def push_horizon(plan: Plan, duration: float) -> float:
    """The time [s] by which random pushes start, so that they fall inside the run: 0.8 of
    the plan's nominal travel time (its cost [m] at the mean exit speed of its flow policies)
    and at most half the ``duration``."""
    speeds = [d.speed for d in plan.sequence if d.speed > 0.0] if plan.success else []
    travel = plan.cost / float(np.mean(speeds)) if speeds and plan.cost else duration
    return min(0.8 * travel, duration / 2)


SLOWEST_RUN = 0.1
"""The mean speed [m/s] below which an end-to-end run times out: a whole navigation may last
the plan's cost (about its length in metres) over this, and at least the executor's default
duration. Placed runs average about 0.2 m/s (the 54.65 m warehouse route takes 270 s), so
this is twice their time; a fixed 300 s cut every route past about 60 m short: all 25 runs
of a 130 m campus route timed out and its placement was refuted."""


def navigation_options(plan: Plan) -> ExecutionOptions:
    """The executor options of the end-to-end runs of ``plan``: a duration long enough for
    its route (see :data:`SLOWEST_RUN`)."""
    cost = plan.cost or 0.0
    return ExecutionOptions(duration=max(ExecutionOptions.duration, cost / SLOWEST_RUN))


def simulate(
    scenario: Scenario,
    options: ExecutionOptions | None = None,
    *,
    disturbances: Disturbances | None = None,
    seed: int = 0,
    progress: Progress | None = None,
    plan: Plan | None = None,
) -> Simulation:
    """Plan the scenario's policy sequence (unless given its ``plan``) and execute it from its
    start state, recording, for ``options.duration`` at most (by default
    :func:`navigation_options`' duration: long enough for the route).

    ``disturbances`` (by default the map's ``scenario`` section) push the robot on the way,
    give the controllers a noisy state and make the simulated robot's masses, inertias and
    centre-of-mass height differ from the nominal ones; random pushes, noise and model error
    are drawn from ``seed``, each from its own stream
    (:func:`~ballbotnav.execution.disturbances.stream`). ``progress(t, policy_id)`` is called
    now and then with the simulated time.
    """
    started = time.perf_counter()
    disturbances = scenario.disturbances if disturbances is None else disturbances
    if plan is None:
        plan = plan_tour(scenario.map, scenario.policies, scenario.robot)
    options = options or navigation_options(plan)
    pushes = disturbances.all_pushes(push_horizon(plan, options.duration), seed)
    sensor_noise, model_error = disturbances.sensor_noise, disturbances.model_error
    world, robot = scenario.map, scenario.robot
    plant = disturbances.plant(robot, seed)
    disturbed = {
        "options": options,
        "pushes": tuple(pushes),
        "sensor_noise": sensor_noise,
        "plant": plant,
        "model_error": model_error,
        "seed": seed,
    }
    if not plan.success:
        return Simulation(
            scenario, plan, None, wall_time=time.perf_counter() - started, **disturbed
        )
    y0 = upright_states(world.start_state, robot.ball_radius)
    execution = execute_plan(
        scenario,
        plan,
        y0,
        options=options,
        record=True,
        progress=progress,
        pushes=[list(pushes)] if pushes else None,
        plant=Ballbot(plant) if model_error else None,
        sensor_noise=sensor_noise,
        rng=stream(seed, Stream.SENSOR_NOISE),
    )
    sim = Simulation(
        scenario, plan, execution, wall_time=time.perf_counter() - started, **disturbed
    )
    end = float(execution.end_time[0])
    for push in sorted(set(sim.pushes) - set(sim.applied_pushes), key=lambda p: p.t):
        why = (
            f"it lies between two control steps ({push.duration:g} s, shorter than the "
            f"{robot.control_dt:g} s step)"
            if push.t < end
            else f"the run ended at {end:g} s ({sim.outcome.label})"
        )
        log.warning("the push at %g s was not applied: %s", push.t, why)
    return sim


def navigate(
    scenario: Scenario,
    plan: Plan,
    starts: np.ndarray,
    disturbances: Disturbances,
    seed: int,
    options: ExecutionOptions | None = None,
) -> np.ndarray:
    """Run whole navigations from ``starts`` (B, 8) through a plan, as :func:`simulate` runs
    one (without recording): robot b draws its random pushes, model error and sensor noise
    from streams of its own, ``(seed, purpose, b)``, so its run does not depend on the
    batch. Returns the outcomes (B,)."""
    options = options or ExecutionOptions()
    horizon = push_horizon(plan, options.duration)
    robots = range(len(starts))
    pushes = [disturbances.all_pushes(horizon, seed, b) for b in robots]
    execution = execute_plan(
        scenario,
        plan,
        starts,
        options=options,
        pushes=pushes if any(pushes) else None,
        plant=[Ballbot(disturbances.plant(scenario.robot, seed, b)) for b in robots]
        if disturbances.model_error
        else None,
        sensor_noise=disturbances.sensor_noise,
        rng=[stream(seed, Stream.SENSOR_NOISE, b) for b in robots],
    )
    return execution.outcome


def trajectory_table(sim: Simulation, every: int = 1) -> tuple[tuple[str, ...], list[list[Any]]]:
    """Header and rows of ``trajectory.csv``: one row per control step (every ``every``-th)
    and the final state (the one ``summary.json`` reports) last.

    ``x, y, vx, vy`` are the ball centre's; ``tau_*`` the torque applied over the step that
    starts at ``t`` (at the final state, what the controller would command); ``policy`` the
    id of the active policy, empty while station keeping.
    """
    ex = sim.execution
    if ex is None or ex.log is None:
        return TRAJECTORY_COLUMNS, []
    n = int(ex.steps[0])
    keep = np.unique(np.r_[np.arange(0, n + 1, every), n])
    y = ex.log.y[0, keep]
    ext = external_state(y, sim.robot.ball_radius)
    t = keep / sim.robot.control_rate
    numbers = np.concatenate(
        [t[:, None], ext, y, ex.log.tau[0, keep], ex.log.phi_des[0, keep]], axis=1
    ).tolist()
    extra = np.concatenate([ex.log.x_des[0, keep], ex.log.v_des[0, keep]], axis=1).tolist()
    ids = [ex.sequence[i] if i >= 0 else "" for i in ex.policy[0, keep]]
    return TRAJECTORY_COLUMNS, [
        [*a, pid, *b] for a, pid, b in zip(numbers, ids, extra, strict=True)
    ]


def min_clearance(sim: Simulation, *, moving_only: bool = False) -> float | None:
    """Smallest distance [m] between the robot's disc and an obstacle or a wall over the run
    (the recorded steps and the final state), each moving obstacle where it was at the time;
    with ``moving_only``, to the moving obstacles alone. None without a run (or, with
    ``moving_only``, without moving obstacles)."""
    ex, world = sim.execution, sim.scenario.map
    moving = world.moving_obstacles
    if ex is None or ex.log is None or (moving_only and not moving):
        return None
    n = int(ex.steps[0])
    # The recorded steps start each control step; the final state (where a collision is
    # detected) ends the last one.
    y = np.concatenate([ex.log.y[0, :n], ex.final_state[:1]])
    xy = external_state(y, sim.robot.ball_radius)[:, :2]
    times = np.arange(n + 1) / sim.robot.control_rate
    gaps = [obstacle.distance(xy, times).min() for obstacle in moving]
    if not moving_only:
        gaps.append(world.field.distance(xy).min())
    return float(min(gaps) - sim.plan.robot_radius)


def _events(sim: Simulation) -> list[dict[str, Any]]:
    """Pushes, policy switches, replans, recoveries, waits and waypoints reached of the run,
    in time order."""
    events: list[dict[str, Any]] = [
        {"t": p.t, "kind": "push", "fx": p.fx, "fy": p.fy, "duration": p.duration}
        for p in sim.applied_pushes
    ]
    ex = sim.execution
    if ex is not None:
        events += [{**s.to_document(), "kind": "switch"} for s in ex.switches[0]]
        events += [e.to_document() for e in ex.events[0]]
    order = {"push": 0, "recover": 1, "wait": 2, "replan": 3, "switch": 4, "waypoint": 5}
    return sorted(events, key=lambda e: (e["t"], order[e["kind"]]))


def summary_document(
    sim: Simulation,
    *,
    map_path: str | None = None,
    policies_path: str | None = None,
    seed: int | None = None,
    wall_time: float | None = None,
) -> dict[str, Any]:
    """The ``summary.json`` document (``schemas/summary.schema.json``). The files, seed and
    wall time are the simulation's (its scenario's files, null when it was made in memory)
    unless given."""
    robot, ex = sim.robot, sim.execution
    base: dict[str, Any] = {
        "map": sim.scenario.map_path if map_path is None else map_path,
        "policies": sim.scenario.policies_path if policies_path is None else policies_path,
        "outcome": sim.outcome.label,
        "reached_goal": sim.outcome is Outcome.REACHED,
        "planned_path": list(sim.plan.path),
    }
    if ex is None:
        rest: dict[str, Any] = {
            "time_to_goal": None,
            "executed": [],
            "switches": [],
            "duration": 0.0,
            "steps": 0,
            "max_lean_deg": 0.0,
            "reason": sim.plan.reason,
        }
    else:
        rest = {
            "time_to_goal": float(ex.end_time[0]) if sim.outcome is Outcome.REACHED else None,
            "executed": ex.executed[0],
            "switches": [s.to_document() for s in ex.switches[0]],
            "duration": float(ex.end_time[0]),
            "steps": int(ex.steps[0]),
            "max_lean_deg": math.degrees(float(ex.max_lean[0])),
            "reason": None,
        }
    return {
        **base,
        "time_to_goal": rest["time_to_goal"],
        "goal_error": sim.goal_error,
        "final_state": dict(zip(("x", "y", "vx", "vy"), map(float, sim.final_state), strict=True)),
        "executed": rest["executed"],
        "switches": rest["switches"],
        "replans": int(ex.replans[0]) if ex is not None else 0,
        "pushes": [p.to_document() for p in sim.applied_pushes],
        "sensor_noise": None if sim.sensor_noise is None else sim.sensor_noise.to_document(),
        "model_error": None
        if not sim.model_error
        else {"fraction": sim.model_error, "robot": sim.plant.to_document()},
        "events": _events(sim),
        "robot_radius": sim.plan.robot_radius,
        "min_clearance": min_clearance(sim),
        "min_clearance_moving": min_clearance(sim, moving_only=True),
        "look_ahead": sim.options.look_ahead,
        "max_lean_deg": rest["max_lean_deg"],
        "duration": rest["duration"],
        "steps": rest["steps"],
        "control_dt": robot.control_dt,
        "wall_time": sim.wall_time if wall_time is None else wall_time,
        "seed": sim.seed if seed is None else seed,
        "no_plan_reason": rest["reason"],
        "robot": robot.to_document(),
    }
