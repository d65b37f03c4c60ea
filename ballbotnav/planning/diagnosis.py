"""Why one policy does not prepare another: the corner of G(i) that lies furthest outside D(j),
the term of D's definition it breaks, and the change to the placement that would make the link.

Φi prepares Φj when all 16 corners of the goal-set box G(i) lie in D(j)
(:mod:`ballbotnav.planning.prepares`). For a missing link the corner with the largest gauge
in D(j) (:func:`~ballbotnav.geometry.domains.gauge_local`; above 1 outside) is the worst. In
j's frame it has ``d`` behind the tip along the axis, lateral offset ``d_w`` and velocity
offsets ``d_vu`` (along the axis), ``d_vw`` (across it). What breaks it is one of:

- ``past the tip``: ``d < 0``, the corner lies ahead of j's tip;
- ``behind the tip``: beyond the cap, ``(d - h)/a_u`` the largest term there;
- ``lateral offset``: ``(d_w/a_v)^2`` the largest term of the cross-section;
- ``velocity along the axis``: ``(d_vu/a_du)^2`` the largest;
- ``velocity across it``: ``(d_vw/a_dv)^2`` the largest.

The changes offered are exact for the 16 corners: moving i's goal along j's axis by the
smallest distance (to the millimetre) that puts them all in D(j), and widening the one
semi-axis of j whose term breaks the link to the smallest value that would do it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ballbotnav.geometry.domains import Domain, gauge_local, inside_local
from ballbotnav.planning.prepares import candidate_pairs, prepares

__all__ = ["TERMS", "Fix", "LinkDiagnosis", "diagnose_link", "why_not"]

TERMS = (
    "past the tip",
    "behind the tip",
    "lateral offset",
    "velocity along the axis",
    "velocity across it",
)
_AXES = ("a_u", "a_v", "a_du", "a_dv")
_STEP = 1e-3
"""Resolution [m] of the goal shift offered."""


@dataclass(frozen=True)
class Fix:
    """One change that would make the link: ``parameter`` of ``policy`` set to ``value``.

    ``parameter`` is ``goal_shift`` (i's goal moved back along j's axis by ``value`` m;
    negative: forward) or a semi-axis name of j (``a_u``, ``a_v``, ``a_du``, ``a_dv``).
    """

    policy: str
    parameter: str
    value: float

    def words(self, target: Domain) -> str:
        if self.parameter == "goal_shift":
            way = "back" if self.value > 0 else "forward"
            return (
                f"move the goal of {self.policy} {way} by {abs(self.value):.3f} m "
                f"along {target.id}'s axis"
            )
        return f"widen {self.parameter} of {self.policy} to {self.value:.3f}"

    def to_document(self) -> dict[str, Any]:
        return {"policy": self.policy, "parameter": self.parameter, "value": self.value}


@dataclass(frozen=True)
class LinkDiagnosis:
    """Why ``source`` does (not) prepare ``target``.

    Attributes
    ----------
    source, target : str
    distance : float
        Between the two goals [m].
    linked : bool
        Whether G(source) ⊂ D(target).
    gauge : float
        Gauge of the worst corner of G(source) in D(target) (``<= 1``: inside).
    corner : tuple of float
        That corner ``[x, y, vx, vy]``.
    local : tuple of float
        Its coordinates in target's frame ``[d_u, d_w, d_vu, d_vw]``.
    term : str or None
        Which term breaks it (one of :data:`TERMS`); None when linked.
    fixes : tuple of Fix
        Changes that would make the link (the first is the one for ``term``).
    """

    source: str
    target: str
    distance: float
    linked: bool
    gauge: float
    corner: tuple[float, ...]
    local: tuple[float, ...]
    term: str | None
    fixes: tuple[Fix, ...]
    change: str

    def to_document(self) -> dict[str, Any]:
        return {
            "from": self.source,
            "to": self.target,
            "distance": self.distance,
            "gauge": self.gauge,
            "corner": list(self.corner),
            "local": list(self.local),
            "term": self.term,
            "change": self.change,
            "fixes": [f.to_document() for f in self.fixes],
        }


def _term(local: NDArray[np.float64], axes: NDArray[np.float64], h: float) -> str:
    d = -local[0]
    if d < 0:
        return TERMS[0]
    terms = (local[1:] / axes[1:]) ** 2
    if d > h and ((d - h) / axes[0]) ** 2 >= terms.max():
        return TERMS[1]
    return TERMS[2 + int(np.argmax(terms))]


def _shift(local: NDArray[np.float64], axes: NDArray[np.float64], h: float) -> float | None:
    """Smallest |s| such that every corner moved back by s along the axis is inside."""
    reach = h + axes[0] + float(np.abs(local[:, 0]).max())
    shifts = np.arange(-reach, reach + _STEP, _STEP)
    moved = local[None, :, :] + np.array([-1.0, 0.0, 0.0, 0.0]) * shifts[:, None, None]
    ok = inside_local(moved, axes, h).all(axis=1)
    if not ok.any():
        return None
    return float(np.round(shifts[ok][np.argmin(np.abs(shifts[ok]))], 3))


def _widened(
    local: NDArray[np.float64], axes: NDArray[np.float64], h: float, k: int
) -> float | None:
    """Smallest value of semi-axis ``k`` (at least the current one) with every corner inside;
    None when that axis alone cannot do it."""
    d = -local[:, 0]
    if (d < 0).any():
        return None
    others = [m for m in (1, 2, 3) if m != k]
    c_others = ((local[:, others] / axes[others]) ** 2).sum(axis=1) if k else None
    if k == 0:  # cap depth: only corners beyond the cone's base use it
        c = ((local[:, 1:] / axes[1:]) ** 2).sum(axis=1)
        if (c[d <= h] > (d[d <= h] / h) ** 2).any() or (c[d > h] >= 1).any():
            return None
        need = (d[d > h] - h) / np.sqrt(1.0 - c[d > h])
    else:
        cap = d > h
        budget = np.where(cap, 1.0 - ((d - h) / axes[0]) ** 2, (d / h) ** 2) - c_others
        x = np.abs(local[:, k])
        if ((budget <= 0) & (x > 0)).any() or (budget < 0).any():
            return None
        need = x[x > 0] / np.sqrt(budget[x > 0])
    # Round up to the millimetre (or mm/s) so the value offered does make the link.
    value = max(float(axes[k]), float(need.max()) if need.size else 0.0)
    return float(np.ceil(value * 1000.0 - 1e-9) / 1000.0)


def diagnose_link(source: Domain, target: Domain) -> LinkDiagnosis:
    """The worst corner of G(source) in D(target), the term it breaks and the fixes."""
    corners = source.goal_set_corners()
    local = target.local(corners)
    axes, h = target.semi_axes, target.cone_length
    gauges = gauge_local(local, axes, h)
    worst = int(np.argmax(gauges))
    linked = bool(inside_local(local, axes, h).all())
    term = None if linked else _term(local[worst], axes, h)
    fixes: list[Fix] = []
    if not linked:
        k = TERMS.index(term) - 1 if term != TERMS[0] else None
        widened = None if k is None else _widened(local, axes, h, k)
        if widened is not None:
            fixes.append(Fix(target.id, _AXES[k], widened))
        shift = _shift(local, axes, h)
        if shift is not None:
            fixes.append(Fix(source.id, "goal_shift", shift))
    change = (
        "-" if linked else " or ".join(f.words(target) for f in fixes) or "no single change found"
    )
    return LinkDiagnosis(
        source=source.id,
        target=target.id,
        distance=float(np.linalg.norm(source.goal_position - target.goal_position)),
        linked=linked,
        gauge=float(gauges[worst]),
        corner=tuple(float(v) for v in corners[worst]),
        local=tuple(float(v) for v in local[worst]),
        term=term,
        fixes=tuple(fixes),
        change=change,
    )


def why_not(
    domains: Sequence[Domain],
    successors: dict[str, int],
    *,
    links: bool = False,
    nearest: int = 3,
) -> list[LinkDiagnosis]:
    """The missing links worth explaining among the kept ``domains``.

    Only links forward count: a candidate next domain of a flow policy has its tip ahead of
    the policy's own (along its heading), so the domain it came from is never offered; after
    a stop policy any direction counts but that of the domains that prepare it. For each
    domain with no successor (``successors[id] == 0``): its ``nearest`` best candidates,
    ranked by the worst corner's gauge, among the domains ahead whose inner domain could
    reach its goal set (else the ``nearest`` closest goals ahead, however far). With
    ``links``: also every forward pair whose goals lie within reach that does not link. In
    domain order, then by gauge.
    """
    if len(domains) < 2:
        return []
    goals = np.array([d.goal_position for d in domains])
    i, j = candidate_pairs(domains)
    reach: dict[int, list[int]] = {}
    for a, b in zip(i.tolist(), j.tolist(), strict=True):
        reach.setdefault(a, []).append(b)
    result: list[LinkDiagnosis] = []
    for a, domain in enumerate(domains):
        lonely = successors.get(domain.id, 0) == 0
        if not (lonely or links):
            continue
        ahead = _ahead(domain, goals)
        if domain.kind == "stop":  # the policies that brought the robot here do not lead on
            ahead &= [not prepares(other, domain) for other in domains]
        candidates = [b for b in reach.get(a, []) if ahead[b]]
        if not candidates and lonely:
            order = np.argsort(np.linalg.norm(goals - domain.goal_position, axis=1), kind="stable")
            candidates = [int(b) for b in order if ahead[b]][:nearest]
        found = sorted(
            (diagnose_link(domain, domains[b]) for b in candidates),
            key=lambda x: (x.gauge, x.target),
        )
        missing = [x for x in found if not x.linked]
        result.extend(missing[:nearest] if lonely else missing)
    return result


def _ahead(domain: Domain, goals: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which of the goals (n, 2) could follow ``domain``: for a flow policy, which lie
    ahead of its tip along its heading (it leaves at its exit velocity); after a stop, any
    (the robot leaves from rest in whatever direction), but not the domain itself."""
    if domain.kind == "stop":
        return np.linalg.norm(goals - domain.goal_position, axis=1) > 0.0
    u = np.array([np.cos(domain.heading), np.sin(domain.heading)])
    return (goals - domain.goal_position) @ u > 0.0
