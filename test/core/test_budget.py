"""A world's memory is estimated before it is built; one too big is refused, never a traceback."""

import dataclasses
import subprocess
import sys

from aco_planner.core import blocks, budget
from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.world.spec import Box, Voxels, WorldSpec
import numpy as np
from paths import ROOT
import pytest


def pillar_world(dims, resolution=1.0):
    """Return a mostly empty map: one pillar of 2 x 2 unit cells, floor to ceiling."""
    z = np.arange(0.5, dims[2] - 0.5, 1.0)
    cells = np.array([[x, y, h] for x in (10.5, 11.5) for y in (10.5, 11.5) for h in z])
    return WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=tuple(float(d - 1) for d in dims),
                     resolution=resolution, obstacles=(Voxels(cells, 1.0),), source='pillars')


def test_an_estimate_counts_what_the_world_builds():
    spec = pillar_world((40, 30, 20))
    need = budget.estimate(spec, PlannerConfig())
    points = 40 * 30 * 20
    assert need['grid'] == points
    assert need['geodesic searches'] == budget.SEARCH_BYTES_PER_POINT * points  # voxels only
    assert 0 < need['voxel bitmaps and their summed tables'] < points
    boxes = WorldSpec(bounds_min=(0, 0, 0), bounds_max=(39, 29, 19), resolution=1.0,
                      obstacles=(Box(center=(5, 5, 5), size=(1, 1, 1)),))
    need = budget.estimate(boxes, PlannerConfig(max_grid_points=1000, clearance=1.0))
    assert need['geodesic searches'] == budget.SEARCH_BYTES_PER_POINT * 1000   # a region
    assert need['clearance field'] == 4 * points
    assert need['FCL boxes and the box-count table'] > 4 * points     # uint32 a cell


def test_a_world_too_big_is_refused_by_a_typed_error_that_says_why():
    spec = pillar_world((40000, 40000, 2000))
    with pytest.raises(budget.WorldTooLarge) as err:
        Planner(spec, PlannerConfig(max_memory_mb=2048))
    text = str(err.value)
    assert isinstance(err.value, ValueError)
    assert 'pillars' in text and '40000 x 40000 x 2000' in text and '2,048 MiB' in text
    assert 'geodesic searches' in text
    Planner(pillar_world((60, 50, 20)), PlannerConfig(max_memory_mb=2048))   # a small one


def test_a_large_mostly_empty_map_needs_what_its_occupied_bricks_and_page_tables_take():
    # 4.8 G grid points, two pillars in opposite corners: bricks and paged search arrays, not
    # 5-44 bytes a point of the box
    one = pillar_world((4000, 4000, 300))
    far = one.obstacles[0].centers + np.array([3977.0, 3977.0, 0.0])
    spec = dataclasses.replace(one, obstacles=(Voxels(np.vstack([one.obstacles[0].centers, far]),
                                                      1.0),))
    cfg = PlannerConfig(max_memory_mb=2048)
    need = budget.estimate(spec, cfg)
    assert 'grid' not in need                      # (the planes' mask: not on such a grid)
    # the page table: an int32 per brick of 8 x 8 x 8 points of the grid (z padded to 304)
    assert need['geodesic searches'] == (4 * (4000 // 8) * (4000 // 8) * -(-300 // 8)
                                         + budget.min_pool_bytes(cfg))
    b = blocks.BRICK
    box = [-(-(3978 + 3) // b), -(-(3978 + 3) // b), -(-301 // b)]   # the lattice's, in bricks
    used = 2 * -(-(298 + 2) // b)                  # each pillar's column of bricks
    assert need['voxel bitmaps and their summed tables'] == (8 * np.prod(box)
                                                             + blocks.BRICK_CELLS * used)
    assert sum(need.values()) < 1024 * 2 ** 20
    assert budget.search_capacity(need, cfg) * budget.PAGED_BYTES_PER_POINT == pytest.approx(
        2048 * 2 ** 20 - sum(v for k, v in need.items() if k != 'geodesic searches'), abs=64)
    assert budget.estimate(one, cfg)['voxel bitmaps and their summed tables'] == 5 * 4 * 4 * 301


def test_the_default_limit_follows_the_machine():
    assert budget.limit_mb(0) == pytest.approx(budget.MEMORY_SHARE * min(
        budget.machine_memory_mb(), budget.address_space_mb()))
    assert budget.limit_mb(512) == 512
    with pytest.raises(ValueError, match='max_memory_mb'):
        PlannerConfig(max_memory_mb=-1)


def test_an_address_space_limit_lowers_the_default(tmp_path):
    # a process under `ulimit -v` (8 GiB) refuses what its searches could not reserve
    code = ('import resource; resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30)); '
            'from aco_planner.core import budget; print(budget.limit_mb(0))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout) == pytest.approx(budget.MEMORY_SHARE * min(
        8192.0, budget.machine_memory_mb()))


def test_the_cli_refuses_a_huge_map_in_one_line(tmp_path):
    path = tmp_path / 'huge.3dmap'
    path.write_text('voxel 40000 40000 2000\n10 10 0\n10 11 0\n')
    out = subprocess.run([sys.executable, '-m', 'aco_planner', 'plan', '--world', str(path),
                          '--start', '2', '2', '1', '--goal', '30', '30', '1'],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in out.stderr
    assert 'huge.3dmap' in lines[0] and 'max_memory_mb' in lines[0]


def test_a_plan_that_runs_out_of_address_space_says_so_and_the_next_plan_runs(monkeypatch):
    # an allocation refused inside a plan (ulimit -v below what the budget allowed for) is
    # the plan's TOO_LARGE with the reason, not a traceback, and leaves the planner usable
    from aco_planner.core.layering import allowed_rows
    cells = np.array([[5.0, y, z] for y in range(8) for z in range(3)])
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(12.0, 7.0, 3.0), resolution=1.0,
                     obstacles=(Voxels(cells, 1.0),))
    planner = Planner(spec, PlannerConfig(layering='geodesic'))
    kept = allowed_rows.sparse_zeros

    def refused(*args, **kwargs):
        raise OSError(12, 'Cannot allocate memory')

    monkeypatch.setattr(allowed_rows, 'sparse_zeros', refused)
    res = planner.plan((1.0, 1.0, 1.0), (11.0, 6.0, 2.0))
    assert res.status.name == 'TOO_LARGE' and 'ran out of memory' in res.error
    monkeypatch.setattr(allowed_rows, 'sparse_zeros', kept)
    assert planner.plan((1.0, 1.0, 1.0), (11.0, 6.0, 2.0)).ok
