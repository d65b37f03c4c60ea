"""A control policy's parameters as a policy-placement file gives them, defaults merged in:
what :meth:`~ballbotnav.geometry.domains.Domain.from_policy` builds a domain from; and the
defaults a policy takes when its file gives none (:data:`POLICY_DEFAULTS`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["POLICY_DEFAULTS", "PolicyDefaults", "PolicySpec"]


@dataclass(frozen=True)
class PolicySpec:
    """One policy as the file gives it, with the defaults merged in.

    Attributes
    ----------
    id : str
    kind : {"stop", "flow"}
    goal : tuple of float
        Tip position ``(x, y)`` [m].
    heading : float
        Direction of travel at the tip [degrees].
    speed : float
        Exit speed [m/s]; 0 for a stop policy.
    ellipsoid : tuple of float
        ``(a_u, a_v, a_du, a_dv)`` [m, m, m/s, m/s].
    cone_length : float
        [m].
    outer_scale : float
        >= 1.
    goal_set : tuple of float
        ``(eps_p, eps_v)`` [m, m/s].
    """

    id: str
    kind: str
    goal: tuple[float, float]
    heading: float
    speed: float
    ellipsoid: tuple[float, float, float, float]
    cone_length: float
    outer_scale: float
    goal_set: tuple[float, float]


@dataclass(frozen=True)
class PolicyDefaults:
    """The domain parameters a policy takes when neither it nor its file's ``defaults``
    give them: what policy files are read with (:mod:`ballbotnav.io.policies`) and the
    measured paper shape that placement scales (:mod:`ballbotnav.placement.shapes`).

    Attributes
    ----------
    outer_scale : float
        D' is D scaled by this about its reference point (below 1.75 tracking errors near
        the tip often leave D').
    goal_set : tuple of float
        ``(eps_p, eps_v)`` [m, m/s]: with 5 cm a flow run can miss G altogether.
    """

    outer_scale: float = 1.75
    goal_set: tuple[float, float] = (0.08, 0.08)


POLICY_DEFAULTS = PolicyDefaults()
"""The one set of built-in policy defaults."""
