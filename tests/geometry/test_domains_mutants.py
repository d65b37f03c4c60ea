"""Properties of the domains that mutation testing found unchecked: closed boundaries (D, D' and
G contain their boundaries), the planning margin of D', sampling that fills the whole of D and
D', the footprint helpers' defaults and shapes, and DomainArrays' rows and dtypes.

Boundary points are built with heading 0 at the origin and exactly representable numbers, so
that each lies on the boundary exactly, not within rounding of it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import ks_2samp

from ballbotnav.geometry.domains import (
    FOOTPRINT_SEGMENTS,
    Domain,
    DomainArrays,
    footprint_coords,
    inside_local,
    outer_excess_local,
)

# Semi-axes all different (a_u > a_v > a_du > a_dv) and one beyond 1, so that a sampling box
# built from a wrong axis, or with a default bound of 1, cuts part of the domain off.
AXES = np.array([2.5, 2.0, 0.5, 0.25])
H = 1.0


def _domain(**changes) -> Domain:
    fields = dict(
        id="P",
        kind="stop",
        goal_position=np.zeros(2),
        heading=0.0,
        speed=0.0,
        semi_axes=AXES,
        cone_length=H,
        outer_scale=1.5,
        goal_set=(0.25, 0.5),
    )
    fields.update(changes)
    return Domain(**fields)


def test_d_contains_the_base_of_its_cone_and_its_cap_boundary() -> None:
    """D is closed: the cone's base (d = h, where cone and cap meet) and the cap's boundary
    ((d - h) = a_u on the axis) belong to it."""
    d = _domain()
    assert d.contains([-H, 0.0, 0.0, 0.0])  # d = h
    assert d.contains([-H, 0.0, 0.0, AXES[3]])  # d = h, on the cross-section's rim
    assert d.contains([-(H + AXES[0]), 0.0, 0.0, 0.0])  # the back of the cap
    assert not d.contains([-(H + AXES[0]) - 1e-9, 0.0, 0.0, 0.0])
    local = np.array([[-H, 0.0, 0.0, 0.0], [-(H + AXES[0]), 0.0, 0.0, 0.0]])
    assert inside_local(local, AXES, H).all()


def test_outer_domain_contains_its_boundary() -> None:
    """D' is closed: its tip, (s - 1) h ahead of D's, is in it."""
    d = _domain(outer_scale=1.5)
    assert d.contains([0.5 * H, 0.0, 0.0, 0.0], outer=True)
    assert not d.contains([0.5 * H + 1e-9, 0.0, 0.0, 0.0], outer=True)


@pytest.mark.parametrize("margin", [0.0, 0.25, 0.5, 1.0])
def test_the_planning_margin_shrinks_d_prime_toward_d(margin: float) -> None:
    """With margin m the limit is D' less the fraction m of the gap: on the axis ahead of the
    tip, D' (m = 0) ends (s - 1) h ahead, D (m = 1) at the tip, linearly in between."""
    s = 1.5
    end = (1.0 - margin) * (s - 1.0) * H  # where the shrunk outer domain's tip lies
    ahead = np.array([[end - 1e-6, 0, 0, 0], [end + 1e-6, 0, 0, 0]])
    excess = outer_excess_local(ahead, AXES, H, s, margin)
    assert excess[0] <= 0.0 < excess[1]
    # In units of D's gauge: the axis point ahead by x has gauge 1 + x / h.
    np.testing.assert_allclose(excess, (1.0 + ahead[:, 0] / H) - (1.0 + (1.0 - margin) * (s - 1)))


def test_goal_set_is_a_closed_box_in_each_coordinate() -> None:
    d = _domain(goal_set=(0.25, 0.5))
    eps = np.array([0.25, 0.25, 0.5, 0.5])
    assert d.in_goal_set(d.goal_set_corners()).all()  # the corners, exactly on the boundary
    for k in range(4):
        state = np.zeros(4)
        state[k] = eps[k]
        assert d.in_goal_set(state), k
        state[k] = eps[k] * (1 + 1e-9)
        assert not d.in_goal_set(state), k


def _reference_sample(d: Domain, n: int, seed: int) -> np.ndarray:
    """Uniform states of D in its frame, by rejection from a box that surely encloses it."""
    rng = np.random.default_rng(seed)
    high = np.array([0.2, *AXES[1:]]) * 1.1
    low = -np.array([H + AXES[0], *AXES[1:]]) * 1.1
    box = rng.uniform(low, high, size=(60 * n, 4))
    return box[inside_local(box, AXES, H)][:n]


def test_samples_fill_the_whole_domain_in_every_coordinate() -> None:
    """Each local coordinate of the samples is distributed as in an independent rejection
    sampler over a box that encloses D with room to spare (two-sample KS test)."""
    d = _domain()
    samples = d.local(d.sample(3000, np.random.default_rng(3)))
    reference = _reference_sample(d, 3000, 4)
    assert len(reference) == 3000
    for k in range(4):
        assert ks_2samp(samples[:, k], reference[:, k]).pvalue > 1e-3, k


def test_outer_samples_fill_d_prime_not_only_d() -> None:
    """D' has s^4 times D's volume: about 1 - 1/s^4 of D' samples lie outside D."""
    s = 1.5
    d = _domain(outer_scale=s)
    samples = d.sample(4000, np.random.default_rng(5), outer=True)
    assert d.contains(samples, outer=True).all()
    outside = np.mean(~d.contains(samples))
    assert outside == pytest.approx(1.0 - s**-4, abs=0.03)


@pytest.mark.parametrize("n", [1, 2, 17])
def test_sample_returns_exactly_n_states(n: int) -> None:
    d = _domain()
    assert d.sample(n, np.random.default_rng(n)).shape == (n, 4)


def test_footprint_coords_default_to_d_and_are_planar() -> None:
    d = _domain(heading=0.3, goal_position=np.array([1.0, -2.0]))
    coords = footprint_coords(d.goal_position, d.heading, d.semi_axes, d.cone_length)
    assert coords.shape == (FOOTPRINT_SEGMENTS + 3, 2)
    np.testing.assert_allclose(coords, d.footprint(outer=False).exterior.coords[:-1])


def _domains() -> list[Domain]:
    """Domains with integer parameters (as a user's code may build them) and different
    shapes: a wide one (a_v >> a_u) and a deep one (a_u >> a_v)."""
    return [
        Domain("wide", "flow", [0, 0], 0, 1, [1, 3, 1, 1], 1, 2, (1, 1)),
        Domain("deep", "stop", [5, 1], 2, 0, [3, 1, 1, 1], 2, 1, (1, 2)),
        Domain("turned", "flow", [-2, 4], -1, 2, [2, 2, 1, 1], 1, 3, (2, 1)),
    ]


def test_domain_stores_float_read_only_arrays() -> None:
    d = _domains()[0]
    for value in (d.goal_position, d.semi_axes):
        assert value.dtype == np.float64
        with pytest.raises(ValueError, match="read-only"):
            value[0] = 7.0


def test_domain_arrays_are_float_whatever_the_domains_were_built_with() -> None:
    arrays = DomainArrays.from_domains(_domains())
    for name in (
        "goal_position",
        "goal_velocity",
        "heading",
        "semi_axes",
        "cone_length",
        "outer_scale",
        "goal_set",
    ):
        assert getattr(arrays, name).dtype == np.float64, name
    np.testing.assert_allclose(arrays.goal_velocity[2], 2 * np.array([math.cos(-1), math.sin(-1)]))


def test_take_keeps_every_field_of_the_rows() -> None:
    domains = _domains()
    order = np.array([2, 0])
    taken = DomainArrays.from_domains(domains).take(order)
    expected = DomainArrays.from_domains([domains[k] for k in order])
    assert taken.ids == expected.ids
    for name in (
        "goal_position",
        "goal_velocity",
        "heading",
        "semi_axes",
        "cone_length",
        "outer_scale",
        "goal_set",
    ):
        np.testing.assert_array_equal(getattr(taken, name), getattr(expected, name), name)


def test_domain_arrays_footprints_default_to_d_prime_and_give_d_on_request() -> None:
    domains = _domains()
    arrays = DomainArrays.from_domains(domains)
    for outer, polys in ((True, arrays.footprints()), (False, arrays.footprints(outer=False))):
        for d, poly in zip(domains, polys, strict=True):
            assert poly.equals(d.footprint(outer=outer)), (d.id, outer)


def test_reach_bounds_the_distance_from_the_tip_to_every_position_of_d() -> None:
    domains = _domains()
    reach = DomainArrays.from_domains(domains).reach()
    rng = np.random.default_rng(11)
    for d, bound in zip(domains, reach, strict=True):
        positions = d.sample(4000, rng)[:, :2]
        distance = np.linalg.norm(positions - d.goal_position, axis=1)
        assert distance.max() <= bound
        # The bound hypot(h + a_u, a_v) is not loose by more than the corner it adds.
        assert distance.max() >= 0.7 * bound
