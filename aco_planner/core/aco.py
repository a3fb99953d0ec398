"""
Improved (fuzzy) and conventional ant colony optimisation on the layered graph.

Paper, sections 3 and 4.  Every ant walks from the start plane to the goal plane choosing the
next point by roulette over its Allowed set with

* improved, Eq. 1:      p(P_i -> P_{i+1}) ~ tau_{i+1} / d(P_i, P_{i+1}) * D,
  with the distance factor D = 1 - PL_{i+1} / sum(PL_{i+1}) over the Allowed set, PL the
  distance from the candidate to the straight line L through start and goal;
* conventional:         p(P_i -> P_{i+1}) ~ tau_{i+1} / d(P_i, P_{i+1})   (alpha = beta = 1).

Pheromone lives on points.  After each iteration every point evaporates and every ant that
reached the goal deposits on the points it passed (Eq. 2)::

    tau(t + n) = (1 - rho) tau(t) + sum over ants of Q / Nt

with Nt the number of points the ant passed and Q from the fuzzy controller F(NC, d)
(improved) or fixed (conventional).  Where the formula breaks, D is taken as 1: a single
candidate (the formula gives 0) or candidates all on L (0 / 0).

Options beyond the paper (off in the ``paper`` preset): a pheromone floor
``tau_min_ratio * max(tau)`` (MAX-MIN ant system), an ``elitist_weight`` deposit on the
best-so-far path, and a ``local_search`` that replaces each iteration's best ant by the
shortest path within ``local_search_radius`` cells of it (:func:`corridor_improve`) before
the deposit.

On the planes the ants are simulated together, one vectorised step per plane; on the geodesic
layering the whole colony runs compiled (:func:`~aco_planner.core.geodesic_walk.colony`).
Every random number comes from the one ``numpy.random.Generator`` of the plan's seed.
"""

from dataclasses import dataclass, field
import functools
import time
from typing import List, Optional

import numpy as np

from .compiled import njit
from .fuzzy import FuzzyQ
from .geodesic_walk import AT_OPTIMUM, BEST_COUNT, BEST_ITER, colony, DEAD, \
    distance_factor_rows, ITERATIONS, TIMED_OUT
from .layered import LayeredGraph
from .params import PlannerConfig


@dataclass
class AcoRun:
    """Outcome of one ACO run on a layered graph."""

    best_nodes: Optional[np.ndarray]
    best_length: float
    iterations: int
    best_iteration: int
    history_best: List[float] = field(default_factory=list)
    history_mean: List[float] = field(default_factory=list)
    dead_ants: int = 0
    timed_out: bool = False
    reached_optimum: bool = False            # stopped by stop_at_optimum
    pheromone: Optional[np.ndarray] = None      # (T + 1, Nl), layered


def distance_factor(graph: LayeredGraph, pl: np.ndarray, mode: str = 'sum') -> np.ndarray:
    """
    Return D of Eq. 1 for every edge, shape (T, Nl, K); 0 where not Allowed.

    ``pl`` (T + 1, Nl) is the distance [m] from every node to the line L.  ``mode`` 'sum' is
    the paper's D = 1 - PL / sum(PL); 'max' (beyond the paper) is D = 1 - PL / max(PL), which
    spans [0, 1] whatever the size of the Allowed set.
    """
    out = np.zeros(graph.mask.shape)
    for t in range(graph.mask.shape[0]):                      # a layer at a time: small temps
        m = graph.mask[t]
        pl_next = np.where(m, pl[t + 1][graph.nbr], 0.0)      # (Nl, K)
        total = (pl_next.max(axis=1) if mode == 'max' else pl_next.sum(axis=1))[:, None]
        count = m.sum(axis=1)[:, None]
        with np.errstate(invalid='ignore', divide='ignore'):
            d = 1.0 - pl_next / total
        d = np.where((count <= 1) | (total <= 0.0), 1.0, d)   # the formula breaks: D = 1
        out[t] = np.where(m, d, 0.0)
    return out


def _tube(radius):
    return np.array([(u, v) for u in range(-radius, radius + 1)
                     for v in range(-radius, radius + 1)])


def corridor_improve(graph: LayeredGraph, nodes: np.ndarray, length: float, radius: int = 1,
                     rounds: int = 4, deadline: float = float('inf')):
    """
    Local search: the shortest path of the layered graph within ``radius`` cells of ``nodes``.

    Dynamic programming over the (2 radius + 1)^2 lateral neighbourhood ("corridor") of the
    path on every plane, repeated up to ``rounds`` times while it shortens the path (each
    round recentres the corridor on the new path).  The result uses only Allowed edges of
    ``graph``; no new round starts after ``deadline``.  Returns ``(nodes, length)``.
    """
    nb, nc = graph.lateral_shape
    steps = graph.steps
    tube = _tube(radius)
    centre = len(tube) // 2
    m = len(tube)
    t_idx = np.arange(steps)[:, None, None]
    cols = np.arange(m)
    for r in range(rounds):
        if r and time.perf_counter() > deadline:
            break
        tb = nodes[:, None] // nc + tube[None, :, 0]
        tc = nodes[:, None] % nc + tube[None, :, 1]
        valid = (tb >= 0) & (tb < nb) & (tc >= 0) & (tc < nc)
        valid[0] = valid[-1] = False
        valid[0, centre] = valid[-1, centre] = True        # start and goal stay fixed
        tn = np.where(valid, tb * nc + tc, 0)
        frm = tn[:-1, :, None]
        to = tn[1:, None, :]
        k = graph.candidate_index(frm, to)                      # (T, M, M)
        ks = np.where(k >= 0, k, 0)
        ok = valid[:-1, :, None] & valid[1:, None, :] & (k >= 0) & graph.mask[t_idx, frm, ks]
        cost = np.where(ok, graph.dist[frm, ks], np.inf)
        acc = np.full(m, np.inf)
        acc[centre] = 0.0
        back = np.empty((steps, m), dtype=np.int64)
        for t in range(steps):
            tot = acc[:, None] + cost[t]
            back[t] = np.argmin(tot, axis=0)
            acc = tot[back[t], cols]
        new_len = float(acc[centre])
        if not new_len < length - 1e-9:
            break
        j = centre
        out = np.empty_like(nodes)
        out[steps] = tn[steps, j]
        for t in range(steps - 1, -1, -1):
            j = back[t, j]
            out[t] = tn[t, j]
        nodes, length = out, new_len
    return nodes, length


def line_distance(points: np.ndarray, a, b) -> np.ndarray:
    """Distance [m] from points (..., 3) to the infinite straight line through a and b."""
    a = np.asarray(a, float)
    u = np.asarray(b, float) - a
    n = float(np.sqrt(u @ u))
    points = np.asarray(points, float)
    if points.ndim == 2 and a.shape == (3,) and n > 0.0:       # (N, 3): one compiled pass
        return _line_distance_rows(np.ascontiguousarray(points), a, u / n)
    d = points - a
    if n == 0.0:
        return np.sqrt(np.einsum('...i,...i->...', d, d))
    u = u / n
    # |d x u|, written out (np.cross costs more than the arithmetic on a plan's few points)
    cx = d[..., 1] * u[2] - d[..., 2] * u[1]
    cy = d[..., 2] * u[0] - d[..., 0] * u[2]
    cz = d[..., 0] * u[1] - d[..., 1] * u[0]
    return np.sqrt(cx * cx + cy * cy + cz * cz)


@njit(cache=True)
def _line_distance_rows(points, a, u):
    """|(p - a) x u| for every row p of ``points`` (u a unit vector)."""
    out = np.empty(points.shape[0])
    for t in range(points.shape[0]):
        dx, dy, dz = points[t, 0] - a[0], points[t, 1] - a[1], points[t, 2] - a[2]
        cx = dy * u[2] - dz * u[1]
        cy = dz * u[0] - dx * u[2]
        cz = dx * u[1] - dy * u[0]
        out[t] = np.sqrt(cx * cx + cy * cy + cz * cz)
    return out


def run_aco(graph: LayeredGraph, config: PlannerConfig, rng: np.random.Generator, *,
            improved: bool, pl: Optional[np.ndarray], straight: float,
            deadline: float = float('inf'), extra_nodes: int = 0,
            initial_pheromone: Optional[np.ndarray] = None, should_stop=None,
            optimum: Optional[float] = None) -> AcoRun:
    """
    Run the improved or the conventional ACO (paper section 4, steps 1-4).

    Parameters
    ----------
    graph : LayeredGraph
        The Allowed sets (already pruned of dead ends when that option is on).
    config : PlannerConfig
        Ants, iterations, rho, Q, fuzzy breakpoints, stopping, options.
    rng : numpy.random.Generator
        The source of every random draw.
    improved : bool
        Eq. 1 with D and fuzzy Q (True), or the conventional ACO (False).
    pl : ndarray (T + 1, Nl) or None
        Distance of every node to L (needed when ``improved``).
    straight : float
        The straight-line distance start-goal [m]: the lower end of the d universe.
    deadline : float
        ``time.perf_counter()`` value after which the run stops (status TIMEOUT).
    extra_nodes : int
        Points of the path outside the layered graph (start/goal joins), counted in Nt.
    initial_pheromone : ndarray (T + 1, Nl), optional
        Warm start; ``config.tau0`` everywhere otherwise.
    should_stop : callable, optional
        Polled after every iteration; True stops the run like the deadline does.
    optimum : float, optional
        The exact optimum of ``graph`` [m]: with ``config.stop_at_optimum`` the run stops
        once its best path is that short.

    """
    steps, nl, kk = graph.mask.shape
    ants = config.ants
    rho = config.rho
    nt = steps + 1 + extra_nodes                                  # points passed by an ant
    dist = graph.dist
    if improved:
        eta = distance_factor(graph, pl, config.distance_factor)
        eta /= dist[None]                                         # D / d
        fuzzy = fuzzy_q(config, straight)
    else:
        eta = np.where(graph.mask, 1.0 / dist[None], 0.0)
        fuzzy = None
    eta_flat = eta.reshape(steps, nl * kk)
    nbr = graph.nbr
    if initial_pheromone is not None:
        tau = np.array(initial_pheromone, dtype=float, copy=True)
    else:
        tau = np.full((steps + 1, nl), config.tau0)
    layer_rows = np.arange(steps + 1)[:, None]
    arange_ants = np.arange(ants)
    koff = np.arange(kk)[None, :]
    best_nodes, best_len, best_iter = None, np.inf, 0
    run = AcoRun(best_nodes=None, best_length=np.inf, iterations=0, best_iteration=0)
    for it in range(1, config.iterations + 1):
        rand = rng.random((steps, ants))
        cur = np.full(ants, graph.start_node, dtype=np.int64)
        visited = np.empty((steps + 1, ants), dtype=np.int64)
        visited[0] = cur
        length = np.zeros(ants)
        alive = np.ones(ants, dtype=bool)
        aborted = False
        for t in range(steps):
            if (t & 7) == 7 and time.perf_counter() > deadline:
                aborted = True                                    # the time limit, mid-walk
                break
            cand = nbr[cur]                                       # (A, K)
            w = eta_flat[t][cur[:, None] * kk + koff] * tau[t + 1][cand]
            cs = np.cumsum(w, axis=1)
            total = cs[:, -1]
            alive &= total > 0.0                                  # dead end: the ant is dropped
            r = (1.0 - rand[t]) * total                           # roulette, r in (0, total]
            k = np.minimum((cs < r[:, None]).sum(axis=1), kk - 1)
            length += dist[cur, k]
            cur = cand[arange_ants, k]
            visited[t + 1] = cur
        if aborted:
            run.timed_out = True                                  # this iteration is dropped
            break
        run.dead_ants += int((~alive).sum())
        tau *= (1.0 - rho)                                        # Eq. 2: evaporation everywhere
        if alive.any():
            lens = length[alive]
            if config.local_search:
                j = int(np.argmin(lens))
                col = np.flatnonzero(alive)[j]
                visited[:, col], lens[j] = corridor_improve(
                    graph, visited[:, col], lens[j], radius=config.local_search_radius,
                    rounds=config.local_search_rounds, deadline=deadline)
            q = fuzzy(it, lens) if improved else np.full(len(lens), config.q_fixed)
            dep = np.broadcast_to(q / nt, (steps + 1, len(lens)))
            np.add.at(tau, (np.broadcast_to(layer_rows, dep.shape), visited[:, alive]), dep)
            j = int(np.argmin(lens))
            if lens[j] < best_len - 1e-12:
                best_len = float(lens[j])
                best_nodes = visited[:, alive][:, j].copy()
                best_iter = it
            run.history_mean.append(float(lens.mean()))
        else:
            run.history_mean.append(float('nan'))
        if best_nodes is not None and config.elitist_weight > 0.0:
            q_best = fuzzy(it, best_len) if improved else config.q_fixed
            tau[np.arange(steps + 1), best_nodes] += config.elitist_weight * q_best / nt
        if _close_iteration(run, tau, config, it, best_nodes, best_len, best_iter, deadline,
                            should_stop, optimum):
            break
    run.best_nodes, run.best_length, run.best_iteration = best_nodes, best_len, best_iter
    run.pheromone = tau
    return run


def fuzzy_q(config: PlannerConfig, straight: float) -> FuzzyQ:
    """Return the fuzzy Q controller of a plan: d's universe [L, d_max_factor L]."""
    return FuzzyQ(nc_max=config.iterations, d_min=straight,
                  d_max=max(straight * config.d_max_factor, straight + 1e-9),
                  q_max=config.q_max, nc_points=config.fuzzy_nc_points,
                  d_points=config.fuzzy_d_points, q_points=config.fuzzy_q_points)


def _close_iteration(run, tau, config, it, best_nodes, best_len, best_iter, deadline,
                     should_stop, optimum=None) -> bool:
    """
    Apply the pheromone floor, record the iteration, and return whether to stop.

    With ``stop_at_optimum`` the run ends once its best path is as short as ``optimum``,
    the exact optimum of the same graph (no later iteration can find a shorter one).
    """
    if config.tau_min_ratio > 0.0:
        np.maximum(tau, config.tau_min_ratio * tau.max(), out=tau)
    run.history_best.append(best_len)
    run.iterations = it
    if (config.stall_iterations and best_nodes is not None
            and it - best_iter >= config.stall_iterations):
        return True
    if (config.stop_at_optimum and optimum is not None and best_nodes is not None
            and best_len <= optimum + 1e-9 * max(abs(optimum), 1.0)):
        run.reached_optimum = True
        return True
    if time.perf_counter() > deadline or (should_stop is not None and should_stop()):
        run.timed_out = it < config.iterations
        return True
    return False


@functools.lru_cache(maxsize=8)
def walk_seeds(seed: int, n: int) -> np.ndarray:
    """
    Return the walks' seeds of :func:`run_aco_geodesic` for ``rng`` = ``seed`` (kept).

    The numbers ``numpy.random.default_rng(seed)`` draws first, read-only: a plan of the
    same seed draws them again otherwise (creating the Generator costs more than a walk).
    """
    seeds = np.random.default_rng(seed).integers(0, 2 ** 31 - 1, size=n)
    seeds.flags.writeable = False
    return seeds


def run_aco_geodesic(graph, config: PlannerConfig, rng, *,
                     improved: bool, pl: Optional[np.ndarray], straight: float,
                     deadline: float = float('inf'), extra_nodes: int = 0,
                     initial_pheromone: Optional[np.ndarray] = None,
                     should_stop=None, optimum: Optional[float] = None) -> AcoRun:
    """
    Run the improved or the conventional ACO on the geodesic layering (steps 1-4 as above).

    Same rules as :func:`run_aco` on a :class:`~aco_planner.core.geodesic.GeodesicGraph`:
    Eq. 1's roulette over Allowed(P) (D from the distance to L over Allowed(P)), Eq. 2 with
    Q / Nt on every point an ant passed (Nt differs between ants here: their walks have
    different numbers of points), the pheromone floor, the elitist deposit and the local
    search (the shortest path within ``local_search_radius`` cells of the iteration's best
    ant, every axis).  ``best_nodes`` is the node sequence of the best path; ``pheromone`` is
    per node.  ``rng`` is the plan's ``numpy.random.Generator``, or its seed (then the
    walks' seeds are :func:`walk_seeds`, the same numbers).  The iterations run compiled
    (:func:`~aco_planner.core.geodesic_walk.colony`), all in one call, or one a call when
    ``should_stop`` is given.
    """
    ants = config.ants
    rho = config.rho
    fuzzy = fuzzy_q(config, straight)     # (unused by the conventional variant)
    if improved:
        eta = distance_factor_rows(graph, pl, config.distance_factor)
        eta /= graph.dist                      # (in place: one array an edge, not two)
    else:
        eta = 1.0 / graph.dist
    tau = (np.array(initial_pheromone, dtype=float, copy=True) if initial_pheromone is not None
           else np.full(graph.node_count, config.tau0))
    max_steps = graph.node_count + 1
    # a walk rarely takes more points than the shortest route's cells times a few
    cap = int(min(max_steps, 4 * (graph.phi[graph.start_node] / max(graph.dist.min(), 1e-9))
                  + 64))
    rank = np.empty(graph.node_count, dtype=np.int64)
    rank[graph.order] = np.arange(graph.node_count)
    work = (np.zeros(graph.node_count, dtype=np.bool_), np.full(graph.node_count, np.inf),
            np.full(graph.node_count, -1, dtype=np.int64))        # corridor_dp's work arrays
    n_iter = config.iterations
    # one walk seed per iteration from the plan's Generator, drawn at once (the same numbers
    # as one draw per iteration)
    if isinstance(rng, (int, np.integer)):
        seeds = walk_seeds(int(rng), n_iter)
    else:
        seeds = rng.integers(0, 2 ** 31 - 1, size=n_iter)
        seeds.flags.writeable = False       # (as walk_seeds': one compiled colony for both)
    best = np.empty(max_steps, dtype=np.int64)
    best_len = np.full(1, np.inf)
    counters = np.zeros(6, dtype=np.int64)
    hist_best, hist_mean = np.empty(n_iter), np.empty(n_iter)
    stop_opt = (float(optimum) if config.stop_at_optimum and optimum is not None
                else float('nan'))
    head = (graph.indptr, graph.indices, graph.dist, eta, tau, graph.start_node,
            graph.goal_node, seeds)
    rest = (n_iter, ants, cap, float(rho), bool(improved), float(config.q_fixed),
            fuzzy.kernel_args, int(config.local_search_rounds) if config.local_search else 0,
            int(config.local_search_radius), graph.coords, graph.cell_node, rank, *work,
            int(extra_nodes), float(config.elitist_weight), float(config.tau_min_ratio),
            int(config.stall_iterations), stop_opt, float(deadline), best, best_len, counters,
            hist_best, hist_mean)
    # every iteration in one call; one a call when should_stop() is asked after each
    step = n_iter if should_stop is None else 1
    first = 1
    while first <= n_iter:
        if colony(*head, first, min(first + step - 1, n_iter), *rest):
            break
        first = int(counters[ITERATIONS]) + 1
        if should_stop is not None and should_stop():
            counters[TIMED_OUT] = first <= n_iter
            break
    done, n_best = int(counters[ITERATIONS]), int(counters[BEST_COUNT])
    return AcoRun(best_nodes=best[:n_best].copy() if n_best else None,
                  best_length=float(best_len[0]), iterations=done,
                  best_iteration=int(counters[BEST_ITER]),
                  history_best=hist_best[:done].tolist(), history_mean=hist_mean[:done].tolist(),
                  dead_ants=int(counters[DEAD]), timed_out=bool(counters[TIMED_OUT]),
                  reached_optimum=bool(counters[AT_OPTIMUM]), pheromone=tau)
