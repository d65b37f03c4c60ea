"""A progress bar with rate and ETA for long commands, on a terminal's stderr only.

One piece for every command that runs long (``simulate``: simulated time against the
planned duration; ``check-domains``: samples done against the total; ``place``: rounds)::

    with Progress(total=300.0, label="simulating", unit="s") as bar:
        ...
        bar.update_to(t, f"policy {pid}")      # absolute progress, e.g. simulated time
        bar.finish("reached")                  # done early: fill the bar
    with Progress(total=25 * 200, label="checking", unit="samples") as bar:
        ...
        bar.advance(200, f"{domain_id}")       # relative progress

It draws nothing when stderr is not a terminal (pipes, files, CI logs, CliRunner), and
nothing for runs that end within ``delay`` seconds, so that quick commands stay quiet.
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import IO, Any

import click

__all__ = ["Progress"]

_TICKS = 1000
"""Resolution of the bar: click counts integer steps, progress may be fractional."""


def _isatty(stream: IO[str]) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed file
        return False


class Progress:
    """A ``click.progressbar`` counting ``total`` units (float), with the rate in units per
    second of wall time beside the percentage and the ETA.

    Parameters
    ----------
    total : float
        The amount of work (> 0), in ``unit``.
    label : str
        Shown before the bar.
    unit : str
        Name of the unit, for the rate (``"s"`` of simulated time gives ``"12 s/s"``).
    file : file, optional
        Where to draw (default: stderr). Drawn only when it is a terminal.
    delay : float
        Seconds of wall time before the bar first appears.
    hidden : bool
        Draw nothing (``--quiet``).
    """

    def __init__(
        self,
        total: float,
        label: str,
        *,
        unit: str = "",
        file: IO[str] | None = None,
        delay: float = 1.0,
        hidden: bool = False,
    ) -> None:
        if not total > 0:
            raise ValueError(f"total must be > 0, got {total!r}")
        self.total, self.unit, self.delay = float(total), unit, delay
        self.done = 0.0
        self._measured = 0.0  # the progress the rate is made of (finish() adds none)
        self.info = ""
        self.started = time.monotonic()
        self._shown = False
        stream = file if file is not None else sys.stderr
        self.enabled = not hidden and _isatty(stream)
        """Whether the bar draws at all (not hidden, and its file is a terminal)."""
        self._bar = click.progressbar(
            length=_TICKS,
            label=label,
            file=stream,
            show_eta=True,
            show_percent=True,
            item_show_func=self._describe,
            hidden=not self.enabled,
        )
        self._ticks = 0

    def _describe(self, _item: Any) -> str:
        elapsed = time.monotonic() - self.started
        rate = self._measured / elapsed if elapsed > 0 else 0.0
        unit = f" {self.unit}/s" if self.unit else "/s"
        return f"{rate:.3g}{unit}  {self.info}".rstrip()

    def update_to(self, done: float, info: str = "") -> None:
        """Progress is now ``done`` units (clipped to ``total``); ``info`` shown after it."""
        self._advance_to(done)
        self._measured = self.done
        self._show(info)

    def _advance_to(self, done: float) -> None:
        self.done = min(max(float(done), self.done), self.total)

    def _show(self, info: str) -> None:
        self.info = info
        if not self.enabled or time.monotonic() - self.started < self.delay:
            return
        if not self._shown:
            self._bar.__enter__()
            self._shown = True
        ticks = int(_TICKS * self.done / self.total)
        self._bar.update(ticks - self._ticks, None)
        self._ticks = ticks

    def advance(self, amount: float = 1.0, info: str = "") -> None:
        """``amount`` more units done."""
        self.update_to(self.done + amount, info)

    def finish(self, info: str = "") -> None:
        """The work is done (a run may end before its planned total): fill the bar, the rate
        staying what it was."""
        self._advance_to(self.total)
        self._show(info)

    def close(self) -> None:
        """Finish the line (only when the bar was drawn)."""
        if self._shown:
            self._bar.__exit__(None, None, None)
            self._shown = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
