"""Starts and goals close to walls (issue 17 §4): small, slow end policies where the robot's
disc is 0.1 m clear, and a message with the clearance needed and had where it is not."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
import shapely

from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.world import Map
from ballbotnav.placement.placer import END_SPARE, PlacementError, place
from ballbotnav.placement.shapes import END_LEVELS
from ballbotnav.planning.plan import plan_navigation
from ballbotnav.planning.prepares import prepares, screen_domains

RADIUS = 0.185
CLEAR = RADIUS + 0.1  # a disc 0.1 m clear of a wall


def room(start, goal, obstacles=(), bounds=(0.0, 0.0, 12.0, 4.0)) -> Map:
    return Map(
        name="room",
        bounds=bounds,
        start_position=np.array(start, dtype=float),
        start_velocity=np.zeros(2),
        goal_position=np.array(goal, dtype=float),
        obstacles=tuple(
            Obstacle(f"O{k}", "polygon", shapely.Polygon(p)) for k, p in enumerate(obstacles)
        ),
    )


def _linked_and_kept(world: Map, policies) -> None:
    domains = [Domain.from_policy(p) for p in policies]
    for first, second in itertools.pairwise(domains):
        assert prepares(first, second), (first.id, second.id)
    assert domains[0].contains(world.start_state)
    plan = plan_navigation(world, policies)
    assert plan.success and plan.removed == ()
    assert not any(s.removed for s in screen_domains(domains, world, RADIUS + END_SPARE - 1e-6))


@pytest.mark.parametrize(
    "start",
    [(CLEAR, 2.0), (1.0, CLEAR), (CLEAR + 0.02, CLEAR + 0.02)],
    ids=["wall-behind", "wall-beside", "corner"],
)
def test_a_start_a_tenth_of_a_metre_from_a_wall_is_left_by_small_policies(start):
    world = room(start, (11.0, 2.0))
    placement = place(world, verify=None)
    first = placement.policies[0]
    assert first.cone_length == pytest.approx(min(END_LEVELS))  # the smallest end shape
    assert first.cone_length < 0.3 and first.outer_scale > 2.0
    _linked_and_kept(world, placement.policies)


def test_a_goal_beside_a_wall_is_reached_by_small_stops():
    world = room((1.0, 2.0), (11.0, 4.0 - CLEAR))
    placement = place(world, verify=None)
    last = placement.policies[-1]
    assert last.kind == "stop" and last.cone_length == pytest.approx(min(END_LEVELS))
    _linked_and_kept(world, placement.policies)


def test_a_start_closer_than_that_says_what_it_needs_and_has():
    world = room((1.0, RADIUS + 0.07), (11.0, 2.0))
    with pytest.raises(PlacementError) as info:
        place(world, verify=None)
    assert info.value.reason == "start-blocked"
    assert re.search(
        r"no start policy fits at the start \(1\.00, 0\.26\): the robot's disc keeps 0\.070 m "
        r"from the bounds there, the smallest start policy needs 0\.100 m beside it and "
        r"0\.080 m behind it",
        str(info.value),
    )


def test_a_goal_facing_a_wall_says_it_needs_room_ahead():
    """The stop's outer cone reaches three cone lengths past its tip: a goal 0.1 m before a
    wall it is approached towards needs 0.32 m there, and the message says so."""
    world = room((1.0, 2.0), (12.0 - CLEAR, 2.0))
    with pytest.raises(PlacementError) as info:
        place(world, verify=None)
    assert info.value.reason == "goal-blocked"
    assert "keeps 0.100 m from the bounds there" in str(info.value)
    assert "needs 0.100 m beside it and 0.320 m ahead of it" in str(info.value)


def test_a_goal_deep_in_an_alcove_is_blamed_on_the_room_it_lacks_not_a_turn():
    """Issue 17: a goal 0.5 m from the end of a 1 m alcove was blamed on 'route turns more
    sharply'. An alcove 1 m wide and deep in the east wall of a 6 x 4 m room."""
    sides = [
        [(6.0, 0.0), (7.0, 0.0), (7.0, 1.5), (6.0, 1.5)],
        [(6.0, 2.5), (7.0, 2.5), (7.0, 4.0), (6.0, 4.0)],
    ]
    world = room((1.0, 2.0), (6.5, 2.0), sides, bounds=(0.0, 0.0, 7.0, 4.0))
    with pytest.raises(PlacementError) as info:
        place(world, verify=None)
    message = str(info.value)
    assert info.value.reason == "goal-blocked" and "turns" not in message
    assert "keeps 0.315 m from the bounds there" in message and "0.320 m ahead of it" in message
    # 0.1 m further out it fits.
    deeper = room((1.0, 2.0), (6.4, 2.0), sides, bounds=(0.0, 0.0, 7.0, 4.0))
    _linked_and_kept(deeper, place(deeper, verify=None).policies)


@pytest.mark.slow
def test_a_start_in_a_corner_is_placed_verified_and_reached():
    """The end shapes converge as the way's do: place verifies the corner start's placement
    with check-domains' defaults, and the robot runs it to the goal."""
    from ballbotnav.dynamics.params import RobotParams
    from ballbotnav.execution.modes import Outcome
    from ballbotnav.execution.scenario import Scenario
    from ballbotnav.execution.simulation import simulate

    world = room((CLEAR + 0.02, CLEAR + 0.02), (3.4, 1.25), bounds=(0.0, 0.0, 4.0, 2.5))
    placement = place(world)
    assert placement.report.verification.verified
    run = simulate(Scenario(world, placement.policies, RobotParams.default()))
    assert run.outcome is Outcome.REACHED


def _all_stop_footprints_blocked(world: Map, goal: np.ndarray) -> bool:
    """Whether every stop shape placement chooses from, at every heading (every 5 degrees),
    touches something at ``goal`` once grown by the radius and the end spare."""
    from ballbotnav.placement.placer import DEFAULT_SPEED
    from ballbotnav.placement.shapes import role_levels, shape, spec

    footprints = [
        Domain.from_policy(
            spec("g", tuple(goal), heading, shape(level, "stop", DEFAULT_SPEED))
        ).footprint(outer=True)
        for level in role_levels("stop")
        for heading in np.arange(0.0, 360.0, 5.0)
    ]
    clear = world.field.footprints_clear(np.array(footprints), RADIUS + END_SPARE)
    return not clear.any()


@pytest.mark.parametrize("offset", [-0.03, -0.005, -0.0003, 0.002, 0.03])
def test_the_goal_room_refuses_exactly_the_goals_no_stop_policy_fits(offset):
    """Beside a wall, a goal whose disc keeps less than the least reach of a stop policy's
    grown footprint round its tip is refused, and then no stop shape at any heading fits;
    a goal that keeps a little more is not refused, and some stop policy fits there. Within
    the tip's rounding to the millimetre of the threshold (-0.3 mm) a goal is not refused:
    a stop whose tip is rounded away from the wall may fit."""
    from ballbotnav.placement.placer import _TIP_ROUNDING, _tip_reach, goal_room
    from ballbotnav.planning.freespace import free_space

    keeps = _tip_reach() + END_SPARE + offset
    goal = np.array([12.0 - RADIUS - keeps, 2.0])
    world = room((1.0, 2.0), goal)
    space = free_space(world, RADIUS)
    assert float(space.clearance(goal[None])[0]) == pytest.approx(keeps, abs=1e-9)
    refused = goal_room(world, RADIUS)
    assert (refused is not None) == (offset < -_TIP_ROUNDING)
    if abs(offset) > 2 * _TIP_ROUNDING:
        assert _all_stop_footprints_blocked(world, goal) == (offset < 0)


def test_a_goal_no_stop_policy_fits_is_refused_before_any_route(monkeypatch):
    """The goal's own room is said at once, in one line, without searching a chain."""
    from ballbotnav.placement import placer

    def no_search(*_args, **_kwargs):
        raise AssertionError("a chain was searched")

    monkeypatch.setattr(placer, "ChainSearch", no_search)
    world = room((1.0, 2.0), (12.0 - RADIUS - 0.05, 2.0))
    with pytest.raises(PlacementError) as info:
        place(world, verify=None)
    assert info.value.reason == "goal-blocked" and "\n" not in str(info.value)
    assert "keeps 0.050 m from the bounds there" in str(info.value)
    assert "whatever its heading" in str(info.value)


def test_a_short_route_is_not_refused_for_the_room_its_goal_has_beside_a_wall():
    """A 2.8 m route to a goal 0.25 m clear of a wall: all of it lies within reach of its
    ends, where the end shapes go, so the goal's own clearance is no passage too narrow for
    the way's shapes (it was refused as 'a passage 4.00 m wide ... keeps 0.25 m from each
    side'); the chain is placed."""
    world = room((2.0, 2.0), (4.0, RADIUS + 0.25), bounds=(0.0, 0.0, 6.0, 4.0))
    _linked_and_kept(world, place(world, verify=None).policies)
