"""Pushes on the body: the paper scenario survives them; the CLI records them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.dynamics.model import RobotParams, external_state, upright_states
from ballbotnav.execution.disturbances import Push, push_forces, random_pushes
from ballbotnav.execution.modes import Outcome
from ballbotnav.execution.simulation import execute_plan
from ballbotnav.io.files import data_path, validate
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.plan import plan_navigation


def test_paper_scenario_survives_a_20_newton_push_in_each_of_8_directions() -> None:
    scenario = load_scenario(
        data_path("maps", "paper.yaml"), data_path("maps", "paper-policies.yaml")
    )
    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    starts = np.repeat(upright_states(scenario.map.start_state, scenario.robot.ball_radius), 9, 0)
    mid = 20.0  # s, about half-way along the route
    angles = np.arange(8) * math.pi / 4
    pushes = [[Push(mid, 20 * math.cos(a), 20 * math.sin(a), 0.5)] for a in angles] + [[]]
    run = execute_plan(scenario, plan, starts, pushes=pushes, record=True)
    assert list(run.outcome) == [Outcome.REACHED] * 9
    # The pushes really moved the robots: half a second later each is displaced along its
    # push relative to the unpushed robot (the last one).
    k = round((mid + 0.5) / scenario.robot.control_dt)
    ext = external_state(run.log.y[:, k], scenario.robot.ball_radius)
    shift = ext[:8, 2:] - ext[8, 2:]
    along = np.einsum("bi,bi->b", shift, np.stack([np.cos(angles), np.sin(angles)], 1))
    assert (along > 0.05).all()


def test_push_forces_add_up_while_active() -> None:
    pushes = [[Push(1.0, 10.0, 0.0, 0.5), Push(1.2, 0.0, -5.0, 1.0)], []]
    np.testing.assert_allclose(push_forces(pushes, np.array([1.3, 1.3])), [[10, -5], [0, 0]])
    np.testing.assert_allclose(push_forces(pushes, np.array([1.5, 1.3])), [[0, -5], [0, 0]])
    np.testing.assert_allclose(push_forces(pushes, np.array([0.9, 1.3])), [[0, 0], [0, 0]])


def test_random_pushes_are_seeded_and_within_range() -> None:
    a = random_pushes(20, (10, 40), (1, 30), np.random.default_rng(1))
    b = random_pushes(20, (10, 40), (1, 30), np.random.default_rng(1))
    assert a == b
    assert a != random_pushes(20, (10, 40), (1, 30), np.random.default_rng(2))
    magnitudes = [math.hypot(p.fx, p.fy) for p in a]
    assert min(magnitudes) >= 10 and max(magnitudes) <= 40
    assert [p.t for p in a] == sorted(p.t for p in a) and all(1 <= p.t <= 30 for p in a)


def test_simulate_records_the_pushes(tmp_path: Path) -> None:
    args = [
        "simulate",
        "-o",
        str(tmp_path),
        "-q",
        "--no-plots",
        "--push",
        "20,15,0,0.5",
        "--random-pushes",
        "2",
        "--push-force",
        "10,20",
        "--seed",
        "3",
    ]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert validate(summary, "summary", "summary.json") == []
    assert len(summary["pushes"]) == 3
    assert {"t": 20.0, "fx": 15.0, "fy": 0.0, "duration": 0.5} in summary["pushes"]
    assert summary["seed"] == 3
    kinds = [e["kind"] for e in summary["events"]]
    assert kinds.count("push") == 3 and kinds.count("switch") == len(summary["switches"])
    assert [e["t"] for e in summary["events"]] == sorted(e["t"] for e in summary["events"])


@pytest.mark.parametrize(
    "option",
    [["--push", "1,2"], ["--push", "1,2,3,nan"], ["--push", "1,2,3,-1"], ["--push-force", "5,1"]],
)
def test_bad_push_options_exit_2_without_output(tmp_path: Path, option: list[str]) -> None:
    out = tmp_path / "o"
    result = CliRunner().invoke(cli, ["simulate", "-o", str(out), *option])
    assert result.exit_code == 2 and "Traceback" not in result.stderr
    assert "--push" in result.stderr
    assert not out.exists()


def test_perturbed_robot_differs_within_the_fraction(params: RobotParams) -> None:
    from ballbotnav.execution.disturbances import perturb_robot

    plant = perturb_robot(params, 0.2, np.random.default_rng(0))
    pairs = [
        (plant.ball_mass, params.ball_mass),
        (plant.ball_inertia, params.ball_inertia),
        (plant.body_mass, params.body_mass),
        *zip(plant.body_inertia, params.body_inertia, strict=True),
        (plant.com_height, params.com_height),
    ]
    ratios = np.array([a / b for a, b in pairs])
    assert np.all(np.abs(ratios - 1) <= 0.2) and np.all(ratios != 1)
    assert plant.ball_radius == params.ball_radius and plant.gains == params.gains
    assert perturb_robot(params, 0.2, np.random.default_rng(0)) == plant


def test_noise_and_model_error_are_seeded_and_survived(tmp_path: Path) -> None:
    def run(seed: int, out: str) -> tuple[dict, bytes]:
        args = [
            "simulate",
            "-o",
            str(tmp_path / out),
            "-q",
            "--no-plots",
            "--every",
            "50",
            "--sensor-noise",
            "0.002,0.02",
            "--model-error",
            "0.15",
            "--seed",
            str(seed),
        ]
        assert CliRunner().invoke(cli, args).exit_code == 0
        summary = json.loads((tmp_path / out / "summary.json").read_text())
        return summary, (tmp_path / out / "trajectory.csv").read_bytes()

    a, csv_a = run(1, "a")
    b, csv_b = run(1, "b")
    c, csv_c = run(2, "c")
    assert csv_a == csv_b and csv_a != csv_c
    assert a["model_error"] == b["model_error"] != c["model_error"]
    assert a["sensor_noise"] == {"sigma_angle": 0.002, "sigma_rate": 0.02}
    for summary in (a, c):
        assert validate(summary, "summary", "summary.json") == []
        assert summary["outcome"] == "reached" and summary["goal_error"] <= 0.05
        assert summary["model_error"]["robot"]["body"]["mass"] != 51.66


def test_random_pushes_fall_inside_the_run() -> None:
    """They start before 0.8 of the plan's nominal travel time, so every one is applied (a
    push drawn at 57 s used to be listed for a run that ended at 41 s)."""
    from ballbotnav.execution.disturbances import Disturbances
    from ballbotnav.execution.simulation import push_horizon, simulate
    from ballbotnav.io.bundled import bundled_scenario
    from ballbotnav.io.scenario import load_scenario

    scenario = load_scenario(*bundled_scenario("paper").paths)
    sim = simulate(scenario, disturbances=Disturbances(random_pushes=6), seed=4)
    assert sim.outcome is Outcome.REACHED
    horizon = push_horizon(sim.plan, 300.0)
    end = float(sim.execution.end_time[0])
    assert 0.5 * end < horizon < end
    assert len(sim.pushes) == 6 and all(1.0 <= p.t <= horizon for p in sim.pushes)
    assert sim.applied_pushes == sim.pushes
