"""Moving obstacles: the map field, static filtering, look-ahead blocking in D* Lite, the
executor's collisions and waits, and the bundled scenario ``maps/moving.yaml``."""

from __future__ import annotations

import copy
import csv
import dataclasses
import itertools
import json
import math
from collections.abc import Callable
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import shapely
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.dynamics.model import Ballbot, RobotParams, external_state
from ballbotnav.errors import NoPlanError
from ballbotnav.execution.disturbances import Disturbances, Push
from ballbotnav.execution.events import Replan, Wait
from ballbotnav.execution.executor import ExecutionOptions, execute
from ballbotnav.execution.modes import Outcome
from ballbotnav.execution.replanning import GraphReplanner
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.simulation import min_clearance, simulate
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.polygon_field import PolygonField
from ballbotnav.geometry.world import MapTarget
from ballbotnav.io.files import data_path, load_yaml, validate
from ballbotnav.io.maps import load_map, map_from_document
from ballbotnav.io.policies import load_policies
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.dstar_lite import DStarLite
from ballbotnav.planning.plan import plan_navigation

MOVING_MAP = data_path("maps", "moving.yaml")
MOVING_POLICIES = data_path("maps", "moving-policies.yaml")
PAPER = load_yaml(data_path("maps", "paper.yaml"))
PAPER_POLICIES = load_policies(data_path("maps", "paper-policies.yaml"))


def _paper_with(*obstacles: dict) -> dict:
    """The paper map document with more obstacles."""
    doc = copy.deepcopy(PAPER)
    doc["obstacles"] += list(obstacles)
    return doc


# --- the map field ----------------------------------------------------------------------


def test_velocity_is_loaded_and_moves_the_obstacle() -> None:
    world = load_map(MOVING_MAP)
    (m,) = world.obstacles
    assert m.moving and m.velocity == (0.0, 0.25)
    assert world.moving_obstacles == (m,) and world.static_obstacles == ()
    assert m.core_at(4.0).equals(shapely.Point(5.0, -2.6))
    # Distance to the disc where it is at each time: 0 inside, exact for circles.
    d = m.distance([[5.0, -2.6], [5.0, 0.0], [6.0, 0.0]], [4.0, 14.4, 14.4])
    np.testing.assert_allclose(d, [0.0, 0.0, 0.6], atol=1e-12)


def test_a_polygon_moves_as_a_whole_and_absent_velocity_is_static() -> None:
    doc = _paper_with(
        {"id": "P", "polygon": [[0, 5], [1, 5], [1, 6]], "velocity": [0.5, -0.25]},
        {"id": "Z", "circle": {"center": [-1, 8], "radius": 0.3}, "velocity": [0, 0]},
    )
    world = map_from_document(doc, "map.yaml")
    p, z = world.obstacle("P"), world.obstacle("Z")
    assert [o.id for o in world.static_obstacles] == ["A", "B", "Z"]
    assert world.obstacle("A").velocity == (0.0, 0.0) and not z.moving
    moved = np.asarray(p.core_at(2.0).exterior.coords)
    np.testing.assert_allclose(moved[:3], [[1, 4.5], [2, 4.5], [2, 5.5]])
    assert p.shape_at(2.0).equals(p.core_at(2.0))
    # Swept over [0, 2]: the hull of both ends holds the triangle at every time between.
    swept = p.swept_core(0.0, 2.0)
    assert all(swept.covers(p.core_at(t)) for t in np.linspace(0.0, 2.0, 9))


def test_comes_within_looks_along_the_whole_future_track() -> None:
    disc = Obstacle("M", "circle", shapely.Point(0.0, -10.0), 0.4, (0.0, 0.5))
    points = np.array([[0.0, 0.0], [0.5, 5.0], [1.0, 0.0], [0.0, -11.0]])
    # On the track far ahead, 0.5 m beside it (within 0.4 + 0.2), 1 m beside it, behind it.
    assert disc.comes_within(points, 0.0, 0.2).tolist() == [True, True, False, False]
    assert disc.comes_within(points[:1], 40.0, 0.2).tolist() == [False]  # it has passed


# --- static filtering ---------------------------------------------------------------------


def test_a_moving_obstacle_never_removes_a_domain(tmp_path: Path) -> None:
    """Parked on the south-east route at t = 0, a moving obstacle removes nothing; the same
    obstacle static removes the domains it touches. plan and check-domains stay valid."""
    parked = {"id": "M", "circle": {"center": [5.5, 2.8], "radius": 0.5}}
    static = map_from_document(_paper_with(parked), "static.yaml")
    moving_doc = _paper_with({**parked, "velocity": [0.3, -0.3]})
    moving = map_from_document(moving_doc, "moving.yaml")
    base = plan_navigation(map_from_document(PAPER, "paper.yaml"), PAPER_POLICIES)
    hit = plan_navigation(static, PAPER_POLICIES)
    passing = plan_navigation(moving, PAPER_POLICIES)
    assert set(hit.removed) > set(base.removed)
    assert passing.removed == base.removed and passing.path == base.path
    clearance = {s.id: s.clearance for s in passing.screening}
    assert clearance == {s.id: s.clearance for s in base.screening}
    assert all("M" not in s.collides for s in passing.screening)

    world = tmp_path / "moving.yaml"
    world.write_text(json.dumps(moving_doc))
    policies = str(data_path("maps", "paper-policies.yaml"))
    out = tmp_path / "plan"
    result = CliRunner().invoke(cli, ["plan", str(world), policies, "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert validate(json.loads((out / "plan.json").read_text()), "plan", "plan.json") == []
    result = CliRunner().invoke(cli, ["check-domains", str(world), policies, "--json"])
    assert result.exit_code == 0, result.output
    assert validate(json.loads(result.stdout), "check", "check.json") == []


# --- look-ahead blocking in D* Lite -------------------------------------------------------


def _crossing_plan():
    """The paper plan without obstacle A (so that both routes lead to the goal), a disc
    crossing the south-east route and a square crossing the north-west one."""
    doc = _paper_with(
        {"id": "C", "circle": {"center": [8.5, 1.0], "radius": 0.5}, "velocity": [-0.2, 0.2]},
        {
            "id": "Q",
            "polygon": [[5, 11], [5.8, 11], [5.8, 11.8], [5, 11.8]],
            "velocity": [0.05, -0.3],
        },
    )
    doc["obstacles"] = [o for o in doc["obstacles"] if o["id"] != "A"]
    plan = plan_navigation(map_from_document(doc, "crossing.yaml"), PAPER_POLICIES)
    assert {"S7", "N6"} <= set(plan.graph) and plan.path[0] == "S1"
    return plan


def _sampled_reach(footprint: shapely.Geometry, obstacle: Obstacle, t: float, h: float) -> float:
    """Least distance from a footprint to the obstacle at 201 times in [t, t + h]."""
    return min(
        shapely.distance(footprint, obstacle.core_at(tau)) - obstacle.inflation
        for tau in np.linspace(t, t + h, 201)
    )


def test_blocking_gives_networkx_costs_with_the_blocked_domains_removed() -> None:
    plan = _crossing_plan()
    replanner = GraphReplanner(plan)
    graph, domains = plan.graph, replanner.domains
    moving = plan.map.moving_obstacles
    horizon, rng = 3.0, np.random.default_rng(1)
    probes = [plan.map.start_state] + [d.sample(1, rng)[0] for d in domains]
    seen_blocked: set[str] = set()
    from_start, checked = set(), 0
    for t in np.arange(0.0, 48.0, 1.5):
        changed = replanner.block(float(t), horizon)
        blocked = {d.id for d, b in zip(domains, replanner.blocked, strict=True) if b}
        assert changed == (blocked != seen_blocked)
        seen_blocked = blocked
        # Blocked exactly when the obstacle's sweep comes within the robot radius.
        for d in domains:
            reach = min(_sampled_reach(d.footprint(), o, t, horizon) for o in moving)
            step = max(math.hypot(*o.velocity) for o in moving) * horizon / 200
            if d.id in blocked:
                assert reach <= plan.robot_radius + step, (t, d.id)
            else:
                assert reach > plan.robot_radius, (t, d.id)
        kept = graph.subgraph([n for n in graph if n not in blocked])
        goals = [g for g in plan.goal_domains if g not in blocked]
        for n, state in enumerate(probes):
            path = replanner.replan(state)
            if n == 0:
                from_start.add(None if path is None else domains[path[0]].id)
            options = [
                math.dist(state[:2], d.goal_position)
                + nx.shortest_path_length(kept, d.id, g, weight="weight")
                for d in domains
                if d.id not in blocked and d.contains(state)
                for g in goals
                if nx.has_path(kept, d.id, g)
            ]
            if not options:
                assert path is None
                continue
            ids = [domains[i].id for i in path]
            assert not blocked & set(ids) and ids[-1] in goals
            cost = math.dist(state[:2], domains[path[0]].goal_position) + sum(
                graph[a][b]["weight"] for a, b in itertools.pairwise(ids)
            )
            assert cost == pytest.approx(min(options), rel=1e-12)
            checked += bool(blocked)
    assert checked > 20, "the obstacles should block domains for a while"
    # From the start: the south-east route, the north-west one while the disc blocks the
    # first, and none while both are blocked.
    assert {"S1", "N1", None} <= from_start
    assert seen_blocked == set(), "both obstacles have left the routes at the end"


def test_blocking_repairs_the_previous_search() -> None:
    """Each change of blocking is repaired from the previous search: the same paths as a new
    search of the graph with those edge costs, with fewer expansions (D* Lite's counter)."""
    plan = _crossing_plan()
    replanner = GraphReplanner(plan)
    start = plan.map.start_state
    replanner.replan(start)
    search = replanner._towards(None)[0]  # the D* Lite instance the replanner reuses
    repaired = fresh = 0
    for t in np.arange(0.0, 36.0, 1.5):
        replanner.block(float(t), 3.0)
        before = search.expanded
        path = replanner.replan(start)
        repaired += search.expanded - before
        costs = nx.DiGraph()
        costs.add_nodes_from(plan.graph)
        costs.add_weighted_edges_from((u, v, search.edge_cost(u, v)) for u, v in plan.graph.edges)
        entry = _entry(replanner, start)
        starts = {d.id: c for d, c in zip(replanner.domains, entry, strict=True) if c is not None}
        new = DStarLite(costs, starts, plan.goal_domains)
        if path is None:
            with pytest.raises(NoPlanError):
                new.path()
        else:
            assert [replanner.domains[i].id for i in path] == list(new.path())
        fresh += new.expanded
    assert 0 < repaired < fresh / 2


def _entry(replanner: GraphReplanner, state: np.ndarray) -> list[float | None]:
    """The entry cost of each unblocked domain containing the state (None otherwise)."""
    return [
        math.dist(state[:2], d.goal_position) if d.contains(state) and not b else None
        for d, b in zip(replanner.domains, replanner.blocked, strict=True)
    ]


# --- the executor ---------------------------------------------------------------------------


def test_the_executor_collides_with_a_moving_obstacle_where_it_has_moved(
    bot: Ballbot,
    params: RobotParams,
    chain: Callable[..., list[Domain]],
    start_at: Callable[..., np.ndarray],
) -> None:
    """A disc crossing the route from 3 m aside hits the robot; left where it was at t = 0
    (as a static obstacle) it does not."""
    seq, start = chain(), start_at((-0.2, 0.0))
    disc = Obstacle("M", "circle", shapely.Point(3.0, -3.0), 0.3, (0.0, 0.3))
    target = MapTarget(seq[-1].goal_position, 0.05)
    hit = execute(
        bot, seq, start, target=target, moving_obstacles=[disc], robot_radius=0.185, record=True
    )
    assert hit.outcome[0] == Outcome.COLLISION
    end = float(hit.end_time[0])
    where = external_state(hit.final_state[0], params.ball_radius)[:2]
    assert disc.distance(where, end) < 0.185
    # One step earlier the disc had not reached the robot.
    before = external_state(hit.log.y[0, hit.steps[0] - 1], params.ball_radius)[:2]
    assert disc.distance(before, end - params.control_dt) >= 0.185
    parked = execute(
        bot,
        seq,
        start,
        target=target,
        field=PolygonField.from_shapes([disc.shape]),
        robot_radius=0.185,
    )
    assert parked.outcome[0] == Outcome.REACHED


# --- the scenario --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def moving_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("moving")
    args = ["simulate", str(MOVING_MAP), str(MOVING_POLICIES), "-o", str(out), "--quiet"]
    # Every step written: the clearance is recomputed from them.
    result = CliRunner().invoke(cli, [*args, "--csv-rate", "full"])
    assert result.exit_code == 0, result.output
    return out, json.loads((out / "summary.json").read_text())


def test_the_moving_scenario_reaches_the_goal_clear_of_the_obstacle(
    moving_run: tuple[Path, dict],
    params: RobotParams,
) -> None:
    out, summary = moving_run
    assert validate(summary, "summary", "summary.json") == []
    assert summary["outcome"] == "reached" and summary["goal_error"] <= 0.05
    assert summary["min_clearance_moving"] > 0.0
    # No static obstacle: the least clearance is the moving obstacle's or a wall's.
    xy = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, usecols=(1, 2))
    xmin, ymin, xmax, ymax = load_scenario(MOVING_MAP, MOVING_POLICIES).map.bounds
    walls = np.min([xy[:, 0] - xmin, xy[:, 1] - ymin, xmax - xy[:, 0], ymax - xy[:, 1]])
    expected = min(summary["min_clearance_moving"], walls - summary["robot_radius"])
    assert summary["min_clearance"] == pytest.approx(expected, abs=1e-9)
    kinds = [e["kind"] for e in summary["events"]]
    # One wait, through its whole stop (it rolls on and back before it stands), then on.
    assert kinds.count("wait") == 1 and kinds.index("wait") < kinds.index("replan")
    wait = next(e for e in summary["events"] if e["kind"] == "wait")
    assert wait["blocked"] and set(wait["blocked"]) <= set(summary["planned_path"])
    # The clearance, recomputed from the trajectory: the disc at (5, -3.6 + 0.25 t).
    with open(out / "trajectory.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    t, x, y = (np.array([float(r[k]) for r in rows]) for k in ("t", "x", "y"))
    gap = np.hypot(x - 5.0, y - (-3.6 + 0.25 * t)) - 0.4 - params.body_radius
    assert gap.min() == pytest.approx(summary["min_clearance_moving"], abs=1e-9)
    # While waiting it stands still, short of the obstacle's track (no policy active).
    waiting = [r["policy"] == "" for r in rows]
    assert any(waiting)
    assert x[np.array(waiting)].max() < 5.0 - 0.4 - params.body_radius
    for name in ("paths.png", "positions.png", "body_angles.png", "prepares.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_without_looking_ahead_the_robot_collides() -> None:
    """The same run with the obstacle unknown to the robot (no blocking): it meets it."""
    scenario = load_scenario(MOVING_MAP, MOVING_POLICIES)
    blind = simulate(scenario, ExecutionOptions(look_ahead=None))
    assert blind.outcome is Outcome.COLLISION
    assert blind.execution.events[0] == []
    assert min_clearance(blind, moving_only=True) < 0.01


def test_a_robot_does_not_wait_in_the_obstacle_s_track(params: RobotParams) -> None:
    """The obstacle 2.6 m further south: its sweep reaches the route when the robot is
    already at the crossing. Stopped there it would be hit, so it carries on across the
    track and waits beyond it."""
    scenario = load_scenario(MOVING_MAP, MOVING_POLICIES)
    (m,) = scenario.map.obstacles
    late = dataclasses.replace(m, core=shapely.Point(5.0, -6.2))
    world = dataclasses.replace(scenario.map, obstacles=(late,))
    sim = simulate(Scenario(world, scenario.policies, scenario.robot))
    assert sim.outcome is Outcome.REACHED
    assert min_clearance(sim, moving_only=True) > 0.0
    ex = sim.execution
    wait = next(e.t for e in ex.events[0] if isinstance(e, Wait))
    k = round(wait / params.control_dt)
    x = external_state(ex.log.y[0, k], params.ball_radius)[0]
    assert x > 5.0 + 0.4 + params.body_radius


def test_a_shorter_look_ahead_is_recorded_and_waits_nearer_the_crossing(
    moving_run: tuple[Path, dict], tmp_path: Path
) -> None:
    _, default = moving_run
    out = tmp_path / "short"
    args = ["simulate", str(MOVING_MAP), str(MOVING_POLICIES), "-o", str(out), "--quiet"]
    result = CliRunner().invoke(cli, [*args, "--no-plots", "--look-ahead", "2"])
    assert result.exit_code == 0, result.output
    short = json.loads((out / "summary.json").read_text())
    assert validate(short, "summary", "summary.json") == []
    assert (default["look_ahead"], short["look_ahead"]) == (5.0, 2.0)
    assert 0.0 < short["min_clearance_moving"] < default["min_clearance_moving"]
    assert short["time_to_goal"] < default["time_to_goal"]


def test_a_robot_pushed_into_the_track_waits_off_it(params: RobotParams) -> None:
    """Pushed towards the obstacle's track while the obstacle comes, the robot does not stop
    (or wait) in the track: it stops at a rest point off it, waits there and goes on."""
    scenario = load_scenario(MOVING_MAP, MOVING_POLICIES)
    (m,) = scenario.map.obstacles
    late = dataclasses.replace(m, core=shapely.Point(5.0, -6.0))
    world = dataclasses.replace(scenario.map, obstacles=(late,))
    push = Disturbances(pushes=(Push(13.0, 0.0, -100.0, 0.5),))
    sim = simulate(Scenario(world, scenario.policies, scenario.robot), disturbances=push)
    assert sim.outcome is Outcome.REACHED
    assert min_clearance(sim, moving_only=True) > 0.1
    kinds = [e.kind for e in sim.execution.events[0]]
    assert kinds.index("recover") < kinds.index("wait") < kinds.index("replan")
    # Where it waited, the obstacle never comes within the robot radius.
    wait = next(e.t for e in sim.execution.events[0] if isinstance(e, Wait))
    k = round(wait / params.control_dt)
    rest = external_state(sim.execution.log.y[0, k:], params.ball_radius)[:, :2]
    assert not late.comes_within(rest[:1], wait, params.body_radius)[0]


def test_blocked_only_tells_a_blocked_path_from_none() -> None:
    plan = plan_navigation(load_map(MOVING_MAP), load_policies(MOVING_POLICIES))
    replanner = GraphReplanner(plan)
    in_e2 = plan.domain("E2").sample(1, np.random.default_rng(0))[0]
    far = np.array([0.0, 3.5, 0.0, 0.0])  # in no domain
    assert replanner.replan(in_e2) is not None and replanner.blocked_only(in_e2)
    # At 10 s the obstacle's next 5 s sweep the crossing: no path from E2, only blocked.
    replanner.block(10.0, 5.0)
    assert replanner.blocked.any()
    assert replanner.replan(in_e2) is None and replanner.blocked_only(in_e2)
    assert replanner.replan(far) is None and not replanner.blocked_only(far)


@pytest.mark.parametrize("value", ["nan", "inf", "-1"])
def test_a_bad_look_ahead_is_refused(tmp_path: Path, value: str) -> None:
    out = tmp_path / "out"
    args = ["simulate", str(MOVING_MAP), str(MOVING_POLICIES), "-o", str(out)]
    result = CliRunner().invoke(cli, [*args, "--look-ahead", value])
    assert result.exit_code == 2 and "--look-ahead" in result.output
    assert not out.exists()


def test_the_reroute_scenario_takes_the_other_route() -> None:
    """maps/reroute.yaml: the obstacle comes along the planned route; the robot replans onto
    the other route at once and reaches the goal clear of it. Blind, it meets it."""
    scenario = load_scenario(
        data_path("maps", "reroute.yaml"), data_path("maps", "reroute-policies.yaml")
    )
    sim = simulate(scenario)
    assert sim.plan.path[0] == "U1" and sim.plan.path[-1] == "GU"
    assert sim.outcome is Outcome.REACHED
    replans = [e.path for e in sim.execution.events[0] if isinstance(e, Replan)]
    assert replans and replans[0][-1] == "GL"
    assert sim.execution.executed[0][-1] == "GL"
    assert not {"U4", "U5", "U6", "U7", "U8"} & set(sim.execution.executed[0])
    assert min_clearance(sim, moving_only=True) > 1.0
    blind = simulate(scenario, ExecutionOptions(look_ahead=None))
    assert blind.outcome is Outcome.COLLISION
