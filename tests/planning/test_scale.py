"""The planner's fast paths (issue 19 §1) against the straightforward ones they replace, on a
few thousand random policies: the domains' arrays built from the specs, the compiled
prepares links, A* on arrays and the planning call made on arrays, each giving the same
numbers, the same removed set, the same edges in the same order and the same plan.

The references are built here from the definitions: every footprint measured against every
obstacle with shapely, ``G(i) ⊂ D(j)`` as its 16 corners in D(j) (numpy, no tip test, with
:func:`prepares` itself on a sample of the pairs), networkx's A* on a networkx graph.
"""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest
import shapely
from scipy.spatial import cKDTree

from ballbotnav.errors import NoPlanError
from ballbotnav.geometry.domains import (
    Domain,
    DomainArrays,
    goal_set_corners,
    inside_local,
    to_local,
)
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map
from ballbotnav.planning.astar import plan_sequence, plan_sequence_arrays
from ballbotnav.planning.plan import plan_navigation
from ballbotnav.planning.prepares import prepares, prepares_graph, prepares_links

SIDE = 40.0


def _specs(n: int, seed: int) -> list[PolicySpec]:
    """Chains of flow policies turning a little per link (so that many link), stop policies
    among them, and policies scattered at random; shapes, goal sets and speeds vary."""
    rng = np.random.default_rng(seed)
    specs = []
    while len(specs) < n:
        x, y = rng.uniform(2, SIDE - 2, 2)
        heading = rng.uniform(-180, 180)
        axes = tuple(rng.uniform([0.4, 0.3, 0.4, 0.3], [0.8, 0.6, 0.8, 0.6]).round(3))
        h = float(rng.choice([0.8, 1.0, 1.2]))
        eps = float(rng.choice([0.03, 0.05, 0.08]))
        for _ in range(int(rng.integers(1, 12))):
            stop = rng.random() < 0.1
            specs.append(
                PolicySpec(
                    id=f"P{len(specs)}",
                    kind="stop" if stop else "flow",
                    goal=(round(float(x), 3), round(float(y), 3)),
                    heading=round(float(heading), 1),
                    speed=0.0 if stop else float(rng.choice([0.2, 0.3])),
                    ellipsoid=axes,
                    cone_length=h,
                    outer_scale=float(rng.choice([1.25, 1.75])),
                    goal_set=(eps, eps),
                )
            )
            step = rng.uniform(0.6, 1.1)
            x += step * math.cos(math.radians(heading))
            y += step * math.sin(math.radians(heading))
            heading += rng.uniform(-8, 8)
    return specs[:n]


def _world(seed: int) -> Map:
    rng = np.random.default_rng(seed)
    obstacles = [
        Obstacle(f"c{k}", "circle", shapely.Point(*rng.uniform(0, SIDE, 2)), rng.uniform(0.2, 1))
        for k in range(12)
    ]
    obstacles += [
        Obstacle(f"q{k}", "polygon", shapely.box(x, y, x + 0.8, y + 0.8))
        for k, (x, y) in enumerate(rng.uniform(0, SIDE, (12, 2)))
    ]
    return Map(
        name="random",
        bounds=(0.0, 0.0, SIDE, SIDE),
        start_position=np.array([5.0, 5.0]),
        start_velocity=np.zeros(2),
        goal_position=np.array([35.0, 35.0]),
        obstacles=tuple(obstacles),
    )


def _links_by_definition(arrays: DomainArrays) -> list[tuple[int, int]]:
    """Every (i, j), i != j, whose 16 goal-set corners of i lie in D(j), sorted: the pairs
    within twice the largest reach, tested in numpy without the tip shortcut."""
    reach = 2.0 * float(arrays.reach().max()) + 1.0
    pairs = cKDTree(arrays.goal_position).query_pairs(reach, output_type="ndarray")
    i = np.concatenate([pairs[:, 0], pairs[:, 1]])
    j = np.concatenate([pairs[:, 1], pairs[:, 0]])
    corners = goal_set_corners(
        arrays.goal_position[i], arrays.goal_velocity[i], arrays.heading[i], arrays.goal_set[i]
    )
    local = to_local(
        corners,
        arrays.goal_position[j][:, None, :],
        arrays.goal_velocity[j][:, None, :],
        arrays.heading[j][:, None],
    )
    inside = inside_local(local, arrays.semi_axes[j][:, None, :], arrays.cone_length[j][:, None])
    linked = inside.all(axis=1)
    return sorted(zip(i[linked].tolist(), j[linked].tolist(), strict=True))


@pytest.fixture(scope="module")
def scene():
    specs = _specs(3000, seed=1)
    return _world(2), specs, [Domain.from_policy(s) for s in specs]


def test_arrays_from_the_specs_are_those_of_their_domains(scene) -> None:
    _, specs, domains = scene
    fast, slow = DomainArrays.from_specs(specs), DomainArrays.from_domains(domains)
    assert fast.ids == slow.ids
    for name in ("goal_position", "goal_velocity", "heading", "semi_axes", "cone_length"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    for name in ("outer_scale", "goal_set"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    empty = DomainArrays.from_specs([])
    assert len(empty) == 0 and empty.goal_position.shape == (0, 2)


def test_compiled_links_are_the_definition_s(scene) -> None:
    _, _, domains = scene
    arrays = DomainArrays.from_domains(domains)
    links = prepares_links(arrays)
    pairs = list(zip(links.source.tolist(), links.target.tolist(), strict=True))
    expected = _links_by_definition(arrays)
    assert len(expected) > 2000  # the chains link
    assert pairs == expected
    weight = np.linalg.norm(
        arrays.goal_position[links.source] - arrays.goal_position[links.target], axis=1
    )
    np.testing.assert_array_equal(links.weight, weight)
    # prepares() itself, on a sample of the links and of the near pairs that do not link.
    rng = np.random.default_rng(0)
    for k in rng.choice(len(pairs), 300, replace=False):
        a, b = pairs[k]
        assert prepares(domains[a], domains[b])
    linked = set(pairs)
    near = cKDTree(arrays.goal_position).query_pairs(2.0, output_type="ndarray")
    unlinked = [(a, b) for a, b in near.tolist() if (a, b) not in linked]
    assert len(unlinked) > 300
    for k in rng.choice(len(unlinked), 300, replace=False):
        a, b = unlinked[k]
        assert not prepares(domains[a], domains[b])


def test_links_need_not_share_a_cell_and_skip_a_policy_s_own_goal() -> None:
    """Goals on either side of a cell boundary, far apart in the hashing order, two policies
    with the same goal (tested both ways, neither against itself) and one far away."""
    shape = ((0.6, 0.5, 0.6, 0.45), 1.0, 1.25, (0.05, 0.05))
    specs = [
        PolicySpec("a", "flow", (0.999, 0.0), 0.0, 0.3, *shape),
        PolicySpec("b", "flow", (2.05, 0.0), 0.0, 0.3, *shape),
        PolicySpec("c", "stop", (2.05, 0.0), 0.0, 0.0, *shape),
        PolicySpec("far", "stop", (1e5, -3e4), 0.0, 0.0, *shape),
    ]
    arrays = DomainArrays.from_specs(specs)
    links = prepares_links(arrays)
    pairs = list(zip(links.source.tolist(), links.target.tolist(), strict=True))
    assert pairs == _links_by_definition(arrays) == [(0, 1), (0, 2)]
    assert links.candidates == 6  # a, b and c within each other's reach, both ways


def _graph_by_definition(domains: list[Domain], world: Map, radius: float):
    """The kept domains (every footprint against every obstacle and the bounds) and their
    prepares graph as networkx, edges by the definition, inserted in order."""
    footprints = DomainArrays.from_domains(domains).footprints(outer=True)
    gaps = np.array([shapely.distance(footprints, o.core) - o.inflation for o in world.obstacles])
    touching = (np.maximum(gaps, 0.0) <= radius).any(axis=0)
    box = shapely.bounds(footprints)
    xmin, ymin, xmax, ymax = world.bounds
    walls = np.min([box[:, 0] - xmin, box[:, 1] - ymin, xmax - box[:, 2], ymax - box[:, 3]], 0)
    kept = [d for d, t, w in zip(domains, touching, walls, strict=True) if not t and w >= radius]
    arrays = DomainArrays.from_domains(kept)
    graph = nx.DiGraph()
    graph.add_nodes_from(d.id for d in kept)
    for a, b in _links_by_definition(arrays):
        pa, pb = kept[a].goal_position, kept[b].goal_position
        graph.add_edge(kept[a].id, kept[b].id, weight=float(np.linalg.norm(pa - pb)))
    return kept, graph


def test_the_planning_call_is_the_straightforward_one(scene) -> None:
    world, specs, domains = scene
    plan = plan_navigation(world, specs)
    radius = plan.robot_radius
    kept, graph = _graph_by_definition(domains, world, radius)
    removed = sorted({d.id for d in domains} - {d.id for d in kept})
    assert plan.removed == tuple(removed) and 100 < len(removed) < 2000
    assert plan.kept == len(kept)
    assert list(plan.graph.edges) == list(graph.edges)
    for (a, b, w), (_, _, want) in zip(
        plan.graph.edges(data="weight"), graph.edges(data="weight"), strict=True
    ):
        assert w == pytest.approx(want, rel=1e-15), (a, b)
    assert list(plan.graph.nodes) == [d.id for d in kept]
    # The search: networkx's A* on the networkx graph, from the same terminals.
    state = world.start_state
    start = {
        d.id: math.hypot(*(d.goal_position - world.start_position))
        for d in kept
        if d.contains(state)
    }
    goals = [
        d.id
        for d in kept
        if d.kind == "stop" and np.linalg.norm(d.goal_position - world.goal_position) <= 0.05
    ]
    assert plan.start_domains == tuple(start) and plan.goal_domains == tuple(goals)
    # The domains, screening and graph made on demand are those of the straightforward call.
    assert [vars(d).keys() for d in plan.domains[:3]] == [vars(d).keys() for d in domains[:3]]
    for a, b in zip(plan.domains, domains, strict=True):
        assert a.id == b.id and np.array_equal(a.goal_position, b.goal_position)
    screening = {s.id: s for s in plan.screening}
    assert {p for p, s in screening.items() if s.removed} == set(removed)
    assert plan.screening_of(removed[0]) == screening[removed[0]]


def _chain_world() -> tuple[Map, list[PolicySpec]]:
    """A start, a goal, a chain of flow policies and a stop between them, among random ones."""
    specs = _specs(2000, seed=4)
    shape = ((0.6, 0.5, 0.6, 0.45), 1.0, 1.25, (0.05, 0.05))
    chain = [PolicySpec(f"L{k}", "flow", (6.0 + 1.1 * k, 5.0), 0.0, 0.3, *shape) for k in range(25)]
    stop = PolicySpec("G", "stop", (33.4, 5.0), 0.0, 0.0, *shape)
    world = Map(
        name="chain",
        bounds=(0.0, 0.0, SIDE, SIDE),
        start_position=np.array([5.0, 5.0]),
        start_velocity=np.zeros(2),
        goal_position=np.array([33.4, 5.0]),
    )
    return world, [*specs[:1000], *chain, stop, *specs[1000:]]


def test_the_plan_is_networkx_s_astar_on_the_prepares_graph() -> None:
    world, specs = _chain_world()
    plan = plan_navigation(world, specs)
    assert plan.success and plan.path[-1] == "G" and len(plan.path) > 10
    positions = {s.id: s.goal for s in specs}

    def h(node):
        return max(0.0, math.dist(positions[node], world.goal_position) - world.goal_tolerance)

    start = {p: math.dist(world.start_position, positions[p]) for p in plan.start_domains}
    route = plan_sequence(plan.graph, start, plan.goal_domains, heuristic=h)
    assert plan.path == route.path and plan.cost == route.cost
    assert plan.step_costs == route.steps and math.isclose(sum(plan.step_costs), plan.cost)


def _random_graph(seed: int) -> tuple[int, list[int], list[int], list[float]]:
    """A random DAG-ish graph with integer weights: many equal-cost paths (ties)."""
    rng = np.random.default_rng(seed)
    n = 60
    edges = sorted({(int(a), int(b)) for a, b in rng.integers(0, n, (300, 2)) if a != b})
    weights = [float(rng.integers(1, 4)) for _ in edges]
    indptr = np.searchsorted([a for a, _ in edges], np.arange(n + 1)).tolist()
    return n, indptr, [b for _, b in edges], weights


@pytest.mark.parametrize("seed", range(20))
def test_astar_on_arrays_is_networkx_s_ties_included(seed: int) -> None:
    n, indptr, targets, weights = _random_graph(seed)
    graph = nx.DiGraph()
    graph.add_nodes_from(range(n))
    for a in range(n):
        for k in range(indptr[a], indptr[a + 1]):
            graph.add_edge(a, targets[k], weight=weights[k])
    rng = np.random.default_rng(100 + seed)
    start = {int(s): float(rng.integers(0, 3)) for s in rng.choice(n, 4, replace=False)}
    goals = [int(g) for g in rng.choice(n, 3, replace=False)]
    # Whole numbers (0 or 1, 0 at the goals: admissible with weights of at least 1), so that
    # many entries of the queue tie and the order they were pushed in decides.
    estimate = rng.integers(0, 2, n).astype(float)
    estimate[goals] = 0.0
    estimate = estimate.tolist() if seed % 2 else [0.0] * n

    def h(node):
        return estimate[node]

    try:
        expected = plan_sequence(graph, start, goals, heuristic=h)
    except NoPlanError as exc:
        with pytest.raises(NoPlanError) as info:
            plan_sequence_arrays(indptr, targets, weights, start, goals, heuristic=h)
        assert info.value.reason == exc.reason
        return
    got = plan_sequence_arrays(indptr, targets, weights, start, goals, heuristic=h)
    assert (got.path, got.cost, got.steps) == (expected.path, expected.cost, expected.steps)
    assert got == plan_sequence_arrays(indptr, targets, weights, start, goals, heuristic=h)


def test_astar_on_arrays_reasons() -> None:
    indptr, targets, weights = [0, 1, 1, 2, 2], [1, 3], [1.0, 1.0]
    for start, goals, reason in [({}, [1], "start-not-covered"), ({0: 0.0}, [], "goal-not-covered"),
                                 ({0: 0.0}, [3], "no-path")]:  # fmt: skip
        with pytest.raises(NoPlanError) as info:
            plan_sequence_arrays(indptr, targets, weights, start, goals)
        assert info.value.reason == reason
    route = plan_sequence_arrays(indptr, targets, weights, {0: 0.5}, [0, 1])
    assert (route.path, route.cost, route.steps) == ((0,), 0.5, (0.5,))


def test_prepares_graph_is_the_links_graph(scene) -> None:
    _, _, domains = scene
    graph = prepares_graph(domains[:500])
    arrays = DomainArrays.from_domains(domains[:500])
    links = prepares_links(arrays)
    ids = arrays.ids
    assert list(graph.edges(data="weight")) == [
        (ids[a], ids[b], w)
        for a, b, w in zip(
            links.source.tolist(), links.target.tolist(), links.weight.tolist(), strict=True
        )
    ]
    assert list(itertools.islice(graph.nodes(data=True), 1)) == [
        (ids[0], {"kind": domains[0].kind, "position": tuple(domains[0].goal_position.tolist())})
    ]
