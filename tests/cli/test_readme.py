"""The README's Quick start and library example work as written, from any directory."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _section(title: str) -> str:
    start = README.index(f"## {title}\n")
    end = README.index("\n## ", start + 1)
    return README[start:end]


def test_quick_start_has_exactly_two_commands() -> None:
    blocks = re.findall(r"```bash\n(.*?)```", _section("Quick start"), re.S)
    assert [b.strip() for b in blocks] == [
        "pip install . && ballbotnav simulate",
        "pip install -e '.[test]' && python -m pytest",
    ]


def _examples() -> list[str]:
    return re.findall(r"```python\n(.*?)```", _section("As a library"), re.S)


def _run(script: str, where: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-c", script], cwd=where, env=env, capture_output=True, text=True
    )


def test_as_a_library_has_the_library_example_and_the_common_path() -> None:
    assert len(_examples()) == 2


@pytest.mark.slow
def test_the_library_example_runs_from_another_directory(tmp_path: Path) -> None:
    example = _examples()[0]
    script = example + (
        "\nassert sim.outcome.label == 'reached', sim.outcome\nprint(sim.plan.path)\n"
        "from ballbotnav.execution.events import Switch\n"
        "assert isinstance(sim.execution.switches[0][1], Switch)\n"
        "assert sim.final_state.shape == (4,) and sim.goal_error <= 0.05\n"
    )
    done = _run(script, tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().startswith("('S1', 'S2'")
    assert list(tmp_path.iterdir()) == []  # it wrote nothing where it ran


@pytest.mark.slow
def test_the_common_path_example_writes_the_outputs_of_simulate(tmp_path: Path) -> None:
    """Bare map -> place -> simulate -> the run's files, as the README shows it."""
    example = _examples()[1]
    script = example + "\nassert sim.outcome.label == 'reached', sim.outcome\n"
    done = _run(script, tmp_path)
    assert done.returncode == 0, done.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["doorway-out"]
    written = sorted(p.name for p in (tmp_path / "doorway-out").iterdir())
    figures = ["body_angles.png", "paths.png", "positions.png", "prepares.png"]
    assert written == sorted([*figures, "summary.json", "trajectory.csv"])
    summary = json.loads((tmp_path / "doorway-out" / "summary.json").read_text())
    assert summary["outcome"] == "reached" and summary["map"] is None
    assert summary["policies"] is None  # a scenario made in memory, read from no file
