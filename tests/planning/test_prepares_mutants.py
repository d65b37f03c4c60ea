"""Collision filtering and the prepares graph where mutation testing found them unchecked:
the robot radius on each side of the bounds, touching counted as touching (closed tests),
clearances of many domains at once, graphs of 0, 1 and 2 policies, goal sets of different
sizes, the order of the edges, the node attributes and the log lines.

The expectations come from shapely distances and :func:`prepares` on each pair (all pairs,
no spatial index), not from the batched code under test.
"""

from __future__ import annotations

import itertools
import logging
import math

import numpy as np
import pytest
import shapely

from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.world import Map
from ballbotnav.planning.prepares import prepares, prepares_graph, screen_domains

RADIUS = 0.25


def _domain(pid: str, x: float, y: float, heading_deg: float = 0.0, **changes) -> Domain:
    fields = dict(
        id=pid,
        kind="flow",
        goal_position=np.array([x, y], float),
        heading=math.radians(heading_deg),
        speed=0.3,
        semi_axes=np.array([0.6, 0.5, 0.6, 0.45]),
        cone_length=1.0,
        outer_scale=1.5,
        goal_set=(0.05, 0.05),
    )
    fields.update(changes)
    return Domain(**fields)


def _map(bounds=(-20.0, -20.0, 20.0, 20.0), obstacles=()) -> Map:
    return Map(
        name="t",
        bounds=bounds,
        start_position=np.zeros(2),
        start_velocity=np.zeros(2),
        goal_position=np.zeros(2),
        obstacles=tuple(obstacles),
    )


# --- bounds -------------------------------------------------------------------------------


@pytest.mark.parametrize("side", range(4))
def test_the_robot_radius_counts_on_each_side_of_the_bounds(side: int) -> None:
    """A footprint that clears a side of the workspace by less than the robot's radius is out
    of bounds; one whose grown footprint touches it exactly is in (closed), as is one that
    clears it by more. Only that side is ever close."""
    d = _domain("d", 0.0, 0.0, heading_deg=30.0)
    box = np.array(d.footprint(outer=True).bounds)
    far = np.array([box[0] - 5, box[1] - 5, box[2] + 5, box[3] + 5])
    grow = np.array([-RADIUS, -RADIUS, RADIUS, RADIUS])
    for gap, in_bounds in ((-0.01, False), (0.0, True), (0.01, True)):
        bounds = far.copy()
        # The bound at the grown footprint (the same arithmetic as the bounds test, so that
        # gap 0 touches exactly), moved outward by ``gap``.
        bounds[side] = box[side] + grow[side]
        if gap:
            bounds[side] += np.sign(grow[side]) * gap
        (s,) = screen_domains([d], _map(tuple(bounds.tolist())), RADIUS)
        assert s.in_bounds is in_bounds, (side, gap)
        assert s.removed is not in_bounds


# --- obstacles ----------------------------------------------------------------------------


def test_a_circle_exactly_a_robot_radius_away_is_touching() -> None:
    """D' of this domain ends in a vertex (s - 1) h = 0.5 m ahead of the tip, on the axis; a
    circle of radius 0.25 centred 1.0 m ahead has its surface 0.25 m = the robot's radius from
    it: the robot's disc touches it, and that counts."""
    d = _domain("d", 0.0, 0.0)
    assert max(x for x, _ in d.footprint(outer=True).exterior.coords) == 0.5
    for centre, removed in ((1.0, True), (1.0 + 1e-9, False)):
        circle = Obstacle("c", "circle", shapely.Point(centre, 0.0), 0.25)
        (s,) = screen_domains([d], _map(obstacles=[circle]), RADIUS)
        assert s.removed is removed and s.collides == (("c",) if removed else ())


def test_clearance_of_each_domain_is_its_own_nearest_obstacle_surface() -> None:
    """Domains at very different distances from obstacles of different sizes: each clearance is
    the brute-force minimum over all obstacles of the distance to the surface less the radius."""
    obstacles = [
        Obstacle("near", "circle", shapely.Point(0.0, 3.0), 0.5),
        Obstacle("wall", "polygon", shapely.box(30.0, -2.0, 31.0, 2.0)),
        Obstacle("big", "circle", shapely.Point(-10.0, -10.0), 3.0),
    ]
    domains = [_domain("a", 0.0, 0.0), _domain("b", 25.0, 0.0), _domain("c", -4.0, -4.0, 90.0)]
    screened = screen_domains(domains, _map((-40.0, -40.0, 40.0, 40.0), obstacles), RADIUS)
    for d, s in zip(domains, screened, strict=True):
        fp = d.footprint(outer=True)
        expected = min(max(fp.distance(o.core) - o.inflation, 0.0) for o in obstacles) - RADIUS
        assert s.clearance == pytest.approx(expected, abs=1e-9), d.id


def test_screening_logs_how_many_domains_were_removed(caplog: pytest.LogCaptureFixture) -> None:
    wall = Obstacle("wall", "polygon", shapely.box(-0.5, -0.5, 0.5, 0.5))
    domains = [_domain("a", 0.0, 0.0), _domain("b", 10.0, 0.0), _domain("c", 0.0, 10.0)]
    with caplog.at_level(logging.INFO, logger="ballbotnav.planning.prepares"):
        screen_domains(domains, _map(obstacles=[wall]), RADIUS)
    assert [r.getMessage() for r in caplog.records] == [
        "collision filtering: 1 of 3 domains removed"
    ]


# --- the prepares graph -------------------------------------------------------------------


def _all_pairs(domains: list[Domain]) -> list[tuple[str, str]]:
    """Every pair i -> j with G(i) in D(j), in the order of i then j."""
    return [(a.id, b.id) for a, b in itertools.permutations(domains, 2) if prepares(a, b)]


def test_graphs_of_no_one_and_two_policies(caplog: pytest.LogCaptureFixture) -> None:
    one = _domain("a", 0.0, 0.0, kind="stop", speed=0.0)
    two = [_domain("a", 0.0, 0.0), _domain("b", 1.0, 0.0)]  # a's goal lies in b's cone
    assert _all_pairs(two) == [("a", "b")]
    with caplog.at_level(logging.INFO, logger="ballbotnav.planning.prepares"):
        empty, single, pair = prepares_graph([]), prepares_graph([one]), prepares_graph(two)
    assert empty.number_of_nodes() == 0 and empty.number_of_edges() == 0
    assert list(single.nodes(data=True)) == [("a", {"kind": "stop", "position": (0.0, 0.0)})]
    assert single.number_of_edges() == 0
    assert list(pair.edges(data="weight")) == [("a", "b", 1.0)]
    assert [r.getMessage() for r in caplog.records] == [
        "prepares graph: 0 nodes, 0 edges (0 candidate pairs)",
        "prepares graph: 1 nodes, 0 edges (0 candidate pairs)",
        "prepares graph: 2 nodes, 1 edges (2 candidate pairs)",
    ]


def test_graph_with_goal_sets_of_different_sizes_equals_all_pairs() -> None:
    """A large goal set elsewhere must not cost a pair whose small goal set sits deep in the
    other's cap (the candidate radius is reach plus the largest goal set, never less)."""
    target = _domain("t", 0.0, 0.0, kind="stop", speed=0.0)
    rng = np.random.default_rng(2)
    # Tips at rest deep in the target's cap, along and around its axis, and one policy with a
    # large goal set far away.
    deep = [
        _domain(f"d{k}", -x, y, kind="stop", speed=0.0, goal_set=(0.01, 0.01))
        for k, (x, y) in enumerate(
            zip(rng.uniform(1.4, 1.6, 12), rng.uniform(-0.1, 0.1, 12), strict=True)
        )
    ]
    wide = _domain("w", 40.0, 40.0, goal_set=(1.0, 1.0))
    domains = [target, *deep, wide]
    expected = _all_pairs(domains)
    assert sum(b == "t" for _, b in expected) >= 3
    assert list(prepares_graph(domains).edges) == expected


def test_edges_follow_the_order_of_the_domains() -> None:
    """Edges are inserted by (source, target) in the order the domains were given, so a search
    that breaks ties by adjacency order is reproducible."""
    rng = np.random.default_rng(5)
    domains = [
        _domain(f"p{k}", x, y, heading_deg=h)
        for k, (x, y, h) in enumerate(
            zip(rng.uniform(0, 3, 40), rng.uniform(0, 3, 40), rng.uniform(-20, 20, 40), strict=True)
        )
    ]
    graph = prepares_graph(domains)
    expected = _all_pairs(domains)
    assert len(expected) >= 20
    assert list(graph.edges) == expected
    for node, data in graph.nodes(data=True):
        d = domains[int(node[1:])]
        assert data == {"kind": d.kind, "position": tuple(d.goal_position.tolist())}
