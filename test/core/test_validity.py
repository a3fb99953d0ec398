"""Whether a given path is valid on a world (Nav2's IsPathValid, answered by the core)."""

from aco_planner.core.planner import Planner
from aco_planner.core.validity import invalid_poses
from aco_planner.core.world.files import load_world
import numpy as np
from paths import WORLDS
import pytest
from random_worlds import random_voxels


@pytest.fixture(scope='module')
def paper():
    spec = load_world(WORLDS / 'paper_terrain.yaml')
    return spec, Planner(spec)


def test_the_planners_own_path_is_valid(paper):
    spec, planner = paper
    res = planner.plan(spec.start, spec.goal)
    assert len(invalid_poses(res.dense_path, spec, planner.collision)) == 0


def test_a_line_through_the_hills_is_invalid_at_the_poses_in_them(paper):
    spec, planner = paper
    line = np.stack([np.linspace(0, 20, 81), np.full(81, 10.0), np.zeros(81)], axis=1)
    bad = invalid_poses(line, spec, planner.collision)
    inside = np.flatnonzero(~planner.collision.points_free(line))
    assert len(inside) > 0 and set(inside) <= set(bad.tolist())
    # a pose before one in a hill begins a segment into it
    assert inside[0] - 1 in bad


def test_poses_outside_the_map_or_not_finite_and_the_segments_to_them(paper):
    spec, planner = paper
    path = np.array([[10.0, 10.0, 15.0], [10.0, 10.0, 19.0], [10.0, 10.0, 25.0],
                     [12.0, 10.0, 15.0], [np.nan, 10.0, 15.0], [14.0, 10.0, 15.0]])
    assert invalid_poses(path, spec, planner.collision).tolist() == [1, 2, 3, 4]
    assert invalid_poses(np.zeros((0, 3)), spec, planner.collision).tolist() == []


@pytest.mark.parametrize('seed', range(3))
def test_the_batched_check_equals_a_pose_by_pose_reference(seed):
    """Random paths over random voxels (radius 0.3): the same indices as one-by-one FCL."""
    spec = random_voxels(seed, 0.3)
    planner = Planner(spec)
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1.0, 14.0, size=(60, 3))              # some outside [0, 13]^3
    pts[rng.integers(0, 60, 3), rng.integers(0, 3, 3)] = np.nan
    got = invalid_poses(pts, spec, planner.collision).tolist()
    lo, hi = np.asarray(spec.bounds_min), np.asarray(spec.bounds_max)

    def pose_ok(p):
        return (bool(np.all(np.isfinite(p))) and bool(np.all((p >= lo) & (p <= hi)))
                and bool(planner.collision.segments_free_reference(p[None], p[None])[0]))
    ok = [pose_ok(p) for p in pts]
    want = [i for i in range(len(pts))
            if not ok[i] or (i + 1 < len(pts) and (not ok[i + 1] or not bool(
                planner.collision.segments_free_reference(pts[i][None], pts[i + 1][None])[0])))]
    assert got == want
