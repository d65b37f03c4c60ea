"""The end-to-end check (issue 17 §3): whole navigations from the start by the executor, with
exact bounds and a verdict; a robust placement verified, a fragile one refuted; the same
result on any engine and from the cache; check-domains reports it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.execution.disturbances import Disturbances
from ballbotnav.execution.montecarlo import InProcessEngine
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.sequence_check import check_sequence
from ballbotnav.execution.statistics import clopper_pearson
from ballbotnav.io.cache import ResultCache
from ballbotnav.io.files import validate
from ballbotnav.io.scenario import load_world
from ballbotnav.placement.placer import place

# A short straight run: 4 m across an empty room.
ROOM = """\
bounds: [0, 0, 6, 3]
start: {position: [1, 1.5]}
goal: {position: [5, 1.5]}
"""


@pytest.fixture(scope="module")
def room(tmp_path_factory) -> tuple[Path, Scenario]:
    path = tmp_path_factory.mktemp("room") / "room.yaml"
    path.write_text(ROOM)
    world, disturbances, robot = load_world(str(path))
    placement = place(world, robot, verify=None)
    return path, Scenario(world, placement.policies, robot, disturbances)


class Blocks(InProcessEngine):
    """The in-process engine, counting the tasks it runs."""

    def __init__(self) -> None:
        super().__init__()
        self.tasks = 0

    def submit(self, fn, tasks):
        tasks = list(tasks)
        self.tasks += len(tasks)
        return super().submit(fn, tasks)


@pytest.mark.slow
def test_a_robust_placement_is_verified_with_exact_bounds(room, tmp_path):
    _, scenario = room
    engine = Blocks()
    check = check_sequence(scenario, engine=engine, cache=ResultCache(tmp_path / "c"))
    assert check.verdict == "verified" and check.reached == check.runs
    # The bounds are the exact Clopper-Pearson ones at the per-look level, and clear 0.9.
    lower, upper = clopper_pearson(check.reached, check.runs, check.level)
    assert (check.lower, check.upper) == (float(lower), float(upper)) and check.lower >= 0.9
    assert engine.tasks == check.runs // 25  # a task per 25 runs, stopped at the first look
    # From the cache: the same result, no task run.
    again = Blocks()
    assert check_sequence(scenario, engine=again, cache=ResultCache(tmp_path / "c")) == check
    assert again.tasks == 0


@pytest.mark.slow
def test_a_fragile_placement_is_refuted_and_its_failures_counted(room):
    """Pushes of 300-400 N (for 0.5 s: a 3-4 m/s kick to a 50 kg robot) knock the robot
    over or out of every domain: the end-to-end bound refutes the placement, although each
    policy alone is what the robust run verified."""
    _, scenario = room
    check = check_sequence(
        scenario, disturbances=Disturbances(random_pushes=2, push_force=(300.0, 400.0))
    )
    assert check.verdict == "refuted" and check.upper < 0.9
    assert sum(check.failures.values()) == check.runs - check.reached > 0
    assert set(check.failures) <= {"fell", "timeout", "collision", "lost", "diverged", "no-plan"}


@pytest.mark.slow
def test_check_domains_reports_the_sequence_and_fails_on_a_refuted_one(room, tmp_path):
    path, scenario = room
    policies = tmp_path / "room-policies.yaml"
    policies.write_text(place(scenario.map, scenario.robot, verify=None).to_yaml())
    (tmp_path / "pushed").mkdir()
    pushed = tmp_path / "pushed" / "room.yaml"  # the same map's name, the policies' map
    pushed.write_text(ROOM + "scenario:\n  random_pushes: {count: 2, force: [300, 400]}\n")
    runner = CliRunner()
    args = ["--samples", "auto", "--json", "--no-cache"]
    for world, verdict, code in ((path, "verified", 0), (pushed, "refuted", 1)):
        result = runner.invoke(cli, ["check-domains", str(world), str(policies), *args])
        document = json.loads(result.stdout)
        assert validate(document, "check", "check.json") == []
        sequence = document["sequence"]
        assert sequence["verdict"] == verdict and result.exit_code == code, result.stderr
        assert sequence["runs"] >= 25 and 0 <= sequence["lower"] <= sequence["upper"] <= 1
        assert sum(sequence["failures"].values()) == sequence["runs"] - sequence["reached"]
    text = runner.invoke(cli, ["check-domains", str(pushed), str(policies), "--samples", "auto"])
    assert "end to end:" in text.stdout and "refuted against 0.9" in text.stdout
    assert "union bound (secondary)" in text.stdout
