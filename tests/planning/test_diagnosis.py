"""The "why not" of a missing prepares link: hand-built pairs that fail by each term of D's
definition, and the changes offered, which must make the link when applied."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ballbotnav.geometry.domains import Domain
from ballbotnav.planning.diagnosis import TERMS, diagnose_link, why_not
from ballbotnav.planning.prepares import prepares

AXES = (0.6, 0.4, 0.4, 0.45)


def _domain(
    pid: str,
    goal: tuple[float, float],
    *,
    speed: float = 0.35,
    heading: float = 0.0,
    axes: tuple[float, ...] = AXES,
    kind: str = "flow",
) -> Domain:
    return Domain(
        id=pid,
        kind=kind,
        goal_position=np.array(goal),
        heading=math.radians(heading),
        speed=speed if kind == "flow" else 0.0,
        semi_axes=np.array(axes),
        cone_length=1.0,
        outer_scale=1.75,
        goal_set=(0.08, 0.08),
    )


TARGET = _domain("J", (0.0, 0.0))
CASES = {
    # G(I) at 1.15 m behind J's tip, on its axis: the link the bundled placements use.
    "linked": _domain("I", (-1.15, 0.0)),
    "past the tip": _domain("I", (0.05, 0.0)),
    "behind the tip": _domain("I", (-1.5, 0.0)),
    "lateral offset": _domain("I", (-1.15, 0.3)),
    "velocity along the axis": _domain("I", (-1.15, 0.0), speed=0.65),
    "velocity across it": _domain("I", (-1.15, 0.0), heading=55.0),
}


def _apply(diagnosis, source: Domain, target: Domain, fix) -> tuple[Domain, Domain]:
    if fix.parameter == "goal_shift":
        back = -fix.value * np.array([math.cos(target.heading), math.sin(target.heading)])
        return replace(source, goal_position=source.goal_position + back), target
    axes = target.semi_axes.copy()
    axes[["a_u", "a_v", "a_du", "a_dv"].index(fix.parameter)] = fix.value
    return source, replace(target, semi_axes=axes)


def test_a_link_that_holds_has_no_term() -> None:
    d = diagnose_link(CASES["linked"], TARGET)
    assert d.linked and d.term is None and d.gauge <= 1.0 and d.fixes == ()
    assert prepares(CASES["linked"], TARGET)


@pytest.mark.parametrize("term", TERMS)
def test_each_term_is_named_and_each_fix_makes_the_link(term: str) -> None:
    source = CASES[term]
    assert not prepares(source, TARGET)
    d = diagnose_link(source, TARGET)
    assert not d.linked and d.term == term and d.gauge > 1.0
    # The worst corner is a corner of G(I) with the largest gauge in D(J).
    corners = source.goal_set_corners()
    assert d.gauge == pytest.approx(TARGET.gauge(corners).max())
    assert any(np.allclose(d.corner, c) for c in corners)
    assert d.fixes, d
    for fix in d.fixes:
        fixed_source, fixed_target = _apply(d, source, TARGET, fix)
        assert prepares(fixed_source, fixed_target), fix
        # ... and the change offered is the smallest (to the millimetre) that does it.
        step = 1e-3 if fix.parameter == "goal_shift" else 2e-3
        smaller = replace(fix, value=fix.value - math.copysign(step, fix.value))
        if fix.parameter == "goal_shift" or fix.value - step > TARGET.semi_axes[0]:
            s2, t2 = _apply(d, source, TARGET, smaller)
            assert not prepares(s2, t2), smaller


def test_the_widening_offered_matches_the_term() -> None:
    expected = {
        "behind the tip": "a_u",
        "lateral offset": "a_v",
        "velocity along the axis": "a_du",
        "velocity across it": "a_dv",
    }
    for term, axis in expected.items():
        fixes = diagnose_link(CASES[term], TARGET).fixes
        assert fixes[0].parameter == axis and fixes[0].policy == "J", (term, fixes)
    past = diagnose_link(CASES["past the tip"], TARGET)
    assert [f.parameter for f in past.fixes] == ["goal_shift"] and past.fixes[0].value > 0


def test_why_not_names_the_nearest_candidates_of_a_policy_without_successor() -> None:
    a = _domain("A", (0.0, 0.0))
    b = _domain("B", (1.15, 0.3))  # lateral offset: A does not prepare B
    c = _domain("C", (1.15, -0.5))  # further off
    far = _domain("FAR", (9.0, 9.0))
    out = why_not([a, b, c, far], {"A": 0, "B": 1, "C": 1, "FAR": 1})
    assert [(d.source, d.target) for d in out] == [("A", "B"), ("A", "C")]
    assert out[0].term == "lateral offset" and out[0].gauge < out[1].gauge
    # With links: every unlinked pair within reach that leads forward. B and C lie side by
    # side and A behind them, so no pair from B or C is explained.
    every = why_not([a, b, c, far], {"A": 0, "B": 1, "C": 1, "FAR": 1}, links=True)
    assert {(d.source, d.target) for d in every} == {("A", "B"), ("A", "C")}
    assert not any(d.linked for d in every)


def test_a_dead_end_is_explained_by_the_domains_ahead_however_far_never_those_behind() -> None:
    behind = _domain("BEHIND", (-1.2, 0.0))  # its goal set lies in A's D: it leads to A
    a = _domain("A", (0.0, 0.0))
    far = _domain("FAR", (4.0, 0.2))  # beyond reach, but ahead
    out = why_not([behind, a, far], {"BEHIND": 1, "A": 0, "FAR": 1})
    assert [(d.source, d.target) for d in out] == [("A", "FAR")]
    assert out[0].term == "behind the tip"


def test_after_a_stop_the_way_on_may_turn_back_but_never_to_where_it_came_from() -> None:
    came_from = _domain("IN", (-1.15, 0.0))  # its goal set lies in STOP's D: it leads here
    stop = _domain("STOP", (0.0, 0.0), kind="stop", axes=(0.6, 0.4, 0.6, 0.45))
    back = _domain("BACK", (-1.5, 1.6), heading=135.0)  # the way on turns 135 degrees
    assert prepares(came_from, stop)
    out = why_not([came_from, stop, back], {"IN": 1, "STOP": 0, "BACK": 1})
    assert [(d.source, d.target) for d in out] == [("STOP", "BACK")]
