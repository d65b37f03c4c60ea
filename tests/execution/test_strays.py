"""The activation constraint of the compiled loop (``loop.strays``): how far a planned
trajectory strays beyond D' less the plan margin before it reaches G, measured against the
domain's own (numpy) gauge."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ballbotnav.execution import loop
from ballbotnav.geometry.domains import Domain, DomainArrays

FLOW = Domain(
    id="F",
    kind="flow",
    goal_position=np.array([1.0, 2.0]),
    heading=math.radians(30.0),
    speed=0.3,
    semi_axes=np.array([0.6, 0.4, 0.4, 0.45]),
    cone_length=1.0,
    outer_scale=1.75,
    goal_set=(0.08, 0.08),
)


def _samples() -> np.ndarray:
    """States (ns, 4) 0.5 m behind the tip, drifting sideways from the axis to beyond D',
    at the goal velocity; the first one in G (at the tip)."""
    u = np.array([math.cos(FLOW.heading), math.sin(FLOW.heading)])
    w = np.array([-u[1], u[0]])
    offsets = np.linspace(0.0, 0.6, 13)
    points = FLOW.goal_position - 0.5 * u + offsets[:, None] * w
    points[0] = FLOW.goal_position
    return np.concatenate([points, np.broadcast_to(FLOW.goal_velocity, points.shape)], axis=1)


ELSEWHERE = dataclasses.replace(FLOW, id="E", goal_position=np.array([-5.0, -5.0]))


def _strays(states: np.ndarray, margin: float) -> float:
    """The constraint of FLOW on ``states``, FLOW being the second domain of the table (so
    that the robot's domain index, not its row, must pick it)."""
    derivs = np.empty((1, 1, len(states), 2, 2))
    derivs[0, 0, :, 0], derivs[0, 0, :, 1] = states[:, :2], states[:, 2:]
    out = np.empty((1, 1))
    table = DomainArrays.from_domains([ELSEWHERE, FLOW]).table
    loop.strays(table, np.array([1]), derivs, margin, out)
    return float(out[0, 0])


@pytest.mark.parametrize("margin", [0.0, 0.1, 0.5])
def test_strays_is_the_largest_gauge_beyond_the_margin_outside_the_goal_set(margin):
    states = _samples()
    gauge = FLOW.gauge(states)
    outside_goal = ~FLOW.in_goal_set(states)
    limit = 1.0 + (1.0 - margin) * (FLOW.outer_scale - 1.0)
    expected = max(0.0, float((gauge[outside_goal] - limit).max()))
    assert expected > 0.0  # the samples do leave D' less the margin
    assert _strays(states, margin) == pytest.approx(expected, abs=1e-12)


def test_the_margin_tightens_the_constraint_by_its_share_of_the_gap_between_d_and_d_outer():
    states = _samples()
    loose, tight = _strays(states, 0.0), _strays(states, 0.5)
    assert tight - loose == pytest.approx(0.5 * (FLOW.outer_scale - 1.0), abs=1e-12)


def test_samples_in_the_goal_set_never_count_and_a_nan_sample_makes_it_nan():
    states = _samples()
    tip = states[:1]  # in G
    assert _strays(tip, 0.5) == 0.0
    states[3, 0] = np.nan
    assert math.isnan(_strays(states, 0.1))
