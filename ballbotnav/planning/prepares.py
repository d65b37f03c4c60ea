"""Collision filtering of policy domains and the prepares graph (paper Sec. IV-A, IV-D, V).

A domain is removed when its outer footprint (the projection of D'), grown by the robot's
radius, touches a static obstacle or leaves the workspace bounds, as the map's obstacle field
(:mod:`ballbotnav.geometry.obstacle_field`) says; a moving obstacle passes: it blocks domains
for a while during execution (:mod:`ballbotnav.execution.replanning`). On the kept domains,
policy i *prepares* policy j (``Φi ⪰ Φj``) when its goal set lies in j's inner domain,
``G(Φi) ⊂ D(Φj)``; since D is convex and G a box, that holds exactly when the 16 corners of G
lie in D. Both steps use spatial indexes (the field's, a KD-tree over the goal
positions), so their cost grows about linearly with the number of policies.
"""

from __future__ import annotations

import gc
import logging
import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ballbotnav.geometry.domains import (
    Domain,
    DomainArrays,
    inside_kernel,
)
from ballbotnav.geometry.obstacle_field import FootprintCheck
from ballbotnav.geometry.world import Map

if TYPE_CHECKING:
    import networkx as nx

__all__ = [
    "Links",
    "Screening",
    "candidate_pairs",
    "links_graph",
    "prepares",
    "prepares_graph",
    "prepares_links",
    "removed_mask",
    "screen_arrays",
    "screen_domains",
    "screening_row",
    "screenings",
]

logger = logging.getLogger(__name__)

_MAX_CELLS = 1 << 30
"""Cells along each side of the grid that hashes the goals, at most (the keys fit int64)."""


@dataclass(frozen=True)
class Screening:
    """The collision check of one domain's outer footprint against the map.

    Attributes
    ----------
    id : str
        The policy's id.
    collides : tuple of str
        Ids of the static obstacles the grown outer footprint touches, in map order.
    in_bounds : bool
        Whether the grown outer footprint lies inside the workspace bounds.
    clearance : float or None
        Distance from the outer footprint to the nearest static obstacle or wall (the
        bounds) minus the robot radius [m]: the gap the robot's disc keeps anywhere in D'.
        Negative (at most by the radius) when it collides; for a domain that leaves the
        bounds, minus its overshoot (how far the grown footprint reaches beyond them). None
        when nothing bounds the domain (no walls, no obstacles).
    """

    id: str
    collides: tuple[str, ...]
    in_bounds: bool
    clearance: float | None

    @property
    def removed(self) -> bool:
        """Whether the domain is dropped before building the prepares graph."""
        return bool(self.collides) or not self.in_bounds


def screen_domains(domains: Sequence[Domain], world: Map, robot_radius: float) -> list[Screening]:
    """Check every domain's outer footprint, grown by ``robot_radius``, against ``world``'s
    obstacle field: its walls and its static obstacles (moving ones never remove a domain).

    The footprints are polygons that contain the exact projection of D' (see
    :func:`~ballbotnav.geometry.domains.footprint_coords`), so the test is conservative.

    Returns
    -------
    list of Screening
        One per domain, in the order given.
    """
    arrays = DomainArrays.from_domains(list(domains))
    return screenings(arrays.ids, screen_arrays(arrays, world, robot_radius), robot_radius)


def screen_arrays(arrays: DomainArrays, world: Map, robot_radius: float) -> FootprintCheck:
    """:func:`screen_domains` on domains given as arrays: the field's
    :class:`~ballbotnav.geometry.obstacle_field.FootprintCheck` of their outer footprints
    (a domain is removed when it touches something or leaves the bounds)."""
    check = world.field.check_footprints(arrays.footprints(outer=True), robot_radius)
    logger.info(
        "collision filtering: %d of %d domains removed",
        int(removed_mask(check).sum()),
        len(arrays),
    )
    return check


def removed_mask(check: FootprintCheck) -> NDArray[np.bool_]:
    """Which footprints a :class:`FootprintCheck` removes (:attr:`Screening.removed`)."""
    touches = np.fromiter(map(bool, check.touches), dtype=bool, count=len(check.touches))
    return touches | ~np.asarray(check.in_bounds, dtype=bool)


def screening_row(pid: str, check: FootprintCheck, k: int, robot_radius: float) -> Screening:
    """The :class:`Screening` of row ``k`` of a :class:`FootprintCheck`."""
    clearance = float(check.gap[k]) - robot_radius
    return Screening(
        id=pid,
        collides=check.touches[k],
        in_bounds=bool(check.in_bounds[k]),
        clearance=clearance if math.isfinite(clearance) else None,
    )


def screenings(ids: Sequence[str], check: FootprintCheck, robot_radius: float) -> list[Screening]:
    """The :class:`Screening` of every row of a :class:`FootprintCheck`, in order."""
    return [screening_row(pid, check, k, robot_radius) for k, pid in enumerate(ids)]


def prepares(first: Domain, second: Domain) -> bool:
    """Whether ``first`` prepares ``second``: ``G(first) ⊂ D(second)`` (Sec. IV-A)."""
    return bool(np.all(second.contains(first.goal_set_corners())))


def candidate_pairs(domains: Sequence[Domain]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Index pairs (i, j) into ``domains`` whose goal set of i can reach D(j), sorted."""
    if len(domains) < 2:
        return np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp)
    return _candidate_pairs(DomainArrays.from_domains(list(domains)))


def _candidate_pairs(arrays: DomainArrays) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Pairs (i, j), i != j, whose goal-set corners can reach j's inner domain.

    A corner of G(i) lies within ``sqrt(2) eps_p`` of i's goal; every position of D(j) lies
    within :meth:`DomainArrays.reach` of j's tip. A KD-tree over the goals gives the pairs
    within the largest such radius (in C), which are then cut to each j's own radius.
    Sorted by (i, j).
    """
    from scipy.spatial import cKDTree  # a diagnosis's: not on the way of every plan

    positions = arrays.goal_position
    radius = arrays.reach() + np.sqrt(2.0) * float(arrays.goal_set[:, 0].max())
    pairs = cKDTree(positions).query_pairs(float(radius.max()), output_type="ndarray")
    i = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.intp)
    j = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.intp)
    near = np.linalg.norm(positions[i] - positions[j], axis=1) <= radius[j]
    i, j = i[near], j[near]
    return _sorted_pairs(i, j, len(arrays))


def _sorted_pairs(
    i: NDArray[np.intp], j: NDArray[np.intp], n: int
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    order = np.argsort(i.astype(np.int64) * n + j, kind="stable")
    return i[order], j[order]


@njit(cache=True, inline="always")
def _in_frame(x, y, vx, vy, d, gp, gv, cos, sin, axes, h):  # pragma: no cover - compiled
    """Whether the state ``(x, y, vx, vy)`` lies in D(d), computed as
    :func:`~ballbotnav.geometry.domains.to_local` and ``inside_local`` compute it."""
    dp0, dp1 = x - gp[d, 0], y - gp[d, 1]
    dv0, dv1 = vx - gv[d, 0], vy - gv[d, 1]
    c, s = cos[d], sin[d]
    l0 = dp0 * c + dp1 * s
    l1 = -dp0 * s + dp1 * c
    l2 = dv0 * c + dv1 * s
    l3 = -dv0 * s + dv1 * c
    a = axes[d]
    return inside_kernel(l0, l1, l2, l3, a[0], a[1], a[2], a[3], h[d])


@njit(cache=True)
def _prepares_kernel(i, j, gp, gv, cos, sin, axes, h, eps):  # pragma: no cover - compiled
    """``G(i) ⊂ D(j)``: the tip state of i in D(j) (cheap, and it rejects most pairs), then
    the 16 corners of G(i), each as :func:`~ballbotnav.geometry.domains.goal_set_corners`
    computes it."""
    if not _in_frame(gp[i, 0], gp[i, 1], gv[i, 0], gv[i, 1], j, gp, gv, cos, sin, axes, h):
        return False
    ci, si = cos[i], sin[i]
    for su in (-1.0, 1.0):
        u0 = su * eps[i, 0]
        for sw in (-1.0, 1.0):
            u1 = sw * eps[i, 0]
            x = gp[i, 0] + u0 * ci - u1 * si
            y = gp[i, 1] + u0 * si + u1 * ci
            for svu in (-1.0, 1.0):
                u2 = svu * eps[i, 1]
                for svw in (-1.0, 1.0):
                    u3 = svw * eps[i, 1]
                    vx = gv[i, 0] + u2 * ci - u3 * si
                    vy = gv[i, 1] + u2 * si + u3 * ci
                    if not _in_frame(x, y, vx, vy, j, gp, gv, cos, sin, axes, h):
                        return False
    return True


@njit(cache=True)
def _links_kernel(cx, cy, gp, gv, cos, sin, axes, h, eps, radius):  # pragma: no cover - compiled
    """Every pair (i, j), i != j, with ``|p_i - p_j| <= radius[j]`` (the candidates) and
    ``G(i) ⊂ D(j)``. The rows are sorted by their cell ``(cx, cy)`` on a grid whose cells
    are at least the largest radius wide: each j looks at the goals in its cell and the
    eight around it. Returns the linked i, j and the number of candidates."""
    n = gp.shape[0]
    rows = cy.max() + 2
    key = cx * rows + cy
    out_i = np.empty(1024, dtype=np.int64)
    out_j = np.empty(1024, dtype=np.int64)
    found = 0
    candidates = 0
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    for j in range(n):
        if j == 0 or key[j] != key[j - 1]:
            # The three cells of each neighbouring column lie next to each other.
            for dx in range(3):
                column = (cx[j] + dx - 1) * rows
                lo[dx] = np.searchsorted(key, column + cy[j] - 1)
                hi[dx] = np.searchsorted(key, column + cy[j] + 1, side="right")
        for dx in range(3):
            for i in range(lo[dx], hi[dx]):
                if i == j:
                    continue
                ex, ey = gp[i, 0] - gp[j, 0], gp[i, 1] - gp[j, 1]
                if not np.sqrt(ex * ex + ey * ey) <= radius[j]:
                    continue
                candidates += 1
                if not _prepares_kernel(i, j, gp, gv, cos, sin, axes, h, eps):
                    continue
                if found == len(out_i):
                    out_i = np.concatenate((out_i, np.empty_like(out_i)))
                    out_j = np.concatenate((out_j, np.empty_like(out_j)))
                out_i[found], out_j[found] = i, j
                found += 1
    return out_i[:found], out_j[:found], candidates


@dataclass(frozen=True, eq=False)
class Links:
    """The prepares links of domains given as :class:`DomainArrays`: ``source[k]`` prepares
    ``target[k]`` (row indices), sorted by (source, target); ``weight[k]`` is the distance
    between their goals [m]; ``candidates`` counts the pairs near enough to be tested."""

    source: NDArray[np.intp]
    target: NDArray[np.intp]
    weight: NDArray[np.float64]
    candidates: int


def prepares_links(arrays: DomainArrays) -> Links:
    """Every prepares link among the rows of ``arrays`` (Sec. IV-A), in compiled code.

    A corner of G(i) lies within ``sqrt(2) eps_p`` of i's goal and every position of D(j)
    within :meth:`DomainArrays.reach` of j's tip, so only goals that near are tested, found
    through a grid of cells as large as the largest such radius; each test is the tip state
    of i in D(j), then the 16 corners of G(i), computed as :func:`prepares` computes them.
    """
    n = len(arrays)
    if n < 2:
        empty = np.empty(0, dtype=np.intp)
        return Links(empty, empty, np.empty(0), 0)
    positions = arrays.goal_position
    radius = arrays.reach() + np.sqrt(2.0) * float(arrays.goal_set[:, 0].max())
    low = positions.min(axis=0)
    cell = max(float(radius.max()), float(np.max(positions.max(axis=0) - low)) / _MAX_CELLS)
    cells = np.floor((positions - low) / max(cell, 1e-300)).astype(np.int64) + 1
    # Rows sorted cell by cell: the goals a pair's test reads lie close in memory.
    order = np.lexsort((cells[:, 1], cells[:, 0]))
    heading = arrays.heading[order]
    i, j, candidates = _links_kernel(
        *(np.ascontiguousarray(c) for c in cells[order].T),
        *(np.ascontiguousarray(a[order], dtype=float) for a in (positions, arrays.goal_velocity)),
        np.cos(heading),
        np.sin(heading),
        *(
            np.ascontiguousarray(a[order], dtype=float)
            for a in (arrays.semi_axes, arrays.cone_length, arrays.goal_set, radius)
        ),
    )
    i, j = _sorted_pairs(order[i], order[j], n)
    weight = np.linalg.norm(positions[i] - positions[j], axis=1)
    return Links(i, j, weight, int(candidates))


@contextmanager
def _collector_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while filling a graph.

    Inserting 10^5 nodes allocates as many dicts, which sets off full collections that
    rescan every object alive (the loaded policies among them): a third of the build time
    at that size, and growing with it. The graph's dicts form no cycles, so nothing is lost.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def prepares_graph(domains: Sequence[Domain]) -> nx.DiGraph:
    """The prepares graph of ``domains`` (Sec. IV-D, Fig. 4b).

    Nodes are the policy ids, in the order given, with attributes ``kind`` and ``position``
    (the goal position). An edge i → j means i prepares j; its ``weight`` is the Euclidean
    distance between the goal positions. Edges are inserted by (i, j) in the order given
    (:func:`prepares_links`), so a search that breaks ties by adjacency order is reproducible.
    """
    arrays = DomainArrays.from_domains(list(domains))
    links = prepares_links(arrays)
    graph = links_graph(arrays.ids, [d.kind for d in domains], arrays.goal_position, links)
    logger.info(
        "prepares graph: %d nodes, %d edges (%d candidate pairs)",
        graph.number_of_nodes(),
        graph.number_of_edges(),
        links.candidates,
    )
    return graph


def links_graph(
    ids: Sequence[str], kinds: Sequence[str], positions: NDArray[np.float64], links: Links
) -> nx.DiGraph:
    """The networkx graph of :func:`prepares_graph` from the rows' ids, kinds, goal positions
    and their :class:`Links`."""
    import networkx as nx  # a plan makes its graph only when asked for it

    graph = nx.DiGraph()
    with _collector_paused():
        graph.add_nodes_from(
            (pid, {"kind": kind, "position": (p[0], p[1])})
            for pid, kind, p in zip(ids, kinds, positions.tolist(), strict=True)
        )
        graph.add_weighted_edges_from(
            zip(
                [ids[k] for k in links.source.tolist()],
                [ids[k] for k in links.target.tolist()],
                links.weight.tolist(),
                strict=True,
            )
        )
    return graph
