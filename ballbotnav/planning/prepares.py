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
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ballbotnav.geometry.domains import Domain, DomainArrays
from ballbotnav.geometry.obstacle_field import FootprintCheck
from ballbotnav.geometry.world import Map
from ballbotnav.planning.store import ResultStore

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
    "screened_links",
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
    from ballbotnav.planning.prepares_kernels import links_kernel

    i, j, candidates = links_kernel(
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
    return Links(i, j, _weights(positions, i, j), int(candidates))


_SCREENED = "screened-links"
"""The kind of result :func:`screened_links` keeps in a store."""

_EXTENDED = "screened-links-extension"
"""The kind of result :func:`screened_links` keeps for the rows beyond a ``base``."""

Screened = tuple[FootprintCheck, NDArray[np.intp], Links]
"""A screening, the rows it keeps and the prepares links among them."""


def screened_links(
    arrays: DomainArrays,
    world: Map,
    robot_radius: float,
    store: ResultStore | None = None,
    base: int | None = None,
) -> Screened:
    """The collision screening of ``arrays`` on ``world`` (:func:`screen_arrays`), the rows it
    keeps and the prepares links among them (:func:`prepares_links`, rows of the kept ones).

    With a ``store`` they are read from it when it holds them for these domains' numbers,
    this field (:attr:`~ballbotnav.geometry.obstacle_field.ObstacleField.digest`) and this
    radius, and written to it otherwise: a policy library is screened and linked once, and
    every later query reads the result (no compiled code to load). An entry that does not
    fit the domains is recomputed.

    With ``base``, the first ``base`` rows are a set of their own (a library, before the
    policies that link a query to it): their result is read (or made and kept) as that set's,
    and only the rest's screening and the links that involve the rest are kept, in an entry
    of their own. Every query on a library so adds an entry the size of its links, not of the
    library. The result is the same as without ``base``, to the bit.
    """
    n = len(arrays)
    if store is None or base is None or not 0 < base < n:
        return _whole(arrays, world, robot_radius, store)
    first = arrays.take(np.arange(base))
    check_b, kept_b, links_b = _whole(first, world, robot_radius, store)
    rest = arrays.take(np.arange(base, n))
    fields = {
        "first": first.digest,
        "rest": rest.digest,
        "field": world.field.digest,
        "radius": robot_radius,
    }
    key = store.key(_EXTENDED, fields)
    found = _extended(store.get(key), (check_b, kept_b, links_b), arrays, base)
    if found is not None:
        logger.info("collision filtering and prepares graph: read from the cache")
        return found
    check_r = screen_arrays(rest, world, robot_radius)
    check, kept = _joined(check_b, check_r, kept_b, base)
    links = prepares_links(arrays.take(kept))
    new = _involving(links.source, links.target, len(kept_b))
    extension = Links(links.source[new], links.target[new], links.weight[new], links.candidates)
    store.put(key, _to_result(check_r, extension))
    return check, kept, links


def _extended(result: Any, first: Screened, arrays: DomainArrays, base: int) -> Screened | None:
    """The screening and links of all of ``arrays`` from those of its first ``base`` rows
    (``first``) and the entry :func:`screened_links` kept for the rest (``result``); None
    when that entry does not fit (absent, for other rows, or with a link it should not hold)."""
    found = _parse(result)
    if found is None:
        return None
    check_r, source, target, candidates = found
    check_b, kept_b, links_b = first
    if len(check_r.gap) != len(arrays) - base:
        return None
    check, kept = _joined(check_b, check_r, kept_b, base)
    if not (_involving(source, target, len(kept_b)).all() and _within(source, target, len(kept))):
        return None
    i = np.concatenate([links_b.source, source])
    j = np.concatenate([links_b.target, target])
    i, j = _sorted_pairs(i, j, len(kept))
    return check, kept, Links(i, j, _weights(arrays.goal_position[kept], i, j), candidates)


def _involving(source: NDArray[np.intp], target: NDArray[np.intp], first: int) -> NDArray[np.bool_]:
    """Which links touch a row from ``first`` on (the rows beyond a base)."""
    return (source >= first) | (target >= first)


def _within(source: NDArray[np.intp], target: NDArray[np.intp], count: int) -> bool:
    """Whether every link joins two of ``count`` rows."""
    return bool(((source >= 0) & (source < count) & (target >= 0) & (target < count)).all())


def _whole(
    arrays: DomainArrays, world: Map, robot_radius: float, store: ResultStore | None
) -> Screened:
    """:func:`screened_links` of all of ``arrays`` as one set."""
    key = None
    if store is not None:
        fields = {"domains": arrays.digest, "field": world.field.digest, "radius": robot_radius}
        key = store.key(_SCREENED, fields)
        found = _from_result(store.get(key), arrays)
        if found is not None:
            logger.info("collision filtering and prepares graph: read from the cache")
            return found
    check = screen_arrays(arrays, world, robot_radius)
    kept = np.flatnonzero(~removed_mask(check))
    links = prepares_links(arrays.take(kept))
    if store is not None and key is not None:
        store.put(key, _to_result(check, links))
    return check, kept, links


def _joined(
    first: FootprintCheck, rest: FootprintCheck, kept_first: NDArray[np.intp], base: int
) -> tuple[FootprintCheck, NDArray[np.intp]]:
    """The screening of ``base`` rows then the rest's, and the rows it keeps."""
    check = FootprintCheck(
        first.touches + rest.touches,
        np.concatenate([first.gap, rest.gap]),
        np.concatenate([first.in_bounds, rest.in_bounds]),
    )
    kept_rest = np.flatnonzero(~removed_mask(rest)) + base
    return check, np.concatenate([kept_first, kept_rest]).astype(np.intp)


def _to_result(check: FootprintCheck, links: Links) -> dict[str, Any]:
    """The JSON-able form of a screening and its links (gaps as exact hex floats: they may
    be infinite; weights are recomputed from the goals)."""
    return {
        "touches": [list(t) for t in check.touches],
        "gap": [float(g).hex() for g in check.gap.tolist()],
        "in_bounds": [bool(b) for b in check.in_bounds.tolist()],
        "source": links.source.tolist(),
        "target": links.target.tolist(),
        "candidates": links.candidates,
    }


def _parse(
    result: Any,
) -> tuple[FootprintCheck, NDArray[np.intp], NDArray[np.intp], int] | None:
    """The screening, link rows and candidate count :func:`_to_result` stored; None when
    ``result`` is not of that form."""
    try:
        touches = tuple(tuple(str(name) for name in t) for t in result["touches"])
        gap = np.array([float.fromhex(g) for g in result["gap"]], dtype=float)
        in_bounds = np.array([b is True for b in result["in_bounds"]], dtype=bool)
        source = np.array(result["source"], dtype=np.intp)
        target = np.array(result["target"], dtype=np.intp)
        candidates = int(result["candidates"])
    except (KeyError, TypeError, ValueError, OverflowError):
        return None
    if not len(touches) == len(gap) == len(in_bounds):
        return None
    if source.ndim != 1 or source.shape != target.shape:
        return None
    return FootprintCheck(touches, gap, in_bounds), source, target, candidates


def _from_result(result: Any, arrays: DomainArrays) -> Screened | None:
    """The screening, kept rows and links :func:`_to_result` stored for ``arrays``; None when
    ``result`` is not one for ``len(arrays)`` domains (absent, or written by something else)."""
    found = _parse(result)
    if found is None:
        return None
    check, source, target, candidates = found
    if len(check.gap) != len(arrays):
        return None
    kept = np.flatnonzero(~removed_mask(check))
    if not _within(source, target, len(kept)):
        return None
    positions = arrays.goal_position[kept]
    links = Links(source, target, _weights(positions, source, target), candidates)
    return check, kept, links


def _weights(
    positions: NDArray[np.float64], source: NDArray[np.intp], target: NDArray[np.intp]
) -> NDArray[np.float64]:
    """The links' weights: the distances between their goals [m]."""
    return np.linalg.norm(positions[source] - positions[target], axis=1)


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
