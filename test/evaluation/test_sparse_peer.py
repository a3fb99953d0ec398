"""The sparse peer: the dense A* + shortcut's paths, with memory that follows the search."""

from aco_planner.core.world.mapfiles import load_3dmap, load_3dscen
from aco_planner.core.world.spec import Voxels, WorldSpec
from aco_planner.evaluation.astar_peer import AStarShortcut
from aco_planner.evaluation.movingai import sample_scenarios
from aco_planner.evaluation.sparse_peer import peer_figures, SparseAStarShortcut
import numpy as np
from paths import MOVINGAI
import pytest


def wall_world():
    # a wall across x = 10 with one gap at y = 17, z = 2 (voxels are the grid's cells)
    cells = [(10, y, z) for y in range(20) for z in range(6) if (y, z) != (17, 2)]
    return WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(19.0, 19.0, 5.0), resolution=1.0,
                     obstacles=(Voxels(np.asarray(cells, float), 1.0),))


def test_the_sparse_peer_finds_the_dense_peer_s_paths_through_a_gap():
    spec = wall_world()
    sparse, dense = SparseAStarShortcut(spec), AStarShortcut(spec)
    for start, goal in (((1.0, 1.0, 1.0), (18.0, 2.0, 4.0)), ((0.0, 19.0, 0.0), (19.0, 0.0, 5.0))):
        (sg, ss), (dg, ds) = sparse.plan(start, goal), dense.plan(start, goal)
        assert np.array_equal(sg, dg) and np.array_equal(ss, ds)
        assert [10.0, 17.0, 2.0] in sg.tolist()              # through the gap
        assert sparse.closed > 0


def test_a_sealed_goal_has_no_sparse_path():
    cells = [(x, y, z) for x in range(3, 6) for y in range(3, 6) for z in range(3, 6)
             if (x, y, z) != (4, 4, 4)]
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(9.0, 9.0, 9.0), resolution=1.0,
                     obstacles=(Voxels(np.asarray(cells, float), 1.0),))
    grid_path, short = SparseAStarShortcut(spec).plan((0.0, 0.0, 0.0), (4.0, 4.0, 4.0))
    assert len(grid_path) == 0 and len(short) == 0


def test_the_sparse_peer_refuses_a_robot_radius_or_an_off_lattice_map():
    spec = wall_world()
    with pytest.raises(ValueError):
        SparseAStarShortcut(WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(19.0, 19.0, 5.0),
                                      resolution=1.0, robot_radius=0.3,
                                      obstacles=spec.obstacles))
    with pytest.raises(ValueError):
        SparseAStarShortcut(WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(19.0, 19.0, 5.0),
                                      resolution=1.0, obstacles=(Voxels(
                                          np.array([[3.5, 3.0, 3.0]]), 1.0),)))


@pytest.mark.skipif(not (MOVINGAI / 'Complex.3dmap').is_file(),
                    reason='the shared MovingAI maps are not on this machine')
def test_on_complex_the_sparse_peer_s_lengths_are_the_dense_peer_s():
    path = MOVINGAI / 'Complex.3dmap'
    spec = load_3dmap(path)
    sparse, dense = SparseAStarShortcut(spec), AStarShortcut(spec)
    for sc in sample_scenarios(load_3dscen(str(path) + '.3dscen'), 8, seed=3):
        (sg, ss), (dg, ds) = sparse.plan(sc.start, sc.goal), dense.plan(sc.start, sc.goal)
        assert np.array_equal(sg, dg) and np.array_equal(ss, ds)


def test_peer_figures_of_a_map_file(tmp_path):
    from aco_planner.evaluation.scale import write_map
    cells = np.array([(10, y, z) for y in range(20) for z in range(6) if (y, z) != (17, 2)])
    world = tmp_path / 'wall.3dmap'
    write_map(world, (20, 20, 6), cells)
    got = peer_figures(str(world), (1.0, 1.0, 1.0), (18.0, 2.0, 4.0))
    assert got['found'] and got['peer_length'] <= got['peer_grid_length']
    assert got['peer_s'] > 0 and got['closed'] > 0 and got['peak_rss_mib'] > 0
