"""The hybrid switching controller (paper Sec. IV-E): run a sequence of control policies.

A batch of robots starts from given states; each step, every robot's active policy is the
one furthest along the sequence whose inner domain D contains the robot's external state
``(x, y, vx, vy)``. On activation a policy plans, online from the entering state, a Bezier
trajectory to its goal state and the matching optimal shape trajectories
(:class:`~ballbotnav.control.policy.PolicyPlanner`); the PD tracking and PID balancing
controllers track them (:func:`~ballbotnav.control.controllers.run_closed_loop`) until the
state enters the next domain of the sequence.

A policy is only as convergent as the trajectories it plans: the Bezier duration must keep
every planned state that is not yet in the goal set G inside D' less a margin (a fraction
``options.plan_margin`` of the gap between D and D', measured by D's gauge). Near the tip of a
stop policy's cone the admissible speed shrinks in proportion to the distance, so this
constraint, not the Sec. IV-C objective, usually sets the duration there.

Each robot's run ends with an outcome: ``reached`` (the target is met under the final policy),
``fell`` (lean beyond the limit), ``collision`` (the robot's disc touches an obstacle, a moving
one where it is at the robot's time), ``lost`` (the state left D' and G of the active policy
and no domain of the sequence contains it) or ``timeout``.

With moving obstacles and a :class:`BlockingReplanner`, every ``options.look_period`` of
simulated time the replanner blocks the domains the obstacles will sweep within
``options.look_ahead``. A robot whose remaining path (its active domain onwards) holds a
blocked domain replans; when no unblocked path exists but one would without the blocking, it
*waits*: it balances to a stop (station keeping) and asks again every period. It does not
wait where a moving obstacle will pass (its stop within reach of the obstacle's track from
now on): a robot on its way carries on along its path, which may clear the track in time; a
robot already stopping waits at the nearest rest point clear of the track instead, if there
is one; else it looks again next period.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
import shapely

from ballbotnav.control.controllers import ClosedLoopState, Reference, StepLog, run_closed_loop
from ballbotnav.control.policy import PolicyPlanner, goal_boundary
from ballbotnav.dynamics.model import Ballbot, ball_position, ball_velocity
from ballbotnav.execution.disturbances import Push, SensorNoise, push_forces
from ballbotnav.geometry.domains import (
    Domain,
    DomainArrays,
    inside_local,
    outer_excess_local,
    to_local,
)
from ballbotnav.geometry.world import Obstacle

__all__ = [
    "OUTCOMES",
    "Execution",
    "ExecutionOptions",
    "MapTarget",
    "Replanner",
    "execute",
    "external_state",
    "upright_states",
]

log = logging.getLogger(__name__)

OUTCOMES = ("reached", "timeout", "fell", "collision", "lost", "no-plan")
_RUNNING = ""
_PROGRESS_EVERY = 250  # steps between progress reports
_TRACK_SAMPLES = 16  # points of a planned stop checked against moving obstacles
_WAIT_MARGIN = 0.1
"""Gap [m] a waiting robot's disc keeps from a moving obstacle's track: the robot follows a
planned stop within a few centimetres (measured on ``maps/moving.yaml``)."""

Progress = Callable[[float, str], None]
"""A progress callback: ``progress(simulated_time, active_policy_id)``."""


@dataclass(frozen=True)
class ExecutionOptions:
    """Limits of a run.

    Attributes
    ----------
    duration : float
        Longest simulated time [s].
    fall_lean : float
        Lean [rad] beyond which the robot has fallen (default 30 deg).
    reach_speed : float
        Speed [m/s] below which a robot within the target tolerance has arrived.
    plan_margin : float
        Fraction of the gap between D and D' that planned trajectories keep clear until they
        reach G (0: anywhere in D'; 1: inside D).
    look_ahead : float or None
        Horizon [s] of the blocking by moving obstacles: a domain is blocked when an obstacle
        will touch it within this time. None: the robot does not look (moving obstacles are
        unknown to it, though it still collides with them). The default, 5 s, is the time a
        robot needs to come to rest plus a margin, so that a robot that stops when a domain
        of its path is blocked is at rest before the obstacle reaches that domain: at the
        0.35 m/s of the bundled placements it settles in 3-4 s (it must lean back first, and
        rolls on about 0.35 m). A longer horizon only makes it wait longer.
    look_period : float
        Simulated time [s] between updates of the blocking (and retries of a waiting robot),
        rounded to whole control steps: 0.1 s lets an obstacle at 0.5 m/s move 5 cm between
        looks, at a fiftieth of the cost of looking every step at 500 Hz.
    """

    duration: float = 300.0
    fall_lean: float = math.radians(30.0)
    reach_speed: float = 0.02
    plan_margin: float = 0.1
    look_ahead: float | None = 5.0
    look_period: float = 0.1


@dataclass(frozen=True)
class MapTarget:
    """The navigation goal: the ball within ``tolerance`` [m] of ``position``."""

    position: np.ndarray
    tolerance: float


def external_state(y: np.ndarray, r: float) -> np.ndarray:
    """Ball position and velocity ``[x, y, vx, vy]`` (..., 4) of robot states ``y`` (..., 8)."""
    return np.concatenate([ball_position(y[..., :4], r), ball_velocity(y[..., 4:], r)], axis=-1)


def upright_states(external: np.ndarray, r: float) -> np.ndarray:
    """Robot states (N, 8), upright and not rotating, at ball states ``[x, y, vx, vy]`` (N, 4):
    the inverse of :func:`external_state` for an upright body."""
    external = np.atleast_2d(np.asarray(external, float))
    y = np.zeros((external.shape[0], 8))
    y[:, 0:2] = external[:, 0:2] / r
    y[:, 4:6] = external[:, 2:4] / r
    return y


@dataclass
class Execution:
    """The result of running a batch of robots (B of them) through a policy sequence.

    ``outcome`` (B,) strings from :data:`OUTCOMES`; ``end_time`` (B,) [s]; ``executed`` the
    policy ids each robot activated, in order; ``switches`` per robot ``(t, from, to)`` with
    ``from`` None at the start (or after station keeping). With recording, ``log`` holds the
    per-step signals (B, n, ...) and ``policy`` (B, n) the index into ``sequence`` (the domains
    the robots could use) of the policy active at each step (-1 while station keeping or once
    the run has ended); ``steps`` (B,) counts each robot's recorded steps. ``replans`` (B,)
    counts new paths; ``events`` per robot ``(t, kind, detail)`` with kind ``replan`` (detail:
    the new path, ids joined by `` -> ``), ``recover`` (station keeping began) or ``wait``
    (no unblocked path: station keeping until one opens; detail: the blocked domains, ids
    joined by ``, ``).
    """

    sequence: tuple[str, ...]
    outcome: np.ndarray
    end_time: np.ndarray
    final_state: np.ndarray
    executed: list[list[str]]
    switches: list[list[tuple[float, str | None, str]]]
    steps: np.ndarray
    log: StepLog | None = None
    policy: np.ndarray | None = None
    max_lean: np.ndarray = field(default_factory=lambda: np.zeros(0))
    replans: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    events: list[list[tuple[float, str, str]]] = field(default_factory=list)


class _Sequence:
    """The geometry of a policy sequence as arrays, for batched membership tests.

    Per-robot queries take states of shape (B, ..., 4) and the index (B,) of one policy of the
    sequence per robot.
    """

    def __init__(self, domains: Sequence[Domain]) -> None:
        self.domains = tuple(domains)
        self.ids = tuple(d.id for d in self.domains)
        self.arrays = DomainArrays.from_domains(self.domains)

    @staticmethod
    def _rows(values: np.ndarray, idx: np.ndarray, ndim: int) -> np.ndarray:
        """``values[idx]`` shaped to broadcast against states (B, ..., 4) of ``ndim`` dims."""
        v = values[idx]
        return v.reshape(len(idx), *([1] * (ndim - 2)), *v.shape[1:])

    def _local(self, ext: np.ndarray, idx: np.ndarray) -> np.ndarray:
        a, n = self.arrays, ext.ndim
        return to_local(
            ext,
            self._rows(a.goal_position, idx, n),
            self._rows(a.goal_velocity, idx, n),
            self._rows(a.heading, idx, n),
        )

    def excess(self, ext: np.ndarray, idx: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """How far states lie outside D' of their robot's policy, less the fraction ``margin``
        of the gap between D and D' (``margin`` 1 is D itself), in units of D's gauge:
        ``<= 0`` inside."""
        return self._excess_local(self._local(ext, idx), idx, margin)

    def in_goal(self, ext: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Whether states are in the goal set G of their robot's policy."""
        return self._goal_local(self._local(ext, idx), idx)

    def classify(self, ext: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, ...]:
        """For robot states (B, 4): membership (B, S) in every inner domain D, and whether each
        robot is in D' and in G of its policy ``idx`` (B,), from one change of frame."""
        a = self.arrays
        local = to_local(ext[:, None, :], a.goal_position, a.goal_velocity, a.heading)
        inside = inside_local(local, a.semi_axes, a.cone_length)
        own = local[np.arange(len(idx)), idx]
        return inside, self._excess_local(own, idx, 0.0) <= 0.0, self._goal_local(own, idx)

    def _excess_local(self, local: np.ndarray, idx: np.ndarray, margin: float) -> np.ndarray:
        a, n = self.arrays, local.ndim
        return outer_excess_local(
            local,
            self._rows(a.semi_axes, idx, n),
            self._rows(a.cone_length, idx, n),
            self._rows(a.outer_scale, idx, n),
            margin,
        )

    def _goal_local(self, local: np.ndarray, idx: np.ndarray) -> np.ndarray:
        local = np.abs(local)
        eps = self._rows(self.arrays.goal_set, idx, local.ndim)
        return (local[..., :2] <= eps[..., :1]).all(-1) & (local[..., 2:] <= eps[..., 1:]).all(-1)


class Replanner(Protocol):
    """What the executor needs to replan: the domains it may switch to (kept domains), a new
    path through them (indices into ``domains``) from an external state or None, and a place
    to stop at from which one can start (``rest_point``, its straight track from the robot
    also passing ``clear`` if given), or None."""

    domains: Sequence[Domain]

    def replan(self, external: np.ndarray) -> list[int] | None: ...

    def rest_point(
        self, external: np.ndarray, clear: Callable[[np.ndarray], bool] | None = None
    ) -> np.ndarray | None: ...


@runtime_checkable
class BlockingReplanner(Replanner, Protocol):
    """A replanner that moving obstacles can block: ``block(t, horizon)`` blocks the domains
    they will touch within ``[t, t + horizon]`` and says whether that changed anything,
    ``blocked`` (S,) says which domains are (``replan`` avoids them), and
    ``blocked_only(external)`` whether a path would exist from the state without them."""

    def block(self, t: float, horizon: float) -> bool: ...

    @property
    def blocked(self) -> np.ndarray: ...

    def blocked_only(self, external: np.ndarray) -> bool: ...


def execute(
    bot: Ballbot,
    sequence: Sequence[Domain],
    start: np.ndarray,
    *,
    target: MapTarget | None = None,
    obstacles: Sequence[shapely.Geometry] = (),
    moving_obstacles: Sequence[Obstacle] = (),
    robot_radius: float | None = None,
    options: ExecutionOptions | None = None,
    record: bool = False,
    planner: PolicyPlanner | None = None,
    progress: Progress | None = None,
    pushes: Sequence[Sequence[Push]] | None = None,
    replanner: Replanner | None = None,
    plant: Ballbot | None = None,
    sensor_noise: SensorNoise | None = None,
    rng: np.random.Generator | None = None,
) -> Execution:
    """Run robots from ``start`` states (B, 8) through the policy ``sequence``.

    Parameters
    ----------
    target : MapTarget, optional
        The navigation goal; a robot has ``reached`` it under the final policy when within its
        tolerance and slower than ``options.reach_speed``. Without a target, reaching the goal
        set G of the final policy counts (the convergence test of Sec. IV-B).
    obstacles, robot_radius
        Static obstacles and the robot's disc radius [m] for collision detection.
    moving_obstacles : sequence of Obstacle
        Obstacles moving at their velocity, for collision detection at each step's time and,
        with a replanner and ``options.look_ahead``, for blocking domains (see the module
        notes).
    record : bool
        Keep the per-step signals (for trajectories and figures).
    progress : callable, optional
        Called every few hundred steps with the simulated time and the first robot's policy.
    pushes : sequence of sequences of Push, optional
        ``pushes[b]``: the horizontal pushes on robot b's body, applied as generalized forces
        held over each control step.
    replanner : Replanner, optional
        Without one, a robot that leaves D' and G of its active policy while no domain of its
        path contains it is ``lost``. With one, it asks for a new path from its state
        (Sec. IV-D); if there is none, balance to a stop
        where it is (station keeping) and ask again from there; if still none, move to the
        replanner's nearest rest point and ask once more, and only then end ``lost``. With
        moving obstacles and a :class:`BlockingReplanner`, no path because of the blocking
        means waiting instead (see the module notes).
        ``sequence`` must then be made of ``replanner.domains``.
    plant : Ballbot, optional
        The simulated robot when it differs from ``bot``, the nominal model that the planners
        and controllers use (model error).
    sensor_noise, rng : SensorNoise, numpy.random.Generator, optional
        Noise on the state that the controllers and the switching see, drawn from ``rng``.
    """
    options = options or ExecutionOptions()
    planner = planner or PolicyPlanner(bot)
    plant = plant or bot
    if sensor_noise is not None and rng is None:
        raise ValueError("sensor noise needs a random generator")
    rp = bot.params
    r, dt = rp.ball_radius, rp.control_dt
    radius = rp.body_radius if robot_radius is None else robot_radius
    universe = tuple(replanner.domains) if replanner is not None else tuple(sequence)
    seq = _Sequence(universe)
    position = {d.id: i for i, d in enumerate(universe)}
    y0 = np.ascontiguousarray(np.atleast_2d(np.asarray(start, float)))
    B = y0.shape[0]
    if pushes is not None and len(pushes) != B:
        raise ValueError(f"pushes must list the pushes of each of the {B} robots")
    state = ClosedLoopState(y0.copy(), np.zeros((B, 2)), np.zeros(B))
    obstacle_union = shapely.union_all(list(obstacles)) if len(obstacles) else None
    if obstacle_union is not None:
        shapely.prepare(obstacle_union)
    moving = tuple(moving_obstacles)
    blocker = replanner if moving and isinstance(replanner, BlockingReplanner) else None
    horizon = options.look_ahead
    look_every = max(1, round(options.look_period / dt))

    # Each robot follows its own path: indices into the domains, -1 past its end.
    paths = np.full((B, len(universe)), -1)
    paths[:, : len(sequence)] = [position[d.id] for d in sequence]
    outcome = np.full(B, _RUNNING, dtype=object)
    end_time = np.full(B, np.nan)
    active = np.full(B, -1)  # position along the robot's path
    dom = np.zeros(B, dtype=int)  # the domain of the active policy (0 while none is)
    last = np.full(B, len(sequence) - 1)  # position of the final policy of each path
    recovering = np.zeros(B, dtype=bool)
    waiting = np.zeros(B, dtype=bool)  # station keeping until an unblocked path opens
    blocked = np.zeros(len(universe), dtype=bool)  # domains blocked by moving obstacles
    returned = np.zeros(B, dtype=bool)  # sent to a domain's rest point since the last plan
    hold_until = np.zeros(B)  # end of the station-keeping trajectory
    retry_at = np.zeros(B)  # a robot that found nowhere safe to wait asks again from then
    seen_goal = np.zeros(B, dtype=bool)  # the active policy's goal set has been reached
    executed: list[list[str]] = [[] for _ in range(B)]
    switches: list[list[tuple[float, str | None, str]]] = [[] for _ in range(B)]
    events: list[list[tuple[float, str, str]]] = [[] for _ in range(B)]
    replans = np.zeros(B, dtype=int)
    max_lean = np.zeros(B)
    measured = state.y
    ext = external_state(measured, r)
    # Until a robot's first activation its reference holds it where it is.
    reference = Reference.hold(ext[:, :2], planner.k_hat)

    def activate(rows: np.ndarray, steps_along: np.ndarray) -> None:
        nonlocal reference
        new = paths[rows, steps_along]
        goal = goal_boundary(seq.arrays.goal_position[new], seq.arrays.goal_velocity[new])

        def strays(derivs: np.ndarray) -> np.ndarray:
            ext = np.concatenate([derivs[..., 0, :], derivs[..., 1, :]], axis=-1)
            idx = np.broadcast_to(new[:, None], ext.shape[:2]).reshape(-1)
            flat = ext.reshape(-1, *ext.shape[2:])
            out = np.where(
                seq.in_goal(flat, idx),
                0.0,
                np.maximum(seq.excess(flat, idx, options.plan_margin), 0.0),
            )
            return out.max(axis=-1).reshape(ext.shape[:2])

        ref, feasible = planner.plan(measured[rows], goal, state.t[rows], constraint=strays)
        if not feasible.all():
            log.warning(
                "%d of %d activations: no duration keeps the plan inside D' (%s); "
                "tracking the plan that strays least",
                (~feasible).sum(),
                len(rows),
                ", ".join(sorted({seq.ids[j] for j in new[~feasible]})),
            )
        for b, j in zip(rows, new, strict=True):
            prev = seq.ids[dom[b]] if active[b] >= 0 and not recovering[b] else None
            switches[b].append((float(state.t[b]), prev, seq.ids[j]))
            executed[b].append(seq.ids[j])
        reference = reference.replace_rows(rows, ref)
        active[rows], dom[rows] = steps_along, new
        recovering[rows] = False
        seen_goal[rows] = False

    def stop_reference(rows: np.ndarray, where: np.ndarray | None = None) -> Reference:
        """Station-keeping references: balance to a stop where the robot is, or at ``where``
        (rows, 2)."""
        here = external_state(state.y[rows], r)[:, :2] if where is None else where
        return planner.plan(state.y[rows], goal_boundary(here, 0.0), state.t[rows])[0]

    def hold(rows: np.ndarray, ref: Reference, *, kind: str = "recover", detail: str = "") -> None:
        """Follow the station-keeping references ``ref`` (see :func:`stop_reference`) from now
        on; recorded as an event of ``kind``."""
        nonlocal reference
        reference = reference.replace_rows(rows, ref)
        recovering[rows] = True
        hold_until[rows] = state.t[rows] + ref.duration
        for b in rows:
            events[b].append((float(state.t[b]), kind, detail))

    def in_track(points: np.ndarray, b: int) -> bool:
        """Whether a moving obstacle will ever, from robot b's time on, come within reach of
        the robot's disc at any of the positions (n, 2)."""
        reach = radius + _WAIT_MARGIN
        return any(o.comes_within(points, float(state.t[b]), reach).any() for o in moving)

    def in_the_way(rows: np.ndarray, ref: Reference) -> np.ndarray:
        """Whether a moving obstacle will ever touch the robot's disc anywhere along the
        planned stops ``ref`` of ``rows`` (a waiting robot stays until the path is clear)."""
        track = ref.positions(np.linspace(0.0, 1.0, _TRACK_SAMPLES))
        return np.array([in_track(track[k], int(b)) for k, b in enumerate(rows)])

    def clear_of(b: int) -> Callable[[np.ndarray], bool] | None:
        """A test that the end of a track (n, 2) lies off every moving obstacle's track from
        robot b's time on, or None without moving obstacles. Only the end counts: a robot
        already in an obstacle's track must be able to leave it."""
        return (lambda track: not in_track(track[-1:], b)) if moving else None

    def rest_stop(one: np.ndarray) -> Reference | None:
        """Station keeping for robot ``one`` at the nearest rest point (off every moving
        obstacle's track, if there are any), or None if there is none."""
        b = int(one[0])
        rest = None if replanner is None else replanner.rest_point(ext[b], clear=clear_of(b))
        return None if rest is None else stop_reference(one, np.asarray(rest, float)[None])

    def wait(one: np.ndarray, *, may_follow: bool) -> None:
        """Start waiting for a path to open, station keeping where the robot stops. If a
        moving obstacle will pass there, a robot on its way (``may_follow``) carries on along
        its path, which may clear the track in time; one already stopping waits at the
        nearest rest point clear of the track; with neither, it looks again next period."""
        b = int(one[0])
        current = reference.take(one)
        ref: Reference | None = current
        # A robot already stopping keeps its station keeping unless an obstacle will pass there.
        if not recovering[b] or in_the_way(one, current)[0]:
            here = stop_reference(one)
            ref = here
            if in_the_way(one, here)[0]:
                if may_follow and not recovering[b]:
                    return
                ref = rest_stop(one)
        if ref is None:
            retry_at[b] = state.t[b] + options.look_period
            return
        waiting[b] = True
        detail = ", ".join(seq.ids[i] for i in np.flatnonzero(blocked))
        hold(one, ref, kind="wait", detail=detail)

    def replan(rows: np.ndarray, ext: np.ndarray, *, when_none: str) -> None:
        """New paths for ``rows`` from their states. Without one: when the blocking by moving
        obstacles is why, wait; otherwise as ``when_none`` says: "hold" (the robot strayed:
        station keeping), "settled" (it has stopped: go to a domain's rest point once, else
        lost), "follow" (a look found its path blocked; it does not wait where a moving
        obstacle will pass) or "lost"."""
        for b in rows:
            if replanner is None:
                # Without a replanner a run is the convergence test of one sequence: leaving
                # it ends the run (Sec. IV-B: reach G without leaving D').
                outcome[b], end_time[b] = "lost", float(state.t[b])
                continue
            path = replanner.replan(ext[b])
            if path:
                paths[b] = -1
                paths[b, : len(path)] = path
                active[b], last[b] = -1, len(path) - 1
                replans[b] += 1
                returned[b] = waiting[b] = False
                events[b].append(
                    (float(state.t[b]), "replan", " -> ".join(seq.ids[i] for i in path))
                )
                activate(np.array([b]), np.array([0]))
                continue
            # A waiting robot is judged where it will stand, at rest at the end of its
            # station keeping: on the way there its state may leave every domain for a while.
            probe = ext[b]
            if waiting[b]:
                stop = reference.take(np.array([b])).positions(np.array([1.0]))[0, 0]
                probe = np.r_[stop, 0.0, 0.0]
            if blocker is not None and blocked.any() and blocker.blocked_only(probe):
                # A path opens once the obstacle has passed: wait for it.
                if not waiting[b]:
                    wait(np.array([b]), may_follow=when_none == "follow")
                continue
            if waiting[b]:
                # The blocking no longer explains why no domain leads on from here: the robot
                # is stopping, and once settled the recovery below takes over.
                log.debug("robot %d stops waiting at %.3f s (%s)", b, state.t[b], when_none)
                waiting[b] = False
                continue
            if when_none == "hold" and not recovering[b]:
                one = np.array([b])
                # Pushed into a moving obstacle's track, it stops beside it if it can.
                here = stop_reference(one)
                hold(one, (rest_stop(one) or here) if in_the_way(one, here)[0] else here)
                continue
            one = np.array([b])
            ref = rest_stop(one) if when_none == "settled" and not returned[b] else None
            if ref is not None:
                returned[b] = True
                hold(one, ref)
            else:
                outcome[b], end_time[b] = "lost", float(state.t[b])

    def look(running: np.ndarray, blocker: BlockingReplanner, horizon: float) -> None:
        """Update the blocking; replan robots whose remaining path holds a blocked domain,
        and retry for the waiting ones."""
        nonlocal blocked
        if blocker.block(float(state.t[running].max()), horizon):
            blocked = np.asarray(blocker.blocked, dtype=bool)
        ahead = (np.arange(paths.shape[1]) >= active[:, None]) & (paths >= 0)
        on_path = (blocked[np.maximum(paths, 0)] & ahead).any(axis=1)
        rows = np.flatnonzero(running & ((~recovering & on_path) | waiting))
        if rows.size:
            replan(rows, ext, when_none="follow")

    first = _furthest(_along(seq.classify(ext, dom)[0], paths), active)
    covered = first >= 0
    if covered.any():
        activate(np.flatnonzero(covered), first[covered])
    if (~covered).any():
        replan(np.flatnonzero(~covered), ext, when_none="lost")

    n_max = math.ceil(options.duration / dt)
    logs: list[StepLog] = []
    policy_log: list[np.ndarray] = []
    steps = np.zeros(B, dtype=int)
    for k in range(n_max):
        running = outcome == _RUNNING
        if not running.any():
            break
        if progress is not None and k % _PROGRESS_EVERY == 0:
            progress(float(state.t.max()), seq.ids[dom[0]])
        if blocker is not None and horizon is not None and k % look_every == 0:
            look(running, blocker, horizon)
        if record:
            policy_log.append(np.where(running & ~recovering, dom, -1))
        force = None
        if pushes is not None:
            force = bot.push_force(state.y[:, :4], push_forces(pushes, state.t))
        noise = None if sensor_noise is None else sensor_noise.sample(rng, B)
        step = run_closed_loop(
            plant,
            state,
            reference,
            1,
            force=force,
            noise=noise,
            mask=running,
            record=record,
            gains_of=bot,
        )
        if record:
            logs.append(step)
        steps[running] += 1
        true_ext = external_state(state.y, r)
        # Switching and replanning go by what the robot measures; outcomes by the truth.
        measured = state.y if noise is None else state.y + noise
        ext = external_state(measured, r)
        lean = np.hypot(state.y[:, 2], state.y[:, 3])
        max_lean = np.where(running, np.maximum(max_lean, lean), max_lean)

        inside, in_outer, in_goal = seq.classify(ext, dom)
        on_path = _along(inside, paths)
        nxt = _furthest(on_path, np.where(recovering, -1, active))
        moving_on = running & ~recovering & (nxt > active)
        if moving_on.any():
            rows = np.flatnonzero(moving_on)
            activate(rows, nxt[rows])
            inside, in_outer, in_goal = seq.classify(ext, dom)
            on_path = _along(inside, paths)

        ended = np.full(B, _RUNNING, dtype=object)
        final = (active == last) & ~recovering
        if target is not None:
            near = np.linalg.norm(true_ext[:, :2] - target.position, axis=1) <= target.tolerance
            slow = np.linalg.norm(true_ext[:, 2:], axis=1) < options.reach_speed
            # Station keeping that ends at rest within the tolerance has arrived too: near the
            # tip of the final cone no domain may contain a robot that stopped slightly aside.
            arrived = (final | recovering) & near & slow
        else:
            arrived = final & (in_goal if noise is None else seq.in_goal(true_ext, dom))
        ended[arrived] = "reached"
        hit = np.zeros(B, dtype=bool)
        if obstacle_union is not None:
            hit |= shapely.distance(obstacle_union, shapely.points(true_ext[:, :2])) < radius
        for obstacle in moving:
            hit |= obstacle.distance(true_ext[:, :2], state.t) < radius
        ended[hit] = "collision"
        # A state that is no longer finite has diverged: the robot is down.
        ended[(lean > options.fall_lean) | ~np.isfinite(state.y).all(axis=1)] = "fell"
        finished = running & (ended != _RUNNING)
        outcome[finished] = ended[finished]
        end_time[finished] = state.t[finished]

        seen_goal |= in_goal
        # A final policy whose goal set was reached is finishing: drifting out of its narrow
        # tip is not leaving it (the run ends lost only before G is reached).
        astray = (
            running
            & ~finished
            & ~recovering
            & ~(in_outer | in_goal)
            & ~on_path.any(axis=1)
            & ~(seen_goal & (active == last))
        )
        if astray.any():
            replan(np.flatnonzero(astray), ext, when_none="hold")
        settled = (
            running
            & ~finished
            & recovering
            & (np.linalg.norm(ext[:, 2:], axis=1) < options.reach_speed)
            & (state.t >= np.maximum(hold_until, retry_at))
        )
        if target is not None:
            # Station keeping within the goal tolerance goes on until the robot is at rest.
            settled &= ~near
        # A waiting robot retries when it looks; it has not settled anywhere.
        settled &= ~waiting
        if settled.any():
            replan(np.flatnonzero(settled), ext, when_none="settled")
    still = outcome == _RUNNING
    outcome[still], end_time[still] = "timeout", state.t[still]

    result = Execution(
        sequence=seq.ids,
        outcome=outcome.astype(str),
        end_time=end_time,
        final_state=state.y.copy(),
        executed=executed,
        switches=switches,
        steps=steps,
        max_lean=max_lean,
        replans=replans,
        events=events,
    )
    if record and logs:
        result.log = StepLog(
            *(
                np.concatenate([getattr(s, f) for s in logs], axis=1)
                for f in ("y", "tau", "phi_des", "x_des", "v_des")
            )
        )
        result.policy = np.stack(policy_log, axis=1)
    return result


def _along(inside: np.ndarray, paths: np.ndarray) -> np.ndarray:
    """(B, L): whether each robot's state lies in the domains of its path, in path order."""
    return inside[np.arange(len(paths))[:, None], np.maximum(paths, 0)] & (paths >= 0)


def _furthest(inside: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Position of the furthest domain along each path containing the state, if it lies
    beyond the active one; else the active position."""
    S = inside.shape[1]
    ranks = np.where(inside, np.arange(S)[None, :], -1).max(axis=1)
    return np.where(ranks > active, ranks, active)
