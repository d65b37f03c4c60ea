"""OMPL's control-based planners on the ballbot modelled as a 4D double integrator, and its
geometric planners on the plane of the robot's disc, for ``benchmarks/bench_peers.py`` (needs
the ``bench`` extra: ``ompl==2.0.1``).

The state is the ball's ``(x, y, vx, vy)``, the control its acceleration. The bounds come from
the robot: a ballbot accelerates by leaning, and the steady lean that holds a ball
acceleration ``a`` is ``K_hat a / r`` (Eq. 12-13, :meth:`ShapePlanner.k_hat`), the same map and
lean limit that ballbotnav's Bezier planner keeps to (``plan_trajectories``). So
``|a| <= lean_limit / ||K_hat / r||``: 0.735 m/s^2 for the default robot at 5 degrees (a point
mass would get ``g tan 5 deg = 0.858``; the ballbot's ball and body inertia need more lean for
the same acceleration). The speed bound is an option. A state is valid when the robot's disc
(the map's ``robot_radius``, else the body radius) is clear of every static obstacle and
inside the bounds (shapely, on the free space of the disc's centre; on an occupancy grid, the
map's obstacle field), and the speed is within its bound.

The geometric planners (:data:`GEOMETRIC`) search ``RealVector(2)``, the disc's centre (a disc
has no heading to plan), with the same validity of a state and motions checked at states
every :data:`CHECK_STEP`. :class:`Roadmap` is PRM asked many queries: its roadmap grown once,
then each query connected to it (and the roadmap grown further while it does not connect).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely
from ompl import base as ob
from ompl import control as oc
from ompl import geometric as og
from ompl import util as ou

from ballbotnav.control.shape_planner import ShapePlanner
from ballbotnav.dynamics.model import Ballbot
from ballbotnav.dynamics.params import RobotParams
from ballbotnav.geometry.world import Map

__all__ = [
    "CELL",
    "CHECK_STEP",
    "GEOMETRIC",
    "PLANNERS",
    "DoubleIntegrator",
    "GeometricPath",
    "PeerPath",
    "Roadmap",
    "disc_validity",
    "free_space",
    "least_gap",
    "solve",
    "solve_geometric",
]

PLANNERS = ("RRT", "EST", "KPIECE1")
"""The control planners that ``ompl==2.0.1``'s Python bindings construct (``SST`` and
``PDST`` are bound without a constructor; the Syclop planners need a decomposition)."""

PROPAGATION_STEP = 0.1
"""OMPL's propagation step [s]; a control lasts 1 to ``MAX_CONTROL_STEPS`` steps."""
MAX_CONTROL_STEPS = 10
GOAL_THRESHOLD = 0.3
"""Distance in (x, y, vx, vy) [m, m/s] from the goal at rest that ends a search."""
CELL = 0.25
"""KPIECE1's and EST's projection cell [m] on (x, y). Their first-solution time depends
strongly on it: on the paper map both time out at 30 s with the cells OMPL infers (7 cm), and
KPIECE1 takes about 36 s with 1 m cells, 1.5 s with 2 m ones and 0.5 s with 0.25 m ones."""
GEOMETRIC = ("RRTConnect", "PRM")
"""The geometric planners compared on library queries."""
CHECK_STEP = 0.02
"""The spacing [m] of the states a geometric planner checks along a motion (OMPL's default,
1 % of the space's extent, is 14-22 cm on the bundled maps)."""
_CHORD_MARGIN = 1e-3
"""Grows the robot's disc [m] to cover the chords of shapely's buffered circles."""


@dataclass(frozen=True)
class DoubleIntegrator:
    """Bounds of the ballbot as a double integrator: ``|a| <= accel`` [m/s^2], ``|v| <= speed``
    [m/s]."""

    accel: float
    speed: float

    @classmethod
    def of_robot(cls, robot: RobotParams, speed: float) -> DoubleIntegrator:
        """The acceleration the robot's lean limit allows in steady lean (Eq. 12-13)."""
        lean_per_accel = ShapePlanner(Ballbot(robot)).k_hat() / robot.ball_radius
        return cls(robot.lean_limit / float(np.linalg.norm(lean_per_accel, 2)), speed)


def free_space(world: Map, radius: float) -> shapely.Geometry:
    """Where the centre of a disc of ``radius`` [m] is clear of the static obstacles and inside
    the bounds (prepared for fast point queries)."""
    grown = [o.core.buffer(o.inflation + radius, quad_segs=32) for o in world.static_obstacles]
    free = shapely.box(*world.bounds).buffer(-radius, join_style="mitre")
    if grown:
        free = free.difference(shapely.union_all(grown))
    shapely.prepare(free)
    return free


def disc_validity(world: Map, radius: float) -> Callable[[float, float], bool]:
    """Whether the robot's disc of ``radius`` [m] centred at (x, y) is clear of the static
    obstacles and inside the bounds: on :func:`free_space` for a polygon map; on an occupancy
    grid (whose cells are no named obstacles), by its obstacle field's distance, a lower
    bound of the true one (a disc it calls clear is)."""
    if world.occupancy is None:
        free = free_space(world, radius + _CHORD_MARGIN)
        return lambda x, y: bool(shapely.contains_xy(free, x, y))
    field, point = world.field, np.empty((1, 2))

    def valid(x: float, y: float) -> bool:
        point[0, 0], point[0, 1] = x, y
        return bool(field.distance(point)[0] >= radius)

    return valid


def least_gap(world: Map, points: np.ndarray, radius: float, step: float = 0.01) -> float:
    """The least gap [m] between the disc of ``radius`` and the map's obstacles or bounds
    (its obstacle field) along the polyline ``points`` (n, 2), sampled every ``step`` [m];
    negative where they overlap."""
    a, b = points[:-1], points[1:]
    count = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / step).astype(int), 1)
    s = [np.arange(n) / n for n in count]
    along = np.concatenate([p + t[:, None] * (q - p) for p, q, t in zip(a, b, s, strict=True)])
    return float(world.field.distance(np.vstack([along, points[-1:]])).min() - radius)


@dataclass(frozen=True)
class PeerPath:
    """One OMPL search: its planner and seed, the time it took [s], whether it found an exact
    solution, and the solution as the double integrator's piecewise-constant controls:
    ``states`` (n+1, 4) at the control switches, ``accel`` (n, 2) [m/s^2], ``durations`` (n,)
    [s] (empty without a solution)."""

    planner: str
    seed: int
    time: float
    solved: bool
    states: np.ndarray
    accel: np.ndarray
    durations: np.ndarray

    @property
    def duration(self) -> float:
        """The motion's duration [s]."""
        return float(self.durations.sum())

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact positions and velocities (nt, 2) at times ``t`` (nt,), clipped to the path:
        at rest before it starts, at its final state after it ends."""
        t = np.clip(np.asarray(t, float), 0.0, self.duration)
        starts = np.concatenate([[0.0], np.cumsum(self.durations)[:-1]])
        i = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
        tau = (t - starts[i])[:, None]
        p0, v0, a = self.states[i, :2], self.states[i, 2:], self.accel[i]
        return p0 + v0 * tau + 0.5 * a * tau**2, v0 + a * tau


def _space(world: Map, model: DoubleIntegrator, cell: float) -> ob.RealVectorStateSpace:
    space = ob.RealVectorStateSpace(4)
    bounds = ob.RealVectorBounds(4)
    xmin, ymin, xmax, ymax = world.bounds
    limits = ((xmin, xmax), (ymin, ymax), (-model.speed, model.speed), (-model.speed, model.speed))
    for i, (lo, hi) in enumerate(limits):
        bounds.setLow(i, float(lo))
        bounds.setHigh(i, float(hi))
    space.setBounds(bounds)
    space.registerDefaultProjection(
        ob.RealVectorOrthogonalProjectionEvaluator(space, [cell, cell], [0, 1])
    )
    return space


def _setup(world: Map, radius: float, model: DoubleIntegrator, cell: float) -> oc.SimpleSetup:
    space = _space(world, model, cell)
    controls = oc.RealVectorControlSpace(space, 2)
    cbounds = ob.RealVectorBounds(2)
    # Polar controls: magnitude and direction, so that |a| <= accel exactly.
    cbounds.setLow(0, 0.0)
    cbounds.setHigh(0, model.accel)
    cbounds.setLow(1, -math.pi)
    cbounds.setHigh(1, math.pi)
    controls.setBounds(cbounds)
    ss = oc.SimpleSetup(controls)
    clear = disc_validity(world, radius)
    vmax2 = model.speed**2

    def valid(s: ob.State) -> bool:
        return bool(s[2] * s[2] + s[3] * s[3] <= vmax2 and clear(s[0], s[1]))

    def propagate(s: ob.State, u: oc.Control, dt: float, out: ob.State) -> None:
        ax, ay = u[0] * math.cos(u[1]), u[0] * math.sin(u[1])
        out[0] = s[0] + s[2] * dt + 0.5 * ax * dt * dt
        out[1] = s[1] + s[3] * dt + 0.5 * ay * dt * dt
        out[2] = s[2] + ax * dt
        out[3] = s[3] + ay * dt

    ss.setStateValidityChecker(valid)
    ss.setStatePropagator(propagate)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(PROPAGATION_STEP)
    si.setMinMaxControlDuration(1, MAX_CONTROL_STEPS)
    start, goal = space.allocState(), space.allocState()
    for i, v in enumerate(world.start_state):
        start[i] = float(v)
    for i, v in enumerate((*world.goal_position, 0.0, 0.0)):
        goal[i] = float(v)
    ss.setStartAndGoalStates(start, goal, GOAL_THRESHOLD)
    return ss


def first_solution(
    planner: ob.Planner, pdef: ob.ProblemDefinition, time_limit: float
) -> tuple[float, bool]:
    """Run ``planner`` until its first exact solution of ``pdef`` or ``time_limit`` [s]: the
    seconds it took and whether it found one."""
    stop = ob.plannerOrTerminationCondition(
        ob.timedPlannerTerminationCondition(time_limit),
        ob.exactSolnPlannerTerminationCondition(pdef),
    )
    began = time.perf_counter()
    planner.solve(stop)
    return time.perf_counter() - began, bool(pdef.hasExactSolution())


def solve(
    world: Map,
    radius: float,
    model: DoubleIntegrator,
    planner: str,
    seed: int,
    time_limit: float,
    *,
    cell: float = CELL,
) -> PeerPath:
    """Search with OMPL's control planner ``planner`` (seeded) until its first exact solution
    or ``time_limit`` [s]; the time counts the search alone (not the set-up). ``cell`` [m]:
    the projection grid of KPIECE1 and EST."""
    if seed < 1:
        raise ValueError(f"OMPL seeds start at 1 (it ignores 0), got {seed}")
    ou.setLogLevel(ou.LOG_NONE)
    # OMPL warns that reseeding after the first draw is not deterministic; it is for the
    # planner and samplers allocated afterwards, which is all a search uses (checked: the
    # same seed gives the same path in one process).
    ou.RNG.setSeed(int(seed))
    ss = _setup(world, radius, model, cell)
    si = ss.getSpaceInformation()
    search = getattr(oc, planner)(si)
    ss.setPlanner(search)
    ss.setup()
    pdef = ss.getProblemDefinition()
    elapsed, solved = first_solution(search, pdef, time_limit)
    if not solved:
        empty = np.zeros((0, 2))
        return PeerPath(planner, seed, elapsed, False, np.zeros((0, 4)), empty, np.zeros(0))
    path = ss.getSolutionPath()
    states = np.array([[s[i] for i in range(4)] for s in path.getStates()])
    polar = np.array([[u[0], u[1]] for u in path.getControls()])
    accel = polar[:, :1] * np.stack([np.cos(polar[:, 1]), np.sin(polar[:, 1])], axis=1)
    durations = np.asarray(path.getControlDurations(), float)
    return PeerPath(planner, seed, elapsed, True, states, accel, durations)


# --- geometric planners ---------------------------------------------------------------------


@dataclass(frozen=True)
class GeometricPath:
    """One geometric search: its planner and seed, the time it took [s], whether it found an
    exact solution, and the solution's waypoints (n, 2) (empty without one)."""

    planner: str
    seed: int
    time: float
    solved: bool
    points: np.ndarray


class _Plane:
    """``RealVector(2)`` over the map's bounds, with the disc's validity and motions checked
    every :data:`CHECK_STEP`."""

    def __init__(self, world: Map, radius: float) -> None:
        self.space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        xmin, ymin, xmax, ymax = world.bounds
        for i, (lo, hi) in enumerate(((xmin, xmax), (ymin, ymax))):
            bounds.setLow(i, float(lo))
            bounds.setHigh(i, float(hi))
        self.space.setBounds(bounds)
        self.si = ob.SpaceInformation(self.space)
        clear = disc_validity(world, radius)
        self._valid = lambda s: clear(s[0], s[1])
        self.si.setStateValidityChecker(self._valid)
        self.si.setStateValidityCheckingResolution(CHECK_STEP / self.space.getMaximumExtent())
        self.si.setup()

    def problem(self, start, goal, tolerance: float) -> ob.ProblemDefinition:
        """The query from ``start`` to ``goal`` (x, y), solved within ``tolerance`` [m]."""
        a, b = self.space.allocState(), self.space.allocState()
        a[0], a[1] = float(start[0]), float(start[1])
        b[0], b[1] = float(goal[0]), float(goal[1])
        pdef = ob.ProblemDefinition(self.si)
        pdef.setStartAndGoalStates(a, b, float(tolerance))
        return pdef


def _search(
    planner: ob.Planner, pdef: ob.ProblemDefinition, time_limit: float, seed: int
) -> GeometricPath:
    """Run ``planner`` on ``pdef`` until its first exact solution or ``time_limit`` [s]."""
    elapsed, solved = first_solution(planner, pdef, time_limit)
    name = planner.getName()
    if not solved:
        return GeometricPath(name, seed, elapsed, False, np.zeros((0, 2)))
    states = pdef.getSolutionPath().getStates()
    return GeometricPath(name, seed, elapsed, True, np.array([[s[0], s[1]] for s in states]))


def solve_geometric(
    world: Map, radius: float, planner: str, seed: int, time_limit: float
) -> GeometricPath:
    """Search with OMPL's geometric planner ``planner`` (seeded, a new planner) from the map's
    start to its goal (within its tolerance) until its first exact solution or ``time_limit``
    [s]; the time counts the search alone."""
    if seed < 1:
        raise ValueError(f"OMPL seeds start at 1 (it ignores 0), got {seed}")
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed))
    plane = _Plane(world, radius)
    search = getattr(og, planner)(plane.si)
    pdef = plane.problem(world.start_position, world.goal_position, world.goal_tolerance)
    search.setProblemDefinition(pdef)
    search.setup()
    return _search(search, pdef, time_limit, seed)


class Roadmap:
    """PRM as a multi-query planner: its roadmap grown for ``grow`` [s] once (seeded), then
    asked query after query; each query's start and goal stay in the roadmap."""

    def __init__(self, world: Map, radius: float, seed: int, grow: float) -> None:
        if seed < 1:
            raise ValueError(f"OMPL seeds start at 1 (it ignores 0), got {seed}")
        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(int(seed))
        self.world, self.seed = world, seed
        self._plane = _Plane(world, radius)
        self.prm = og.PRM(self._plane.si)
        # PRM completes its set-up only with a problem; growing the roadmap does not read it.
        centre = np.reshape(world.bounds, (2, 2)).mean(axis=0)
        self.prm.setProblemDefinition(self._plane.problem(centre, centre, world.goal_tolerance))
        self.prm.setup()
        began = time.perf_counter()
        self.prm.growRoadmap(float(grow))
        self.built = time.perf_counter() - began
        self.milestones = int(self.prm.milestoneCount())

    def query(self, start, goal, time_limit: float) -> GeometricPath:
        """From ``start`` to ``goal`` (x, y) within the map's goal tolerance, until the first
        exact solution or ``time_limit`` [s]: the time counts connecting the query to the
        roadmap and the search (and any growing of the roadmap it needs)."""
        pdef = self._plane.problem(start, goal, self.world.goal_tolerance)
        self.prm.setProblemDefinition(pdef)
        return _search(self.prm, pdef, time_limit, self.seed)
