"""A control policy's continuous part (paper Sec. IV-C): from the robot's entering state to
planned external and shape trajectories, ready for the tracking and balancing controllers.

The external trajectory planner (a Bezier curve from the entering state to the policy's goal
state, :mod:`ballbotnav.control.bezier`) and the optimal shape trajectory planner (Eq. 11,
:mod:`ballbotnav.control.shape_planner`) run online on activation;
:mod:`ballbotnav.control.controllers` tracks the result (Eqs. 14-15).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ballbotnav.control.bezier import Constraint, plan_trajectories, sampled_derivatives
from ballbotnav.control.controllers import Reference
from ballbotnav.control.shape_planner import ShapePlanner
from ballbotnav.dynamics.model import Ballbot

__all__ = ["PolicyPlanner", "goal_boundary"]

# Samples of each planned trajectory on which Eq. 11 is fitted.
_FIT_SAMPLES = 81


def goal_boundary(position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """Goal boundary states (B, 4, 2): the given position and velocity, no acceleration or jerk."""
    position = np.atleast_2d(np.asarray(position, float))
    velocity = np.broadcast_to(np.asarray(velocity, float), position.shape)
    out = np.zeros((position.shape[0], 4, 2))
    out[:, 0], out[:, 1] = position, velocity
    return out


@dataclass(frozen=True)
class PolicyPlanner:
    """Plans, for a batch of entering states, the references a policy tracks."""

    bot: Ballbot
    shape: ShapePlanner = field(init=False)
    k_hat: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        shape = ShapePlanner(self.bot)
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "k_hat", shape.k_hat())

    def entering_boundary(self, y: np.ndarray) -> np.ndarray:
        """Start boundary states (B, 4, 2) of robots in states ``y`` (B, 8).

        Position and velocity are the ball's; the acceleration and jerk are those that the
        current lean and lean rate hold in steady state, ``r K_hat^-1 (phi, dphi)`` (Eq. 13), so
        that the planned lean starts where the body is.
        """
        y = np.atleast_2d(np.asarray(y, float))
        r = self.bot.params.ball_radius
        inv = np.linalg.inv(self.k_hat)
        out = np.empty((y.shape[0], 4, 2))
        out[:, 0] = r * (y[:, 0:2] + y[:, 2:4])
        out[:, 1] = r * (y[:, 4:6] + y[:, 6:8])
        # einsum, not @: BLAS gives a row another rounding in a batch of another size, and
        # a robot's run must not depend on its batch.
        out[:, 2] = r * np.einsum("bi,ji->bj", y[:, 2:4], inv)
        out[:, 3] = r * np.einsum("bi,ji->bj", y[:, 6:8], inv)
        return out

    def plan(
        self,
        y: np.ndarray,
        goal: np.ndarray,
        start_time: np.ndarray | float,
        *,
        constraint: Constraint | None = None,
    ) -> tuple[Reference, np.ndarray]:
        """References from states ``y`` (B, 8) to goal boundaries ``goal`` (B, 4, 2).

        The Bezier duration minimizes the Sec. IV-C objective within the lean limit and the
        optional ``constraint``; the shape gain is the optimal ``K_qx`` (Eq. 11) for each
        trajectory. Returns the references and which plans met every constraint.
        """
        rp = self.bot.params
        r = rp.ball_radius
        traj, feasible = plan_trajectories(
            self.entering_boundary(y),
            np.asarray(goal, float),
            lean_of_acceleration=self.k_hat / r,
            lean_limit=rp.lean_limit,
            constraint=constraint,
        )
        s = np.linspace(0.0, 1.0, _FIT_SAMPLES)
        d = sampled_derivatives(traj.points, traj.duration, s, order=4) / r
        gain = self.shape.optimal_gain(d[..., 2, :], d[..., 3, :], d[..., 4, :], self.k_hat)
        return Reference.from_trajectory(traj, start_time, gain), feasible
