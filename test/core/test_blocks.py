"""Block-sparse arrays: paged per-point arrays and brick occupancy answer as dense ones do."""

from aco_planner.core import blocks
from aco_planner.core.collision.voxelgrid import VoxelGrid
from aco_planner.core.compiled import njit
from aco_planner.core.layering import graphs
from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.result import PlanStatus
from aco_planner.core.search.state import SearchMemory
from aco_planner.core.warmup import warm_for
from aco_planner.core.world.spec import Voxels, WorldSpec
import numpy as np
import pytest


@njit(cache=False)        # (a test's loop: numba's per-file cache would keep stale callees)
def _walk(a, idx, values):
    """Add values[t] at idx[t] through the compiled accessors; return what each read saw."""
    seen = np.empty(idx.shape[0])
    for t in range(idx.shape[0]):
        blocks.st(a, idx[t], blocks.ld(a, idx[t]) + values[t])
        seen[t] = blocks.ld(a, idx[t])
    return seen


def test_a_paged_array_reads_and_writes_as_a_dense_one():
    rng = np.random.default_rng(1)
    n = 200_000
    idx = rng.integers(0, n, 5000)
    values = rng.random(5000)
    dense = np.zeros(n)
    paged = blocks.paged_array(n, np.float64,
                               np.zeros((blocks.paged_pages(n) + 1, blocks.PAGE)))
    assert np.array_equal(_walk(dense, idx, values), _walk(paged, idx, values))
    probe = rng.integers(0, n, 3000)
    assert np.array_equal(blocks.gather(paged, probe), dense[probe])
    blocks.scatter(paged, idx[:100], 0.0)
    dense[idx[:100]] = 0.0
    assert np.array_equal(blocks.gather(paged, np.arange(n)), dense)
    assert not blocks.overflowed(paged)


@njit(cache=False)
def _walk3(a, idx, values, shape):
    """As _walk, through the accessors by coordinates (ld3, st3, ldc); return what each saw."""
    ny, nz = shape[1], shape[2]
    seen = np.empty(idx.shape[0])
    for t in range(idx.shape[0]):
        v = idx[t]
        i, j, k = v // (ny * nz), (v // nz) % ny, v % nz
        blocks.st3(a, i, j, k, blocks.ldc(a, v, i, j, k) + values[t])
        seen[t] = blocks.ld3(a, i, j, k) + blocks.ld(a, v)
    return seen


def test_a_3d_paged_array_holds_bricks_and_reads_as_a_dense_one():
    shape = (300, 41, 70)
    n = int(np.prod(shape))
    rng = np.random.default_rng(3)
    idx = rng.integers(0, n, 4000)
    values = rng.random(4000)
    dense = np.zeros(n)
    expected = np.empty(len(idx))
    for t, (v, x) in enumerate(zip(idx, values)):
        dense[v] += x
        expected[t] = 2 * dense[v]
    pool = np.zeros((len(np.unique(idx)) + 1, blocks.PAGE))
    paged = blocks.paged_array(n, np.float64, pool, shape)
    assert np.array_equal(_walk3(paged, idx, values, np.array(shape)), expected)
    assert np.array_equal(blocks.gather(paged, np.arange(n)), dense)
    # a band along a diagonal, two points thick: its pages are its 8 x 8 x 8 bricks
    band = np.array([(i, i // 8 + d, 5) for i in range(300) for d in (0, 1)])
    flat = np.ravel_multi_index(band.T, shape)
    diag = blocks.paged_array(n, np.uint8, np.zeros((100, blocks.PAGE), np.uint8), shape)
    blocks.scatter(diag, flat, 1)
    assert blocks.pages_used(diag) == len(np.unique(band >> 3, axis=0)) < 50
    assert blocks.gather(diag, flat).all()


def test_pages_are_taken_on_the_first_non_zero_write_only():
    n = 10 * blocks.PAGE
    paged = blocks.paged_array(n, np.uint8, np.zeros((4, blocks.PAGE), np.uint8))
    blocks.scatter(paged, np.arange(n), 0)                  # zeros: no page
    assert blocks.pages_used(paged) == 0
    blocks.scatter(paged, [5, 6, blocks.PAGE + 1], 3)        # two pages
    assert blocks.pages_used(paged) == 2 and blocks.get1(paged, 6) == 3


def test_a_full_pool_drops_the_write_and_says_so():
    n = 10 * blocks.PAGE
    paged = blocks.paged_array(n, np.float64, np.zeros((3, blocks.PAGE)))   # 2 pages
    seen = _walk(paged, np.array([0, blocks.PAGE, 5 * blocks.PAGE]), np.ones(3))
    assert seen.tolist() == [1.0, 1.0, 0.0]                  # the third page: no room
    assert blocks.overflowed(paged) and blocks.pages_used(paged) == 2
    with pytest.raises(ValueError, match='pool'):
        blocks.paged_array(n, np.float64, np.zeros((3, 7)))


def _random_cells(rng, shape, count):
    return np.unique(np.stack([rng.integers(0, s, count) for s in shape], axis=1), axis=0)


def test_a_brick_occupancy_holds_the_cells_and_proves_only_empty_boxes_empty():
    rng = np.random.default_rng(2)
    shape = (100, 61, 83)
    cells = _random_cells(rng, shape, 40)
    occ = blocks.brick_occupancy(cells, shape)
    dense = np.zeros(shape, np.uint8)
    dense[tuple(cells.T)] = 1
    got = blocks.occupied_cells(occ)
    assert sorted(map(tuple, got.tolist())) == sorted(map(tuple, cells.tolist()))
    assert np.array_equal(blocks.dense_crop(occ, (0, 0, 0), shape), dense)
    assert np.array_equal(blocks.dense_crop(occ, (3, -2, 9), (30, 10, 70)),
                          dense[3:30, 0:10, 9:70])
    assert occ[1].shape[0] == 1 + len(np.unique(cells >> blocks.BRICK_SHIFT, axis=0))
    proven = 0
    for _ in range(400):
        a = np.array([rng.integers(0, s) for s in shape])
        b = np.minimum(a + rng.integers(1, 20, 3), shape)
        empty = blocks.box_empty(occ, None, *a, *b)
        if empty:
            proven += 1
            assert not dense[a[0]:b[0], a[1]:b[1], a[2]:b[2]].any()
    assert proven > 0                                        # (some boxes meet no brick)
    far = blocks.brick_occupancy(np.array([[0, 0, 0]]), shape)
    b = blocks.BRICK
    assert blocks.box_empty(far, None, b, b, b, 100, 61, 83)
    assert not blocks.box_empty(far, None, 0, 0, 0, 1, 1, 1)


def _lattice_world(rng, n=160):
    return rng.integers(0, 30, (n, 3)) + 0.5


@pytest.mark.parametrize('radius', [0.0, 0.35, 1.7])
def test_a_voxel_grid_in_bricks_answers_as_the_dense_bitmap(radius):
    rng = np.random.default_rng(3)
    centres = _lattice_world(rng)
    dense = VoxelGrid.from_centers(centres, 1.0)
    with blocks.forced():
        bricks = VoxelGrid.from_centers(centres, 1.0)
    assert not dense.bricked and bricks.bricked
    assert bricks.count == dense.count and bricks.shape == dense.shape
    assert np.array_equal(np.sort(bricks.cells(), axis=0), np.sort(dense.cells(), axis=0))
    p0 = rng.uniform(-2, 32, (3000, 3))
    p1 = p0 + rng.normal(0, 4, (3000, 3))
    assert np.array_equal(dense.segments_free(p0, p1, radius),
                          bricks.segments_free(p0, p1, radius))
    assert all(dense.point_free(*p, radius) == bricks.point_free(*p, radius) for p in p0[:200])


def _pillars(dims, count, seed):
    rng = np.random.default_rng(seed)
    cells = []
    for _ in range(count):
        x, y = rng.integers(2, dims[0] - 3), rng.integers(2, dims[1] - 3)
        h = rng.integers(1, dims[2] - 2)
        cells += [(x + dx + 0.0, y + dy + 0.0, z + 0.0) for dx in (0, 1) for dy in (0, 1)
                  for z in range(h)]
    return WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=tuple(d - 1.0 for d in dims),
                     resolution=1.0, obstacles=(Voxels(np.array(cells), 1.0),),
                     source='pillars')


@pytest.mark.parametrize('radius', [0.0, 0.6])
def test_plans_on_bricks_and_paged_arrays_equal_the_dense_plans(radius):
    spec = _pillars((60, 50, 16), 40, seed=4)
    cfg = PlannerConfig()
    queries = [((1.0, 1.0, 1.0), (58.0, 48.0, 1.0)), ((1.0, 48.0, 12.0), (57.0, 2.0, 2.0)),
               ((30.0, 1.0, 5.0), (30.0, 48.0, 14.0))]

    def plans():
        planner = Planner(spec, cfg, robot_radius=radius)
        warm_for(planner)              # (a large map's loops, as the planner's maker does)
        return planner, [planner.plan(s, g) for s, g in queries]

    dense_planner, dense = plans()
    with blocks.forced():
        paged_planner, paged = plans()
    assert paged_planner.collision.voxel_grids[0].bricked
    assert paged_planner._graphs.memory.paged and not dense_planner._graphs.memory.paged
    for a, b in zip(dense, paged):
        assert a.status == b.status == PlanStatus.EXACT
        assert a.length == b.length and np.array_equal(a.path, b.path)
        assert a.optimum == b.optimum
        assert paged_planner.collision.segments_free(b.path[:-1], b.path[1:]).all()


def _signatures():
    """Return the compiled versions of every loop of the package, by name."""
    import sys
    from numba.core.registry import CPUDispatcher
    out = {}
    for module in list(sys.modules.values()):
        if getattr(module, '__name__', '').startswith('aco_planner'):
            for value in vars(module).values():
                if isinstance(value, CPUDispatcher):
                    out[f'{value.py_func.__module__}.{value.__name__}'] = len(value.signatures)
    return out


def test_a_large_map_whose_route_box_is_small_plans_on_loops_compiled_beforehand():
    # on a large map a route along one face has a node box small enough to be dense beside
    # the bricks and the paged searches: the warm-up compiles that mix too, so that the first
    # such plan compiles nothing inside its time limit, and it plans as the dense world does
    spec = _pillars((60, 50, 16), 40, seed=4)
    query = ((1.0, 1.0, 1.0), (58.0, 48.0, 1.0))
    dense = Planner(spec).plan(*query)
    with blocks.forced(boxes=False):
        planner = Planner(spec)
        warm_for(planner)
        before = _signatures()
        got = planner.plan(*query)
    assert planner._graphs.memory.paged
    assert not blocks.is_paged(planner._graphs.kept[next(iter(planner._graphs.kept))][0]
                               .cell_node)
    assert _signatures() == before
    assert got.status == PlanStatus.EXACT and np.array_equal(got.path, dense.path)


def test_searches_that_fill_their_pages_end_too_large_and_say_why():
    spec = _pillars((60, 50, 16), 40, seed=4)
    with blocks.forced():
        planner = Planner(spec, PlannerConfig())
        planner._graphs.capacity = 4 * blocks.PAGE          # a pool of four pages
        planner._graphs.memory = None                       # (made anew with it)
        res = planner.plan((1.0, 1.0, 1.0), (58.0, 48.0, 1.0))
    assert res.status == PlanStatus.TOO_LARGE
    assert 'max_memory_mb' in res.error and 'paged arrays' in res.error
    with blocks.forced():
        again = planner.plan((1.0, 1.0, 1.0), (58.0, 48.0, 1.0))   # new arrays, same answer
    assert again.status == PlanStatus.TOO_LARGE


def test_search_memory_paged_arrays_share_one_page_table():
    with blocks.forced():
        memory = SearchMemory(5000, shape=(10, 20, 25), capacity=3 * blocks.PAGE)
    assert memory.paged and memory.capacity == 3 * blocks.PAGE
    searches = [a for pair in memory._arrays for a in pair]
    arrays = [memory.free, memory.checked, memory.bits] + searches
    assert len({id(a[0]) for a in arrays}) == len({id(a[2]) for a in arrays}) == 1
    assert blocks.dims3(memory.free) == (10, 20, 25)
    blocks.scatter(memory.bits, [7], 5)                     # a page taken for every kind
    assert memory.pages_used() == 1 and blocks.get1(memory.free, 7) == 0
    with pytest.raises(ValueError, match='as many pages'):
        blocks.paged_array(5000, np.uint8, np.zeros((2, blocks.PAGE), np.uint8),
                           like=memory.free)
    assert SearchMemory.BYTES_PER_POINT == 36


def test_arrays_the_system_will_not_map_end_the_plan_too_large(monkeypatch):
    spec = _pillars((60, 50, 16), 40, seed=4)
    planner = Planner(spec, PlannerConfig())
    planner._graphs.memory = None

    def refused(*args, **kwargs):
        raise OSError(12, 'Cannot allocate memory')

    monkeypatch.setattr(graphs, 'SearchMemory', refused)
    res = planner.plan((1.0, 1.0, 1.0), (58.0, 48.0, 1.0))
    assert res.status == PlanStatus.TOO_LARGE and 'Cannot allocate memory' in res.error
