"""Placed stop policies hold a leaning entry: ``check-domains``' default lean box (±1°, ±2°/s
per axis), not only the upright samples placement itself verifies with."""

from __future__ import annotations

import math

import numpy as np

from ballbotnav.dynamics.model import Ballbot
from ballbotnav.execution.convergence import DEFAULT_LEAN, check_convergence
from ballbotnav.geometry.domains import Domain
from ballbotnav.io.files import data_path
from ballbotnav.io.maps import load_map
from ballbotnav.placement.placer import place


def test_the_placed_goal_stop_converges_from_leaning_entries(bot: Ballbot) -> None:
    """With the flow shape's outer scale (1.75) the doorway's goal stop converged in 1881 of
    2000 leaning runs (0.94, below the 0.95 check-domains requires); a stop must brake from
    the exit speed while the lean settles, and needs the wider D' the bundled paper stops
    have (2.0)."""
    placement = place(load_map(data_path("maps", "doorway.yaml")), verify=None)
    stops = [p for p in placement.policies if p.kind == "stop"]
    assert stops and all(p.outer_scale > 1.75 for p in stops)
    lean = (math.radians(DEFAULT_LEAN[0]), math.radians(DEFAULT_LEAN[1]))
    check = check_convergence(
        bot, Domain.from_policy(stops[-1]), 300, np.random.default_rng(3), lean=lean
    )
    # 0.94 would give about 282 of 300; passing needs at least 291 (0.97).
    assert check.converged >= 291, check
