"""A navigation problem's inputs, validated: the map, the policies, the robot and the
disturbances ``ballbotnav simulate`` runs with (loaded by
:func:`~ballbotnav.io.scenario.load_scenario`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.execution.disturbances import Disturbances
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map

__all__ = ["Scenario"]


@dataclass(frozen=True, eq=False)
class Scenario:
    """The inputs of a navigation problem, loaded and validated together."""

    map: Map
    policies: tuple[PolicySpec, ...]
    robot: RobotParams
    disturbances: Disturbances = field(default_factory=Disturbances)
    """The map file's ``scenario`` section: what ``ballbotnav simulate`` disturbs runs with."""
    map_path: str | None = None
    """The map file it was read from (None when made in memory), as ``summary.json`` says."""
    library: bool = False
    """Whether the policies are a policy library (``library: true``): a query the library does
    not hold is linked to it (:mod:`~ballbotnav.placement.links`)."""
    policies_path: str | None = None
    """The policy file it was read from (None when made in memory: policies placed by
    :func:`~ballbotnav.placement.placer.place`, say)."""
