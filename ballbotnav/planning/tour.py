"""A tour: the policy sequence from the start through the map's waypoints, in order, to its
goal (the surveillance motions of Nagarajan, Kantor and Hollis, IJRR 2013).

Each leg is an A* over the prepares graph, as :func:`~ballbotnav.planning.plan.plan_navigation`
searches: the first from the domains holding the start state, each next one from the
policy that ended the leg before, to the kept policies that visit its waypoint (a stop
policy within the goal tolerance of a waypoint to stop at, any policy within
:data:`~ballbotnav.geometry.world.PASS_TOLERANCE` of one to flow through). The legs joined
are one path, which may pass a policy more than once; :attr:`Plan.fences` marks where each
waypoint is visited, so that the executor switches past it only once it has been there.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import NoPlanError
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map, Waypoint
from ballbotnav.planning.astar import plan_sequence_arrays
from ballbotnav.planning.plan import Plan, plan_navigation
from ballbotnav.planning.store import ResultStore

__all__ = ["plan_tour"]


def plan_tour(
    world: Map,
    policies: Sequence[PolicySpec | Domain],
    robot: RobotParams | None = None,
    *,
    store: ResultStore | None = None,
    base: int | None = None,
) -> Plan:
    """The plan from the start through ``world.waypoints`` to the goal (without waypoints,
    :func:`~ballbotnav.planning.plan.plan_navigation`'s, which reads its screening and links
    from ``store`` when it holds them, the first ``base`` policies as a set of their own).
    Never raises for a missing plan: :attr:`Plan.reason` says what failed, and which leg."""
    plan = plan_navigation(world, policies, robot, store=store, base=base)
    if not world.waypoints or plan.reason == "start-not-covered":
        return plan
    near, links, stops = plan.kept_arrays, plan.links, plan.kept_stops
    offsets = np.searchsorted(links.source, np.arange(len(near) + 1)).tolist()
    targets, weights = links.target.tolist(), links.weight.tolist()
    positions = near.goal_position
    rows = np.flatnonzero(near.contains(world.start_state)).tolist()
    start = {n: _distance(world.start_position, positions[n]) for n in rows}
    legs = [*world.waypoints, Waypoint(tuple(world.goal_position), stop=True)]
    path: list[int] = []
    steps: list[float] = []
    fences: list[int] = []
    for k, point in enumerate(legs):
        tolerance = world.goal_tolerance if point.tolerance is None else point.tolerance
        gap = np.linalg.norm(positions - np.asarray(point.position), axis=1)
        goal_rows = np.flatnonzero((gap <= tolerance) & (stops | (not point.stop))).tolist()
        where = _name(k, len(legs), point)
        if not goal_rows:
            kind = "stop policy" if point.stop else "policy"
            return _failed(
                plan, "goal-not-covered", f"no kept {kind} ends within {tolerance:g} m of {where}"
            )

        def heuristic(node: int, aim: Waypoint = point, tol: float = tolerance) -> float:
            return max(0.0, _distance(positions[node], aim.position) - tol)

        try:
            leg = plan_sequence_arrays(
                offsets, targets, weights, start, goal_rows, heuristic=heuristic
            )
        except NoPlanError:
            return _failed(plan, "no-path", f"no chain of prepares links leads to {where}")
        nodes, costs = list(leg.path), list(leg.steps)
        if path:  # the leg starts from the policy the last one ended with
            nodes, costs = nodes[1:], costs[1:]
        path += nodes
        steps += costs
        fences.append(len(path) - 1)
        start = {path[-1]: 0.0}
    ids = tuple(near.ids[n] for n in path)
    return dataclasses.replace(
        plan,
        path=ids,
        cost=float(sum(steps)),
        step_costs=tuple(steps),
        reason=None,
        message=None,
        fences=tuple(fences[:-1]),
    )


def _distance(a: Sequence[float], b: Sequence[float]) -> float:
    return math.hypot(float(a[0]) - float(b[0]), float(a[1]) - float(b[1]))


def _name(k: int, count: int, point: Waypoint) -> str:
    x, y = point.position
    return "the goal" if k == count - 1 else f"waypoint {k + 1} ({x:.2f}, {y:.2f})"


def _failed(plan: Plan, reason: str, message: str) -> Plan:
    return dataclasses.replace(
        plan, path=(), cost=None, step_costs=(), reason=reason, message=message
    )
