"""``ballbotnav place`` through click's CliRunner, then ``simulate`` on what it wrote: the
robot reaches the goal on every bundled map from a placement alone (checked from the CSV)."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.io.files import data_path
from ballbotnav.io.maps import load_map
from ballbotnav.planning.freespace import free_space


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def bundled(name: str) -> str:
    return str(data_path("maps", f"{name}.yaml"))


def test_place_writes_the_file_and_drawing_by_default_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run("place", bundled("paper"), "--samples", "0")
    assert result.exit_code == 0, result.output
    assert "placed " in result.stdout
    text = (tmp_path / "paper-policies.yaml").read_text()
    assert text.startswith("# Policy placement for map 'paper'")
    assert (tmp_path / "paper-policies.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    check = run("check-domains", bundled("paper"), tmp_path / "paper-policies.yaml", "--strict")
    assert check.exit_code == 0, check.output


def test_place_no_plots_and_output(tmp_path):
    out = tmp_path / "sub.yaml"
    assert (
        run("place", bundled("doorway"), "-o", out, "--samples", "0", "--no-plots").exit_code == 0
    )
    assert out.exists() and not (tmp_path / "sub.png").exists()


def test_an_existing_policy_file_is_replaced_only_with_force(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    mine = tmp_path / "doorway-policies.yaml"
    mine.write_text("# my hand-made placement\n")
    refused = run("place", bundled("doorway"), "--samples", "0", "--no-plots")
    assert refused.exit_code == 2 and "doorway-policies.yaml exists" in refused.stderr
    assert "--force" in refused.stderr and mine.read_text() == "# my hand-made placement\n"
    forced = run("place", bundled("doorway"), "--samples", "0", "--no-plots", "--force")
    assert forced.exit_code == 0 and mine.read_text().startswith("# Policy placement")


def test_an_output_under_a_file_is_refused_naming_the_path(tmp_path):
    (tmp_path / "afile").write_text("")
    result = run("place", bundled("doorway"), "-o", tmp_path / "afile" / "p.yaml")
    assert result.exit_code == 2 and f"{tmp_path / 'afile'}: cannot write there" in result.stderr


def test_goal_in_closed_room_exits_1_and_writes_nothing(tmp_path):
    out = tmp_path / "closed.yaml"
    result = run("place", bundled("closed"), "-o", out, "--samples", "0")
    assert result.exit_code == 1
    assert "not reachable in free space" in result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and result.stderr.count("\n") == 2
    # The drawing of the failure is written (issue 17), the placement is not.
    assert not out.exists() and (tmp_path / "closed.png").stat().st_size > 0


def test_bad_map_exits_2_with_one_line_per_problem(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "bounds: [0, 0, -1, 4]\nstart: {position: [1, 1]}\ngoal: {position: [2, 2]}\n"
        "obstacles:\n  - polygon: [[0, 0], [1, 1]]\n"
    )
    out = tmp_path / "out.yaml"
    result = run("place", bad, "-o", out)
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) >= 2 and all(line.startswith(f"error: {bad}: ") for line in lines)
    assert "Traceback" not in result.output and not out.exists()
    missing = run("place", tmp_path / "nope.yaml")
    assert missing.exit_code == 2 and missing.stderr.startswith("error: ")


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "doorway", "corridor", "uturn"])
def test_place_then_simulate_reaches_the_goal(tmp_path, name):
    policies = tmp_path / "policies.yaml"
    placed = run("place", bundled(name), "-o", policies, "--samples", "0", "--no-plots")
    assert placed.exit_code == 0, placed.output
    out = tmp_path / "sim"
    sim = run("simulate", bundled(name), policies, "-o", out, "--no-plots", "--quiet")
    assert sim.exit_code == 0, sim.output
    summary = json.loads((out / "summary.json").read_text())
    world = load_map(bundled(name))
    rows = _rows(out / "trajectory.csv")
    xy = np.array([[float(r["x"]), float(r["y"])] for r in rows])
    last = rows[-1]
    goal_error = math.hypot(
        float(last["x"]) - world.goal_position[0], float(last["y"]) - world.goal_position[1]
    )
    assert goal_error <= 0.05
    # The CSV's last row is the state one control step (2 ms) before the run ended, when
    # the speed fell below 2 cm/s: within a step's change of it; the final state is in the
    # summary.
    assert math.hypot(float(last["vx"]), float(last["vy"])) <= 0.0205
    final = summary["final_state"]
    assert math.hypot(final["vx"], final["vy"]) <= 0.02
    assert (
        math.hypot(final["x"] - world.goal_position[0], final["y"] - world.goal_position[1]) <= 0.05
    )
    lean = max(math.hypot(float(r["phi_x"]), float(r["phi_y"])) for r in rows)
    assert lean <= math.radians(10.0)
    assert free_space(world, 0.185).clearance(xy).min() > 0.0
    assert summary["reached_goal"] is True


def test_an_existing_drawing_is_kept_without_force_even_with_no_plots(tmp_path):
    drawing = tmp_path / "foo.png"
    drawing.write_bytes(b"my picture")
    out = tmp_path / "foo.yaml"
    result = run("place", bundled("doorway"), "-o", out, "--samples", "0", "--no-plots")
    assert result.exit_code == 2 and "foo.png exists" in result.stderr
    assert drawing.read_bytes() == b"my picture" and not out.exists()
    forced = run("place", bundled("doorway"), "-o", out, "--samples", "0", "--no-plots", "--force")
    assert forced.exit_code == 0 and out.exists() and not drawing.exists()
