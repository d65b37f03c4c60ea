"""Replanning the policy sequence from wherever the robot is (paper Sec. IV-D, VII).

When a disturbance throws the robot out of its active policy's outer domain, the kept domains
whose inner domain D contains its state become the new starts, each entered at the distance
from the robot to its goal, and D* Lite repairs the cheapest path through the prepares graph
to the goal domains: only the start moved, so most of the previous search is reused.
"""

from __future__ import annotations

import math

import numpy as np

from ballbotnav.domains import Domain, DomainArrays
from ballbotnav.dstar_lite import DStarLite
from ballbotnav.errors import NoPlanError
from ballbotnav.search import Plan

__all__ = ["GraphReplanner"]


class GraphReplanner:
    """A :class:`~ballbotnav.executor.Replanner` over a plan's prepares graph, by D* Lite.

    ``domains`` are the kept domains of the plan (the nodes of its graph), in file order.
    """

    def __init__(self, plan: Plan) -> None:
        self.domains: tuple[Domain, ...] = tuple(d for d in plan.domains if d.id in plan.graph)
        self._index = {d.id: i for i, d in enumerate(self.domains)}
        self._arrays = DomainArrays.from_domains(self.domains)
        self._search = DStarLite(plan.graph, {}, plan.goal_domains)

    def replan(self, external: np.ndarray) -> list[int] | None:
        """The cheapest path (indices into ``domains``) from the ball state ``[x, y, vx, vy]``
        to a goal domain, or None when no domain contains the state or none leads on."""
        external = np.asarray(external, float)
        inside = self._arrays.contains(external)
        starts = {
            d.id: math.dist(external[:2], d.goal_position)
            for d, covered in zip(self.domains, inside, strict=True)
            if covered
        }
        if not starts:
            return None
        self._search.move_start(starts)
        try:
            path = self._search.path()
        except NoPlanError:
            return None
        return [self._index[node] for node in path]
