"""Routes (issue 17 §1, §6): when the shortest way is too narrow, a wider one is placed; when
none fits, every way tried is reported with its binding passage, the obstacles that make it
and the clearance the robot needs, and drawn."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.world import Map
from ballbotnav.placement.placer import PlacementError, place
from ballbotnav.planning.freespace import free_space
from ballbotnav.planning.roadmap import Route, build_roadmap
from ballbotnav.planning.routes import binding_passage, exits, ways

RADIUS = 0.185


def two_rooms(gaps: list[tuple[float, float]]) -> Map:
    """Two 6 x 6 m rooms side by side, the wall between them (x 5.9-6.1) open at ``gaps``
    (y ranges); the start in the west room, the goal in the east one, level with y = 3."""
    edges = [0.0] + [y for gap in sorted(gaps) for y in gap] + [6.0]
    walls = [
        Obstacle(f"W{k}", "polygon", shapely.box(5.9, lo, 6.1, hi))
        for k, (lo, hi) in enumerate(zip(edges[::2], edges[1::2], strict=True))
        if hi > lo
    ]
    return Map(
        name="rooms",
        bounds=(0.0, 0.0, 12.0, 6.0),
        start_position=np.array([2.0, 3.0]),
        start_velocity=np.zeros(2),
        goal_position=np.array([10.0, 3.0]),
        obstacles=tuple(walls),
    )


# The office of issue 17: the direct gap 0.83 m wide, a 1.0 m one 2 m to the south.
OFFICE = [(2.585, 3.415), (0.5, 1.5)]


def test_the_straight_way_is_through_the_narrow_gap():
    world = two_rooms(OFFICE)
    space = free_space(world, RADIUS)
    straight = Route(np.array([world.start_position, world.goal_position]))
    passage = binding_passage(space, straight)
    assert passage.width == pytest.approx(0.83, abs=0.01)
    assert sorted(passage.sides) == ["W1", "W2"]


def test_a_wider_way_is_placed_when_the_shortest_is_too_narrow():
    placement = place(two_rooms(OFFICE), verify=None)
    narrowest = placement.report.narrowest
    assert narrowest.width == pytest.approx(1.0, abs=0.01)
    assert sorted(narrowest.sides) == ["W0", "W1"]
    # The robot crosses the wall through the south gap.
    crossing = placement.route.points[np.argmin(np.abs(placement.route.points[:, 0] - 6.0))]
    assert 0.5 < crossing[1] < 1.5 and placement.route.length > 8.5
    assert placement.attempts[-1].reason is None


def test_when_no_way_fits_each_is_reported_with_its_passage_and_what_it_needs():
    world = two_rooms([(2.65, 3.35), (0.5, 1.25)])  # 0.70 m and 0.75 m
    with pytest.raises(PlacementError) as info:
        place(world, verify=None)
    error = info.value
    assert error.reason == "too-narrow" and len(error.attempts) == 2
    widths = sorted(round(a.passage.width, 2) for a in error.attempts)
    assert widths == [0.7, 0.75]
    message = str(error)
    assert "the narrowest domain needs 0.31 m of clearance on each side" in message
    assert "a passage 0.99 m wide" in message
    for attempt in error.attempts:
        assert attempt.reason == "too-narrow"
        assert f"a passage {attempt.passage.width:.2f} m wide" in message
        assert f"between {attempt.passage.sides[0]} and {attempt.passage.sides[1]}" in message
    assert error.space is not None and error.roadmap is not None  # for the drawing


def test_the_failure_is_drawn_with_the_routes_and_their_passages():
    from ballbotnav.viz.placement import plot_failure

    with pytest.raises(PlacementError) as info:
        place(two_rooms([(2.65, 3.35), (0.5, 1.25)]), verify=None)
    figure = plot_failure(info.value)
    ax = figure.axes[0]
    texts = [t.get_text() for t in ax.texts]
    assert any("0.70 m (too-narrow)" in t for t in texts)
    assert any("0.75 m (too-narrow)" in t for t in texts)
    assert "no placement (too-narrow), 2 route(s) tried" in ax.get_title()


def test_a_start_by_a_wall_is_left_straight_away_from_it():
    world = two_rooms(OFFICE)
    world = Map(
        name="rooms",
        bounds=world.bounds,
        start_position=np.array([2.0, RADIUS + 0.1]),
        start_velocity=np.zeros(2),
        goal_position=world.goal_position,
        obstacles=world.obstacles,
    )
    space = free_space(world, RADIUS)
    (way,) = ways(build_roadmap(space), world.start_position, world.goal_position, count=1)
    (out,) = exits(space, way, clear=0.31)
    assert out[0] == pytest.approx(2.0) and out[1] == pytest.approx(RADIUS + 0.31, abs=0.03)
    assert len(exits(space, way[::-1], clear=0.31)) == 0  # the goal end is clear


def test_a_route_whose_placement_fails_is_reported_and_the_next_one_placed(monkeypatch):
    """Two 1 m gaps: the way through the northern one fails its (stand-in) verification
    whatever the shapes, so the southern one is placed, and the attempts say both."""
    from test_placement import _fake_check

    from ballbotnav.placement import placer as module

    world = two_rooms([(2.5, 3.5), (0.5, 1.5)])

    def north(goal) -> bool:
        return 5.0 < goal[0] < 7.0 and 2.0 < goal[1] < 4.0

    monkeypatch.setattr(
        module, "_check", _fake_check(lambda link, first: not north(link.spec.goal))
    )
    placement = place(world)
    first, placed = placement.attempts
    assert first.reason == "unverified" and "could not be verified" in first.message
    assert placed.reason is None and placement.route is placed.route
    assert not any(north(p.goal) for p in placement.policies)
    assert placement.report.routes_tried == 2


def test_a_library_that_finds_no_corridor_is_drawn_without_routes():
    """``place --cover`` tries no route: its failure drawing says what failed, not '0
    route(s) tried'."""
    from ballbotnav.placement.library import place_library
    from ballbotnav.viz.placement import plot_failure

    with pytest.raises(PlacementError) as info:
        place_library(two_rooms([(2.65, 3.35)]), verify=None)
    assert not info.value.attempts
    title = plot_failure(info.value).axes[0].get_title()
    assert "no placement" in title and "route(s) tried" not in title
