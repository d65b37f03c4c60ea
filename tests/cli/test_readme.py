"""The README's Quick start and library example work as written, from any directory."""

from __future__ import annotations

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


@pytest.mark.slow
def test_the_library_example_runs_from_another_directory(tmp_path: Path) -> None:
    (example,) = re.findall(r"```python\n(.*?)```", _section("Conventions"), re.S)
    script = example + "\nassert sim.outcome == 'reached', sim.outcome\nprint(sim.plan.path)\n"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().startswith("('S1', 'S2'")
    assert list(tmp_path.iterdir()) == []  # it wrote nothing where it ran
