"""Behaviour pinned before the re-layout and the executor rewrite (issue 11): the bundled
scenarios give the plans, summaries and trajectories they gave before.

The pins in ``tests/data/pinned`` were written by ``ballbotnav simulate`` / ``plan`` before
any module moved: every 200th control step of the trajectory (written at full rate) and its
last row, the summary without ``wall_time`` and the paper plan. Numbers must agree to 1e-7
(they agreed to 1e-9 until Eq. 9's 2 x 2 solve moved into compiled code: a rounding change of
1e-16 there moves the Eq. 11 fit within its own convergence tolerance, 1e-8 relative, and
the runs follow to 1e-8); everything else exactly.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli

PINNED = Path(__file__).parents[1] / "data" / "pinned"
MAPS = Path(__file__).parents[2] / "maps"

RUNS = {
    "paper": [],
    "moving": [str(MAPS / "moving.yaml"), str(MAPS / "moving-policies.yaml")],
    "reroute": [str(MAPS / "reroute.yaml"), str(MAPS / "reroute-policies.yaml")],
    "push": ["--push", "20,30,-20,0.5", "--random-pushes", "2", "--seed", "3"],
}


def _close(a: Any, b: Any, where: str = "") -> None:
    """Assert two JSON values equal, numbers to 1e-7 (absolute and relative)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and sorted(a) == sorted(b), where
        for key in a:
            _close(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{where}[{i}]")
    elif isinstance(a, float | int) and not isinstance(a, bool):
        assert math.isclose(a, b, rel_tol=1e-7, abs_tol=1e-7), f"{where}: {a} != {b}"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def _rows(path: Path) -> list[list[str]]:
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(RUNS))
def test_simulate_outputs_are_the_pinned_ones(name: str, tmp_path: Path) -> None:
    # Every step written (the default rate keeps a tenth of them): every 200th is compared.
    args = ["simulate", *RUNS[name], "-o", str(tmp_path), "--no-plots", "--quiet"]
    result = CliRunner().invoke(cli, [*args, "--csv-rate", "full"])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    summary.pop("wall_time")
    pinned_summary = json.loads((PINNED / f"{name}-summary.json").read_text())
    for doc in (summary, pinned_summary):  # the checkout's place is no behaviour
        doc["map"], doc["policies"] = Path(doc["map"]).name, Path(doc["policies"]).name
    _close(pinned_summary, summary, name)
    pinned = _rows(PINNED / f"{name}-trajectory.csv")
    rows = _rows(tmp_path / "trajectory.csv")
    body = rows[1:]
    assert rows[0] == pinned[0]
    kept = body[::200] + ([body[-1]] if (len(body) - 1) % 200 else [])
    assert len(kept) == len(pinned) - 1
    for want, got in zip(pinned[1:], kept, strict=True):
        for column, a, b in zip(pinned[0], want, got, strict=True):
            if column == "policy":
                assert a == b
            else:
                assert math.isclose(float(a), float(b), rel_tol=1e-7, abs_tol=1e-7), column


def test_paper_plan_is_the_pinned_one(tmp_path: Path) -> None:
    world, policies = str(MAPS / "paper.yaml"), str(MAPS / "paper-policies.yaml")
    result = CliRunner().invoke(cli, ["plan", world, policies, "-o", str(tmp_path), "--no-plots"])
    assert result.exit_code == 0, result.output
    plan = json.loads((tmp_path / "plan.json").read_text())
    pinned = json.loads((PINNED / "paper-plan.json").read_text())
    for doc in (plan, pinned):
        doc.pop("map"), doc.pop("policies")
    _close(pinned, plan, "plan")


@pytest.mark.parametrize("name", ["corridor", "doorway", "paper", "uturn"])
def test_placement_is_the_pinned_one(name: str, tmp_path: Path) -> None:
    """``place --samples 0`` writes, byte for byte, the policy file pinned before placement
    moved to its own layer (issue 19)."""
    out = tmp_path / f"{name}-policies.yaml"
    args = ["place", str(MAPS / f"{name}.yaml"), "--samples", "0", "--no-plots", "-q", "-o"]
    result = CliRunner().invoke(cli, [*args, str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_text() == (PINNED / f"{name}-placed.yaml").read_text()


def test_paper_check_is_the_pinned_one() -> None:
    """``check-domains --json`` (static) reports what it reported before the move."""
    world, policies = str(MAPS / "paper.yaml"), str(MAPS / "paper-policies.yaml")
    result = CliRunner().invoke(cli, ["check-domains", world, policies, "--json"])
    assert result.exit_code == 0, result.output
    check = json.loads(result.output)
    pinned = json.loads((PINNED / "paper-check.json").read_text())
    for doc in (check, pinned):
        doc.pop("map"), doc.pop("policies")
    _close(pinned, check, "check")
