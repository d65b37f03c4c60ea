"""One verdict (issue 17 §2): a file place writes and calls verified, check-domains with its
defaults verifies too, with the same numbers."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli

MAPS = {
    # An empty room: full-size shapes.
    "room": "bounds: [0, 0, 6, 3]\nstart: {position: [1, 1.5]}\ngoal: {position: [5, 1.5]}\n",
    # A 1.2 m gap in a wall and a start 0.1 m clear of a corner: scaled and end shapes.
    "gap": (
        "bounds: [0, 0, 8, 4]\n"
        "start: {position: [0.3, 0.3]}\n"
        "goal: {position: [7, 2]}\n"
        "obstacles:\n"
        "  - {id: south, polygon: [[3.9, 0], [4.1, 0], [4.1, 1.4], [3.9, 1.4]]}\n"
        "  - {id: north, polygon: [[3.9, 2.6], [4.1, 2.6], [4.1, 4], [3.9, 4]]}\n"
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(MAPS))
def test_place_exit_0_means_check_domains_exit_0(name: str, tmp_path: Path) -> None:
    world = tmp_path / f"{name}.yaml"
    world.write_text(MAPS[name])
    policies = tmp_path / f"{name}-policies.yaml"
    runner = CliRunner()
    placed = runner.invoke(cli, ["place", str(world), "-o", str(policies), "--no-plots"])
    assert placed.exit_code == 0, placed.output
    assert "verified against 0.9" in placed.stdout
    checked = runner.invoke(
        cli, ["check-domains", str(world), str(policies), "--samples", "auto", "--json"]
    )
    assert checked.exit_code == 0, checked.output
    document = json.loads(checked.stdout)
    assert document["ok"] and document["sequence"]["verdict"] == "verified"
    assert all(d["mc"]["verdict"] == "verified" for d in document["domains"])
    # The placement's header gives its worst policy's counts: check-domains finds the same.
    pid, converged, samples = re.search(r"worst (\w+): (\d+)/(\d+)", policies.read_text()).groups()
    mc = next(d["mc"] for d in document["domains"] if d["id"] == pid)
    assert (mc["converged"], mc["samples"]) == (int(converged), int(samples))
