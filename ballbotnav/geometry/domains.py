"""Ice-cream hypercone policy domains in the 4D external state space (paper Sec. IV-B, Fig. 3).

A policy's domain lives in ``(x, y, vx, vy)``, the ball's position and velocity. In the
policy's frame (rotated by its heading ψ, centred on its goal state ``(p_g, v_g)``) a state
has coordinates

.. math::

    (d_u, d_w) = R^T(\\psi)(p - p_g), \\qquad (d_{vu}, d_{vw}) = R^T(\\psi)(v - v_g),

with ``d = -d_u`` the distance behind the tip along the axis and
``c = (d_w/a_v)^2 + (d_{vu}/a_{du})^2 + (d_{vw}/a_{dv})^2``. The inner domain D is the
hypercone ``0 <= d <= h, c <= (d/h)^2`` fused with the semi-hyperellipsoid cap
``d > h, ((d - h)/a_u)^2 + c <= 1``. The outer domain D' is D scaled by ``outer_scale`` = s
about its reference point, the axis point ``d = h`` at the goal velocity: D' is the set where
D's gauge (:func:`gauge_local`) is at most s. D' therefore surrounds D everywhere, the cone
included: its own tip lies ``(s - 1) h`` ahead of D's, and at D's tip it still admits
cross-sections ``c <= (s - 1)^2``. That margin is what lets a policy converge from near its
tip (a tracking error there does not leave D'). The goal set G is the box
``|d_u|, |d_w| <= eps_p``, ``|d_vu|, |d_vw| <= eps_v``.

Every function here is vectorized: states have shape ``(..., 4)`` and results shape
``(...,)``; a single state goes through the same code path.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    import shapely

    from ballbotnav.geometry.policy_spec import PolicySpec

__all__ = [
    "DOMAIN_RECORD",
    "FOOTPRINT_SEGMENTS",
    "Domain",
    "DomainArrays",
    "footprint_coords",
    "from_local",
    "gauge_local",
    "goal_set_corners",
    "in_goal_local",
    "inside_formula",
    "inside_local",
    "outer_excess_local",
    "scale_about_reference",
    "to_local",
]

FOOTPRINT_SEGMENTS = 16
"""Edges of the polygon that circumscribes a footprint's half-ellipse."""


def _states(states: ArrayLike) -> NDArray[np.float64]:
    s = np.asarray(states, dtype=float)
    if s.ndim == 0 or s.shape[-1] != 4:
        raise ValueError(f"states must have shape (..., 4) = [x, y, vx, vy], got {s.shape}")
    return s


def to_local(
    states: ArrayLike,
    goal_position: ArrayLike,
    goal_velocity: ArrayLike,
    heading: ArrayLike,
) -> NDArray[np.float64]:
    """States in a policy's frame: ``[d_u, d_w, d_vu, d_vw]``, shape ``(..., 4)``.

    ``goal_position``, ``goal_velocity`` (``(..., 2)``) and ``heading`` (``(...)``, rad)
    broadcast against ``states`` (``(..., 4)``), so one call can transform many states into
    many frames.
    """
    s = _states(states)
    heading = np.asarray(heading, dtype=float)
    cos, sin = np.cos(heading), np.sin(heading)
    dp = s[..., 0:2] - np.asarray(goal_position, dtype=float)
    dv = s[..., 2:4] - np.asarray(goal_velocity, dtype=float)
    # R^T(psi) applied to a vector (a, b): (a cos + b sin, -a sin + b cos).
    return np.stack(
        [
            dp[..., 0] * cos + dp[..., 1] * sin,
            -dp[..., 0] * sin + dp[..., 1] * cos,
            dv[..., 0] * cos + dv[..., 1] * sin,
            -dv[..., 0] * sin + dv[..., 1] * cos,
        ],
        axis=-1,
    )


def inside_formula(
    l0: Any, l1: Any, l2: Any, l3: Any, a0: Any, a1: Any, a2: Any, a3: Any, h: Any
) -> Any:
    """Whether local states lie in the ice-cream hypercone (see :func:`inside_local`),
    elementwise: plain arithmetic and ``&``/``|``, so that numpy evaluates it on arrays
    (:func:`inside_local`) and numba compiles it for one state
    (:func:`~ballbotnav.geometry.domain_kernels.inside_kernel`): one formula for both."""
    d = -l0
    c = (l1 / a1) * (l1 / a1) + (l2 / a2) * (l2 / a2) + (l3 / a3) * (l3 / a3)
    cone = (d <= h) & (c <= (d / h) * (d / h))
    cap = (d > h) & (((d - h) / a0) * ((d - h) / a0) + c <= 1.0)
    return (d >= 0.0) & (cone | cap)


def _rows(local: ArrayLike, per_row: ArrayLike, scalar: ArrayLike | None = None) -> tuple:
    """Local states (..., 4), per-state parameters (..., m) and optional (...) broadcast
    together and flattened into rows for a compiled kernel
    (:mod:`~ballbotnav.geometry.domain_kernels`, imported when first needed: a plan read from
    the cache loads no compiler); and the result's shape."""
    local = np.asarray(local, dtype=float)
    per_row = np.asarray(per_row, dtype=float)
    shape = np.broadcast_shapes(local.shape[:-1], per_row.shape[:-1])
    if scalar is not None:
        scalar = np.asarray(scalar, dtype=float)
        shape = np.broadcast_shapes(shape, scalar.shape)
        scalar = np.ascontiguousarray(np.broadcast_to(scalar, shape)).reshape(-1)
    flat = [
        np.ascontiguousarray(np.broadcast_to(a, (*shape, a.shape[-1]))).reshape(-1, a.shape[-1])
        for a in (local, per_row)
    ]
    return (*flat, scalar), shape


def inside_local(local: ArrayLike, axes: ArrayLike, cone_length: ArrayLike) -> NDArray[np.bool_]:
    """Membership of local states in the ice-cream hypercone, exactly as defined (Sec. IV-B).

    Parameters
    ----------
    local : array_like, shape (..., 4)
        ``[d_u, d_w, d_vu, d_vw]`` from :func:`to_local`.
    axes : array_like, shape (..., 4)
        Semi-axes ``[a_u, a_v, a_du, a_dv]``.
    cone_length : array_like, shape (...)
        Hypercone height ``h``.

    Returns
    -------
    ndarray of bool, shape (...)
        ``d >= 0`` and either ``d <= h, c <= (d/h)^2`` or ``d > h, ((d-h)/a_u)^2 + c <= 1``,
        with ``d = -d_u`` and ``c = (d_w/a_v)^2 + (d_vu/a_du)^2 + (d_vw/a_dv)^2``.
    """
    s, a = np.asarray(local, dtype=float), np.asarray(axes, dtype=float)
    h = np.asarray(cone_length, dtype=float)
    inside = inside_formula(*np.moveaxis(s, -1, 0), *np.moveaxis(a, -1, 0), h)
    return np.asarray(inside, dtype=bool)


def gauge_local(local: ArrayLike, axes: ArrayLike, cone_length: ArrayLike) -> NDArray[np.float64]:
    """Minkowski gauge of the hypercone about the axis point ``d = h`` (at the goal velocity).

    With ``e = d - h`` and ``q = sqrt(c)``, the ray from the reference point through a state
    leaves the domain through the cap when ``e >= 0`` and through the cone otherwise:

    .. math::

        \\gamma = \\sqrt{(e/a_u)^2 + q^2} \\; (e \\ge 0), \\qquad
        \\gamma = q - e/h \\; (e < 0).

    The gauge is continuous, positively homogeneous about the reference point, equal to 1 on
    the boundary, and ``gauge <= 1`` exactly where :func:`inside_local` holds.
    """
    from ballbotnav.geometry.domain_kernels import gauge_rows

    (rows, axes_rows, h), shape = _rows(local, axes, cone_length)
    out = np.empty(len(rows))
    gauge_rows(rows, axes_rows, h, out)
    return out.reshape(shape)


def in_goal_local(local: ArrayLike, goal_set: ArrayLike) -> NDArray[np.bool_]:
    """Whether local states (..., 4) lie in the goal set G, the box ``|d_u|, |d_w| <= eps_p``,
    ``|d_vu|, |d_vw| <= eps_v`` about the tip state; ``goal_set`` (..., 2) is ``[eps_p,
    eps_v]``."""
    from ballbotnav.geometry.domain_kernels import in_goal_rows

    (rows, eps, _), shape = _rows(local, goal_set)
    out = np.empty(len(rows), dtype=bool)
    in_goal_rows(rows, eps, out)
    return out.reshape(shape)


def outer_excess_local(
    local: ArrayLike,
    axes: ArrayLike,
    cone_length: ArrayLike,
    outer_scale: ArrayLike,
    margin: float = 0.0,
) -> NDArray[np.float64]:
    """How far local states lie outside D' (``<= 0`` inside), in units of D's gauge.

    D' is where D's gauge is at most ``outer_scale`` = s. With ``margin`` m the limit is
    ``1 + (1 - m)(s - 1)``: D' less the fraction m of the gap between D and D' (m = 1 is D
    itself), the room a planned trajectory keeps.
    """
    limit = 1.0 + (1.0 - margin) * (np.asarray(outer_scale, dtype=float) - 1.0)
    return gauge_local(local, axes, cone_length) - limit


def scale_about_reference(
    local: ArrayLike, cone_length: ArrayLike, scale: ArrayLike
) -> NDArray[np.float64]:
    """Local states ``(..., 4)`` scaled by ``scale`` about the reference point ``d = h``.

    Maps D onto D' (``scale`` = outer_scale) and, with ``1 / scale``, D' back onto D.
    """
    local = np.asarray(local, dtype=float)
    h = np.asarray(cone_length, dtype=float)[..., None]
    scale = np.asarray(scale, dtype=float)[..., None]
    reference = np.concatenate([-h, np.zeros_like(h).repeat(3, axis=-1)], axis=-1)
    return reference + scale * (local - reference)


def footprint_coords(
    goal_position: ArrayLike,
    heading: ArrayLike,
    axes: ArrayLike,
    cone_length: ArrayLike,
    scale: ArrayLike = 1.0,
) -> NDArray[np.float64]:
    """Vertices of footprints, shape ``(..., FOOTPRINT_SEGMENTS + 3, 2)``, counter-clockwise.

    The projection of the hypercone on the (x, y) plane is the triangle from the tip to the
    cap base (half-width ``a_v`` at ``d = h``) plus the half-ellipse of semi-axes
    ``(a_u, a_v)`` behind it. The half-ellipse is replaced by the polygon whose edges are
    tangent to it (vertices pushed out by ``1/cos(delta)``), so the polygon contains the
    exact projection and exceeds it by less than 0.5 % of the semi-axes: collision checks
    stay conservative. With ``scale`` = s the polygon is scaled by s about the axis point
    ``d = h``: the footprint of D' (see the module docstring).
    """
    axes = np.asarray(axes, dtype=float)
    scale = np.asarray(scale, dtype=float)[..., None]
    h = np.asarray(cone_length, dtype=float)[..., None]
    a_u = axes[..., 0:1]
    a_v = axes[..., 1:2]
    delta = math.pi / (2 * FOOTPRINT_SEGMENTS)
    # Mid-angles of the tangent segments, from the +w side (phi = pi/2) round to -w.
    phi = math.pi / 2 - delta * (1 + 2 * np.arange(FOOTPRINT_SEGMENTS))
    grow = 1.0 / math.cos(delta)
    d = np.concatenate([np.zeros_like(h), h, h + a_u * grow * np.cos(phi), h], axis=-1)
    w = np.concatenate([np.zeros_like(h), a_v, a_v * grow * np.sin(phi), -a_v], axis=-1)
    # Local (d_u, d_w) = (-d, w): tip, +w side, round the back, -w side is counter-clockwise.
    local = np.stack([-d, w, np.zeros_like(d), np.zeros_like(d)], axis=-1)
    local = scale_about_reference(local, h, scale)
    goal = np.asarray(goal_position, dtype=float)[..., None, :]
    heading = np.asarray(heading, dtype=float)[..., None]
    return from_local(local, goal, np.zeros_like(goal), heading)[..., :2]


@dataclass(frozen=True, eq=False)
class Domain:
    """The domain and goal set of one control policy (paper Sec. IV-B, IV-C).

    Attributes
    ----------
    id : str
        The policy's id.
    kind : {"stop", "flow"}
        Stopping (goal at rest) or flow-through (goal at ``speed`` along ``heading``).
    goal_position : ndarray, shape (2,)
        Tip position ``p_g`` [m].
    heading : float
        Direction of travel at the tip ψ [rad].
    speed : float
        Exit speed [m/s]; 0 for a stop policy.
    semi_axes : ndarray, shape (4,)
        ``[a_u, a_v, a_du, a_dv]``: cap depth along the axis [m], lateral half-width [m],
        along-axis and lateral velocity half-widths [m/s].
    cone_length : float
        Hypercone height ``h`` [m].
    outer_scale : float
        Factor s (>= 1) from D to D' about D's reference point (the axis point ``d = h``).
    goal_set : tuple of float
        ``(eps_p, eps_v)``: half-widths of the goal-set box [m, m/s].
    """

    id: str
    kind: str
    goal_position: NDArray[np.float64]
    heading: float
    speed: float
    semi_axes: NDArray[np.float64]
    cone_length: float
    outer_scale: float
    goal_set: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("goal_position", "semi_axes"):
            value = np.array(getattr(self, name), dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def from_policy(cls, spec: PolicySpec) -> Domain:
        """The domain of a policy read from a policy-placement file."""
        return cls(
            id=spec.id,
            kind=spec.kind,
            goal_position=np.array(spec.goal, dtype=float),
            heading=math.radians(spec.heading),
            speed=spec.speed,
            semi_axes=np.array(spec.ellipsoid, dtype=float),
            cone_length=spec.cone_length,
            outer_scale=spec.outer_scale,
            goal_set=spec.goal_set,
        )

    @property
    def goal_velocity(self) -> NDArray[np.float64]:
        """``v_g = speed (cos ψ, sin ψ)``; zero for a stop policy."""
        return self.speed * np.array([math.cos(self.heading), math.sin(self.heading)])

    @property
    def goal_state(self) -> NDArray[np.float64]:
        """The tip state ``[x, y, vx, vy]``."""
        return np.concatenate([self.goal_position, self.goal_velocity])

    def _scale(self, outer: bool) -> float:
        return self.outer_scale if outer else 1.0

    def local(self, states: ArrayLike) -> NDArray[np.float64]:
        """States in this policy's frame, ``[d_u, d_w, d_vu, d_vw]`` (see :func:`to_local`)."""
        return to_local(states, self.goal_position, self.goal_velocity, self.heading)

    def contains(self, states: ArrayLike, *, outer: bool = False) -> NDArray[np.bool_]:
        """Whether states ``(..., 4)`` lie in D (or in D' with ``outer=True``)."""
        local = self.local(states)
        if outer:
            excess = outer_excess_local(local, self.semi_axes, self.cone_length, self.outer_scale)
            return excess <= 0.0
        return inside_local(local, self.semi_axes, self.cone_length)

    def gauge(self, states: ArrayLike, *, outer: bool = False) -> NDArray[np.float64]:
        """Minkowski gauge of D (or D') about the axis point ``d = h`` at the goal velocity.

        ``<= 1`` exactly inside, 1 on the boundary, growing linearly along rays outward; a
        trajectory with ``gauge <= 1 - margin`` keeps a relative margin to the boundary.
        D' is D scaled about the same point, so its gauge is D's divided by ``outer_scale``.
        """
        g = gauge_local(self.local(states), self.semi_axes, self.cone_length)
        return g / self._scale(outer)

    def in_goal_set(self, states: ArrayLike) -> NDArray[np.bool_]:
        """Whether states ``(..., 4)`` lie in the goal set G, the box about the tip state."""
        return in_goal_local(self.local(states), self.goal_set)

    def goal_set_corners(self) -> NDArray[np.float64]:
        """The 16 corner states of G, shape (16, 4); G ⊂ D(other) iff all 16 are in D."""
        return goal_set_corners(
            self.goal_position, self.goal_velocity, self.heading, np.asarray(self.goal_set)
        )

    def footprint(self, *, outer: bool = True) -> shapely.Polygon:
        """The (x, y) projection of D' (or D with ``outer=False``) as a shapely polygon."""
        import shapely

        coords = footprint_coords(
            self.goal_position,
            self.heading,
            self.semi_axes,
            self.cone_length,
            self._scale(outer),
        )
        return shapely.Polygon(coords)

    def sample(
        self, n: int, rng: np.random.Generator, *, outer: bool = False
    ) -> NDArray[np.float64]:
        """``n`` states drawn uniformly from D (or D'), shape (n, 4).

        Rejection sampling in D's bounding box in its own frame (acceptance about 20 % for
        the default proportions), scaled about the reference point for D', then rotated and
        shifted into the world: affine maps keep uniformity.
        """
        axes, h = self.semi_axes, self.cone_length
        low = np.array([-(h + axes[0]), -axes[1], -axes[2], -axes[3]])
        high = np.array([0.0, axes[1], axes[2], axes[3]])
        kept = [np.empty((0, 4))]  # so that n = 0 gives an empty (0, 4) array
        count = 0
        while count < n:
            batch = rng.uniform(low, high, size=(max(6 * (n - count), 16), 4))
            batch = batch[inside_local(batch, axes, h)]
            kept.append(batch)
            count += len(batch)
        local = scale_about_reference(np.concatenate(kept)[:n], h, self._scale(outer))
        return from_local(local, self.goal_position, self.goal_velocity, self.heading)


def from_local(
    local: ArrayLike, goal_position: ArrayLike, goal_velocity: ArrayLike, heading: ArrayLike
) -> NDArray[np.float64]:
    """Inverse of :func:`to_local`: world states ``[x, y, vx, vy]`` from frame coordinates."""
    local = _states(local)
    heading = np.asarray(heading, dtype=float)
    cos, sin = np.cos(heading), np.sin(heading)
    p = np.asarray(goal_position, dtype=float)
    v = np.asarray(goal_velocity, dtype=float)
    return np.stack(
        [
            p[..., 0] + local[..., 0] * cos - local[..., 1] * sin,
            p[..., 1] + local[..., 0] * sin + local[..., 1] * cos,
            v[..., 0] + local[..., 2] * cos - local[..., 3] * sin,
            v[..., 1] + local[..., 2] * sin + local[..., 3] * cos,
        ],
        axis=-1,
    )


_CORNER_SIGNS = np.array(
    [[su, sw, svu, svw] for su in (-1, 1) for sw in (-1, 1) for svu in (-1, 1) for svw in (-1, 1)],
    dtype=float,
)


def goal_set_corners(
    goal_position: ArrayLike, goal_velocity: ArrayLike, heading: ArrayLike, goal_set: ArrayLike
) -> NDArray[np.float64]:
    """Corner states of goal-set boxes, shape ``(..., 16, 4)`` (batched over policies).

    ``goal_set`` is ``(..., 2)`` = ``[eps_p, eps_v]``.
    """
    eps = np.asarray(goal_set, dtype=float)
    half = np.stack([eps[..., 0], eps[..., 0], eps[..., 1], eps[..., 1]], axis=-1)
    local = _CORNER_SIGNS * half[..., None, :]
    return from_local(
        local,
        np.asarray(goal_position, dtype=float)[..., None, :],
        np.asarray(goal_velocity, dtype=float)[..., None, :],
        np.asarray(heading, dtype=float)[..., None],
    )


@dataclass(frozen=True, eq=False)
class DomainArrays:
    """Many domains as arrays (structure of arrays), for batched geometry over policies.

    Row ``k`` describes ``domains[k]``; shapes are ``(N,)``, ``(N, 2)`` or ``(N, 4)``.
    """

    ids: tuple[str, ...]
    goal_position: NDArray[np.float64]
    goal_velocity: NDArray[np.float64]
    heading: NDArray[np.float64]
    semi_axes: NDArray[np.float64]
    cone_length: NDArray[np.float64]
    outer_scale: NDArray[np.float64]
    goal_set: NDArray[np.float64]

    @classmethod
    def from_domains(cls, domains: list[Domain] | tuple[Domain, ...]) -> DomainArrays:
        """Stack the parameters of ``domains`` (in order)."""
        return cls._stack(
            ids=tuple(d.id for d in domains),
            goal_position=[d.goal_position for d in domains],
            heading=np.array([d.heading for d in domains], dtype=float),
            speed=[d.speed for d in domains],
            semi_axes=[d.semi_axes for d in domains],
            cone_length=[d.cone_length for d in domains],
            outer_scale=[d.outer_scale for d in domains],
            goal_set=[d.goal_set for d in domains],
        )

    @classmethod
    def from_specs(cls, specs: Sequence[PolicySpec]) -> DomainArrays:
        """The arrays of the domains :meth:`Domain.from_policy` builds from ``specs`` (in
        order), the same numbers to the last bit, without building a :class:`Domain` each
        (10^5 of them take a second and a half)."""
        return cls._stack(
            ids=tuple(s.id for s in specs),
            goal_position=[s.goal for s in specs],
            heading=np.radians(np.array([s.heading for s in specs], dtype=float)),
            speed=[s.speed for s in specs],
            semi_axes=[s.ellipsoid for s in specs],
            cone_length=[s.cone_length for s in specs],
            outer_scale=[s.outer_scale for s in specs],
            goal_set=[s.goal_set for s in specs],
        )

    @classmethod
    def _stack(
        cls,
        *,
        ids: tuple[str, ...],
        goal_position: Sequence,
        heading: NDArray[np.float64],
        speed: Sequence[float],
        semi_axes: Sequence,
        cone_length: Sequence[float],
        outer_scale: Sequence[float],
        goal_set: Sequence,
    ) -> DomainArrays:
        """The arrays of parameters given per domain (the goal velocity from the speed and
        the heading, as :attr:`Domain.goal_velocity` has it)."""
        n = len(ids)
        speed = np.array(speed, dtype=float).reshape(n)
        return cls(
            ids=ids,
            goal_position=np.array(goal_position, dtype=float).reshape(n, 2),
            goal_velocity=speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=-1),
            heading=heading,
            semi_axes=np.array(semi_axes, dtype=float).reshape(n, 4),
            cone_length=np.array(cone_length, dtype=float).reshape(n),
            outer_scale=np.array(outer_scale, dtype=float).reshape(n),
            goal_set=np.array(goal_set, dtype=float).reshape(n, 2),
        )

    def __len__(self) -> int:
        return len(self.ids)

    @cached_property
    def digest(self) -> str:
        """A SHA-256 (hex) of the rows' numbers (not their ids), to the bit: what a result
        computed on the domains' geometry is cached under."""
        digest = hashlib.sha256(str(len(self)).encode())
        for a in (
            self.goal_position,
            self.goal_velocity,
            self.heading,
            self.semi_axes,
            self.cone_length,
            self.outer_scale,
            self.goal_set,
        ):
            digest.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        return digest.hexdigest()

    @cached_property
    def table(self) -> NDArray[np.void]:
        """The domains as :data:`DOMAIN_RECORD` rows, for the compiled kernels; built once."""
        table = np.zeros(len(self), dtype=DOMAIN_RECORD)
        table["goal_position"], table["goal_velocity"] = self.goal_position, self.goal_velocity
        table["cos"], table["sin"] = np.cos(self.heading), np.sin(self.heading)
        table["semi_axes"], table["cone_length"] = self.semi_axes, self.cone_length
        table["outer_scale"], table["goal_set"] = self.outer_scale, self.goal_set
        return table

    def take(self, index: NDArray[np.intp]) -> DomainArrays:
        """The rows ``index``, in that order."""
        return DomainArrays(
            ids=tuple(self.ids[k] for k in index.tolist()),
            goal_position=self.goal_position[index],
            goal_velocity=self.goal_velocity[index],
            heading=self.heading[index],
            semi_axes=self.semi_axes[index],
            cone_length=self.cone_length[index],
            outer_scale=self.outer_scale[index],
            goal_set=self.goal_set[index],
        )

    def contains(self, state: ArrayLike) -> NDArray[np.bool_]:
        """Whether one state ``(4,)`` lies in each inner domain D: shape (N,)."""
        local = to_local(state, self.goal_position, self.goal_velocity, self.heading)
        return inside_local(local, self.semi_axes, self.cone_length)

    def footprint_vertices(self, *, outer: bool = True) -> NDArray[np.float64]:
        """Vertices of the footprints of D' (or D), shape (N, FOOTPRINT_SEGMENTS + 3, 2)."""
        scale = self.outer_scale if outer else np.ones(len(self))
        return footprint_coords(
            self.goal_position, self.heading, self.semi_axes, self.cone_length, scale
        )

    def footprints(self, *, outer: bool = True) -> NDArray[np.object_]:
        """Footprints of D' (or D) as an array of shapely polygons, shape (N,)."""
        import shapely

        return shapely.polygons(self.footprint_vertices(outer=outer))

    def reach(self) -> NDArray[np.float64]:
        """Largest distance from each tip to a position in its inner domain D [m]."""
        return np.hypot(self.cone_length + self.semi_axes[:, 0], self.semi_axes[:, 1])


DOMAIN_RECORD = np.dtype(
    [
        ("goal_position", np.float64, (2,)),
        ("goal_velocity", np.float64, (2,)),
        ("cos", np.float64),
        ("sin", np.float64),
        ("semi_axes", np.float64, (4,)),
        ("cone_length", np.float64),
        ("outer_scale", np.float64),
        ("goal_set", np.float64, (2,)),
    ],
    align=True,
)
"""One domain as the compiled kernels take it (:attr:`DomainArrays.table`), the heading as its
cosine and sine. A record is a pointer into the table: compiled code passes it without the
reference counting that arrays cost."""
