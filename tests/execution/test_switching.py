"""The hybrid controller's switching rule (Sec. IV-E), through the executor's public results.

The active policy is the one *furthest along* the sequence whose inner domain D contains the
robot's state, not merely the next one: a state that lies in several later domains at once
jumps to the furthest. The expectations come from :meth:`Domain.contains`, evaluated on the
recorded states, not from the executor.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest

from ballbotnav.dynamics.model import Ballbot, external_state
from ballbotnav.dynamics.params import RobotParams
from ballbotnav.execution.executor import ExecutionOptions, execute
from ballbotnav.execution.modes import Outcome
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.world import MapTarget

# A stop domain along +x: at rest on its axis, D reaches h + a_u = 1.3 m behind the tip.
AXES = (0.8, 0.5, 1.5, 1.0)
CONE = 0.5
BRIEF = ExecutionOptions(duration=0.1)


def _stop(pid: str, x: float, **changes: float) -> Domain:
    domain = Domain(
        id=pid,
        kind="stop",
        goal_position=np.array([x, 0.0]),
        heading=0.0,
        speed=0.0,
        semi_axes=np.array(AXES),
        cone_length=CONE,
        outer_scale=1.25,
        goal_set=(0.05, 0.05),
    )
    return dataclasses.replace(domain, **changes)


@pytest.fixture(scope="module")
def at_rest(start_at: Callable[..., np.ndarray]) -> Callable[..., np.ndarray]:
    """``at_rest(*xs)``: upright states at rest on the x axis at each ``x``, shape (len(xs), 8)."""
    return lambda *xs: np.concatenate([start_at((x, 0.0)) for x in xs])


def _first_policies(result) -> list[str]:
    return [executed[0] for executed in result.executed]


def test_a_start_in_several_domains_activates_the_furthest_along(
    bot: Ballbot, params: RobotParams, at_rest: Callable[..., np.ndarray]
) -> None:
    seq = [_stop("S1", 1.0), _stop("S2", 1.5), _stop("S3", 2.0)]
    # At rest on the axis: x = 0.8 lies in all three D, 0.5 in S1 and S2, 0.0 in S1 only.
    starts = at_rest(0.8, 0.5, 0.0)
    ext = external_state(starts, params.ball_radius)
    inside = np.array([[d.contains(e) for d in seq] for e in ext])
    assert inside.tolist() == [[True, True, True], [True, True, False], [True, False, False]]
    result = execute(bot, seq, starts, options=BRIEF)
    assert _first_policies(result) == ["S3", "S2", "S1"]
    assert [s[0] for s in result.switches] == [
        (0.0, None, "S3"),
        (0.0, None, "S2"),
        (0.0, None, "S1"),
    ]


def test_the_furthest_along_is_by_sequence_order_not_by_geometry(
    bot: Ballbot, params: RobotParams, at_rest: Callable[..., np.ndarray]
) -> None:
    """The state lies in the first and the third policy of the sequence, not the second."""
    seq = [_stop("near", 1.0), _stop("aside", 1.0, heading=math.pi), _stop("far", 2.0)]
    start = at_rest(0.8)
    ext = external_state(start, params.ball_radius)[0]
    assert [bool(d.contains(ext)) for d in seq] == [True, False, True]
    result = execute(bot, seq, start, options=BRIEF)
    assert result.executed[0] == ["far"]


def test_entering_two_later_domains_at_once_switches_to_the_furthest(
    bot: Ballbot, at_rest: Callable[..., np.ndarray]
) -> None:
    """B and C share their inner domain D (C's outer domain is larger): the robot, driven by A
    toward A's tip, enters both at the same step, and must switch from A straight to C."""
    b = _stop("B", 2.0)
    c = dataclasses.replace(b, id="C", outer_scale=1.5)
    seq = [_stop("A", 1.0), b, c]
    result = execute(bot, seq, at_rest(-0.2), target=MapTarget(c.goal_position, 0.05))
    assert result.outcome[0] == Outcome.REACHED
    assert result.executed[0] == ["A", "C"]
    (t0, _, _), (t1, before, after) = result.switches[0]
    assert t0 == 0.0 and (before, after) == ("A", "C") and t1 > 0.0


def test_every_switch_goes_to_the_furthest_domain_that_contains_the_state(
    bot: Ballbot, params: RobotParams, at_rest: Callable[..., np.ndarray]
) -> None:
    """Along a chain of overlapping stop domains (each D holds the next two tips' approaches),
    at every switch the state lies in the new policy's D and in no D further along, and the
    policy index only grows."""
    tips = [0.6, 1.0, 1.4, 1.8, 2.2, 2.6]
    seq = [_stop(f"S{k}", x) for k, x in enumerate(tips)]
    ids = [d.id for d in seq]
    result = execute(
        bot, seq, at_rest(-0.3), target=MapTarget(seq[-1].goal_position, 0.05), record=True
    )
    assert result.outcome[0] == Outcome.REACHED
    ext = external_state(result.log.y[0, : result.steps[0]], params.ball_radius)
    switches = result.switches[0]
    assert len(switches) >= 2
    previous = -1
    for t, before, after in switches:
        state = ext[round(t / params.control_dt)]
        k = ids.index(after)
        assert k > previous and (before is None or ids.index(before) == previous)
        assert seq[k].contains(state), (t, after)
        assert not any(d.contains(state) for d in seq[k + 1 :]), (t, after)
        previous = k
    assert result.executed[0][-1] == ids[-1]
    # It skipped some: no sequence of overlapping domains needs every policy in turn.
    assert len(result.executed[0]) < len(ids)


def _pushed(bot: Ballbot, at_rest: Callable[..., np.ndarray], fy: float):
    """A robot driven to a stop policy's tip, pushed sideways at 0.5 s for 0.3 s."""
    from ballbotnav.execution.disturbances import Push

    d = _stop("S", 1.0, outer_scale=1.5)
    result = execute(
        bot,
        [d],
        at_rest(0.0),
        target=MapTarget(d.goal_position, 0.05),
        pushes=[[Push(0.5, 0.0, fy, 0.3)]],
        record=True,
    )
    return d, result, external_state(result.log.y[0, : result.steps[0]], bot.params.ball_radius)


def test_leaving_d_but_not_d_prime_is_not_lost(
    bot: Ballbot, at_rest: Callable[..., np.ndarray]
) -> None:
    """Lost means leaving D' (and G): a push that carries the state out of D but not out of D'
    before the goal set is reached leaves the policy in charge, and the robot arrives."""
    d, result, ext = _pushed(bot, at_rest, 100.0)
    before_goal = ext[: np.flatnonzero(d.in_goal_set(ext))[0]]
    assert (~d.contains(before_goal)).sum() > 20  # out of D for a while ...
    assert d.contains(before_goal, outer=True).all()  # ... never out of D'
    assert result.outcome[0] == Outcome.REACHED


def test_leaving_d_prime_ends_the_run_lost_at_once(
    bot: Ballbot, params: RobotParams, at_rest: Callable[..., np.ndarray]
) -> None:
    """Without a replanner, the step the state leaves D' and G of the only policy (and every
    D) ends the run lost, at that step's time."""
    d, result, ext = _pushed(bot, at_rest, 300.0)
    assert result.outcome[0] == Outcome.LOST
    assert (d.contains(ext, outer=True) | d.in_goal_set(ext)).all()  # inside until the end
    final = external_state(result.final_state[0], params.ball_radius)
    assert not d.contains(final, outer=True) and not d.in_goal_set(final)
    assert result.end_time[0] == pytest.approx(result.steps[0] * params.control_dt, abs=1e-9)


def test_reaching_a_goal_set_wider_in_speed_than_in_position(
    bot: Ballbot, params: RobotParams, at_rest: Callable[..., np.ndarray]
) -> None:
    """Without a target, the run ends at the first step in G, a box of half-widths eps_p in
    position and eps_v in velocity: here the robot arrives still faster than eps_p."""
    d = _stop("S", 1.0, goal_set=(0.05, 0.2))
    result = execute(bot, [d], at_rest(0.2), record=True)
    assert result.outcome[0] == Outcome.REACHED
    final = external_state(result.final_state[0], params.ball_radius)
    assert d.in_goal_set(final) and abs(d.local(final)[2]) > 0.05
    before = external_state(result.log.y[0, result.steps[0] - 1], params.ball_radius)
    assert not d.in_goal_set(before)
