"""The ``ballbotnav`` command: a thin click layer over the library.

One module per subcommand; library errors become messages and exit codes here, in one place:
0 success, 1 the tool ran but the task failed, 2 bad input (one ``error:`` line per problem).
"""

from __future__ import annotations

import logging
import sys
from typing import Any

import click

from ballbotnav import __version__
from ballbotnav.errors import BallbotnavError, InputError

__all__ = ["cli", "main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class _Group(click.Group):
    """A click group that maps library exceptions to messages and exit codes."""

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


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="ballbotnav")
@click.option("-v", "--verbose", count=True, help="More diagnostics on stderr (-vv for debug).")
def cli(verbose: int) -> None:
    """Plan and simulate ballbot navigation by sequential composition of control policies."""
    level = logging.WARNING - 10 * min(verbose, 2)
    logging.basicConfig(
        level=level, format="%(levelname)s: %(name)s: %(message)s", stream=sys.stderr
    )


def _register() -> None:
    """Attach the subcommands (imported here so each lives in its own module)."""
    from ballbotnav.cli import commands

    for command in commands.ALL:
        cli.add_command(command)


_register()


def main() -> None:
    """Console-script entry point."""
    cli(prog_name="ballbotnav")
