"""Arguments and options shared by several subcommands.

Nothing here imports the numerical library: parsing the command line (``--help``, usage
errors) stays light.
"""

from __future__ import annotations

import logging
import math
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

if TYPE_CHECKING:
    from ballbotnav.io.outputs import OutputSet

__all__ = [
    "DEFAULT_OUTPUT",
    "MAX_SEED",
    "FiniteRange",
    "Numbers",
    "configure_logging",
    "output_option",
    "path_argument",
    "query_options",
    "quiet_option",
    "robot_option",
    "scenario_arguments",
    "seed_option",
    "verbose_option",
    "write_outputs",
    "writing_to",
]

DEFAULT_OUTPUT = Path("ballbotnav-out")
MAX_SEED = 2**32 - 1
"""The largest ``--seed`` (numpy's legacy seeding range, so that every seed can be handed on)."""

F = Callable[..., Any]
_VERBOSITY = "ballbotnav.verbosity"
_QUIET = "ballbotnav.quiet"
_warnings_log = logging.getLogger("ballbotnav.warnings")


def _log_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """Library warnings (numpy's ``RuntimeWarning: overflow ...``) as log records, shown
    with ``-v``: never stray lines on the user's terminal."""
    _warnings_log.info("%s: %s (%s:%d)", category.__name__, message, filename, lineno)


class _StderrHandler(logging.StreamHandler):
    """A handler writing to whatever ``sys.stderr`` is when a record comes (click's test
    runner swaps it)."""

    @property
    def stream(self) -> Any:
        return sys.stderr

    @stream.setter
    def stream(self, _value: Any) -> None:
        pass


_HANDLER = _StderrHandler()
_HANDLER.setFormatter(logging.Formatter("%(levelname)s: %(name)s: %(message)s"))


def configure_logging(verbose: int, *, quiet: bool = False) -> None:
    """Diagnostics on stderr: warnings by default, info with ``-v``, debug with ``-vv``, only
    errors when ``quiet`` (``-q``, which wins over ``-v``); Python warnings become
    ``ballbotnav.warnings`` info records."""
    root = logging.getLogger()
    if _HANDLER not in root.handlers:
        root.addHandler(_HANDLER)
    root.setLevel(logging.ERROR if quiet else logging.WARNING - 10 * min(verbose, 2))
    warnings.showwarning = _log_warning


def _configure(root: click.Context) -> None:
    """The logging of the ``-v`` and ``-q`` given so far, before and after the subcommand."""
    configure_logging(root.meta.get(_VERBOSITY, 0), quiet=root.meta.get(_QUIET, False))


def _add_verbosity(ctx: click.Context, _param: click.Parameter, value: int) -> int:
    """Count ``-v`` given before and after the subcommand together."""
    root = ctx.find_root()
    root.meta[_VERBOSITY] = root.meta.get(_VERBOSITY, 0) + value
    _configure(root)
    return value


def verbose_option(command: F) -> F:
    """``-v/--verbose`` (repeatable), accepted before and after the subcommand alike."""
    return click.option(
        "-v",
        "--verbose",
        count=True,
        expose_value=False,
        callback=_add_verbosity,
        help="More diagnostics on stderr (-vv for debug).",
    )(command)


def _quiet(ctx: click.Context, _param: click.Parameter, value: bool) -> bool:
    """``-q`` given before or after the subcommand."""
    root = ctx.find_root()
    root.meta[_QUIET] = quiet = bool(value or root.meta.get(_QUIET, False))
    _configure(root)
    return quiet


def quiet_option(command: F, *, expose_value: bool = True) -> F:
    """``-q/--quiet``: the command prints nothing but errors (no summary, no progress bar,
    no warnings, even with ``-v``); its exit status and output files are the same. Accepted
    before the subcommand as well (on the group, with ``expose_value=False``)."""
    return click.option(
        "-q",
        "--quiet",
        is_flag=True,
        expose_value=expose_value,
        callback=_quiet,
        help="Print nothing but errors.",
    )(command)


class FiniteRange(click.FloatRange):
    """A float range that also refuses NaN and infinities (``click.FloatRange`` lets NaN
    through: it compares false with both bounds)."""

    name = "float"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return number


class Numbers(click.ParamType):
    """A comma-separated list of finite numbers, as many as one of ``counts``, converted by
    ``build`` (a ValueError from it is the user's mistake, said in the message)."""

    def __init__(self, name: str, counts: int | tuple[int, ...], build: Callable[..., Any]) -> None:
        self.name, self.build = name, build
        self.counts = (counts,) if isinstance(counts, int) else counts

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if not isinstance(value, str):
            return value
        try:
            numbers = [float(v) for v in value.split(",")]
        except ValueError:
            numbers = []
        if len(numbers) not in self.counts or not all(math.isfinite(v) for v in numbers):
            counts = " or ".join(map(str, self.counts))
            self.fail(f"expected {counts} comma-separated numbers ({self.name}), got {value!r}")
        try:
            return self.build(*numbers)
        except ValueError as exc:
            self.fail(f"{value!r}: {exc}")


def _coordinates(*numbers: float) -> tuple[float, ...]:
    if max(abs(v) for v in numbers) > 1e6:
        raise ValueError("each must be within 10^6 (m, m/s)")
    return numbers


def query_options(command: F) -> F:
    """``--start X,Y[,VX,VY]``, ``--goal X,Y`` (they give or replace the map's own, and are
    required for a bare occupancy grid) and ``--unknown obstacle|free``."""
    command = click.option(
        "--unknown",
        type=click.Choice(["obstacle", "free"]),
        default=None,
        help="What an occupancy grid's unknown cells are [default: the map's, else obstacle: "
        "no plan through space nobody has seen].",
    )(command)
    command = click.option(
        "--goal",
        type=Numbers("X,Y", 2, _coordinates),
        default=None,
        metavar="X,Y",
        help="Goal position [m]: gives or replaces the map's.",
    )(command)
    return click.option(
        "--start",
        type=Numbers("X,Y[,VX,VY]", (2, 4), _coordinates),
        default=None,
        metavar="X,Y[,VX,VY]",
        help="Start position [m] (and velocity [m/s], default at rest): gives or replaces the "
        "map's.",
    )(command)


def _non_empty(ctx: click.Context, param: click.Parameter, value: str | None) -> str | None:
    if value is not None and not value.strip():
        raise click.BadParameter("empty path", ctx=ctx, param=param)
    return value


def path_argument(name: str, metavar: str, *, required: bool = True) -> Callable[[F], F]:
    """A file argument given as a plain string, refused when empty (the message names the
    argument); a missing or unreadable file is the loader's to report, like any other
    problem with a file."""
    return click.argument(name, metavar=metavar, required=required, callback=_non_empty)


def scenario_arguments(command: F) -> F:
    """``MAP POLICIES``: the map file and the policy-placement file."""
    command = path_argument("policies_path", "POLICIES")(command)
    return path_argument("map_path", "MAP")(command)


def robot_option(command: F) -> F:
    """``--robot FILE``: robot parameters (default: the CMU ballbot)."""
    return click.option(
        "--robot",
        "robot_path",
        metavar="FILE",
        default=None,
        callback=_non_empty,
        help="Robot parameter file (YAML); default: the CMU ballbot.",
    )(command)


def _writable_dir(ctx: click.Context, param: click.Parameter, value: Path | str) -> Path:
    from ballbotnav.errors import InputError
    from ballbotnav.io.outputs import check_output_dir

    if not str(value).strip():
        raise click.BadParameter("empty path", ctx=ctx, param=param)
    try:
        return check_output_dir(value)
    except InputError as exc:
        raise click.BadParameter(str(exc.problems[0]), ctx=ctx, param=param) from None


def output_option(command: F) -> F:
    """``-o/--output DIR``: where output files go, checked before any work is done."""
    return click.option(
        "-o",
        "--output",
        "output",
        metavar="DIR",
        default=str(DEFAULT_OUTPUT),
        show_default=True,
        callback=_writable_dir,
        help="Output directory (created if needed).",
    )(command)


@contextmanager
def writing_to(directory: str | Path) -> Iterator[None]:
    """An error while writing output files in the block is a failed task: ``error: cannot
    write to DIR: ...``, exit 1."""
    from ballbotnav.errors import BallbotnavError

    try:
        yield
    except OSError as exc:
        raise BallbotnavError(f"cannot write to {directory}: {exc.strerror or exc}") from None


@contextmanager
def write_outputs(directory: str | Path, replaces: Sequence[str] = ()) -> Iterator[OutputSet]:
    """The run's :class:`~ballbotnav.io.outputs.OutputSet`: every file added in the block is
    written when it ends, or none is (an error while writing them: see :func:`writing_to`);
    ``replaces``: every file the command may write, whose stale copies from an earlier run
    go."""
    from ballbotnav.io.outputs import OutputSet

    out = OutputSet(directory, replaces)
    with writing_to(directory), out:
        yield out


def seed_option(help_text: str) -> Callable[[F], F]:
    """``--seed N`` (default 0, 0 <= N <= 2^32 - 1) with a command's own help text."""
    return click.option(
        "--seed",
        type=click.IntRange(0, MAX_SEED),
        default=0,
        show_default=True,
        help=help_text,
    )
