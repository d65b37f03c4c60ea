"""The hybrid controller's state machine (paper Sec. IV-E, with our recovery and waiting rules).

Each robot is in one :class:`Mode`. The compiled loop (:mod:`ballbotnav.execution.loop`)
advances it and raises a :class:`Trigger` when a condition of the machine holds:

- ``FOLLOWING`` a policy, the state *entered* the inner domain D of a policy further along
  the path (the furthest one containing it is activated: Sec. IV-E);
- ``FOLLOWING``, the state *strayed*: it left D' and G of the active policy, no domain of
  the path contains it, and it is not a final policy finishing after reaching G;
- ``RECOVERING`` (station keeping), the robot *settled*: at rest, its stop planned to the
  end, not within the goal tolerance (there it has arrived);
- every look period, with moving obstacles, a *look*: a following robot whose remaining
  path holds a blocked domain, or a waiting one, asks again.

A trigger (or the start) asks for a new path (Sec. IV-D); :func:`transition` says what the
robot does with the answer. Outcomes (:class:`Outcome`) end a run in ``DONE``: the target
reached, a fall, a collision, a diverged integration (the state no longer physical), lost,
or the time out.
"""

from __future__ import annotations

from enum import Enum, IntEnum

__all__ = ["Action", "Ask", "Mode", "Outcome", "Trigger", "transition"]


class Mode(IntEnum):
    """What a robot is doing."""

    HOLDING = 0
    """Before its first activation: its reference holds it where it is."""
    FOLLOWING = 1
    """Tracking the active policy's planned trajectory."""
    RECOVERING = 2
    """Station keeping: balancing to a stop where it is, or at a rest point."""
    WAITING = 3
    """Station keeping until moving obstacles unblock a path."""
    DONE = 4
    """The run has ended with an :class:`Outcome`."""


class Trigger(IntEnum):
    """A condition raised by the compiled loop, handled in Python."""

    NONE = 0
    ENTERED = 1
    STRAYED = 2
    SETTLED = 3
    WAYPOINT = 4
    """The goal set of a tour's waypoint policy reached: its next leg is shown."""


class Outcome(IntEnum):
    """How a robot's run ended (``RUNNING`` until it has; ``NO_PLAN`` for a simulation that
    found no plan to run). Its :attr:`label` is its name in ``summary.json`` and on the
    command line, what ``str`` and formatting give."""

    RUNNING = 0
    REACHED = 1
    TIMEOUT = 2
    FELL = 3
    COLLISION = 4
    LOST = 5
    DIVERGED = 6
    NO_PLAN = 7

    @property
    def label(self) -> str:
        """The outcome's name in documents: ``reached``, ..., ``no-plan``."""
        return self.name.lower().replace("_", "-")

    def __str__(self) -> str:
        return self.label

    def __format__(self, spec: str) -> str:
        return format(self.label, spec)


class Ask(Enum):
    """Why a robot asks for a new path."""

    START = "start"
    STRAYED = "strayed"
    SETTLED = "settled"
    LOOK = "look"


class Action(Enum):
    """What a robot does with the answer to its request for a path."""

    FOLLOW = "follow"
    """Activate the first policy of the new path."""
    WAIT = "wait"
    """Start waiting: the blocking by moving obstacles is why there is no path."""
    KEEP = "keep"
    """Carry on as it is (already waiting for the same reason)."""
    STOP_WAITING = "stop-waiting"
    """The blocking no longer explains it: keep stopping, the settled rule takes over."""
    HOLD = "hold"
    """Station keeping where it is (beside a moving obstacle's track if it is in one)."""
    GO_TO_REST = "go-to-rest"
    """Station keeping at a rest point, once per plan: the nearest, or the shortcut's."""
    LOST = "lost"
    """End the run ``lost``."""


def transition(
    mode: Mode,
    ask: Ask,
    *,
    path: bool,
    blocking_explains: bool,
    returned: bool,
    shortcut: bool = False,
) -> Action:
    """The state machine's transition for a robot in ``mode`` that asked for a path.

    ``path``: a path was found; ``blocking_explains``: there is none only because of the
    domains moving obstacles block; ``returned``: it was sent to a rest point since its last
    path; ``shortcut``: a rest point nearby, started from at rest, is cheaper than the path
    by a margin (a robot settled where only the ways leading back hold it at rest). Without
    a replanner the caller ends the run ``lost`` (Sec. IV-B: a run is then the convergence
    test of one sequence).
    """
    if path:
        if shortcut and ask is Ask.SETTLED and not returned:
            return Action.GO_TO_REST
        return Action.FOLLOW
    if blocking_explains:
        return Action.KEEP if mode is Mode.WAITING else Action.WAIT
    if mode is Mode.WAITING:
        return Action.STOP_WAITING
    if ask is Ask.STRAYED and mode is Mode.FOLLOWING:
        return Action.HOLD
    if ask is Ask.SETTLED and not returned:
        return Action.GO_TO_REST
    return Action.LOST
