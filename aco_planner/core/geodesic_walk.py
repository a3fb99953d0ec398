"""
The ACO's compiled loops on the geodesic layering's compressed rows.

Eq. 1's distance factor per Allowed set (:func:`distance_factor_rows`), the ants' roulette walk
(:func:`walk_ants`), Eq. 2's deposit (:func:`deposit`), the exact cost to go over the DAG in
phi order (:func:`_dag_cost_to_go`) and the local search (:func:`corridor_dp`).
"""

import numpy as np

from .compiled import njit


def distance_factor_rows(graph, pl: np.ndarray, mode: str = 'sum'):
    """
    Return D of Eq. 1 for every edge of ``graph``: D = 1 - PL / sum(PL) over Allowed(P).

    ``pl`` (Nc,) is each node's distance to the line L.  As with the planes, D = 1 where the
    formula breaks (a single candidate, or every candidate on L); ``mode`` 'max' is
    1 - PL / max(PL) (beyond the paper).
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
def _dag_cost_to_go(order, indptr, indices, dist, goal, allowed, ctg, choice):
    """Cost to go over the nodes ``allowed``, visited in ``order`` (increasing phi)."""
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
def walk_ants(indptr, indices, dist, eta, tau, start, goal, seed, ants, max_steps,
              visited, counts, lengths, alive):
    """
    Walk ``ants`` ants from start to goal by Eq. 1's roulette: weight eta[e] * tau[to].

    ``visited[a, :counts[a]]`` are the nodes of ant a; ``alive[a]`` is False for an ant that
    met an empty Allowed set or ran past ``max_steps``.  The roulette's uniform numbers come
    from numba's generator seeded with ``seed`` (drawn from the plan's numpy Generator).
    """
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
                total += eta[e] * tau[indices[e]]
            if not total > 0.0:
                ok = False
                break
            r = (1.0 - np.random.random()) * total      # r in (0, total]
            acc = 0.0
            pick = hi - 1
            for e in range(lo, hi):
                acc += eta[e] * tau[indices[e]]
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
def deposit(tau, visited, counts, amounts):
    """Eq. 2's deposit: ``amounts[a]`` on every node that ant a passed."""
    for a in range(visited.shape[0]):
        for i in range(counts[a]):
            tau[visited[a, i]] += amounts[a]


@njit(cache=True)
def corridor_dp(path, radius, coords, cell_node, order_rank, indptr, indices, dist,
                start, goal, allowed, ctg, choice):
    """
    Local search: the shortest path of the graph within ``radius`` cells of ``path``.

    Marks the nodes within ``radius`` cells (every axis) of a node of ``path`` (``cell_node``:
    1 + the node of every region grid point, 0 outside the corridor) and runs the
    cost-to-go programme over them in increasing phi.  Returns (nodes, length).
    ``allowed`` (False), ``ctg`` (inf) and ``choice`` (-1), one entry per node, are work
    arrays that the call leaves as it found them, so that a call costs what it marks, not
    the size of the graph.
    """
    nx, ny, nz = cell_node.shape
    side = 2 * radius + 1
    sel = np.empty(min(path.shape[0] * side * side * side, coords.shape[0]), dtype=np.int64)
    ranks = np.empty(sel.shape[0], dtype=np.int64)
    at = 0
    for p in path:
        cx, cy, cz = coords[p, 0], coords[p, 1], coords[p, 2]
        for i in range(max(cx - radius, 0), min(cx + radius, nx - 1) + 1):
            for j in range(max(cy - radius, 0), min(cy + radius, ny - 1) + 1):
                for k in range(max(cz - radius, 0), min(cz + radius, nz - 1) + 1):
                    q = cell_node[i, j, k] - 1
                    if q >= 0 and not allowed[q]:
                        allowed[q] = True
                        sel[at] = q
                        ranks[at] = order_rank[q]
                        at += 1
    sel = sel[:at]
    local_order = sel[np.argsort(ranks[:at])]
    _dag_cost_to_go(local_order, indptr, indices, dist, goal, allowed, ctg, choice)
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
