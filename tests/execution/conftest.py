"""Builders of hand-made policy sequences, start states and stop policies for the execution
tests."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from ballbotnav.dynamics.model import RobotParams, upright_states
from ballbotnav.geometry.domains import Domain

FLOW = (0.6, 0.5, 0.6, 0.45)
STOP = (0.8, 0.5, 1.5, 1.0)


def _domain(pid: str, kind: str, goal: tuple[float, float], heading_deg: float) -> Domain:
    return Domain(
        id=pid,
        kind=kind,
        goal_position=np.array(goal),
        heading=math.radians(heading_deg),
        speed=0.3 if kind == "flow" else 0.0,
        semi_axes=np.array(FLOW if kind == "flow" else STOP),
        cone_length=1.0 if kind == "flow" else 0.5,
        outer_scale=1.25,
        goal_set=(0.05, 0.05),
    )


def _chain(heading_deg: float = 0.0) -> list[Domain]:
    """Three flow-through policies 1.5 m apart along a heading, then a stop policy."""
    u = np.array([math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))])
    tips = [1.2, 2.7, 4.2]
    seq = [_domain(f"F{i}", "flow", tuple(t * u), heading_deg) for i, t in enumerate(tips)]
    return [*seq, _domain("S", "stop", tuple(5.2 * u), heading_deg)]


@pytest.fixture(scope="session")
def chain() -> Callable[..., list[Domain]]:
    """``chain(heading_deg=0.0)``: three flow-through policies 1.5 m apart along the heading
    (tips at 1.2, 2.7 and 4.2 m from the origin, exit speed 0.3 m/s), then a stop policy at
    5.2 m."""
    return _chain


@pytest.fixture(scope="session")
def start_at(params: RobotParams) -> Callable[[tuple[float, float]], np.ndarray]:
    """``start_at((x, y))``: the upright state at rest at ``(x, y)`` of the default robot,
    shape (1, 8)."""

    def start(xy: tuple[float, float]) -> np.ndarray:
        return upright_states([*xy, 0.0, 0.0], params.ball_radius)

    return start


@pytest.fixture(scope="session")
def stop_pair() -> tuple[Domain, Domain]:
    """Two stop policies 3 m apart, headed 20 degrees, cone 0.6 m, outer scale 1.25: ``A`` of
    the bundled stop shape (it converges) and ``B`` with velocity half-widths too wide for
    its cone (about half its runs converge)."""

    def stop(pid: str, axes: tuple[float, ...], x: float) -> Domain:
        return Domain(
            id=pid,
            kind="stop",
            goal_position=np.array([x, 0.0]),
            heading=math.radians(20),
            speed=0.0,
            semi_axes=np.array(axes),
            cone_length=0.6,
            outer_scale=1.25,
            goal_set=(0.08, 0.08),
        )

    return stop("A", (0.6, 0.4, 0.6, 0.45), 0.0), stop("B", (0.8, 0.5, 1.5, 1.0), 3.0)
