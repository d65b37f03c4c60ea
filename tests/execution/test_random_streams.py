"""Every random draw of a run comes from a stream of its own, keyed by what it is for (and,
in a batch, by the robot): pushes and model error drew the same numbers (numpy ignores the
trailing zero of ``[seed, 0]``), and a robot's sensor noise depended on its batch."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from ballbotnav.dynamics.model import Ballbot, RobotParams
from ballbotnav.execution.disturbances import (
    Disturbances,
    Push,
    SensorNoise,
    Stream,
    perturb_robot,
    random_pushes,
    stream,
)
from ballbotnav.execution.executor import ExecutionOptions, execute
from ballbotnav.execution.simulation import push_horizon, simulate
from ballbotnav.geometry.domains import Domain
from ballbotnav.io.bundled import bundled_scenario
from ballbotnav.io.scenario import load_scenario

NOISE = SensorNoise(2e-4, 2e-3)


def test_the_streams_of_a_run_are_distinct_and_keyed() -> None:
    first = {
        (purpose, robot): stream(3, purpose, robot).random(4).tolist()
        for purpose in Stream
        for robot in (0, 1)
    }
    assert len({tuple(v) for v in first.values()}) == len(first)  # no two alike
    assert first[(Stream.PUSHES, 0)] == stream(3, Stream.PUSHES).random(4).tolist()
    assert stream(3, Stream.PUSHES).random() != stream(4, Stream.PUSHES).random()
    # The collision that was: the model error's stream was the pushes' one.
    assert np.random.default_rng([3, 0]).random() == np.random.default_rng(3).random()


def test_a_simulation_draws_pushes_and_model_error_from_their_own_streams() -> None:
    scenario = load_scenario(*bundled_scenario("paper").paths)
    disturbances = Disturbances(random_pushes=2, model_error=0.2)
    options = ExecutionOptions(duration=3.0)
    sim = simulate(scenario, options, disturbances=disturbances, seed=5)
    horizon = (1.0, max(1.0, push_horizon(sim.plan, options.duration)))
    pushes = random_pushes(2, disturbances.push_force, horizon, stream(5, Stream.PUSHES))
    assert list(sim.pushes) == pushes
    plant = perturb_robot(scenario.robot, 0.2, stream(5, Stream.MODEL_ERROR))
    assert sim.plant == plant
    # Not the same numbers: the first push's time and the ball mass's factor would be.
    u_push = (sorted(stream(5, Stream.PUSHES).uniform(*horizon, 2))[0] - 1.0) / (horizon[1] - 1)
    u_mass = (plant.ball_mass / scenario.robot.ball_mass - 1.0) / 0.2
    assert not np.isclose(2 * u_push - 1, u_mass)


def _batch(bot: Ballbot, chain: list[Domain], start_at: Callable, rows: list[int], rng) -> tuple:
    """Robots ``rows`` of a batch of five, each with its own plant (model error), push and
    start; sensor noise from ``rng``."""
    params = bot.params
    starts = np.concatenate([start_at((0.02 * b, 0.01 * b)) for b in range(5)])
    plants = [
        Ballbot(perturb_robot(params, 0.1, stream(7, Stream.MODEL_ERROR, b))) for b in range(5)
    ]
    pushes = [[Push(2.0 + 0.3 * b, 8.0 + 2 * b, -3.0, 0.5)] for b in range(5)]
    return execute(
        bot,
        chain,
        starts[rows],
        plant=[plants[b] for b in rows],
        pushes=[pushes[b] for b in rows],
        sensor_noise=NOISE,
        rng=rng,
        record=True,
    )


@pytest.mark.parametrize("robot", [0, 3])
def test_a_robots_run_does_not_depend_on_its_batch(
    bot: Ballbot, chain: Callable[..., list[Domain]], start_at: Callable, robot: int
) -> None:
    """The same robot (its start, plant, pushes and noise stream) gives the same run alone
    and in a batch of five, step for step: its noise is drawn from its own stream, and the
    batch simulates a plant per robot."""
    seq = chain()
    batch = _batch(bot, seq, start_at, [0, 1, 2, 3, 4], np.random.default_rng(11))
    # Robot b's noise stream is the b-th child of the batch's generator: alone, robot 0
    # gets it from the same generator, another robot is given its own.
    own = [np.random.default_rng(11).spawn(5)[robot]] if robot else np.random.default_rng(11)
    alone = _batch(bot, seq, start_at, [robot], own)
    n = int(alone.steps[0])
    assert n == batch.steps[robot] and n > 1000
    assert alone.outcome[0] == batch.outcome[robot]
    assert np.array_equal(alone.log.y[0, : n + 1], batch.log.y[robot, : n + 1])
    assert np.array_equal(alone.log.tau[0, : n + 1], batch.log.tau[robot, : n + 1])
    assert alone.switches[0] == batch.switches[robot]
    # The plants really differ, and so do the runs.
    assert not np.array_equal(batch.log.y[0, :n], batch.log.y[1, :n])


def test_one_plant_for_the_whole_batch_is_still_taken(
    bot: Ballbot, chain: Callable[..., list[Domain]], start_at: Callable, params: RobotParams
) -> None:
    heavy = Ballbot(perturb_robot(params, 0.3, stream(1, Stream.MODEL_ERROR)))
    starts = np.concatenate([start_at((0.0, 0.0)), start_at((0.0, 0.0))])
    shared = execute(bot, chain(), starts, plant=heavy, record=True)
    each = execute(bot, chain(), starts, plant=[heavy, heavy], record=True)
    assert np.array_equal(shared.log.y, each.log.y)
    with pytest.raises(ValueError, match="plant"):
        execute(bot, chain(), starts, plant=[heavy])
