"""Exact obstacle geometry (circles as circles, polygons by their edges) against shapely."""

from __future__ import annotations

import math

import numpy as np
import shapely

from ballbotnav.geometry.world import Obstacle, ObstacleGeometry

RNG = np.random.default_rng(7)
L_SHAPE = shapely.Polygon([(0, 0), (2, 0), (2, 0.5), (0.5, 0.5), (0.5, 2), (0, 2)])


def test_polygon_distance_is_shapely_s_and_zero_inside() -> None:
    geometry = ObstacleGeometry.from_obstacles([Obstacle("L", "polygon", L_SHAPE)])
    points = RNG.uniform(-1.0, 3.0, size=(500, 2))
    want = shapely.distance(L_SHAPE, shapely.points(points))
    np.testing.assert_allclose(geometry.distance(points), want, atol=1e-12)
    assert (geometry.distance(points)[want == 0.0] == 0.0).all()
    assert (want == 0.0).sum() > 20  # some points fell inside the L (not its hull)


def test_a_circle_is_exact_where_its_drawn_polygon_is_not() -> None:
    post = Obstacle("post", "circle", shapely.Point(1.0, 2.0), 0.3)
    geometry = ObstacleGeometry.from_obstacles([post])
    angles = RNG.uniform(0.0, 2 * math.pi, size=100)
    on = np.c_[1.0 + 0.3 * np.cos(angles), 2.0 + 0.3 * np.sin(angles)]
    np.testing.assert_allclose(geometry.distance(on), 0.0, atol=1e-12)
    np.testing.assert_allclose(geometry.distance(on + 0.5 * (on - [1.0, 2.0]) / 0.3), 0.5)
    # The 64-gon drawn for it lies inside the circle: off the vertices it is further away.
    drawn = shapely.distance(post.shape, shapely.points(on))
    assert drawn.max() > 1e-4


def test_moving_obstacles_are_where_they_have_moved_and_nearest_counts() -> None:
    box = shapely.box(0.0, 0.0, 1.0, 1.0)
    obstacles = [
        Obstacle("box", "polygon", box, velocity=(1.0, 0.0)),
        Obstacle("disc", "circle", shapely.Point(10.0, 0.0), 0.5, velocity=(0.0, 2.0)),
    ]
    geometry = ObstacleGeometry.from_obstacles(obstacles)
    points = np.array([[3.5, 0.5], [3.5, 0.5], [10.0, 4.0]])
    np.testing.assert_allclose(geometry.distance(points, [0.0, 2.0, 2.0]), [2.5, 0.5, 0.0])
    assert ObstacleGeometry.from_obstacles([]).distance(points).tolist() == [math.inf] * 3
