"""The hybrid switching controller (paper Sec. IV-E): run a sequence of control policies.

A batch of robots starts from given states; each step, every robot's active policy is the
one furthest along the sequence whose inner domain D contains the robot's external state
``(x, y, vx, vy)``. On activation a policy plans, online from the entering state, a Bezier
trajectory to its goal state and the matching optimal shape trajectories
(:class:`~ballbotnav.control.policy.PolicyPlanner`); the PD tracking and PID balancing
controllers track them until the state enters a further domain of the sequence. The robots'
modes and their transitions are the state machine of :mod:`ballbotnav.execution.modes`; the
500 Hz loop runs compiled (:mod:`ballbotnav.execution.loop`) and returns to Python only at
events: an activation to plan, a robot to replan, a look at the moving obstacles.

A policy is only as convergent as the trajectories it plans: the Bezier duration must keep
every planned state that is not yet in the goal set G inside D' less a margin (a fraction
``options.plan_margin`` of the gap between D and D', measured by D's gauge). Near the tip of a
stop policy's cone the admissible speed shrinks in proportion to the distance, so this
constraint, not the Sec. IV-C objective, usually sets the duration there.

Each robot's run ends with an outcome: ``reached`` (the target is met under the final policy),
``fell`` (lean beyond the limit), ``diverged`` (the integration left the physical range: the
model's parameters are not meaningful; the run ends at the last physical state),
``collision`` (the robot's disc touches an obstacle, a moving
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

from ballbotnav.control.controllers import Reference, StepLog, control_gains
from ballbotnav.control.policy import PolicyPlanner, goal_boundary
from ballbotnav.dynamics.model import Ballbot, external_state
from ballbotnav.execution import loop
from ballbotnav.execution.cost import RunCost
from ballbotnav.execution.disturbances import Push, SensorNoise
from ballbotnav.execution.events import Event, Recover, Replan, Switch, Wait, WaypointReached
from ballbotnav.execution.modes import Action, Ask, Mode, Outcome, Trigger, transition
from ballbotnav.geometry import obstacle_kernels as loop_obstacles
from ballbotnav.geometry.domains import Domain, DomainArrays
from ballbotnav.geometry.obstacle_field import ObstacleField
from ballbotnav.geometry.obstacles import Obstacle, moving_kernel
from ballbotnav.geometry.polygon_field import PolygonField
from ballbotnav.geometry.world import MapTarget

__all__ = [
    "OUTCOMES",
    "BlockingReplanner",
    "Execution",
    "ExecutionOptions",
    "Replanner",
    "execute",
]

log = logging.getLogger(__name__)

OUTCOMES = tuple(o.label for o in Outcome if o is not Outcome.RUNNING)
"""The outcomes' names in documents (``summary.json``): ``reached`` ... ``no-plan``."""
_PROGRESS_EVERY = 250  # steps between progress reports
_CHUNK = 512  # steps of sensor noise drawn at once (and most steps per compiled call)
_CUTOFF_MARGIN = 0.25
"""The compiled obstacle field is exact this far [m] beyond the robot's radius (the loop only
asks whether the disc touches)."""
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


@dataclass
class Execution:
    """The result of running a batch of robots (B of them) through a policy sequence.

    ``outcome`` (B,) each robot's :class:`~ballbotnav.execution.modes.Outcome` (an object
    array: ``outcome == Outcome.REACHED`` is a mask); ``end_time`` (B,) [s], a whole number of
    control steps; ``final_state`` (B, 8) each robot's whole joint state ``[q, qd]`` at the
    end (``q = [theta_x, theta_y, phi_x, phi_y]``; the ball's ``(x, y, vx, vy)`` is
    :func:`~ballbotnav.dynamics.model.external_state` of it, as
    :attr:`Simulation.final_state <ballbotnav.execution.simulation.Simulation.final_state>`
    gives it); ``executed`` the policy ids each robot activated, in order; ``switches``
    per robot :class:`~ballbotnav.execution.events.Switch` records ``(t, source, target)``
    with ``source`` None at the start (or after station keeping). With recording, ``log``
    holds the per-step signals (B, n, ...) and ``policy`` (B, n) the index into ``sequence``
    (the domains the robots could use) of the policy active at each step (-1 while station
    keeping or once the run has ended); ``steps`` (B,) counts each robot's steps (for a
    diverged run, the step that diverged); the log's row ``steps[b]`` is robot b's final
    state, with the torques the controller would command there. ``replans`` (B,) counts
    new paths; ``events`` per robot the typed records of :mod:`ballbotnav.execution.events`
    (replan, recover, wait).
    """

    sequence: tuple[str, ...]
    outcome: np.ndarray
    end_time: np.ndarray
    final_state: np.ndarray
    executed: list[list[str]]
    switches: list[list[Switch]]
    steps: np.ndarray
    log: StepLog | None = None
    policy: np.ndarray | None = None
    max_lean: np.ndarray = field(default_factory=lambda: np.zeros(0))
    replans: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    events: list[list[Event]] = field(default_factory=list)


class Replanner(Protocol):
    """What the executor needs to replan: the domains it may switch to (kept domains), a new
    path through them (indices into ``domains``) from an external state to the goal, or to
    domain ``goal`` when given (a tour's next waypoint), or None, and a place
    to stop at from which one can start (``rest_point``, its straight track from the robot
    also passing ``clear`` if given), or None; and a rest point to stop at first when
    starting from rest there is much cheaper than the path from where the robot settled
    (``shortcut``), or None."""

    domains: Sequence[Domain]

    def replan(self, external: np.ndarray, goal: int | None = None) -> list[int] | None: ...

    def rest_point(
        self, external: np.ndarray, clear: Callable[[np.ndarray], bool] | None = None
    ) -> np.ndarray | None: ...

    def shortcut(
        self,
        external: np.ndarray,
        goal: int | None = None,
        clear: Callable[[np.ndarray], bool] | None = None,
    ) -> np.ndarray | None: ...


@runtime_checkable
class BlockingReplanner(Replanner, Protocol):
    """A replanner that moving obstacles can block: ``block(t, horizon)`` blocks the domains
    they will touch within ``[t, t + horizon]`` and says whether that changed anything,
    ``blocked`` (S,) says which domains are (``replan`` avoids them), and
    ``blocked_only(external, goal)`` whether a path would exist from the state without them."""

    def block(self, t: float, horizon: float) -> bool: ...

    @property
    def blocked(self) -> np.ndarray: ...

    def blocked_only(self, external: np.ndarray, goal: int | None = None) -> bool: ...


def execute(
    bot: Ballbot,
    sequence: Sequence[Domain],
    start: np.ndarray,
    *,
    target: MapTarget | None = None,
    field: ObstacleField | None = None,
    moving_obstacles: Sequence[Obstacle] = (),
    robot_radius: float | None = None,
    options: ExecutionOptions | None = None,
    record: bool = False,
    planner: PolicyPlanner | None = None,
    progress: Progress | None = None,
    pushes: Sequence[Sequence[Push]] | None = None,
    replanner: Replanner | None = None,
    plant: Ballbot | Sequence[Ballbot] | None = None,
    sensor_noise: SensorNoise | None = None,
    rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
    fences: Sequence[int] = (),
) -> Execution:
    """Run robots from ``start`` states (B, 8) through the policy ``sequence``.

    Parameters
    ----------
    target : MapTarget, optional
        The navigation goal: ``reached`` under the final policy within its tolerance and
        slower than ``options.reach_speed``. Without one, reaching G of the final policy
        counts (the convergence test of Sec. IV-B).
    field, moving_obstacles, robot_radius
        The walls and static obstacles (the map's obstacle field,
        :class:`~ballbotnav.geometry.obstacle_field.ObstacleField`; None: none), obstacles
        moving at their velocity (collisions at each step's time and,
        with a replanner and ``options.look_ahead``, blocking: see the module notes) and the
        robot's disc radius [m].
    record : bool
        Keep the per-step signals (for trajectories and figures).
    progress : callable, optional
        Called every few hundred steps with the simulated time and the first robot's policy.
    pushes : sequence of sequences of Push, optional
        ``pushes[b]``: the pushes on robot b's body (generalized forces held over each step).
    replanner : Replanner, optional
        Without one, leaving D' and G of the active policy outside every domain of the path
        is ``lost``. With one, the robot asks for a new path (Sec. IV-D); without one it
        stops where it is and asks again, then from the nearest rest point, and only then
        is ``lost`` (waiting instead when moving obstacles' blocking is why, with a
        :class:`BlockingReplanner`). ``sequence`` must be made of ``replanner.domains``.
    plant : Ballbot or sequence of Ballbot, optional
        The simulated robot when it differs from ``bot``, the nominal model of the planners
        and controllers (model error): one for every robot, or ``plant[b]`` robot b's.
    sensor_noise, rng : SensorNoise, numpy.random.Generator, optional
        Noise on the state the controllers and the switching see. Each robot draws it from
        a stream of its own: ``rng[b]`` for a sequence of generators, else the b-th child
        of ``rng.spawn(B)``; so a robot's noise does not depend on its batch.
    fences : sequence of int
        Positions along ``sequence`` of the policies of its waypoints, in order (a tour,
        :func:`~ballbotnav.planning.tour.plan_tour`): the robot switches to no policy beyond
        the next fence until it has reached that policy's goal set, so that it visits each
        waypoint; after a replan, its new path leads to the next waypoint it has not
        reached, and the rest of the tour follows.

    Raises
    ------
    InputError
        On ``duration``, when the run would take more robot-steps or record more steps than
        :class:`~ballbotnav.execution.cost.RunCost` allows.
    """
    options = options or ExecutionOptions()
    if sensor_noise is not None and rng is None:
        raise ValueError("sensor noise needs a random generator")
    start = np.ascontiguousarray(np.atleast_2d(np.asarray(start, float)))
    B = len(start)
    if pushes is not None and len(pushes) != B:
        raise ValueError(f"pushes must list the pushes of each of the {B} robots")
    plants = [plant or bot] * B if plant is None or isinstance(plant, Ballbot) else list(plant)
    if len(plants) != B:
        raise ValueError(f"plant must be one robot or one for each of the {B} robots")
    streams = None
    if sensor_noise is not None:
        streams = list(rng.spawn(B)) if isinstance(rng, np.random.Generator) else list(rng)
        if len(streams) != B:
            raise ValueError(f"rng must be one generator or one for each of the {B} robots")
    RunCost(options.duration, bot.params.control_rate, len(start)).check_execution(record)
    run = _Run(
        bot,
        sequence,
        start,
        _World(target, field, tuple(moving_obstacles), robot_radius),
        options,
        planner or PolicyPlanner(bot),
        replanner,
        _Disturbance(pushes, plants, sensor_noise, streams),
        tuple(int(f) for f in fences),
    )
    run.start()
    run.loop(record, progress)
    return run.result(record)


@dataclass(frozen=True)
class _World:
    """What the robots navigate: the target, the obstacle field (None: nothing static), the
    moving obstacles, the robot's radius (None: its body radius)."""

    target: MapTarget | None
    field: ObstacleField | None
    moving: tuple[Obstacle, ...]
    radius: float | None

    def kernel(self, radius: float) -> loop_obstacles.ObstacleKernel:
        """Every obstacle as the compiled loop tests it against a disc of ``radius``."""
        field = self.field or PolygonField((), None)
        return loop_obstacles.ObstacleKernel(
            field.kernel(radius + _CUTOFF_MARGIN), moving_kernel(self.moving)
        )


@dataclass(frozen=True)
class _Disturbance:
    """Pushes per robot (or None), the simulated robot of each robot and the sensor noise,
    from each robot's own stream."""

    pushes: Sequence[Sequence[Push]] | None
    plants: Sequence[Ballbot]
    noise: SensorNoise | None
    streams: Sequence[np.random.Generator] | None

    def push_table(self, robots: int) -> np.ndarray:
        """The pushes as (B, M, 4) rows ``[t, fx, fy, duration]`` (zero forces past each
        robot's own)."""
        pushes = self.pushes or [[] for _ in range(robots)]
        table = np.zeros((robots, max([1, *(len(p) for p in pushes)]), 4))
        for b, robot_pushes in enumerate(pushes):
            for i, p in enumerate(robot_pushes):
                table[b, i] = (p.t, p.fx, p.fy, p.duration)
        return table

    def noise_chunk(self, robots: int) -> np.ndarray:
        """The sensor noise of the next :data:`_CHUNK` steps (chunk, B, 8): each robot's
        drawn in order from its own stream (:meth:`SensorNoise.steps`)."""
        if self.noise is None:
            return np.zeros((_CHUNK, robots, 8))
        return np.stack([self.noise.steps(rng, _CHUNK) for rng in self.streams], axis=1)


class _Run:
    """One execution: the batch's state (:data:`~ballbotnav.execution.loop.ROBOT` records and
    their paths) and the Python side of the state machine (activation, replanning, waiting,
    looking)."""

    def __init__(
        self,
        bot: Ballbot,
        sequence: Sequence[Domain],
        start: np.ndarray,
        world: _World,
        options: ExecutionOptions,
        planner: PolicyPlanner,
        replanner: Replanner | None,
        disturbance: _Disturbance,
        fences: tuple[int, ...] = (),
    ) -> None:
        self.options, self.planner, self.replanner = options, planner, replanner
        self.disturbance = disturbance
        rp = bot.params
        self.r = rp.ball_radius
        self.radius = rp.body_radius if world.radius is None else world.radius
        universe = tuple(replanner.domains) if replanner is not None else tuple(sequence)
        # The replanner's arrays are the kept domains': built once for the run.
        self.arrays = getattr(replanner, "arrays", None) or DomainArrays.from_domains(universe)
        self.ids = tuple(d.id for d in universe)
        self.world = world
        self.obstacles = world.kernel(self.radius)
        moving = bool(world.moving)
        self.blocker = replanner if moving and isinstance(replanner, BlockingReplanner) else None
        self.blocked = np.zeros(len(universe), dtype=bool)
        tour = [self.ids.index(d.id) for d in sequence]
        # One tour per robot; they share the lists until a replan gives a robot new ones.
        fenced = list(fences)
        self.tours = [_Tour(tour, fenced) for _ in range(len(start))]
        self.rob, self.paths = self._robots(start, tour, fences)
        target = world.target
        self.limits = loop.Limits(
            float(options.fall_lean),
            float(options.reach_speed),
            (-1.0, -1.0, -1.0)
            if target is None
            else (*(float(v) for v in target.position), float(target.tolerance)),
            float(self.radius),
        )
        # Each robot's simulated plant in its record; the controller is the nominal robot's.
        self.rob.p = [plant.p for plant in disturbance.plants]
        self.rob.fr = [plant.friction for plant in disturbance.plants]
        self.plant = loop.Plant(
            control_gains(bot), float(rp.torque_limit or 0.0), float(rp.control_rate),
            float(self.r), float(rp.com_height),
        )  # fmt: skip
        B = len(start)
        self.executed: list[list[str]] = [[] for _ in range(B)]
        self.switches: list[list[Switch]] = [[] for _ in range(B)]
        self.events: list[list[Event]] = [[] for _ in range(B)]
        self.replans = np.zeros(B, dtype=int)
        self.returned = np.zeros(B, dtype=bool)  # sent to a rest point since the last plan

    def _robots(
        self, start: np.ndarray, sequence: list[int], fences: tuple[int, ...]
    ) -> tuple[np.recarray, np.ndarray]:
        """The batch at rest at its start, its reference holding it where it is, and its
        paths (B, number of domains) along ``sequence`` up to its first fence."""
        B, S = len(start), max(len(self.ids), len(sequence))
        ext = external_state(start, self.r)
        hold = Reference.hold(ext[:, :2], self.planner.k_hat)
        paths = np.full((B, S), -1, dtype=np.int64)
        # A tour's path is shown to the loop up to its first fence; the rest as it is reached.
        shown = fences[0] + 1 if fences else len(sequence)
        paths[:, :shown] = sequence[:shown]
        rob = loop.robots(B)
        rob.y, rob.meas, rob.ext, rob.true = start, start, ext, ext
        rob.coef, rob.dur, rob.t0, rob.K = hold.coefficients, hold.duration, hold.start, hold.gain
        rob.active, rob.last, rob.mode = -1, shown - 1, Mode.HOLDING
        rob.more = bool(fences)
        rob.outcome, rob.end_time = Outcome.RUNNING, np.nan
        return rob, paths

    # -- references ----------------------------------------------------------------------

    def _reference(self, rows: np.ndarray) -> Reference:
        rob = self.rob
        return Reference(rob.coef[rows], rob.dur[rows], rob.t0[rows], rob.K[rows])

    def _set_reference(self, rows: np.ndarray, ref: Reference) -> None:
        rob = self.rob
        rob.coef[rows], rob.dur[rows] = ref.coefficients, ref.duration
        rob.t0[rows], rob.K[rows] = ref.start, ref.gain

    def _stop_reference(self, rows: np.ndarray, where: np.ndarray | None = None) -> Reference:
        """Station-keeping references: balance to a stop where the robot is, or at ``where``
        (rows, 2)."""
        y, t = self.rob.y[rows], self.rob.t[rows]
        here = external_state(y, self.r)[:, :2] if where is None else where
        return self.planner.plan(y, goal_boundary(here, 0.0), t)[0]

    # -- activation (Sec. IV-E) ----------------------------------------------------------

    def activate(self, rows: np.ndarray, along: np.ndarray) -> None:
        """Activate the policies at positions ``along`` of the rows' paths: plan, from the
        measured entering state, the trajectory to the policy's goal inside D'."""
        rob, a = self.rob, self.arrays
        new = self.paths[rows, along]
        goal = goal_boundary(a.goal_position[new], a.goal_velocity[new])
        ref, feasible = self.planner.plan(
            rob.meas[rows], goal, rob.t[rows], constraint=self._strays(new)
        )
        if not feasible.all():
            # A warning for a robot's run; in a batch (Monte Carlo) the outcomes count it.
            log.log(
                logging.WARNING if len(rob.t) == 1 else logging.INFO,
                "%d of %d activations: no duration keeps the plan inside D' (%s); "
                "tracking the plan that strays least",
                (~feasible).sum(),
                len(rows),
                ", ".join(sorted({self.ids[j] for j in new[~feasible]})),
            )
        for b, j in zip(rows.tolist(), new.tolist(), strict=True):
            following = rob.active[b] >= 0 and rob.mode[b] == Mode.FOLLOWING
            source = self.ids[rob.dom[b]] if following else None
            self.switches[b].append(Switch(float(rob.t[b]), source, self.ids[j]))
            self.executed[b].append(self.ids[j])
        self._set_reference(rows, ref)
        rob.active[rows], rob.dom[rows] = along, new
        rob.mode[rows] = Mode.FOLLOWING
        rob.seen[rows] = False

    def _strays(self, new: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """The planner's constraint for activations of domains ``new``: how far sampled
        planned states, until they reach G, stray beyond D' less the plan margin."""
        table, margin = self.arrays.table, self.options.plan_margin

        def strays(derivs: np.ndarray) -> np.ndarray:
            out = np.empty(derivs.shape[:2])
            loop.strays(table, new, np.ascontiguousarray(derivs), margin, out)
            return out

        return strays

    # -- station keeping and waiting -----------------------------------------------------

    def _hold(self, b: int, ref: Reference, event: Event, mode: Mode = Mode.RECOVERING) -> None:
        """Follow the station-keeping reference ``ref`` of robot b from now on."""
        rob, one = self.rob, np.array([b])
        self._set_reference(one, ref)
        rob.mode[b] = mode
        rob.hold_until[b] = rob.t[b] + ref.duration[0]
        self.events[b].append(event)

    def _in_track(self, points: np.ndarray, b: int) -> bool:
        """Whether a moving obstacle will ever, from robot b's time on, come within reach of
        the robot's disc at any of the positions (n, 2)."""
        reach, t = self.radius + _WAIT_MARGIN, float(self.rob.t[b])
        return any(o.comes_within(points, t, reach).any() for o in self.world.moving)

    def _in_the_way(self, b: int, ref: Reference) -> bool:
        """Whether a moving obstacle will ever touch the robot's disc along the planned stop
        ``ref`` of robot b (a waiting robot stays until the path is clear)."""
        return self._in_track(ref.positions(np.linspace(0.0, 1.0, _TRACK_SAMPLES))[0], b)

    def _rest_stop(self, b: int) -> Reference | None:
        """Station keeping for robot b at the nearest rest point (off every moving obstacle's
        track, if there are any; only the end counts, a robot already in a track must be able
        to leave it), or None if there is none."""
        if self.replanner is None:
            return None
        rest = self.replanner.rest_point(self.rob.ext[b], clear=self._clear(b))
        return None if rest is None else self._stop_reference(np.array([b]), np.array([rest]))

    def _clear(self, b: int) -> Callable[[np.ndarray], bool] | None:
        """The test a straight track to a rest point of robot b must pass: its end off every
        moving obstacle's track (None without moving obstacles)."""
        return (lambda track: not self._in_track(track[-1:], b)) if self.world.moving else None

    def _wait(self, b: int, *, may_follow: bool) -> None:
        """Start waiting for a path to open, station keeping where the robot stops. If a
        moving obstacle will pass there, a robot on its way (``may_follow``) carries on along
        its path, which may clear the track in time; one already stopping waits at the
        nearest rest point clear of the track; with neither, it looks again next period."""
        rob = self.rob
        stopping = rob.mode[b] in (Mode.RECOVERING, Mode.WAITING)
        ref: Reference | None = self._reference(np.array([b]))
        # A robot already stopping keeps its station keeping unless an obstacle will pass there.
        if not stopping or self._in_the_way(b, ref):
            ref = self._stop_reference(np.array([b]))
            if self._in_the_way(b, ref):
                if may_follow and not stopping:
                    return
                ref = self._rest_stop(b)
        if ref is None:
            rob.retry_at[b] = rob.t[b] + self.options.look_period
            return
        blocked = tuple(self.ids[i] for i in np.flatnonzero(self.blocked))
        self._hold(b, ref, Wait(float(rob.t[b]), blocked), Mode.WAITING)

    # -- replanning (Sec. IV-D) ----------------------------------------------------------

    def replan(self, rows: np.ndarray, ask: Ask) -> None:
        """New paths for ``rows`` from their measured states; without one, what
        :func:`~ballbotnav.execution.modes.transition` says."""
        rob = self.rob
        for b in rows.tolist():
            if self.replanner is None:
                # Without a replanner a run is the convergence test of one sequence: leaving
                # it ends the run (Sec. IV-B: reach G without leaving D').
                self._end(b, Outcome.LOST)
                continue
            path = self.replanner.replan(rob.ext[b], self.tours[b].waypoint)
            mode = Mode(rob.mode[b])
            returned = bool(self.returned[b])
            rest = self._shortcut(b) if path and ask is Ask.SETTLED and not returned else None
            action = transition(
                mode,
                ask,
                path=bool(path),
                blocking_explains=not path and self._blocking_explains(b),
                returned=returned,
                shortcut=rest is not None,
            )
            self._apply(b, action, ask, path, rest)

    def _shortcut(self, b: int) -> Reference | None:
        """Station keeping for robot b at the replanner's shortcut rest point (off every
        moving obstacle's track, if there are any), or None if there is none."""
        rest = self.replanner.shortcut(self.rob.ext[b], self.tours[b].waypoint, self._clear(b))
        return None if rest is None else self._stop_reference(np.array([b]), np.array([rest]))

    def _blocking_explains(self, b: int) -> bool:
        """Whether moving obstacles' blocking is why robot b has no path. A waiting robot is
        judged where it will stand, at rest at the end of its station keeping: on the way
        there its state may leave every domain for a while."""
        if self.blocker is None or not self.blocked.any():
            return False
        probe = self.rob.ext[b]
        if self.rob.mode[b] == Mode.WAITING:
            stop = self._reference(np.array([b])).positions(np.array([1.0]))[0, 0]
            probe = np.r_[stop, 0.0, 0.0]
        return self.blocker.blocked_only(probe, self.tours[b].waypoint)

    def _apply(
        self,
        b: int,
        action: Action,
        ask: Ask,
        path: list[int] | None,
        rest: Reference | None = None,
    ) -> None:
        """Carry out a transition of robot b (``rest``: the shortcut's station keeping)."""
        rob, one, t = self.rob, np.array([b]), float(self.rob.t[b])
        if action is Action.FOLLOW:
            self.paths[b] = -1
            self.paths[b, : len(path)] = path
            rob.active[b], rob.last[b] = -1, len(path) - 1
            # The new path goes to the goal, or to the next waypoint with the tour after it.
            rob.more[b] = self.tours[b].rejoin(path)
            rob.mode[b] = Mode.HOLDING
            self.replans[b] += 1
            self.returned[b] = False
            self.events[b].append(Replan(t, tuple(self.ids[i] for i in path)))
            self.activate(one, np.array([0]))
        elif action is Action.WAIT:
            self._wait(b, may_follow=ask is Ask.LOOK)
        elif action is Action.STOP_WAITING:
            # The blocking no longer explains why no domain leads on from here: the robot
            # is stopping, and once settled the recovery takes over.
            log.debug("robot %d stops waiting at %.3f s (%s)", b, t, ask.value)
            rob.mode[b] = Mode.RECOVERING
        elif action is Action.HOLD:
            # Pushed into a moving obstacle's track, it stops beside it if it can.
            here = self._stop_reference(one)
            ref = (self._rest_stop(b) or here) if self._in_the_way(b, here) else here
            self._hold(b, ref, Recover(t))
        elif action is Action.GO_TO_REST and (ref := rest or self._rest_stop(b)) is not None:
            self.returned[b] = True
            self._hold(b, ref, Recover(t))
        elif action is not Action.KEEP:
            self._end(b, Outcome.LOST)

    def _end(self, b: int, outcome: Outcome) -> None:
        rob = self.rob
        rob.outcome[b], rob.end_time[b], rob.mode[b] = outcome, rob.t[b], Mode.DONE

    def look(self) -> None:
        """Update the blocking by moving obstacles; replan the robots whose remaining path
        holds a blocked domain, and retry for the waiting ones."""
        rob = self.rob
        running = rob.outcome == Outcome.RUNNING
        if self.blocker.block(float(rob.t[running].max()), self.options.look_ahead):
            self.blocked = np.asarray(self.blocker.blocked, dtype=bool)
        paths = self.paths
        ahead = (np.arange(paths.shape[1]) >= rob.active[:, None]) & (paths >= 0)
        on_path = (self.blocked[np.maximum(paths, 0)] & ahead).any(axis=1)
        following = (rob.mode != Mode.RECOVERING) & (rob.mode != Mode.WAITING)
        rows = np.flatnonzero(running & ((following & on_path) | (rob.mode == Mode.WAITING)))
        if rows.size:
            self.replan(rows, Ask.LOOK)

    # -- the run -------------------------------------------------------------------------

    def start(self) -> None:
        """Activate, for each robot, the furthest policy of its sequence containing its start;
        a robot outside every one asks for a path."""
        rob, table = self.rob, self.arrays.table
        first = np.array(
            [loop.furthest(table, self.paths, b, *rob.ext[b]) for b in range(len(rob))], dtype=int
        )
        covered = first >= 0
        if covered.any():
            self.activate(np.flatnonzero(covered), first[covered])
        if (~covered).any():
            self.replan(np.flatnonzero(~covered), Ask.START)

    def loop(self, record: bool, progress: Progress | None) -> None:
        """Advance the batch in the compiled loop, handling its triggers, the looks and the
        progress reports between its calls, until every run has ended or time is up."""
        rob, B = self.rob, len(self.rob.y)
        n_max = math.ceil(self.options.duration / self.options_dt)
        look_every = max(1, round(self.options.look_period / self.options_dt))
        looking = self.blocker is not None and self.options.look_ahead is not None
        pushes = self.disturbance.push_table(B)
        obstacles = self.obstacles
        # One row more than steps: the final state.
        self.recording = _Recording(B, n_max + 1 if record else 0)
        k, noise_k0, noise = 0, 0, self.disturbance.noise_chunk(B)
        while k < n_max and (rob.outcome == Outcome.RUNNING).any():
            if progress is not None and k % _PROGRESS_EVERY == 0:
                progress(float(rob.t.max()), self.ids[rob.dom[0]])
            if looking and k % look_every == 0:
                self.look()
            if k >= noise_k0 + _CHUNK:
                noise_k0, noise = k, self.disturbance.noise_chunk(B)
            stop = min(n_max, noise_k0 + _CHUNK, _next(k, look_every) if looking else n_max)
            if progress is not None:
                stop = min(stop, _next(k, _PROGRESS_EVERY))
            rec = self.recording.reserve(stop)
            k = loop.advance(
                self.plant, self.arrays.table, rob, self.paths, self.limits, obstacles,
                pushes, noise, noise_k0, rec, k, stop,
            )  # fmt: skip
            self._triggered()
        self.n_steps = k
        still = rob.outcome == Outcome.RUNNING
        rob.outcome[still], rob.end_time[still] = Outcome.TIMEOUT, rob.t[still]

    @property
    def options_dt(self) -> float:
        return 1.0 / self.plant.rate

    def _triggered(self) -> None:
        """Handle the triggers of the last step, in the order of the step's tests: the
        activations, then the strays, then the settled robots (each resumed in the compiled
        tests after its handling)."""
        rob, table = self.rob, self.arrays.table
        obstacles = self.obstacles
        entered = np.flatnonzero(rob.trigger == Trigger.ENTERED)
        if entered.size:
            self.activate(entered, rob.nxt[entered])
            for b in entered.tolist():
                loop.conclude(table, self.paths, obstacles, self.limits, rob, b, 1)
        strayed = np.flatnonzero(rob.trigger == Trigger.STRAYED)
        if strayed.size:
            self.replan(strayed, Ask.STRAYED)
            for b in strayed.tolist():
                if rob.outcome[b] == Outcome.RUNNING:
                    loop.conclude(table, self.paths, obstacles, self.limits, rob, b, 2)
        settled = np.flatnonzero(rob.trigger == Trigger.SETTLED)
        if settled.size:
            self.replan(settled, Ask.SETTLED)
        for b in np.flatnonzero(rob.trigger == Trigger.WAYPOINT).tolist():
            self._next_leg(b)
        rob.trigger[:] = Trigger.NONE

    def _next_leg(self, b: int) -> None:
        """Robot b reached its waypoint's goal set: show the loop its path to the next fence
        (or to the end)."""
        rob, tour = self.rob, self.tours[b]
        k = tour.passed
        where = (float(rob.ext[b, 0]), float(rob.ext[b, 1]))
        self.events[b].append(WaypointReached(float(rob.t[b]), k, self.ids[tour.waypoint], where))
        tour.passed += 1
        shown = tour.shown
        if len(shown) > self.paths.shape[1]:
            wider = np.full((len(self.paths), len(shown)), -1, dtype=np.int64)
            wider[:, : self.paths.shape[1]] = self.paths
            self.paths = wider
        self.paths[b, : len(shown)] = shown
        rob.last[b], rob.more[b] = len(shown) - 1, tour.waypoint is not None

    def result(self, record: bool) -> Execution:
        """The execution's result."""
        rob = self.rob
        result = Execution(
            sequence=self.ids,
            outcome=np.array([Outcome(o) for o in rob.outcome], dtype=object),
            end_time=rob.end_time.copy(),
            final_state=rob.y.copy(),
            executed=self.executed,
            switches=self.switches,
            steps=rob.steps.copy(),
            max_lean=rob.max_lean.copy(),
            replans=self.replans,
            events=self.events,
        )
        if record:
            rec = self.recording.reserve(self.n_steps + 1)
            for b in range(len(rob.y)):
                loop.final_row(self.plant, rob, rec, b)
            result.log, result.policy = self.recording.signals(self.n_steps + 1)
        return result


@dataclass
class _Tour:
    """A robot's tour: its path through the domains (indices), the positions along it of
    its waypoints' policies (``fences``) and how many of them it has passed. The lists are
    replaced, never changed in place."""

    route: list[int]
    fences: list[int]
    passed: int = 0

    @property
    def waypoint(self) -> int | None:
        """The domain of the next waypoint to visit, or None once past the last."""
        return self.route[self.fences[self.passed]] if self.passed < len(self.fences) else None

    @property
    def shown(self) -> list[int]:
        """The route up to the next waypoint's policy (or to its end)."""
        end = self.fences[self.passed] if self.waypoint is not None else len(self.route) - 1
        return self.route[: end + 1]

    def rejoin(self, path: list[int]) -> bool:
        """A new path to the next waypoint's policy (a replan) replaces the route up to it;
        whether waypoints remain ahead (else the path went to the goal)."""
        if self.waypoint is None:
            return False
        at = self.fences[self.passed]
        self.route = path + self.route[at + 1 :]
        ahead = [f - at + len(path) - 1 for f in self.fences[self.passed :]]
        self.fences = self.fences[: self.passed] + ahead
        return True


def _next(k: int, period: int) -> int:
    """The first multiple of ``period`` after step ``k``."""
    return (k // period + 1) * period


class _Recording:
    """The recorded signals, preallocated and grown as the run goes (never past its
    longest possible length)."""

    _FIRST = 4096  # steps allocated at first

    def __init__(self, robots: int, longest: int) -> None:
        self.robots, self.longest = robots, longest
        self.arrays = self._empty(min(longest, self._FIRST))

    def _empty(self, n: int) -> loop.Recording:
        B = self.robots
        return loop.Recording(
            np.full((B, n, 8), np.nan), np.full((B, n, 8), np.nan), np.full((B, n), -1)
        )

    def reserve(self, steps: int) -> loop.Recording:
        """The arrays, with room for ``steps`` steps if recording."""
        have = self.arrays.y.shape[1]
        if self.longest and steps > have:
            grown = self._empty(min(self.longest, max(steps, 2 * have)))
            for new, old in zip(grown, self.arrays, strict=True):
                new[:, :have] = old
            self.arrays = grown
        return self.arrays

    def signals(self, n: int) -> tuple[StepLog, np.ndarray]:
        """The log and the policy indices of the first ``n`` steps."""
        y, u, policy = (a[:, :n] for a in self.arrays)
        return StepLog(y, u[..., 0:2], u[..., 2:4], u[..., 4:6], u[..., 6:8]), policy
