"""Typed records of what happened during a run, from the executor to ``summary.json``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

__all__ = ["Event", "Recover", "Replan", "Switch", "Wait", "WaypointReached"]


class Switch(NamedTuple):
    """A policy activation at ``t`` [s]: ``source`` the policy before (None at the start or
    after station keeping), ``target`` the activated one."""

    t: float
    source: str | None
    target: str

    def to_document(self) -> dict[str, Any]:
        return {"t": self.t, "from": self.source, "to": self.target}


@dataclass(frozen=True)
class Event:
    """Something the hybrid controller did at ``t`` [s]; ``kind`` names it in summary.json."""

    kind: ClassVar[str] = ""
    t: float

    @property
    def ids(self) -> tuple[str, ...]:
        """The policy ids the event names (a replan's path, a wait's blocked domains)."""
        return ()

    def to_document(self) -> dict[str, Any]:
        return {"t": self.t, "kind": self.kind}


@dataclass(frozen=True)
class Replan(Event):
    """A new path (policy ids in execution order)."""

    kind: ClassVar[str] = "replan"
    path: tuple[str, ...] = ()

    @property
    def ids(self) -> tuple[str, ...]:
        return self.path

    def to_document(self) -> dict[str, Any]:
        return {**super().to_document(), "path": list(self.path)}


@dataclass(frozen=True)
class Recover(Event):
    """Station keeping began (where the robot is, or at a rest point)."""

    kind: ClassVar[str] = "recover"


@dataclass(frozen=True)
class Wait(Event):
    """Waiting began: no unblocked path; ``blocked`` the domains blocked then."""

    kind: ClassVar[str] = "wait"
    blocked: tuple[str, ...] = ()

    @property
    def ids(self) -> tuple[str, ...]:
        return self.blocked

    def to_document(self) -> dict[str, Any]:
        return {**super().to_document(), "blocked": list(self.blocked)}


@dataclass(frozen=True)
class WaypointReached(Event):
    """A tour's waypoint ``waypoint`` (0 the first) reached: the goal set of its policy
    ``policy``, with the ball at ``position`` [m]."""

    kind: ClassVar[str] = "waypoint"
    waypoint: int = 0
    policy: str = ""
    position: tuple[float, float] = (0.0, 0.0)

    @property
    def ids(self) -> tuple[str, ...]:
        return (self.policy,)

    def to_document(self) -> dict[str, Any]:
        return {
            **super().to_document(),
            "waypoint": self.waypoint,
            "policy": self.policy,
            "position": list(self.position),
        }
