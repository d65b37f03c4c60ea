"""The list of subcommands, one module each."""

from __future__ import annotations

import click

from ballbotnav.cli.check_domains import check_domains_command
from ballbotnav.cli.place import place_command
from ballbotnav.cli.plan import plan_command
from ballbotnav.cli.simulate import simulate_command

ALL: list[click.Command] = [
    plan_command,
    check_domains_command,
    simulate_command,
    place_command,
]
