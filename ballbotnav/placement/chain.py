"""Policies along a route: a chain from the start to the goal, each preparing the next.

The chain is searched depth first. From the last placed policy (or the start) the candidates
are policies a little further along the route, of every shape of
:mod:`ballbotnav.placement.shapes`: flow policies with their heading along the
route, stop policies (headed as the policy before them: the robot arrives that way), flow
policies leaving from rest headed from the rest point to their tip, and, when
the goal is near, the goal's stop policy. A candidate is kept when

- its outer footprint, grown by the robot radius plus a spare, passes the removal test of
  ``plan`` (the map's obstacle field's
  :meth:`~ballbotnav.geometry.obstacle_field.ObstacleField.footprints_clear`), and
- it is linked: the previous goal set lies in its inner domain D with margin (every corner of
  G at D's gauge <= ``LINK_GAUGE``, then :func:`~ballbotnav.planning.prepares.prepares`
  exactly), or, for the first policy, the start state lies deep in it (gauge <=
  ``START_GAUGE``). The gauge includes the velocity cross-section, so a turn of Δψ at speed v
  (a velocity change of 2 v sin(Δψ/2)) is admitted exactly when the next domain holds it.

Per shape the farthest candidate is tried first, larger shapes before smaller, flow before
stop; a stop is followed by a policy that leaves from rest or, near the start and the goal,
by a smaller stop headed from its rest point (a hop: how a robot close to a wall gets away
from it, or to a goal beside it). A state that led nowhere is not tried again, and the
search gives up after a bounded number of expansions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from ballbotnav.geometry.domains import Domain, DomainArrays, gauge_local, to_local
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.geometry.world import Map
from ballbotnav.placement.shapes import LEVELS, WAY_LEVELS, Shape, role_levels, shape, spec
from ballbotnav.planning.prepares import prepares
from ballbotnav.planning.roadmap import Route

__all__ = [
    "END_REACH",
    "LEAVE_STEPS",
    "LINK_GAUGE",
    "START_GAUGE",
    "STATION_SET",
    "ChainSearch",
    "Link",
    "NoChainError",
    "Role",
]

END_REACH = 1.5
"""How far along the route from the start and from the goal the end shapes
(:data:`~ballbotnav.placement.shapes.END_LEVELS`) may be placed [m]: far enough to grow from
the smallest to the way's (0.1 + 0.15 + 0.2 + 0.25 m), near enough that the way is not crawled
with them."""

STATION_SET = 0.02
"""Goal-set half-widths [m, m/s] of the stop policies at a policy library's stations (the
end shapes', :data:`~ballbotnav.placement.shapes.END_GOAL_SET`; a quarter of the full-size
stop's): small enough that the policies leaving the station from rest (shaped to leave a
stop's goal set) hold it, whichever way the robot arrived (a goal set turned 45 degrees
reaches sqrt 2 times as far along the axes), down to the way's smallest shape."""

LINK_GAUGE = 0.9
"""Largest gauge, in the next inner domain, of a corner of a goal set it must hold."""

START_GAUGE = 0.8
"""Largest gauge of the start state in the first domain: deep inside, in its cap."""

_STEPS = (1.25, 1.15, 1.05, 0.95, 0.85, 0.75, 0.65, 0.55, 0.45)
"""Candidate tip spacings, in cone lengths of the candidate's shape."""

LEAVE_STEPS = (1.2, 1.1, 1.0, 0.9)
"""Candidate spacings after rest (the start or a stop): the rest state in the cap."""

_WINDOW = 0.4
"""Half-window of the smoothed route heading, in cone lengths."""

_BUDGET = 300
"""Expansions of the search before it gives up, beyond ``_BUDGET_PER_METRE`` per metre of
route (a successful search needs about one per policy: 1-3 per metre)."""

_BUDGET_PER_METRE = 5.0


class Role(Enum):
    """What a candidate is to the chain (how it is shaped is its :class:`Shape`'s role)."""

    STEP = "step"
    """A policy on the way."""
    GOAL = "goal"
    """The goal's stop policy: the chain ends with it."""


@dataclass(frozen=True, eq=False)
class Link:
    """One placed policy: its spec (a temporary id, its shape's role), domain, shape,
    arclength [m] and role in the chain."""

    spec: PolicySpec
    domain: Domain
    form: Shape
    s: float
    role: Role = Role.STEP

    @property
    def key(self) -> tuple[str, int, int, int]:
        """What the search remembers of a dead end: the shape, where (to 5 cm) and the
        heading (to 2 degrees); a policy that close to one that led nowhere is not tried."""
        return (self.form.role, self.form.level, round(self.s / 0.05), round(self.spec.heading / 2))


class NoChainError(Exception):
    """No chain found; ``s`` is the farthest arclength [m] a placed policy reached."""

    def __init__(self, s: float, exhausted: bool) -> None:
        super().__init__(s)
        self.s = s
        self.exhausted = exhausted


@dataclass
class ChainSearch:
    """The depth-first search of a policy chain along ``route``.

    ``floors`` are ``(s_lo, s_hi, level)``: tips between s_lo and s_hi [m] use shapes of
    that level or smaller (verification sets them where policies failed). End shapes keep
    ``end_spare`` from the obstacles, the others ``spare`` [m]. With ``goal_set`` [m, m/s],
    the goal's stop policy has goal-set half-widths at most that (:data:`STATION_SET`).
    With ``from_stop``, the robot arrives at the start in a stop policy's goal set (at a
    library's station), and the first policies are shaped to leave it (role ``leave``).
    """

    world: Map
    route: Route
    radius: float
    spare: float
    end_spare: float
    top_speed: float
    floors: Sequence[tuple[float, float, int]] = ()
    goal_set: float | None = None
    from_stop: bool = False
    expansions: int = 0
    farthest: float = 0.0
    dead: set[tuple[str, int, int, int]] = field(default_factory=set)

    def run(self) -> list[Link]:
        """The chain from the start to the goal's stop policy (:class:`NoChainError` if none).

        Depth first with an explicit stack (a chain may be longer than Python's recursion
        limit), at most ``budget`` expansions.
        """
        budget = _BUDGET + int(_BUDGET_PER_METRE * self.route.length)
        chain: list[Link] = []
        stack = [iter(self._children(None))]
        while stack:
            child = next(stack[-1], None)
            if child is None:
                stack.pop()
                if chain:
                    self.dead.add(chain.pop().key)
                continue
            self.farthest = max(self.farthest, child.s)
            if child.role is Role.GOAL:
                return [*chain, child]
            if child.key in self.dead:
                continue
            self.expansions += 1
            if self.expansions > budget:
                break
            chain.append(child)
            stack.append(iter(self._children(child)))
        raise NoChainError(self.farthest, self.expansions > budget)

    def _children(self, prev: Link | None) -> list[Link]:
        """Kept candidates after ``prev``, in the order they are tried."""
        goal = self._kept(prev, self._goal_candidates(prev))
        if goal:
            return goal[:1]
        resting = prev is None or prev.form.role == "stop"
        flows = self._best(self._kept(prev, self._flow_candidates(prev, resting)))
        stops = self._best(self._kept(prev, self._stop_candidates(prev, resting)))
        if resting:
            # From rest, a stop only where no flow fits: a hop away from a wall.
            return flows + [c for c in stops if c.form.end]
        level = prev.form.level
        near = [c for c in flows if c.form.level <= level + 2]
        return near + stops + [c for c in flows if c.form.level > level + 2]

    def _levels(self, s: float, prev: Link | None, role: str) -> list[int]:
        """The levels a tip of ``role`` at ``s`` may have: at most one larger than the
        previous one's (after an end shape, up to the way's smallest), no larger than a floor
        there, end shapes only near the start and the goal and as
        :func:`~ballbotnav.placement.shapes.role_levels` allows."""
        if prev is None:
            low = 0
        elif prev.form.end:  # from an end shape, up to the way's smallest
            low = min(prev.form.level - 1, len(WAY_LEVELS) - 1)
        else:
            low = max(0, prev.form.level - 1)
        for s_lo, s_hi, level in self.floors:
            if s_lo <= s <= s_hi:
                low = max(low, level)
        near_end = min(s, self.route.length - s) <= END_REACH
        high = len(LEVELS) if near_end else len(WAY_LEVELS)
        return [level for level in role_levels(role) if low <= level < high]

    def _candidate(
        self, form: Shape, s: float, tip: np.ndarray, heading: float, role: Role = Role.STEP
    ) -> Link:
        policy = spec(form.role, (float(tip[0]), float(tip[1])), heading, form)
        return Link(policy, None, form, s, role)

    def _flow_candidates(self, prev: Link | None, resting: bool) -> list[Link]:
        s0 = 0.0 if prev is None else prev.s
        end = self.route.length
        out = []
        for level in range(len(LEVELS)):
            first = "leave" if self.from_stop else "start"
            role = first if prev is None else "leave" if resting else "flow"
            form = shape(level, role, self.top_speed)
            h = form.cone_length
            for step in LEAVE_STEPS if resting else _STEPS:
                s = s0 + step * h
                if s > end - 0.3 * h or level not in self._levels(s, prev, role):
                    continue
                tip = self.route.point(s)
                heading = self._heading(s, h)
                if resting:
                    heading = self._chord(prev, tip, heading)
                out.append(self._candidate(form, s, tip, heading))
        return out

    def _chord(self, prev: Link | None, tip: np.ndarray, heading: float) -> float:
        """Heading from the rest point (the start, or a stop's tip) to ``tip``: the rest
        state then lies on the axis, behind the tip by the chord's length."""
        rest = self.world.start_position if prev is None else prev.domain.goal_position
        chord = tip - rest
        if float(np.hypot(*chord)) < 1e-6:
            return heading
        return float(np.arctan2(chord[1], chord[0]))

    def _stop_candidates(self, prev: Link | None, resting: bool) -> list[Link]:
        """Stops headed as the policy before them, or from rest along the chord."""
        s0 = 0.0 if prev is None else prev.s
        out = []
        for level in range(len(LEVELS)):
            form = shape(level, "stop", self.top_speed)
            for step in LEAVE_STEPS if resting else _STEPS:
                s = s0 + step * form.cone_length
                if s > self.route.length or level not in self._levels(s, prev, "stop"):
                    continue
                tip = self.route.point(s)
                heading = prev.domain.heading if prev is not None else 0.0
                if resting:
                    heading = self._chord(prev, tip, self._heading(s, form.cone_length))
                out.append(self._candidate(form, s, tip, heading))
        return out

    def _goal_candidates(self, prev: Link | None) -> list[Link]:
        end = self.route.length
        s0 = 0.0 if prev is None else prev.s
        tip = self.world.goal_position
        out = []
        for level in range(len(LEVELS)):
            form = shape(level, "stop", self.top_speed)
            if end - s0 > 1.3 * (form.cone_length + form.ellipsoid[0]):
                continue
            headings = [self._heading(end, form.cone_length)]
            if prev is not None:
                headings.append(prev.domain.heading)
            if prev is None or prev.form.role == "stop":
                headings.append(self._chord(prev, tip, headings[0]))
            if self.goal_set is not None:
                form = replace(form, goal_set=tuple(min(e, self.goal_set) for e in form.goal_set))
            for heading in headings:
                out.append(self._candidate(form, end, tip, float(heading), Role.GOAL))
        return out

    def _heading(self, s: float, cone_length: float) -> float:
        return float(self.route.heading(s, _WINDOW * cone_length))

    def _kept(self, prev: Link | None, candidates: list[Link]) -> list[Link]:
        """The candidates that pass the removal test with the spare and are linked."""
        if not candidates:
            return []
        domains = [Domain.from_policy(c.spec) for c in candidates]
        footprints = DomainArrays.from_domains(domains).footprints(outer=True)
        end = np.array([c.form.end for c in candidates])
        clear = np.zeros(len(candidates), dtype=bool)
        for group, spare in ((end, self.end_spare), (~end, self.spare)):
            if group.any():
                clear[group] = self.world.field.footprints_clear(
                    footprints[group], self.radius + spare
                )
        kept = [
            Link(c.spec, d, c.form, c.s, c.role)
            for c, d, ok in zip(candidates, domains, clear.tolist(), strict=True)
            if ok
        ]
        if not kept:
            return []
        gauge = _entry_gauge(prev, self.world, [k.domain for k in kept])
        limit = START_GAUGE if prev is None else LINK_GAUGE
        linked = [k for k, g in zip(kept, gauge.tolist(), strict=True) if g <= limit]
        if prev is not None:
            linked = [k for k in linked if prepares(prev.domain, k.domain)]
        return linked

    @staticmethod
    def _best(links: list[Link]) -> list[Link]:
        """The farthest link of each level (candidates come farthest first), largest first."""
        best: dict[int, Link] = {}
        for link in links:
            if link.form.level not in best or link.s > best[link.form.level].s:
                best[link.form.level] = link
        return [best[level] for level in sorted(best)]


def _entry_gauge(prev: Link | None, world: Map, domains: list[Domain]) -> np.ndarray:
    """Largest gauge in each domain's D of the start state (``prev`` None) or of the corners
    of ``prev``'s goal set: shape (N,)."""
    states = world.start_state[None] if prev is None else prev.domain.goal_set_corners()
    arrays = DomainArrays.from_domains(domains)
    local = to_local(
        states[None],
        arrays.goal_position[:, None],
        arrays.goal_velocity[:, None],
        arrays.heading[:, None],
    )
    gauge = gauge_local(local, arrays.semi_axes[:, None], arrays.cone_length[:, None])
    return gauge.max(axis=1)
