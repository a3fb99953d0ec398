"""A minimum turn radius: corners become arcs, collision-free, no tighter than reported."""

import math

from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.smoothing.dense import densify
from aco_planner.core.smoothing.turns import round_corners
from aco_planner.core.world.files import load_world
from aco_planner.core.world.spec import Box, WorldSpec
import numpy as np
from paths import WORLDS
import pytest
from random_worlds import random_voxels


def turning(path):
    """Return, at each inner pose, its turning angle [rad] and the mean of its two spacings."""
    d = np.diff(path, axis=0)
    length = np.linalg.norm(d, axis=1)
    cos = np.einsum('ij,ij->i', d[:-1], d[1:]) / (length[:-1] * length[1:])
    return np.arccos(np.clip(cos, -1.0, 1.0)), 0.5 * (length[:-1] + length[1:])


@pytest.fixture(scope='module')
def paper():
    spec = load_world(WORLDS / 'paper_terrain.yaml')
    return spec, Planner(spec)


def test_a_corner_in_the_open_becomes_an_arc_of_the_radius():
    free = lambda a, b: np.ones(len(a), dtype=bool)        # noqa: E731 - nothing in the way
    path = np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [5.0, 5.0, 0.0]])
    out = round_corners(path, 1.0, 0.25, free)
    assert out.radius_min == pytest.approx(1.0)
    assert (out.corners, out.rounded) == (1, 1)
    np.testing.assert_allclose(out.path[[0, -1]], path[[0, -1]])
    arc = out.path[(out.path[:, 0] > 4.0 + 1e-9) & (out.path[:, 1] < 1.0 - 1e-9)]
    np.testing.assert_allclose(np.linalg.norm(arc - [4.0, 1.0, 0.0], axis=1), 1.0)
    length = np.linalg.norm(np.diff(out.path, axis=0), axis=1).sum()
    assert length == pytest.approx(8.0 + math.pi / 2, abs=0.01)   # two legs of 4, a quarter
    angle, spacing = turning(out.path)
    assert np.all(angle <= spacing / 1.0 * 1.01)


def test_a_straight_path_has_no_corner_and_radius_zero_changes_nothing():
    free = lambda a, b: np.ones(len(a), dtype=bool)        # noqa: E731
    line = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [3.0, 3.0, 3.0]])
    assert round_corners(line, 2.0, 0.5, free).radius_min == math.inf
    bent = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    np.testing.assert_array_equal(round_corners(bent, 0.0, 0.5, free).path, bent)


def test_a_corner_that_fits_no_arc_stays_a_corner_and_says_so():
    # nothing is free but the path's own legs: no arc fits, the corner is kept
    path = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [4.0, 4.0, 0.0]])

    def legs_only(a, b):
        on_x = (np.abs(a[:, 1]) < 1e-9) & (np.abs(b[:, 1]) < 1e-9)
        on_y = (np.abs(a[:, 0] - 4) < 1e-9) & (np.abs(b[:, 0] - 4) < 1e-9)
        return on_x | on_y
    out = round_corners(path, 1.0, 0.5, legs_only)
    assert out.radius_min == 0.0 and out.rounded == 0
    assert legs_only(out.path[:-1], out.path[1:]).all()


def test_min_turn_radius_on_the_paper_world(paper):
    """The issue's check: free, the turning angle <= spacing / 2 m (+10 %), <= 15 % longer."""
    spec, planner = paper
    plain = planner.plan(spec.start, spec.goal)
    turned = planner.plan(spec.start, spec.goal, PlannerConfig(min_turn_radius=2.0))
    assert plain.ok and turned.ok
    assert math.isnan(plain.turn_radius_min) and turned.turn_radius_min > 0.0
    path = turned.dense_path
    np.testing.assert_allclose(path[[0, -1]], [spec.start, spec.goal])
    assert planner.collision.segments_free_reference(path[:-1], path[1:]).all()
    angle, spacing = turning(path)
    assert np.all(angle <= spacing / 2.0 * 1.1), (angle / spacing * 2.0).max()
    assert turned.length <= 1.15 * plain.length
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= spec.resolution + 1e-9


@pytest.mark.parametrize('seed', range(3))
def test_rounded_paths_among_random_voxels_are_free_and_as_wide_as_reported(seed):
    spec = random_voxels(seed, 0.3)
    planner = Planner(spec)
    res = planner.plan((1.0, 1.0, 1.0), (12.0, 12.0, 12.0), PlannerConfig(min_turn_radius=1.5))
    assert res.ok, res.error
    path = res.dense_path
    assert planner.collision.segments_free_reference(path[:-1], path[1:]).all()
    assert 0.0 <= res.turn_radius_min
    if res.turn_radius_min > 0.0:
        angle, spacing = turning(path)
        assert np.all(angle <= spacing / res.turn_radius_min * 1.1 + 1e-9)


def test_a_tight_passage_rounds_as_far_as_fits():
    # a corridor 1 m wide along the bounds turning a right angle: a 5 m radius cannot fit
    walls = (Box(center=(4.5, 5.5, 1.0), size=(9.0, 9.0, 2.0)),)
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(10.0, 10.0, 2.0), resolution=0.2,
                     robot_radius=0.1, obstacles=walls)
    planner = Planner(spec)
    res = planner.plan((0.5, 0.5, 1.0), (9.5, 9.5, 1.0), PlannerConfig(min_turn_radius=5.0))
    assert res.ok, res.error
    assert res.turn_radius_min < 5.0
    path = res.dense_path
    assert planner.collision.segments_free_reference(path[:-1], path[1:]).all()


def test_the_rounding_keeps_a_preferred_clearance(paper):
    spec, planner = paper
    cfg = PlannerConfig(clearance=0.5, clearance_weight=2.0)
    plain = planner.report(planner.plan(spec.start, spec.goal, cfg), cfg)
    turned_cfg = cfg.replace(min_turn_radius=2.0)
    turned = planner.report(planner.plan(spec.start, spec.goal, turned_cfg), turned_cfg)

    def nearest(path):
        # finely sampled, away from the ends (on the ground: 0 whatever the path)
        fine = densify(path, 0.05)
        away = np.minimum(np.linalg.norm(fine - spec.start, axis=1),
                          np.linalg.norm(fine - spec.goal, axis=1)) > 1.5
        return planner.clearance.report.distances(fine[away]).min()
    assert nearest(turned.dense_path) >= min(nearest(plain.dense_path), 0.5) - 0.02


def test_a_leg_far_shorter_than_its_neighbours_becomes_one_pose():
    from aco_planner.core.smoothing.turns import _join_short
    # two chords of an arc with a 1 cm leg between them
    path = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.01, 0.0, 0.0], [2.0, 0.5, 0.0],
                     [3.0, 1.5, 0.0]])
    anywhere = lambda a, b: np.ones(len(a), dtype=bool)     # noqa: E731
    joined = _join_short(path, [], anywhere, lambda p: True)
    assert len(joined) == len(path) - 1
    np.testing.assert_array_equal(joined[[0, -1]], path[[0, -1]])
    # the new pose lies where the chords beside the leg meet: on both their lines
    assert abs(np.cross(joined[1] - path[0], path[1] - path[0])[2]) < 1e-9
    assert abs(np.cross(joined[1] - path[3], path[2] - path[3])[2]) < 1e-9
    nothing = lambda a, b: np.zeros(len(a), dtype=bool)     # noqa: E731
    np.testing.assert_array_equal(_join_short(path, [], nothing, lambda p: True), path)
    kept = _join_short(path, [path[2]], anywhere, lambda p: True)
    np.testing.assert_array_equal(kept, path)               # a corner kept stays
