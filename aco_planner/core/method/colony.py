"""
Improved (fuzzy) and conventional ant colony optimisation: one colony for every layering.

Paper, sections 3 and 4.  Every ant walks from the start to the goal choosing the next point
by roulette over its Allowed set with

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
shortest path of the graph within ``local_search_radius`` cells of it before the deposit.

The layerings differ only in the graph they build: the paper's planes
(:class:`~aco_planner.core.layering.planes.LayeredGraph`) and the geodesic layering
(:class:`~aco_planner.core.layering.geodesic.GeodesicGraph`) each hand :func:`run_aco` a
:class:`ColonyGraph` (compressed rows of the Allowed moves), and one compiled colony
(:func:`~aco_planner.core.method.colony_loops.colony`) runs the iterations on it.  Its random
numbers come from numba's generator, seeded once an iteration from the plan's seed.
"""

from dataclasses import dataclass, field
import functools
from typing import List, Optional

import numpy as np

from .colony_loops import (AT_OPTIMUM, BEST_COUNT, BEST_ITER, colony, ColonyRows, ColonyRules,
                           ColonyState, DEAD, distance_factor_rows, ITERATIONS, TIMED_OUT)
from .fuzzy import FuzzyQ
from .settings import ColonySettings
from ..compiled import njit


@dataclass
class AcoRun:
    """Outcome of one ACO run, its nodes and pheromone in the layering's own terms."""

    best_nodes: Optional[np.ndarray]
    best_length: float
    iterations: int
    best_iteration: int
    history_best: List[float] = field(default_factory=list)
    history_mean: List[float] = field(default_factory=list)
    dead_ants: int = 0
    timed_out: bool = False
    reached_optimum: bool = False            # stopped by stop_at_optimum
    pheromone: Optional[np.ndarray] = None      # one value a node, in the graph's shape


@dataclass(frozen=True)
class ColonyGraph:
    """
    A graph as the colony walks it: the Allowed moves of every node as compressed rows.

    Attributes
    ----------
    indptr, indices, dist : ndarray
        Allowed(P) of node P: ``indices[indptr[P]:indptr[P + 1]]``, each at ``dist`` [m]
        (``indices`` 32-bit).
    start, goal : int
        The nodes an ant starts from and ends at.
    coords : ndarray (N, 3) of int
        Every node's cell on the graph's lattice (the local search's corridor is a box of
        cells round a path).
    cell_node : ndarray of int, the lattice's shape
        1 + the node of every cell, 0 where none.
    order : ndarray (N,) of int
        A topological order with the goal's end first (every move leads to an earlier node).
    walk_cap : int
        The points an ant's walk is given room for at first (it grows when one needs more).
    shape : tuple
        The shape of the layering's own node arrays (pheromone, PL): (T + 1, Nl) on the
        planes, (N,) on the geodesic layering.
    layer_width : int
        On the planes, Nl: node t Nl + n is node n of layer t, and a path is given back as
        its lateral node on each layer; 0 elsewhere.

    """

    indptr: np.ndarray
    indices: np.ndarray
    dist: np.ndarray
    start: int
    goal: int
    coords: np.ndarray
    cell_node: np.ndarray
    order: np.ndarray
    walk_cap: int
    shape: tuple
    layer_width: int = 0

    @property
    def node_count(self) -> int:
        """Return the number of nodes."""
        return int(len(self.indptr) - 1)

    @property
    def edge_count(self) -> int:
        """Return the number of Allowed moves."""
        return int(len(self.indices))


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


def fuzzy_q(config: ColonySettings, straight: float) -> FuzzyQ:
    """Return the fuzzy Q controller of a plan: d's universe [L, d_max_factor L]."""
    return FuzzyQ(nc_max=config.iterations, d_min=straight,
                  d_max=max(straight * config.d_max_factor, straight + 1e-9),
                  q_max=config.q_max, nc_points=config.fuzzy_nc_points,
                  d_points=config.fuzzy_d_points, q_points=config.fuzzy_q_points)


def _iterate(g, rules, state, n_iter, should_stop):
    """Run the colony's iterations: all in one call, one a call when ``should_stop`` is asked."""
    counters = state.counters
    step = n_iter if should_stop is None else 1
    first = 1
    while first <= n_iter:
        if colony(g, rules, state, first, min(first + step - 1, n_iter)):
            break
        first = int(counters[ITERATIONS]) + 1
        if should_stop is not None and should_stop():
            counters[TIMED_OUT] = first <= n_iter
            break


@functools.lru_cache(maxsize=8)
def walk_seeds(seed: int, n: int) -> np.ndarray:
    """
    Return the walks' seeds of :func:`run_aco` for ``rng`` = ``seed`` (kept).

    The numbers ``numpy.random.default_rng(seed)`` draws first, read-only: a plan of the
    same seed draws them again otherwise (creating the Generator costs more than a walk).
    """
    seeds = np.random.default_rng(seed).integers(0, 2 ** 31 - 1, size=n)
    seeds.flags.writeable = False
    return seeds


@dataclass(frozen=True)
class ColonyVariant:
    """
    One variant of the ACO: whether Eq. 1 has the distance factor D, Eq. 2 fuzzy Q.

    ``IMPROVED`` (both: the paper's method) and ``CONVENTIONAL`` (neither: eta = 1 / d and a
    fixed Q) are the registered colony solvers of :mod:`aco_planner.core.solvers`.
    """

    name: str
    distance_factor: bool
    fuzzy_q: bool


IMPROVED = ColonyVariant('improved', distance_factor=True, fuzzy_q=True)
CONVENTIONAL = ColonyVariant('conventional', distance_factor=False, fuzzy_q=False)


def run_aco(graph, config: ColonySettings, rng, *, variant: ColonyVariant = IMPROVED,
            pl: Optional[np.ndarray] = None,
            straight: float, deadline: float = float('inf'), extra_nodes: int = 0,
            initial_pheromone: Optional[np.ndarray] = None, should_stop=None,
            optimum: Optional[float] = None) -> AcoRun:
    """
    Run the improved or the conventional ACO (paper section 4, steps 1-4) on ``graph``.

    Eq. 1's roulette over Allowed(P) (D from the distance to L over Allowed(P)), Eq. 2 with
    Q / Nt on every point an ant passed (Nt counts the ant's own points: on the planes every
    walk has T + 1 of them), the pheromone floor, the elitist deposit and the local search
    (the shortest path within ``local_search_radius`` cells of the iteration's best ant,
    every axis of the graph's lattice) run compiled
    (:func:`~aco_planner.core.method.colony_loops.colony`), all iterations in one call, or one a
    call when ``should_stop`` is given.  ``best_nodes`` is the best path in the layering's
    terms (a lateral node a layer on the planes); ``pheromone`` has the graph's node shape.

    Parameters
    ----------
    graph : LayeredGraph or GeodesicGraph
        The Allowed sets of the plan (already pruned of dead ends when that option is on);
        the colony walks its :meth:`colony_graph`.
    config : ColonySettings
        Ants, iterations, rho, Q, fuzzy breakpoints, stopping, options.
    rng : int or numpy.random.Generator
        The plan's seed, or its Generator: one walk seed an iteration is drawn from it (for
        a seed, :func:`walk_seeds`, the same numbers).
    variant : ColonyVariant
        Eq. 1 with D or without, Eq. 2 with fuzzy Q or a fixed Q (``IMPROVED``,
        ``CONVENTIONAL``).
    pl : ndarray or None
        Distance of every node to L, in the graph's node shape (needed with D).
    straight : float
        The straight-line distance start-goal [m]: the lower end of the d universe.
    deadline : float
        ``time.perf_counter()`` value after which the run stops (status TIMEOUT).
    extra_nodes : int
        Points of the path outside the graph (start/goal joins), counted in Nt.
    initial_pheromone : ndarray, optional
        Warm start, in the graph's node shape; ``config.tau0`` everywhere otherwise.
    should_stop : callable, optional
        Asked after every iteration; True stops the run like the deadline does.
    optimum : float, optional
        The exact optimum of ``graph`` [m]: with ``config.stop_at_optimum`` the run stops
        once its best path is that short.

    """
    rows = graph.colony_graph()
    ants = config.ants
    rho = config.rho
    fuzzy = fuzzy_q(config, straight)     # (unused without fuzzy Q)
    if variant.distance_factor:
        eta = distance_factor_rows(rows, np.reshape(pl, -1), config.distance_factor)
        eta /= rows.dist                       # D / d (in place: one array an edge, not two)
    else:
        eta = 1.0 / rows.dist
    tau = (np.array(initial_pheromone, dtype=float, copy=True).reshape(-1)
           if initial_pheromone is not None else np.full(rows.node_count, config.tau0))
    max_steps = rows.node_count + 1
    cap = int(min(max_steps, rows.walk_cap))
    rank = np.empty(rows.node_count, dtype=np.int64)
    rank[rows.order] = np.arange(rows.node_count)
    work = (np.zeros(rows.node_count, dtype=np.bool_), np.full(rows.node_count, np.inf),
            np.full(rows.node_count, -1, dtype=np.int64))         # corridor_dp's work arrays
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
    g = ColonyRows(rows.indptr, rows.indices, rows.dist, eta, int(rows.start), int(rows.goal),
                   rows.coords, rows.cell_node, rank, np.asarray(rows.order, dtype=np.int64))
    rules = ColonyRules(
        n_iter=n_iter, ants=int(ants), cap=cap, rho=float(rho), fuzzy_q=bool(variant.fuzzy_q),
        q_fixed=float(config.q_fixed), fz=fuzzy.kernel_args,
        ls_rounds=int(config.local_search_rounds) if config.local_search else 0,
        ls_radius=int(config.local_search_radius), extra_nodes=int(extra_nodes),
        elitist=float(config.elitist_weight), floor_ratio=float(config.tau_min_ratio),
        stall=int(config.stall_iterations), optimum=stop_opt, deadline=float(deadline))
    state = ColonyState(tau, seeds, *work, best, best_len, counters, hist_best, hist_mean)
    _iterate(g, rules, state, n_iter, should_stop)
    done, n_best = int(counters[ITERATIONS]), int(counters[BEST_COUNT])
    nodes = best[:n_best].copy() if n_best else None
    if nodes is not None and rows.layer_width:
        nodes %= rows.layer_width                  # node t Nl + n: lateral node n of layer t
    return AcoRun(best_nodes=nodes, best_length=float(best_len[0]), iterations=done,
                  best_iteration=int(counters[BEST_ITER]),
                  history_best=hist_best[:done].tolist(), history_mean=hist_mean[:done].tolist(),
                  dead_ants=int(counters[DEAD]), timed_out=bool(counters[TIMED_OUT]),
                  reached_optimum=bool(counters[AT_OPTIMUM]),
                  pheromone=tau.reshape(rows.shape))
