"""Runs that must end sanely (issue 12: diverged models, runaway durations) and the records a
run leaves (typed events, whole-step times, only the pushes applied)."""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.dynamics.model import Ballbot, RobotParams
from ballbotnav.errors import InputError
from ballbotnav.execution.disturbances import Disturbances, Push
from ballbotnav.execution.events import Replan
from ballbotnav.execution.executor import ExecutionOptions, execute
from ballbotnav.execution.modes import Outcome
from ballbotnav.execution.simulation import simulate, summary_document
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.world import MapTarget
from ballbotnav.io.files import data_path
from ballbotnav.io.scenario import load_scenario

MAPS = Path(__file__).parents[2] / "maps"
# The parametrize arguments below are built at import, before any fixture exists.
PARAMS = RobotParams.default()


def _summary(sim) -> dict:
    return summary_document(sim, map_path="m", policies_path="p", seed=0, wall_time=0.0)


@pytest.mark.parametrize(
    "wild",
    [
        dataclasses.replace(PARAMS, gains=dataclasses.replace(PARAMS.gains, balance_p=1e12)),
        dataclasses.replace(PARAMS, friction=True, viscous_friction=1e9),
    ],
    ids=["balance gain 1e12", "friction 1e9"],
)
def test_a_meaningless_model_diverges_at_a_step_with_a_physical_final_state(
    wild: RobotParams, chain: Callable[..., list[Domain]], start_at: Callable[..., np.ndarray]
) -> None:
    seq = chain()
    bot = Ballbot(wild)
    run = execute(bot, seq, start_at((-0.2, 0.0)), target=MapTarget(seq[-1].goal_position, 0.05))
    assert run.outcome[0] == Outcome.DIVERGED
    # It is caught at once, not after the lean has grown to 1e16 degrees.
    assert run.steps[0] < 50 and run.end_time[0] == run.steps[0] * wild.control_dt
    assert np.isfinite(run.final_state).all()
    assert np.abs(run.final_state[0, 2:4]).max() < np.radians(30)


def test_the_default_robot_does_not_diverge_when_it_falls(
    bot: Ballbot, chain: Callable[..., list[Domain]], start_at: Callable[..., np.ndarray]
) -> None:
    """A real fall (leaning 29.9 deg and tipping at 3 rad/s, the ball at rest) is 'fell'."""
    stop = chain()[-1]
    start = start_at((4.4, 0.1))
    start[0, 2], start[0, 6] = np.radians(29.9), 3.0
    start[0, 0] -= start[0, 2]
    start[0, 4] -= start[0, 6]
    run = execute(bot, [stop], start)
    assert run.outcome[0] == Outcome.FELL and run.steps[0] < 10


def test_a_run_of_years_or_gigabytes_is_refused_up_front(
    bot: Ballbot,
    params: RobotParams,
    chain: Callable[..., list[Domain]],
    start_at: Callable[..., np.ndarray],
) -> None:
    seq = chain()
    with pytest.raises(InputError) as err:
        execute(bot, seq, start_at((-0.2, 0.0)), options=ExecutionOptions(duration=1e9))
    (problem,) = err.value.problems
    assert problem.field == "duration" and "5e+11 control steps" in problem.message
    fast = Ballbot(dataclasses.replace(params, control_rate=100000.0))
    with pytest.raises(InputError, match=r"3e\+07 control steps \(4\.08e\+03 MB recorded\)"):
        execute(fast, seq, start_at((-0.2, 0.0)), record=True)


def test_simulate_duration_1e9_exits_2_without_output(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["simulate", "--duration", "1e9", "-o", str(out), "-q"])
    assert result.exit_code == 2
    assert "duration" in result.output and "control steps" in result.output
    assert not (out / "summary.json").exists()


SCENARIO = load_scenario(data_path("maps", "paper.yaml"), data_path("maps", "paper-policies.yaml"))


def test_summary_lists_only_the_pushes_applied_and_times_are_whole_steps() -> None:
    late = Push(1000.0, 20.0, 0.0, 0.5)
    sim = simulate(SCENARIO, disturbances=Disturbances(pushes=(Push(5.0, 20.0, 0.0, 0.5), late)))
    summary = _summary(sim)
    assert sim.outcome is Outcome.REACHED and summary["duration"] < 1000.0
    assert summary["pushes"] == [{"t": 5.0, "fx": 20.0, "fy": 0.0, "duration": 0.5}]
    assert [e["t"] for e in summary["events"] if e["kind"] == "push"] == [5.0]
    rate = SCENARIO.robot.control_rate
    for t in [summary["duration"], *(e["t"] for e in summary["events"])]:
        # A whole number of steps, printed as such (43.434, not 43.43400000000712).
        assert t == round(t * rate) / rate
        assert len(repr(t)) <= 8


def test_policy_ids_with_separators_survive_into_summary_json(tmp_path: Path) -> None:
    """Events carry ids as tuples: an id containing ', ' or ' -> ' comes out whole."""
    text = (MAPS / "paper-policies.yaml").read_text()
    odd = re.sub(r"\{id: (\w+),", r'{id: "\1, a -> b",', text)
    policies = tmp_path / "odd-policies.yaml"
    policies.write_text(odd)
    scenario = load_scenario(MAPS / "paper.yaml", policies)
    ids = {p.id for p in scenario.policies}
    assert "S1, a -> b" in ids
    sim = simulate(scenario, disturbances=Disturbances(pushes=(Push(20.0, 60.0, 0.0, 0.5),)))
    replans = [e for e in sim.execution.events[0] if isinstance(e, Replan)]
    assert replans and all(set(e.path) <= ids for e in replans)
    document = json.loads(json.dumps(_summary(sim)))
    paths = [e["path"] for e in document["events"] if e["kind"] == "replan"]
    assert paths == [list(e.path) for e in replans]
    assert set(document["executed"]) <= ids


def test_simulate_lasts_long_enough_for_its_route_unless_told(tmp_path: Path, monkeypatch) -> None:
    """Without --duration a run may last the plan's cost over SLOWEST_RUN (a fixed 300 s cut
    long routes short); a given --duration still ends the run."""
    from ballbotnav.execution import simulation

    monkeypatch.setattr(simulation, "SLOWEST_RUN", 0.02)  # the paper's ~15 m then need 750 s
    seen = []
    real = simulation.simulate

    def spy(scenario, options=None, **kwargs):
        seen.append((options.duration, kwargs["plan"].cost))
        return real(scenario, options, **kwargs)

    monkeypatch.setattr(simulation, "simulate", spy)
    result = CliRunner().invoke(cli, ["simulate", "-o", str(tmp_path / "a"), "--no-plots", "-q"])
    assert result.exit_code == 0, result.output
    (duration, cost), *_ = seen
    assert cost > 10.0 and duration == pytest.approx(cost / 0.02) and duration > 300.0
    cut = CliRunner().invoke(
        cli, ["simulate", "--duration", "5", "-o", str(tmp_path / "b"), "--no-plots", "-q"]
    )
    assert cut.exit_code == 1 and seen[-1][0] == 5.0
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["outcome"] == "timeout" and summary["duration"] == 5.0
