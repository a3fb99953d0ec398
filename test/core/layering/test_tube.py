"""The geodesic tube: a wide corridor cut to the points near the race's route."""

import math

from aco_planner.core.layering import geodesic, tube as tube_module
from aco_planner.core.layering.tube import (build_tube, FINE_SHIFT, in_tube, MAX_BLOCKS,
                                            MIN_POINTS, sight_line, tube_budget, tube_shift)
from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.result import PlanStatus
from aco_planner.core.search.state import Search
from aco_planner.core.world.mapfiles import load_3dmap, load_3dscen
from aco_planner.core.world.spec import Voxels, WorldSpec
import numpy as np
from paths import MOVINGAI
import pytest


def open_field(pillars=((30, 12), (61, 22), (90, 30))):
    """Return an open voxel field of 120 x 48 x 8 cells with a few pillars of 2 x 2 cells."""
    cells = [(x + dx, y + dy, z) for x, y in pillars for dx in (0, 1) for dy in (0, 1)
             for z in range(6)]
    return WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(119.0, 47.0, 7.0),
                     resolution=1.0, obstacles=(Voxels(np.asarray(cells, float), 1.0),))


def plan(spec, tube, start=(1.0, 1.0, 1.0), goal=(118.0, 40.0, 5.0)):
    cfg = PlannerConfig(layering='geodesic', geodesic_tube=tube, shortcut=False,
                        max_planning_time=60.0)
    pl = Planner(spec, cfg)
    return pl, pl.plan(start, goal)


def test_a_wide_corridor_is_cut_to_the_tube(monkeypatch):
    # between two corners of an open field the octile-shortest routes fill a wide slab: the
    # corridor holds more points than a tube of 2 cells holds, so the build cuts it (a field
    # this small is below MIN_POINTS: the floor is lowered to the tube's own volume)
    monkeypatch.setattr(tube_module, 'MIN_POINTS', 0)
    spec = open_field()
    _, whole = plan(spec, 0.0)
    pl, cut = plan(spec, 2.0)
    assert whole.status is PlanStatus.EXACT and cut.status is PlanStatus.EXACT
    assert whole.tube == 0.0 and cut.tube == 2.0 and cut.to_dict()['tube'] == 2.0
    assert cut.allowed_edges < whole.allowed_edges / 2
    # the tube holds a shortest grid route: the same bound, an optimum of a subgraph
    assert cut.optimum >= whole.optimum - 1e-9
    assert cut.length <= 1.02 * whole.length
    free = pl.collision.segments_free_reference(cut.path[:-1], cut.path[1:])
    assert free.all()


def test_a_long_route_is_searched_in_its_tube_at_once(monkeypatch):
    # a route of at least FIRST_TUBE_LENGTHS radii whose tube holds more than the floor: the
    # corridor's searches run inside the tube from the start, not after a tube's worth of
    # points searched outside it; the graph is the same
    monkeypatch.setattr(tube_module, 'MIN_POINTS', 0)
    spec = open_field()
    calls = []
    resume = Search.resume

    def counted(self, *args, **kwargs):
        calls.append(kwargs.get('tube') is not None)
        return resume(self, *args, **kwargs)

    monkeypatch.setattr(Search, 'resume', counted)
    _, after = plan(spec, 2.0)                     # 117 cells: fewer than 100 radii
    outside = calls.count(False)
    calls.clear()
    monkeypatch.setattr(geodesic, 'FIRST_TUBE_LENGTHS', 10)
    _, first = plan(spec, 2.0)
    assert after.tube == first.tube == 2.0
    assert calls.count(False) < outside and calls.count(True) == 2   # the tube's two searches
    assert first.optimum == after.optimum and first.allowed_edges == after.allowed_edges
    assert np.array_equal(first.path, after.path)


def test_a_corridor_below_the_floor_stays_whole():
    # the same field at the default floor: its corridor holds fewer than MIN_POINTS points
    spec = open_field()
    _, whole = plan(spec, 0.0)
    _, kept = plan(spec, 2.0)
    assert kept.tube == 0.0 and kept.region_points < MIN_POINTS
    assert kept.optimum == whole.optimum and np.array_equal(kept.path, whole.path)


def test_a_corridor_smaller_than_the_tube_is_the_whole_corridor(monkeypatch):
    monkeypatch.setattr(tube_module, 'MIN_POINTS', 0)
    spec = open_field()
    _, whole = plan(spec, 0.0, goal=(20.0, 3.0, 2.0))
    _, wide = plan(spec, 40.0, goal=(20.0, 3.0, 2.0))
    assert wide.tube == 0.0
    assert wide.optimum == whole.optimum and wide.allowed_edges == whole.allowed_edges
    assert np.array_equal(wide.path, whole.path)


def test_the_tube_holds_every_cell_near_its_lines_and_none_far():
    shape = (200, 90, 40)
    lines = [np.array([[3.0, 4.0, 2.0], [150.0, 60.0, 30.0], [190.0, 80.0, 10.0]]),
             np.array([[3.0, 4.0, 2.0], [190.0, 80.0, 10.0]])]
    radius = 3.0
    tube = build_tube(lines, shape, radius)
    coarse, fine, shift, lo = tube
    rng = np.random.default_rng(1)
    # random cells, and every cell of a box round the lines' shared start
    cells = np.concatenate([rng.integers(0, shape, size=(20000, 3)),
                            np.indices((12, 12, 10)).reshape(3, -1).T])
    d = np.full(len(cells), np.inf)
    for line in lines:
        for a, b in zip(line[:-1], line[1:]):
            t = np.clip(((cells - a) @ (b - a)) / ((b - a) @ (b - a)), 0.0, 1.0)
            d = np.minimum(d, np.linalg.norm(cells - (a + t[:, None] * (b - a)), axis=1))
    inside = in_tube(tube, cells)
    assert inside[d <= radius].all()                        # every cell within the radius
    assert not inside[d > radius + 0.125 + 1e-9].any()      # none beyond an eighth of a cell
    assert 0 < (d <= radius).sum() < len(cells)
    # the fine level: a block of bytes for each block the tube meets, no more
    assert fine.shape[0] - 1 == np.count_nonzero(coarse) < coarse.size / 2
    assert np.count_nonzero(fine) < np.prod(shape) / 50
    assert fine.shape[1:] == (1 << shift,) * 3


def test_the_tube_blocks_stay_few_on_any_map():
    for shape in ((50, 50, 10), (4000, 4000, 300), (40000, 40000, 2000)):
        shift = tube_shift(shape)
        blocks = np.prod([-(-s // (1 << shift)) for s in shape])
        assert blocks <= MAX_BLOCKS and (shift == FINE_SHIFT or blocks > MAX_BLOCKS / 8 ** 2)


def test_the_budget_is_the_tube_s_volume_above_the_floor(monkeypatch):
    assert tube_budget(10.0, 1.0) == MIN_POINTS
    monkeypatch.setattr(tube_module, 'MIN_POINTS', 0)
    assert tube_budget(1000.0, 5.0) == int(math.pi * 25 * 1000 + 4 / 3 * math.pi * 125)


def test_the_sight_line_keeps_the_ends_and_sees_along_each_segment():
    spec = open_field()
    pl = Planner(spec, PlannerConfig(layering='geodesic'))
    # a staircase round the pillar at (30, 12): in cells, along x then up y
    route = np.array([[x, 13.0, 2.0] for x in range(20, 29)]
                     + [[28.0, y, 2.0] for y in range(13, 20)]
                     + [[x, 19.0, 2.0] for x in range(28, 40)], dtype=float)
    line = sight_line(route, pl.collision.segments_free)
    assert np.array_equal(line[0], route[0]) and np.array_equal(line[-1], route[-1])
    assert 2 <= len(line) < len(route) / 4
    assert pl.collision.segments_free(line[:-1], line[1:]).all()
    assert len(sight_line(route[:1], pl.collision.segments_free)) == 1


@pytest.mark.skipif(not (MOVINGAI / 'Complex.3dmap').is_file(), reason='no MovingAI maps')
def test_a_search_cut_at_its_limit_keeps_the_point_it_did_not_settle(monkeypatch):
    # Complex, scenario line 4043, with the tube's floor lowered so that the corridor is cut:
    # the corridor search stops at its limit with a point taken off its heap and not
    # settled; a search that dropped that point left it OPEN with its distance after the
    # restart inside the tube, which then never reached the start ('the corridor misses
    # the start or the goal')
    monkeypatch.setattr(tube_module, 'MIN_POINTS', 1 << 12)
    spec = load_3dmap(MOVINGAI / 'Complex.3dmap')
    scen = [s for s in load_3dscen(MOVINGAI / 'Complex.3dmap.3dscen') if s.line == 4043][0]
    planner = Planner(spec, precompute=False)
    res = planner.plan(np.asarray(scen.start, float), np.asarray(scen.goal, float))
    assert res.status is PlanStatus.EXACT and res.tube > 0.0
    assert res.length <= scen.optimal_length + 1e-6
    assert planner.collision.segments_free_reference(res.path[:-1], res.path[1:]).all()
