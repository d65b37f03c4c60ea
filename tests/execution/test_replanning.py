"""Replanning with D* Lite from wherever a disturbance leaves the robot (Sec. IV-D)."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest

from ballbotnav.dynamics.model import Ballbot, external_state, upright_states
from ballbotnav.execution.disturbances import Disturbances, Push
from ballbotnav.execution.executor import execute
from ballbotnav.execution.modes import Outcome
from ballbotnav.execution.replanning import GraphReplanner
from ballbotnav.execution.simulation import execute_plan, simulate
from ballbotnav.geometry.domains import Domain
from ballbotnav.io.files import data_path
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.plan import plan_navigation

SCENARIO = load_scenario(data_path("maps", "paper.yaml"), data_path("maps", "paper-policies.yaml"))
PLAN = plan_navigation(SCENARIO.map, SCENARIO.policies, SCENARIO.robot)
R = SCENARIO.robot.ball_radius


def _cost(path: list[str], state: np.ndarray) -> float:
    first = PLAN.domain(path[0])
    entry = math.dist(state[:2], first.goal_position)
    return entry + sum(PLAN.graph[a][b]["weight"] for a, b in itertools.pairwise(path))


def test_replanning_from_the_start_finds_the_a_star_plan() -> None:
    replanner = GraphReplanner(PLAN)
    path = [replanner.domains[i].id for i in replanner.replan(SCENARIO.map.start_state)]
    assert _cost(path, SCENARIO.map.start_state) == pytest.approx(PLAN.cost)
    assert path[-1] in PLAN.goal_domains


def test_replanned_paths_are_cheapest_prepares_chains_from_the_state() -> None:
    replanner = GraphReplanner(PLAN)
    rng = np.random.default_rng(0)
    for pid in ("S4", "S9", "N10"):
        state = PLAN.domain(pid).sample(1, rng)[0]
        path = [replanner.domains[i].id for i in replanner.replan(state)]
        assert PLAN.domain(path[0]).contains(state)
        assert all(PLAN.graph.has_edge(a, b) for a, b in itertools.pairwise(path))
        assert path[-1] in PLAN.goal_domains
        # Cheapest over every start domain containing the state.
        best = min(
            math.dist(state[:2], d.goal_position)
            + nx.shortest_path_length(PLAN.graph, d.id, goal, weight="weight")
            for d in replanner.domains
            if d.contains(state)
            for goal in PLAN.goal_domains
            if nx.has_path(PLAN.graph, d.id, goal)
        )
        assert _cost(path, state) == pytest.approx(best)


def test_no_domain_or_a_broken_chain_gives_no_path() -> None:
    replanner = GraphReplanner(PLAN)
    assert replanner.replan(np.array([-1.5, 11.0, 0.0, 0.0])) is None
    # The north-west chain is broken where N6 was removed: from N3, no path.
    state = PLAN.domain("N3").goal_state - np.array([0.6, 0.6, 0.0, 0.0]) / math.sqrt(2) * 0.5
    covering = {d.id for d in replanner.domains if d.contains(state)}
    assert "N3" in covering and covering <= {"N1", "N2", "N3", "N4", "N5"}
    assert replanner.replan(state) is None


def test_a_push_that_throws_the_robot_off_its_path_is_recovered() -> None:
    """60 N for 0.5 s pushes the robot out of its domains: it balances to a stop, finds a
    domain again and still reaches the goal."""
    start = upright_states(SCENARIO.map.start_state, R)
    run = execute_plan(SCENARIO, PLAN, start, pushes=[[Push(20.0, 60.0, 0.0, 0.5)]])
    assert run.outcome[0] == Outcome.REACHED
    kinds = [e.kind for e in run.events[0]]
    assert "recover" in kinds
    final = external_state(run.final_state[0], R)
    assert math.dist(final[:2], SCENARIO.map.goal_position) <= SCENARIO.map.goal_tolerance


def test_a_robot_that_stops_outside_every_domain_is_lost() -> None:
    """Pushed out of its only (small) domain, the robot balances to a stop; no domain contains
    it there, so the run ends lost (after the recovery, not at the push). Without a replanner
    the run ends at the push."""
    bot = Ballbot(SCENARIO.robot)
    small = Domain(
        id="small",
        kind="stop",
        goal_position=np.array([0.5, 0.0]),
        heading=0.0,
        speed=0.0,
        semi_axes=np.array([0.3, 0.2, 0.6, 0.4]),
        cone_length=0.3,
        outer_scale=1.25,
        goal_set=(0.05, 0.05),
    )
    start = upright_states([0.0, 0.0, 0.0, 0.0], R)
    assert small.contains(external_state(start, R))[0]

    class OnlyThisDomain:
        """A replanner that knows one domain and no rest point."""

        domains = (small,)

        def replan(self, external: np.ndarray, goal: int | None = None) -> list[int] | None:
            return [0] if small.contains(external) else None

        def rest_point(self, external: np.ndarray, clear: object = None) -> np.ndarray | None:
            return None

        def shortcut(
            self, external: np.ndarray, goal: object = None, clear: object = None
        ) -> np.ndarray | None:
            return None

    # A long sideways push: the robot leaves D' across its side and is held (leaning into the
    # push) where no domain contains it at rest.
    push = [[Push(0.5, 0.0, 30.0, 3.0)]]
    run = execute(bot, [small], start, pushes=push, replanner=OnlyThisDomain())
    assert run.outcome[0] == Outcome.LOST
    kinds = [e.kind for e in run.events[0]]
    assert "recover" in kinds and kinds[-1] == "recover"
    assert run.end_time[0] > run.events[0][-1].t + 0.5
    final = external_state(run.final_state[0], R)
    assert np.linalg.norm(final[2:]) < 0.02 and not small.contains(final)
    plain = execute(bot, [small], start, pushes=push)
    assert plain.outcome[0] == Outcome.LOST and plain.end_time[0] < run.events[0][0].t + 0.1
    assert plain.events[0] == []


def test_simulate_replans_and_records_it() -> None:
    pushes = (Push(20.0, 40.0, 0.0, 0.5), Push(30.0, 0.0, 50.0, 0.5))
    sim = simulate(SCENARIO, disturbances=Disturbances(pushes=pushes))
    assert sim.outcome is Outcome.REACHED
    events = [e.kind for e in sim.execution.events[0]]
    assert "recover" in events or "replan" in events


def test_rest_points_are_reachable_rest_states_of_useful_domains() -> None:
    replanner = GraphReplanner(PLAN)
    here = np.array([1.83, 0.34, 0.0, 0.0])  # where a 30 N push at 5.85 s leaves the robot
    assert replanner.replan(here) is None
    rest = replanner.rest_point(here)
    assert rest is not None
    path = replanner.replan(np.r_[rest, 0.0, 0.0])
    assert path and replanner.domains[path[-1]].id in PLAN.goal_domains


def test_ten_random_pushes_all_recovered() -> None:
    """Ten seeded random pushes (10-40 N, 0.5 s, random time and direction), one per run, as a
    batch: none collides, none falls, all reach the goal (the benchmark runs 100)."""
    from ballbotnav.execution.disturbances import random_pushes

    rng = np.random.default_rng(0)
    pushes = [random_pushes(1, (10.0, 40.0), (1.0, 40.0), rng) for _ in range(10)]
    start = np.repeat(upright_states(SCENARIO.map.start_state, R), 10, 0)
    run = execute_plan(SCENARIO, PLAN, start, pushes=pushes)
    assert list(run.outcome) == [Outcome.REACHED] * 10


@pytest.mark.parametrize("seed", range(4))
def test_a_robot_settling_at_a_rest_point_lies_in_its_domain(seed: int) -> None:
    """The executor replans once a robot is slower than ``reach_speed``: a rest point's D
    holds a robot still rolling that fast, in any direction (one held only at rest left such
    robots lost: 5 of 1200 office pushes, where flow policies exit near their velocity
    half-width). Random domains, flow and stop, of the placed sizes."""
    from ballbotnav.execution.executor import ExecutionOptions
    from ballbotnav.execution.replanning import _rest_point

    rng = np.random.default_rng(seed)
    settled = ExecutionOptions.reach_speed
    directions = np.linspace(0.0, 2 * np.pi, 32, endpoint=False)
    velocities = 0.999 * settled * np.stack([np.cos(directions), np.sin(directions)], 1)
    found = 0
    for _ in range(200):
        a_du = rng.uniform(0.08, 0.6)
        flow = rng.random() < 0.7
        domain = Domain(
            id="d",
            kind="flow" if flow else "stop",
            goal_position=rng.uniform(-5.0, 5.0, 2),
            heading=rng.uniform(-np.pi, np.pi),
            speed=rng.uniform(0.0, 1.0) * a_du if flow else 0.0,
            semi_axes=np.array(
                [rng.uniform(0.04, 0.5), rng.uniform(0.04, 0.35), a_du, 0.75 * a_du]
            ),
            cone_length=rng.uniform(0.2, 0.85),
            outer_scale=2.0,
            goal_set=(0.02, 0.02),
        )
        point = _rest_point(domain, settled)
        if point is None:
            continue
        found += 1
        states = np.concatenate([np.broadcast_to(point, velocities.shape), velocities], axis=1)
        assert domain.contains(states).all(), domain
    assert found > 100
