"""Collision filtering, the prepares relation and graph, A*, and the planning call."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest
import shapely

from ballbotnav.errors import NoPlanError
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.world import Map
from ballbotnav.io.files import data_path
from ballbotnav.io.maps import load_map
from ballbotnav.io.policies import load_policies
from ballbotnav.planning.astar import plan_sequence
from ballbotnav.planning.plan import check_plan, plan_navigation
from ballbotnav.planning.prepares import prepares, prepares_graph, screen_domains


def dom(pid, x, y, heading_deg, kind="flow", axes=(0.6, 0.5, 0.6, 0.45), h=1.0, eps=(0.05, 0.05)):
    return Domain(
        id=pid,
        kind=kind,
        goal_position=np.array([x, y], float),
        heading=math.radians(heading_deg),
        speed=0.3 if kind == "flow" else 0.0,
        semi_axes=np.array(axes, float),
        cone_length=h,
        outer_scale=1.25,
        goal_set=eps,
    )


def empty_map(obstacles=(), bounds=(-10.0, -10.0, 20.0, 20.0)):
    return Map(
        name="t",
        bounds=bounds,
        start_position=np.zeros(2),
        start_velocity=np.zeros(2),
        goal_position=np.array([10.0, 0.0]),
        obstacles=tuple(obstacles),
    )


# --- prepares on hand-built pairs ---------------------------------------------------------


def test_flow_prepares_the_next_flow_one_cone_length_ahead():
    a, b = dom("a", 0, 0, 0), dom("b", 1.1, 0, 0)
    assert prepares(a, b)
    assert not prepares(b, a)  # b's goal lies ahead of a's tip


def test_prepares_needs_proximity():
    assert not prepares(dom("a", 0, 0, 0), dom("b", 1.7, 0, 0))  # beyond the cap
    assert not prepares(dom("a", 0, 0, 0), dom("b", 0.02, 0, 0))  # in the narrow tip


def test_prepares_limits_the_heading_change():
    # The velocity error of a turn, 2 v sin(turn/2), must fit the velocity cross-section.
    assert prepares(dom("a", 0, 0, 0), dom("b", 1.1, 0, 20))
    assert not prepares(dom("a", 0, 0, 0), dom("b", 1.1, 0, 90))


def test_stop_goal_at_rest_prepares_a_flow_domain_behind_its_cap():
    stop = dom("s", 0, 0, 0, kind="stop")
    assert prepares(stop, dom("f", 1.2, 0, 0))
    # A sharp corner: after stopping, leave at 90 degrees.
    assert prepares(stop, dom("f", 0, 1.2, 90))


def test_the_whole_goal_box_must_fit_not_only_its_centre():
    a = dom("a", 0, 0, 0, eps=(0.05, 0.05))
    wide = dom("a", 0, 0, 0, eps=(0.05, 0.4))
    b = dom("b", 1.1, 0, 0)
    assert b.contains(wide.goal_state)
    assert prepares(a, b)
    assert not prepares(wide, b)


def test_prepares_graph_equals_all_pairs_brute_force():
    rng = np.random.default_rng(3)
    ds = [
        dom(
            f"p{k}",
            *rng.uniform(0, 6, 2),
            rng.uniform(-180, 180),
            h=rng.uniform(0.5, 1.5),
            kind="stop" if k % 5 == 0 else "flow",
        )
        for k in range(150)
    ]
    # Add chains so that there are links to find.
    ds += [dom(f"c{k}", 1.1 * k, 3.0, 0) for k in range(6)]
    graph = prepares_graph(ds)
    expected = {(a.id, b.id) for a, b in itertools.permutations(ds, 2) if prepares(a, b)}
    assert set(graph.edges) == expected
    assert len(expected) >= 5
    for a, b, w in graph.edges(data="weight"):
        pa, pb = graph.nodes[a]["position"], graph.nodes[b]["position"]
        assert w == pytest.approx(math.dist(pa, pb))
    assert list(graph.nodes) == [d.id for d in ds]


# --- collision filtering ------------------------------------------------------------------


def test_polygon_collision_and_clearance():
    box = shapely.box(2.5, -0.5, 3.5, 0.5)
    world = empty_map([Obstacle("box", "polygon", box)])
    # Heading +x, the footprint lies behind the tip (x in [-2, 0]); heading -x, in [0, 2].
    away, facing, covering = screen_domains(
        [dom("a", 0, 0, 0), dom("f", 0, 0, 180), dom("c", 4.5, 0, 0)], world, robot_radius=0.2
    )
    assert away.collides == () and not away.removed
    assert away.clearance == pytest.approx(dom("a", 0, 0, 0).footprint().distance(box) - 0.2)
    # 1.75 m of outer footprint behind the tip (h + s a_u) plus 0.2 m of robot stop 0.55 m
    # short of the box.
    assert not facing.removed and facing.clearance == pytest.approx(0.55, abs=0.01)
    assert covering.collides == ("box",) and covering.removed
    assert covering.clearance == pytest.approx(-0.2)
    (touching,) = screen_domains([dom("f", 0.56, 0, 180)], world, robot_radius=0.2)
    assert touching.removed


def test_circle_is_tested_exactly_with_the_robot_radius():
    d = dom("d", 0, 0, 0)
    footprint = d.footprint(outer=True)
    # Put a circle of radius 0.3 with its surface exactly 0.2 from the footprint's top.
    top = footprint.bounds[3]
    x = float(
        shapely.get_coordinates(footprint)[np.argmax(shapely.get_coordinates(footprint)[:, 1]), 0]
    )
    for gap, removed in ((0.199, True), (0.201, False)):
        circle = Obstacle("c", "circle", shapely.Point(x, top + gap + 0.3), 0.3)
        (s,) = screen_domains([d], empty_map([circle]), robot_radius=0.2)
        assert s.removed is removed
        assert s.clearance == pytest.approx(gap - 0.2, abs=1e-6)


def test_bounds_filtering():
    world = empty_map(bounds=(-3.0, -3.0, 3.0, 3.0))
    inside, edge = screen_domains([dom("i", 0.5, 0, 0), dom("e", 2.9, 0, 0)], world, 0.2)
    box = dom("i", 0.5, 0, 0).footprint().bounds
    walls = min(box[0] + 3.0, box[1] + 3.0, 3.0 - box[2], 3.0 - box[3])
    assert inside.in_bounds and not inside.removed
    assert inside.clearance == pytest.approx(walls - 0.2)  # the bounds are walls
    assert not edge.in_bounds and edge.removed and edge.collides == ()


def test_nearest_obstacle_among_circles_of_different_sizes():
    d = dom("d", 0, 0, 0)
    # The small circle's centre is nearer, the big circle's surface is nearer.
    small = Obstacle("small", "circle", shapely.Point(0, 3.0), 0.1)
    big = Obstacle("big", "circle", shapely.Point(0, -4.0), 1.9)
    (s,) = screen_domains([d], empty_map([small, big]), robot_radius=0.0)
    fp = d.footprint(outer=True)
    expected = min(
        fp.distance(shapely.Point(0, 3.0)) - 0.1, fp.distance(shapely.Point(0, -4)) - 1.9
    )
    assert s.clearance == pytest.approx(expected)


# --- A* -----------------------------------------------------------------------------------


def random_graph(seed):
    rng = np.random.default_rng(seed)
    pos = {k: rng.uniform(0, 10, 2) for k in range(60)}
    graph = nx.DiGraph()
    graph.add_nodes_from(pos)
    for a, b in itertools.permutations(pos, 2):
        dist = float(np.linalg.norm(pos[a] - pos[b]))
        if dist < 2.5 and rng.random() < 0.6:
            graph.add_edge(a, b, weight=dist)
    return graph, pos


@pytest.mark.parametrize("seed", range(5))
def test_astar_cost_equals_networkx_shortest_path(seed):
    graph, pos = random_graph(seed)
    goal_point = np.array([10.0, 10.0])
    start = {n: float(np.linalg.norm(pos[n])) for n in list(graph)[:4]}
    goals = [n for n in graph if np.linalg.norm(pos[n] - goal_point) < 3.0]
    reference = graph.copy()
    reference.add_weighted_edges_from(("S", n, c) for n, c in start.items())
    reference.add_weighted_edges_from((n, "G", 0.0) for n in goals)
    try:
        expected = nx.shortest_path_length(reference, "S", "G", weight="weight")
    except nx.NetworkXNoPath:
        with pytest.raises(NoPlanError) as info:
            plan_sequence(graph, start, goals)
        assert info.value.reason == "no-path"
        return
    slack = 3.0  # goals lie within 3 of the goal point: the heuristic must not exceed that
    route = plan_sequence(
        graph,
        start,
        goals,
        heuristic=lambda n: max(0.0, float(np.linalg.norm(pos[n] - goal_point)) - slack),
    )
    assert route.cost == pytest.approx(expected)
    assert route.path[0] in start and route.path[-1] in goals
    total = start[route.path[0]] + sum(
        graph[a][b]["weight"] for a, b in itertools.pairwise(route.path)
    )
    assert total == pytest.approx(route.cost)
    assert plan_sequence(graph, start, goals).cost == pytest.approx(expected)
    # The caller's graph is left as it was.
    assert sorted(graph.nodes) == sorted(reference.nodes - {"S", "G"})
    assert sorted(graph.edges) == sorted(
        (a, b) for a, b in reference.edges if a != "S" and b != "G"
    )


def test_plan_sequence_reasons():
    graph = nx.DiGraph([("a", "b"), ("c", "d")])
    nx.set_edge_attributes(graph, 1.0, "weight")
    with pytest.raises(NoPlanError) as info:
        plan_sequence(graph, {}, ["b"])
    assert info.value.reason == "start-not-covered"
    with pytest.raises(NoPlanError) as info:
        plan_sequence(graph, {"a": 0.0}, [])
    assert info.value.reason == "goal-not-covered"
    with pytest.raises(NoPlanError) as info:
        plan_sequence(graph, {"a": 0.0}, ["d"])
    assert info.value.reason == "no-path"
    assert sorted(graph.nodes) == ["a", "b", "c", "d"]  # the terminals are gone again
    with pytest.raises(ValueError, match="not in the graph"):
        plan_sequence(graph, {"zz": 0.0}, ["d"])
    assert plan_sequence(graph, {"a": 0.5}, ["a"]).path == ("a",)


# --- the planning call on the paper scenario ----------------------------------------------


@pytest.fixture(scope="module")
def paper():
    return load_map(data_path("maps", "paper.yaml")), load_policies(
        data_path("maps", "paper-policies.yaml")
    )


def test_paper_plan(paper):
    world, specs = paper
    plan = plan_navigation(world, specs)
    assert plan.success and plan.reason is None
    assert plan.path == (*(f"S{k}" for k in range(1, 13)), "G1")
    assert plan.removed == ("D1", "D2", "N6")
    assert plan.start_domains == ("S1", "N1")
    assert plan.goal_domains == ("G1", "G2")
    assert plan.robot_radius == pytest.approx(0.185)
    seq = plan.sequence
    expected = math.dist((0, 0), seq[0].goal_position) + sum(
        math.dist(a.goal_position, b.goal_position) for a, b in itertools.pairwise(seq)
    )
    assert plan.cost == pytest.approx(expected)
    for a, b in itertools.pairwise(seq):
        assert prepares(a, b)
    # The start lies deep in the first domain's cap, and the route keeps clear of obstacles.
    first = seq[0]
    assert -first.local(world.start_state)[0] > first.cone_length
    assert first.gauge(world.start_state) < 0.8
    clearance = {s.id: s.clearance for s in plan.screening}
    assert min(clearance[p] for p in plan.path) > 0.3


def test_paper_check_rows(paper):
    rows = {r.id: r for r in check_plan(plan_navigation(*paper))}
    assert rows["N6"].removed and rows["N6"].collides == ("A",)
    assert rows["D1"].collides == ("B",)
    assert rows["S5"].reachable and rows["S5"].reaches_goal and not rows["S5"].useless
    assert rows["N3"].reachable and not rows["N3"].reaches_goal and rows["N3"].useless
    assert rows["N9"].reaches_goal and not rows["N9"].reachable
    assert (rows["S1"].prepares, rows["S1"].prepared_by) == (1, 0)
    assert (rows["G1"].prepares, rows["G1"].prepared_by) == (0, 1)


def test_no_plan_reasons_in_words(paper):
    world, specs = paper
    flows = [s for s in specs if s.kind == "flow"]
    plan = plan_navigation(world, flows)
    assert plan.reason == "goal-not-covered" and plan.path == () and plan.cost is None
    assert "within 0.05 m of the goal (10, 10)" in plan.message
    far = [s for s in specs if s.id not in ("S1", "N1")]
    plan = plan_navigation(world, far)
    assert plan.reason == "start-not-covered"
    assert "(0, 0, 0, 0)" in plan.message
    broken = [s for s in specs if s.id != "S7"]
    plan = plan_navigation(world, broken)
    assert plan.reason == "no-path"
    assert "S1, N1" in plan.message and "G1, G2" in plan.message
    error = plan.no_plan_error()
    assert error.reason == "no-path" and str(error).startswith("no plan: ")


def test_removed_start_domain_is_named(paper):
    world, specs = paper
    blocked = Map(
        name="blocked",
        bounds=world.bounds,
        start_position=world.start_position,
        start_velocity=world.start_velocity,
        goal_position=world.goal_position,
        obstacles=(Obstacle("C", "circle", shapely.Point(0.6, 0.6), 0.2),),
    )
    plan = plan_navigation(blocked, specs)
    assert plan.reason == "start-not-covered"
    assert "S1 (hits obstacle C)" in plan.message and "N1 (hits obstacle C)" in plan.message
