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
    "CACHE_PAIR",
    "DEFAULT_CACHE_MB",
    "DEFAULT_LEAN_TEXT",
    "DEFAULT_OUTPUT",
    "MAX_SAMPLES",
    "MAX_SEED",
    "FiniteRange",
    "Lean",
    "Numbers",
    "Samples",
    "cache_options",
    "check_settings",
    "configure_logging",
    "exclusive",
    "output_option",
    "path_argument",
    "pop_verification",
    "query_options",
    "quiet_option",
    "result_store",
    "robot_option",
    "scenario_arguments",
    "seed_option",
    "verbose_option",
    "verification_engine",
    "verification_options",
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


class Via(click.ParamType):
    """``X,Y`` (flow through the point) or ``X,Y,stop`` (come to rest there): a waypoint as
    ``(x, y, stop)``."""

    name = "X,Y[,stop]"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if not isinstance(value, str):
            return value
        parts = value.split(",")
        stop = len(parts) == 3 and parts[2].strip() == "stop"
        if len(parts) == 3 and not stop:
            self.fail(f"{value!r}: the third part may only be 'stop', got {parts[2]!r}")
        point = Numbers(self.name, 2, _coordinates).convert(
            ",".join(parts[:2]) if stop else value, param, ctx
        )
        return (*point, stop)


def via_option(command: F) -> F:
    """``--via X,Y[,stop]``, repeatable: the waypoints of a tour, in order (they replace the
    map's ``waypoints``)."""
    return click.option(
        "--via",
        type=Via(),
        multiple=True,
        metavar="X,Y[,stop]",
        help="Visit this point on the way to the goal, flowing through it (',stop': coming to "
        "rest there); repeat for more, visited in order. Replaces the map's waypoints.",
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


MAX_SAMPLES = 100_000
"""Most samples per policy a run may ask for: at about 1 ms a sample here, 100 000 samples
of 25 policies already take 40 minutes (more for longer policies)."""
_SECONDS_PER_SAMPLE = 0.001  # bench_check.py: 1.0-1.4 ms a sample of a paper policy
DEFAULT_LEAN_TEXT = "0.75,1.25"
"""``execution.check_settings.DEFAULT_LEAN`` as the help shows it (without importing it)."""


class Samples(click.ParamType):
    """``auto`` or a whole number of samples in ``[0, MAX_SAMPLES]``."""

    name = "N|auto"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if value is None or value == "auto" or isinstance(value, int):
            number = value
        else:
            try:
                number = int(str(value), 10)
            except ValueError:
                self.fail(f"{value!r} is neither a whole number nor 'auto'", param, ctx)
        if isinstance(number, int) and number < 0:
            self.fail(f"{number} is negative: give a count of samples, or 'auto'", param, ctx)
        if isinstance(number, int) and number > MAX_SAMPLES:
            hours = number * _SECONDS_PER_SAMPLE / 3600.0
            self.fail(
                f"{number} is not in 0..{MAX_SAMPLES} (at about {_SECONDS_PER_SAMPLE * 1e3:g} ms "
                f"a sample, {number} samples of one policy would take {hours:.3g} h); "
                "use --samples auto to draw only what the verdict needs",
                param,
                ctx,
            )
        return number


class Lean(click.ParamType):
    """``DEG,DEG_PER_S``: half-widths of the sampled lean and lean rate."""

    name = "DEG,DEG_PER_S"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, tuple):
            return value
        try:
            lean, rate = (float(v) for v in str(value).split(","))
        except ValueError:
            self.fail(f"{value!r} is not two numbers DEG,DEG_PER_S", param, ctx)
        if not (math.isfinite(lean) and math.isfinite(rate) and lean >= 0 and rate >= 0):
            self.fail(f"{value!r}: both must be finite and not negative", param, ctx)
        if lean >= 30.0 or rate > 360.0:
            self.fail(f"{value!r}: at most 30° (a fall) and 360°/s", param, ctx)
        return (lean, rate)


DEFAULT_CACHE_MB = 1000
"""``--cache-limit``'s default: the bound a command gives its
:class:`~ballbotnav.io.cache.ResultCache` (which, made in code, is unbounded unless told)."""
MAX_CACHE_MB = 10**9


def _cache_options() -> list[Callable[[F], F]]:
    """``--cache DIR``, ``--no-cache`` and ``--cache-limit MB``."""
    return [
        click.option(
            "--cache",
            "cache_dir",
            type=click.Path(file_okay=False, path_type=Path),
            default=None,
            help="Directory of cached results [default: the user's cache dir, "
            "$XDG_CACHE_HOME/ballbotnav].",
        ),
        click.option("--no-cache", is_flag=True, help="Neither read nor write cached results."),
        click.option(
            "--cache-limit",
            type=click.IntRange(1, MAX_CACHE_MB),
            default=DEFAULT_CACHE_MB,
            show_default=True,
            metavar="MB",
            help="Most megabytes the cache's entries may hold: beyond it the least recently "
            "used are deleted.",
        ),
    ]


def cache_options(command: F) -> F:
    """``--cache DIR`` and ``--no-cache`` for a command without the verification options
    (``plan``, ``simulate``): where the screened prepares graph of a policy file, and the
    checks of the links a library query places, are kept between runs."""
    for option in reversed(_cache_options()):
        command = option(command)
    return command


def exclusive(options: dict[str, Any], pairs: Sequence[tuple[str, str, str, str]]) -> None:
    """A usage error when both options of a pair ``(a, b, --a, --b)`` are given."""
    for a, b, first, second in pairs:
        if options[a] and options[b] is not None:
            raise click.UsageError(f"{first} and {second} exclude each other")


CACHE_PAIR = ("no_cache", "cache_dir", "--no-cache", "--cache")


def result_store(options: dict[str, Any]) -> Any:
    """The :class:`~ballbotnav.io.cache.ResultCache` of the options' ``--cache`` (the
    user's cache dir by default); None with ``--no-cache``."""
    if options["no_cache"]:
        return None
    from ballbotnav.io.cache import ResultCache, default_cache_dir

    limit = options["cache_limit"] * 1_000_000
    return ResultCache(options["cache_dir"] or default_cache_dir(), limit)


def verification_options(*, samples_default: int | str, samples_help: str) -> Callable[[F], F]:
    """The Monte Carlo check's options, the same for ``check-domains`` and ``place``:
    ``--samples``, ``--max-samples``, ``--seed``, ``--confidence``, ``--min-rate``,
    ``--lean``/``--upright``, ``--sequence-target``, ``--workers``/``--scheduler`` and
    ``--cache``/``--no-cache``."""

    def add(command: F) -> F:
        for option in reversed(
            [
                click.option(
                    "--samples",
                    type=Samples(),
                    default=samples_default,
                    show_default=True,
                    help=samples_help,
                ),
                click.option(
                    "--max-samples",
                    type=click.IntRange(1, MAX_SAMPLES),
                    default=2000,
                    show_default=True,
                    help="With --samples auto: most samples per policy.",
                ),
                seed_option("Seed of the samples."),
                click.option(
                    "--confidence",
                    type=FiniteRange(0.0, 1.0, min_open=True, max_open=True),
                    default=0.95,
                    show_default=True,
                    help="Confidence of the bounds (with auto: over all its looks).",
                ),
                click.option(
                    "--min-rate",
                    type=FiniteRange(0.0, 1.0),
                    default=0.95,
                    show_default=True,
                    help="Convergence probability a policy must be verified to reach.",
                ),
                click.option(
                    "--lean",
                    type=Lean(),
                    default=None,
                    help="Half-widths of the sampled body lean [deg] and lean rate [deg/s] "
                    f"per axis, at entry [default: {DEFAULT_LEAN_TEXT}, what placed runs meet].",
                ),
                click.option(
                    "--upright", is_flag=True, help="Sample upright, not rotating bodies."
                ),
                click.option(
                    "--sequence-target",
                    type=FiniteRange(0.0, 1.0),
                    default=0.9,
                    show_default=True,
                    help="Probability of reaching the goal the end-to-end check must verify "
                    "(a lower bound at --confidence).",
                ),
                click.option(
                    "--workers",
                    type=click.IntRange(1, 256),
                    default=None,
                    help="Run the samples on a local Dask cluster of N processes.",
                ),
                click.option(
                    "--scheduler",
                    metavar="ADDR",
                    default=None,
                    help="Run the samples on the Dask cluster of this scheduler (tcp://host:8786).",
                ),
                *_cache_options(),
            ]
        ):
            command = option(command)
        return command

    return add


_VERIFICATION = (
    "samples",
    "max_samples",
    "seed",
    "confidence",
    "min_rate",
    "lean",
    "upright",
    "sequence_target",
    "workers",
    "scheduler",
    "cache_dir",
    "no_cache",
    "cache_limit",
)


def pop_verification(params: dict[str, Any]) -> dict[str, Any]:
    """Take the verification options out of a command's parameters (checking the pairs that
    exclude each other)."""
    taken = {name: params.pop(name) for name in _VERIFICATION}
    exclusive(
        taken,
        [
            ("upright", "lean", "--upright", "--lean"),
            ("workers", "scheduler", "--workers", "--scheduler"),
            CACHE_PAIR,
        ],
    )
    return taken


def check_settings(options: dict[str, Any]) -> Any:
    """The :class:`~ballbotnav.execution.convergence.CheckSettings` of the verification
    options (None for ``--samples 0``: no Monte Carlo check)."""
    from ballbotnav.execution.check_settings import DEFAULT_LEAN, CheckSettings

    if options["samples"] == 0:
        return None
    return CheckSettings(
        samples=None if options["samples"] == "auto" else int(options["samples"]),
        max_samples=options["max_samples"],
        seed=options["seed"],
        confidence=options["confidence"],
        min_rate=options["min_rate"],
        lean=None if options["upright"] else (options["lean"] or DEFAULT_LEAN),
    )


@contextmanager
def verification_engine(options: dict[str, Any]) -> Iterator[tuple[Any, Any]]:
    """The engine (entered) and the result cache of the verification options; a cluster that
    cannot be reached (or ``distributed`` missing) is bad input naming the option."""
    from ballbotnav.errors import InputError
    from ballbotnav.execution.montecarlo import ClusterError, DaskEngine, InProcessEngine

    workers, scheduler = options["workers"], options["scheduler"]
    local = workers is None and scheduler is None
    engine = InProcessEngine() if local else DaskEngine(workers=workers, scheduler=scheduler)
    cache = result_store(options)
    try:
        with engine:
            yield engine, cache
    except ClusterError as exc:
        # An address to correct, or the extra to install: bad input, not a failed check
        # (exit 1 would say that the verification ran and failed).
        if exc.address is None and not exc.missing:
            raise
        option = "--scheduler" if scheduler is not None else "--workers"
        raise InputError.single(option, "", str(exc)) from None
