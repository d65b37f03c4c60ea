"""The body lean and lean rate the robot has when it enters a policy, in placed runs.

This is the evidence behind ``execution.convergence.DEFAULT_LEAN``, the lean box check-domains
and place sample entering states from (issue 17): the bundled paper scenario and placements of
the doorway, corridor, U-turn and office maps, each run once unpushed and ten times with one
random push (seeds 0-9), every policy activation after the first recorded. Prints the
percentiles of |lean| and |lean rate| per axis over the activations.

    python tools/entry_lean.py
"""

from __future__ import annotations

import sys
from collections.abc import Iterator

import numpy as np

from ballbotnav.execution.disturbances import Disturbances
from ballbotnav.execution.scenario import Scenario
from ballbotnav.execution.simulation import simulate
from ballbotnav.io.bundled import bundled_scenario
from ballbotnav.io.scenario import load_scenario, load_world
from ballbotnav.placement.placer import place

MAPS = ("doorway", "corridor", "uturn", "office")


def scenarios() -> Iterator[tuple[str, Scenario]]:
    yield "paper", load_scenario(*bundled_scenario("paper").paths)
    for name in MAPS:
        world, disturbances, robot = load_world(f"maps/{name}.yaml")
        placement = place(world, robot, verify=None)
        yield name, Scenario(world, placement.policies, robot, disturbances)


def main() -> None:
    rows: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {"unpushed": [], "pushed": []}
    for name, scenario in scenarios():
        runs = (
            ("unpushed", Disturbances(), [0]),
            ("pushed", Disturbances(random_pushes=1), range(10)),
        )
        for label, disturbances, seeds in runs:
            for seed in seeds:
                run = simulate(scenario, disturbances=disturbances, seed=seed)
                execution, dt = run.execution, scenario.robot.control_dt
                for switch in execution.switches[0][1:]:
                    y = execution.log.y[0, round(switch.t / dt)]
                    rows[label].append((np.degrees(y[2:4]), np.degrees(y[6:8])))
                print(name, label, seed, run.outcome, file=sys.stderr)
    for label, data in rows.items():
        lean = np.abs(np.array([r[0] for r in data]))
        rate = np.abs(np.array([r[1] for r in data]))
        print(f"{label}: {len(data)} activations")
        for q in (50, 90, 99, 100):
            print(
                f"  p{q}: lean {np.percentile(lean, q):.3f} deg, "
                f"rate {np.percentile(rate, q):.3f} deg/s"
            )


if __name__ == "__main__":
    main()
