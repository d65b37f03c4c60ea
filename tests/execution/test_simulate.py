"""``ballbotnav simulate``: the paper's result end to end, its outputs, and physics on the CSV."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.dynamics.model import PlanarBallbot, RobotParams
from ballbotnav.execution.simulation import TRAJECTORY_COLUMNS
from ballbotnav.io.files import data_path, validate
from ballbotnav.io.maps import load_map
from ballbotnav.io.policies import load_policies


def _run(args: list[str]) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli, args)
    return result.exit_code, result.stdout, result.stderr


def _read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, str]:
    out = tmp_path_factory.mktemp("paper")
    code, stdout, _ = _run(["simulate", "-o", str(out), "--quiet", "--csv-rate", "full"])
    return out, code, stdout


def test_paper_scenario_reaches_the_goal(paper_run: tuple[Path, int, str]) -> None:
    out, code, stdout = paper_run
    assert code == 0 and stdout == ""
    summary = json.loads((out / "summary.json").read_text())
    assert validate(summary, "summary", "summary.json") == []
    assert summary["outcome"] == "reached" and summary["reached_goal"]
    assert summary["goal_error"] <= 0.05
    final = summary["final_state"]
    assert math.hypot(final["vx"], final["vy"]) <= 0.02
    assert summary["max_lean_deg"] <= 10.0
    assert summary["min_clearance"] > 0.0
    assert summary["executed"] == summary["planned_path"]
    assert [s["to"] for s in summary["switches"]] == summary["planned_path"]
    assert summary["steps"] == round(summary["duration"] / summary["control_dt"])


def test_paper_trajectory_is_clear_of_obstacles_and_consistent(
    paper_run: tuple[Path, int, str],
    params: RobotParams,
) -> None:
    out, _, _ = paper_run
    header, rows = _read_csv(out / "trajectory.csv")
    assert tuple(header[:18]) == TRAJECTORY_COLUMNS[:18]
    data = np.array([[float(v) for v in row[:17]] for row in rows])
    summary = json.loads((out / "summary.json").read_text())
    # One row per step and the final state, the one summary.json reports, last.
    assert len(rows) == summary["steps"] + 1
    final = summary["final_state"]
    assert data[-1, 1:5].tolist() == [final[k] for k in ("x", "y", "vx", "vy")]
    assert data[-1, 0] == summary["duration"]
    np.testing.assert_allclose(np.diff(data[:, 0]), summary["control_dt"], rtol=1e-9)
    r = params.ball_radius
    np.testing.assert_allclose(data[:, 1:3], r * (data[:, 5:7] + data[:, 7:9]), atol=1e-12)
    np.testing.assert_allclose(data[:, 3:5], r * (data[:, 9:11] + data[:, 11:13]), atol=1e-12)
    world = load_map(Path(__file__).parents[2] / "maps" / "paper.yaml")
    union = shapely.union_all([o.shape for o in world.obstacles])
    clearance = shapely.distance(union, shapely.points(data[:, 1:3])) - params.body_radius
    assert clearance.min() > 0.0
    assert clearance.min() == pytest.approx(summary["min_clearance"], abs=1e-9)
    assert max(abs(data[:, 7]).max(), abs(data[:, 8]).max()) <= math.radians(10)
    # The active policy column follows the switches.
    policies = [row[17] for row in rows]
    order = [p for i, p in enumerate(policies) if i == 0 or p != policies[i - 1]]
    assert order == summary["executed"]


def test_paper_flow_chain_switches_near_the_exit_speed(paper_run: tuple[Path, int, str]) -> None:
    """Sec. IV-E: the flow-through chain runs through without stopping; at each switch from a
    flow policy the speed is within 20 % of its exit speed."""
    out, _, _ = paper_run
    header, rows = _read_csv(out / "trajectory.csv")
    col = {name: i for i, name in enumerate(header)}
    t = np.array([float(row[col["t"]]) for row in rows])
    speed = np.hypot(*(np.array([float(row[col[c]]) for row in rows]) for c in ("vx", "vy")))
    summary = json.loads((out / "summary.json").read_text())
    specs = {p.id: p for p in load_policies(data_path("maps", "paper-policies.yaml"))}
    flows = [s for s in summary["switches"] if s["from"] and specs[s["from"]].kind == "flow"]
    assert len(flows) >= 10
    for switch in flows:
        at = speed[np.searchsorted(t, switch["t"])]
        exit_speed = specs[switch["from"]].speed
        assert abs(at - exit_speed) <= 0.2 * exit_speed, (switch, at)


def test_paper_figures_are_written(paper_run: tuple[Path, int, str]) -> None:
    out, _, _ = paper_run
    for name in ("paths.png", "positions.png", "body_angles.png", "prepares.png"):
        data = (out / name).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 20_000


def test_same_inputs_give_identical_outputs(
    paper_run: tuple[Path, int, str], tmp_path: Path
) -> None:
    first, _, _ = paper_run
    code, _, _ = _run(["simulate", "-o", str(tmp_path), "--quiet", "--csv-rate", "full"])
    assert code == 0
    for name in ("trajectory.csv", "paths.png", "positions.png", "body_angles.png", "prepares.png"):
        assert (first / name).read_bytes() == (tmp_path / name).read_bytes(), name
    a, b = (json.loads((d / "summary.json").read_text()) for d in (first, tmp_path))
    a.pop("wall_time"), b.pop("wall_time")
    assert a == b


def _straight_scenario(tmp_path: Path) -> tuple[Path, Path]:
    """A map with a flow-through chain along +x ending in a stop policy."""
    world = tmp_path / "line.yaml"
    world.write_text(
        "name: line\nbounds: [-2, -2, 8, 2]\nstart: {position: [0, 0]}\n"
        "goal: {position: [5.2, 0]}\nobstacles: []\n"
    )
    policies = tmp_path / "line-policies.yaml"
    policies.write_text(
        "defaults: {ellipsoid: [0.6, 0.5, 0.6, 0.45], cone_length: 1.0, speed: 0.3,"
        " goal_set: [0.05, 0.05]}\n"
        "policies:\n"
        "  - {id: F1, type: flow, goal: [1.2, 0], heading: 0}\n"
        "  - {id: F2, type: flow, goal: [2.7, 0], heading: 0}\n"
        "  - {id: F3, type: flow, goal: [4.2, 0], heading: 0}\n"
        "  - {id: S, type: stop, goal: [5.2, 0], heading: 0, cone_length: 0.5,"
        " ellipsoid: [0.8, 0.5, 1.5, 1.0]}\n"
    )
    return world, policies


def test_recorded_trajectory_obeys_the_body_equation_of_motion(
    tmp_path: Path, params: RobotParams
) -> None:
    """Along x the body's Lagrange equation reads d/dt p_phi = dL/dphi with
    p_phi = (alpha + beta cos phi) dtheta + (alpha + gamma + 2 beta cos phi) dphi and
    dL/dphi = -beta sin phi (dtheta dphi + dphi^2) + m_b g l sin phi (IJRR 2014, Eqs. 1-5):
    the change of p_phi over each window equals the integral of the generalized force,
    computed from the recorded angles and rates alone. The ball's equation adds the torque:
    d/dt p_theta = tau with p_theta = alpha dtheta + (alpha + beta cos phi) dphi."""
    world, policies = _straight_scenario(tmp_path)
    out = tmp_path / "out"
    args = ["simulate", str(world), str(policies), "-o", str(out), "--quiet", "--no-plots"]
    code, _, _ = _run([*args, "--csv-rate", "full"])
    assert code == 0
    header, rows = _read_csv(out / "trajectory.csv")
    col = {name: i for i, name in enumerate(header)}
    data = np.array([[float(row[i]) for i in range(17)] for row in rows])
    t, ph, dth, dph, tau = (data[:, col[c]] for c in ("t", "phi_x", "dtheta_x", "dphi_x", "tau_x"))
    assert np.abs(data[:, col["phi_y"]]).max() < 1e-12
    alpha, beta, gamma = PlanarBallbot(params).constants
    mb_g_l = params.body_mass * params.gravity * params.com_height
    p_phi = (alpha + beta * np.cos(ph)) * dth + (alpha + gamma + 2 * beta * np.cos(ph)) * dph
    force = -beta * np.sin(ph) * (dth * dph + dph**2) + mb_g_l * np.sin(ph)
    p_theta = alpha * dth + (alpha + beta * np.cos(ph)) * dph
    window = 500
    for start in range(0, len(t) - window, window):
        sl = slice(start, start + window + 1)
        change = p_phi[start + window] - p_phi[start]
        integral = np.trapezoid(force[sl], t[sl])
        # Trapezoidal quadrature of a smooth force at 500 Hz: errors of order 1e-6 N m s.
        assert change == pytest.approx(integral, abs=2e-5)
        # tau is held over each step (zero-order hold): a left Riemann sum is exact for it.
        assert p_theta[start + window] - p_theta[start] == pytest.approx(
            np.sum(tau[start : start + window]) * params.control_dt, abs=1e-9
        )
    # A wrong constant would break it: the body's inertia matters to the balance.
    wrong = (alpha + gamma * 1.1 + 2 * beta * np.cos(ph)) * dph + (alpha + beta * np.cos(ph)) * dth
    drift = [
        abs(
            (wrong[s + window] - wrong[s])
            - np.trapezoid(force[s : s + window + 1], t[s : s + window + 1])
        )
        for s in range(0, len(t) - window, window)
    ]
    assert max(drift) > 1e-2


def _csv(tmp_path: Path, name: str, *options: str) -> list[list[str]]:
    """The rows of trajectory.csv of the straight scenario simulated with ``options``."""
    world, policies = _straight_scenario(tmp_path)
    out = tmp_path / name
    args = ["simulate", str(world), str(policies), "-o", str(out), "-q", "--no-plots"]
    assert _run([*args, *options])[0] == 0
    return _read_csv(out / "trajectory.csv")[1]


def test_the_default_csv_keeps_50_rows_a_second_and_the_final_state(tmp_path: Path) -> None:
    """Every 500 Hz step made 21.6 MB for a 104 s run; by default a row every 20 ms."""
    full = _csv(tmp_path, "full", "--csv-rate", "full")
    default = _csv(tmp_path, "default")
    assert default == full[:-1][::10] + full[-1:]
    t = np.array([float(row[0]) for row in default])
    np.testing.assert_allclose(np.diff(t[:-1]), 0.02, rtol=1e-9)
    summary = json.loads((tmp_path / "default" / "summary.json").read_text())
    assert t[-1] == summary["duration"]  # the final state, the one summary.json reports
    assert [float(v) for v in default[-1][1:5]] == list(summary["final_state"].values())


def test_csv_rate_and_every_keep_the_steps_asked_for(tmp_path: Path) -> None:
    full = _csv(tmp_path, "full", "--csv-rate", "full")
    assert len(full) == json.loads((tmp_path / "full" / "summary.json").read_text())["steps"] + 1
    assert _csv(tmp_path, "every1", "--every", "1") == full
    assert _csv(tmp_path, "rate500", "--csv-rate", "500") == full
    # Every tenth step, and the final state last.
    assert _csv(tmp_path, "every10", "--every", "10") == full[:-1][::10] + full[-1:]
    assert _csv(tmp_path, "rate100", "--csv-rate", "100") == full[:-1][::5] + full[-1:]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--csv-rate", "0"], "Invalid value for '--csv-rate'"),
        (["--csv-rate", "-5"], "Invalid value for '--csv-rate'"),
        (["--csv-rate", "nan"], "Invalid value for '--csv-rate'"),
        (["--csv-rate", "fast"], "Invalid value for '--csv-rate'"),
        (["--csv-rate", "full", "--every", "2"], "--csv-rate and --every exclude each other"),
    ],
)
def test_bad_csv_rates_are_usage_errors(tmp_path: Path, options, message) -> None:
    code, _, stderr = _run(["simulate", "-o", str(tmp_path / "out"), *options])
    assert code == 2 and message in stderr
    assert not (tmp_path / "out").exists()


def test_timeout_exits_1_with_the_outcome(tmp_path: Path) -> None:
    world, policies = _straight_scenario(tmp_path)
    code, _, stderr = _run(
        [
            "simulate",
            str(world),
            str(policies),
            "-o",
            str(tmp_path / "o"),
            "--duration",
            "3",
            "--no-plots",
        ]
    )
    assert code == 1 and "timeout" in stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["outcome"] == "timeout"


def test_no_plan_exits_1_and_says_why(tmp_path: Path) -> None:
    world, policies = _straight_scenario(tmp_path)
    world.write_text(
        world.read_text().replace("goal: {position: [5.2, 0]}", "goal: {position: [7, 1]}")
    )
    code, _, stderr = _run(
        ["simulate", str(world), str(policies), "-o", str(tmp_path / "o"), "--no-plots"]
    )
    assert code == 1 and "goal" in stderr.lower()
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["outcome"] == "no-plan" and summary["no_plan_reason"] == "goal-not-covered"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["only-a-map.yaml"], "give both MAP and POLICIES"),
        (["missing.yaml", "missing-policies.yaml"], "missing.yaml: cannot read file"),
    ],
)
def test_bad_simulate_input_exits_2_without_output(
    tmp_path: Path, args: list[str], message: str
) -> None:
    out = tmp_path / "o"
    code, _, stderr = _run(["simulate", *args, "-o", str(out)])
    assert code == 2 and message in stderr and "Traceback" not in stderr
    assert stderr.startswith("error: ")
    assert not out.exists()


def test_the_map_scenario_section_disturbs_the_run_and_options_replace_its_entries(
    tmp_path: Path,
) -> None:
    """Issue 5: disturbances are settable in the map file; each command-line option replaces
    its entry, and summary.json records what was used."""
    world, policies = _straight_scenario(tmp_path)
    world.write_text(
        world.read_text()
        + "scenario:\n"
        + "  pushes: [{t: 4, force: [0, 15], duration: 0.5}]\n"
        + "  random_pushes: {count: 1, force: [12, 14]}\n"
        + "  sensor_noise: {angle: 0.0001, rate: 0.001}\n"
        + "  model_error: 0.05\n"
    )

    def summary(*options: str) -> dict:
        out = tmp_path / "-".join(options or ("file",))
        args = ["simulate", str(world), str(policies), "-o", str(out), "--quiet", "--no-plots"]
        code, _, _ = _run([*args, "--seed", "3", *options])
        assert code == 0
        return json.loads((out / "summary.json").read_text())

    from_file = summary()
    pushes = from_file["pushes"]
    assert len(pushes) == 2 and {"t": 4.0, "fx": 0.0, "fy": 15.0, "duration": 0.5} in pushes
    (drawn,) = [p for p in pushes if p["t"] != 4.0]
    assert 12.0 <= math.hypot(drawn["fx"], drawn["fy"]) <= 14.0
    assert from_file["sensor_noise"] == {"sigma_angle": 0.0001, "sigma_rate": 0.001}
    assert from_file["model_error"]["fraction"] == 0.05
    assert [e["t"] for e in from_file["events"] if e["kind"] == "push"] == [p["t"] for p in pushes]

    replaced = summary("--push", "2,10,0,0.5", "--random-pushes", "0")
    assert replaced["pushes"] == [{"t": 2.0, "fx": 10.0, "fy": 0.0, "duration": 0.5}]
    assert replaced["sensor_noise"] == from_file["sensor_noise"]
    harder = summary("--push-force", "30,31", "--model-error", "0")
    (drawn,) = [p for p in harder["pushes"] if p["t"] != 4.0]
    assert 30.0 <= math.hypot(drawn["fx"], drawn["fy"]) <= 31.0
    assert harder["model_error"] is None
    plain = summary("--no-scenario")
    assert plain["pushes"] == [] and plain["sensor_noise"] is None
    assert plain["model_error"] is None
    quiet = summary("--sensor-noise", "0,0")
    assert quiet["pushes"] == pushes and quiet["sensor_noise"] == {
        "sigma_angle": 0.0,
        "sigma_rate": 0.0,
    }


def test_a_push_after_the_run_ended_is_said_not_applied(tmp_path: Path) -> None:
    args = ["simulate", "-o", str(tmp_path), "--no-plots", "--duration", "5"]
    result = CliRunner().invoke(cli, [*args, "--push", "2,10,0,0.5", "--push", "7,10,0,0.5"])
    assert "the push at 7 s was not applied: the run ended at 5 s" in result.stderr
    assert "the push at 2 s" not in result.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [p["t"] for p in summary["pushes"]] == [2.0]


def test_a_push_between_two_control_steps_never_acts_and_is_said_so(tmp_path: Path) -> None:
    """0.5 ms from 1.0001 s holds no step start (every 2 ms): the run is the unpushed one."""
    args = ["simulate", "--no-plots", "--duration", "1.2"]
    alone = CliRunner().invoke(cli, [*args, "-o", str(tmp_path / "alone")])
    pushed = CliRunner().invoke(
        cli, [*args, "-o", str(tmp_path / "pushed"), "--push", "1.0001,40,0,0.0005"]
    )
    assert "the push at 1.0001 s was not applied: it lies between two control steps" in (
        pushed.stderr
    )
    assert "not applied" not in alone.stderr
    same = [(tmp_path / d / "trajectory.csv").read_bytes() for d in ("alone", "pushed")]
    assert same[0] == same[1]
    assert json.loads((tmp_path / "pushed" / "summary.json").read_text())["pushes"] == []
