"""The Monte Carlo convergence check of a policy's domain (Sec. IV-B) and its CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.dynamics.model import Ballbot, RobotParams, external_state, upright_states
from ballbotnav.execution.convergence import DEFAULT_LEAN, check_convergence
from ballbotnav.execution.executor import execute
from ballbotnav.execution.modes import Outcome
from ballbotnav.geometry.domains import Domain
from ballbotnav.io.files import data_path, validate


def _stop(semi_axes: tuple[float, ...], cone_length: float) -> Domain:
    return Domain(
        id="S",
        kind="stop",
        goal_position=np.array([1.0, 2.0]),
        heading=math.radians(30),
        speed=0.0,
        semi_axes=np.array(semi_axes),
        cone_length=cone_length,
        outer_scale=1.25,
        goal_set=(0.05, 0.05),
    )


def test_counts_add_up_and_agree_with_the_executor(bot: Ballbot, params: RobotParams) -> None:
    domain = _stop((0.8, 0.5, 1.5, 1.0), 0.6)
    result = check_convergence(bot, domain, 24, np.random.default_rng(7))
    assert result.samples == 24
    assert result.converged + result.left_outer + result.fell <= 24
    assert result.rate == result.converged / 24
    # The same samples through the executor directly give the same outcomes.
    states = upright_states(domain.sample(24, np.random.default_rng(7)), params.ball_radius)
    run = execute(bot, [domain], states)
    assert (run.outcome == Outcome.REACHED).sum() == result.converged
    assert (run.outcome == Outcome.LOST).sum() == result.left_outer
    reached = run.outcome == Outcome.REACHED
    if reached.any():
        assert result.worst_time == run.end_time[reached].max()
        final = external_state(run.final_state[reached], params.ball_radius)
        assert domain.in_goal_set(final).all()


def test_same_seed_same_result_and_samples_lie_in_the_domain(bot: Ballbot) -> None:
    domain = _stop((0.8, 0.5, 1.5, 1.0), 0.6)
    a = check_convergence(bot, domain, 12, np.random.default_rng(3))
    b = check_convergence(bot, domain, 12, np.random.default_rng(3))
    assert a == b
    assert domain.contains(domain.sample(500, np.random.default_rng(3))).all()


def test_an_oversized_domain_converges_less_than_a_modest_one(bot: Ballbot) -> None:
    """Velocities up to 3 m/s in a 1 m cone: most samples cannot stay inside D'."""
    modest = check_convergence(bot, _stop((0.8, 0.5, 1.5, 1.0), 0.6), 40, np.random.default_rng(1))
    oversized = check_convergence(
        bot, _stop((0.8, 0.5, 3.0, 3.0), 0.6), 40, np.random.default_rng(1)
    )
    assert oversized.rate < 0.5
    assert oversized.rate < modest.rate
    assert oversized.left_outer > modest.left_outer


def _scenario(tmp_path: Path, extra_policy: str = "") -> tuple[Path, Path]:
    world = tmp_path / "line.yaml"
    world.write_text(
        "name: line\nbounds: [-2, -2, 6, 2]\nstart: {position: [0, 0]}\n"
        "goal: {position: [2.2, 0]}\nobstacles: []\n"
    )
    policies = tmp_path / "line-policies.yaml"
    policies.write_text(
        "defaults: {ellipsoid: [0.8, 0.5, 1.5, 1.0], cone_length: 0.6}\n"
        "policies:\n"
        "  - {id: A, type: stop, goal: [1.0, 0], heading: 0}\n"
        "  - {id: B, type: stop, goal: [2.2, 0], heading: 0}\n" + extra_policy
    )
    return world, policies


def test_cli_reports_mc_per_kept_policy_and_fails_unless_verified(tmp_path: Path) -> None:
    world, policies = _scenario(
        tmp_path,
        "  - {id: BIG, type: stop, goal: [3.5, 0], heading: 0, ellipsoid: [0.8, 0.5, 3.0, 3.0]}\n",
    )
    args = ["check-domains", str(world), str(policies), "--samples", "20", "--seed", "5"]
    args += ["--no-cache"]
    result = CliRunner().invoke(cli, [*args, "--json", "--min-rate", "0.5"])
    document = json.loads(result.stdout)
    assert validate(document, "check", "check.json") == []
    mc = {d["id"]: d["mc"] for d in document["domains"]}
    assert set(mc) == {"A", "B", "BIG"}
    assert all(m["samples"] == 20 for m in mc.values())
    assert mc["BIG"]["rate"] < 0.5 and mc["BIG"]["verdict"] == "refuted"
    assert mc["BIG"]["upper"] < 0.5
    assert result.exit_code == 1 and not document["ok"]
    assert "BIG (refuted" in result.stderr and "at least 50%" in result.stderr
    # The table shows the same numbers; the run is reproducible.
    table = CliRunner().invoke(cli, [*args, "--min-rate", "0.5"])
    assert table.exit_code == 1
    row = next(line for line in table.stdout.splitlines() if line.startswith("BIG"))
    assert f"{mc['BIG']['rate']:.3f}" in row


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "moving", "reroute"])
def test_every_kept_bundled_policy_is_verified(name: str) -> None:
    """Issues 4 and 10: on each bundled placement, every kept policy is verified to converge
    (lower bound >= 0.95 at 95 % confidence over the sequential rule's looks) from states
    drawn in D with the default lean, and every policy's own counts add up."""
    files = [
        str(data_path("maps", f"{name}.yaml")),
        str(data_path("maps", f"{name}-policies.yaml")),
    ]
    result = CliRunner().invoke(
        cli, ["check-domains", *files, "--samples", "auto", "--json", "--no-cache"]
    )
    document = json.loads(result.stdout)
    assert document["sampling"]["lean"] == {
        "lean_deg": DEFAULT_LEAN[0],
        "lean_rate_deg_s": DEFAULT_LEAN[1],
    }
    kept = [d for d in document["domains"] if not d["removed"]]
    for d in kept:
        mc = d["mc"]
        assert mc["verdict"] == "verified", (d["id"], mc)
        assert mc["lower"] >= 0.95
        assert mc["converged"] + mc["left_outer"] + mc["fell"] <= mc["samples"]
    assert document["certificate"]["path"] == document["path"]
    assert result.exit_code == 0 and document["ok"]


def test_a_diverging_model_counts_as_fallen_not_converged(params: RobotParams) -> None:
    """Runs whose model diverges (a 1e12 balance gain) are failures of the check."""
    import dataclasses

    wild = dataclasses.replace(params, gains=dataclasses.replace(params.gains, balance_p=1e12))
    domain = _stop((0.6, 0.4, 0.6, 0.45), 1.0)
    check = check_convergence(Ballbot(wild), domain, 6, np.random.default_rng(0))
    # Each run ends diverged (counted as fallen) or, a step before, out of D'.
    assert check.converged == 0 and check.fell >= 1 and check.fell + check.left_outer == 6
    assert check.upper < 0.95
