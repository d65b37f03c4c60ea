"""The subcommands: each one's name, where it lives (``module:attribute``) and its summary.

The summary is what ``ballbotnav --help`` lists, so that the listing imports no command
module (and none of the numerical library); it is the first paragraph of the command's own
help, which a test checks. A command module is imported only when its command runs or its
help is asked for. Adding a command is adding one line here.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["ALL", "Entry"]


class Entry(NamedTuple):
    """One subcommand of ``ballbotnav``."""

    name: str
    target: str
    summary: str


ALL: tuple[Entry, ...] = (
    Entry(
        "plan",
        "ballbotnav.cli.plan:plan_command",
        "Plan the sequence of control policies from the map's start to its goal.",
    ),
    Entry(
        "check-domains",
        "ballbotnav.cli.check_domains:check_domains_command",
        "Check a policy placement: collisions, prepares links, coverage of start and goal.",
    ),
    Entry(
        "simulate",
        "ballbotnav.cli.simulate:simulate_command",
        "Plan the policy sequence and simulate the 3D ballbot executing it.",
    ),
    Entry(
        "place",
        "ballbotnav.cli.place:place_command",
        "Place control policies from the map's start to its goal and write the policy file.",
    ),
    Entry(
        "maps",
        "ballbotnav.cli.maps:maps_command",
        "List the bundled scenarios, or copy them to a directory for editing.",
    ),
)
