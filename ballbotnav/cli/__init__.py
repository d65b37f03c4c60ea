"""The ``ballbotnav`` command: a thin click layer over the library.

One module per subcommand, imported only when that command runs (``ballbotnav --help``,
``--version`` and usage errors import none of the numerical library); library errors become
messages and exit codes here, in one place: 0 success, 1 the tool ran but the task failed,
2 bad input (one ``error:`` line per problem). No traceback reaches the user.
"""

from __future__ import annotations

import functools
import importlib
import logging
from typing import Any

import click

from ballbotnav.cli.commands import ALL
from ballbotnav.cli.options import quiet_option, verbose_option
from ballbotnav.errors import BallbotnavError, InputError
from ballbotnav.version import __version__

__all__ = ["cli", "main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
_ENTRIES = {entry.name: entry for entry in ALL}
_log = logging.getLogger(__name__)


def _load(name: str) -> click.Command:
    """Import a subcommand and give it ``-v`` (accepted after the subcommand too)."""
    module, _, attribute = _ENTRIES[name].target.partition(":")
    command: click.Command = getattr(importlib.import_module(module), attribute)
    if not any(p.name == "verbose" for p in command.params):
        verbose_option(command)
    return command


class _Group(click.Group):
    """The top-level group: subcommands loaded on demand, listed with their whole
    summaries, and library exceptions mapped to messages and exit codes."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(_ENTRIES)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        return _load(cmd_name) if cmd_name in _ENTRIES else None

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(entry.name, entry.summary) for entry in ALL]
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except InputError as exc:
            for problem in exc.problems:
                click.echo(f"error: {problem}", err=True)
            ctx.exit(EXIT_BAD_INPUT)
        except BallbotnavError as exc:
            click.echo(f"error: {exc}", err=True)
            ctx.exit(EXIT_FAILED)
        except (click.exceptions.Exit, click.ClickException, click.Abort):
            raise
        except Exception as exc:
            # A bug or an exhausted resource: one line, the traceback only in -vv's log.
            _log.debug("unexpected error", exc_info=True)
            name = type(exc).__name__
            click.echo(f"error: unexpected {name}: {exc} (run with -vv for details)", err=True)
            ctx.exit(EXIT_FAILED)


@click.group(
    cls=_Group,
    context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
    epilog="Run 'ballbotnav COMMAND --help' for a command's options and an example.",
)
@click.version_option(__version__, prog_name="ballbotnav")
@verbose_option
@functools.partial(quiet_option, expose_value=False)
def cli() -> None:
    """Plan and simulate ballbot navigation by sequential composition of control policies."""


def main() -> None:
    """Console-script entry point."""
    cli(prog_name="ballbotnav")
