"""The world grid, its regions and the snapping of start and goal to free grid points."""

import math

from aco_planner.core.collision.checker import CollisionWorld
from aco_planner.core.grid.region import box_region, ellipse_region, Region
from aco_planner.core.grid.snapping import nearest_free_within, snap
from aco_planner.core.grid.workspace import Grid
from aco_planner.core.world.spec import parse_world
import numpy as np
import pytest

WALL = {'bounds': {'min': [0, 0, 0], 'max': [10, 6, 6]}, 'resolution': 1,
        'obstacles': [{'type': 'box', 'center': [5, 3, 3], 'size': [1.2, 6, 6]}]}


@pytest.fixture(scope='module')
def world():
    spec = parse_world(WALL)
    return Grid(spec.bounds_min, spec.bounds_max, spec.resolution), CollisionWorld(spec)


def test_grid_points_and_indices_round_trip():
    g = Grid((-1.0, 0.0, 2.0), (3.0, 2.0, 3.0), 0.5)
    assert g.shape == (9, 5, 3) and g.size == 135
    idx = np.array([[0, 0, 0], [8, 4, 2], [3, 1, 1]])
    assert np.allclose(g.point(idx), [[-1, 0, 2], [3, 2, 3], [0.5, 0.5, 2.5]])
    assert np.array_equal(g.nearest_index(g.point(idx) + 0.2), idx)
    assert g.all_points().shape == (9, 5, 3, 3)


def test_regions_hold_what_they_promise():
    g = Grid((0.0, 0.0, 0.0), (20.0, 20.0, 20.0), 1.0)
    r = box_region(g, np.array([2, 3, 4]), np.array([5, 1, 4]), 2)
    assert r.lo.tolist() == [0, 0, 2] and r.hi.tolist() == [7, 5, 6]
    assert r.shape == (8, 6, 5) and r.size == 240
    assert r.union(Region(np.array([9, 9, 9]), np.array([9, 9, 9]))).contains(r)
    # every point of the ellipsoid |p - s| + |p - g| <= L lies in its region
    s, e, length = np.array([3.0, 4.0, 5.0]), np.array([12.0, 9.0, 6.0]), 14.0
    er = ellipse_region(g, s, e, length, pad_cells=0)
    pts = np.random.default_rng(3).uniform(0, 20, (20000, 3))
    inside = pts[np.linalg.norm(pts - s, axis=1) + np.linalg.norm(pts - e, axis=1) <= length]
    lo, hi = er.bounds(g)
    assert len(inside) > 100 and np.all(inside >= lo - 1) and np.all(inside <= hi + 1)
    assert np.all(np.floor(inside.min(axis=0)) >= lo - 1e-9)
    assert np.all(np.ceil(inside.max(axis=0)) <= hi + 1e-9)


def test_snap_picks_the_nearest_free_joinable_point(world):
    grid, collision = world
    assert snap(grid, collision, [2.0, 3.0, 3.0]).tolist() == [2, 3, 3]      # its own
    got = snap(grid, collision, [3.4, 3.2, 3.0])
    assert got.tolist() == [3, 3, 3]
    # next to the wall: the nearest grid point lies behind it, the join would cross it
    assert snap(grid, collision, [5.7, 3.0, 3.0]).tolist() == [6, 3, 3]
    assert snap(grid, collision, [4.1, 3.0, 3.0], search_cells=1).tolist() == [4, 3, 3]


def test_nearest_free_within_the_tolerance(world):
    grid, collision = world
    inside = [5.0, 3.0, 3.0]                     # in the wall; free points at x = 4 and 6
    assert nearest_free_within(grid, collision, inside, 0.9, 10 ** 6) is None
    got = nearest_free_within(grid, collision, inside, 1.0, 10 ** 6)
    assert got is not None and math.dist(got, inside) == pytest.approx(1.0)
    assert collision.point_free(got)
