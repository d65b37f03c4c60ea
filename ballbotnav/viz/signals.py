"""The per-step signals of a simulated run, as the figures and the animation plot them."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ballbotnav.execution.simulation import Simulation

__all__ = [
    "run_signals",
]


def run_signals(sim: Simulation) -> dict[str, np.ndarray]:
    """Per-step signals of the run: time, ball state, angles, references, active policy."""
    from ballbotnav.dynamics.model import external_state

    ex = sim.execution
    n = int(ex.steps[0])
    y = ex.log.y[0, :n]
    return {
        "t": np.arange(n) * sim.robot.control_dt,
        "ext": external_state(y, sim.robot.ball_radius),
        "phi": y[:, 2:4],
        "phi_des": ex.log.phi_des[0, :n],
        "x_des": ex.log.x_des[0, :n],
        "policy": ex.policy[0, :n],
    }
