"""The ice-cream hypercone of issue 3: membership, gauge, goal set, footprint, sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from ballbotnav.geometry.domains import Domain, DomainArrays, from_local, to_local

AXES = (0.6, 0.5, 0.6, 0.45)
H = 1.0


def make(
    kind: str = "flow",
    goal: tuple[float, float] = (2.0, 1.0),
    heading_deg: float = 30.0,
    axes: tuple[float, ...] = AXES,
    h: float = H,
    scale: float = 1.25,
    speed: float = 0.3,
    goal_set: tuple[float, float] = (0.05, 0.05),
) -> Domain:
    return Domain(
        id="P",
        kind=kind,
        goal_position=np.array(goal),
        heading=math.radians(heading_deg),
        speed=speed if kind == "flow" else 0.0,
        semi_axes=np.array(axes),
        cone_length=h,
        outer_scale=scale,
        goal_set=goal_set,
    )


def world(domain: Domain, local: list[float] | np.ndarray) -> np.ndarray:
    """A state given in the domain's frame [d_u, d_w, d_vu, d_vw], in world coordinates."""
    return from_local(
        np.asarray(local, float), domain.goal_position, domain.goal_velocity, domain.heading
    )


def test_frame_round_trip_and_axis_direction():
    d = make(heading_deg=90.0)
    # One metre behind the tip of a domain heading +y is one metre below it.
    state = world(d, [-1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(state, [2.0, 0.0, 0.0, 0.3], atol=1e-12)
    np.testing.assert_allclose(d.local(state), [-1.0, 0.0, 0.0, 0.0], atol=1e-12)
    assert np.allclose(d.goal_velocity, [0.0, 0.3])


@pytest.mark.parametrize("depth", [0.0, 0.01, 0.5, 1.0, 1.3, 1.5999])
def test_points_on_the_axis_at_goal_velocity_are_inside(depth):
    d = make()
    assert d.contains(world(d, [-depth, 0, 0, 0]))


@pytest.mark.parametrize("local", [[0.01, 0, 0, 0], [-1.6001, 0, 0, 0], [-3.0, 0, 0, 0]])
def test_points_on_the_axis_beyond_tip_or_cap_are_outside(local):
    d = make()
    assert not d.contains(world(d, local))


def test_tip_is_inside_only_at_the_goal_state():
    d = make()
    assert d.contains(d.goal_state)
    assert not d.contains(world(d, [0, 0, 0.001, 0]))
    assert not d.contains(world(d, [0, 0.001, 0, 0]))


def test_cone_cross_section_shrinks_linearly_to_the_tip():
    d = make()
    for depth in (0.1, 0.5, 0.9):
        half = AXES[1] * depth / H
        assert d.contains(world(d, [-depth, 0.999 * half, 0, 0]))
        assert not d.contains(world(d, [-depth, 1.001 * half, 0, 0]))
        half_v = AXES[2] * depth / H
        assert d.contains(world(d, [-depth, 0, -0.999 * half_v, 0]))
        assert not d.contains(world(d, [-depth, 0, 1.001 * half_v, 0]))


@pytest.mark.parametrize("angle", np.linspace(0.05, math.pi / 2, 7))
def test_cap_boundary(angle):
    d = make()
    # A point of the cap's boundary in the (d, d_vw) plane: ((d - h)/a_u)^2 + (dvw/a_dv)^2 = 1.
    depth, dvw = H + AXES[0] * math.cos(angle), AXES[3] * math.sin(angle)
    for factor, inside in ((0.999, True), (1.001, False)):
        state = world(d, [-(H + factor * (depth - H)), 0, 0, factor * dvw])
        assert bool(d.contains(state)) is inside
    assert d.gauge(world(d, [-depth, 0, 0, dvw])) == pytest.approx(1.0)


def test_outer_domain_is_the_inner_scaled_about_its_reference_point():
    d = make(scale=1.5)
    rng = np.random.default_rng(0)
    local = rng.uniform([-4, -1, -1, -1], [1.0, 1, 1, 1], size=(4000, 4))
    outer = d.contains(world(d, local), outer=True)
    reference = np.array([-H, 0.0, 0.0, 0.0])
    assert np.array_equal(outer, d.contains(world(d, reference + (local - reference) / 1.5)))
    inner = d.contains(world(d, local))
    assert (outer >= inner).all() and outer.sum() > inner.sum()


def test_outer_domain_keeps_a_margin_round_the_tip():
    d = make(scale=1.5)
    # Lateral and velocity room at D's tip is (s - 1) of D's cross-section at d = h ...
    for k, axis in ((1, AXES[1]), (2, AXES[2]), (3, AXES[3])):
        for factor, inside in ((0.499, True), (0.501, False)):
            local = np.zeros(4)
            local[k] = factor * axis
            assert bool(d.contains(world(d, local), outer=True)) is inside
    # ... and D' ends (s - 1) h ahead of D's tip.
    for ahead, inside in ((0.499 * H, True), (0.501 * H, False)):
        assert bool(d.contains(world(d, [ahead, 0, 0, 0]), outer=True)) is inside
    assert not d.contains(world(d, [0.01, 0, 0, 0]))


def test_vectorized_shapes_and_scalar_path():
    d = make()
    states = np.zeros((3, 5, 4))
    assert d.contains(states).shape == (3, 5)
    assert d.gauge(states).shape == (3, 5)
    assert d.in_goal_set(states).shape == (3, 5)
    assert d.contains(d.goal_state).shape == ()
    with pytest.raises(ValueError, match="shape"):
        d.contains([1.0, 2.0, 3.0])


def test_gauge_agrees_with_contains_and_is_homogeneous():
    d = make(heading_deg=-70.0)
    rng = np.random.default_rng(1)
    states = world(d, rng.uniform([-2.5, -0.8, -0.9, -0.7], [0.3, 0.8, 0.9, 0.7], (20000, 4)))
    for outer in (False, True):
        g = d.gauge(states, outer=outer)
        clear = np.abs(g - 1) > 1e-9
        assert np.array_equal((g <= 1)[clear], d.contains(states, outer=outer)[clear])
    reference = world(d, [-H, 0, 0, 0])
    assert d.gauge(reference) == pytest.approx(0.0)
    for t in (0.5, 2.0):
        scaled = reference + t * (states[:50] - reference)
        np.testing.assert_allclose(d.gauge(scaled), t * d.gauge(states[:50]), rtol=1e-9)


def test_goal_set_box():
    d = make(goal_set=(0.05, 0.1))
    assert d.in_goal_set(world(d, [0.049, -0.049, 0.099, -0.099]))
    assert not d.in_goal_set(world(d, [0.051, 0, 0, 0]))
    assert not d.in_goal_set(world(d, [0, 0, 0, 0.101]))
    corners = d.goal_set_corners()
    assert corners.shape == (16, 4)
    assert d.in_goal_set(d.goal_state + 0.999 * (corners - d.goal_state)).all()
    np.testing.assert_allclose(np.abs(d.local(corners)), [[0.05, 0.05, 0.1, 0.1]] * 16)


def test_stop_domain_has_zero_goal_velocity():
    d = make(kind="stop")
    assert np.array_equal(d.goal_velocity, [0.0, 0.0])
    assert d.contains(world(d, [-1.2, 0, 0.3, 0]))


def test_footprint_shape():
    d = make(heading_deg=0.0, goal=(0.0, 0.0))
    fp = d.footprint(outer=False)
    assert fp.is_valid
    minx, _, maxx, maxy = fp.bounds
    assert maxx == pytest.approx(0.0)
    assert minx == pytest.approx(-(H + AXES[0]), rel=5e-3)
    assert maxy == pytest.approx(AXES[1])
    exact = 0.5 * H * 2 * AXES[1] + 0.5 * math.pi * AXES[0] * AXES[1]
    assert fp.area == pytest.approx(exact, rel=5e-3)
    assert d.footprint(outer=True).area == pytest.approx(fp.area * 1.25**2)


params = st.fixed_dictionaries(
    {
        "heading_deg": st.floats(-180, 180),
        "axes": st.tuples(*[st.floats(0.1, 1.5)] * 4),
        "h": st.floats(0.2, 2.0),
        "scale": st.floats(1.0, 2.0),
        "kind": st.sampled_from(["flow", "stop"]),
        "seed": st.integers(0, 2**32 - 1),
    }
)


@settings(max_examples=40, deadline=None)
@given(params)
def test_footprint_contains_projection_of_outer_domain_and_nothing_outside(p):
    seed = p.pop("seed")
    d = make(**p)
    rng = np.random.default_rng(seed)
    footprint = d.footprint(outer=True)
    shapely.prepare(footprint)
    states = d.sample(300, rng, outer=True)
    assert d.contains(states, outer=True).all()
    # Every projection of a state of D' lies in the footprint ...
    assert shapely.covers(footprint, shapely.points(states[:, :2])).all()
    # ... and a position outside the projection by more than the polygon's 0.5 % slack is not
    # in it. A position is in the projection iff it is in D' at the goal velocity.
    lo, hi = np.array(footprint.bounds).reshape(2, 2)
    xy = rng.uniform(lo - 0.5, hi + 0.5, size=(2000, 2))
    at_goal_velocity = np.concatenate([xy, np.broadcast_to(d.goal_velocity, xy.shape)], axis=1)
    far = d.gauge(at_goal_velocity, outer=True) > 1.01
    assert not shapely.covers(footprint, shapely.points(xy[far])).any()
    near = d.gauge(at_goal_velocity, outer=True) <= 1.0
    assert shapely.covers(footprint, shapely.points(xy[near])).all()


def test_sample_is_uniform_in_the_domain_and_reproducible():
    d = make()
    a = d.sample(4000, np.random.default_rng(7))
    b = d.sample(4000, np.random.default_rng(7))
    assert np.array_equal(a, b)
    assert a.shape == (4000, 4)
    assert d.contains(a).all()
    # The share of samples in the cone part (d <= h) matches the share of the same shape's
    # volume there, estimated independently from a uniform box.
    box = np.random.default_rng(8).uniform(
        [-1.6, -0.5, -0.6, -0.45], [0, 0.5, 0.6, 0.45], (200000, 4)
    )
    inside = box[d.contains(world(d, box))]
    expected = np.mean(-inside[:, 0] <= H)
    assert np.mean(-d.local(a)[:, 0] <= H) == pytest.approx(expected, abs=0.03)


def test_domain_arrays_match_single_domains():
    ds = [make(goal=(float(k), 0.5 * k), heading_deg=20.0 * k) for k in range(5)]
    arrays = DomainArrays.from_domains(ds)
    state = np.array([1.0, 0.2, 0.1, 0.0])
    assert np.array_equal(arrays.contains(state), [bool(d.contains(state)) for d in ds])
    polys = arrays.footprints(outer=True)
    for d, poly in zip(ds, polys, strict=True):
        assert poly.equals(d.footprint(outer=True))
    local = to_local(state, arrays.goal_position, arrays.goal_velocity, arrays.heading)
    assert local.shape == (5, 4)


def test_sampling_no_state_gives_an_empty_batch() -> None:
    domain = make("stop")
    rng = np.random.default_rng(0)
    assert domain.sample(0, rng).shape == (0, 4)
    # Asking for nothing draws nothing: the stream is where it was.
    assert np.array_equal(domain.sample(5, rng), domain.sample(5, np.random.default_rng(0)))
