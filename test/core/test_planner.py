"""
The paper's planes on tiny worlds whose answers are worked out by hand.

Every planner here runs with ``layering='planes'``; layering/test_geodesic.py covers the
geodesic layering and ``auto``.
"""

import math

from aco_planner.core.layering.planes import LayeredGraph
from aco_planner.core.method.colony import line_distance
from aco_planner.core.method.colony_loops import distance_factor_rows
from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.problem import Problem
from aco_planner.core.result import PlanStatus
from aco_planner.core.world.files import load_world
from aco_planner.core.world.spec import parse_world
import networkx as nx
import numpy as np
import pytest

VARIANTS = ['improved', 'conventional', 'exact']


def planner_for(world_path, name, **cfg):
    cfg.setdefault('layering', 'planes')
    cfg.setdefault('shortcut', False)           # the graph's own paths (test_shortcut.py)
    return Planner(load_world(world_path(name)), PlannerConfig(**cfg))


def assert_collision_free(planner, path):
    """Check every segment with one-by-one FCL calls, with the robot radius."""
    assert len(path) >= 2
    free = planner.collision.segments_free_reference(path[:-1], path[1:])
    assert free.all(), path[:-1][~free]


@pytest.mark.parametrize('variant', VARIANTS)
def test_empty_world_gives_the_straight_line(world_path, variant):
    pl = planner_for(world_path, 'empty')
    r = pl.plan(config=pl.config.replace(variant=variant))
    assert r.status is PlanStatus.EXACT
    assert r.length == pytest.approx(6.0)
    assert r.optimum == pytest.approx(6.0) and r.gap_percent == pytest.approx(0.0)
    np.testing.assert_allclose(r.path[:, 1:], 2.0)


def test_one_box_optimum_by_hand(world_path):
    pl = planner_for(world_path, 'one_box', variant='exact')
    r = pl.plan()
    assert r.length == pytest.approx(4 + 4 * math.sqrt(2))
    assert_collision_free(pl, r.path)


@pytest.mark.parametrize('seed', range(4))
@pytest.mark.parametrize('variant', ['improved', 'conventional'])
def test_aco_reaches_the_optimum_on_a_small_world(world_path, variant, seed):
    pl = planner_for(world_path, 'one_box')
    r = pl.plan(config=pl.config.replace(variant=variant, seed=seed))
    assert r.status is PlanStatus.EXACT
    assert r.length == pytest.approx(4 + 4 * math.sqrt(2))
    assert 1 <= r.best_iteration <= r.iterations


def test_wall_with_a_hole(world_path):
    pl = planner_for(world_path, 'wall_hole', variant='exact')
    r = pl.plan()
    assert r.length == pytest.approx(2 * (2 * math.sqrt(3) + 3))
    assert any(np.allclose(p, [3, 5, 5]) for p in r.path)
    assert_collision_free(pl, r.path)


def test_exact_equals_dijkstra_built_edge_by_edge(world_path):
    """The DP optimum equals networkx Dijkstra on edges checked one FCL call at a time."""
    pl = planner_for(world_path, 'wall_hole', variant='exact')
    spec, g, w = pl.spec, pl.grid, 2
    graph = nx.DiGraph()
    free = pl.collision.points_free(g.all_points().reshape(-1, 3)).reshape(g.shape)
    for i in range(g.shape[0] - 1):
        for j in range(g.shape[1]):
            for k in range(g.shape[2]):
                if not free[i, j, k]:
                    continue
                for dj in range(-w, w + 1):
                    for dk in range(-w, w + 1):
                        a, b = j + dj, k + dk
                        if 0 <= a < g.shape[1] and 0 <= b < g.shape[2] and free[i + 1, a, b]:
                            p, q = g.point((i, j, k)), g.point((i + 1, a, b))
                            if pl.collision.segments_free_reference([p], [q])[0]:
                                graph.add_edge((i, j, k), (i + 1, a, b),
                                               weight=float(np.linalg.norm(q - p)))
    s = tuple(g.nearest_index(spec.start))
    t = tuple(g.nearest_index(spec.goal))
    assert pl.plan().length == pytest.approx(nx.dijkstra_path_length(graph, s, t))


@pytest.mark.parametrize('variant', VARIANTS)
def test_sealed_goal_has_no_path(world_path, variant):
    pl = planner_for(world_path, 'sealed_goal', variant=variant)
    r = pl.plan()
    assert r.status is PlanStatus.NO_VALID_PATH and not r.ok
    assert 'no collision-free path' in r.error


@pytest.mark.parametrize('start, goal, status, words', [
    ([4, 3, 3], [8, 3, 3], PlanStatus.START_OCCUPIED, 'start'),
    ([0, 3, 3], [4, 3.5, 3], PlanStatus.GOAL_OCCUPIED, 'goal'),
    ([-1, 3, 3], [8, 3, 3], PlanStatus.INVALID_START, 'outside the bounds'),
    ([0, 3, 3], [8, 3, 9], PlanStatus.INVALID_GOAL, 'outside the bounds'),
    ([float('nan'), 3, 3], [8, 3, 3], PlanStatus.INVALID_START, 'finite'),
    ([0, 3, 3], [8, 3], PlanStatus.INVALID_GOAL, '3 finite numbers'),
])
def test_bad_start_and_goal_are_reported(world_path, start, goal, status, words):
    r = planner_for(world_path, 'one_box').plan(start, goal)
    assert r.status is status and not r.ok
    assert words in r.error


def test_goal_tolerance_moves_an_occupied_goal(world_path):
    # inside the box (x, y, z in [3, 5] x [2, 4] x [2, 4], its faces solid); the nearest free
    # grid points, e.g. (4, 3, 5), lie sqrt(0.25 + 2.25) = 1.58 m away
    pl = planner_for(world_path, 'one_box')
    r = pl.solve(Problem([0, 3, 3], [4.5, 3, 3.5], goal_tolerance=1.6))
    assert r.ok and pl.collision.point_free(r.path[-1])
    assert np.linalg.norm(r.path[-1] - [4.5, 3, 3.5]) == pytest.approx(math.sqrt(2.5))
    tight = pl.plan([0, 3, 3], [4.5, 3, 3.5], goal_tolerance=1.5)
    assert tight.status is PlanStatus.GOAL_OCCUPIED and 'tolerance' in tight.error


@pytest.mark.parametrize('name', ['paper_terrain', 'mixed', 'wall_hole', 'one_box'])
@pytest.mark.parametrize('options', [{}, {'variant': 'conventional'}, {'shortcut': True},
                                     {'preset': 'paper', 'max_lateral_step': 2}])
def test_every_path_is_collision_free(world_path, name, options):
    options = dict(options)
    cfg = PlannerConfig.preset(options.pop('preset', 'default'), **options)
    pl = Planner(load_world(world_path(name)), cfg.replace(layering='planes'))
    r = pl.plan()
    assert r.ok, r.error
    assert_collision_free(pl, r.path)
    np.testing.assert_allclose(r.path[0], pl.spec.start)
    np.testing.assert_allclose(r.path[-1], pl.spec.goal)
    if options.get('shortcut'):
        assert r.length <= r.optimum + 1e-9


def test_same_seed_same_path(world_path):
    pl = planner_for(world_path, 'paper_terrain')
    a = pl.plan(config=pl.config.replace(seed=11))
    b = pl.plan(config=pl.config.replace(seed=11))
    np.testing.assert_array_equal(a.path, b.path)
    assert a.history_best == b.history_best


def test_paper_world_figures(world_path):
    pl = planner_for(world_path, 'paper_terrain', variant='exact')
    r = pl.plan()
    assert r.optimum == pytest.approx(27.9, abs=0.05)
    straight = np.linalg.norm(np.subtract(pl.spec.goal, pl.spec.start))
    assert straight == pytest.approx(20.1, abs=0.01)


def test_reverse_direction_and_auto_axis(world_path):
    pl = planner_for(world_path, 'one_box', variant='exact')
    fwd = pl.plan([0, 3, 3], [8, 3, 3])
    back = pl.plan([8, 3, 3], [0, 3, 3])
    assert back.length == pytest.approx(fwd.length) and back.sweep_axis == 'x'
    side = pl.plan([4, 0, 3], [4, 6, 3])                 # start and goal differ along y
    assert side.sweep_axis == 'y' and side.ok
    assert_collision_free(pl, side.path)
    same = pl.plan([4, 0, 3], [4, 6, 3], pl.config.replace(sweep_axis='x'))
    assert same.status is PlanStatus.NO_VALID_PATH and 'same plane' in same.error


def test_off_grid_start_and_goal_are_joined(world_path):
    pl = planner_for(world_path, 'empty', variant='exact')
    r = pl.plan([0.3, 2.2, 1.9], [5.6, 1.7, 2.4])
    np.testing.assert_allclose(r.path[0], [0.3, 2.2, 1.9])
    np.testing.assert_allclose(r.path[-1], [5.6, 1.7, 2.4])
    np.testing.assert_allclose(r.path[1], [0, 2, 2])      # the nearest free grid point
    assert r.length == pytest.approx(r.optimum)


@pytest.mark.parametrize('voxels', [False, True])
def test_snap_keeps_a_free_grid_point_and_takes_the_nearest_for_others(voxels):
    # a unit cube of obstacle at (5, 5, 5): a free grid point is its own snap; a point off the
    # grid goes to its nearest free grid point; a point in the cube has none
    data = {'bounds': {'min': [0, 0, 0], 'max': [10, 10, 10]}, 'resolution': 1,
            'obstacles': [{'type': 'voxels', 'size': 1.0, 'centers': [[5, 5, 5]]} if voxels
                          else {'type': 'box', 'center': [5, 5, 5], 'size': [1, 1, 1]}]}
    pl = Planner(parse_world(data))
    assert pl.snap((3.0, 3.0, 3.0)).tolist() == [3, 3, 3]
    assert pl.snap((3.2, 2.9, 3.4)).tolist() == [3, 3, 3]
    # a point in the cube: every join segment from it starts in the obstacle, so none
    assert pl.snap((5.0, 5.0, 5.0)) is None


def test_distance_factor_by_hand():
    """D = 1 - PL / sum(PL); one candidate or all on L: D = 1 (on the planes' rows)."""
    spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [2, 2, 1]}, 'resolution': 1})
    pl = Planner(spec, PlannerConfig(max_lateral_step=1))
    graph = LayeredGraph.build(pl.grid, pl.allowed(0, 1), (0, 1, 0), (2, 1, 0))
    pl_dist = line_distance(graph.points, [0, 1, 0], [2, 1, 0]).reshape(-1)
    rows = graph.colony_graph()
    d = distance_factor_rows(rows, pl_dist)
    # from the start the candidates (y, z) = (0|1|2, 0|1) lie at PL = 1, 0, 1, r2, 1, r2 from
    # L (the x axis through y = 1, z = 0); their sum is 3 + 2 r2
    r2 = math.sqrt(2)
    total = 3 + 2 * r2
    row = d[rows.indptr[rows.start]:rows.indptr[rows.start + 1]]
    np.testing.assert_allclose(sorted(row), sorted(1 - np.array([1, 0, 1, r2, 1, r2]) / total))
    # the last plane admits only the goal: a single candidate takes D = 1, not 0
    nl = graph.mask.shape[1]
    last = np.diff(rows.indptr)[nl:2 * nl]
    assert set(last[last > 0]) == {1}
    np.testing.assert_allclose(d[rows.indptr[nl]:rows.indptr[2 * nl]], 1.0)
    assert set(rows.indices[rows.indptr[nl]:rows.indptr[2 * nl]]) == {rows.goal}
    # all candidates on L (PL = 0): D = 1
    on_line = distance_factor_rows(rows, np.zeros_like(pl_dist))
    np.testing.assert_allclose(on_line, 1.0)


def test_dead_ends_are_dropped_and_counted(world_path):
    pl = planner_for(world_path, 'wall_hole')
    paper = pl.plan(config=PlannerConfig.preset('paper', max_lateral_step=2))  # planes
    assert paper.dead_ants > 0 and paper.ok
    pruned = pl.plan()
    assert pruned.dead_ants == 0


def test_timeout_returns_the_best_so_far(world_path):
    # should_stop ends the run as the time limit does, after a known number of iterations
    pl = planner_for(world_path, 'paper_terrain')
    polls = []

    def stop_after_five():
        polls.append(1)
        return len(polls) >= 5

    r = pl.plan(config=pl.config.replace(stall_iterations=0, iterations=100000,
                                         stop_at_optimum=False),
                should_stop=stop_after_five)
    assert r.status is PlanStatus.TIMEOUT and r.ok
    assert r.iterations == 5 and len(r.history_best) == 5
    assert_collision_free(pl, r.path)
    assert r.path_source == 'aco'
    # a limit shorter than one walk: no ant reached the goal, the exact path is the answer
    exact = pl.plan(config=pl.config.replace(max_planning_time=1e-6))
    assert exact.status is PlanStatus.TIMEOUT and exact.ok and exact.path_source == 'exact'
    assert exact.length == pytest.approx(exact.optimum)
    assert_collision_free(pl, exact.path)


def test_stall_stop(world_path):
    pl = planner_for(world_path, 'paper_terrain')
    r = pl.plan(config=pl.config.replace(stall_iterations=3, stop_at_optimum=False))
    assert r.iterations == r.best_iteration + 3
    full = pl.plan(config=pl.config.replace(stall_iterations=0, iterations=30,
                                            stop_at_optimum=False))
    assert full.iterations == 30 and len(full.history_best) == 30
    assert all(a >= b for a, b in zip(full.history_best, full.history_best[1:]))


@pytest.mark.parametrize('layering', ['planes', 'geodesic'])
def test_the_colony_stops_at_its_graphs_optimum(world_path, layering):
    pl = planner_for(world_path, 'paper_terrain')
    cfg = pl.config.replace(layering=layering, stall_iterations=0, iterations=200)
    on = pl.plan(config=cfg)
    assert on.graph_gap_percent <= 1e-7                    # the ants found the optimum ...
    assert on.iterations == on.best_iteration < 200        # ... and stopped right there
    off = pl.plan(config=cfg.replace(stop_at_optimum=False))
    assert off.iterations == 200                           # the paper's way: every iteration
    assert off.best_iteration == on.best_iteration and off.length == on.length
    paper = PlannerConfig.preset('paper')
    assert not paper.stop_at_optimum and PlannerConfig().stop_at_optimum


def test_warm_start_takes_the_previous_pheromone(world_path):
    pl = planner_for(world_path, 'paper_terrain')
    cold = pl.plan(config=pl.config.replace(local_search=False, iterations=1))
    assert cold.pheromone.shape == pl.grid.shape
    best = pl.plan(config=pl.config.replace(variant='exact'))
    # a pheromone field that marks the optimum: the first iteration already follows it
    tau = np.full(pl.grid.shape, 1.0)
    tau[tuple(pl.grid.nearest_index(best.path).T)] = 1e9
    warm = pl.plan(config=pl.config.replace(local_search=False, iterations=1),
                   initial_pheromone=tau)
    assert cold.length > best.length + 1.0
    assert warm.length == pytest.approx(best.length)


def test_history_and_result_dict(world_path):
    r = planner_for(world_path, 'one_box').plan()
    d = r.to_dict()
    for key in ('status', 'path', 'length', 'iterations', 'best_iteration', 'history',
                'optimum', 'planning_time_s', 'variant', 'seed', 'error'):
        assert key in d
    assert d['error'] is None and len(d['history']) == d['iterations']
    assert d['history'][d['best_iteration'] - 1] == pytest.approx(d['length'])


def test_the_pheromone_of_a_plan_is_kept_as_its_points_and_warm_starts_a_chain():
    # a result's pheromone holds the grid points of its graph (the rest is the initial
    # pheromone); as a warm start it gives the next plan the same values as its dense array
    from aco_planner.core.result import Pheromone
    spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [12, 6, 4]}, 'resolution': 0.5,
                        'start': [1, 1, 1], 'goal': [11, 5, 3],
                        'obstacles': [{'type': 'box', 'center': [6, 3, 2],
                                       'size': [1, 4, 4]}]})
    pl = Planner(spec, PlannerConfig(layering='geodesic', stop_at_optimum=False,
                                     iterations=3))
    first = pl.plan()
    tau = first.pheromone
    assert isinstance(tau, Pheromone) and tau.shape == pl.grid.shape
    dense = np.asarray(tau)
    assert dense.shape == pl.grid.shape
    assert np.count_nonzero(dense != pl.config.tau0) <= len(tau.flat) < pl.grid.size
    flat = np.arange(pl.grid.size)
    np.testing.assert_array_equal(tau.at(flat), dense.reshape(-1))
    # a chain: the second plan warm-started from the first, by the object or by its array
    other = pl.plan([1, 5, 1], [11, 1, 3], initial_pheromone=tau)
    by_array = pl.plan([1, 5, 1], [11, 1, 3], initial_pheromone=dense)
    np.testing.assert_array_equal(other.path, by_array.path)
    np.testing.assert_array_equal(np.asarray(other.pheromone), np.asarray(by_array.pheromone))
    assert other.pheromone.base == pl.config.tau0             # still one level deep
    third = pl.plan(initial_pheromone=other.pheromone)
    assert third.ok and np.isscalar(third.pheromone.base)


def test_a_warm_start_from_a_result_on_the_planes(world_path):
    # the planes' graph holds its points per plane (a 2-D index): the result's pheromone
    # warm-starts the next plan there as on the geodesic layering, like its dense array
    pl = planner_for(world_path, 'paper_terrain')
    cfg = pl.config.replace(local_search=False, iterations=2, layering='planes')
    first = pl.plan(config=cfg)
    assert first.layering == 'planes' and first.pheromone is not None
    by_object = pl.plan(config=cfg, initial_pheromone=first.pheromone)
    by_array = pl.plan(config=cfg, initial_pheromone=np.asarray(first.pheromone))
    assert by_object.ok and by_object.layering == 'planes'
    np.testing.assert_array_equal(by_object.path, by_array.path)
    np.testing.assert_array_equal(np.asarray(by_object.pheromone),
                                  np.asarray(by_array.pheromone))


def test_the_compiled_loops_read_the_clock_of_perf_counter():
    # the loops compare the clock with deadlines taken from time.perf_counter: a read from
    # compiled code lies between two reads around it (another clock, such as the wall clock,
    # would not), also from inside a compiled loop
    import time
    from aco_planner.core.compiled import monotonic, njit

    @njit
    def inside(n):
        t = 0.0
        for _ in range(n):
            t = max(t, monotonic())
        return t

    for clock in (monotonic, lambda: inside(3)):
        before = time.perf_counter()
        got = clock()
        assert before <= got <= time.perf_counter()
