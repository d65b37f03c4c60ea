"""Coverage of the free space at rest (issue 18, item 4): the lattice, the free-space test on
polygon maps and grids, and the at-rest membership against shapes known in closed form and
against every domain's own membership test."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from ballbotnav.errors import PlanningError
from ballbotnav.geometry.domains import Domain, DomainArrays
from ballbotnav.geometry.grid_field import GridField
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.occupancy import Cell, GridTransform, OccupancyGrid
from ballbotnav.geometry.polygon_field import PolygonField
from ballbotnav.planning import coverage as coverage_module
from ballbotnav.planning.coverage import (
    DEFAULT_SPACING,
    MAX_LATTICE_POINTS,
    coverage_spacing,
    free_space_coverage,
)

AXES = (0.6, 0.4, 0.5, 0.45)  # a_u, a_v [m], a_du, a_dv [m/s]
H = 1.0


def _domain(pid, goal, heading_deg=0.0, speed=0.0, axes=AXES, h=H) -> Domain:
    return Domain(
        id=pid,
        kind="stop" if speed == 0.0 else "flow",
        goal_position=np.array(goal, dtype=float),
        heading=math.radians(heading_deg),
        speed=speed,
        semi_axes=np.array(axes, dtype=float),
        cone_length=h,
        outer_scale=1.75,
        goal_set=(0.08, 0.08),
    )


def _at_rest_area(speed: float, axes=AXES, h=H) -> float:
    """Area of D's at-rest slice: at v = 0 the velocity terms add k = (speed / a_du)^2 to
    c, so the cone is |d_w| <= a_v sqrt((d/h)^2 - k) for d >= h sqrt(k), and the cap the
    half-ellipse of semi-axes sqrt(1 - k) (a_u, a_v)."""
    a_u, a_v, a_du, _ = axes
    k = (speed / a_du) ** 2
    if k == 0.0:
        cone = h * a_v
    else:
        root = math.sqrt(1.0 - k)
        cone = a_v * h * (root - k * math.log((1.0 + root) / math.sqrt(k)))
    return cone + 0.5 * math.pi * a_u * a_v * (1.0 - k)


def _random_domains(rng: np.random.Generator, n: int, box=(1.0, 1.0, 9.0, 7.0)) -> list[Domain]:
    return [
        _domain(
            f"R{k}",
            rng.uniform(box[:2], box[2:]),
            heading_deg=rng.uniform(-180, 180),
            speed=float(rng.choice([0.0, 0.2, 0.35])),
            axes=(rng.uniform(0.3, 1.0), rng.uniform(0.2, 0.6), 0.5, 0.45),
            h=rng.uniform(0.5, 1.5),
        )
        for k in range(n)
    ]


@pytest.mark.parametrize(("speed", "heading"), [(0.0, 0.0), (0.0, 37.0), (0.3, -120.0)])
def test_one_domain_covers_its_at_rest_slice(speed: float, heading: float) -> None:
    """One D in an empty room covers, at rest, the area of its slice in closed form: the
    triangle and half-ellipse for a stop policy, both shrunk by the exit speed for a flow."""
    field = PolygonField([], (0.0, 0.0, 10.0, 8.0))
    spacing, radius = 0.01, 0.2
    arrays = DomainArrays.from_domains([_domain("P", (5.0, 4.0), heading, speed)])
    result = free_space_coverage(field, arrays, radius, spacing=spacing)
    area = _at_rest_area(speed)
    free_area = (10.0 - 2 * radius) * (8.0 - 2 * radius)
    # A shape of perimeter below 5 m changes by at most perimeter * spacing points' worth.
    assert result.covered_count * spacing**2 == pytest.approx(area, abs=5.0 * spacing)
    assert result.free_count * spacing**2 == pytest.approx(free_area, rel=1e-2)
    assert result.share == pytest.approx(area / free_area, rel=0.05)
    assert result.per_domain.tolist() == [result.covered_count]


def test_a_flow_policy_faster_than_its_velocity_box_covers_nothing_at_rest() -> None:
    field = PolygonField([], (0.0, 0.0, 10.0, 8.0))
    fast = _domain("fast", (5.0, 4.0), speed=0.55)  # a_du is 0.5
    stop = _domain("stop", (2.0, 2.0))
    result = free_space_coverage(field, DomainArrays.from_domains([fast, stop]), 0.2)
    assert result.per_domain[0] == 0 and result.per_domain[1] > 0
    assert result.idle == ("fast",)
    assert result.to_document()["idle_domains"] == ["fast"]


def test_membership_is_each_domain_s_own_and_chunking_changes_nothing(monkeypatch) -> None:
    """The windows and the batched test give, point for point, what Domain.contains gives
    for (x, y, 0, 0), in one chunk or in many (and D over an obstacle covers only free
    points)."""
    rng = np.random.default_rng(3)
    domains = _random_domains(rng, 40)
    post = Obstacle("post", "circle", shapely.Point(5.0, 4.0), 0.8)
    field = PolygonField([post], (0.0, 0.0, 10.0, 8.0))
    arrays = DomainArrays.from_domains(domains)
    result = free_space_coverage(field, arrays, 0.185, spacing=0.04)
    points = result.points(result.free)
    states = np.concatenate([points, np.zeros_like(points)], axis=-1)
    inside = np.array([d.contains(states) for d in domains])  # (N, free points)
    assert inside.any(axis=0).sum() == result.covered_count
    np.testing.assert_array_equal(result.covered[result.free], inside.any(axis=0))
    np.testing.assert_array_equal(result.per_domain, inside.sum(axis=1))
    assert not (result.covered & ~result.free).any()
    monkeypatch.setattr(coverage_module, "_PAIRS_PER_CHUNK", 500)
    again = free_space_coverage(field, arrays, 0.185, spacing=0.04)
    np.testing.assert_array_equal(again.covered, result.covered)
    np.testing.assert_array_equal(again.per_domain, result.per_domain)


def test_points_in_or_near_an_obstacle_are_never_free() -> None:
    square = shapely.box(3.0, 3.0, 5.0, 5.0)
    field = PolygonField([Obstacle("sq", "polygon", square)], (0.0, 0.0, 8.0, 8.0))
    radius = 0.3
    # A stop domain whose D lies half over the obstacle.
    arrays = DomainArrays.from_domains([_domain("over", (3.6, 4.0))])  # D: x 2.0 .. 3.6
    result = free_space_coverage(field, arrays, radius, spacing=0.05)
    everywhere = result.points(np.ones_like(result.free))
    gap = shapely.distance(square, shapely.points(everywhere)).reshape(result.free.shape)
    walls = np.minimum(everywhere, 8.0 - everywhere).min(axis=-1).reshape(result.free.shape)
    inside = shapely.contains_xy(square, everywhere[:, 0], everywhere[:, 1])
    assert inside.sum() > 1000 and not result.free.reshape(-1)[inside].any()
    np.testing.assert_array_equal(result.free, (gap > radius) & (walls > radius))
    assert result.covered_count > 0 and not result.covered[gap <= radius].any()


@pytest.mark.parametrize("radius", [0.0, 0.2, 0.5])
def test_the_bounds_count_as_walls(radius: float) -> None:
    """Without obstacles the free lattice points are those farther than r from every wall,
    counted from the lattice's own coordinates."""
    bounds = (-1.0, 2.0, 4.0, 5.0)
    field = PolygonField([], bounds)
    result = free_space_coverage(field, DomainArrays.from_domains([]), radius, spacing=0.1)
    xs, ys = result.x, result.y
    inner_x = (xs - bounds[0] > radius) & (bounds[2] - xs > radius)
    inner_y = (ys - bounds[1] > radius) & (bounds[3] - ys > radius)
    assert result.free_count == inner_x.sum() * inner_y.sum()
    expected = round((5.0 - 2 * radius) / 0.1) * round((3.0 - 2 * radius) / 0.1)
    assert abs(result.free_count - expected) <= 2 * (50 + 30)  # a row or column at each edge
    assert result.covered_count == 0 and result.share == 0.0


def test_a_grid_s_blocked_cells_and_edge_are_walls() -> None:
    cells = np.full((60, 80), Cell.FREE, dtype=np.uint8)  # 8 x 6 m at 0.1 m
    cells[20:40, 30:50] = Cell.OCCUPIED
    cells[:, 70:] = Cell.UNKNOWN
    grid = OccupancyGrid(cells, GridTransform(0.1, (0.0, 0.0), 0.0, cells.shape))
    radius = 0.25
    block = shapely.box(3.0, 2.0, 5.0, 4.0)
    unknown = shapely.box(7.0, 0.0, 8.0, 6.0)
    result = free_space_coverage(GridField(grid), DomainArrays.from_domains([]), radius)
    assert result.spacing == DEFAULT_SPACING
    points = result.points(result.free)
    assert len(points) > 0
    for shape in (block, unknown):
        assert (shapely.distance(shape, shapely.points(points)) > radius).all()
    assert (points.min(axis=0) > radius).all() and (points.max(axis=0) < [8.0, 6.0]).all()
    # The grid's distances are lower bounds within a cell: almost all of the true free area.
    free_area = shapely.box(radius, radius, 7.0 - radius, 6.0 - radius).difference(
        block.buffer(radius)
    )
    assert result.free_count * result.spacing**2 == pytest.approx(free_area.area, rel=0.05)
    assert result.free_count * result.spacing**2 <= free_area.area + 1e-9


def test_adding_a_policy_never_lowers_coverage() -> None:
    rng = np.random.default_rng(11)
    field = PolygonField(
        [Obstacle("post", "circle", shapely.Point(4.0, 4.0), 0.6)], (0.0, 0.0, 10.0, 8.0)
    )
    domains = _random_domains(rng, 12)
    before = None
    for n in range(len(domains) + 1):
        result = free_space_coverage(field, DomainArrays.from_domains(domains[:n]), 0.185)
        if before is not None:
            assert not (before.covered & ~result.covered).any()
            assert result.covered_count >= before.covered_count
            np.testing.assert_array_equal(result.per_domain[: n - 1], before.per_domain)
        before = result
    assert before.covered_count > 0


def test_the_lattice_is_centred_and_the_default_spacing_bounded() -> None:
    result = free_space_coverage(
        PolygonField([], (0.0, 0.0, 1.03, 2.0)), DomainArrays.from_domains([]), 0.0
    )
    assert result.x[0] - 0.0 == pytest.approx(1.03 - result.x[-1])
    assert result.y[0] == pytest.approx(DEFAULT_SPACING / 2)
    assert result.free.shape == (len(result.y), len(result.x)) == (40, 20)
    assert result.free.all()  # radius 0: every point off the walls is free
    assert coverage_spacing((0.0, 0.0, 30.0, 50.0)) == DEFAULT_SPACING
    huge = (0.0, 0.0, 400.0, 400.0)
    spacing = coverage_spacing(huge)
    assert spacing > DEFAULT_SPACING
    assert (400.0 / spacing) ** 2 <= MAX_LATTICE_POINTS * (1 + 1e-9)


def test_no_free_space_and_no_domains_give_a_report() -> None:
    field = PolygonField([], (0.0, 0.0, 0.3, 0.3))
    result = free_space_coverage(field, DomainArrays.from_domains([]), 0.2)
    assert result.free_count == 0 and result.share is None
    assert result.to_document()["share"] is None
    assert "no free space" in result.describe()


@pytest.mark.parametrize(
    ("bounds", "radius", "spacing", "words"),
    [
        (None, 0.2, None, "bounded"),
        ((0.0, 0.0, 1.0, 1.0), -0.1, None, "radius"),
        ((0.0, 0.0, 1.0, 1.0), math.nan, None, "radius"),
        ((0.0, 0.0, 1.0, 1.0), 0.2, 0.0, "spacing"),
        ((0.0, 0.0, 1.0, 1.0), 0.2, math.inf, "spacing"),
        ((0.0, 0.0, 1000.0, 1000.0), 0.2, 1e-3, "points"),
    ],
)
def test_bad_arguments_raise_a_planning_error(bounds, radius, spacing, words) -> None:
    with pytest.raises(PlanningError, match=words):
        free_space_coverage(
            PolygonField([], bounds), DomainArrays.from_domains([]), radius, spacing=spacing
        )


def test_describe_reads_as_the_terminal_line() -> None:
    field = PolygonField([], (0.0, 0.0, 10.0, 8.0))
    arrays = DomainArrays.from_domains([_domain("P", (5.0, 4.0))])
    result = free_space_coverage(field, arrays, 0.2)
    # 192 x 152 lattice points lie farther than 0.2 m from the walls (x 0.225 .. 9.775).
    assert result.free_count == 192 * 152
    share = 100.0 * result.covered_count / (192 * 152)
    assert result.describe() == (
        f"coverage: {share:.1f} % of the free space ({result.covered_count} of 29 184 disc "
        "centres at 0.05 m) lies at rest in some kept D"
    )


def test_the_free_test_is_the_field_s_distance_on_polygons_and_grids() -> None:
    """The compiled distance with its short cutoff calls free exactly the lattice points that
    the field's exact query says keep the disc clear."""
    ring = shapely.box(3, 0, 6, 3).difference(shapely.box(3.2, 0.2, 5.8, 2.8))
    polygons = PolygonField(
        [
            Obstacle("ring", "polygon", ring),
            Obstacle("post", "circle", shapely.Point(7.0, 2.0), 0.3),
        ],
        (-1.0, -1.0, 8.0, 4.0),
    )
    cells = np.full((50, 90), Cell.FREE, dtype=np.uint8)
    cells[10:20, 10:60] = Cell.OCCUPIED
    cells[30:33, 70:71] = Cell.OCCUPIED
    cells[40:, 80:] = Cell.UNKNOWN
    grid = GridField(OccupancyGrid(cells, GridTransform(0.1, (-1.0, -1.0), 0.3, cells.shape)))
    for field in (polygons, grid):
        for radius in (0.0, 0.185, 0.4):
            result = free_space_coverage(field, DomainArrays.from_domains([]), radius)
            points = result.points(np.ones_like(result.free))
            exact = (field.clearance(points, radius) > 0.0).reshape(result.free.shape)
            assert 0 < result.free_count < result.free.size
            np.testing.assert_array_equal(result.free, exact)
