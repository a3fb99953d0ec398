"""The geodesic layering and the region of interest: routes that turn back, whole maps."""

import math
import threading
import weakref

from aco_planner.core.layering.allowed_rows import window_offsets
from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.result import PlanStatus
from aco_planner.core.world.files import load_world
from aco_planner.core.world.spec import Box, parse_world, Voxels, WorldSpec
import networkx as nx
import numpy as np
import pytest


def graph_config(**changes):
    """Return settings whose paths are the graph's own, not shortened (test_shortcut.py)."""
    changes.setdefault('shortcut', False)
    return PlannerConfig(**changes)


def assert_collision_free(planner, path):
    """Check every segment with one-by-one FCL calls, with the robot radius."""
    assert len(path) >= 2
    free = planner.collision.segments_free_reference(path[:-1], path[1:])
    assert free.all(), path[:-1][~free]


def u_world(radius=0.0, voxels=False):
    """
    Return a cup open towards -x around the start: every route first runs away from the goal.

    The start sits inside a U of walls (bottom at x = 6, arms to x = 2) that also closes
    above and below; the goal lies behind the bottom at x = 9.  A route leaves the cup
    towards -x, turns round an arm (+y or -y, +z or -z) and comes back along +x: it is not
    monotone along x, y or z.
    """
    boxes = [  # bottom, two arms in y, lid and floor in z (all 0.5 m thick)
        {'type': 'box', 'center': [6, 5, 5], 'size': [0.5, 6.5, 6.5]},
        {'type': 'box', 'center': [4, 2, 5], 'size': [4.5, 0.5, 6.5]},
        {'type': 'box', 'center': [4, 8, 5], 'size': [4.5, 0.5, 6.5]},
        {'type': 'box', 'center': [4, 5, 2], 'size': [4.5, 6.5, 0.5]},
        {'type': 'box', 'center': [4, 5, 8], 'size': [4.5, 6.5, 0.5]},
    ]
    data = {'bounds': {'min': [0, 0, 0], 'max': [10, 10, 10]}, 'resolution': 1,
            'robot_radius': radius, 'start': [5, 5, 5], 'goal': [9, 5, 5], 'obstacles': boxes}
    spec = parse_world(data)
    return as_voxels(spec) if voxels else spec


def as_voxels(spec):
    """
    Return ``spec`` (grid step 1) with its blocked grid points as unit voxels.

    Their lattice is shifted off the grid by a different fraction along each axis: no
    segment between grid points touches a cube exactly (where FCL's answer varies), and the
    lattice is still aligned for the voxel cells.
    """
    occ = ~Planner(spec, graph_config(layering='geodesic')).point_free
    centers = np.argwhere(occ).astype(float) + [0.3141, 0.2718, 0.1618]
    return WorldSpec(bounds_min=spec.bounds_min, bounds_max=spec.bounds_max, resolution=1.0,
                     robot_radius=spec.robot_radius, start=spec.start, goal=spec.goal,
                     obstacles=(Voxels(centers, 1.0),))


@pytest.mark.parametrize('variant', ['improved', 'conventional', 'exact'])
def test_a_route_that_no_sweep_of_planes_admits(variant):
    spec = u_world()
    planes = Planner(spec, graph_config(layering='planes', sweep_axis='auto'))
    for axis in 'xyz':
        r = planes.plan(config=planes.config.replace(sweep_axis=axis))
        assert r.status is PlanStatus.NO_VALID_PATH, axis
    for layering in ('geodesic', 'auto'):
        pl = Planner(spec, graph_config(layering=layering, variant=variant))
        r = pl.plan()
        assert r.status is PlanStatus.EXACT and r.layering == 'geodesic', r.error
        assert_collision_free(pl, r.path)
        steps = np.diff(r.path, axis=0)
        back = [(steps[:, a] < 0).any() and (steps[:, a] > 0).any() for a in range(3)]
        # out of the cup along -x and back along +x; round an arm and back along y or z
        assert back[0] and (back[1] or back[2]), back
        assert r.gap_percent is not None and r.gap_percent <= 2.0
        assert r.dead_ants == 0


def test_sealed_goal_has_no_route(world_path):
    pl = Planner(load_world(world_path('sealed_goal')), graph_config(layering='geodesic'))
    r = pl.plan()
    assert r.status is PlanStatus.NO_VALID_PATH and not r.ok
    assert 'no collision-free route joins start and goal' in r.error


def test_one_box_any_angle_optimum_by_hand(world_path):
    # round the box on (2, 1, 0)-cell moves: four of them, 4 sqrt(5) m (the planes: 4 + 4 r2)
    pl = Planner(load_world(world_path('one_box')),
                 graph_config(layering='geodesic', variant='exact'))
    r = pl.plan()
    assert r.length == pytest.approx(4 * math.sqrt(5))
    assert_collision_free(pl, r.path)
    # auto keeps the paper's planes on a small world where they hold a path
    auto = Planner(load_world(world_path('one_box'))).plan()
    assert auto.layering == 'planes' and auto.optimum == pytest.approx(4 + 4 * math.sqrt(2))


class ReferenceGraphs:
    """
    A geodesic graph rebuilt edge by edge with one-by-one FCL checks, for networkx.

    ``grid26``: the free 26-connected grid of the graph's region, ``dag``: the window moves
    between corridor points to a point of smaller phi; each edge weighs
    ``step(p, q, off)`` [m] (its length by default, a cost when given).
    """

    def __init__(self, pl, graph, step=None):
        g = pl.grid
        self.step = step or (lambda p, q, off: g.resolution * float(np.linalg.norm(off)))
        self._free = {}
        self.pl, self.graph, self.lo, self.hi = pl, graph, graph.region.lo, graph.region.hi
        self.start = self.cell(graph.start_node)
        self.goal = self.cell(graph.goal_node)
        self.index = {self.cell(n): n for n in range(graph.node_count)}
        self.grid26 = nx.Graph()
        lo, hi = self.lo, self.hi
        for idx in np.ndindex(*graph.region.shape):
            p = tuple(int(v) for v in np.add(idx, lo))
            if not self.free_point(p):
                continue
            for off in window_offsets(1):
                q = tuple(int(v) for v in np.add(p, off))
                if all(lo[d] <= q[d] <= hi[d] for d in range(3)) and q > p \
                        and self.free_point(q) and self.free_segment(p, q):
                    self.grid26.add_edge(p, q, weight=self.step(p, q, off))
        self.dag = nx.DiGraph()
        for p, n in self.index.items():
            for off in window_offsets(2):
                q = tuple(int(v) for v in np.add(p, off))
                m = self.index.get(q)
                if m is not None and graph.phi[m] < graph.phi[n] - 1e-12 \
                        and self.free_segment(p, q):
                    self.dag.add_edge(p, q, weight=self.step(p, q, off))

    def cell(self, node):
        """Return a node's world grid index as a tuple."""
        return tuple(int(v) for v in self.graph.coords[node] + self.lo)

    def free_point(self, idx):
        if idx not in self._free:
            self._free[idx] = self.free_segment(idx, idx)
        return self._free[idx]

    def free_segment(self, a, b):
        g = self.pl.grid
        return bool(self.pl.collision.segments_free_reference([g.point(a)], [g.point(b)])[0])


@pytest.mark.parametrize('radius, voxels', [(0.0, False), (0.3, False), (0.0, True),
                                            (0.37, True)])
def test_exact_optimum_equals_networkx_on_the_same_edges(radius, voxels):
    """phi, the corridor and the DAG rebuilt edge by edge with one-by-one FCL checks."""
    spec = u_world(radius, voxels)
    pl = Planner(spec, graph_config(layering='geodesic', variant='exact'))
    if voxels:     # decided from the voxel cells of each move, as the searches reach them
        assert pl.collision.sole_voxel_grid() is not None
    res = pl.plan()
    assert res.ok
    key = next(iter(pl._geodesic))
    graph = pl._geodesic[key][0]
    ref = ReferenceGraphs(pl, graph)
    s, t = ref.start, ref.goal
    phi = nx.single_source_dijkstra_path_length(ref.grid26, t)
    for node in range(graph.node_count):
        assert graph.phi[node] == pytest.approx(phi[ref.cell(node)], abs=1e-9)
    assert len(ref.index) == graph.node_count              # every node its own grid point
    # the corridor: exactly the points of phi + phi_start within the bound (the A* from the
    # goal, resumed past the start, settles them all)
    phi_s = nx.single_source_dijkstra_path_length(ref.grid26, s)
    bound = (1.0 + pl.config.geodesic_slack) * phi[s] + 1e-9 * max(phi[s], 1.0)
    assert set(ref.index) == {p for p in phi if p in phi_s and phi[p] + phi_s[p] <= bound}
    # the DAG: window moves to corridor points of smaller phi, each segment checked by FCL
    assert ref.dag.number_of_edges() == graph.edge_count
    ctg, _ = graph.cost_to_go()
    assert ctg[graph.start_node] == pytest.approx(nx.dijkstra_path_length(ref.dag, s, t))
    assert res.length == pytest.approx(ctg[graph.start_node])


@pytest.mark.parametrize('seed', range(3))
def test_aco_reaches_the_optimum_and_repeats_by_seed(seed):
    pl = Planner(u_world(), graph_config(layering='geodesic', seed=seed))
    a, b = pl.plan(), pl.plan()
    assert a.status is PlanStatus.EXACT and a.gap_percent == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.history_best == b.history_best
    assert 1 <= a.best_iteration <= a.iterations


def test_distance_factor_is_the_papers_on_each_allowed_set():
    from aco_planner.core.method.colony import line_distance
    from aco_planner.core.method.colony_loops import distance_factor_rows
    pl = Planner(u_world(), graph_config(layering='geodesic'))
    pl.plan()
    graph = next(iter(pl._geodesic.values()))[0]
    start, goal = graph.points[graph.start_node], graph.points[graph.goal_node]
    pl_dist = line_distance(graph.points, start, goal)
    d = distance_factor_rows(graph, pl_dist)
    for n in range(0, graph.node_count, 7):
        lo, hi = graph.indptr[n], graph.indptr[n + 1]
        cand = pl_dist[graph.indices[lo:hi]]
        if hi - lo == 1 or cand.sum() == 0:
            np.testing.assert_allclose(d[lo:hi], 1.0)      # where the formula breaks
        else:
            np.testing.assert_allclose(d[lo:hi], 1 - cand / cand.sum())


def test_region_grows_when_the_only_route_leaves_the_first_box():
    # start and goal 2 m apart on either side of a wall that only ends near y = 19
    wall = {'type': 'box', 'center': [10, 7, 2], 'size': [0.5, 24, 6]}
    spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [20, 20, 4]}, 'resolution': 1,
                        'start': [9, 2, 2], 'goal': [11, 2, 2], 'obstacles': [wall]})
    pl = Planner(spec, graph_config(layering='geodesic', region_margin=1))
    r = pl.plan()
    assert r.ok and r.layering == 'geodesic'
    assert_collision_free(pl, r.path)
    assert r.region[1][1] >= 19.0                        # the region reached round the wall
    assert r.path[:, 1].max() >= 19.0
    lo, hi = np.array(r.region[0]), np.array(r.region[1])
    assert np.all(r.path >= lo - 1e-9) and np.all(r.path <= hi + 1e-9)
    small = pl.plan(config=pl.config.replace(max_grid_points=60))
    assert small.status is PlanStatus.TOO_LARGE and 'max_grid_points = 60' in small.error


def test_planes_skip_when_the_world_is_large_and_the_region_small():
    # a 400 x 400 x 5 world: the planes would span 800,000 points, the route needs a few
    spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [399, 399, 4]}, 'resolution': 1,
                        'start': [3, 3, 2], 'goal': [8, 5, 2]})
    pl = Planner(spec, graph_config(max_grid_points=500_000))
    r = pl.plan()
    assert r.ok and r.layering == 'geodesic' and r.region_points < 2_000
    planes = pl.plan(config=pl.config.replace(layering='planes'))
    assert planes.status is PlanStatus.TOO_LARGE and 'whole world grid' in planes.error


def test_result_names_the_layering_and_region(world_path):
    r = Planner(load_world(world_path('wall_hole'))).plan()
    d = r.to_dict()
    assert d['layering'] in ('planes', 'geodesic') and d['region_points'] > 0
    assert len(d['region']) == 2 and all(len(c) == 3 for c in d['region'])
    assert 'build' in d['phase_times_s']


@pytest.mark.parametrize('voxels', [False, True])
def test_the_build_s_steps_are_timed_once_by_the_plan_that_built_the_graph(voxels):
    spec = u_world(voxels=voxels)
    planner = Planner(spec)
    cfg = graph_config(layering='geodesic')
    steps = ('build.route', 'build.corridor', 'build.rows')
    first = planner.plan(spec.start, spec.goal, cfg).phase_times_s
    assert all(first[k] >= 0.0 for k in steps)
    assert sum(first[k] for k in steps) <= first['build']
    # the same ends again: the kept graph serves, and no build step is reported for it
    again = planner.plan(spec.start, spec.goal, cfg).phase_times_s
    assert 'build' in again and not any(k in again for k in steps)


def test_a_time_limit_spent_building_still_answers_the_exact_path(monkeypatch):
    # the build finishes after the limit, past its last look at the clock (here: it never
    # looks): the graph is there, the ants get no time, the answer is its exact path
    from aco_planner.core.layering.geodesic import GeodesicGraph
    real = GeodesicGraph.build.__func__

    def build(cls, grid, region, collision, s_idx, g_idx, corridor, deadline, **kw):
        return real(cls, grid, region, collision, s_idx, g_idx, corridor, np.inf, **kw)

    monkeypatch.setattr(GeodesicGraph, 'build', classmethod(build))
    pl = Planner(u_world(), graph_config(layering='geodesic', max_planning_time=1e-6))
    r = pl.plan()
    assert r.status is PlanStatus.TIMEOUT and r.ok and r.path_source == 'exact'
    assert r.length == pytest.approx(r.optimum) and 'build' in r.phase_times_s
    assert_collision_free(pl, r.path)
    full = pl.plan(config=pl.config.replace(max_planning_time=5.0))
    assert full.status is PlanStatus.EXACT and full.path_source == 'aco'


def test_a_graph_whose_tail_would_end_past_the_limit_answers_the_grid_route(monkeypatch):
    # on a voxel world the rows are done in time, but the work after them (the graph's
    # arrays, the exact cost to go) grows with the edges and looks at no clock: with each
    # edge costed at a second it would end past the limit, so the build stops there and the
    # answer is the grid route the searches found, shortened, in time
    from aco_planner.core.layering import geodesic_build as geodesic
    monkeypatch.setattr(geodesic, 'TAIL_S_PER_EDGE', 1.0)
    pl = Planner(u_world(voxels=True), graph_config(layering='geodesic', max_planning_time=5.0))
    r = pl.plan()
    assert r.status is PlanStatus.TIMEOUT and r.ok and r.path_source == 'grid', r.error
    assert 'ran out while building' in r.error
    assert_collision_free(pl, r.path)
    assert np.allclose(r.path[0], pl.spec.start) and np.allclose(r.path[-1], pl.spec.goal)
    monkeypatch.setattr(geodesic, 'TAIL_S_PER_EDGE', 0.0)
    full = pl.plan()
    assert full.status is PlanStatus.EXACT and full.path_source == 'aco'


def test_rows_that_would_grow_past_the_limit_answer_the_grid_route(monkeypatch):
    # growing the rows' arrays copies every edge so far; with each edge costed at a second
    # the first growth would end past the limit, so the rows stop before it and the answer is
    # the grid route the searches found, in time
    from aco_planner.core.layering import geodesic_build as geodesic
    monkeypatch.setattr(geodesic, 'GROW_S_PER_EDGE', 1.0)
    pl = Planner(u_world(voxels=True), graph_config(                # about 20 edges a node
        layering='geodesic', max_planning_time=5.0, geodesic_slack=0.1, geodesic_extra=0.0))
    r = pl.plan()
    assert r.status is PlanStatus.TIMEOUT and r.ok and r.path_source == 'grid', r.error
    assert_collision_free(pl, r.path)
    monkeypatch.setattr(geodesic, 'GROW_S_PER_EDGE', 0.0)
    pl._geodesic.clear()
    full = pl.plan()
    graph = next(iter(pl._geodesic.values()))[0]
    assert full.status is PlanStatus.EXACT and full.allowed_edges > 8 * graph.node_count


def test_adopt_keeps_the_graphs_a_change_cannot_touch():
    spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [30, 6, 6]}, 'resolution': 1,
                        'start': [1, 3, 3], 'goal': [5, 3, 3]})
    pl = Planner(spec, graph_config(layering='geodesic'))
    pl.plan()
    (key,) = pl._geodesic
    lo, hi = pl._geodesic[key][1].bounds(pl.grid)
    assert hi[0] < 20                                      # the region covers one end only
    near, far = Planner(spec, pl.config), Planner(spec, pl.config)
    assert near.adopt(pl, [[3.0, 3.0, 3.0]]) == 0 and not near._geodesic
    assert far.adopt(pl, [[25.0, 3.0, 3.0]]) == 1 and key in far._geodesic
    assert far.plan().path_source == 'aco'
    # the same centre, a cube big enough to reach one metre into the region: dropped
    big = 2.0 * (25.0 - hi[0]) + 2.0
    assert Planner(spec, pl.config).adopt(pl, [[25.0, 3.0, 3.0]], cell=big) == 0


def _voxel_box(n, cells, radius=0.0):
    return WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(float(n - 1),) * 3,
                     resolution=1.0, robot_radius=radius,
                     obstacles=(Voxels(np.asarray(cells, float), 1.0),))


def test_a_time_limit_spent_building_answers_the_grid_route():
    """The first search finishes (a few hundred points), the next is stopped by the clock."""
    pl = Planner(_voxel_box(30, [[29, 29, 29]]), graph_config(layering='geodesic'))
    r = pl.plan([1, 1, 1], [27, 20, 9], pl.config.replace(max_planning_time=1e-9))
    assert r.status is PlanStatus.TIMEOUT and r.ok and r.path_source == 'grid', r.error
    np.testing.assert_allclose(r.path[[0, -1]], [[1, 1, 1], [27, 20, 9]])
    assert_collision_free(pl, r.path)
    # the grid route: 26-connected moves, as long as the octile distance on an empty grid
    steps = np.diff(r.path, axis=0)
    assert np.all(np.abs(steps).max(axis=1) == 1)
    assert r.length == pytest.approx(math.sqrt(3) * 8 + math.sqrt(2) * 11 + 7)
    short = pl.plan([1, 1, 1], [27, 20, 9],
                    pl.config.replace(max_planning_time=1e-9, shortcut=True))
    assert short.path_source == 'grid' and short.length < r.length
    assert_collision_free(pl, short.path)


def test_a_time_limit_before_any_route_is_timeout_without_a_path():
    # a wall with one hole far to the side: the first search needs thousands of points
    n = 40
    wall = [[20, y, z] for y in range(n) for z in range(n) if (y, z) != (38, 38)]
    pl = Planner(_voxel_box(n, wall), graph_config(layering='geodesic'))
    r = pl.plan([2, 2, 2], [37, 2, 2], pl.config.replace(max_planning_time=1e-9))
    assert r.status is PlanStatus.TIMEOUT and not r.ok and 'max_planning_time' in r.error
    full = pl.plan([2, 2, 2], [37, 2, 2])
    assert full.ok and full.status is PlanStatus.EXACT


def test_a_race_that_has_not_met_by_its_share_of_the_time_answers_a_weighted_route(monkeypatch):
    # the searches for the shortest grid route have RACE_SHARE of the time (0 here: the clock
    # stops them at their first look, after 1,024 points, before they meet); a weighted A*
    # then looks for a route in the time left: TIMEOUT with that route, through the hole
    import aco_planner.core.layering.geodesic_build as geodesic_module
    n = 40
    wall = [[20, y, z] for y in range(n) for z in range(n) if (y, z) != (38, 38)]
    spec = _voxel_box(n, wall)
    exact = Planner(spec, graph_config(layering='geodesic')).plan([2, 2, 2], [37, 2, 2])
    assert exact.status is PlanStatus.EXACT
    monkeypatch.setattr(geodesic_module, 'RACE_SHARE', 0.0)
    pl = Planner(spec, graph_config(layering='geodesic'))
    r = pl.plan([2, 2, 2], [37, 2, 2])
    assert r.status is PlanStatus.TIMEOUT and r.ok and r.path_source == 'grid', r.error
    np.testing.assert_allclose(r.path[[0, -1]], [[2, 2, 2], [37, 2, 2]])
    assert_collision_free(pl, r.path)
    assert np.any(np.all(np.round(r.path).astype(int) == [20, 38, 38], axis=1))
    assert exact.optimum - 1e-9 <= r.length <= geodesic_module.QUICK_WEIGHT * exact.optimum
    assert "weighted A*'s route" in r.error
    assert not pl._geodesic                                  # an answer of the clock: not kept
    # a sealed goal: the weighted search runs out of points, which proves there is no route
    sealed = _voxel_box(n, [[20, y, z] for y in range(n) for z in range(n)])
    cut = Planner(sealed, graph_config(layering='geodesic')).plan([2, 2, 2], [37, 2, 2])
    assert cut.status is PlanStatus.NO_VALID_PATH, cut.error


def voxel_wall_world():
    """Return a 60 x 40 x 6 voxel world: a wall across x = 30 with one hole near y = 36."""
    wall = np.array([(30, y, z) for y in range(40) for z in range(6)
                     if not (34 <= y <= 37 and 1 <= z <= 3)], dtype=float)
    return WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(59.0, 39.0, 5.0), resolution=1.0,
                     obstacles=(Voxels(wall, 1.0),), start=(3.0, 3.0, 2.0),
                     goal=(56.0, 4.0, 2.0))


def test_a_voxel_world_past_the_grid_cap_is_planned_in_the_whole_world():
    # the route's box holds more than max_grid_points: on a voxel world the plan searches the
    # whole world instead of refusing, settles at most the cap, and answers as without one
    spec = voxel_wall_world()
    free = Planner(spec, graph_config(layering='geodesic'))
    ref = free.plan()
    assert ref.ok and ref.region_points > 0
    cap = ref.region_points + 10                    # the points the searches need, and a few
    # the box that holds the route round the wall is over the cap: as a box the plan would be
    # refused (TOO_LARGE), so an answer comes from the whole world
    assert cap < free.grid.size
    pl = Planner(spec, graph_config(layering='geodesic', max_grid_points=cap))
    whole = pl.plan()
    assert whole.ok and whole.region_points <= cap
    assert whole.length == pytest.approx(ref.length, abs=1e-9)
    assert whole.optimum == pytest.approx(ref.optimum, abs=1e-9)
    assert_collision_free(pl, whole.path)
    assert whole.path[:, 1].max() >= 33.0                      # through the hole
    # fewer points than the searches need: refused for size, with its own status
    short = pl.plan(config=pl.config.replace(max_grid_points=ref.region_points // 3))
    assert short.status is PlanStatus.TOO_LARGE and 'settle more than' in short.error
    # a sealed goal is still proved unreachable in the whole world (past the cap as a box,
    # its start's side within the cap as settled points)
    sealed = WorldSpec(bounds_min=spec.bounds_min, bounds_max=spec.bounds_max, resolution=1.0,
                       obstacles=(Voxels(np.array([(x, y, z) for x in range(59)
                                                   for y in (0, 39) for z in range(6)] +
                                                  [(30, y, z) for y in range(40)
                                                   for z in range(6)], float), 1.0),),
                       start=spec.start, goal=spec.goal)
    cut = Planner(sealed, graph_config(layering='geodesic', max_grid_points=10_000)).plan()
    assert cut.status is PlanStatus.NO_VALID_PATH


def test_a_plan_past_the_cap_answers_the_grid_route_its_searches_found():
    # open space: the searches from both ends meet after a few points, the corridor of the
    # ACO's graph needs many more; a cap between the two answers the route they met on
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(59.0, 39.0, 5.0), resolution=1.0,
                     obstacles=(Voxels(np.array([[59.0, 39.0, 5.0]]), 1.0),),
                     start=(3.0, 3.0, 2.0), goal=(56.0, 14.0, 2.0))
    pl = Planner(spec, graph_config(layering='geodesic'))
    ref = pl.plan()
    assert ref.status is PlanStatus.EXACT and ref.region_points > 500
    capped = pl.plan(config=pl.config.replace(max_grid_points=ref.region_points // 5))
    assert capped.status is PlanStatus.TOO_LARGE and capped.ok
    assert capped.path_source == 'grid' and 'grid route the searches found' in capped.error
    np.testing.assert_allclose(capped.path[[0, -1]], [spec.start, spec.goal])
    assert_collision_free(pl, capped.path)
    assert capped.length >= ref.optimum - 1e-9          # a grid route: none is shorter
    # a cap the searches reach before they meet: refused, with no path (and not NO_VALID_PATH)
    tiny = pl.plan(config=pl.config.replace(max_grid_points=20))
    assert tiny.status is PlanStatus.TOO_LARGE and not tiny.ok and len(tiny.path) == 0


def test_the_kept_graphs_hold_a_bounded_number_of_edges(monkeypatch):
    # up to four graphs are kept for the next plans, as many of the newest as hold at most
    # KEPT_EDGES_PER_POINT x max_grid_points edges in all; the newest always
    import aco_planner.core.layering.graphs as graphs_module
    spec = _voxel_box(20, [[10, y, z] for y in range(20) for z in range(20) if y < 15])
    ends = [([2, 2, 2], [17, 2, 2]), ([2, 5, 5], [17, 5, 5]), ([2, 8, 8], [17, 8, 8])]
    roomy = Planner(spec, graph_config(layering='geodesic'))
    edges = [roomy.plan(s, g).allowed_edges for s, g in ends]
    assert len(roomy.cached_graphs()) == 3
    cap = roomy.config.max_grid_points
    # a budget for the two newest graphs, not the three
    monkeypatch.setattr(graphs_module, 'KEPT_EDGES_PER_POINT', (edges[1] + edges[2]) / cap)
    tight = Planner(spec, roomy.config)
    for s, g in ends:
        assert tight.plan(s, g).ok
    kept = tight.cached_graphs()
    assert len(kept) == 2 and all(k[0] != (2, 2, 2) for k in kept)
    # a budget smaller than one graph keeps the newest
    monkeypatch.setattr(graphs_module, 'KEPT_EDGES_PER_POINT', min(edges) / 4 / cap)
    one = Planner(spec, roomy.config)
    held = []                        # the graphs kept when each build begins
    build = graphs_module.GeodesicGraph.build

    def recording(*args, **kwargs):
        held.append(len(one.cached_graphs()))
        return build(*args, **kwargs)
    monkeypatch.setattr(graphs_module.GeodesicGraph, 'build', recording)
    for s, g in ends:
        one.plan(s, g)
    assert [k[0] for k in one.cached_graphs()] == [(2, 8, 8)]
    # ... until another plan builds: it is dropped first, not held beside the new build
    assert held == [0, 0, 0]
    assert one.plan(*ends[2]).ok and held == [0, 0, 0]          # its own query: no build


@pytest.mark.parametrize('voxels', [False, True])
def test_every_node_of_the_graph_is_its_own_grid_point(voxels):
    # the searches settle a point once, even where a new sum falls an ulp below its distance
    spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [12, 6, 4]}, 'resolution': 0.5,
                        'start': [1, 1, 1], 'goal': [11, 5, 3],
                        'obstacles': [{'type': 'box', 'center': [6, 3, 2], 'size': [1, 4, 4]}]})
    if voxels:
        spec = u_world(voxels=True)
    pl = Planner(spec, graph_config(layering='geodesic'))
    assert pl.plan().ok
    for graph, _, _ in pl._geodesic.values():
        assert len(np.unique(graph.grid_flat)) == graph.node_count   # once each
        # numbered in phi order, the goal first: the order is the topological one
        assert np.all(np.diff(graph.phi) >= 0) and graph.goal_node == 0
        assert np.array_equal(graph.order, np.arange(graph.node_count))


def test_a_time_limit_in_a_grown_region_answers_the_route_of_the_smaller_one(monkeypatch):
    # the first box holds a route but may cut a shorter one off, so the region grows; when the
    # clock stops the search in the grown region before it reaches the start, the route of
    # the first box (collision-free, maybe not the shortest) is the answer, not nothing.
    # Boxes, not voxels: on a voxel world the region is the whole world from the start
    from aco_planner.core.layering.geodesic import GeodesicGraph
    from aco_planner.core.layering.geodesic_build import Build
    # a wall across x = 30 with a hole at y = 24, inside the first box but 4 cells off the
    # start-goal line: the route through it is long enough for its ellipse to leave the box
    wall = (Box((30.0, 11.5, 2.5), (1.0, 24.0, 6.0)), Box((30.0, 32.0, 2.5), (1.0, 15.0, 6.0)),
            Box((30.0, 24.0, 0.0), (1.0, 1.0, 1.0)), Box((30.0, 24.0, 4.5), (1.0, 1.0, 2.0)))
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(59.0, 39.0, 5.0), resolution=1.0,
                     obstacles=wall, start=(3.0, 20.0, 2.0), goal=(56.0, 20.0, 2.0))
    real = GeodesicGraph.build.__func__
    calls = []

    def build(cls, grid, region, *args, **kwargs):
        calls.append(region.size)
        if len(calls) == 1:
            return real(cls, grid, region, *args, **kwargs)
        return Build(None, np.inf, None, timed_out=True)     # the clock, in the A*

    monkeypatch.setattr(GeodesicGraph, 'build', classmethod(build))
    pl = Planner(spec, graph_config(layering='geodesic', shortcut=False))
    r = pl.plan()
    assert len(calls) == 2 and calls[1] > calls[0]             # the region grew once
    assert r.status is PlanStatus.TIMEOUT and r.ok and r.path_source == 'grid', r.error
    np.testing.assert_allclose(r.path[[0, -1]], [spec.start, spec.goal])
    assert_collision_free(pl, r.path)
    assert np.any(np.all(np.round(r.path).astype(int)[:, :2] == [30, 24], axis=1))  # the hole


@pytest.mark.parametrize('lead', [0, 1, 'met'])
def test_either_end_may_lead_the_race_and_the_graph_is_the_same(monkeypatch, lead):
    # the search that reaches its target first gives the shortest grid route; made to be the
    # one from the goal (0) or the one from the start (1), or the two made to meet first
    # (turns of a few points), the corridor, phi and the Allowed sets are those of the race
    # as it runs
    import aco_planner.core.layering.geodesic_build as geodesic_module
    from aco_planner.core.search.kernels import SEARCH_MET
    real = geodesic_module.race
    spec = u_world(voxels=True)
    ref = Planner(spec, graph_config(layering='geodesic', variant='exact'))
    assert ref.plan().ok
    want = next(iter(ref._geodesic.values()))[0]

    def race(ends, targets, world, res, deadline, limit, meet, turn=256, most=16384):
        if lead == 'met':
            first, outcome = real(ends, targets, world, res, deadline, limit, meet, turn=4,
                                  most=4)
            assert outcome == SEARCH_MET
            return first, outcome
        return lead, ends[lead].resume(world, res, targets[lead], targets[lead], np.inf,
                                       deadline, limit)

    monkeypatch.setattr(geodesic_module, 'race', race)
    pl = Planner(spec, graph_config(layering='geodesic', variant='exact'))
    r = pl.plan()
    assert r.ok
    got = next(iter(pl._geodesic.values()))[0]
    assert np.array_equal(got.grid_flat, want.grid_flat)
    np.testing.assert_allclose(got.phi, want.phi, rtol=0, atol=1e-9)
    assert np.array_equal(got.indptr, want.indptr)
    assert np.array_equal(got.indices, want.indices)
    assert got.start_node == want.start_node and got.goal_node == want.goal_node


def pocket_world(start_inside, n=40):
    """
    Return a voxel world with one end inside a cup open away from the other end.

    From inside, an A* leaves the cup by its opening at once; from outside, it floods the
    face of the cup's bottom first (about 8 times the points, measured): which end is the
    cheap one depends on the query.
    """
    c = n / 2
    boxes = [  # the cup's bottom at x = c - 8, its four sides towards +x
        {'type': 'box', 'center': [c - 8, c, c], 'size': [0.5, 16.5, 16.5]},
        {'type': 'box', 'center': [c + 4, c - 8, c], 'size': [24.5, 0.5, 16.5]},
        {'type': 'box', 'center': [c + 4, c + 8, c], 'size': [24.5, 0.5, 16.5]},
        {'type': 'box', 'center': [c + 4, c, c - 8], 'size': [24.5, 16.5, 0.5]},
        {'type': 'box', 'center': [c + 4, c, c + 8], 'size': [24.5, 16.5, 0.5]},
    ]
    inside, outside = [c - 6, c, c], [2, c, c]
    data = {'bounds': {'min': [0, 0, 0], 'max': [n, n, n]}, 'resolution': 1,
            'robot_radius': 0.0, 'obstacles': boxes,
            'start': inside if start_inside else outside,
            'goal': outside if start_inside else inside}
    return as_voxels(parse_world(data))


@pytest.mark.parametrize('start_inside', [True, False])
def test_the_race_settles_at_most_about_three_times_the_cheaper_search(monkeypatch,
                                                                       start_inside):
    # a turn goes to the smaller front while it has settled at most twice the other's
    # points: whichever end is the cheap one (here the one inside a cup), the race settles
    # at most the cheap search's points, twice them for the other and a turn; a race that
    # gave one end a head start of more turns than that would flood the cup's face from the
    # outside first
    import aco_planner.core.layering.geodesic_build as geodesic_module
    real = geodesic_module.race
    spec = pocket_world(start_inside)
    settled = {}

    def counted(mode):
        def race(ends, targets, world, res, deadline, limit, meet, **kw):
            if mode == 'race':
                out = real(ends, targets, world, res, deadline, limit, meet)
            else:                                # one end's A* alone, to its target
                out = mode, ends[mode].resume(world, res, targets[mode], targets[mode],
                                              np.inf, deadline, limit)
            settled[mode] = ends[0].count + ends[1].count
            return out
        return race

    lengths = []
    for mode in ('race', 0, 1):
        monkeypatch.setattr(geodesic_module, 'race', counted(mode))
        r = Planner(spec, graph_config(layering='geodesic', variant='exact')).plan()
        assert r.status is PlanStatus.EXACT, r.error
        lengths.append(r.length)
    cheap, dear = sorted((settled[0], settled[1]))
    assert dear > 4 * cheap                              # (the world is as meant)
    assert settled[0 if start_inside else 1] == dear      # (from outside: the dear one)
    assert settled['race'] <= 3 * cheap + 2 * 256
    assert max(lengths) - min(lengths) < 1e-9


def test_a_time_limit_after_the_searches_met_answers_the_route_they_met_on(monkeypatch):
    # the two searches have met (a route through the meeting is known) when the clock stops
    # them: the answer is that route, collision-free, from start to goal, with TIMEOUT
    import aco_planner.core.layering.geodesic_build as geodesic_module
    from aco_planner.core.search.kernels import SEARCH_TIMED_OUT
    real = geodesic_module.race
    met = []

    def race(ends, targets, world, res, deadline, limit, meet, turn=256, most=16384):
        # turns of a few points, so that both searches run before either arrives
        first, outcome = real(ends, targets, world, res, deadline, limit, meet, turn=4,
                              most=4)
        met.append(float(meet[0]))
        return first, SEARCH_TIMED_OUT

    spec = u_world(voxels=True)
    exact = Planner(spec, graph_config(layering='geodesic', variant='exact')).plan()
    monkeypatch.setattr(geodesic_module, 'race', race)
    pl = Planner(spec, graph_config(layering='geodesic'))
    r = pl.plan()
    assert met and met[0] > 0.0
    assert r.status is PlanStatus.TIMEOUT and r.ok and r.path_source == 'grid', r.error
    assert 'the shortest grid route the searches found' in r.error
    np.testing.assert_allclose(r.path[[0, -1]], [spec.start, spec.goal])
    assert_collision_free(pl, r.path)
    steps = np.abs(np.diff(np.round(r.path[1:-1]), axis=0))
    assert steps.max() <= 1                                       # grid moves
    # the shortest grid route: as long as the one the meeting found (the graph's optimum,
    # with its any-angle moves, may be shorter)
    assert r.length == pytest.approx(met[0], abs=1e-9) and exact.length <= met[0] + 1e-9


@pytest.mark.parametrize('resident', [True, False])
def test_the_search_memory_is_zero_after_each_plan_and_changes_no_graph(monkeypatch, resident):
    # a voxel world's searches run on the planner's arrays, kept from plan to plan with their
    # collision decisions: after every plan the search arrays are zero again, and each graph
    # is the one a new planner builds; a small world's arrays are mapped whole at load
    from aco_planner.core.layering import graphs as geodesic_graphs
    if not resident:
        monkeypatch.setattr(geodesic_graphs, 'RESIDENT_POINTS', 0)
    spec = u_world(voxels=True)
    pl = Planner(spec, graph_config(layering='geodesic'))
    assert (pl._memory is not None) == resident
    pairs = [((5, 5, 5), (9, 5, 5)), ((1, 1, 1), (9, 9, 9)), ((9, 1, 5), (1, 9, 5)),
             ((5, 5, 5), (9, 5, 5))]
    for s, g in pairs:
        pl._geodesic.clear()
        r = pl.plan(start=s, goal=g)
        assert r.ok, r.error
        mem = pl._memory
        for dist, state in mem._arrays:
            assert not dist.any() and not state.any()
        assert mem.checked.any() and mem.bits.any()        # kept for the next plan
        fresh = Planner(spec, graph_config(layering='geodesic'))
        f = fresh.plan(start=s, goal=g)
        a = next(iter(pl._geodesic.values()))[0]
        b = next(iter(fresh._geodesic.values()))[0]
        assert np.array_equal(a.grid_flat, b.grid_flat)
        assert np.array_equal(a.indices, b.indices)
        np.testing.assert_array_equal(r.path, f.path)
    # held by another plan: this one builds on arrays of its own
    held = pl._memory
    assert held.take()
    pl._geodesic.clear()
    assert pl.plan(start=(1, 1, 1), goal=(9, 9, 9)).ok
    assert pl._memory is held
    held.release()
    # once its searches have settled more than max_grid_points, new arrays (that give back
    # the pages touched), unless they are all resident
    assert held.resident == resident
    held.settled = pl.config.max_grid_points + 1
    # ... not while another plan holds them (that one would keep them resident)
    assert held.take()
    assert pl._graphs.take_memory(pl.config.max_grid_points) is None
    assert pl._memory is held
    held.release()
    where = []
    gone = weakref.ref(held, lambda _: where.append(threading.current_thread().name))
    del held, mem
    mem = pl._graphs.take_memory(pl.config.max_grid_points)
    dropped_before = gone() is None
    for t in threading.enumerate():
        if t.name == 'aco_planner-free':
            t.join(10.0)
    # renewed: the old arrays were dropped before the plan goes on to fill the new ones, by
    # the thread that gives their pages back (not the plan's)
    assert dropped_before != resident
    assert where == ([] if resident else ['aco_planner-free'])
    mem.release()
    pl._geodesic.clear()
    assert pl.plan(start=(1, 1, 1), goal=(9, 9, 9)).ok
    assert pl._memory is mem


def test_the_race_s_other_search_goes_on_to_the_corridor_and_leaves_no_trace(monkeypatch):
    # the search of the race that did not finish first goes on as the corridor's Dijkstra
    # from what it settled (Search.rekey): with turns of a few points both searches run far,
    # and the open points it drops (off the corridor) must still be zeroed after the plan;
    # the graph is the one of a planner whose race ran as usual
    import aco_planner.core.layering.geodesic_build as geodesic_module
    from aco_planner.core.search.state import Search
    real_race, real_rekey = geodesic_module.race, Search.rekey
    dropped = []

    def race(ends, targets, world, res, deadline, limit, meet, turn=256, most=16384):
        return real_race(ends, targets, world, res, deadline, limit, meet, turn=4, most=4)

    def rekey(self, h, bound):
        real_rekey(self, h, bound)
        dropped.append(int(np.isinf(self.heap_k[:self.size]).sum()))

    spec = u_world(voxels=True)
    ref = Planner(spec, graph_config(layering='geodesic'))
    monkeypatch.setattr(geodesic_module, 'race', race)
    monkeypatch.setattr(Search, 'rekey', rekey)
    pl = Planner(spec, graph_config(layering='geodesic'))
    for s, g in [((1, 1, 1), (9, 9, 9)), ((9, 1, 5), (1, 9, 5)), ((5, 5, 5), (9, 5, 5))]:
        pl._geodesic.clear()
        ref._geodesic.clear()
        r, want = pl.plan(start=s, goal=g), ref.plan(start=s, goal=g)
        assert r.ok and want.ok, (r.error, want.error)
        for dist, state in pl._memory._arrays:
            assert not dist.any() and not state.any()
        a = next(iter(pl._geodesic.values()))[0]
        b = next(iter(ref._geodesic.values()))[0]
        assert np.array_equal(a.grid_flat, b.grid_flat)
        np.testing.assert_allclose(a.phi, b.phi, rtol=0, atol=1e-9)
        assert np.array_equal(a.indptr, b.indptr) and np.array_equal(a.indices, b.indices)
    assert max(dropped) > 0                        # open points off the corridor were dropped


def test_an_extra_length_bounds_the_corridor_where_the_slack_would_widen_it():
    # an empty voxel world (one voxel far off the route): along x, a route that strays d cells
    # to the side is 2 d (sqrt 2 - 1) longer; 9 % of a 58-cell route (5.2 cells) lets the
    # corridor spread 6 cells to each side, geodesic_extra 2 cells keeps 2 (the whole corridor:
    # no tube, test_tube.py)
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(59.0, 20.0, 20.0), resolution=1.0,
                     obstacles=(Voxels(np.array([[59.0, 20.0, 20.0]]), 1.0),),
                     start=(0.0, 10.0, 10.0), goal=(58.0, 10.0, 10.0))
    spread = {}
    for extra in (0.0, 2.0):
        pl = Planner(spec, graph_config(layering='geodesic', geodesic_slack=0.09,
                                        geodesic_extra=extra, geodesic_tube=0.0))
        r = pl.plan()
        assert r.status is PlanStatus.EXACT and r.length == pytest.approx(58.0)
        graph = next(iter(pl._geodesic.values()))[0]
        lateral = np.abs(graph.coords + graph.region.lo - [0, 10, 10])[:, 1:]
        spread[extra] = int(lateral.max())
    assert spread == {0.0: 6, 2.0: 2}


@pytest.mark.parametrize('voxels', [False, True])
def test_the_geodesic_graph_of_costs_equals_networkx(voxels):
    """Check phi and the exact optimum on the edges' costs, rebuilt edge by edge with FCL."""
    from aco_planner.core.collision.clearance import penalty
    import fcl

    def fcl_distance(obj, point):
        ball = fcl.CollisionObject(fcl.Sphere(1e-9), fcl.Transform(np.asarray(point, float)))
        return max(fcl.distance(obj, ball, fcl.DistanceRequest(), fcl.DistanceResult()), 0.0)

    spec = u_world(0.0, voxels)
    cfg = graph_config(layering='geodesic', variant='exact', clearance=1.5,
                       clearance_weight=3.0)
    pl = Planner(spec, cfg)
    res = pl.plan()
    assert res.ok
    graph = next(g for g, _, _ in pl._geodesic.values() if g is not None)
    objs = pl.collision.objects
    pens = {}

    def pen_at(p):
        if p not in pens:
            d = min(fcl_distance(o, pl.grid.point(p)) for o in objs)
            pens[p] = float(penalty(d, 0.0, 1.5))
        return pens[p]

    ref = ReferenceGraphs(pl, graph, lambda p, q, off: float(np.linalg.norm(off))
                          * (1 + 1.5 * (pen_at(p) + pen_at(q))))
    phi = nx.single_source_dijkstra_path_length(ref.grid26, ref.goal)
    for node in range(graph.node_count):
        assert graph.phi[node] == pytest.approx(phi[ref.cell(node)], rel=1e-5)
    assert ref.dag.number_of_edges() == graph.edge_count
    ctg, _ = graph.cost_to_go()
    assert ctg[graph.start_node] == pytest.approx(
        nx.dijkstra_path_length(ref.dag, ref.start, ref.goal), rel=1e-5)
    assert res.optimum == pytest.approx(ctg[graph.start_node], rel=1e-9)
