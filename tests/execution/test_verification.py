"""verify_domains: verdicts on policies known to converge, to fail and in between; leaning
against upright samples; the sequential rule on a policy; the cache; the CLI's options."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.dynamics.model import Ballbot, RobotParams, external_state
from ballbotnav.execution.convergence import (
    DEFAULT_LEAN,
    DEFAULT_OPTIONS,
    certify_sequence,
    run_block,
    sample_states,
    verify_domains,
)
from ballbotnav.execution.montecarlo import Block, InProcessEngine, block_bounds
from ballbotnav.execution.statistics import clopper_pearson, sequence_certificate
from ballbotnav.geometry.domains import Domain
from ballbotnav.io.cache import ResultCache
from ballbotnav.io.files import data_path, validate
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.plan import plan_navigation


def stop(pid: str, axes: tuple[float, ...], *, x: float = 1.0, outer: float = 1.75) -> Domain:
    return Domain(
        id=pid,
        kind="stop",
        goal_position=np.array([x, 2.0]),
        heading=math.radians(30),
        speed=0.0,
        semi_axes=np.array(axes),
        cone_length=1.0 if outer == 1.75 else 0.6,
        outer_scale=outer,
        goal_set=(0.08, 0.08),
    )


GOOD = stop("GOOD", (0.6, 0.4, 0.6, 0.45))  # the bundled stop policies' shape
BIG = stop("BIG", (0.8, 0.5, 3.0, 3.0), outer=1.25)  # velocities up to 3 m/s in a 0.6 m cone
MIDDLE = stop("MIDDLE", (0.8, 0.5, 1.5, 1.0), outer=1.25)  # about half converge


class CountingEngine(InProcessEngine):
    """The in-process engine, counting the blocks it runs per policy."""

    def __init__(self) -> None:
        super().__init__()
        self.ran: list[tuple[str, int]] = []

    def submit(self, fn, tasks):
        self.ran += [(t.domain.id, t.index) for t in tasks]
        super().submit(fn, tasks)


@pytest.mark.slow
def test_verdicts_on_a_converging_a_failing_and_an_in_between_policy(bot: Ballbot) -> None:
    good, big = verify_domains(bot, [GOOD, BIG], samples=30, min_rate=0.85, seed=1)
    assert good.verdict == "verified" and good.converged >= 28
    assert big.verdict == "refuted" and big.upper < 0.85
    (middle,) = verify_domains(bot, [MIDDLE], samples=30, min_rate=0.35, seed=1)
    assert 0.2 < middle.rate < 0.8 and middle.verdict == "undecided"
    assert middle.lower < 0.35 <= middle.upper
    for c in (good, big, middle):
        lower, upper = clopper_pearson(c.converged, c.samples, 0.95)
        assert (c.lower, c.upper) == (lower, upper) and c.level == 0.95
        assert c.converged + c.left_outer + c.fell <= c.samples == 30


@pytest.mark.slow
def test_leaning_samples_share_the_ball_states_and_converge_less(
    bot: Ballbot, params: RobotParams
) -> None:
    upright = sample_states(GOOD, 40, np.random.default_rng(4), params.ball_radius, None)
    box = (math.radians(3), math.radians(6))
    leaning = sample_states(GOOD, 40, np.random.default_rng(4), params.ball_radius, box)
    r = params.ball_radius
    assert np.allclose(external_state(leaning, r), external_state(upright, r))
    assert np.all(upright[:, [2, 3, 6, 7]] == 0)
    assert np.all(np.abs(leaning[:, 2:4]) <= box[0]) and np.all(np.abs(leaning[:, 6:8]) <= box[1])
    assert np.abs(leaning[:, 2:4]).max() > 0.8 * box[0]
    (straight,) = verify_domains(bot, [GOOD], samples=30, lean=None)
    (tilted,) = verify_domains(bot, [GOOD], samples=30, lean=(3.0, 6.0))
    assert tilted.converged < straight.converged


@pytest.mark.slow
def test_auto_stops_at_the_first_look_for_a_clear_failure(bot: Ballbot) -> None:
    (big,) = verify_domains(bot, [BIG], samples=None, max_samples=2000)
    assert big.samples == 100 and big.verdict == "refuted"
    assert big.level == pytest.approx(1 - 0.05 / 6)


def test_blocks_are_cut_at_every_look() -> None:
    assert block_bounds((100, 200)) == [(0, 100), (100, 200)]
    assert block_bounds((100, 200), 50) == [(0, 50), (50, 100), (100, 150), (150, 200)]
    assert block_bounds((30,)) == [(0, 30)]
    assert block_bounds((60, 130), 50) == [(0, 50), (50, 60), (60, 100), (100, 130)]
    assert block_bounds((100, 200, 400, 800, 1600, 2000))[-3:] == [
        (800, 1200),
        (1200, 1600),
        (1600, 2000),
    ]


@pytest.mark.slow
def test_result_is_the_sum_of_its_blocks_whatever_else_is_checked(
    bot: Ballbot, params: RobotParams
) -> None:
    alone = verify_domains(bot, [MIDDLE], samples=60, seed=3, block_size=50)
    together = verify_domains(bot, [BIG, MIDDLE], samples=60, seed=3, block_size=50)
    assert together[1] == alone[0]
    lean = (math.radians(DEFAULT_LEAN[0]), math.radians(DEFAULT_LEAN[1]))
    blocks = [
        run_block(Block(MIDDLE, k, n, 3, lean, params, DEFAULT_OPTIONS))
        for k, n in enumerate((50, 10))
    ]
    assert alone[0].converged == sum(b.converged for b in blocks)
    assert alone[0].left_outer == sum(b.left_outer for b in blocks)
    assert alone[0].samples == 60


@pytest.mark.slow
def test_cache_hit_miss_after_an_edit_and_corrupt_entries(tmp_path: Path, bot: Ballbot) -> None:
    cache = ResultCache(tmp_path / "cache")
    a, b = stop("A", (0.6, 0.4, 0.6, 0.45)), stop("B", (0.6, 0.4, 0.6, 0.45), x=3.0)
    first_engine = CountingEngine()
    first = verify_domains(bot, [a, b], samples=8, cache=cache, engine=first_engine)
    assert sorted(first_engine.ran) == [("A", 0), ("B", 0)]
    # Hit: nothing runs, same result.
    again = CountingEngine()
    assert verify_domains(bot, [a, b], samples=8, cache=cache, engine=again) == first
    assert again.ran == []
    # Edit one policy: only it is recomputed.
    edited = stop("B", (0.6, 0.4, 0.6, 0.5), x=3.0)
    after_edit = CountingEngine()
    third = verify_domains(bot, [a, edited], samples=8, cache=cache, engine=after_edit)
    assert after_edit.ran == [("B", 0)] and third[0] == first[0]
    # Corrupt every entry in two ways: a flipped digit, a truncated file.
    entries = sorted((tmp_path / "cache").rglob("*.json"))
    assert len(entries) == 3
    text = entries[0].read_text()
    entries[0].write_text(text.replace('"converged": ', '"converged": 1', 1))
    entries[1].write_text(entries[1].read_text()[: len(text) // 2])
    entries[2].write_text("")
    recomputed = CountingEngine()
    assert verify_domains(bot, [a, b], samples=8, cache=cache, engine=recomputed) == first
    assert verify_domains(bot, [a, edited], samples=8, cache=cache) == third
    assert len(recomputed.ran) == 2  # both of [a, b] came from corrupt entries


def test_certificate_of_a_sequence(bot: Ballbot) -> None:
    checks = {c.id: c for c in verify_domains(bot, [GOOD, BIG], samples=5)}
    cert = certify_sequence(["GOOD", "BIG"], checks, 0.95)
    counts = [(c.converged, c.samples, c.level) for c in checks.values()]
    assert cert.lower == sequence_certificate(counts) == 0.0  # BIG fails
    alone = certify_sequence(["GOOD"], checks, 0.95)
    assert alone.lower == pytest.approx(checks["GOOD"].lower) and alone.path == ("GOOD",)
    # It reaches plan.json when a check was run.
    paper = load_scenario(
        str(data_path("maps", "paper.yaml")), str(data_path("maps", "paper-policies.yaml"))
    )
    plan = plan_navigation(paper.map, paper.policies, paper.robot)
    assert "certificate" not in plan.to_document("m", "p")
    document = plan.to_document("m", "p", certificate=alone.to_document())
    assert validate(document, "plan", "plan.json") == []
    assert document["certificate"]["lower"] == alone.lower


def _line(tmp_path: Path) -> list[str]:
    world = tmp_path / "line.yaml"
    world.write_text(
        "name: line\nbounds: [-2, -2, 8, 2]\nstart: {position: [0, 0]}\n"
        "goal: {position: [2.2, 0]}\nobstacles: []\n"
    )
    policies = tmp_path / "line-policies.yaml"
    policies.write_text(
        "defaults: {ellipsoid: [0.6, 0.4, 0.6, 0.45], cone_length: 1.0, outer_scale: 1.75}\n"
        "policies:\n"
        "  - {id: A, type: stop, goal: [1.0, 0], heading: 0}\n"
        "  - {id: B, type: stop, goal: [2.2, 0], heading: 0}\n"
        "  - {id: C, type: stop, goal: [4.5, 0], heading: 180}\n"
    )
    return ["check-domains", str(world), str(policies)]


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--samples", "10000000"], "would take"),
        (["--samples", "-3"], "-3 is negative: give a count of samples"),
        (["--samples", "lots"], "neither a whole number"),
        (["--lean", "1"], "two numbers"),
        (["--lean", "45,1"], "at most 30"),
        (["--upright", "--lean", "1,2"], "exclude each other"),
        (["--workers", "2", "--scheduler", "tcp://x:1"], "exclude each other"),
        (["--confidence", "1"], "--confidence"),
    ],
)
def test_bad_options_are_usage_errors_before_any_work(tmp_path, option, message) -> None:
    args = _line(tmp_path)
    args[1] = str(tmp_path / "missing.yaml")  # would be exit 2 too, but only if loaded
    result = CliRunner().invoke(cli, [*args, *option])
    assert result.exit_code == 2 and message in result.stderr, result.stderr
    assert "missing.yaml" not in result.stderr


def test_help_explains_the_columns_and_ends_with_an_example() -> None:
    text = CliRunner().invoke(cli, ["check-domains", "--help"]).stdout
    for column in ("clearance", "prepared_by", "left_outer", "lower, upper", "verdict"):
        assert column in text
    description = text.split("\nOptions:")[0].rstrip()
    assert description.splitlines()[-1].strip().startswith("ballbotnav check-domains")


@pytest.mark.slow
def test_cli_records_the_sampling_the_certificate_and_why_not(tmp_path: Path) -> None:
    args = [*_line(tmp_path), "--samples", "6", "--json", "--cache", str(tmp_path / "c")]
    documents = {}
    for extra in ([], ["--upright"], ["--lean", "0.5,1"]):
        result = CliRunner().invoke(cli, [*args, *extra])
        document = json.loads(result.stdout)
        assert validate(document, "check", "check.json") == []
        documents[tuple(extra)] = document
        assert result.exit_code == 1  # 6 samples verify nothing at 0.95
    assert documents[()]["sampling"]["lean"] == {
        "lean_deg": DEFAULT_LEAN[0],
        "lean_rate_deg_s": DEFAULT_LEAN[1],
    }
    assert documents[("--upright",)]["sampling"]["lean"] is None
    assert documents[("--lean", "0.5,1")]["sampling"]["lean"]["lean_deg"] == 0.5
    document = documents[()]
    cert = document["certificate"]
    assert cert["path"] == ["A", "B"] and 0 <= cert["lower"] <= 1
    # C (headed back) has no successor, A and B ahead: why not, with the change that fixes it.
    assert [(w["from"], w["to"]) for w in document["why_not"]] == [("C", "B"), ("C", "A")]
    assert document["why_not"][0]["term"] == "past the tip"
    table = CliRunner().invoke(cli, [*_line(tmp_path), "--samples", "6", "--cache", args[-1]])
    assert "why not" in table.stdout and "C -> B" in table.stdout
    assert "union bound (secondary): P(every policy of the sequence converges) >=" in table.stdout


def test_end_to_end_runs_last_long_enough_for_a_long_route(monkeypatch) -> None:
    """The end-to-end check's runs had the executor's fixed 300 s: every run of a 130 m
    route (about 650 s at the placed runs' 0.2 m/s) timed out and the placement was
    refuted. They now last the plan's cost over SLOWEST_RUN, 300 s at least (the paper's
    15 m keep the 300 s)."""
    import dataclasses

    from ballbotnav.execution import simulation, verification
    from ballbotnav.execution.convergence import CheckSettings

    scenario = load_scenario(
        data_path("maps", "paper.yaml"), data_path("maps", "paper-policies.yaml")
    )
    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    assert plan.cost < 20 and simulation.navigation_options(plan).duration == 300.0
    long = dataclasses.replace(plan, cost=130.0)
    assert simulation.navigation_options(long).duration == pytest.approx(
        130.0 / simulation.SLOWEST_RUN
    )
    seen = []
    monkeypatch.setattr(verification, "verify_domains", lambda *a, **k: [])
    monkeypatch.setattr(verification, "certify_sequence", lambda *a: None)
    monkeypatch.setattr(verification, "check_sequence", lambda *a, **k: seen.append(k["options"]))
    verification.verify_plan(scenario, long, CheckSettings(), target=0.9)
    assert [o.duration for o in seen] == [pytest.approx(1300.0)]
