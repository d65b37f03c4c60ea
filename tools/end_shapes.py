"""How often the end shapes converge alone, leaning as check-domains samples them.

The evidence behind ``placement.shapes.END_LEVELS`` and its outer scale and goal set: each
role (start, flow, leave, stop) at each end scale k, 400 states drawn in D with the default
lean box (``execution.convergence.DEFAULT_LEAN``), the counts and the 95 % lower bound.

    python tools/end_shapes.py
"""

from __future__ import annotations

import math

import numpy as np

from ballbotnav.dynamics.model import Ballbot, RobotParams
from ballbotnav.execution.convergence import DEFAULT_LEAN, check_convergence
from ballbotnav.geometry.domains import Domain
from ballbotnav.placement.placer import DEFAULT_SPEED
from ballbotnav.placement.shapes import END_LEVELS, LEVELS, shape, spec

SAMPLES = 400


def main() -> None:
    bot = Ballbot(RobotParams.default())
    lean = (math.radians(DEFAULT_LEAN[0]), math.radians(DEFAULT_LEAN[1]))
    for k in END_LEVELS:
        for role in ("start", "flow", "leave", "stop"):
            form = shape(LEVELS.index(k), role, DEFAULT_SPEED)
            domain = Domain.from_policy(spec("X", (0.0, 0.0), 0.0, form))
            rng = np.random.default_rng(4)
            check = check_convergence(bot, domain, SAMPLES, rng, lean=lean)
            print(
                f"k {k} {role}: {check.converged}/{check.samples} converged, "
                f"{check.left_outer} left D', lower bound {check.lower:.3f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
