"""Queries on a policy library (a policy file with ``library: true``, written by ``ballbotnav
place --cover``): the start and the goal linked to it before a command plans
(:mod:`ballbotnav.placement.links`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from ballbotnav.cli.options import (
    CACHE_PAIR,
    DEFAULT_CACHE_MB,
    check_settings,
    exclusive,
    result_store,
    verification_engine,
)

if TYPE_CHECKING:
    from ballbotnav.execution.scenario import Scenario
    from ballbotnav.planning.plan import Plan

__all__ = ["LINK_DEFAULTS", "link_options", "linked"]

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
    "cache_limit": DEFAULT_CACHE_MB,
}
"""How ``plan`` and ``simulate`` verify the links they place: as ``check-domains --samples
auto`` verifies, with the default cache (so a query asked again reuses its results)."""


def link_options(cache_dir: Path | None, no_cache: bool, cache_limit: int) -> dict[str, Any]:
    """The verification options of a command that has none but the cache's
    (``plan``, ``simulate``): :data:`LINK_DEFAULTS` with those."""
    options = {
        **LINK_DEFAULTS,
        "cache_dir": cache_dir,
        "no_cache": no_cache,
        "cache_limit": cache_limit,
    }
    exclusive(options, [CACHE_PAIR])
    return options


def linked(
    scenario: Scenario, options: dict[str, Any] | None = None, *, quiet: bool
) -> tuple[Scenario, Plan]:
    """``scenario`` with its start and goal linked to its library, when it is one and its
    query needs it (unchanged otherwise), and its plan (a tour's, through its waypoints).

    ``options`` are the verification options (default :data:`LINK_DEFAULTS`): the links
    are checked with them, and their cache (:func:`~ballbotnav.cli.options.result_store`)
    keeps the screened prepares graph, so that a query on a library already planned once
    reads it. Says on stdout what it linked."""
    from ballbotnav.planning.tour import plan_tour

    options = options or LINK_DEFAULTS
    store = result_store(options)
    plan = plan_tour(scenario.map, scenario.policies, scenario.robot, store=store)
    if not scenario.library or plan.success:  # no link to place (nor the placer to load)
        return scenario, plan
    from ballbotnav.placement.links import link_tour

    ends = (scenario.map, scenario.policies, scenario.robot, plan)
    checked = {"verify": check_settings(options), "target": options["sequence_target"]}
    # A query asked before reads its links without starting an engine (or loading one).
    links = link_tour(*ends, cache=store, cached_only=True, **checked)
    if links is None:
        with verification_engine(options) as (engine, _):  # the same cache as ``store``
            links = link_tour(*ends, engine=engine, cache=store, **checked)
    if not quiet and links.policies:
        groups = sorted({p.id.rsplit(".", 1)[0] for p in links.policies})
        click.echo(
            f"linked the query to the library with {len(links.policies)} policies placed for "
            f"it ({', '.join(g + '.*' for g in groups)})"
        )
    if not links.policies:
        return scenario, plan
    library = len(scenario.policies)  # kept as a set of its own: the links go in a small entry
    scenario = dataclasses.replace(scenario, policies=scenario.policies + links.policies)
    plan = plan_tour(scenario.map, scenario.policies, scenario.robot, store=store, base=library)
    return scenario, plan
