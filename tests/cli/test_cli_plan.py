"""``ballbotnav plan`` and ``ballbotnav check-domains`` through click's CliRunner."""

from __future__ import annotations

import json
import math

import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.io.files import data_path, validate

MAP = str(data_path("maps", "paper.yaml"))
POLICIES = str(data_path("maps", "paper-policies.yaml"))


def run(*args):
    return CliRunner().invoke(cli, list(args))


def test_plan_paper_writes_valid_reproducible_outputs(tmp_path):
    first, second = tmp_path / "one", tmp_path / "two"
    result = run("plan", MAP, POLICIES, "-o", str(first))
    assert result.exit_code == 0, result.output
    assert "plan: S1 -> S2" in result.stdout and "-> G1 (13 policies" in result.stdout
    assert "removed 3 of 28: D1 (B), D2 (B), N6 (A)" in result.stdout
    assert run("plan", MAP, POLICIES, "-o", str(second)).exit_code == 0
    for name in ("plan.json", "plan.png", "prepares.png"):
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    assert (first / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    document = json.loads((first / "plan.json").read_text())
    assert validate(document, "plan", "plan.json") == []
    assert document["path"][0] == "S1" and document["path"][-1] == "G1"
    assert document["reason"] is None and document["cost"] > 14.0
    assert document["removed"] == ["D1", "D2", "N6"]
    assert document["removed_by"] == {"A": ["N6"], "B": ["D1", "D2"]}
    assert document["out_of_bounds"] == []
    assert (document["domains"], document["kept"]) == (28, 25)
    steps = document["step_costs"]
    assert len(steps) == len(document["path"]) and math.isclose(sum(steps), document["cost"])
    assert steps[0] == math.hypot(1.18, 0.21)  # from the start (0, 0) to S1's goal
    assert "graph" not in document  # opt-in: --graph


def test_plan_graph_is_opt_in_and_compact(tmp_path):
    """--graph adds the prepares graph, a node or an edge a line; every other value is on
    its field's line; the same run writes the same bytes."""
    args = ("plan", MAP, POLICIES, "--no-plots", "--graph", "-o")
    assert run(*args, str(tmp_path / "one")).exit_code == 0
    assert run(*args, str(tmp_path / "two")).exit_code == 0
    text = (tmp_path / "one" / "plan.json").read_text()
    assert text == (tmp_path / "two" / "plan.json").read_text()
    document = json.loads(text)
    assert validate(document, "plan", "plan.json") == []
    graph = document["graph"]
    assert graph["nodes"][0] == ["S1", "flow", 1.18, 0.21] and len(graph["nodes"]) == 25
    assert graph["edges"][0][:2] == ["S1", "S2"]
    assert graph["edges"][0][2] == math.dist((1.18, 0.21), (2.29, 0.51))
    lines = text.splitlines()
    # A line per field, node and edge, and the braces and brackets: of the document (2), the
    # graph's closing one and both lists' (1 + 2 x 2: "nodes": [ ... ]).
    assert len(lines) == len(document) + len(graph["nodes"]) + len(graph["edges"]) + 2 + 5
    assert (
        '  "path": ["S1", "S2", "S3",' in text and '\n      ["S1", "flow", 1.18, 0.21],\n' in text
    )
    assert run("plan", MAP, POLICIES, "--no-plots", "-o", str(tmp_path / "x")).exit_code == 0
    without = json.loads((tmp_path / "x" / "plan.json").read_text())
    assert without == {k: v for k, v in document.items() if k != "graph"}


def test_plan_no_plots(tmp_path):
    result = run("plan", MAP, POLICIES, "-o", str(tmp_path), "--no-plots")
    assert result.exit_code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_plan_without_a_sequence_exits_1_and_says_why(tmp_path):
    policies = tmp_path / "p.yaml"
    text = data_path("maps", "paper-policies.yaml").read_text()
    s7 = "  - {id: S7, type: flow, goal: [6.75, 4.05], heading: 45}\n"
    assert s7 in text
    policies.write_text(text.replace(s7, ""))
    result = run("plan", MAP, str(policies), "-o", str(tmp_path / "out"), "--no-plots")
    assert result.exit_code == 1
    assert result.stderr.startswith(
        "error: no plan: no chain of prepares links leads from a "
        "start domain (S1, N1) to a goal domain (G1, G2)"
    )
    document = json.loads((tmp_path / "out" / "plan.json").read_text())
    assert document["reason"] == "no-path" and document["path"] == [] and document["cost"] is None
    assert validate(document, "plan", "plan.json") == []


def test_plan_with_a_robot_file(tmp_path):
    robot = tmp_path / "robot.yaml"
    robot.write_text("body: {radius: 0.8}\n")
    result = run("plan", MAP, POLICIES, "-o", str(tmp_path), "--no-plots", "--robot", str(robot))
    document = json.loads((tmp_path / "plan.json").read_text())
    assert document["robot_radius"] == 0.8
    # A fatter robot loses more domains, the route included.
    assert "S5" in document["removed"] and "N5" in document["removed"]
    assert result.exit_code == 1


def test_output_dir_that_is_a_file(tmp_path):
    target = tmp_path / "file"
    target.write_text("")
    result = run("plan", MAP, POLICIES, "-o", str(target / "sub"), "--no-plots")
    assert result.exit_code == 2
    assert "cannot write there: it lies under" in result.stderr
    assert "Traceback" not in result.output


def test_check_domains_table():
    result = run("check-domains", MAP, POLICIES)
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    assert lines[0].split() == [
        "id",
        "type",
        "removed",
        "by",
        "clearance",
        "prepares",
        "prepared_by",
        "reachable",
        "reaches_goal",
    ]
    n6 = next(line for line in lines if line.startswith("N6 "))
    assert n6.split()[:4] == ["N6", "flow", "yes", "A"]
    s1 = next(line for line in lines if line.startswith("S1 "))
    assert s1.split()[-2:] == ["yes", "yes"]
    assert "start covered by: S1, N1" in result.stdout
    assert "goal covered by:  G1, G2" in result.stdout
    assert "sequence: S1 -> S2" in result.stdout


@pytest.mark.parametrize(("strict", "code"), [(False, 0), (True, 1)])
def test_check_domains_json(strict, code):
    args = ["check-domains", MAP, POLICIES, "--json"] + (["--strict"] if strict else [])
    result = run(*args)
    assert result.exit_code == code
    document = json.loads(result.stdout)
    assert validate(document, "check", "check.json") == []
    assert document["ok"] is (not strict) and document["strict"] is strict
    assert document["path_exists"] is True
    rows = {r["id"]: r for r in document["domains"]}
    assert rows["D2"]["collides"] == ["B"] and rows["D2"]["removed"] is True
    assert rows["N1"]["reachable"] is True and rows["N1"]["reaches_goal"] is False
    if strict:
        assert "--strict: 3 domains removed (N6, D1, D2)" in result.stderr
        assert "lie on no chain from the start to the goal (N1," in result.stderr
    else:
        assert result.stderr == ""


def test_check_domains_without_goal_policy_exits_1(tmp_path):
    policies = tmp_path / "p.yaml"
    text = data_path("maps", "paper-policies.yaml").read_text()
    policies.write_text(text.replace("type: stop", "type: flow"))
    result = run("check-domains", MAP, str(policies))
    assert result.exit_code == 1
    assert "goal covered by:  NOT COVERED" in result.stdout
    assert result.stderr == (
        "error: no plan: no kept stop policy has its goal within 0.05 m of the goal (10, 10)\n"
    )


def test_the_terminal_names_a_few_and_counts_the_rest(tmp_path):
    """A long path and many removed domains: the terminal names the path's ends and the
    first ten removed (sorted, with what removed each) and counts the rest; plan.json holds
    them all, with what removed them."""
    world = tmp_path / "line.yaml"
    world.write_text(
        "bounds: [0, 0, 40, 10]\nstart: {position: [1, 5]}\ngoal: {position: [30.6, 5]}\n"
        "obstacles:\n  - {id: post, circle: {center: [20.5, 8.5], radius: 0.3}}\n"
    )
    chain = [
        f"  - {{id: L{k}, type: flow, goal: [{2 + 1.1 * k:.1f}, 5], heading: 0}}" for k in range(26)
    ]
    near = [
        f"  - {{id: X{k:02d}, type: flow, goal: [{20 + 0.1 * k:.1f}, 8.5], heading: 0}}"
        for k in range(15)
    ]
    edge = ["  - {id: B0, type: stop, goal: [5, 9.9], heading: 90}"]
    policies = tmp_path / "line-policies.yaml"
    policies.write_text(
        "defaults: {ellipsoid: [0.6, 0.5, 0.6, 0.45], cone_length: 1.0, outer_scale: 1.25,"
        " speed: 0.3, goal_set: [0.05, 0.05]}\npolicies:\n"
        + "\n".join([*chain, "  - {id: G, type: stop, goal: [30.6, 5], heading: 0}", *near, *edge])
        + "\n"
    )  # fmt: skip
    out = tmp_path / "out"
    result = run("plan", str(world), str(policies), "-o", str(out), "--no-plots")
    assert result.exit_code == 0, result.output
    document = json.loads((out / "plan.json").read_text())
    assert document["path"] == [*(f"L{k}" for k in range(26)), "G"]
    assert document["removed"] == ["B0", *(f"X{k:02d}" for k in range(15))]
    assert document["removed_by"] == {"post": [f"X{k:02d}" for k in range(15)]}
    assert document["out_of_bounds"] == ["B0"] and document["kept"] == 27
    plan_line, removed_line = result.stdout.splitlines()[:2]
    assert plan_line == (
        "plan: L0 -> L1 -> L2 -> L3 -> L4 -> L5 -> L6 -> L7 -> L8 -> L9 -> (12 more)"
        " -> L22 -> L23 -> L24 -> L25 -> G (27 policies, cost 29.60 m)"
    )
    shown = ", ".join(["B0 (bounds)", *(f"X{k:02d} (post)" for k in range(9))])
    assert removed_line == (f"removed 16 of 43: {shown}, ... and 6 more; see {out / 'plan.json'}")
