"""Dense paths: the corners kept exactly, every step at most path_spacing."""

from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.smoothing.dense import densify
from aco_planner.core.world.files import load_world
import numpy as np
from paths import WORLDS
import pytest


def contains_in_order(dense, corners):
    at = 0
    for c in corners:
        hits = np.flatnonzero(np.all(dense[at:] == c, axis=1))
        if len(hits) == 0:
            return False
        at += int(hits[0])
    return True


@pytest.mark.parametrize('spacing', [0.3, 1.0, 2.5])
def test_densify_keeps_the_corners_and_bounds_the_steps(spacing):
    rng = np.random.default_rng(1)
    path = np.cumsum(rng.normal(size=(12, 3)), axis=0)
    dense = densify(path, spacing)
    steps = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    assert steps.max() <= spacing + 1e-12 and steps.min() > 0.0
    assert contains_in_order(dense, path)
    # each segment in equal pieces: the same length as the path
    assert steps.sum() == pytest.approx(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def test_densify_with_no_spacing_and_a_cap():
    path = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    np.testing.assert_array_equal(densify(path, 0.0), path)
    assert len(densify(path, 1e-6, max_points=101)) == 101


def test_a_plans_dense_path_is_at_the_resolution_by_default_and_its_corners_otherwise():
    spec = load_world(WORLDS / 'paper_terrain.yaml')
    planner = Planner(spec)
    res = planner.plan(spec.start, spec.goal)
    assert res.path_spacing == spec.resolution
    steps = np.linalg.norm(np.diff(res.dense_path, axis=0), axis=1)
    assert steps.max() <= spec.resolution + 1e-12
    assert contains_in_order(res.dense_path, res.path)
    assert planner.collision.segments_free(res.dense_path[:-1], res.dense_path[1:]).all()
    corners = planner.plan(spec.start, spec.goal, PlannerConfig(path_spacing=0.0))
    np.testing.assert_array_equal(corners.dense, corners.path)
    half = planner.plan(spec.start, spec.goal, PlannerConfig(path_spacing=0.25))
    assert np.linalg.norm(np.diff(half.dense_path, axis=0), axis=1).max() <= 0.25 + 1e-12
    assert len(half.to_dict()['dense_path']) == len(half.dense_path)


@pytest.mark.parametrize('bad', [-0.5, -2.0])
def test_path_spacing_is_minus_one_or_not_negative(bad):
    with pytest.raises(ValueError, match='path_spacing'):
        PlannerConfig(path_spacing=bad)
