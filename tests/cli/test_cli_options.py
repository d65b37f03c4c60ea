"""The command line as a user meets it: help, -v anywhere, bad options refused before any
work (exit 2, no traceback, nothing written), library warnings kept off the terminal."""

from __future__ import annotations

import warnings
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.cli.commands import ALL
from ballbotnav.io.files import data_path

MAP = str(data_path("maps", "paper.yaml"))
POLICIES = str(data_path("maps", "paper-policies.yaml"))
MINE = ("plan", "simulate", "maps", "place", "check-domains")


def run(*args: str):
    return CliRunner().invoke(cli, list(args))


def _words(text: str) -> str:
    return " ".join(text.split())


def test_top_level_help_lists_each_summary_whole() -> None:
    result = run("--help")
    assert result.exit_code == 0
    for entry in ALL:
        assert f"{entry.name} {entry.summary}" in _words(result.output)
    assert "..." not in result.output.split("Commands:")[1]


@pytest.mark.parametrize("entry", ALL, ids=lambda e: e.name)
def test_each_summary_is_its_commands_first_paragraph(entry) -> None:
    command = cli.get_command(click.Context(cli), entry.name)
    assert _words(command.help.split("\n\n")[0]) == entry.summary


@pytest.mark.parametrize("name", MINE)
def test_each_command_help_ends_with_an_example(name: str) -> None:
    result = run(name, "--help")
    assert result.exit_code == 0
    description = result.output.split("\nOptions:")[0].rstrip()
    last = description.split("\n\n")[-1]
    before = description.split("\n\n")[-2]
    assert before.strip().startswith("Example")
    assert last.strip().startswith(f"ballbotnav {name}")


@pytest.mark.parametrize("where", ["before", "after"])
def test_verbose_works_before_and_after_the_subcommand(tmp_path: Path, where: str) -> None:
    args = ["plan", MAP, POLICIES, "-o", str(tmp_path), "--no-plots"]
    args = ["-v", *args] if where == "before" else [*args, "-v"]
    result = run(*args)
    assert result.exit_code == 0
    assert "INFO: ballbotnav.planning" in result.stderr


def test_without_verbose_there_are_no_info_lines(tmp_path: Path) -> None:
    result = run("plan", MAP, POLICIES, "-o", str(tmp_path), "--no-plots")
    assert result.exit_code == 0 and "INFO" not in result.stderr


def _warning_plan(monkeypatch: pytest.MonkeyPatch) -> None:
    import numpy as np

    import ballbotnav.planning.tour as planning

    original = planning.plan_tour

    def noisy(*args, **kwargs):
        with np.errstate(over="warn"):
            np.float64(1e308) * np.float64(10.0)
        warnings.warn("a library warning", RuntimeWarning, stacklevel=1)
        return original(*args, **kwargs)

    monkeypatch.setattr(planning, "plan_tour", noisy)


def test_library_warnings_never_reach_the_terminal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _warning_plan(monkeypatch)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        result = run("plan", MAP, POLICIES, "-o", str(tmp_path), "--no-plots")
        verbose = run("plan", MAP, POLICIES, "-o", str(tmp_path), "--no-plots", "-v")
    assert result.exit_code == 0
    assert "Warning" not in result.stderr and "overflow" not in result.stderr
    lines = [line for line in verbose.stderr.splitlines() if "RuntimeWarning" in line]
    assert any("overflow" in line for line in lines)
    assert all(line.startswith("INFO: ballbotnav.warnings: RuntimeWarning: ") for line in lines)


def test_an_unexpected_error_is_one_line_and_exit_1(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import ballbotnav.planning.tour as planning

    def broken(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(planning, "plan_tour", broken)
    result = run("plan", MAP, POLICIES, "-o", str(tmp_path / "o"))
    assert result.exit_code == 1
    assert result.stderr == (
        "error: unexpected ZeroDivisionError: float division by zero (run with -vv for details)\n"
    )
    assert not (tmp_path / "o").exists()
    assert "Traceback" in run("plan", MAP, POLICIES, "-o", str(tmp_path / "o"), "-vv").stderr


@pytest.fixture
def no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if a simulation (or any loading) starts: bad options are refused
    before any work."""
    import ballbotnav.io.scenario as scenario

    def refuse(*args, **kwargs):
        raise AssertionError("work started before the options were checked")

    monkeypatch.setattr(scenario, "load_scenario", refuse)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--seed", "-1"], "Invalid value for '--seed': -1 is not in the range 0<=x<=4294967295"),
        (["--seed", "1" + "0" * 30], "Invalid value for '--seed'"),
        (["--every", "1" + "0" * 30], "Invalid value for '--every'"),
        (["--every", "1" + "0" * 5000], "Invalid value for '--every'"),
        (["--every", "1e400"], "Invalid value for '--every'"),
        (["--every", "0"], "Invalid value for '--every'"),
        (["-o", ""], "Invalid value for '-o' / '--output': empty path"),
        (["", "p.yaml"], "Invalid value for '[MAP': empty path"),
        (["m.yaml", " "], "Invalid value for 'POLICIES]': empty path"),
        (["--robot", ""], "Invalid value for '--robot': empty path"),
        (["--duration", "nan"], "Invalid value for '--duration'"),
    ],
)
def test_bad_simulate_options_are_usage_errors_before_any_work(
    tmp_path: Path, no_simulation: None, args: list[str], message: str
) -> None:
    out = tmp_path / "o"
    result = run("simulate", "-o", str(out), *args)
    assert result.exit_code == 2, result.output
    assert message in result.stderr
    assert "Traceback" not in result.output and not out.exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["", POLICIES], "Invalid value for 'MAP': empty path"),
        ([MAP, ""], "Invalid value for 'POLICIES': empty path"),
        ([MAP, POLICIES, "--seed", "-5"], "Invalid value for '--seed'"),
    ],
)
def test_bad_check_domains_and_plan_arguments_name_the_argument(
    no_simulation: None, args: list[str], message: str
) -> None:
    for command in ("plan", "check-domains"):
        if command == "plan" and "--seed" in args:
            continue
        result = run(command, *args)
        assert result.exit_code == 2 and message in result.stderr, (command, result.output)


def test_an_unwritable_output_is_found_before_the_simulation(
    tmp_path: Path, no_simulation: None
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = run("simulate", "-o", str(blocker / "sub"))
    assert result.exit_code == 2
    assert f"cannot write there: it lies under {blocker}, which is not a directory" in (
        result.stderr
    )
    result = run("simulate", "-o", str(blocker))
    assert result.exit_code == 2 and "cannot write there: it is not a directory" in result.stderr


def test_a_read_only_output_directory_is_found_before_the_simulation(
    tmp_path: Path, no_simulation: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Permission bits do not stop root: the check tries for real, so make it fail for real.
    import tempfile

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    result = run("simulate", "-o", str(tmp_path / "out"))
    assert result.exit_code == 2 and "cannot write there: Permission denied" in result.stderr


def test_a_run_too_long_to_record_is_refused_up_front_with_its_cost(tmp_path: Path) -> None:
    result = run("simulate", "-o", str(tmp_path / "o"), "--duration", "1e9")
    assert result.exit_code == 2
    assert "5e+11 control steps" in result.stderr and "GiB of recording" in result.stderr
    assert "give a --duration of at most" in result.stderr
    assert not (tmp_path / "o").exists()
    robot = tmp_path / "fast.yaml"
    robot.write_text("control: {rate: 10000}\n")  # the schema's maximum
    result = run("simulate", "-o", str(tmp_path / "o"), "--robot", str(robot), "--duration", "300")
    assert result.exit_code == 2 and "300 s at 10000 Hz is 3e+06 control steps" in result.stderr


def test_too_many_random_pushes_is_a_usage_error(tmp_path: Path) -> None:
    result = run("simulate", "-o", str(tmp_path / "o"), "--random-pushes", "1001")
    assert result.exit_code == 2 and "'--random-pushes': 1001 is more than 1000" in result.stderr


def test_check_domains_help_shows_the_library_s_default_lean() -> None:
    from ballbotnav.cli.options import DEFAULT_LEAN_TEXT
    from ballbotnav.execution.convergence import DEFAULT_LEAN

    assert f"{DEFAULT_LEAN[0]:g},{DEFAULT_LEAN[1]:g}" == DEFAULT_LEAN_TEXT


def test_a_directory_never_mixes_two_runs(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert run("simulate", "-o", str(out), "--duration", "1").exit_code == 1
    assert (out / "paths.png").exists()
    (out / "notes.txt").write_text("mine")
    assert run("simulate", "-o", str(out), "--duration", "1", "--no-plots").exit_code == 1
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "summary.json", "trajectory.csv"]
