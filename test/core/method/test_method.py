"""
The paper's method checked exactly: Eq. 1, Eq. 2, fuzzy Q, the stall stop, the Allowed window.

The graphs are built by hand, small enough to work out on paper: a start, one layer of four
candidates and the goal.  Local search, the pheromone floor and the elitist deposit are off,
so every number below follows from the paper's formulas alone:

* Eq. 2 after one iteration: tau = (1 - rho) tau_before + Q / Nt on every point an ant
  passed, with Q from the fuzzy controller at (NC = 1, d = the ant's length) for the improved
  variant and the fixed Q for the conventional one;
* Eq. 1: an ant at P picks Q in Allowed(P) with probability tau_Q D_Q / d(P, Q), normalised
  (improved), or tau_Q / d(P, Q) (conventional).  After one iteration of many ants, Eq. 2
  tells how many ants passed each candidate, and a chi-square test compares those counts
  with the probabilities computed here.

The same checks run on the graphs of both layerings, the paper's planes and the geodesic
layering, which the one colony (:func:`run_aco`) walks as compressed rows.
"""

import math

from aco_planner.core.grid.region import Region
from aco_planner.core.layering.geodesic import GeodesicGraph
from aco_planner.core.layering.planes import LayeredGraph
from aco_planner.core.method.colony import (CONVENTIONAL, fuzzy_q, IMPROVED, line_distance,
                                            run_aco)
from aco_planner.core.method.fuzzy import FuzzyQ
from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.world.spec import parse_world
import numpy as np
import pytest
from scipy import stats
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

# the hand-built graph: start S = (0, 1, 0), candidates C_n = (1, n, 0) for n = 0..3,
# goal G = (2, 1, 0).  L is the line y = 1, so PL = (1, 0, 1, 2) and sum(PL) = 4.
CAND_Y = np.array([0.0, 1.0, 2.0, 3.0])
PL = np.abs(CAND_Y - 1.0)
D_BY_HAND = 1.0 - PL / PL.sum()                                 # 0.75, 1, 0.75, 0.5
D_SG = np.sqrt(1.0 + (CAND_Y - 1.0) ** 2)                       # d(S, C_n) = d(C_n, G)
TAU_CAND = np.array([1.0, 2.0, 0.5, 3.0])                        # the pheromone before
START, GOAL = np.array([0.0, 1.0, 0.0]), np.array([2.0, 1.0, 0.0])
STRAIGHT = 2.0
LAYERINGS = ['planes', 'geodesic']


def config(**changes):
    base = {'ants': 1, 'iterations': 1, 'rho': 0.3, 'local_search': False, 'shortcut': False,
            'tau_min_ratio': 0.0, 'elitist_weight': 0.0, 'stall_iterations': 0, 'tau0': 1.0}
    base.update(changes)
    return PlannerConfig(**base)


def planes_graph():
    """Layer 0: S (lateral node 1); layer 1: the four candidates; layer 2: G (node 1)."""
    nl = 4
    nbr = np.tile(np.arange(nl), (nl, 1))                       # whole plane: candidate k is k
    mask = np.zeros((2, nl, nl), dtype=bool)
    mask[0, 1, :] = True                                        # S -> every candidate
    mask[1, :, 1] = True                                        # every candidate -> G
    dist = np.sqrt(1.0 + (np.arange(nl)[:, None] - np.arange(nl)[None, :]) ** 2.0)
    points = np.zeros((3, nl, 3))
    points[:, :, 0] = np.arange(3)[:, None]
    points[:, :, 1] = np.arange(nl)[None, :]
    grid_flat = np.arange(3 * nl).reshape(3, nl)
    graph = LayeredGraph(mask=mask, nbr=nbr, dist=dist, points=points, grid_flat=grid_flat,
                         start_node=1, goal_node=1, lateral_shape=(nl, 1), window=-1)
    tau = np.ones((3, nl))
    tau[1] = TAU_CAND
    pl = line_distance(points, START, GOAL)
    return graph, tau, pl


def geodesic_graph():
    """Node 0: S; nodes 1..4: the candidates; node 5: G; phi the distance to G."""
    points = np.vstack([START, np.column_stack([np.ones(4), CAND_Y, np.zeros(4)]), GOAL])
    indptr = np.array([0, 4, 5, 6, 7, 8, 8])
    indices = np.array([1, 2, 3, 4, 5, 5, 5, 5])
    dist = np.concatenate([D_SG, D_SG])
    phi = np.concatenate([[STRAIGHT], D_SG, [0.0]])
    coords = points.astype(np.int64)
    cell_node = np.zeros((3, 4, 1), dtype=np.int64)              # 1 + node, 0: none
    cell_node[tuple(coords.T)] = np.arange(1, 7)
    graph = GeodesicGraph(points=points, grid_flat=np.arange(6), coords=coords, phi=phi,
                          indptr=indptr, indices=indices, dist=dist, start_node=0, goal_node=5,
                          region=Region(np.zeros(3, np.int64), np.array([2, 3, 0])),
                          cell_node=cell_node, order=np.argsort(phi, kind='stable'))
    tau = np.ones(6)
    tau[1:5] = TAU_CAND
    return graph, tau, line_distance(points, START, GOAL)


def run(layering, cfg, improved):
    """Run one ACO on the hand-built graph; return the run, tau before, candidates' taus."""
    if layering == 'planes':
        graph, tau, pl = planes_graph()
        out = run_aco(graph, cfg, np.random.default_rng(cfg.seed),
                      variant=IMPROVED if improved else CONVENTIONAL, pl=pl,
                      straight=STRAIGHT, initial_pheromone=tau)
        return out, tau, (lambda t: t[1]), (lambda nodes: int(nodes[1]))
    graph, tau, pl = geodesic_graph()
    out = run_aco(graph, cfg, np.random.default_rng(cfg.seed),
                  variant=IMPROVED if improved else CONVENTIONAL,
                  pl=pl, straight=STRAIGHT, initial_pheromone=tau)
    return out, tau, (lambda t: t[1:5]), (lambda nodes: int(nodes[1]) - 1)


def q_of(cfg, improved, lengths):
    """Q of Eq. 2 for ants of these lengths in iteration 1, worked out apart from the ACO."""
    if not improved:
        return np.full(len(lengths), cfg.q_fixed)
    f = FuzzyQ(nc_max=cfg.iterations, d_min=STRAIGHT, d_max=STRAIGHT * cfg.d_max_factor,
               q_max=cfg.q_max)
    return np.array([f(1, d) for d in lengths])


def test_the_hand_built_graph_separates_the_rules():
    """The checks below can tell D from no D and fuzzy Q from the fixed Q on this graph."""
    cfg = config()
    q_fuzzy = q_of(cfg, True, 2 * D_SG)
    assert np.all(np.abs(q_fuzzy - cfg.q_fixed) > 0.5)
    with_d = TAU_CAND * D_BY_HAND / D_SG
    without = TAU_CAND / D_SG
    assert np.max(np.abs(with_d / with_d.sum() - without / without.sum())) > 0.05
    # the project's controller at the plan's universe is the same controller
    assert fuzzy_q(cfg, STRAIGHT)(1, 3.0) == pytest.approx(q_of(cfg, True, [3.0])[0])


@pytest.mark.parametrize('layering', LAYERINGS)
@pytest.mark.parametrize('improved', [True, False])
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_eq2_one_ant_one_iteration(layering, improved, seed):
    cfg = config(seed=seed)
    out, tau0, cand, picked = run(layering, cfg, improved)
    assert out.iterations == 1 and out.best_nodes is not None
    n = picked(out.best_nodes)
    length = 2 * D_SG[n]
    assert out.best_length == pytest.approx(length, abs=1e-12)
    q = q_of(cfg, improved, [length])[0]
    nt = 3                                                      # S, C_n and G
    expect = (1.0 - cfg.rho) * tau0
    if layering == 'planes':
        expect[np.arange(3), out.best_nodes] += q / nt
    else:
        expect[out.best_nodes] += q / nt
    np.testing.assert_allclose(out.pheromone, expect, rtol=0, atol=1e-12)


@pytest.mark.parametrize('layering', LAYERINGS)
@pytest.mark.parametrize('improved', [True, False])
def test_eq1_choice_frequencies(layering, improved):
    """The counts of 20,000 ants over the candidates against tau D / d (or tau / d)."""
    ants = 20000
    cfg = config(ants=ants, seed=11)
    out, tau0, cand, _ = run(layering, cfg, improved)
    q = q_of(cfg, improved, 2 * D_SG)
    deposited = cand(out.pheromone) - (1.0 - cfg.rho) * cand(tau0)
    counts = deposited * 3 / q                                  # Eq. 2 undone: ants per node
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    counts = np.round(counts)
    assert counts.sum() == ants
    weight = TAU_CAND * (D_BY_HAND if improved else 1.0) / D_SG
    p = weight / weight.sum()
    chi2 = stats.chisquare(counts, ants * p)
    assert chi2.pvalue > 1e-3, (counts / ants, p)


@pytest.mark.parametrize('layering', LAYERINGS)
def test_evaporation_alone_where_no_ant_passed(layering):
    """A candidate of zero pheromone is never chosen; it keeps (1 - rho) * 0."""
    cfg = config(ants=50, seed=3)
    if layering == 'planes':
        graph, tau, pl = planes_graph()
        tau[1, 3] = 0.0
        out = run_aco(graph, cfg, np.random.default_rng(3), variant=IMPROVED, pl=pl,
                      straight=STRAIGHT, initial_pheromone=tau)
        untouched = out.pheromone[1, 3]
        other = out.pheromone[0, 0]                              # a node off every walk
        other_before = tau[0, 0]
    else:
        graph, tau, pl = geodesic_graph()
        tau[4] = 0.0
        out = run_aco(graph, cfg, np.random.default_rng(3), variant=IMPROVED, pl=pl,
                      straight=STRAIGHT, initial_pheromone=tau)
        untouched = out.pheromone[4]
        other, other_before = None, None
    assert untouched == 0.0
    if other is not None:
        assert other == pytest.approx((1.0 - cfg.rho) * other_before, abs=1e-15)


@pytest.mark.parametrize('layering', LAYERINGS)
@pytest.mark.parametrize('stall', [1, 4])
def test_stall_stop_counts_iterations(layering, stall):
    """One route only: the best is found in iteration 1, the run stops at 1 + stall."""
    cfg = config(ants=3, iterations=50, stall_iterations=stall)
    if layering == 'planes':
        graph, tau, pl = planes_graph()
        graph.mask[0, 1, :] = [False, True, False, False]
        out = run_aco(graph, cfg, np.random.default_rng(0), variant=IMPROVED, pl=pl,
                      straight=STRAIGHT, initial_pheromone=tau)
    else:
        graph, tau, pl = geodesic_graph()
        tau[[1, 3, 4]] = 0.0                                    # only C_1 can be chosen
        out = run_aco(graph, cfg, np.random.default_rng(0), variant=IMPROVED, pl=pl,
                      straight=STRAIGHT, initial_pheromone=tau)
    assert out.best_iteration == 1
    assert out.iterations == 1 + stall
    assert len(out.history_best) == 1 + stall
    assert not out.timed_out


@pytest.mark.parametrize('layering', LAYERINGS)
def test_no_stall_stop_runs_every_iteration(layering):
    cfg = config(ants=2, iterations=7, stall_iterations=0)
    out, *_ = run(layering, cfg, True)
    assert out.iterations == 7 and len(out.history_best) == 7


# ---------------------------------------------------------------- Allowed sets and corridor
def empty_world(n=7):
    return parse_world({'bounds': {'min': [0, 0, 0], 'max': [n - 1, n - 1, n - 1]},
                        'resolution': 1})


@pytest.mark.parametrize('window', [1, 2])
def test_geodesic_allowed_sets_are_the_window_with_phi_decreasing(window):
    """Every Allowed(P) is exactly the corridor points within the window of smaller phi."""
    planner = Planner(empty_world())
    cfg = PlannerConfig(layering='geodesic', max_lateral_step=window, geodesic_slack=0.3)
    s_idx, g_idx = np.array([0, 1, 2]), np.array([6, 4, 3])
    graph, _, why = planner.geodesic_graph(s_idx, g_idx, cfg)
    assert why is None
    pos = {tuple(c): i for i, c in enumerate(graph.coords)}
    for p in range(graph.node_count):
        got = set(graph.indices[graph.indptr[p]:graph.indptr[p + 1]].tolist())
        want = set()
        for off in np.ndindex(2 * window + 1, 2 * window + 1, 2 * window + 1):
            o = np.array(off) - window
            q = pos.get(tuple(graph.coords[p] + o))
            if q is not None and np.any(o) and graph.phi[q] < graph.phi[p] - 1e-12:
                want.add(q)
        assert got == want, p
    np.testing.assert_allclose(
        graph.dist, np.linalg.norm(graph.points[graph.indices]
                                   - graph.points[np.repeat(np.arange(graph.node_count),
                                                            np.diff(graph.indptr))], axis=1))


@pytest.mark.parametrize('window', [1, 2])
def test_planes_allowed_sets_are_the_lateral_window(window):
    planner = Planner(empty_world(6))
    allowed = planner.allowed(0, window)
    graph = LayeredGraph.build(planner.grid, allowed, np.array([0, 2, 2]), np.array([5, 3, 1]))
    steps, nl, kk = graph.mask.shape
    assert kk == (2 * window + 1) ** 2
    middle = graph.mask[1]                                      # an inner layer: all free
    for n in range(nl):
        to = graph.nbr[n][middle[n]]
        db, dc = np.abs(to // 6 - n // 6), np.abs(to % 6 - n % 6)
        assert db.max() <= window and dc.max() <= window
        b, c = divmod(n, 6)
        inside = sum(1 for u in range(-window, window + 1) for v in range(-window, window + 1)
                     if 0 <= b + u < 6 and 0 <= c + v < 6)
        assert middle[n].sum() == inside


@pytest.mark.parametrize('slack, extra', [(0.0, 0.0), (0.05, 0.0), (0.3, 0.0), (0.3, 1.0)])
def test_corridor_is_exactly_the_routes_within_the_slack(slack, extra):
    """Nodes: the points of phi_s + phi_g <= min((1 + slack) L, L + extra), by Dijkstra."""
    n = 7
    planner = Planner(empty_world(n))
    cfg = PlannerConfig(layering='geodesic', geodesic_slack=slack, geodesic_extra=extra,
                        region_margin=8)
    s_idx, g_idx = np.array([0, 1, 2]), np.array([6, 4, 3])
    graph, _, _ = planner.geodesic_graph(s_idx, g_idx, cfg)
    assert graph.region.size == n ** 3                          # the whole world
    # 26-connected grid of the empty world, by scipy
    idx = np.array(list(np.ndindex(n, n, n)))
    flat = {tuple(v): i for i, v in enumerate(idx)}
    rows, cols, w = [], [], []
    for i, v in enumerate(idx):
        for o in np.ndindex(3, 3, 3):
            o = np.array(o) - 1
            j = flat.get(tuple(v + o))
            if j is not None and np.any(o):
                rows.append(i)
                cols.append(j)
                w.append(math.sqrt(float(o @ o)))
    m = csr_matrix((w, (rows, cols)), shape=(len(idx), len(idx)))
    d = dijkstra(m, indices=[flat[tuple(s_idx)], flat[tuple(g_idx)]])
    total = d[0, flat[tuple(g_idx)]]
    bound = min((1 + slack) * total, total + extra if extra > 0 else np.inf)
    want = {tuple(v) for i, v in enumerate(idx) if d[0, i] + d[1, i] <= bound + 1e-9}
    if extra > 0:
        assert len(want) < sum(d[0] + d[1] <= (1 + slack) * total + 1e-9)   # the extra cuts
    got = {tuple(c) for c in graph.coords}
    assert got == want
    np.testing.assert_allclose(graph.phi, [d[1, flat[tuple(c)]] for c in graph.coords])


def test_exact_optimum_is_the_best_route_not_a_good_one():
    """Hand-built DAG: S -> A -> G costs 1 + 1, S -> B -> G 1.5 + 1, S -> G 2.2."""
    points = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 0, 0]])
    indptr = np.array([0, 3, 4, 5, 5])
    indices = np.array([3, 2, 1, 3, 3])
    dist = np.array([2.2, 1.5, 1.0, 1.0, 1.0])
    phi = np.array([2.0, 1.0, 1.0, 0.0])
    graph = GeodesicGraph(points=points, grid_flat=np.arange(4), coords=points.astype(int),
                          phi=phi, indptr=indptr, indices=indices, dist=dist, start_node=0,
                          goal_node=3, region=Region(np.zeros(3, np.int64), np.array([2, 1, 0])),
                          cell_node=np.zeros((3, 2, 1), np.int64),
                          order=np.argsort(phi, kind='stable'))
    ctg, choice = graph.cost_to_go()
    np.testing.assert_allclose(ctg, [2.0, 1.0, 1.0, 0.0])
    assert graph.follow(choice).tolist() == [0, 1, 3]
    # the planes' programme on the hand-built planes graph: the straight route, 2
    pg, _, _ = planes_graph()
    ctg, choice = pg.cost_to_go()
    assert ctg[0, 1] == pytest.approx(2.0)
    assert pg.follow(choice).tolist() == [1, 1, 1]


def test_should_stop_after_each_iteration_gives_the_run_of_that_many_iterations():
    """
    The geodesic colony run one iteration a call (should_stop) equals the run in one call.

    (The conventional variant: the fuzzy Q's NC universe is the number of iterations.)
    """
    graph, tau, pl = geodesic_graph()
    cfg = config(ants=5, iterations=40, elitist_weight=1.0, tau_min_ratio=0.05, seed=4,
                 local_search=True)
    polls = []

    def after_three():
        polls.append(1)
        return len(polls) >= 3

    kw = {'variant': CONVENTIONAL, 'pl': pl, 'straight': STRAIGHT, 'initial_pheromone': tau}
    stopped = run_aco(graph, cfg, np.random.default_rng(4), should_stop=after_three,
                      **kw)
    three = run_aco(graph, cfg.replace(iterations=3), np.random.default_rng(4), **kw)
    assert stopped.iterations == three.iterations == 3 and len(polls) == 3
    assert stopped.timed_out and not three.timed_out
    np.testing.assert_array_equal(stopped.pheromone, three.pheromone)
    np.testing.assert_array_equal(stopped.best_nodes, three.best_nodes)
    assert stopped.history_best == three.history_best
    assert stopped.history_mean == three.history_mean


def test_line_distance_of_rows_is_the_cross_product():
    rng = np.random.default_rng(5)
    points, a, b = rng.uniform(-5, 5, (40, 3)), rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3)
    u = (b - a) / np.linalg.norm(b - a)
    want = np.linalg.norm(np.cross(points - a, u), axis=1)
    np.testing.assert_allclose(line_distance(points, a, b), want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(line_distance(points[None], a, b)[0], want, rtol=1e-12,
                               atol=1e-12)                 # (..., 3): the numpy path
    np.testing.assert_allclose(line_distance(points, a, a), np.linalg.norm(points - a, axis=1))


def test_a_seed_gives_the_run_of_its_generator():
    """run_aco with the seed (the kept walk seeds) equals it with the Generator."""
    graph, tau, pl = geodesic_graph()
    cfg = config(ants=7, iterations=6, seed=9)
    kw = {'variant': IMPROVED, 'pl': pl, 'straight': STRAIGHT, 'initial_pheromone': tau}
    by_seed = run_aco(graph, cfg, 9, **kw)
    by_rng = run_aco(graph, cfg, np.random.default_rng(9), **kw)
    np.testing.assert_array_equal(by_seed.pheromone, by_rng.pheromone)
    assert by_seed.history_mean == by_rng.history_mean and by_seed.iterations == 6
    other = run_aco(graph, cfg, 10, **kw)
    assert not np.array_equal(other.pheromone, by_seed.pheromone)
