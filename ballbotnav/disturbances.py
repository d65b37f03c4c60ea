"""Disturbances of a run: horizontal pushes on the body's centre of mass.

A push is a constant horizontal force ``(fx, fy)`` [N] applied from time ``t`` for
``duration`` seconds (the IJRR 2014 experiments pushed the ballbot with 20 N for 0.5 s).
The executor turns the pushes acting at each control step into generalized forces with
:meth:`ballbotnav.model.Ballbot.push_force`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Push", "push_forces", "random_pushes"]


@dataclass(frozen=True)
class Push:
    """A horizontal force ``(fx, fy)`` [N] on the body's centre of mass during
    ``[t, t + duration)`` [s]."""

    t: float
    fx: float
    fy: float
    duration: float

    def to_document(self) -> dict[str, Any]:
        """The push as recorded in ``summary.json``."""
        return {"t": self.t, "fx": self.fx, "fy": self.fy, "duration": self.duration}


def push_forces(pushes: Sequence[Sequence[Push]], t: np.ndarray) -> np.ndarray:
    """The total push force (B, 2) [N] on each robot at its time ``t`` (B,); ``pushes[b]`` are
    robot b's pushes."""
    out = np.zeros((len(pushes), 2))
    for b, robot_pushes in enumerate(pushes):
        for p in robot_pushes:
            if p.t <= t[b] < p.t + p.duration:
                out[b] += (p.fx, p.fy)
    return out


def random_pushes(
    count: int,
    force_range: tuple[float, float],
    time_range: tuple[float, float],
    rng: np.random.Generator,
    *,
    duration: float = 0.5,
) -> list[Push]:
    """``count`` pushes of uniformly random direction, magnitude in ``force_range`` [N] and
    start time in ``time_range`` [s], sorted by time."""
    lo, hi = force_range
    times = np.sort(rng.uniform(*time_range, size=count))
    magnitudes = rng.uniform(lo, hi, size=count)
    angles = rng.uniform(0.0, 2 * math.pi, size=count)
    return [
        Push(float(t), float(m * math.cos(a)), float(m * math.sin(a)), duration)
        for t, m, a in zip(times, magnitudes, angles, strict=True)
    ]
