"""The obstacle field (issue 16): the polygon field against shapely, its compiled bucket index
against the field, the grid field against the exact distance to its blocked squares, and the
two implementations against each other on the same geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from ballbotnav.geometry.grid_field import EXACT_BELOW, GridField
from ballbotnav.geometry.obstacle_kernels import ObstacleKernel, distances
from ballbotnav.geometry.obstacles import Obstacle, moving_kernel
from ballbotnav.geometry.occupancy import Cell, GridTransform, OccupancyGrid
from ballbotnav.geometry.polygon_field import PolygonField

RNG = np.random.default_rng(7)
L_SHAPE = shapely.Polygon([(0, 0), (2, 0), (2, 0.5), (0.5, 0.5), (0.5, 2), (0, 2)])
ROOM = shapely.box(3, 0, 6, 3).difference(shapely.box(3.2, 0.2, 5.8, 2.8))  # walls, a hole
BOUNDS = (-1.0, -1.0, 8.0, 4.0)


def _compiled(field, points, cutoff=5.0, times=None, moving=()):
    """The loop's distance (the compiled kernels) at points."""
    points = np.ascontiguousarray(points, dtype=float)
    times = np.zeros(len(points)) if times is None else np.asarray(times, dtype=float)
    out = np.empty(len(points))
    distances(ObstacleKernel(field.kernel(cutoff), moving_kernel(moving)), points, times, out)
    return out


def _walls(points, bounds=BOUNDS):
    xmin, ymin, xmax, ymax = bounds
    x, y = points[:, 0], points[:, 1]
    return np.maximum(np.minimum.reduce([x - xmin, y - ymin, xmax - x, ymax - y]), 0.0)


def test_polygon_distance_is_shapely_s_with_walls_holes_and_circles() -> None:
    post = Obstacle("post", "circle", shapely.Point(7.0, 2.0), 0.3)
    field = PolygonField(
        [Obstacle("L", "polygon", L_SHAPE), Obstacle("room", "polygon", ROOM), post], BOUNDS
    )
    points = RNG.uniform(-1.5, 8.5, size=(3000, 2))
    shapes = shapely.union_all([L_SHAPE, ROOM])
    want = np.minimum.reduce(
        [
            shapely.distance(shapes, shapely.points(points)),
            np.maximum(np.hypot(points[:, 0] - 7.0, points[:, 1] - 2.0) - 0.3, 0.0),
            _walls(points),
        ]
    )
    np.testing.assert_allclose(field.distance(points), want, atol=1e-12)
    inside_room = shapely.contains_xy(shapely.box(3.2, 0.2, 5.8, 2.8), points[:, 0], points[:, 1])
    assert (field.distance(points)[inside_room] > 0).all()  # the hole is free space
    assert (want == 0.0).sum() > 100  # points fell inside the L, the walls, off the bounds


def test_the_compiled_index_is_the_field_up_to_its_cutoff() -> None:
    post = Obstacle("post", "circle", shapely.Point(7.0, 2.0), 0.3)
    field = PolygonField(
        [Obstacle("L", "polygon", L_SHAPE), Obstacle("room", "polygon", ROOM), post], BOUNDS
    )
    points = RNG.uniform(-1.5, 8.5, size=(5000, 2))
    exact = field.distance(points)
    for cutoff in (0.3, 1.0):
        got = _compiled(field, points, cutoff)
        near = exact < cutoff
        np.testing.assert_allclose(got[near], exact[near], atol=1e-12)
        assert (got[~near] == cutoff).all()  # farther: the cutoff, a lower bound


def test_overlapping_polygons_and_a_bucket_inside_a_big_one_are_obstacle() -> None:
    big = shapely.box(0, 0, 6, 6)
    small = shapely.box(2, 2, 3, 7)  # overlaps the big one and sticks out of it
    field = PolygonField([Obstacle("big", "polygon", big), Obstacle("s", "polygon", small)])
    points = np.array([[3.0, 3.0], [2.5, 6.5], [2.5, 5.9], [0.01, 0.01], [7.0, 3.0], [2.5, 7.2]])
    np.testing.assert_allclose(_compiled(field, points, 0.3), [0, 0, 0, 0, 0.3, 0.2], atol=1e-12)


def test_the_compiled_cost_does_not_grow_with_the_number_of_obstacles() -> None:
    """10 000 small boxes spread over a large map list no more primitives in a bucket than
    10 of them spread as thinly: a point's work depends on its neighbourhood alone."""

    def field(n, side):
        corners = RNG.uniform(0, side, size=(n, 2))
        boxes = [shapely.box(x, y, x + 0.2, y + 0.2) for x, y in corners]
        return PolygonField.from_shapes(boxes, (0.0, 0.0, side + 1, side + 1))

    dense = field(10_000, 1000.0).kernel(0.5).polygons
    sparse = field(10, 30.0).kernel(0.5).polygons
    per_bucket = [int(np.diff(k.edge_start).max(initial=0)) for k in (dense, sparse)]
    assert max(per_bucket) <= 4 * 4  # at most a few boxes' four edges in any bucket


def _footprint_check_by_hand(field, footprints, radius):
    """check_footprints from every footprint's distance to every obstacle (no index)."""
    obstacles = field.obstacles
    gaps = np.array([shapely.distance(footprints, o.core) - o.inflation for o in obstacles]).T
    gaps = np.maximum(gaps, 0.0)
    touches = tuple(
        tuple(o.id for o, g in zip(obstacles, row, strict=True) if g <= radius) for row in gaps
    )
    box = shapely.bounds(footprints)
    xmin, ymin, xmax, ymax = field.bounds
    walls = np.min([box[:, 0] - xmin, box[:, 1] - ymin, xmax - box[:, 2], ymax - box[:, 3]], 0)
    return touches, np.minimum(walls, gaps.min(axis=1)), walls >= radius


@pytest.mark.parametrize("radius", [0.0, 0.185, 1.5])
def test_footprint_checks_are_every_obstacle_measured(radius: float) -> None:
    """check_footprints measures only the obstacles its bounds cannot rule out: the same
    touches, the same gaps to the last bit and the same bounds test as measuring every one,
    on a map with holes, a long wall (its ends far from where it is near), circles of several
    radii, and footprints everywhere: inside a hole, on the wall, off the bounds."""
    from ballbotnav.geometry.domains import DomainArrays

    bounds = (-1.0, -1.0, 30.0, 15.0)
    wall = shapely.box(0.0, 7.0, 28.0, 7.1)
    obstacles = [
        Obstacle("L", "polygon", L_SHAPE),
        Obstacle("room", "polygon", ROOM),
        Obstacle("wall", "polygon", wall),
        *(
            Obstacle(f"c{k}", "circle", shapely.Point(x, y), r)
            for k, (x, y, r) in enumerate(RNG.uniform([-1, -1, 0.05], [30, 15, 1.2], (12, 3)))
        ),
    ]
    field = PolygonField(obstacles, bounds)
    n = 3000
    heading = RNG.uniform(-np.pi, np.pi, n)
    arrays = DomainArrays(
        ids=tuple(map(str, range(n))),
        goal_position=RNG.uniform([-1.5, -1.5], [30.5, 15.5], (n, 2)),
        goal_velocity=np.zeros((n, 2)),
        heading=heading,
        semi_axes=RNG.uniform(0.05, 0.5, (n, 4)),
        cone_length=RNG.uniform(0.1, 1.0, n),
        outer_scale=RNG.uniform(1.0, 2.0, n),
        goal_set=np.full((n, 2), 0.05),
    )
    footprints = arrays.footprints(outer=True)
    check = field.check_footprints(footprints, radius)
    touches, gap, in_bounds = _footprint_check_by_hand(field, footprints, radius)
    assert check.touches == touches
    np.testing.assert_array_equal(check.gap, gap)
    np.testing.assert_array_equal(check.in_bounds, in_bounds)
    assert 100 < sum(map(bool, touches)) < n - 100 and (gap > 1.0).sum() > 100
    near_wall = np.abs(shapely.bounds(footprints)[:, 1] - 7.0) < 3.0
    assert (~in_bounds).sum() > 10 and ((gap > 1.0) & near_wall).any()
    # Other geometries (a point, an empty polygon) take the STRtree's own queries: alike.
    odd = np.array([*footprints[:50], shapely.Point(7.0, 2.0), shapely.Polygon()], dtype=object)
    other = field.check_footprints(odd, radius)
    assert other.touches[:50] == touches[:50]
    np.testing.assert_array_equal(other.gap[:50], gap[:50])
    assert other.touches[50] == tuple(o.id for o in obstacles if o.core.distance(
        shapely.Point(7.0, 2.0)) - o.inflation <= radius)  # fmt: skip


def test_moving_obstacles_are_where_they_have_moved_holes_included() -> None:
    ring = Obstacle("ring", "polygon", ROOM, velocity=(1.0, 0.0))
    disc = Obstacle("disc", "circle", shapely.Point(10.0, 0.0), 0.5, velocity=(0.0, 2.0))
    points = np.array([[4.5, 1.5], [5.5, 1.5], [10.0, 4.0], [3.1, 1.5]])
    times = np.array([0.0, 1.0, 2.0, 1.0])
    want = [min(o.distance(p, t) for o in (ring, disc)) for p, t in zip(points, times, strict=True)]
    got = _compiled(PolygonField([]), points, times=times, moving=[ring, disc])
    np.testing.assert_allclose(got, np.ravel(want), atol=1e-12)
    assert got[0] > 1.0 and got[2] == 0.0  # inside the hole: free; on the disc's way: hit


def _grid(blocked: np.ndarray, resolution: float, origin=(0.0, 0.0), yaw=0.0) -> OccupancyGrid:
    cells = np.where(blocked, Cell.OCCUPIED, Cell.FREE).astype(np.uint8)
    return OccupancyGrid(cells, GridTransform(resolution, origin, yaw, cells.shape))


def _squares(field: GridField) -> shapely.Geometry:
    """The blocked cells as one geometry, and the image's outside as a frame round it."""
    rows, cols = np.nonzero(field.blocked)
    squares = shapely.union_all(field._squares(rows, cols))
    outline = shapely.Polygon(field.transform.corners)
    frame = outline.buffer(1000.0, join_style="mitre").difference(outline)
    return shapely.union(squares, frame)


@pytest.mark.parametrize("yaw", [0.0, 0.4])
def test_grid_distance_is_exact_near_obstacles_and_a_close_lower_bound_beyond(yaw: float) -> None:
    blocked = RNG.random((40, 60)) < 0.04  # speckle: single cells
    blocked[10:12, 5:50] = True  # a wall
    grid = _grid(blocked, 0.05, origin=(-1.0, 2.0), yaw=yaw)
    field = GridField(grid)
    exact_set = _squares(field)
    points = field.transform.from_grid(RNG.uniform(-0.2, 3.2, size=(4000, 2)) * [1.0, 0.7])
    exact = shapely.distance(exact_set, shapely.points(points))
    got = field.distance(points)
    assert exact.max() < EXACT_BELOW
    np.testing.assert_allclose(got, exact, atol=2e-4)  # the lattice is float32
    assert (got <= exact + 1e-9).all()  # never more than the truth: nothing is shrunk
    np.testing.assert_allclose(_compiled(field, points), got, atol=1e-6)  # the loop agrees
    # Far from everything, a lower bound within sqrt(2) half-cells.
    hall = np.zeros((400, 400), dtype=bool)
    hall[200, 200] = True
    open_field = GridField(_grid(hall, 0.05, yaw=yaw))
    far = open_field.transform.from_grid(RNG.uniform(2.5, 7.5, size=(2000, 2)))
    truth = shapely.distance(_squares(open_field), shapely.points(far))
    bound = open_field.distance(far)
    assert truth.min() > EXACT_BELOW
    assert (bound <= truth + 1e-9).all() and (bound >= truth - open_field.slack).all()
    assert open_field.slack < 0.71 * open_field.resolution


def test_a_single_speckle_cell_is_an_obstacle() -> None:
    blocked = np.zeros((50, 50), dtype=bool)
    blocked[25, 25] = True
    field = GridField(_grid(blocked, 0.04))
    centre = field.transform.cell_centres(25, 25)
    assert field.distance(centre[None])[0] == 0.0
    assert field.distance((centre + np.array([0.1, 0.0]))[None])[0] == pytest.approx(0.08, abs=1e-4)


def test_unknown_cells_are_obstacles_unless_told_otherwise() -> None:
    cells = np.full((20, 20), Cell.FREE, dtype=np.uint8)
    cells[:, 10:] = Cell.UNKNOWN
    grid = OccupancyGrid(cells, GridTransform(0.1, (0.0, 0.0), 0.0, cells.shape))
    point = np.array([[0.5, 1.0]])
    assert GridField(grid).distance(point)[0] == pytest.approx(0.5, abs=0.04)
    assert GridField(grid, unknown_free=True).distance(point)[0] == pytest.approx(0.5, abs=0.04)
    inside = np.array([[1.5, 1.0]])
    assert GridField(grid).distance(inside)[0] == 0.0
    assert GridField(grid, unknown_free=True).distance(inside)[0] > 0.4  # the image's edge


def _aligned_map():
    """Boxes on cell boundaries and their grid at 5 cm: rasterising them is exact."""
    boxes = [
        shapely.box(1.0, 1.0, 2.5, 1.2),
        shapely.box(3.0, 0.5, 3.2, 2.5),
        shapely.box(0.4, 2.0, 1.0, 2.6),
    ]
    bounds = (0.0, 0.0, 5.0, 3.0)
    res = 0.05
    centres_u = (np.arange(100) + 0.5) * res
    centres_v = (np.arange(60) + 0.5) * res
    uu, vv = np.meshgrid(centres_u, centres_v[::-1])
    blocked = shapely.contains_xy(shapely.union_all(boxes), uu, vv)
    return PolygonField.from_shapes(boxes, bounds), GridField(_grid(blocked, res))


def test_the_two_fields_answer_alike_on_the_same_geometry() -> None:
    """A grid rasterised from a polygon map: distances within half a cell (and never more
    than the polygon's), footprint checks alike, free regions alike."""
    polygons, grid = _aligned_map()
    points = RNG.uniform(0.0, [5.0, 3.0], size=(4000, 2))
    exact, lower = polygons.distance(points), grid.distance(points)
    assert (lower <= exact + 1e-9).all()
    assert (lower >= exact - 0.5 * grid.resolution).all()
    segments = RNG.uniform(0.0, [5.0, 3.0], size=(300, 2, 2))
    a, b = segments[:, 0], segments[:, 1]
    exact_seg, lower_seg = polygons.segment_distance(a, b), grid.segment_distance(a, b)
    assert (lower_seg <= exact_seg + 1e-9).all() and (
        lower_seg >= exact_seg - 0.5 * grid.resolution
    ).all()
    discs = shapely.buffer(shapely.points(RNG.uniform(0.3, [4.7, 2.7], size=(200, 2))), 0.3)
    p, g = polygons.check_footprints(discs, 0.1), grid.check_footprints(discs, 0.1)
    clear_band = (
        np.abs(p.gap - 0.1) > 0.5 * grid.resolution
    )  # decisions may differ only near the edge
    assert ((p.gap <= 0.1) == (g.gap <= 0.1))[clear_band].all()
    assert (g.gap <= p.gap + 1e-9).all()
    for radius in (0.185, 0.3):
        region_p, region_g = polygons.free_region(radius), grid.free_region(radius)
        assert region_g.difference(region_p).area < 1e-3  # the grid's region is inside
        # ... smaller by at most a cell all along its edge (its level keeps 3/4 of one).
        assert region_p.difference(region_g).area < region_p.length * grid.resolution


def test_footprint_checks_name_what_they_touch() -> None:
    chair = Obstacle("chair", "polygon", shapely.box(2.0, 2.0, 2.4, 2.4))
    blocked = np.zeros((60, 100), dtype=bool)
    blocked[30:32, :] = True  # a wall across at v = 1.4-1.5 m
    grid = GridField(_grid(blocked, 0.05), obstacles=[chair])
    discs = shapely.buffer(shapely.points([[2.2, 2.65], [1.0, 1.25], [4.0, 2.5], [1.0, 2.9]]), 0.2)
    check = grid.check_footprints(discs, 0.1)
    assert check.touches == (("chair",), ("occupied cells",), (), ())
    assert not check.in_bounds[3] and check.in_bounds[:3].all()
    names = grid.nearest(np.array([[2.2, 2.7], [1.0, 1.2]])).names
    assert names == ("chair", "occupied cells")


def test_rays_stop_where_the_disc_touches() -> None:
    field = PolygonField.from_shapes([shapely.box(0, 2, 10, 3)], (-1.0, 0.0, 11.0, 5.0))
    length = field.ray_free_length([[5.0, 1.0], [5.0, 1.0]], [[0.0, 1.0], [0.0, -1.0]], 0.2)
    np.testing.assert_allclose(length, [0.8, 0.8], atol=2e-4)
    assert math.isclose(field.ray_free_length([[5.0, 1.9]], [[0.0, 1.0]], 0.2)[0], 0.0)
