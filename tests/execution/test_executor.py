"""The hybrid switching executor (Sec. IV-E) on hand-built policy sequences."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import shapely

from ballbotnav.dynamics.model import Ballbot, RobotParams, external_state, upright_states
from ballbotnav.execution.executor import ExecutionOptions, execute
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.world import MapTarget

PARAMS = RobotParams.default()
BOT = Ballbot(PARAMS)
R = PARAMS.ball_radius
FLOW = (0.6, 0.5, 0.6, 0.45)
STOP = (0.8, 0.5, 1.5, 1.0)


def _domain(pid: str, kind: str, goal: tuple[float, float], heading_deg: float) -> Domain:
    return Domain(
        id=pid,
        kind=kind,
        goal_position=np.array(goal),
        heading=math.radians(heading_deg),
        speed=0.3 if kind == "flow" else 0.0,
        semi_axes=np.array(FLOW if kind == "flow" else STOP),
        cone_length=1.0 if kind == "flow" else 0.5,
        outer_scale=1.25,
        goal_set=(0.05, 0.05),
    )


def _chain(heading_deg: float = 0.0) -> list[Domain]:
    """Three flow-through policies 1.5 m apart along a heading, then a stop policy."""
    u = np.array([math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))])
    tips = [1.2, 2.7, 4.2]
    seq = [_domain(f"F{i}", "flow", tuple(t * u), heading_deg) for i, t in enumerate(tips)]
    return [*seq, _domain("S", "stop", tuple(5.2 * u), heading_deg)]


def _start(xy: tuple[float, float]) -> np.ndarray:
    return upright_states([*xy, 0.0, 0.0], R)


def test_flow_chain_runs_through_without_stopping_and_stops_at_the_end() -> None:
    seq = _chain(30.0)
    goal = seq[-1].goal_position
    u = goal / np.linalg.norm(goal)
    result = execute(BOT, seq, _start(tuple(-0.2 * u)), target=MapTarget(goal, 0.05), record=True)
    assert result.outcome[0] == "reached"
    assert result.executed[0] == [d.id for d in seq]
    ext = external_state(result.log.y[0], R)
    for t, before, after in result.switches[0][1:]:
        k = round(t / PARAMS.control_dt)
        speed = np.linalg.norm(ext[k, 2:])
        assert abs(speed - 0.3) <= 0.2 * 0.3, (before, after, speed)
    # Never stops in between: the speed stays up from the first switch to the last.
    first, last = (
        round(s[0] / PARAMS.control_dt)
        for s in result.switches[0][1::2][:1] + result.switches[0][-1:]
    )
    assert np.linalg.norm(ext[first:last, 2:], axis=1).min() > 0.15
    final = external_state(result.final_state[0], R)
    assert np.linalg.norm(final[:2] - goal) <= 0.05 and np.linalg.norm(final[2:]) < 0.02


def test_switches_only_forward_and_policy_log_matches_switches() -> None:
    seq = _chain()
    result = execute(
        BOT, seq, _start((-0.2, 0.0)), target=MapTarget(seq[-1].goal_position, 0.05), record=True
    )
    pol = result.policy[0, : result.steps[0]]
    assert np.all(np.diff(pol) >= 0)
    changes = np.flatnonzero(np.diff(pol)) + 1
    np.testing.assert_allclose(
        changes * PARAMS.control_dt, [s[0] for s in result.switches[0][1:]], atol=1e-9
    )


def test_a_start_outside_every_domain_is_lost_at_once() -> None:
    result = execute(BOT, _chain(), _start((0.0, 3.0)))
    assert result.outcome[0] == "lost" and result.end_time[0] == 0.0 and result.executed[0] == []


def test_batch_execution_equals_single_runs() -> None:
    seq = _chain()
    starts = np.concatenate([_start((-0.2, 0.0)), _start((0.1, 0.1)), _start((0.0, 5.0))])
    target = MapTarget(seq[-1].goal_position, 0.05)
    batch = execute(BOT, seq, starts, target=target)
    for i in range(3):
        one = execute(BOT, seq, starts[i : i + 1], target=target)
        assert one.outcome[0] == batch.outcome[i]
        assert one.executed[0] == batch.executed[i]
        np.testing.assert_allclose(one.final_state[0], batch.final_state[i], atol=1e-9)
    assert list(batch.outcome) == ["reached", "reached", "lost"]


def test_an_obstacle_on_the_route_is_a_collision() -> None:
    seq = _chain()
    block = shapely.Point(3.0, 0.0).buffer(0.3)
    result = execute(BOT, seq, _start((-0.2, 0.0)), obstacles=[block], robot_radius=0.185)
    assert result.outcome[0] == "collision"
    x = external_state(result.final_state[0], R)[0]
    assert 2.4 < x < 2.6


def test_without_a_target_reaching_the_goal_set_ends_the_run() -> None:
    stop = _chain()[-1]
    result = execute(BOT, [stop], _start((4.4, 0.1)), record=True)
    assert result.outcome[0] == "reached"
    final = external_state(result.final_state[0], R)
    assert stop.in_goal_set(final)
    # It ended as soon as it arrived: one step earlier it was not yet in the goal set.
    before = external_state(result.log.y[0, result.steps[0] - 1], R)
    assert not stop.in_goal_set(before)


def test_timeout_when_time_runs_out() -> None:
    result = execute(BOT, _chain(), _start((-0.2, 0.0)), options=ExecutionOptions(duration=2.0))
    assert result.outcome[0] == "timeout" and result.end_time[0] >= 2.0 - 1e-9


def test_a_final_policy_that_reached_its_goal_set_is_not_lost_when_nudged_out() -> None:
    """Lost means leaving D' and G *before* reaching G: a robot nudged out of the narrow tip
    of its final cone after reaching G is brought back, not abandoned. (D' = D here, so that
    a small nudge leaves it.)"""
    from ballbotnav.execution.disturbances import Push

    stop = dataclasses.replace(_chain()[-1], outer_scale=1.0)
    start = _start((4.4, 0.1))
    target = MapTarget(stop.goal_position, 0.05)
    calm = execute(BOT, [stop], start, target=target, record=True)
    ext = external_state(calm.log.y[0, : calm.steps[0]], R)
    first_in_goal = np.flatnonzero(stop.in_goal_set(ext))[0] * PARAMS.control_dt
    push = [[Push(first_in_goal + 0.02, 0.0, 25.0, 0.3)]]
    nudged = execute(BOT, [stop], start, target=target, pushes=push, record=True)
    after = external_state(nudged.log.y[0, : nudged.steps[0]], R)
    left = ~stop.contains(after, outer=True) & ~stop.in_goal_set(after)
    assert left[round(first_in_goal / PARAMS.control_dt) :].any(), "the push should leave D'"
    assert nudged.outcome[0] == "reached"
