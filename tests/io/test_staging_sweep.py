"""A run killed mid-write (SIGKILL: no clean-up runs) leaves its staging folder beside the
output directory; the next run into the same place removes it, but never the staging folder
of a process that is still running."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.io.outputs import OutputSet

ROOT = Path(__file__).resolve().parents[2]
SHORT_RUN = ["simulate", "--duration", "0.5", "--no-plots", "-q"]
STAGE_AND_HANG = """
import sys, time
from ballbotnav.io.outputs import OutputSet
with OutputSet(sys.argv[1], ["summary.json"]) as out:
    out.write("summary.json", "half-written run")
    print("staged", flush=True)
    time.sleep(120)
"""


def _staging(parent: Path) -> list[Path]:
    return sorted(p for p in parent.iterdir() if ".staging-" in p.name)


def _stage_and_hang(target: Path) -> subprocess.Popen[str]:
    """A process that has staged its files into ``target`` and is still running."""
    process = subprocess.Popen(
        [sys.executable, "-c", STAGE_AND_HANG, str(target)],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert process.stdout.readline().strip() == "staged"
    return process


def test_the_next_run_sweeps_a_killed_runs_staging_but_not_a_live_ones(tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = CliRunner().invoke(cli, [*SHORT_RUN, "-o", str(out)])
    assert first.exit_code == 1  # a timeout: the run is short
    kept = (out / "summary.json").read_bytes()
    killed = _stage_and_hang(out)
    killed.send_signal(signal.SIGKILL)
    killed.wait()
    (left,) = _staging(tmp_path)
    assert (left / "summary.json").read_text() == "half-written run"
    assert (out / "summary.json").read_bytes() == kept  # the last complete set is kept
    live = _stage_and_hang(out)
    try:
        (alive,) = [p for p in _staging(tmp_path) if p != left]
        again = CliRunner().invoke(cli, [*SHORT_RUN, "-o", str(out)])
        assert again.exit_code == 1
        assert _staging(tmp_path) == [alive]  # the killed run's is gone, the live one's kept
        assert (alive / "summary.json").read_text() == "half-written run"
    finally:
        live.kill()
        live.wait()
    with OutputSet(out) as output:
        output.write("notes.txt", "after both")
    assert _staging(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_staging_folders_of_other_directories_and_unknown_ones_stay(tmp_path: Path) -> None:
    other = tmp_path / ".other.staging-0a0a0a0a-999999999-x"  # another directory's
    old = tmp_path / ".out.staging-abc123"  # whose process cannot be told
    other.mkdir(), old.mkdir()
    with OutputSet(tmp_path / "out") as output:
        output.write("a.txt", "a")
    assert sorted(_staging(tmp_path)) == sorted([other, old])
