"""Voxel obstacles: the bitmap test answers as one-by-one fcl.collide does."""

from aco_planner.core.collision.checker import CollisionWorld
from aco_planner.core.collision.voxelgrid import VoxelGrid
from aco_planner.core.world.spec import parse_world, Voxels, WorldSpec
import numpy as np
import pytest


def voxel_world(centers, size, radius, bounds=(-2.0, 12.0)):
    return WorldSpec(bounds_min=(bounds[0],) * 3, bounds_max=(bounds[1],) * 3, resolution=size,
                     robot_radius=radius, obstacles=(Voxels(np.asarray(centers, float), size),))


def grazing_segments(rng, n, size, offset):
    """Segments between points on the cell lattice's faces, edges and corners (+ offsets)."""
    half = 0.5 * size
    a = (rng.integers(-1, 10, (n, 3)) * size + half * rng.integers(0, 2, (n, 3))
         + offset * rng.choice([-1.0, 1.0], (n, 3)) * rng.uniform(0.5, 1.5, (n, 3)))
    b = a + size * rng.integers(-3, 4, (n, 3)) * rng.choice([0.5, 1.0], (n, 1))
    return a, b


@pytest.mark.parametrize('radius', [0.0, 0.15, 0.5])
@pytest.mark.parametrize('size', [1.0, 0.25])
def test_bitmap_equals_one_by_one_fcl(radius, size):
    rng = np.random.default_rng(int(radius * 100) + int(size * 10))
    centers = np.unique(rng.integers(0, 9, (80, 3)), axis=0) * size + 0.3 * size
    world = CollisionWorld(voxel_world(centers, size, radius))
    assert len(world.voxel_grids) == 1                      # decided by the bitmap
    p0 = rng.uniform(-1.0, 10.0, (500, 3)) * size
    p1 = p0 + rng.uniform(-3.0, 3.0, (500, 3)) * size
    g0, g1 = grazing_segments(rng, 500, size, 1e-4 * size)
    g0, g1 = g0 + 0.3 * size, g1 + 0.3 * size               # the lattice's phase
    p0, p1 = np.vstack([p0, g0, p0[:50]]), np.vstack([p1, g1, p0[:50]])   # and points
    batch = world.segments_free(p0, p1)
    reference = world.segments_free_reference(p0, p1)
    np.testing.assert_array_equal(batch, reference)
    assert 0.05 < batch.mean() < 0.95
    # one point at a time (the start and goal checks) answers as the batch does
    pts = np.vstack([p0[:200], g0[:200]])
    one = [world.point_free(p) for p in pts]
    np.testing.assert_array_equal(one, world.segments_free_reference(pts, pts))
    assert 0 < sum(one) < len(one)


def test_touching_counts_as_contact():
    """
    Cubes are closed: a segment along a face, an edge or through a corner collides.

    That is the MovingAI benchmark's rule (no corner cutting); FCL's answer at exact contact
    varies, so the comparisons with FCL above keep a small gap from every face.
    """
    g = VoxelGrid.from_centers([[0.0, 0.0, 0.0]], 1.0)
    # along a face, along an edge, through a corner, and just beside each
    p0 = np.array([[-1, 0.5, 0], [-1, 0.5, 0.5], [1.5, -0.5, 0.5], [-1, 0.5001, 0],
                   [-1, 0.5, 0.5001], [1.5, -0.5, 0.5001]], float)
    p1 = np.array([[1, 0.5, 0], [1, 0.5, 0.5], [-0.5, 1.5, 0.5], [1, 0.5001, 0],
                   [1, 0.5, 0.5001], [-0.5, 1.5, 0.5001]], float)
    assert g.segments_free(p0, p1, 0.0).tolist() == [False] * 3 + [True] * 3
    # a capsule of radius 0.2 passing 0.1999 from a corner touches it, at 0.2001 not
    corner = np.array([0.5, 0.5, 0.5])
    u = np.array([1.0, 1.0, 1.0]) / np.sqrt(3)
    side = np.cross(u, [1.0, -1.0, 0.0])
    side /= np.linalg.norm(side)
    q0 = np.array([corner + 0.1999 * u - side, corner + 0.2001 * u - side])
    q1 = np.array([corner + 0.1999 * u + side, corner + 0.2001 * u + side])
    assert g.segments_free(q0, q1, 0.2).tolist() == [False, True]


def test_long_segments_are_cut_and_still_exact():
    # one voxel far along a long segment; the segment passes it at 0.49 and at 0.51 cells
    g = VoxelGrid.from_centers([[50.0, 0.0, 0.0]], 1.0)
    p0 = np.array([[0, 0.99, 0], [0, 1.01, 0]], float)
    p1 = np.array([[100, 0.99, 0], [100, 1.01, 0]], float)
    assert g.segments_free(p0, p1, 0.5).tolist() == [False, True]


def test_voxels_off_a_lattice_fall_back_to_fcl():
    spec = voxel_world([[0, 0, 0], [1.37, 0, 0]], 1.0, 0.0)
    world = CollisionWorld(spec)
    assert world.voxel_grids == []
    assert world.segments_free([[0.9, -2, 0], [0.86, -2, 0]],
                               [[0.9, 2, 0], [0.86, 2, 0]]).tolist() == [False, True]


def test_world_file_voxels_use_the_bitmap():
    spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [4, 4, 4]}, 'resolution': 1,
                        'obstacles': [{'type': 'voxels', 'size': 0.5,
                                       'centers': [[1.25, 1.25, 1.25], [1.75, 1.25, 1.25]]}]})
    world = CollisionWorld(spec)
    assert [g.count for g in world.voxel_grids] == [2]
    assert world.points_free([[1.5, 1.25, 1.25], [1.5, 1.6, 1.25]]).tolist() == [False, True]


def mixed_size_world(rng, radius, s, shift=0.0):
    """Cells of edge s (lattice phase 0.3 s) and cubes of 2 s and 4 s, as OctoMap depths."""
    fine = np.unique(rng.integers(0, 36, (150, 3)), axis=0) * s + 0.3 * s
    entries = [Voxels(fine, s)]
    for m in (2, 4):
        low = np.unique(rng.integers(0, 36 // m, (12, 3)), axis=0) * m * s + 0.3 * s
        entries.append(Voxels(low - 0.5 * s + 0.5 * m * s + shift * s, m * s))
    return WorldSpec(bounds_min=(-1.0,) * 3, bounds_max=(10.0,) * 3, resolution=s,
                     robot_radius=radius, obstacles=tuple(entries))


@pytest.mark.parametrize('radius', [0.0, 0.15, 0.5])
def test_voxels_of_several_sizes_on_one_lattice_share_one_bitmap(radius):
    rng = np.random.default_rng(int(radius * 100) + 7)
    s = 0.25
    world = CollisionWorld(mixed_size_world(rng, radius, s))
    assert len(world.voxel_grids) == 1 and world.sole_voxel_grid() is not None
    # the bitmap holds every cell of edge s inside some cube, each once
    cells = set()
    for v in world.spec.obstacles:
        m = int(round(v.size / s))
        for c in v.centers:
            low = np.round((c - 0.5 * v.size + 0.5 * s - 0.3 * s) / s).astype(int)
            cells.update(tuple(low + o) for o in np.indices((m, m, m)).reshape(3, -1).T)
    assert world.voxel_grids[0].count == len(cells)
    p0 = rng.uniform(-1.0, 38.0, (600, 3)) * s
    p1 = p0 + rng.uniform(-4.0, 4.0, (600, 3)) * s
    g0, g1 = grazing_segments(rng, 600, s, 1e-4 * s)
    g0, g1 = g0 * 3.5 + 0.3 * s, g1 * 3.5 + 0.3 * s        # over the coarse cubes too
    p0, p1 = np.vstack([p0, g0, p0[:50]]), np.vstack([p1, g1, p0[:50]])
    batch = world.segments_free(p0, p1)
    np.testing.assert_array_equal(batch, world.segments_free_reference(p0, p1))
    assert 0.05 < batch.mean() < 0.95


def test_voxels_of_sizes_off_the_lattice_keep_their_own_bitmaps():
    rng = np.random.default_rng(11)
    world = CollisionWorld(mixed_size_world(rng, 0.15, 0.25, shift=0.37))
    assert len(world.voxel_grids) == 3 and world.sole_voxel_grid() is None
    p0 = rng.uniform(-1.0, 38.0, (400, 3)) * 0.25
    p1 = p0 + rng.uniform(-4.0, 4.0, (400, 3)) * 0.25
    np.testing.assert_array_equal(world.segments_free(p0, p1),
                                  world.segments_free_reference(p0, p1))


# The contact rule exactly: one closed cube [-0.5, 0.5]^3; segments that touch a face, an edge
# and a corner at exactly the robot radius r, and the same 1e-9 further away.  The numbers
# are binary fractions, so the distances are exact in floating point (r = 0.625 is 0.375 and
# 0.5 off an edge; r = 0.375 is (0.125, 0.25, 0.25) off a corner).
TOUCH = {  # name: (r, p0, p1, the direction "further away")
    'face r=0': (0.0, (-1, 0.5, 0), (1, 0.5, 0), (0, 1, 0)),
    'edge r=0': (0.0, (-1, 0.5, 0.5), (1, 0.5, 0.5), (0, 1, 1)),
    'corner r=0': (0.0, (0.5, 0.5, 0.5), (1.5, 1.5, 1.5), (1, 1, 1)),
    'face r>0': (0.25, (-1, 0.75, 0), (1, 0.75, 0), (0, 1, 0)),
    'edge r>0': (0.625, (-1, 0.875, 1.0), (1, 0.875, 1.0), (0, 1, 0)),
    'corner r>0': (0.375, (0.625, 0.75, 0.75), (1.625, 2.75, 2.75), (1, 0, 0)),
}


@pytest.mark.parametrize('name', sorted(TOUCH))
def test_contact_at_exactly_the_radius_on_the_bitmap(name):
    r, p0, p1, away = TOUCH[name]
    g = VoxelGrid.from_centers([[0.0, 0.0, 0.0]], 1.0)
    shift = 1e-9 * np.asarray(away, float)
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    assert g.segments_free([p0], [p1], r).tolist() == [False]           # touching: contact
    assert g.segments_free([p0 + shift], [p1 + shift], r).tolist() == [True]
    assert g.segments_free([p1], [p0], r).tolist() == [False]           # either direction


# the same contacts as grid moves of the stencils: a grid through the move's start whose
# spacing is the cell, the move in grid cells; "further away" is r - 1e-9 for r > 0, and for
# r = 0 a grid offset by 1e-5 (the stencils take a grid's phase to 1e-6)
@pytest.mark.parametrize('name', sorted(TOUCH))
def test_contact_at_exactly_the_radius_on_the_stencils(name):
    from aco_planner.core.collision.cell_masks import stencil_hits
    r, p0, p1, away = TOUCH[name]
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    move = np.round(p1 - p0).astype(np.int64)
    assert np.array_equal(move, p1 - p0)

    def hits(start, radius):
        g = VoxelGrid.from_centers([[0.0, 0.0, 0.0]], 1.0)
        got = g.stencils(start, 1.0, move[None, :], radius)
        assert got is not None
        ptr, cells, boxes, base, m, sat = got
        return bool(stencil_hits(0, 0, 0, 0, ptr, cells, boxes, base, m, sat, g.occ))

    assert hits(p0, r)
    if r > 0:
        assert not hits(p0, r - 1e-9)
    else:
        assert not hits(p0 + 1e-5 * np.asarray(away, float), 0.0)


# the occupancy masks of a cube of cells (read once per point) answer as the moves' cells do
@pytest.mark.parametrize('radius, spacing', [(0.0, 1.0), (0.25, 1.0), (0.375, 1.0),
                                             (0.0, 2.0), (0.6, 1.0)])
def test_move_masks_answer_as_the_stencil_cells(radius, spacing):
    from aco_planner.core.layering.allowed_rows import window_offsets
    from aco_planner.core.collision.cell_masks import (cube_mask, mask_hits, move_masks,
                                                       stencil_hits)
    from aco_planner.core.search.kernels import OFFSETS_26, search_masks
    rng = np.random.default_rng(7)
    centres = rng.integers(0, 9, size=(120, 3)).astype(float)
    g = VoxelGrid.from_centers(np.unique(centres, axis=0), 1.0)
    offs = window_offsets(2)
    moves = np.concatenate([np.zeros((1, 3), np.int64), OFFSETS_26, offs])
    ptr, cells, boxes, base, m, sat = g.stencils(np.zeros(3), spacing, moves, radius)
    reach, masks = search_masks(ptr, cells, m)
    wreach, wmasks = move_masks(ptr, cells, [(27 + o, (0, 0, 0)) for o in range(len(offs))])
    # the window's moves reach three cells each way with r = 0.6, four with two cells a step:
    # no masks for them, their cells are read one by one
    wide = radius == 0.6 or spacing == 2.0
    assert reach >= 0 and (wreach == -1) == wide
    if wide:
        assert len(wmasks) == 0
        wreach, wmasks = 0, np.zeros((len(offs), 1), np.int64)
    cube = np.zeros(masks.shape[1], np.int64)
    wcube = np.zeros(wmasks.shape[1], np.int64)
    top = int(10 / spacing)
    checked = 0
    for i in range(-1, top + 1):
        for j in range(-1, top + 1):
            for k in range(-1, top + 1):
                c = base + m * np.array([i, j, k])
                cube_mask(c[0], c[1], c[2], reach, g.occ, cube)
                cube_mask(c[0], c[1], c[2], wreach, g.occ, wcube)
                for mv in range(27):
                    assert mask_hits(cube, masks, mv) == stencil_hits(
                        i, j, k, mv, ptr, cells, boxes, base, m, sat, g.occ)
                for e, off in enumerate(OFFSETS_26):     # the neighbour's point, shifted
                    a, b, cc = i + off[0], j + off[1], k + off[2]
                    assert mask_hits(cube, masks, 27 + e) == stencil_hits(
                        a, b, cc, 0, ptr, cells, boxes, base, m, sat, g.occ)
                for o in range(len(offs)):
                    hit = stencil_hits(i, j, k, 27 + o, ptr, cells, boxes, base, m, sat, g.occ)
                    assert wide or mask_hits(wcube, wmasks, o) == hit
                    checked += hit
    assert checked > 1000                                  # the map is neither empty nor full


def test_the_summed_table_counts_the_cells_of_every_box():
    rng = np.random.default_rng(3)
    g = VoxelGrid((rng.random((7, 9, 5)) < 0.3).astype(np.uint8), np.zeros(3), 1.0)
    sat = g.summed()
    assert sat.shape == (8, 10, 6)
    for _ in range(200):
        lo = rng.integers(0, [7, 9, 5])
        hi = lo + rng.integers(0, [7, 9, 5] - lo) + 1
        box = (sat[hi[0], hi[1], hi[2]] - sat[lo[0], hi[1], hi[2]] - sat[hi[0], lo[1], hi[2]]
               - sat[hi[0], hi[1], lo[2]] + sat[lo[0], lo[1], hi[2]] + sat[lo[0], hi[1], lo[2]]
               + sat[hi[0], lo[1], lo[2]] - sat[lo[0], lo[1], lo[2]])
        assert box == g.occ[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]].sum()


# the capsule test that skips the pieces the summed table shows empty answers as the full one
@pytest.mark.parametrize('radius', [0.0, 0.3, 0.6])
def test_the_capsule_test_with_the_summed_table_answers_as_without(radius):
    from aco_planner.core.collision.voxelgrid import capsule_hits, capsule_hits_sat
    rng = np.random.default_rng(11)
    size = 0.25
    centres = np.unique(rng.integers(0, 20, (250, 3)), axis=0) * size
    g = VoxelGrid.from_centers(centres, size)
    sat = g.summed()
    a0 = rng.uniform(-0.5, 5.5, (600, 3))
    a1 = a0 + rng.uniform(-2.0, 2.0, (600, 3))
    g0, g1 = grazing_segments(rng, 200, size, 1e-9)     # touching faces, edges, corners
    hits = 0
    for a, b in zip(np.vstack([a0, g0]), np.vstack([a1, g1])):
        want = capsule_hits(*a, *b, radius, g.occ, g.origin, g.size)
        assert capsule_hits_sat(*a, *b, radius, g.occ, g.origin, g.size, sat) == want
        hits += want
    assert 40 < hits < 760                                 # both answers, often


def test_stencils_are_shared_by_bitmaps_of_one_lattice():
    # two scans of the same lattice (different extents, so different origins) use the same
    # cells for every move, computed once; a grid of another phase gets its own
    from aco_planner.core.search.kernels import OFFSETS_26
    a = VoxelGrid.from_centers(np.array([[0.5, 0.5, 0.5], [3.5, 2.5, 1.5]]), 1.0)
    b = VoxelGrid.from_centers(np.array([[-4.5, 0.5, 7.5], [9.5, 2.5, 1.5]]), 1.0)
    assert not np.allclose(a.origin, b.origin)
    sa = a.stencils(np.zeros(3), 2.0, OFFSETS_26, 0.4)
    sb = b.stencils(np.array([2.0, -6.0, 4.0]), 2.0, OFFSETS_26, 0.4)
    assert all(x is y for x, y in zip(sa[:3], sb[:3]))
    other = a.stencils(np.full(3, 0.5), 2.0, OFFSETS_26, 0.4)     # the cells' centres
    assert other[1] is not sa[1]
    # the shared cells are those of the capsule: each move from a grid point of b is hit
    # exactly when its capsule meets an occupied cell of b
    from aco_planner.core.collision.cell_masks import stencil_hits
    ptr, cells, boxes, base, m, sat = sb
    for i in range(-1, 5):
        for j in range(-1, 6):
            for k in range(-4, 1):
                p = np.array([2.0, -6.0, 4.0]) + 2.0 * np.array([i, j, k])
                for d, off in enumerate(OFFSETS_26):
                    q = p + 2.0 * off
                    want = not b.segments_free(p[None], q[None], 0.4)[0]
                    assert stencil_hits(i, j, k, d, ptr, cells, boxes, base, m, sat,
                                        b.occ) == want
