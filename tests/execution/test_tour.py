"""Tours (issue 18 §3): waypoints visited in order in one run, stopping where asked and
flowing through the others, on a policy library; checked on the recorded trajectory."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.dynamics.model import external_state
from ballbotnav.dynamics.params import RobotParams
from ballbotnav.execution.disturbances import Disturbances, Push
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.simulation import simulate
from ballbotnav.geometry.world import PASS_TOLERANCE, Waypoint
from ballbotnav.io.bundled import bundled_scenario
from ballbotnav.io.maps import load_map
from ballbotnav.placement.library import place_library
from ballbotnav.placement.links import link_tour
from ballbotnav.planning.tour import plan_tour

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def doorway():
    world = load_map(bundled_scenario("doorway").map_path)
    return world, place_library(world, verify=None).policies


def _external(sim) -> np.ndarray:
    """The recorded ball states (x, y, vx, vy) of the run, one row a control step."""
    return external_state(sim.execution.log.y[0], sim.robot.ball_radius)


def _tour(world, library, start, goal, waypoints):
    tour = dataclasses.replace(
        world,
        start_position=np.array(start, dtype=float),
        goal_position=np.array(goal, dtype=float),
        waypoints=tuple(waypoints),
    )
    links = link_tour(tour, library, verify=None)
    return tour, library + links.policies


def test_a_tour_there_and_back_visits_its_waypoint_then_the_goal(doorway) -> None:
    world, library = doorway
    there = (10.0, 4.0)
    tour, policies = _tour(world, library, (2.0, 2.0), (2.5, 4.5), [Waypoint(there, stop=True)])
    plan = plan_tour(tour, policies)
    assert plan.success, plan.message
    assert len(plan.fences) == 1
    visit = plan.sequence[plan.fences[0]]
    assert visit.kind == "stop"
    assert np.linalg.norm(visit.goal_position - there) <= tour.goal_tolerance
    # The way back runs the other way: the path holds both directions of the library's way.
    assert any(p.startswith("S0-S1") for p in plan.path[: plan.fences[0]])
    assert any(p.startswith("S1-S0") for p in plan.path[plan.fences[0] :])
    sim = simulate(Scenario(tour, policies, RobotParams.default()))
    assert sim.outcome.label == "reached"
    ext = _external(sim)
    near_there = np.flatnonzero(np.linalg.norm(ext[:, :2] - there, axis=1) <= 0.1)
    assert near_there.size, "never came within 0.1 m of the waypoint"
    # It was there at rest, well before the end of the run, which is at the goal.
    assert np.linalg.norm(ext[near_there, 2:], axis=1).min() < 0.02
    assert near_there[0] < len(ext) - 5 * 500
    assert np.linalg.norm(ext[-1, :2] - tour.goal_position) <= tour.goal_tolerance
    events = [e for e in sim.execution.events[0] if e.kind == "waypoint"]
    assert [e.waypoint for e in events] == [0]
    # The event says where the robot was: at its waypoint, when the log has it there.
    at = round(events[0].t * sim.robot.control_rate)
    assert np.linalg.norm(np.subtract(events[0].position, there)) <= tour.goal_tolerance
    assert np.allclose(events[0].position, ext[at, :2], atol=1e-3)


def test_a_push_on_the_way_to_a_waypoint_replans_through_it(doorway) -> None:
    """After a replan the new path leads to the waypoint not yet reached, and the rest of the
    tour follows (it used to go straight to the goal)."""
    world, library = doorway
    there = (10.0, 4.0)
    tour, policies = _tour(world, library, (2.0, 2.0), (2.5, 4.5), [Waypoint(there, stop=True)])
    scenario = Scenario(tour, policies, RobotParams.default())
    push = Disturbances(pushes=(Push(10.0, 0.0, 80.0, 0.5),))
    sim = simulate(scenario, disturbances=push)
    assert sim.outcome.label == "reached"
    kinds = [e.kind for e in sim.execution.events[0] if e.kind != "switch"]
    assert "replan" in kinds and kinds.index("replan") < kinds.index("waypoint")
    replanned = next(e.t for e in sim.execution.events[0] if e.kind == "replan")
    ext = _external(sim)
    after = ext[round(replanned * scenario.robot.control_rate) :]
    near = np.linalg.norm(after[:, :2] - there, axis=1) <= 0.1
    assert near.any(), "never came to the waypoint after the replan"
    assert np.linalg.norm(after[near, 2:], axis=1).min() < 0.02
    assert np.linalg.norm(ext[-1, :2] - tour.goal_position) <= tour.goal_tolerance


def test_a_waypoint_to_flow_through_is_passed_at_speed(doorway) -> None:
    world, library = doorway
    tips = np.array([p.goal for p in library if p.kind == "flow"])
    middle = tuple(tips[np.argmin(np.abs(tips[:, 0] - 6.0))] + [0.1, 0.0])
    tour, policies = _tour(world, library, (2.0, 2.0), (10.5, 4.5), [Waypoint(middle)])
    assert not any(p.id.startswith("leg1.goal") for p in policies)  # no stop placed there
    plan = plan_tour(tour, policies)
    assert plan.success, plan.message
    visit = plan.sequence[plan.fences[0]]
    assert visit.kind == "flow"
    assert np.linalg.norm(visit.goal_position - middle) <= PASS_TOLERANCE
    sim = simulate(Scenario(tour, policies, RobotParams.default()))
    assert sim.outcome.label == "reached"
    ext = _external(sim)
    k = int(np.argmin(np.linalg.norm(ext[:, :2] - middle, axis=1)))
    assert np.linalg.norm(ext[k, :2] - middle) <= PASS_TOLERANCE
    assert np.linalg.norm(ext[k, 2:]) > 0.1  # flowing, not stopped


def test_a_waypoint_nothing_can_reach_is_named(doorway) -> None:
    world, library = doorway
    station = next(p.goal for p in library if p.kind == "stop")
    tour = dataclasses.replace(
        world,
        start_position=np.array(station),
        waypoints=(Waypoint((6.0, 0.6), stop=True),),
    )
    plan = plan_tour(tour, library)
    assert not plan.success
    assert "waypoint 1 (6.00, 0.60)" in plan.message


def test_via_on_the_command_line_is_checked_like_the_start(tmp_path: Path) -> None:
    doorway = ROOT / "maps" / "doorway.yaml"
    policies = tmp_path / "p.yaml"
    policies.write_text("policies:\n  - {id: A, type: stop, goal: [1, 1], heading: 0}\n")
    inside = CliRunner().invoke(
        cli, ["plan", str(doorway), str(policies), "--via", "6,3.0,stop", "--via", "6,0.05",
              "-o", str(tmp_path / "out")],
    )  # fmt: skip
    assert inside.exit_code == 2
    assert "--via 6,0.05" in inside.output and "Traceback" not in inside.output
    assert not (tmp_path / "out").exists()
    bad = CliRunner().invoke(cli, ["plan", str(doorway), str(policies), "--via", "6,x"])
    assert bad.exit_code == 2


def test_a_map_file_s_waypoints_make_a_tour(tmp_path: Path) -> None:
    text = (ROOT / "maps" / "doorway.yaml").read_text()
    tour = tmp_path / "doorway.yaml"
    tour.write_text(text + "waypoints:\n  - {position: [10.0, 4.0], stop: true}\n")
    world = load_map(tour)
    assert world.waypoints == (Waypoint((10.0, 4.0), stop=True),)
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        text + "waypoints:\n  - {position: [10.0, 4.0], stop: 3}\n  - {position: [0.0]}\n"
    )
    result = CliRunner().invoke(cli, ["plan", str(bad), str(tour)])
    assert result.exit_code == 2
    assert "waypoints[0].stop" in result.output and "waypoints[1].position" in result.output
    doc = json.dumps(world.waypoints[0].__dict__)
    assert "10.0" in doc


def test_a_robot_settled_where_only_the_way_back_holds_it_steps_onto_the_way_on(doorway) -> None:
    """Pushed sideways at 10 s while heading east along the doorway's way, the robot settles
    at rest where only the westbound way's domains hold it. It used to follow them back to
    the station 2 m west (down to x = 3.1) and come again; now it steps to the eastbound
    way's rest point a few decimetres ahead (station keeping, a second ``recover``), then
    replans from there and never goes back west of where it settled."""
    world, library = doorway
    there = (10.0, 4.0)
    tour, policies = _tour(world, library, (2.0, 2.0), (2.5, 4.5), [Waypoint(there, stop=True)])
    scenario = Scenario(tour, policies, RobotParams.default())
    sim = simulate(scenario, disturbances=Disturbances(pushes=(Push(10.0, 0.0, 80.0, 0.5),)))
    assert sim.outcome.label == "reached"
    events = [e for e in sim.execution.events[0] if e.kind != "switch"]
    kinds = [e.kind for e in events]
    assert kinds[:4] == ["recover", "recover", "replan", "waypoint"], kinds
    pushed, stepped, replan = events[0].t, events[1].t, events[2]
    rate = scenario.robot.control_rate
    ext = _external(sim)
    where = ext[round(stepped * rate), :2]
    assert np.linalg.norm(ext[round(stepped * rate), 2:]) < 0.05  # at rest when it steps
    leg = ext[round(stepped * rate) : round(events[3].t * rate)]
    assert leg[:, 0].min() >= where[0] - 0.05, "went back west after settling"
    assert 10.0 < pushed < stepped < replan.t
    # The replan starts from the eastbound way.
    assert replan.path[0].startswith("S0-S1"), replan.path
