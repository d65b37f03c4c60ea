"""Arguments and options shared by several subcommands."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

__all__ = [
    "DEFAULT_OUTPUT",
    "FiniteRange",
    "ProgressLine",
    "output_option",
    "robot_option",
    "scenario_arguments",
    "seed_option",
]

DEFAULT_OUTPUT = Path("ballbotnav-out")

F = Callable[..., Any]


class FiniteRange(click.FloatRange):
    """A float range that also refuses NaN and infinities (``click.FloatRange`` lets NaN
    through: it compares false with both bounds)."""

    name = "float"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return number


def scenario_arguments(command: F) -> F:
    """``MAP POLICIES``: the map file and the policy-placement file.

    Plain strings: a missing or unreadable file is reported by the loader as bad input
    (``error: FILE: cannot read file: ...``, exit 2), like any other problem with a file.
    """
    command = click.argument("policies_path", metavar="POLICIES")(command)
    return click.argument("map_path", metavar="MAP")(command)


def robot_option(command: F) -> F:
    """``--robot FILE``: robot parameters (default: the CMU ballbot)."""
    return click.option(
        "--robot",
        "robot_path",
        metavar="FILE",
        default=None,
        help="Robot parameter file (YAML); default: the CMU ballbot.",
    )(command)


def output_option(command: F) -> F:
    """``-o/--output DIR``: where output files go."""
    return click.option(
        "-o",
        "--output",
        "output",
        type=click.Path(file_okay=False, path_type=Path),
        default=DEFAULT_OUTPUT,
        show_default=True,
        help="Output directory (created if needed).",
    )(command)


def seed_option(help_text: str) -> Callable[[F], F]:
    """``--seed N`` (default 0) with a command's own help text."""
    return click.option("--seed", type=int, default=0, show_default=True, help=help_text)


class ProgressLine:
    """A one-line progress report on a terminal's stderr, shown once a run passes a second."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.started = time.monotonic()
        self.shown = False

    def __call__(self, t: float, policy: str) -> None:
        self.show(f"simulating: t = {t:6.1f} s, policy {policy:<12}")

    def show(self, text: str) -> None:
        """Overwrite the line with ``text`` (once the run has lasted a second)."""
        if self.enabled and time.monotonic() - self.started > 1.0:
            click.echo(f"\r{text}", err=True, nl=False)
            self.shown = True

    def close(self) -> None:
        if self.shown:
            click.echo(err=True)
