"""Disturbances of a run: pushes on the body, sensor noise and model error.

A push is a constant horizontal force ``(fx, fy)`` [N] applied to the body's centre of mass
from time ``t`` for ``duration`` seconds (the IJRR 2014 experiments pushed the ballbot with
20 N for 0.5 s); the executor turns the pushes acting at each control step into generalized
forces with :meth:`ballbotnav.dynamics.model.Ballbot.push_force`. Sensor noise is added to the state
the controllers and the switching see; model error makes the simulated robot differ from the
nominal one the planners and controllers use.

Each kind of draw has a random stream of its own (:func:`stream`), keyed by the run's seed,
what it draws for (:class:`Stream`) and the robot: the pushes and the model error of a seed
draw different numbers, and a robot's draws do not depend on the other robots of its batch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import IntEnum
from typing import Any

import numpy as np

from ballbotnav.dynamics.params import RobotParams

__all__ = [
    "MAX_PUSH_FORCE",
    "MAX_RANDOM_PUSHES",
    "MAX_SENSOR_NOISE",
    "Disturbances",
    "Push",
    "SensorNoise",
    "Stream",
    "perturb_robot",
    "push_forces",
    "random_pushes",
    "stream",
]

MAX_PUSH_FORCE = 1.0e4
"""Largest push force component or magnitude accepted [N] (the robot weighs about 530 N)."""
MAX_RANDOM_PUSHES = 1000
"""Most random pushes accepted in one run."""
MAX_SENSOR_NOISE = (1.0, 10.0)
"""Largest sensor-noise standard deviations accepted [rad, rad/s]."""


class Stream(IntEnum):
    """What a random stream draws for (the second word of its key)."""

    PUSHES = 1
    MODEL_ERROR = 2
    SENSOR_NOISE = 3


def stream(seed: int, purpose: Stream, robot: int = 0) -> np.random.Generator:
    """The random stream of ``purpose`` for robot ``robot`` of a run seeded ``seed``: a
    :class:`numpy.random.SeedSequence` of the seed with the spawn key ``(purpose, robot)``,
    so streams of distinct keys are independent (``default_rng([seed, 0])`` is
    ``default_rng(seed)``: numpy ignores trailing zero words of a seed, not of a key of
    fixed length)."""
    key = (int(purpose), int(robot))
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=key))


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


@dataclass(frozen=True)
class SensorNoise:
    """Gaussian noise on the measured state: standard deviations of the angles ``theta,
    phi`` [rad] and of their rates [rad/s], drawn afresh every control step."""

    sigma_angle: float
    sigma_rate: float

    def sample(self, rng: np.random.Generator, batch: int) -> np.ndarray:
        """Noise (batch, 8) to add to robot states ``[q, qd]``."""
        scale = np.repeat([self.sigma_angle, self.sigma_rate], 4)
        return rng.normal(size=(batch, 8)) * scale

    def steps(self, rng: np.random.Generator, steps: int) -> np.ndarray:
        """One robot's noise (steps, 8) for its next ``steps`` control steps, in order: the
        draws one :meth:`sample` of one robot per step would make."""
        return self.sample(rng, steps)

    def to_document(self) -> dict[str, Any]:
        return {"sigma_angle": self.sigma_angle, "sigma_rate": self.sigma_rate}


@dataclass(frozen=True)
class Disturbances:
    """What a run is disturbed by, as a map file's ``scenario`` section or the options of
    ``ballbotnav simulate`` give it.

    ``pushes`` are given pushes; ``random_pushes`` more pushes of random direction, magnitude
    in ``push_force`` [N] and time (see :meth:`all_pushes`); ``sensor_noise`` or None;
    ``model_error`` the fraction by which the simulated robot differs (see
    :func:`perturb_robot`).
    """

    pushes: tuple[Push, ...] = ()
    random_pushes: int = 0
    push_force: tuple[float, float] = (10.0, 40.0)
    sensor_noise: SensorNoise | None = None
    model_error: float = 0.0

    def all_pushes(self, horizon: float, seed: int, robot: int = 0) -> list[Push]:
        """The given pushes and the random ones, sorted by time. Random pushes (0.5 s each)
        start between 1 s and ``horizon`` [s] (the part of the run they must fall in), drawn
        from robot ``robot``'s pushes' stream of ``seed`` (:func:`stream`)."""
        extra: list[Push] = []
        if self.random_pushes:
            window = (1.0, max(1.0, horizon))
            rng = stream(seed, Stream.PUSHES, robot)
            extra = random_pushes(self.random_pushes, self.push_force, window, rng)
        return sorted([*self.pushes, *extra], key=lambda p: p.t)

    def plant(self, robot: RobotParams, seed: int, index: int = 0) -> RobotParams:
        """The robot simulated as robot ``index`` of a run seeded ``seed``: the nominal one,
        or with model error, perturbed from its model-error stream."""
        if not self.model_error:
            return robot
        return perturb_robot(robot, self.model_error, stream(seed, Stream.MODEL_ERROR, index))


def perturb_robot(params: RobotParams, fraction: float, rng: np.random.Generator) -> RobotParams:
    """The robot with its masses, inertias and centre-of-mass height each scaled by an
    independent factor drawn uniformly from ``[1 - fraction, 1 + fraction]``: the real robot
    the nominal model (used by planners and controllers) gets wrong."""
    factor = 1.0 + fraction * rng.uniform(-1.0, 1.0, size=7)
    return replace(
        params,
        ball_mass=params.ball_mass * factor[0],
        ball_inertia=params.ball_inertia * factor[1],
        body_mass=params.body_mass * factor[2],
        body_inertia=tuple(float(v) for v in np.asarray(params.body_inertia) * factor[3:6]),
        com_height=params.com_height * factor[6],
    )
