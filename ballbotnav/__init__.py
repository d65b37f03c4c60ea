"""ballbotnav: navigation of shape-accelerated underactuated balancing robots (the ballbot)
by sequential composition of control policies (Nagarajan, Kantor & Hollis).

Conventions (SI throughout: metres, seconds, radians; degrees only where a file field says
so): the configuration is ``q = [theta_x, theta_y, phi_x, phi_y]``; ``phi_x > 0`` tilts the
body's top toward +x (rotation about y), ``theta_x`` is the ball's rotation relative to the
body in the x-z plane, so the ball centre is ``x = r (theta_x + phi_x)``,
``y = r (theta_y + phi_y)``; ``tau = [tau_x, tau_y]`` are the drive torques, the generalized
forces on ``theta``.

The layers, top to bottom (data flows down: files -> validated objects -> plan -> execution
-> documents and figures; no module imports from a layer above its own):

- :mod:`ballbotnav.cli` and :mod:`ballbotnav.viz` on top;
- :mod:`ballbotnav.io`: files, schemas, loading scenarios, output documents, the result cache;
- :mod:`ballbotnav.placement`: placing verified policies along a route;
- :mod:`ballbotnav.execution`: the hybrid executor, replanning, disturbances, Monte Carlo;
- :mod:`ballbotnav.planning`: screening, the prepares graph, A*, D* Lite, the plan, free space;
- :mod:`ballbotnav.control`: Bezier and shape planners, tracking and balancing controllers;
- :mod:`ballbotnav.geometry`: the world, a policy's parameters and the hypercone domains;
- :mod:`ballbotnav.dynamics`: robot parameters and the 3D model.

The names below are the public API; they are imported on first use, so that importing the
package (and ``ballbotnav --help``) stays light.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ballbotnav.version import __version__

_PUBLIC = {
    "Ballbot": "ballbotnav.dynamics.model",
    "RobotParams": "ballbotnav.dynamics.params",
    "Map": "ballbotnav.geometry.world",
    "Obstacle": "ballbotnav.geometry.obstacles",
    "Domain": "ballbotnav.geometry.domains",
    "PolicySpec": "ballbotnav.geometry.policy_spec",
    "Scenario": "ballbotnav.execution.scenario",
    "load_scenario": "ballbotnav.io.scenario",
    "bundled_scenario": "ballbotnav.io.bundled",
    "place": "ballbotnav.placement.placer",
    "Placement": "ballbotnav.placement.placer",
    "load_map": "ballbotnav.io.maps",
    "load_policies": "ballbotnav.io.policies",
    "load_robot": "ballbotnav.io.robot",
    "Plan": "ballbotnav.planning.plan",
    "plan_navigation": "ballbotnav.planning.plan",
    "check_plan": "ballbotnav.planning.plan",
    "Simulation": "ballbotnav.execution.simulation",
    "simulate": "ballbotnav.execution.simulation",
    "write_run": "ballbotnav.viz.run_outputs",
    "Disturbances": "ballbotnav.execution.disturbances",
    "Push": "ballbotnav.execution.disturbances",
    "ExecutionOptions": "ballbotnav.execution.executor",
    "BallbotnavError": "ballbotnav.errors",
    "InputError": "ballbotnav.errors",
    "NoPlanError": "ballbotnav.errors",
}

__all__ = [
    "Ballbot",
    "BallbotnavError",
    "Disturbances",
    "Domain",
    "ExecutionOptions",
    "InputError",
    "Map",
    "NoPlanError",
    "Obstacle",
    "Placement",
    "Plan",
    "PolicySpec",
    "Push",
    "RobotParams",
    "Scenario",
    "Simulation",
    "__version__",
    "bundled_scenario",
    "check_plan",
    "load_map",
    "load_policies",
    "load_robot",
    "load_scenario",
    "place",
    "plan_navigation",
    "simulate",
    "write_run",
]

if TYPE_CHECKING:
    from ballbotnav.dynamics.model import Ballbot
    from ballbotnav.dynamics.params import RobotParams
    from ballbotnav.errors import BallbotnavError, InputError, NoPlanError
    from ballbotnav.execution.disturbances import Disturbances, Push
    from ballbotnav.execution.executor import ExecutionOptions
    from ballbotnav.execution.scenario import Scenario
    from ballbotnav.execution.simulation import Simulation, simulate
    from ballbotnav.geometry.domains import Domain
    from ballbotnav.geometry.obstacles import Obstacle
    from ballbotnav.geometry.policy_spec import PolicySpec
    from ballbotnav.geometry.world import Map
    from ballbotnav.io.bundled import bundled_scenario
    from ballbotnav.io.maps import load_map
    from ballbotnav.io.policies import load_policies
    from ballbotnav.io.robot import load_robot
    from ballbotnav.io.scenario import load_scenario
    from ballbotnav.placement.placer import Placement, place
    from ballbotnav.planning.plan import Plan, check_plan, plan_navigation
    from ballbotnav.viz.run_outputs import write_run


def __getattr__(name: str) -> Any:
    """Import a public name's module on first use (PEP 562)."""
    if name in _PUBLIC:
        value = getattr(importlib.import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ballbotnav' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public API only (not this module's own imports)."""
    return sorted(__all__)
