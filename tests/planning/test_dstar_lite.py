"""D* Lite (ballbotnav.planning.dstar_lite) against networkx's shortest paths, under random
changes."""

from __future__ import annotations

import doctest
import itertools
import math
import random

import networkx as nx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ballbotnav.errors import NoPlanError
from ballbotnav.planning import dstar_lite
from ballbotnav.planning.dstar_lite import DStarLite

INF = math.inf

# --- the reference: Dijkstra from a virtual source over the current costs -----------------


def reference_cost(costs, starts, goals):
    """Cheapest entry cost plus path cost from any start to any goal (inf if none)."""
    ref = nx.DiGraph()
    ref.add_weighted_edges_from((u, v, w) for (u, v), w in costs.items() if w < INF)
    ref.add_weighted_edges_from(("source", s, e) for s, e in starts.items())
    ref.add_weighted_edges_from((g, "sink", 0.0) for g in goals)
    try:
        return nx.dijkstra_path_length(ref, "source", "sink")
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return INF


def close(a, b):
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def check(planner, costs, starts, goals):
    """D* Lite's answer equals the reference; its path is valid and costs what it reports.

    Returns the path (empty when there is none).
    """
    for (u, v), w in costs.items():
        assert planner.edge_cost(u, v) == w
    if not goals:
        expected_reason = "goal-not-covered"
    elif not starts:
        expected_reason = "start-not-covered"
    else:
        expected = reference_cost(costs, starts, goals)
        expected_reason = "no-path" if expected == INF else None
    if expected_reason is not None:
        for query in (planner.cost, planner.path):
            with pytest.raises(NoPlanError) as info:
                query()
            assert info.value.reason == expected_reason
        return ()
    cost = planner.cost()
    assert close(cost, expected), (cost, expected)
    path = planner.path()
    assert path[0] in starts
    assert path[-1] in goals
    assert len(set(path)) == len(path)  # simple: the fewest edges among the cheapest paths
    for a, b in itertools.pairwise(path):
        assert costs.get((a, b), INF) < INF
    walked = starts[path[0]] + sum(costs[a, b] for a, b in itertools.pairwise(path))
    assert close(walked, cost), (walked, cost)
    return path


# --- random problems ----------------------------------------------------------------------

# Zero and small integers give zero-cost edges and many ties; values that are not dyadic give
# rounding; 5e-324 and 1e-17 are too small to change a sum (zero-cost edges and these break
# D* Lite unless costs count edges as well). One draw each keeps the generation fast.
ODD = [0.1, 0.7, 1 / 3, math.pi, 2.0**-30, 1e-17, 5e-324]
plain_weight = st.sampled_from([0.0, 0.0, 1.0, 1.0, 2.0, 3.0, 0.5, 2.5, 7.25, *ODD])
extra_weight = st.sampled_from([0.0, 0.0, 0.0, 0.5, 1.0, 0.25, *ODD])
entry_cost = st.sampled_from([0.0, 0.0, 1.0, 2.0, 0.3, 4.5, 1e-17])


def sometimes_empty(draw, strategy, empty):
    """Draw from ``strategy``; one time in eight, ``empty`` instead."""
    return empty if draw(st.integers(0, 7)) == 0 else draw(strategy)


@st.composite
def problems(draw, heuristic=None):
    """A graph, starts, goals, an optional heuristic and a sequence of operations.

    Operations are ``("move", starts)``, ``("edge", u, v, extra)`` (any pair; ``extra`` None
    blocks the edge), ``("block", k)`` (the k-th edge of the current cheapest path, so that
    the plan must be repaired) and ``("restore", k, extra)`` (the k-th blocked edge). An edge's
    cost is ``extra``, or with a heuristic the distance between its ends plus ``extra``.
    """
    n = draw(st.integers(1, 30))
    node = st.integers(0, n - 1)
    # Edges mostly between nearby indices (long paths, many alternatives), a few anywhere.
    size = draw(st.integers(n, 3 * n))
    local = draw(st.lists(st.integers(0, 7 * n - 1), min_size=size, max_size=size))
    pairs = [(c // 7, (c // 7 + c % 7 - 3) % n) for c in local]
    pairs += draw(st.lists(st.tuples(node, node), max_size=n // 2 + 1))
    positions = None
    if heuristic if heuristic is not None else draw(st.booleans()):
        # Nodes on a coarse grid (coincident ones give zero-distance edges); every cost is at
        # least the distance, so the distance is an admissible, consistent heuristic.
        grid = st.tuples(st.integers(0, 9), st.integers(0, 9))
        positions = draw(st.lists(grid, min_size=n, max_size=n))

    def distance(a, b):
        (xa, ya), (xb, yb) = positions[a], positions[b]
        return math.hypot(xa - xb, ya - yb)

    def cost_of(u, v, extra):
        if extra is None:
            return INF
        return extra if positions is None else distance(u, v) + extra

    extras = plain_weight if positions is None else extra_weight
    costs = {(u, v): cost_of(u, v, draw(extras)) for u, v in pairs}
    start_sets = st.dictionaries(node, entry_cost, min_size=1, max_size=4)
    starts = sometimes_empty(draw, start_sets, {})
    goals = sometimes_empty(draw, st.lists(node, min_size=1, max_size=3), [])
    extra_or_block = st.one_of(st.none(), extras, extras)
    operation = st.one_of(
        st.tuples(st.just("move"), st.one_of(*[start_sets] * 5, st.just({}))),
        st.tuples(st.just("move"), start_sets),
        st.tuples(st.just("edge"), node, node, extra_or_block),
        st.tuples(st.just("block"), st.integers(0, 30)),
        st.tuples(st.just("block"), st.integers(0, 30)),
        st.tuples(st.just("restore"), st.integers(0, 30), extras),
    )
    size = draw(st.integers(0, 25))
    operations = draw(st.lists(operation, min_size=size, max_size=size))
    return n, costs, starts, goals, (distance if positions else None), cost_of, operations


def graph_of(n, costs):
    graph = nx.DiGraph()
    graph.add_nodes_from(range(n))
    graph.add_weighted_edges_from((u, v, w) for (u, v), w in costs.items())
    return graph


@settings(max_examples=250, deadline=None)
@given(problems())
def test_matches_networkx_after_every_change(problem):
    """Costs with ties, zeros and rounding; half the problems with a heuristic."""
    run_and_check(problem)


@settings(max_examples=300, deadline=None)
@given(problems(heuristic=True))
def test_matches_networkx_with_a_heuristic_as_the_start_moves(problem):
    """With a heuristic the keys depend on the starts: moves exercise the key modifier k_m."""
    run_and_check(problem)


def run_and_check(problem):
    """Build the planner, apply the operations and check the answer after each one."""
    n, costs, starts, goals, heuristic, cost_of, operations = problem
    graph = graph_of(n, costs)
    before = nx.to_dict_of_dicts(graph)
    planner = DStarLite(graph, starts, goals, heuristic=heuristic)
    costs = dict(costs)
    path = check(planner, costs, starts, goals)
    for kind, *arguments in operations:
        if kind == "move":
            (starts,) = arguments
            planner.move_start(starts)
            path = check(planner, costs, starts, goals)
            continue
        if kind == "edge":
            u, v, extra = arguments
        elif kind == "block":
            if len(path) < 2:
                continue
            (k,) = arguments
            u, v = path[k % (len(path) - 1)], path[k % (len(path) - 1) + 1]
            extra = None
        else:
            blocked = sorted(e for e, w in costs.items() if w == INF)
            if not blocked:
                continue
            k, extra = arguments
            u, v = blocked[k % len(blocked)]
        cost = cost_of(u, v, extra)
        if (u, v) in costs or cost < INF:
            costs[u, v] = cost
        planner.update_edge_cost(u, v, cost)
        path = check(planner, costs, starts, goals)
    assert nx.to_dict_of_dicts(graph) == before  # the planner works on its own copy


# --- hand-made cases ----------------------------------------------------------------------


@pytest.mark.parametrize("tiny", [0.0, 1e-17])
def test_blocking_below_a_zero_cost_cycle_is_noticed(tiny):
    """a ⇄ b cost (almost) nothing; each could claim the other's stale distance to the goal."""
    graph = nx.DiGraph()
    graph.add_weighted_edges_from(
        [("a", "b", tiny), ("b", "a", tiny), ("b", "goal", 1.0), ("a", "goal", 5.0)]
    )
    planner = DStarLite(graph, {"a": 0.0}, ["goal"])
    assert planner.path() == ("a", "b", "goal")
    planner.update_edge_cost("b", "goal", INF)
    assert planner.path() == ("a", "goal")
    assert planner.cost() == 5.0
    planner.update_edge_cost("a", "goal", INF)
    with pytest.raises(NoPlanError, match="no path from a start node to a goal node"):
        planner.cost()


def test_rounding_of_the_heuristic_does_not_stop_the_search_early():
    """Found by the property test: g + H of node 1 (on the path) is an ulp above g(s*).

    Keys sum H (from the start) and g (to the goal) in another order than g(s*) sums the
    same path, so the paper's stopping test TopKey >= key(s*) skipped the blocked node.
    """
    positions = {1: (1.0, 1.0), 9: (0.0, 0.0), 0: (0.0, 0.0)}

    def distance(a, b):
        return math.dist(positions[a], positions[b])

    graph = nx.DiGraph()
    graph.add_weighted_edges_from([(9, 1, math.sqrt(2)), (1, 0, math.sqrt(2))])
    planner = DStarLite(graph, {1: 2.0, 9: 0.3}, [0], heuristic=distance)
    assert planner.path() == (9, 1, 0)
    planner.update_edge_cost(1, 0, INF)
    with pytest.raises(NoPlanError, match="no path"):
        planner.cost()


def test_a_start_that_is_a_goal_costs_its_entry():
    graph = nx.DiGraph([("a", "b")])
    planner = DStarLite(graph, {"a": 3.0, "b": 0.5}, ["b"])
    assert planner.path() == ("b",)
    assert planner.cost() == 0.5


# --- incremental work ---------------------------------------------------------------------


def grid_graph(size, seed=4):
    """A size x size grid, edges both ways between neighbours, random costs in [1, 2)."""
    rng = random.Random(seed)
    graph = nx.DiGraph()
    for x, y in itertools.product(range(size), repeat=2):
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            if 0 <= x + dx < size and 0 <= y + dy < size:
                graph.add_edge((x, y), (x + dx, y + dy), weight=1.0 + rng.random())
    return graph


def manhattan(a, b):
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


@pytest.mark.parametrize("heuristic", [None, manhattan], ids=["h=0", "manhattan"])
def test_repairs_expand_fewer_nodes_than_fresh_searches(heuristic):
    """The robot walks its plan; at each step the next hand-over ahead of it is blocked.

    The first search expands most of the 900 nodes; each repair (move the start one node,
    block one edge) must expand far fewer nodes than a new search over the changed graph (in
    total 60 against 12822 without a heuristic), and give the same cost.
    """
    size = 30
    graph = grid_graph(size)
    goal = (size - 1, size - 1)
    planner = DStarLite(graph, {(0, 0): 0.0}, [goal], heuristic=heuristic)
    first = planner.expanded
    planner.path()
    first = planner.expanded - first
    incremental = fresh = 0
    for _ in range(15):
        path = planner.path()
        here = path[1]
        planner.move_start({here: 0.0})
        ahead = planner.path()
        if len(ahead) < 2:
            break
        planner.update_edge_cost(ahead[0], ahead[1], INF)
        graph[ahead[0]][ahead[1]]["weight"] = INF
        before = planner.expanded
        cost = planner.cost()
        incremental += planner.expanded - before
        new = DStarLite(graph, {here: 0.0}, [goal], heuristic=heuristic)
        assert close(new.cost(), cost)
        assert close(
            cost, reference_cost(nx.get_edge_attributes(graph, "weight"), {here: 0}, [goal])
        )
        fresh += new.expanded
    assert first > size * size / 4
    assert incremental < fresh / 5, (incremental, fresh)


# --- errors a caller can see --------------------------------------------------------------


def small_graph():
    return nx.DiGraph([(0, 1, {"weight": 1.0}), (1, 2, {"weight": 2.0})])


@pytest.mark.parametrize(
    ("build", "error", "message"),
    [
        (lambda: DStarLite(nx.Graph([(0, 1)]), {0: 0.0}, [1]), TypeError, "got Graph"),
        (lambda: DStarLite(nx.MultiDiGraph([(0, 1)]), {0: 0.0}, [1]), TypeError, "MultiDiGraph"),
        (
            lambda: DStarLite(nx.DiGraph([(0, 1, {"weight": -1.0})]), {0: 0.0}, [1]),
            ValueError,
            r"the 'weight' of edge \(0, 1\) is -1.0; expected a number >= 0 \(or inf\)",
        ),
        (
            lambda: DStarLite(nx.DiGraph([(0, 1, {"cost": "far"})]), {0: 0}, [1], weight="cost"),
            ValueError,
            r"the 'cost' of edge \(0, 1\) is 'far'; expected a number >= 0",
        ),
        (
            lambda: DStarLite(small_graph(), {9: 0.0}, [2]),
            ValueError,
            r"start nodes not in the graph: \[9\]",
        ),
        (
            lambda: DStarLite(small_graph(), {0: 0.0}, [2, 7]),
            ValueError,
            r"goal nodes not in the graph: \[7\]",
        ),
        (
            lambda: DStarLite(small_graph(), {0: INF}, [2]),
            ValueError,
            "the entry cost of start 0 is inf; expected a finite number >= 0",
        ),
        (
            lambda: DStarLite(small_graph(), {0: math.nan}, [2]),
            ValueError,
            "the entry cost of start 0 is nan",
        ),
        (
            lambda: DStarLite(small_graph(), {0: 0.0}, [2]).update_edge_cost(0, 5, 1.0),
            ValueError,
            r"edge nodes not in the graph: \[5\]",
        ),
        (
            lambda: DStarLite(small_graph(), {0: 0.0}, [2]).update_edge_cost(0, 1, -2.0),
            ValueError,
            r"the cost of edge \(0, 1\) is -2.0",
        ),
        (
            lambda: DStarLite(small_graph(), {0: 0.0}, [2]).move_start({0: -1.0}),
            ValueError,
            "the entry cost of start 0 is -1.0",
        ),
        (
            lambda: DStarLite(small_graph(), {0: 0.0}, [2], heuristic=lambda a, b: -1.0).cost(),
            ValueError,
            r"heuristic\(0, 2\) is -1.0; expected a finite number >= 0",
        ),
    ],
)
def test_bad_input_is_reported(build, error, message):
    with pytest.raises(error, match=message):
        build()


@pytest.mark.parametrize(
    ("starts", "goals", "reason", "message"),
    [
        ({0: 0.0}, [], "goal-not-covered", "no goal node"),
        ({}, [2], "start-not-covered", "no start node"),
        ({2: 0.0}, [0], "no-path", "no path from a start node to a goal node"),
    ],
)
def test_no_plan_is_raised_with_its_reason(starts, goals, reason, message):
    planner = DStarLite(small_graph(), starts, goals)
    for query in (planner.cost, planner.path):
        with pytest.raises(NoPlanError, match=message) as info:
            query()
        assert info.value.reason == reason


def test_docstring_examples_run():
    result = doctest.testmod(dstar_lite, raise_on_error=False)
    assert result.attempted > 0
    assert result.failed == 0
