"""MovingAI .3dmap maps as a world source: strict parsing, errors that name the line."""

from pathlib import Path
import re

from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.world.files import load_world
from aco_planner.core.world.mapfiles import load_3dmap, load_3dscen, occupied_cells, save_3dmap
from aco_planner.core.world.spec import Voxels, world_file_path, WorldError, WorldSpec
import numpy as np
from paths import MOVINGAI
import pytest

SHARED = MOVINGAI


def write(tmp_path, text, name='m.3dmap'):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_read_back_equal(tmp_path):
    rng = np.random.default_rng(3)
    centers = np.unique(rng.integers(0, [7, 5, 4], (30, 3)), axis=0).astype(float)
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(6.0, 4.0, 3.0), resolution=1.0,
                     obstacles=(Voxels(centers, 1.0),))
    path = tmp_path / 'round.3dmap'
    save_3dmap(spec, path)
    back = load_world(path)
    assert back.bounds_min == spec.bounds_min and back.bounds_max == spec.bounds_max
    assert back.resolution == 1.0 and back.obstacles == spec.obstacles
    assert back.source == str(path)
    assert path.read_text().splitlines()[0] == 'voxel 7 5 4'


@pytest.mark.parametrize('text, line, words', [
    ('', 1, 'empty file'),
    ('voxels 3 3 3\n', 1, 'header "voxel X Y Z"'),
    ('voxel 3 3\n', 1, 'expected 3 integers (the dimensions'),
    ('voxel 3 x 3\n', 1, 'expected 3 integers'),
    ('voxel 3 0 3\n', 1, 'must be >= 1'),
    ('voxel 3 3 3\n0 0 0\n1 1\n', 3, 'expected 3 integers (a voxel'),
    ('voxel 3 3 3\n0 0 0\n1 1 1 1\n', 3, 'got 4 field(s)'),
    ('voxel 3 3 3\n0 0 0\n\n1 1.5 1\n', 4, 'got a field that is not an integer'),
    ('voxel 3 3 3\n0 0 0\n2 3 0\n', 3, 'lies outside the dimensions of line 1'),
    ('voxel 3 3 3\n-1 0 0\n', 2, 'lies outside'),
])
def test_malformed_map_names_file_and_line(tmp_path, text, line, words):
    path = write(tmp_path, text)
    with pytest.raises(WorldError) as err:
        load_world(path)
    assert str(err.value).startswith(f'{path}:{line}: ')
    assert words in str(err.value)


def test_foreign_and_missing_files(tmp_path):
    path = tmp_path / 'bin.3dmap'
    path.write_bytes(b'\x89PNG\r\n\x1a\n\xff\xfe')
    with pytest.raises(WorldError, match='not a .3dmap file'):
        load_world(path)
    with pytest.raises(WorldError, match='cannot read'):
        load_world(tmp_path / 'missing.3dmap')


def test_scenarios_parse_and_errors_name_the_line(tmp_path):
    good = write(tmp_path, 'version 1\nm.3dmap\n0 0 0 2 1 1 2.8284 1.0\n', 'm.3dscen')
    (sc,) = load_3dscen(good)
    assert sc.start == (0.0, 0.0, 0.0) and sc.goal == (2.0, 1.0, 1.0) and sc.line == 3
    bad = write(tmp_path, 'version 1\nm.3dmap\n0 0 0 2 1 1 2.8\n', 'bad.3dscen')
    with pytest.raises(WorldError, match=r'bad.3dscen:3: expected 8 fields'):
        load_3dscen(bad)
    with pytest.raises(WorldError, match=r':1: expected "version 1"'):
        load_3dscen(write(tmp_path, 'version 2\n', 'v.3dscen'))


def test_world_file_names_a_map_by_its_suffix(tmp_path):
    assert world_file_path('Complex.3dmap') == Path('Complex.3dmap')
    assert world_file_path('paper_terrain').name == 'paper_terrain.yaml'


def test_plan_on_a_map_around_a_wall(tmp_path):
    # a wall x = 3 across the map but for a gap at y = 4: the route bends through it
    cells = [f'3 {y} {z}' for y in range(5) for z in range(3) if (y, z) != (4, 1)]
    path = write(tmp_path, 'voxel 7 5 3\n' + '\n'.join(cells) + '\n')
    spec = load_world(path)
    pl = Planner(spec, PlannerConfig(layering='geodesic', shortcut=False))
    r = pl.plan([0, 0, 1], [6, 0, 1])
    assert r.ok, r.error
    assert np.any(np.all(np.isclose(r.path, [3, 4, 1]), axis=1))
    assert pl.collision.segments_free_reference(r.path[:-1], r.path[1:]).all()
    # shortened (the default), it still goes through the gap, clear of every cube
    short = pl.plan([0, 0, 1], [6, 0, 1], pl.config.replace(shortcut=True))
    assert short.length < r.length
    assert pl.collision.segments_free_reference(short.path[:-1], short.path[1:]).all()


@pytest.mark.skipif(not (SHARED / 'Simple.3dmap').is_file(),
                    reason=f'{SHARED}/Simple.3dmap is absent: the MovingAI maps come with '
                           'the shared folder beside the checkout, not with the repository')
def test_movingai_simple_scenarios_never_longer_than_published():
    spec = load_world(SHARED / 'Simple.3dmap')
    scen = load_3dscen(SHARED / 'Simple.3dmap.3dscen')
    pl = Planner(spec)
    for sc in scen[::1250]:
        r = pl.plan(sc.start, sc.goal)
        assert r.ok, r.error
        # any-angle moves: never longer than the 26-connected optimum
        assert r.optimum <= sc.optimal_length + 1e-6
        free = pl.collision.segments_free_reference(r.path[:-1], r.path[1:])
        assert free.all()


def octomap_file(tmp_path, centers, size=0.05, free=None, name='t.bt'):
    from aco_planner.core.world.mapfiles import save_octomap
    path = tmp_path / name
    save_octomap(np.asarray(centers, float), size, path, free=free)
    return path


def test_octomap_leaves_become_cells_of_the_tree_resolution(tmp_path):
    # a 2 x 2 x 2 block of 5 cm cells is pruned into one 10 cm leaf: it comes back as 8 cells
    block = (np.indices((2, 2, 2)).reshape(3, -1).T + 0.5) * 0.05
    single = np.array([[0.425, 0.025, 0.025]])
    spec = load_world(octomap_file(tmp_path, np.vstack([block, single])))
    (vox,) = spec.obstacles
    assert vox.size == pytest.approx(0.05) and spec.resolution == pytest.approx(0.05)
    got = {tuple(np.round(c / 0.05 - 0.5).astype(int)) for c in vox.centers}
    want = {tuple(np.round(c / 0.05 - 0.5).astype(int)) for c in np.vstack([block, single])}
    assert got == want
    np.testing.assert_allclose(spec.bounds_min, [0, 0, 0], atol=1e-9)


def test_octomap_overrides_and_unknown_space(tmp_path):
    cells = np.array([[0.525, 0.525, 0.525]])
    grid = (np.indices((20, 20, 20)).reshape(3, -1).T + 0.5) * 0.05
    free = grid[np.linalg.norm(grid - cells[0], axis=1) > 1e-9][:4000]     # the rest unknown
    path = octomap_file(tmp_path, cells, free=free)
    spec = load_world(path, resolution=0.1, robot_radius=0.05)
    assert spec.resolution == 0.1 and spec.robot_radius == 0.05
    assert len(spec.obstacles[0].centers) == 1
    closed = load_world(path, unknown_is_occupied=True)
    # the tree's box: x cells 0..10 (the free ones, then the occupied one), 20 x 20 in y, z
    assert len(closed.obstacles[0].centers) == 11 * 20 * 20 - 4000      # all but the free
    with pytest.raises(WorldError, match=r"field 'resolution': must be > 0"):
        load_world(path, resolution=-1.0)
    with pytest.raises(WorldError, match=r"field 'bounds.max\[0\]'"):
        load_world(path, bounds_min=[0, 0, 0], bounds_max=[-1, 1, 1])


def test_truncated_and_foreign_octomap_files_are_named(tmp_path):
    good = octomap_file(tmp_path, [[0.025, 0.025, 0.025], [0.5, 0.5, 0.5]])
    cut = tmp_path / 'cut.bt'
    cut.write_bytes(good.read_bytes()[:40])
    for path in (cut, write(tmp_path, 'not a tree\n', 'x.bt'), write(tmp_path, 'x', 'y.ot')):
        with pytest.raises(WorldError) as err:
            load_world(path)
        assert str(err.value).startswith(f'{path}: ')


def test_planner_on_an_octomap_scan(tmp_path):
    # a wall of 5 cm cells across a 2 x 2 x 1 m box, with a 0.5 m hole: planned at 0.1 m
    g = np.indices((2, 40, 20)).reshape(3, -1).T
    wall = (g + [20, 0, 0] + 0.5) * 0.05
    hole = (np.abs(wall[:, 1] - 1.0) < 0.25) & (np.abs(wall[:, 2] - 0.5) < 0.25)
    corner = np.array([[0.025, 0.025, 0.025], [1.975, 1.975, 0.975]])   # bounds 2 x 2 x 1 m
    path = octomap_file(tmp_path, np.vstack([wall[~hole], corner]))
    spec = load_world(path, resolution=0.1, robot_radius=0.05)
    pl = Planner(spec)
    r = pl.plan([0.3, 0.3, 0.5], [1.7, 0.3, 0.5])
    assert r.ok and r.layering == 'geodesic', r.error
    assert pl.collision.segments_free_reference(r.path[:-1], r.path[1:]).all()
    crossing = r.path[np.argmin(np.abs(r.path[:, 0] - 1.05))]
    assert abs(crossing[1] - 1.0) < 0.25                        # through the hole


def octree_leaf_centres(points, res):
    """Return the centres and sizes of a real OctoMap's occupied leaves (octomap_server's)."""
    import octomap
    tree = octomap.OcTree(res)
    for _ in range(10):                         # equal children are pruned into their parent
        tree.updateNodes(np.asarray(points, dtype=float), True)
    leaves = [(leaf.getCoordinate(), leaf.getSize()) for leaf in tree.begin_leafs()
              if tree.isNodeOccupied(leaf)]
    return (np.array([c for c, _ in leaves], dtype=np.float32),    # as a PointCloud2 holds them
            np.array([s for _, s in leaves]))


def cell_set(points, res):
    return set(map(tuple, np.round(np.asarray(points) / res - 0.5).astype(int)))


def test_pruned_octomap_leaves_are_expanded_to_their_cells():
    res = 0.05
    block = (np.indices((4, 4, 4)).reshape(3, -1).T + [16, -32, 8] + 0.5) * res  # a 4^3 leaf
    pair = (np.indices((2, 2, 2)).reshape(3, -1).T + [-6, 2, 22] + 0.5) * res    # a 2^3 leaf
    single = np.array([[0.025, 0.025, 0.025], [-0.375, 0.225, 1.175], [0.675, 0.025, 0.125]])
    cells = np.vstack([block, pair, single])
    centres, sizes = octree_leaf_centres(cells, res)
    assert sorted(np.round(sizes / res).astype(int)) == [1, 1, 1, 2, 4]          # pruned
    for layout in ('auto', 'octree'):
        got, pruned = occupied_cells(centres, res, layout)
        assert pruned == 2 and len(got) == len(cells)
        assert cell_set(got, res) == cell_set(cells, res)
    got, pruned = occupied_cells(centres, res, 'uniform')   # one cell per leaf: holes
    assert pruned == 0 and len(got) == 5
    with pytest.raises(ValueError, match='more than 70'):
        occupied_cells(centres, res, 'octree', max_cells=70)


def test_clouds_that_are_no_octree_stay_uniform():
    rng = np.random.default_rng(5)
    ints = np.unique(rng.integers(1, 30, (200, 3)), axis=0).astype(float)   # .3dmap-like
    got, pruned = occupied_cells(ints, 1.0, 'auto')
    assert pruned == 0 and np.array_equal(got, ints)
    halves = ints + 0.5                                 # finest leaves only: the same either way
    assert np.array_equal(occupied_cells(halves, 1.0, 'auto')[0], halves)
    off = np.vstack([halves, [[3.2, 4.5, 5.5]]])        # a point on no lattice of the tree
    assert np.array_equal(occupied_cells(off, 1.0, 'auto')[0], off)
    with pytest.raises(ValueError, match=rf'1 of {len(off)} points are not centres .* \[3.2'):
        occupied_cells(off, 1.0, 'octree')
    far = np.vstack([halves, [[1e30, 2.0, 2.0], [-4e18, 2.0, 2.0]]])   # beyond any tree
    assert np.array_equal(occupied_cells(far, 1.0, 'auto')[0], far)
    with pytest.raises(ValueError, match='2 of .* points are not centres'):
        occupied_cells(far, 1.0, 'octree')
    with pytest.raises(ValueError, match='layout must be one of'):
        occupied_cells(off, 1.0, 'leaves')


def test_the_longest_route_of_a_tiled_map_is_planned(tmp_path):
    from aco_planner.core.collision.checker import CollisionWorld
    from aco_planner.evaluation.movingai import tile_map
    # a room with two walls, each with one hole at the far end from the other's: tiled 2 x 2,
    # the route from one corner to the opposite one winds through four rooms
    nx, ny, nz = 30, 24, 8
    cells = [(x, y, z) for x in (9, 20) for y in range(ny) for z in range(nz)
             if not (3 <= z <= 5 and ((x == 9 and 18 <= y <= 21) or (x == 20 and 2 <= y <= 5)))]
    base = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(nx - 1.0, ny - 1.0, nz - 1.0),
                     resolution=1.0, obstacles=(Voxels(np.array(cells, float), 1.0),))
    save_3dmap(base, tmp_path / 'rooms.3dmap')
    big, scen = tile_map(tmp_path / 'rooms.3dmap', (2, 2, 1), tmp_path / 'tiled', pairs=12)
    longest = max(load_3dscen(scen), key=lambda s: s.optimal_length)
    assert longest.optimal_length > nx + ny and longest.heuristic_ratio > 1.1   # it winds
    spec = load_world(big)
    r = Planner(spec).plan(longest.start, longest.goal)
    assert r.status.value == 'EXACT', r.error
    assert np.allclose(r.path[0], longest.start) and np.allclose(r.path[-1], longest.goal)
    assert CollisionWorld(spec).segments_free_reference(r.path[:-1], r.path[1:]).all()
    assert r.length <= longest.optimal_length + 1e-9           # any-angle, shortened


def test_the_vectorised_reader_equals_the_line_by_line_one(tmp_path):
    """A big map read at once gives the rows a line-by-line parse gives; bad lines are named."""
    rng = np.random.default_rng(3)
    rows = rng.integers(0, [40, 30, 20], (5000, 3))
    lines = [' '.join(map(str, r)) for r in rows]
    lines[10] = '  ' + lines[10] + '\t'                        # spacing is free
    lines.insert(20, '')                                       # so are blank lines
    path = tmp_path / 'big.3dmap'
    path.write_text('voxel 40 30 20\n' + '\n'.join(lines) + '\n')
    got = load_3dmap(path).obstacles[0].centers
    assert np.array_equal(got, rows.astype(float))
    for body, words in (('1 0 0 1\n1 1\n', ':2: expected 3 integers'),
                        ('1 0 0\n1 1 1e1\n', ':3: expected 3 integers'),
                        ('1 0 0\n1 1 +1\n0 0 40\n', ':4: the voxel lies outside')):
        bad = tmp_path / 'bad.3dmap'
        bad.write_text('voxel 40 30 20\n' + body)
        with pytest.raises(WorldError, match=re.escape(words)):
            load_3dmap(bad)
