"""Queries on a policy library, shared by ``bench_library.py`` and ``bench_peers.py``: the
bundled maps, random start and goal pairs a placement can serve, and timed in-process queries
between the library's stations.
"""

from __future__ import annotations

import time

import numpy as np

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.errors import BallbotnavError
from ballbotnav.geometry.world import Map
from ballbotnav.io.files import data_path
from ballbotnav.io.scenario import load_world
from ballbotnav.placement.library import Library
from ballbotnav.placement.placer import DEFAULT_SPEED, need_clearance
from ballbotnav.planning.freespace import free_space
from ballbotnav.planning.library import PolicyLibrary
from ballbotnav.planning.roadmap import build_roadmap
from ballbotnav.planning.routes import ways

MAPS = ("paper", "doorway", "corridor", "uturn", "office")
"""The bundled maps a library is placed on."""
CLEAR = 0.8
"""How far [m] a random start or goal lies from every obstacle and wall, beyond the disc."""


def load_bundled(name: str) -> tuple[Map, RobotParams]:
    """The bundled map ``name`` (else the map file at that path) and its robot."""
    path = data_path("maps", f"{name}.yaml") if name in MAPS else name
    world, _, robot = load_world(path, required=False)
    return world, robot


def timed(fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` and the wall time it took [s]."""
    began = time.perf_counter()
    result = fn(*args, **kwargs)
    return result, time.perf_counter() - began


def random_points(world: Map, count: int, rng: np.random.Generator, clear: float) -> np.ndarray:
    """``count`` points whose disc clearance from every obstacle and wall is >= ``clear``."""
    x0, y0, x1, y1 = world.bounds
    found = np.empty((0, 2))
    while len(found) < count:
        points = rng.uniform([x0, y0], [x1, y1], size=(200, 2))
        keep = world.field.distance(points) >= clear
        found = np.concatenate([found, points[keep]])
    return found[:count]


def random_pairs(
    world: Map, robot: RobotParams, count: int, seed: int
) -> tuple[list[tuple[np.ndarray, np.ndarray]], int]:
    """``count`` random (start, goal) positions, each at least :data:`CLEAR` clear, that a way
    through passages the narrowest domain fits joins (``place``'s test), and how many pairs
    were drawn again because no such passage joins their two parts of the free space."""
    rng = np.random.default_rng(seed)
    radius = world.disc_radius(robot)
    roadmap = build_roadmap(free_space(world, radius))
    need = need_clearance(DEFAULT_SPEED)
    pairs: list[tuple[np.ndarray, np.ndarray]] = []
    apart = 0
    while len(pairs) < count:
        start, goal = (random_points(world, 1, rng, CLEAR + radius)[0] for _ in range(2))
        if ways(roadmap, start, goal, count=1, need=need):
            pairs.append((start, goal))
        else:
            apart += 1
    return pairs, apart


def station_rests(library: Library) -> np.ndarray:
    """Where the library's ways come to rest (its stations' stops), shape (R, 2), sorted."""
    return np.array(sorted({tuple(c[-1].domain.goal_position) for c in library.chains.values()}))


def station_queries(
    lib: PolicyLibrary, rests: np.ndarray, count: int, seed: int
) -> list[tuple[float, bool]]:
    """``count`` in-process queries from rest at one random rest point to another (each
    goal's tree built on its first use): each one's time [s] and whether it found a path."""
    rng = np.random.default_rng(seed)
    answers = []
    for _ in range(count):
        a, b = rng.choice(len(rests), size=2, replace=len(rests) < 2)
        state = np.r_[rests[a], 0.0, 0.0]
        began = time.perf_counter()
        try:
            lib.query(state, rests[b])
            found = True
        except BallbotnavError:
            found = False
        answers.append((time.perf_counter() - began, found))
    return answers
