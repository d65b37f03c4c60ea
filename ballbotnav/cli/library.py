"""Queries on a policy library (a policy file with ``library: true``, written by ``ballbotnav
place --cover``): the start and the goal linked to it before a command plans
(:mod:`ballbotnav.placement.links`)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import click

from ballbotnav.cli.options import check_settings, verification_engine

if TYPE_CHECKING:
    from ballbotnav.execution.scenario import Scenario
    from ballbotnav.planning.plan import Plan

__all__ = ["LINK_DEFAULTS", "linked"]

LINK_DEFAULTS: dict[str, Any] = {
    "samples": "auto",
    "max_samples": 2000,
    "seed": 0,
    "confidence": 0.95,
    "min_rate": 0.95,
    "lean": None,
    "upright": False,
    "sequence_target": 0.9,
    "workers": None,
    "scheduler": None,
    "cache_dir": None,
    "no_cache": False,
}
"""How ``plan`` and ``simulate`` verify the links they place: as ``check-domains --samples
auto`` verifies, with the default cache (so a query asked again reuses its results)."""


def linked(
    scenario: Scenario, options: dict[str, Any] | None = None, *, quiet: bool
) -> tuple[Scenario, Plan | None]:
    """``scenario`` with its start and goal linked to its library, when it is one and its
    query needs it (unchanged otherwise), and the scenario's plan when the library plans the
    query as it is (None otherwise); ``options`` are the verification options the links are
    checked with (default :data:`LINK_DEFAULTS`). Says on stdout what it linked."""
    if not scenario.library:
        return scenario, None
    from ballbotnav.planning.tour import plan_tour

    plan = plan_tour(scenario.map, scenario.policies, scenario.robot)
    if plan.success:  # no link to place (nor the placer to load)
        return scenario, plan
    from ballbotnav.placement.links import link_tour

    options = options or LINK_DEFAULTS
    with verification_engine(options) as (engine, cache):
        links = link_tour(
            scenario.map,
            scenario.policies,
            scenario.robot,
            plan,
            verify=check_settings(options),
            target=options["sequence_target"],
            engine=engine,
            cache=cache,
        )
    if not quiet and links.policies:
        groups = sorted({p.id.rsplit(".", 1)[0] for p in links.policies})
        click.echo(
            f"linked the query to the library with {len(links.policies)} policies placed for "
            f"it ({', '.join(g + '.*' for g in groups)})"
        )
    if not links.policies:
        return scenario, None
    return dataclasses.replace(scenario, policies=scenario.policies + links.policies), None
