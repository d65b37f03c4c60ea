"""Writing a run's outputs from the library (``write_run``): what ``ballbotnav simulate``
writes, all or nothing; the simulation's goal error and final state are summary.json's."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.execution.modes import Outcome
from ballbotnav.execution.simulation import Simulation, simulate, summary_document
from ballbotnav.viz import run_outputs
from ballbotnav.viz.run_outputs import write_run


@pytest.fixture(scope="module")
def room(tmp_path_factory, make_room) -> tuple[Path, Simulation]:
    folder = tmp_path_factory.mktemp("room")
    scenario = make_room(folder)
    return folder, simulate(scenario, seed=0)


def test_write_run_writes_what_simulate_writes(tmp_path, room) -> None:
    folder, sim = room
    world, policies = str(folder / "room.yaml"), str(folder / "room-policies.yaml")
    cli_dir, lib_dir = tmp_path / "cli", tmp_path / "lib"
    result = CliRunner().invoke(cli, ["simulate", world, policies, "-o", str(cli_dir), "-q"])
    assert result.exit_code == 0, result.output
    written = write_run(sim, lib_dir)
    names = sorted(p.name for p in cli_dir.iterdir())
    assert sorted(p.name for p in written) == names == sorted(p.name for p in lib_dir.iterdir())
    assert {"trajectory.csv", "summary.json", "paths.png", "prepares.png"} <= set(names)
    for name in names:
        if name != "summary.json":
            assert (lib_dir / name).read_bytes() == (cli_dir / name).read_bytes(), name
    summaries = [json.loads((d / "summary.json").read_text()) for d in (cli_dir, lib_dir)]
    for summary in summaries:
        summary.pop("wall_time")
    assert summaries[0] == summaries[1]
    assert summaries[1]["map"] == world and summaries[1]["policies"] == policies


def test_the_simulation_says_the_goal_error_and_final_state_summary_json_reports(room) -> None:
    _, sim = room
    summary = summary_document(sim)
    assert sim.goal_error == summary["goal_error"]
    assert sim.final_state.shape == (4,)
    assert sim.final_state.tolist() == list(summary["final_state"].values())
    assert list(summary["final_state"]) == ["x", "y", "vx", "vy"]
    # The execution's final state is the robot's whole joint state.
    assert sim.execution.final_state.shape == (1, 8)
    goal = sim.scenario.map.goal_position
    assert sim.goal_error == pytest.approx(np.hypot(*(sim.final_state[:2] - goal)))


def test_without_a_plan_the_final_state_is_the_start(tmp_path, make_room) -> None:
    scenario = make_room(tmp_path)
    world = scenario.map
    # The goal's stop policy alone does not cover the start.
    sim = simulate(replace(scenario, policies=scenario.policies[-1:]))
    assert sim.execution is None and sim.outcome is Outcome.NO_PLAN
    assert sim.final_state.tolist() == [*world.start_position, *world.start_velocity]
    assert sim.goal_error == pytest.approx(np.hypot(*(world.start_position - world.goal_position)))
    assert summary_document(sim)["goal_error"] == sim.goal_error


def test_write_run_is_all_or_nothing(tmp_path, room, monkeypatch) -> None:
    _, sim = room
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("earlier run")

    def broken(*_args, **_kwargs):
        raise RuntimeError("a figure failed")

    monkeypatch.setattr(run_outputs, "plot_positions", broken)
    with pytest.raises(RuntimeError, match="a figure failed"):
        write_run(sim, out)
    assert [p.name for p in out.iterdir()] == ["summary.json"]
    assert (out / "summary.json").read_text() == "earlier run"
    assert not [p for p in tmp_path.iterdir() if p.name != "out"]  # no staging left


def test_write_run_without_plots_removes_an_earlier_runs_figures(tmp_path, room) -> None:
    _, sim = room
    write_run(sim, tmp_path)
    assert (tmp_path / "paths.png").exists()
    written = write_run(sim, tmp_path, plots=False)
    assert sorted(p.name for p in written) == ["summary.json", "trajectory.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json", "trajectory.csv"]
