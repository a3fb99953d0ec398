"""The line-of-sight shortcut that shortens every default plan: exact, with the robot radius."""

from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.world.spec import Voxels, WorldSpec
import numpy as np
import pytest
from random_worlds import random_voxels


@pytest.mark.parametrize('radius', [0.0, 0.3])
@pytest.mark.parametrize('seed', range(4))
def test_the_default_shortcut_never_touches_an_occupied_cell(radius, seed):
    spec = random_voxels(seed, radius)
    planner = Planner(spec)
    assert planner.config.shortcut                               # on by default
    start, goal = (1.0, 1.0, 1.0), (12.0, 12.0, 12.0)
    short = planner.plan(start, goal)
    graph = planner.plan(start, goal, planner.config.replace(shortcut=False))
    assert short.ok and graph.ok, (short.error, graph.error)
    # one-by-one FCL with the robot radius, not the batched test the shortcut used
    assert planner.collision.segments_free_reference(short.path[:-1], short.path[1:]).all()
    assert short.length <= graph.length + 1e-9
    np.testing.assert_allclose(short.path[[0, -1]], [start, goal])


def test_the_paper_preset_keeps_the_graphs_path():
    assert not PlannerConfig.preset('paper').shortcut


def test_the_shortcut_stops_where_it_is_at_its_deadline():
    from aco_planner.core.smoothing.shortcut import shortcut_path
    checked = []

    def free(p0, p1):                            # an empty world: every segment is free
        checked.append(len(p0))
        return np.ones(len(p0), dtype=bool)
    zigzag = np.array([[x, x % 2, 0.0] for x in range(40)], dtype=float)
    short = shortcut_path(zigzag, free)
    assert len(short) == 2 and np.array_equal(short, zigzag[[0, -1]])   # start to goal
    checked.clear()
    late = shortcut_path(zigzag, free, deadline=-np.inf)                  # already past
    assert np.array_equal(late, zigzag) and not checked                 # untouched, unasked


def test_the_compiled_shortcut_stops_at_its_deadline_too():
    from aco_planner.core.smoothing.shortcut import shortcut_path_voxels
    from aco_planner.core.collision.voxelgrid import VoxelGrid
    # out along y = 0 and back along y = 2 round a wall at y = 1 (x up to 99), in unit steps:
    # from the start the greedy step tries about a hundred vertices before one it sees
    vox = VoxelGrid.from_centers(np.array([[x, 1.0, 0.0] for x in range(-1, 100)]), 1.0)
    out = [[x, 0.0, 0.0] for x in range(101)] + [[101.0, 1.0, 0.0]]
    path = np.array(out + [[x, 2.0, 0.0] for x in range(100, -1, -1)], dtype=float)
    short = shortcut_path_voxels(path, vox, 0.0)
    assert len(short) <= 6 and np.array_equal(short[[0, -1]], path[[0, -1]])
    late = shortcut_path_voxels(path, vox, 0.0, deadline=-np.inf)       # already past
    # the clock stops each step at its first reading (the 63rd test, the 8th corner): most
    # vertices stay, and what was changed was checked
    assert len(late) > 150 and np.array_equal(late[[0, -1]], path[[0, -1]])
    assert vox.segments_free(late[:-1], late[1:], 0.0).all()


@pytest.mark.parametrize('radius', [0.0, 0.3])
@pytest.mark.parametrize('seed', range(3))
def test_the_benchmarks_any_angle_reference_is_free_and_no_longer_than_the_grid_route(
        radius, seed):
    from aco_planner.core.collision.checker import CollisionWorld
    from aco_planner.evaluation.astar_peer import AStarShortcut, path_length
    spec = random_voxels(seed, radius)
    peer = AStarShortcut(spec, robot_radius=radius)
    start, goal = (1.0, 1.0, 1.0), (12.0, 12.0, 12.0)
    grid, short = peer.plan(start, goal)
    theta, ref = peer.any_angle(start, goal)
    world = CollisionWorld(spec, robot_radius=radius)
    for path in (grid, short, theta, ref):
        assert len(path) >= 2
        np.testing.assert_allclose(path[[0, -1]], [start, goal])
        assert world.segments_free_reference(path[:-1], path[1:]).all()
    # Theta*'s parents only ever replace a grid route by a segment that is free
    assert path_length(theta) <= path_length(grid) + 1e-9
    assert path_length(ref) <= path_length(theta) + 1e-9
    assert path_length(short) <= path_length(grid) + 1e-9


def test_theta_star_goes_straight_where_nothing_is_in_the_way():
    from aco_planner.evaluation.astar_peer import AStarShortcut, path_length
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(20.0, 20.0, 20.0),
                     resolution=1.0, obstacles=(Voxels(np.array([[19.0, 19.0, 19.0]]), 1.0),))
    peer = AStarShortcut(spec)
    start, goal = (0.0, 0.0, 0.0), (17.0, 5.0, 11.0)
    grid, _ = peer.plan(start, goal)
    theta, _ = peer.any_angle(start, goal)
    assert np.isclose(path_length(theta), np.sqrt(17 ** 2 + 5 ** 2 + 11 ** 2))
    assert len(theta) == 2                                  # the start is every point's parent
    # the grid route has the octile length: 5 moves of sqrt(3), 6 of sqrt(2), 6 straight
    assert np.isclose(path_length(grid), 5 * np.sqrt(3) + 6 * np.sqrt(2) + 6)


def test_the_finer_reference_bends_between_grid_points_round_the_same_cubes():
    from aco_planner.core.collision.checker import CollisionWorld
    from aco_planner.evaluation.astar_peer import path_length
    from aco_planner.evaluation.finer import finer_reference
    # a wall x = 4, y <= 5 (cells up to 5.5), full height: the way round bends at its end,
    # x in 3.5 .. 4.5, y = 5.5, where the grid's points are half a cell off
    cells = np.array([[4, y, z] for y in range(6) for z in range(9)], dtype=float)
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(8.0, 8.0, 8.0), resolution=1.0,
                     obstacles=(Voxels(cells, 1.0),))
    start, goal = np.array([2.0, 2.0, 1.0]), np.array([6.0, 2.0, 7.0])
    coarse, fine = finer_reference(spec, start, goal, factor=3)
    world = CollisionWorld(spec)
    for path in (coarse, fine):           # free of the map's own cubes, from start to goal
        np.testing.assert_allclose(path[[0, -1]], [start, goal])
        assert world.segments_free_reference(path[:-1], path[1:]).all()
    # the shortest path round the wall's end, unfolded: 2 * |(1.5, 3.5)| + 1 across, 6 up
    best = np.hypot(2 * np.hypot(1.5, 3.5) + 1.0, 6.0)
    assert best - 1e-6 <= path_length(fine) < path_length(coarse) - 1e-3
    assert finer_reference(spec, start, goal, factor=3, max_points=1000) is None
    with pytest.raises(ValueError, match='odd'):
        finer_reference(spec, start, goal, factor=2)
    with pytest.raises(ValueError, match='unit voxels'):
        finer_reference(random_voxels(0, 0.0), start, goal)   # voxels off the grid's points
