"""The progress bar: rate and ETA on a terminal, nothing anywhere else."""

from __future__ import annotations

import io
import re
import time

import pytest

from ballbotnav.cli.progress import Progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_on_a_terminal_the_bar_shows_percentage_rate_eta_and_info() -> None:
    screen = Terminal()
    with Progress(100.0, "simulating", unit="s", file=screen, delay=0.0) as bar:
        time.sleep(0.01)
        bar.update_to(25.0, "policy S3")
        time.sleep(0.01)
        bar.update_to(50.0, "policy S4")
    text = screen.getvalue()
    last = text.rstrip("\n").split("\r")[-1]
    assert "simulating" in last and "50%" in last and "policy S4" in last
    assert " s/s" in last
    assert "25%" in text
    assert text.endswith("\n")  # the line is finished when the bar closes


def test_eta_appears_once_the_bar_has_a_rate(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = iter(range(0, 10**6, 2))  # click estimates the ETA from seconds apart
    monkeypatch.setattr(time, "time", lambda: float(next(clock)))
    screen = Terminal()
    bar = Progress(1000.0, "checking", unit="samples", file=screen, delay=0.0)
    for k in range(1, 6):
        bar.update_to(100.0 * k)
    bar.close()
    last = screen.getvalue().rstrip("\n").split("\r")[-1]
    assert "50%" in last and "samples/s" in last
    assert re.search(r"\b00:00:\d\d\b", last)


def test_rate_is_units_per_second_of_wall_time(monkeypatch: pytest.MonkeyPatch) -> None:
    now = [100.0]
    monkeypatch.setattr(time, "monotonic", lambda: now[0])
    bar = Progress(300.0, "simulating", unit="s", file=io.StringIO(), delay=0.0)
    now[0] += 4.0
    bar.update_to(48.0)
    assert bar._describe(None) == "12 s/s"


@pytest.mark.parametrize("hidden", [False, True])
def test_nothing_is_drawn_off_a_terminal_or_when_hidden(hidden: bool) -> None:
    screen = Terminal() if hidden else io.StringIO()
    with Progress(10.0, "x", file=screen, delay=0.0, hidden=hidden) as bar:
        bar.update_to(5.0)
        bar.advance(5.0)
    assert screen.getvalue() == "" and not bar.enabled


def test_quick_runs_draw_nothing() -> None:
    screen = Terminal()
    with Progress(10.0, "x", file=screen, delay=60.0) as bar:
        bar.update_to(10.0)
    assert screen.getvalue() == ""


def test_progress_is_clipped_and_never_goes_back() -> None:
    bar = Progress(10.0, "x", file=io.StringIO())
    bar.update_to(7.0)
    bar.update_to(3.0)
    assert bar.done == 7.0
    bar.advance(100.0)
    assert bar.done == 10.0
    with pytest.raises(ValueError):
        Progress(0.0, "x")


def test_finish_fills_the_bar_when_the_work_ends_early() -> None:
    screen = Terminal()
    with Progress(300.0, "simulating", unit="s", file=screen, delay=0.0) as bar:
        time.sleep(0.01)
        bar.update_to(43.4, "policy G1")
        rate = bar._describe(None).split()[0]
        bar.finish("reached")
    last = screen.getvalue().rstrip("\n").split("\r")[-1]
    assert "100%" in last and "reached" in last and bar.done == 300.0
    assert float(bar._describe(None).split()[0]) <= float(rate)  # no jump in the rate
