"""The hybrid switching executor (Sec. IV-E) on hand-built policy sequences."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import shapely

from ballbotnav.dynamics.model import Ballbot, RobotParams, external_state
from ballbotnav.execution.executor import ExecutionOptions, execute
from ballbotnav.execution.modes import Outcome
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.polygon_field import PolygonField
from ballbotnav.geometry.world import MapTarget


def test_flow_chain_runs_through_without_stopping_and_stops_at_the_end(
    bot: Ballbot,
    params: RobotParams,
    chain: Callable[..., list[Domain]],
    start_at: Callable[..., np.ndarray],
) -> None:
    seq = chain(30.0)
    goal = seq[-1].goal_position
    u = goal / np.linalg.norm(goal)
    result = execute(bot, seq, start_at(tuple(-0.2 * u)), target=MapTarget(goal, 0.05), record=True)
    assert result.outcome[0] == Outcome.REACHED
    assert result.executed[0] == [d.id for d in seq]
    ext = external_state(result.log.y[0], params.ball_radius)
    for t, before, after in result.switches[0][1:]:
        k = round(t / params.control_dt)
        speed = np.linalg.norm(ext[k, 2:])
        assert abs(speed - 0.3) <= 0.2 * 0.3, (before, after, speed)
    # Never stops in between: the speed stays up from the first switch to the last.
    first, last = (
        round(s[0] / params.control_dt)
        for s in result.switches[0][1::2][:1] + result.switches[0][-1:]
    )
    assert np.linalg.norm(ext[first:last, 2:], axis=1).min() > 0.15
    final = external_state(result.final_state[0], params.ball_radius)
    assert np.linalg.norm(final[:2] - goal) <= 0.05 and np.linalg.norm(final[2:]) < 0.02


def test_switches_only_forward_and_policy_log_matches_switches(
    bot: Ballbot,
    params: RobotParams,
    chain: Callable[..., list[Domain]],
    start_at: Callable[..., np.ndarray],
) -> None:
    seq = chain()
    result = execute(
        bot, seq, start_at((-0.2, 0.0)), target=MapTarget(seq[-1].goal_position, 0.05), record=True
    )
    pol = result.policy[0, : result.steps[0]]
    assert np.all(np.diff(pol) >= 0)
    changes = np.flatnonzero(np.diff(pol)) + 1
    np.testing.assert_allclose(
        changes * params.control_dt, [s[0] for s in result.switches[0][1:]], atol=1e-9
    )


def test_a_start_outside_every_domain_is_lost_at_once(
    bot: Ballbot, chain: Callable[..., list[Domain]], start_at: Callable[..., np.ndarray]
) -> None:
    result = execute(bot, chain(), start_at((0.0, 3.0)))
    assert (
        result.outcome[0] == Outcome.LOST and result.end_time[0] == 0.0 and result.executed[0] == []
    )


def test_batch_execution_equals_single_runs(
    bot: Ballbot, chain: Callable[..., list[Domain]], start_at: Callable[..., np.ndarray]
) -> None:
    seq = chain()
    starts = np.concatenate([start_at((-0.2, 0.0)), start_at((0.1, 0.1)), start_at((0.0, 5.0))])
    target = MapTarget(seq[-1].goal_position, 0.05)
    batch = execute(bot, seq, starts, target=target)
    for i in range(3):
        one = execute(bot, seq, starts[i : i + 1], target=target)
        assert one.outcome[0] == batch.outcome[i]
        assert one.executed[0] == batch.executed[i]
        np.testing.assert_allclose(one.final_state[0], batch.final_state[i], atol=1e-9)
    assert list(batch.outcome) == [Outcome.REACHED, Outcome.REACHED, Outcome.LOST]


def test_an_obstacle_on_the_route_is_a_collision(
    bot: Ballbot,
    params: RobotParams,
    chain: Callable[..., list[Domain]],
    start_at: Callable[..., np.ndarray],
) -> None:
    seq = chain()
    block = shapely.Point(3.0, 0.0).buffer(0.3)
    result = execute(
        bot, seq, start_at((-0.2, 0.0)), field=PolygonField.from_shapes([block]), robot_radius=0.185
    )
    assert result.outcome[0] == Outcome.COLLISION
    x = external_state(result.final_state[0], params.ball_radius)[0]
    assert 2.4 < x < 2.6


def test_without_a_target_reaching_the_goal_set_ends_the_run(
    bot: Ballbot,
    params: RobotParams,
    chain: Callable[..., list[Domain]],
    start_at: Callable[..., np.ndarray],
) -> None:
    stop = chain()[-1]
    result = execute(bot, [stop], start_at((4.4, 0.1)), record=True)
    assert result.outcome[0] == Outcome.REACHED
    final = external_state(result.final_state[0], params.ball_radius)
    assert stop.in_goal_set(final)
    # It ended as soon as it arrived: one step earlier it was not yet in the goal set.
    before = external_state(result.log.y[0, result.steps[0] - 1], params.ball_radius)
    assert not stop.in_goal_set(before)


def test_timeout_when_time_runs_out(
    bot: Ballbot, chain: Callable[..., list[Domain]], start_at: Callable[..., np.ndarray]
) -> None:
    result = execute(bot, chain(), start_at((-0.2, 0.0)), options=ExecutionOptions(duration=2.0))
    assert result.outcome[0] == Outcome.TIMEOUT and result.end_time[0] >= 2.0 - 1e-9


def test_a_final_policy_that_reached_its_goal_set_is_not_lost_when_nudged_out(
    bot: Ballbot,
    params: RobotParams,
    chain: Callable[..., list[Domain]],
    start_at: Callable[..., np.ndarray],
) -> None:
    """Lost means leaving D' and G *before* reaching G: a robot nudged out of the narrow tip
    of its final cone after reaching G is brought back, not abandoned. (D' = D here, so that
    a small nudge leaves it.)"""
    from ballbotnav.execution.disturbances import Push

    stop = dataclasses.replace(chain()[-1], outer_scale=1.0)
    start = start_at((4.4, 0.1))
    target = MapTarget(stop.goal_position, 0.05)
    calm = execute(bot, [stop], start, target=target, record=True)
    ext = external_state(calm.log.y[0, : calm.steps[0]], params.ball_radius)
    first_in_goal = np.flatnonzero(stop.in_goal_set(ext))[0] * params.control_dt
    push = [[Push(first_in_goal + 0.02, 0.0, 25.0, 0.3)]]
    nudged = execute(bot, [stop], start, target=target, pushes=push, record=True)
    after = external_state(nudged.log.y[0, : nudged.steps[0]], params.ball_radius)
    left = ~stop.contains(after, outer=True) & ~stop.in_goal_set(after)
    assert left[round(first_in_goal / params.control_dt) :].any(), "the push should leave D'"
    assert nudged.outcome[0] == Outcome.REACHED


def test_outcomes_are_typed_their_names_only_in_documents(
    bot: Ballbot, chain: Callable[..., list[Domain]], start_at: Callable[..., np.ndarray]
) -> None:
    """Outcomes left the executor as strings and were counted by comparing strings."""
    from ballbotnav.execution.executor import OUTCOMES

    batch = execute(bot, chain(), np.concatenate([start_at((0.0, 0.0)), start_at((0.0, 3.0))]))
    assert all(type(o) is Outcome for o in batch.outcome)
    assert list(batch.outcome) == [Outcome.REACHED, Outcome.LOST]
    assert (batch.outcome == Outcome.REACHED).tolist() == [True, False]
    # The names, where documents and the command line need them.
    assert OUTCOMES == ("reached", "timeout", "fell", "collision", "lost", "diverged", "no-plan")
    assert tuple(o.label for o in Outcome if o is not Outcome.RUNNING) == OUTCOMES
    assert str(Outcome.NO_PLAN) == f"{Outcome.NO_PLAN}" == "no-plan"
    assert f"{Outcome.REACHED:>9}" == "  reached"
