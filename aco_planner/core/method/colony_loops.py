"""
The colony's compiled loops, on any graph given as compressed rows of Allowed moves.

Eq. 1's distance factor per Allowed set (:func:`distance_factor_rows`), the ants' roulette walk
(:func:`walk_ants`), the exact cost to go over a DAG in a topological order
(:func:`dag_cost_to_go`), the local search (:func:`corridor_dp`) and the colony's iterations
with Eq. 2's evaporation and deposit (:func:`colony`).  Both layerings (the paper's planes and
the geodesic one) hand their graph to these loops as a
:class:`~aco_planner.core.method.colony.ColonyGraph`.
"""

from typing import NamedTuple

import numpy as np

from .fuzzy import q_values
from ..blocks import dims3, ld3
from ..compiled import monotonic, njit


def distance_factor_rows(graph, pl: np.ndarray, mode: str = 'sum'):
    """
    Return D of Eq. 1 for every edge of ``graph``: D = 1 - PL / sum(PL) over Allowed(P).

    ``pl`` (one value a node) is each node's distance to the line L.  D = 1 where the formula
    breaks (a single candidate, or every candidate on L); ``mode`` 'max' is 1 - PL / max(PL)
    (beyond the paper).
    """
    return _distance_factor_rows(graph.indptr, graph.indices, np.asarray(pl, dtype=float),
                                 mode == 'max')


@njit(cache=True)
def _distance_factor_rows(indptr, indices, pl, use_max):
    out = np.ones(indices.shape[0])
    for p in range(indptr.shape[0] - 1):
        lo, hi = indptr[p], indptr[p + 1]
        if hi - lo <= 1:
            continue                                  # a single candidate: D = 1
        total = 0.0
        for e in range(lo, hi):
            v = pl[indices[e]]
            total = max(total, v) if use_max else total + v
        if total <= 0.0:
            continue                                  # every candidate on L: D = 1
        for e in range(lo, hi):
            out[e] = 1.0 - pl[indices[e]] / total
    return out


# ---------------------------------------------------------------------- compiled loops
@njit(cache=True)
def dag_cost_to_go(order, indptr, indices, dist, goal, allowed, ctg, choice):
    """Cost to go over the nodes ``allowed``, visited in ``order`` (successors first)."""
    ctg[goal] = 0.0
    for t in range(order.shape[0]):
        p = order[t]
        if p == goal or not allowed[p]:
            continue
        best = np.inf
        pick = -1
        for e in range(indptr[p], indptr[p + 1]):
            q = indices[e]
            if not allowed[q]:
                continue
            v = dist[e] + ctg[q]
            if v < best:
                best = v
                pick = e
        ctg[p] = best
        choice[p] = pick


@njit(cache=True)
def walk_ants(g, tau, seed, ants, max_steps, visited, counts, lengths, alive, weight):
    """
    Walk ``ants`` ants over ``g`` (:class:`ColonyRows`) by Eq. 1's roulette: eta[e] tau[to].

    ``visited[a, :counts[a]]`` are the nodes of ant a; ``alive[a]`` is False for an ant that
    met an empty Allowed set or ran past ``max_steps``.  The roulette's uniform numbers come
    from numba's generator seeded with ``seed`` (drawn from the plan's numpy Generator).
    ``weight``: a work array of at least the longest row's length (one row's eta tau, read
    once a step).
    """
    indptr, indices, dist, eta, start, goal = g.indptr, g.indices, g.dist, g.eta, g.start, g.goal
    np.random.seed(seed)
    for a in range(ants):
        cur = start
        visited[a, 0] = cur
        n = 1
        total_len = 0.0
        ok = True
        while cur != goal:
            if n >= max_steps:
                ok = False
                break
            lo, hi = indptr[cur], indptr[cur + 1]
            total = 0.0
            for e in range(lo, hi):
                x = eta[e] * tau[indices[e]]
                weight[e - lo] = x
                total += x
            if not total > 0.0:
                ok = False
                break
            r = (1.0 - np.random.random()) * total      # r in (0, total]
            acc = 0.0
            pick = hi - 1
            for e in range(lo, hi):
                acc += weight[e - lo]
                if acc >= r:
                    pick = e
                    break
            total_len += dist[pick]
            cur = indices[pick]
            visited[a, n] = cur
            n += 1
        counts[a] = n
        lengths[a] = total_len
        alive[a] = ok


@njit(cache=True)
def corridor_dp(path, radius, g, allowed, ctg, choice):
    """
    Local search: the shortest path of the graph within ``radius`` cells of ``path``.

    Marks the nodes within ``radius`` cells (every axis) of a node of ``path`` (``cell_node``:
    1 + the node at every cell of the graph's lattice, 0 where none) and runs the cost-to-go
    programme over them in the graph's topological order (``order_rank``: the goal's end
    first).  Returns (nodes, length).
    ``allowed`` (False), ``ctg`` (inf) and ``choice`` (-1), one entry per node, are work
    arrays that the call leaves as it found them, so that a call costs what it marks, not
    the size of the graph.
    """
    coords, cell_node, order_rank = g.coords, g.cell_node, g.rank
    indptr, indices, dist, start, goal = g.indptr, g.indices, g.dist, g.start, g.goal
    nx, ny, nz = dims3(cell_node)
    side = 2 * radius + 1
    sel = np.empty(min(path.shape[0] * side * side * side, coords.shape[0]), dtype=np.int64)
    ranks = np.empty(sel.shape[0], dtype=np.int64)
    at = 0
    for p in path:
        cx, cy, cz = coords[p, 0], coords[p, 1], coords[p, 2]
        for i in range(max(cx - radius, 0), min(cx + radius, nx - 1) + 1):
            for j in range(max(cy - radius, 0), min(cy + radius, ny - 1) + 1):
                for k in range(max(cz - radius, 0), min(cz + radius, nz - 1) + 1):
                    q = ld3(cell_node, i, j, k) - 1
                    if q >= 0 and not allowed[q]:
                        allowed[q] = True
                        sel[at] = q
                        ranks[at] = order_rank[q]
                        at += 1
    sel = sel[:at]
    local_order = g.order[np.sort(ranks[:at])]           # (ranks are distinct)
    dag_cost_to_go(local_order, indptr, indices, dist, goal, allowed, ctg, choice)
    best = ctg[start]
    if np.isfinite(best):
        out = [start]
        n = start
        while n != goal:
            n = indices[choice[n]]
            out.append(n)
        nodes = np.array(out)
    else:
        nodes = path.copy()
    for q in sel:                                     # leave the work arrays as they were
        allowed[q] = False
        ctg[q] = np.inf
        choice[q] = -1
    ctg[goal] = np.inf
    return nodes, best


# colony()'s counters: the best path's node count, its iteration, the iterations run, the
# dead ants, and the flags timed out and reached the optimum
BEST_COUNT, BEST_ITER, ITERATIONS, DEAD, TIMED_OUT, AT_OPTIMUM = range(6)


class ColonyRows(NamedTuple):
    """The graph as :func:`colony` walks it: Allowed rows, eta, the local search's lattice."""

    indptr: np.ndarray          # Allowed(P) = indices[indptr[P]:indptr[P + 1]]
    indices: np.ndarray
    dist: np.ndarray            # d of every edge [m]
    eta: np.ndarray             # D / d (improved) or 1 / d (conventional), every edge
    start: int
    goal: int
    coords: np.ndarray          # every node's lattice cell
    cell_node: np.ndarray       # 1 + the node of every cell, 0 where none
    rank: np.ndarray            # every node's place in the topological order (goal first)
    order: np.ndarray           # the nodes in that order (order[rank[p]] = p)


class ColonyRules(NamedTuple):
    """The settings of one run (section 4 and the options beyond the paper)."""

    n_iter: int
    ants: int
    cap: int                    # most points of a walk
    rho: float                  # Eq. 2's evaporation
    fuzzy_q: bool               # Eq. 2 with fuzzy Q (True) or q_fixed
    q_fixed: float
    fz: tuple                   # the fuzzy controller's kernel arguments (q_values)
    ls_rounds: int              # local search rounds (0: off)
    ls_radius: int
    extra_nodes: int            # path points outside the graph, counted in Nt
    elitist: float
    floor_ratio: float
    stall: int
    optimum: float              # NaN: no stop at the optimum
    deadline: float             # monotonic() value


class ColonyState(NamedTuple):
    """What a run carries from one call of :func:`colony` to the next (arrays, in place)."""

    tau: np.ndarray             # pheromone, one value a node
    seeds: np.ndarray           # one walk seed an iteration
    work_a: np.ndarray          # corridor_dp's work arrays: allowed (False), ctg (inf),
    work_c: np.ndarray          # choice (-1)
    work_ch: np.ndarray
    best: np.ndarray            # the best path's nodes, best[:counters[BEST_COUNT]]
    best_len: np.ndarray        # its length, best_len[0]
    counters: np.ndarray        # BEST_COUNT, BEST_ITER, ITERATIONS, DEAD, TIMED_OUT, AT_OPTIMUM
    hist_best: np.ndarray
    hist_mean: np.ndarray


@njit(cache=True)
def colony(g, rules, state, first, last):
    """
    Run the colony's iterations ``first``..``last``; return whether it stopped.

    One iteration: the time limit looked at, the walks (``seeds[it - 1]``, ``cap`` points at
    most), Eq. 2's evaporation, the local search on the iteration's best ant (at most
    ``ls_rounds`` rounds of :func:`corridor_dp`, while one shortens it), Eq. 2's deposit
    Q / Nt (Q of the fuzzy controller ``fz``, :func:`~aco_planner.core.method.fuzzy.q_values`'s
    arguments, or ``q_fixed``), the best so far, the elitist deposit, the pheromone floor,
    then the stops: ``stall`` iterations without a better path, the best as short as
    ``optimum`` (NaN: no such stop), the clock past ``deadline``.  The run's state lives in
    ``state``'s arrays (:class:`ColonyState`), so that the caller can ask between two calls
    whether to go on.
    """
    n_iter, ants, cap, rho = rules.n_iter, rules.ants, rules.cap, rules.rho
    fuzzy, q_fixed, fz = rules.fuzzy_q, rules.q_fixed, rules.fz
    ls_rounds, extra_nodes, deadline = rules.ls_rounds, rules.extra_nodes, rules.deadline
    elitist, floor_ratio, stall = rules.elitist, rules.floor_ratio, rules.stall
    optimum = rules.optimum
    tau, seeds, best, best_len = state.tau, state.seeds, state.best, state.best_len
    counters, hist_best, hist_mean = state.counters, state.hist_best, state.hist_mean
    width = cap
    visited = np.empty((ants, width), dtype=np.int64)
    counts = np.zeros(ants, dtype=np.int64)
    lengths = np.zeros(ants)
    alive = np.zeros(ants, dtype=np.bool_)
    widest = 0
    for p in range(g.indptr.shape[0] - 1):
        widest = max(widest, g.indptr[p + 1] - g.indptr[p])
    weight = np.empty(max(widest, 1))            # the walks' work row
    for it in range(first, last + 1):
        if monotonic() > deadline:
            counters[TIMED_OUT] = 1
            return True
        walk_ants(g, tau, seeds[it - 1], ants, cap, visited, counts, lengths, alive, weight)
        live = np.flatnonzero(alive)
        counters[DEAD] += ants - live.shape[0]
        for i in range(tau.shape[0]):
            tau[i] *= 1.0 - rho                          # Eq. 2: evaporation everywhere
        if live.shape[0] > 0:
            if ls_rounds > 0:                          # the local search on the best ant
                j = live[0]
                for a in live:
                    if lengths[a] < lengths[j]:
                        j = a
                nodes = visited[j, :counts[j]].copy()
                cur = lengths[j]
                for _ in range(ls_rounds):
                    if monotonic() > deadline:
                        break
                    new_nodes, new_len = corridor_dp(nodes, rules.ls_radius, g, state.work_a,
                                                     state.work_c, state.work_ch)
                    if not new_len < cur - 1e-9:
                        break
                    nodes, cur = new_nodes, new_len
                if nodes.shape[0] > width:
                    grown = np.empty((ants, nodes.shape[0]), dtype=np.int64)
                    grown[:, :width] = visited
                    visited, width = grown, nodes.shape[0]
                visited[j, :nodes.shape[0]] = nodes
                counts[j] = nodes.shape[0]
                lengths[j] = cur
            lens = lengths[live]
            if fuzzy:
                q = q_values(np.full(live.shape[0], float(it)), lens, *fz)
            else:
                q = np.full(live.shape[0], q_fixed)
            for t in range(live.shape[0]):             # Eq. 2: Q / Nt on the points passed
                a = live[t]
                amount = q[t] / (counts[a] + extra_nodes)
                for i in range(counts[a]):
                    tau[visited[a, i]] += amount
            k = 0
            for t in range(1, live.shape[0]):
                if lens[t] < lens[k]:
                    k = t
            if lens[k] < best_len[0] - 1e-12:
                a = live[k]
                best_len[0] = lens[k]
                best[:counts[a]] = visited[a, :counts[a]]
                counters[BEST_COUNT] = counts[a]
                counters[BEST_ITER] = it
            hist_mean[it - 1] = lens.sum() / lens.shape[0]
        else:
            hist_mean[it - 1] = np.nan
        n_best = counters[BEST_COUNT]
        if n_best > 0 and elitist > 0.0:
            if fuzzy:
                q_best = q_values(np.full(1, float(it)), np.full(1, best_len[0]), *fz)[0]
            else:
                q_best = q_fixed
            amount = elitist * q_best / (n_best + extra_nodes)
            for i in range(n_best):
                tau[best[i]] += amount
        if floor_ratio > 0.0:
            floor = floor_ratio * tau.max()
            for i in range(tau.shape[0]):
                if tau[i] < floor:
                    tau[i] = floor
        hist_best[it - 1] = best_len[0]
        counters[ITERATIONS] = it
        if stall > 0 and n_best > 0 and it - counters[BEST_ITER] >= stall:
            return True
        if (n_best > 0 and optimum == optimum
                and best_len[0] <= optimum + 1e-9 * max(abs(optimum), 1.0)):
            counters[AT_OPTIMUM] = 1
            return True
        if monotonic() > deadline:
            counters[TIMED_OUT] = it < n_iter
            return True
    return False
