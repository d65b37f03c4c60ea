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
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import networkx as nx
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ballbotnav.geometry.domains import (
    Domain,
    DomainArrays,
    goal_set_corners,
    inside_local,
    to_local,
)
from ballbotnav.geometry.world import Map

__all__ = ["Screening", "candidate_pairs", "prepares", "prepares_graph", "screen_domains"]

logger = logging.getLogger(__name__)

_CHUNK = 1 << 15
"""Candidate pairs tested at once (16 corners x 4 values x 8 bytes each: ~16 MB a chunk)."""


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
    check = world.field.check_footprints(arrays.footprints(outer=True), robot_radius)
    clearance = check.gap - robot_radius
    screened = [
        Screening(
            id=arrays.ids[k],
            collides=check.touches[k],
            in_bounds=bool(check.in_bounds[k]),
            clearance=float(clearance[k]) if np.isfinite(clearance[k]) else None,
        )
        for k in range(len(arrays))
    ]
    logger.info(
        "collision filtering: %d of %d domains removed",
        sum(s.removed for s in screened),
        len(screened),
    )
    return screened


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


def _spatial_order(positions: NDArray[np.float64], cell: float) -> NDArray[np.intp]:
    """An order of the points that visits them cell by cell (row by row of cells)."""
    cells = np.floor((positions - positions.min(axis=0)) / cell)
    return np.lexsort((cells[:, 0], cells[:, 1]))


def _prepares_pairs(
    arrays: DomainArrays, i: NDArray[np.intp], j: NDArray[np.intp]
) -> NDArray[np.bool_]:
    """``G(i) ⊂ D(j)`` for each candidate pair, batched over pairs."""
    result = np.zeros(len(i), dtype=bool)
    for start in range(0, len(i), _CHUNK):
        ii, jj = i[start : start + _CHUNK], j[start : start + _CHUNK]
        frame = (arrays.goal_position[jj], arrays.goal_velocity[jj], arrays.heading[jj])
        # The box centre (i's tip state) must be inside; it is cheap and rejects most pairs.
        tips = np.concatenate([arrays.goal_position[ii], arrays.goal_velocity[ii]], axis=-1)
        ok = inside_local(to_local(tips, *frame), arrays.semi_axes[jj], arrays.cone_length[jj])
        ii, jj = ii[ok], jj[ok]
        corners = goal_set_corners(
            arrays.goal_position[ii],
            arrays.goal_velocity[ii],
            arrays.heading[ii],
            arrays.goal_set[ii],
        )
        local = to_local(
            corners,
            arrays.goal_position[jj][:, None, :],
            arrays.goal_velocity[jj][:, None, :],
            arrays.heading[jj][:, None],
        )
        inside = inside_local(
            local, arrays.semi_axes[jj][:, None, :], arrays.cone_length[jj][:, None]
        ).all(axis=1)
        result[start + np.flatnonzero(ok)[inside]] = True
    return result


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
    distance between the goal positions. Candidate pairs come from a KD-tree over the goal
    positions, so the graph is built without comparing all pairs.
    """
    arrays = DomainArrays.from_domains(list(domains))
    if len(arrays) < 2:
        i = j = np.empty(0, dtype=np.intp)
        pairs = 0
    else:
        # Working in an order that visits the goals cell by cell keeps the domains of a
        # candidate pair close in memory; with 10^5 policies the batched tests run faster.
        order = _spatial_order(arrays.goal_position, float(arrays.reach().max()))
        near = arrays.take(order)
        i, j = _candidate_pairs(near)
        linked = _prepares_pairs(near, i, j)
        pairs = len(linked)
        i, j = _sorted_pairs(order[i[linked]], order[j[linked]], len(arrays))
    weight = np.linalg.norm(arrays.goal_position[i] - arrays.goal_position[j], axis=1)
    ids = arrays.ids
    graph = nx.DiGraph()
    with _collector_paused():
        graph.add_nodes_from(
            (d.id, {"kind": d.kind, "position": (float(p[0]), float(p[1]))})
            for d, p in zip(domains, arrays.goal_position.tolist(), strict=True)
        )
        graph.add_weighted_edges_from(
            zip(
                [ids[k] for k in i.tolist()],
                [ids[k] for k in j.tolist()],
                weight.tolist(),
                strict=True,
            )
        )
    logger.info(
        "prepares graph: %d nodes, %d edges (%d candidate pairs)",
        graph.number_of_nodes(),
        graph.number_of_edges(),
        pairs,
    )
    return graph
