"""``-q/--quiet`` on every command that prints, before or after the command: nothing on stdout,
the same exit status and the same files as without it, errors still said on stderr."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.io.files import data_path

MAP = str(data_path("maps", "paper.yaml"))
POLICIES = str(data_path("maps", "paper-policies.yaml"))
DOORWAY = str(data_path("maps", "doorway.yaml"))
CLOSED = str(data_path("maps", "closed.yaml"))


def run(*args: str):
    return CliRunner().invoke(cli, list(args))


@pytest.mark.parametrize(
    "command",
    [
        ["plan", MAP, POLICIES, "--no-plots", "-o", "{out}"],
        ["place", DOORWAY, "--samples", "0", "--no-plots", "-o", "{out}/doorway-policies.yaml"],
        ["check-domains", MAP, POLICIES],
        ["check-domains", MAP, POLICIES, "--json"],
        ["simulate", MAP, POLICIES, "--no-plots", "--duration", "2", "-o", "{out}"],
        ["maps", "--copy", "{out}"],
    ],
    ids=["plan", "place", "check-domains", "check-domains-json", "simulate", "maps-copy"],
)
def test_quiet_prints_nothing_and_changes_nothing_else(tmp_path, command):
    loud_dir, quiet_dir = tmp_path / "loud", tmp_path / "quiet"
    loud = run(*(a.format(out=loud_dir) for a in command))
    quiet = run(*(a.format(out=quiet_dir) for a in command), "-q")
    before = run("-q", *(a.format(out=tmp_path / "before") for a in command))
    assert before.stdout == "" and before.exit_code == loud.exit_code, before.output
    assert loud.stdout.strip(), "the command prints something without -q"
    assert quiet.stdout == "" and quiet.exit_code == loud.exit_code, quiet.output
    loud_files = sorted(p.name for p in loud_dir.glob("*")) if loud_dir.exists() else []
    quiet_files = sorted(p.name for p in quiet_dir.glob("*")) if quiet_dir.exists() else []
    assert quiet_files == loud_files


def test_quiet_still_says_why_a_command_failed():
    result = run("place", CLOSED, "--samples", "0", "--no-plots", "-q")
    assert result.exit_code == 1
    assert result.stdout == "" and result.stderr.startswith("error: ")


@pytest.mark.parametrize("where", ["before", "after"])
def test_quiet_prints_no_warning(tmp_path, where):
    """A push after the end of the run is warned of, but -q prints nothing but errors."""
    args = ["simulate", "--push", "400,20,0,0.5", "--duration", "2", "--no-plots"]
    args += ["-o", str(tmp_path)]
    loud = run(*args)
    assert "WARNING" in loud.stderr and "push at 400 s" in loud.stderr
    quiet = run(*(["-q", *args] if where == "before" else [*args, "-q"]))
    assert quiet.exit_code == loud.exit_code == 1
    assert quiet.stdout == ""
    assert quiet.stderr == "error: the robot did not reach the goal: timeout\n"
    # -q wins over -v, wherever each is given.
    both = run("-v", *args, "-q") if where == "before" else run("-q", *args, "-v")
    assert both.stderr == quiet.stderr
