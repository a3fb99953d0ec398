"""
Compiled searches on the 26-connected grid of a region, deciding collisions as they go.

Grid points and edges are decided on first use: a point is free when the voxel cells of move
0 are, an edge when the cells its capsule touches are (``VoxelGrid.stencils``); for other
worlds every edge is decided before the search (``checked`` full).  :func:`search_resume`
is an A* with the octile heuristic or a bounded Dijkstra on a binary heap over flat arrays,
that looks at the clock every 1,024 points and can pause at a point and go on from there
(:class:`~aco_planner.core.search.state.Search` holds its state, on per-point arrays that start
as zeros); :func:`backtrack` reads a route off its distances.

The rules of :func:`search_resume` (its arguments name them): ``towards`` >= 0: an A* toward
that flat point (key d + octile), pruned to the points of key <= ``bound``; with a consistent
heuristic every settled point has its exact distance, so an A* that goes on past ``towards``
with a finite bound settles exactly the points w of d(w) + octile(w, towards) <= bound.
``towards`` < 0: a Dijkstra (key d) that keeps only points w with d(w) + h(w) <= ``bound``,
h(w) the distance that another search settled (``h_dist``, ``h_state``; a point it did not
settle is not kept): exactly the points of routes of at most ``bound`` through that search's
source, since every point of a shortest route to one of them is one too; without it (pass
``NO_BOUND`` and ``NO_STATE``; no defaults: numba keys an omitted array argument by its
identity, so a default would compile the search again in every process) d(w) <= bound. Settling
``pause_at`` (expanded first) returns ``SEARCH_PAUSED``; an empty heap or a key past ``bound``
``SEARCH_DONE``; ``limit`` settled points ``SEARCH_FULL``; the clock past ``deadline`` (looked
at every 1,024 points) ``SEARCH_TIMED_OUT``; ``budget`` >= 0 more settled points
``SEARCH_SLICED`` (so that two searches can take turns). With the distances and states of the
search from the other end (``o_dist``, ``o_state``; else ``NO_BOUND``, ``NO_STATE``), every
edge from a settled point to one the other search settled is a route: ``meet`` holds the
shortest one's length and its two points (the one of the search from the goal first; ``side``
0: this is that search, 1: the one from the start), and once the smallest key reaches that
length (less its relative ``TIE``) no shorter route exists (a shorter one would pass an open
point of smaller key): ``SEARCH_MET``. An A*'s key is d + octile - ``TIE`` d (:mod:`.heap`):
among keys equal but for rounding, the point of the larger distance comes first (as the A*
peers do), so that the ties of open ground cost one route, not the slab of all; a distance
settled so is within a relative ``TIE`` of the exact one. Returns the heap, its size, the
settled points, their count and the outcome. ``weight`` > 1 makes the A* a weighted one (key d
+ ``weight`` octile): its settled distances are then those of the routes it found, not the
shortest, and its route to ``towards`` is at most ``weight`` times the shortest; 1 is the exact
search.
Edges not in ``checked`` yet are decided on first use from the voxel cells of each move
(``reach`` and ``masks`` from :func:`search_masks`, or ``reach`` -1: ``stencil_hits``). With
a objective's ``costs`` (:class:`~aco_planner.core.objective.Costs` of the region) an edge
costs :func:`~aco_planner.core.objective.move_cost`: the distances are costs, and the octile
heuristic, a lower bound of the length, stays a lower bound of the cost.
"""

import math

import numpy as np

from .heap import heap_pop, heap_push, sift_down, TIE
from ..blocks import (box_empty, dims3, ld, ld3, ldc, occ_dims, overflowed, points_of, st3,
                      stc)
from ..collision.cell_masks import cube_mask, mask_hits, move_masks, stencil_hits
from ..compiled import monotonic, njit
from ..objective import move_cost

# the 13 offsets of one half of the 26-neighbourhood (the other half is their negation)
HALF_26 = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                    if (i, j, k) > (0, 0, 0)], dtype=np.int64)
OFFSETS_26 = np.concatenate([HALF_26, -HALF_26])        # bit d of a point's edge bits
OFFSETS_26_NB = OFFSETS_26.copy()                       # (module globals are constants in numba)
STEPS_26 = np.linalg.norm(OFFSETS_26, axis=1)
SQRT2, SQRT3 = math.sqrt(2.0), math.sqrt(3.0)
ALL_26 = (1 << 26) - 1
EDGE_WORD = np.int32                                    # per point: 26 edge bits fit in 32
NO_BOUND = np.zeros(0)                                  # search_resume: no h_other
NO_STATE = np.zeros(0, dtype=np.uint8)
# search_resume: every point reached
NO_TUBE_SHIFT = 62
NO_TUBE = (np.ones((1, 1, 1), dtype=np.int32), np.ones((2, 1, 1, 1), dtype=np.uint8),
           NO_TUBE_SHIFT, np.zeros(3, dtype=np.int64))
# a point's free3 entry; zero is "not decided yet", so that a zero-filled array serves and
# its memory follows the points the searches touch
UNDECIDED, FREE, BLOCKED = 0, 1, 2
# a point's state in a search; zero again for the points it has not reached
UNSEEN, OPEN, SETTLED = 0, 1, 2


@njit(cache=True)
def grid_pairs(free3, half):
    """Return (src, dst, d) of every pair of free grid points P, P + half[d] (flat indices)."""
    nx, ny, nz = free3.shape
    total = 0
    for pass_ in range(2):
        if pass_ == 1:
            src = np.empty(total, dtype=np.int64)
            dst = np.empty(total, dtype=np.int64)
            dirs = np.empty(total, dtype=np.int64)
        at = 0
        for i in range(nx):
            for j in range(ny):
                for k in range(nz):
                    if free3[i, j, k] != FREE:
                        continue
                    for d in range(half.shape[0]):
                        a, b, c = i + half[d, 0], j + half[d, 1], k + half[d, 2]
                        if a < 0 or a >= nx or b < 0 or b >= ny or c < 0 or c >= nz:
                            continue
                        if free3[a, b, c] != FREE:
                            continue
                        if pass_ == 1:
                            src[at] = (i * ny + j) * nz + k
                            dst[at] = (a * ny + b) * nz + c
                            dirs[at] = d
                        at += 1
        total = at
    return src, dst, dirs


@njit(cache=True)
def edge_bits(src, dst, dirs, ok, n):
    """Per grid point, bit d set when the edge along OFFSETS_26[d] passed the check."""
    bits = np.zeros(n, dtype=EDGE_WORD)
    for e in range(src.shape[0]):
        if ok[e]:
            bits[src[e]] |= np.int64(1) << dirs[e]
            bits[dst[e]] |= np.int64(1) << (dirs[e] + 13)
    return bits


@njit(cache=True)
def _octile(i, j, k, ti, tj, tk, res):
    """Return the 26-connected free-space distance [m] from grid point (i, j, k) to another."""
    a, b, c = abs(i - ti), abs(j - tj), abs(k - tk)
    if a < b:
        a, b = b, a
    if b < c:
        b, c = c, b
    if a < b:
        a, b = b, a
    return res * (SQRT3 * c + SQRT2 * (b - c) + (a - b))


@njit(cache=True)
def _point_free(v, free3, occ, ptr, cells, boxes, base, m, sat):
    """Whether grid point v is free; decided from its cells (move 0) on first use."""
    nx, ny, nz = dims3(free3)
    k = v % nz
    j = (v // nz) % ny
    i = v // (ny * nz)
    here = ld3(free3, i, j, k)
    if here == UNDECIDED:
        here = BLOCKED if stencil_hits(i, j, k, 0, ptr, cells, boxes, base, m, sat,
                                       occ) else FREE
        st3(free3, i, j, k, here)
    return here == FREE


@njit(cache=True)
def cube_empty(occ, sat, ci, cj, ck, reach):
    """Whether the cells of the cube [-reach, reach]^3 around (ci, cj, ck) are proven free."""
    nx, ny, nz = occ_dims(occ)
    a0, a1, a2 = max(ci - reach, 0), max(cj - reach, 0), max(ck - reach, 0)
    b0, b1, b2 = min(ci + reach + 1, nx), min(cj + reach + 1, ny), min(ck + reach + 1, nz)
    if a0 >= b0 or a1 >= b1 or a2 >= b2:
        return True                                  # (all outside the occupancy: free)
    return box_empty(occ, sat, a0, a1, a2, b0, b1, b2)


@njit(cache=True)
def _expand_bits(v, i, j, k, world, cube):
    """
    Decide the unchecked grid edges of point v = (i, j, k) with the voxel cells, both ways.

    ``world`` is a :class:`~aco_planner.core.search.state.SearchWorld`.  With its ``reach``
    >= 0 the cells come from one occupancy mask of the cube around v's cell (``masks``:
    :func:`search_masks`; ``cube`` its work words), otherwise from each move's cells.
    """
    free3, checked, bits, occ, ptr, cells, boxes, base, m, sat, reach, masks, _ = world
    nx, ny, nz = dims3(free3)
    use_mask = reach >= 0
    empty = False                 # True: the cube around v's cell is proven free
    if use_mask:
        ci, cj, ck = base[0] + m * i, base[1] + m * j, base[2] + m * k
        empty = cube_empty(occ, sat, ci, cj, ck, reach)
        if not empty:
            cube_mask(ci, cj, ck, reach, occ, cube)
        f = ld3(free3, i, j, k)
        if f == UNDECIDED:
            f = BLOCKED if not empty and mask_hits(cube, masks, 0) else FREE
            st3(free3, i, j, k, f)
        here = f == FREE
    else:
        here = _point_free(v, free3, occ, ptr, cells, boxes, base, m, sat)
    cv = ldc(checked, v, i, j, k)
    bv = ldc(bits, v, i, j, k)
    for e in range(26):
        if (cv >> e) & 1:
            continue
        a, b, c = i + OFFSETS_26_NB[e, 0], j + OFFSETS_26_NB[e, 1], k + OFFSETS_26_NB[e, 2]
        back = e + 13 if e < 13 else e - 13
        ok = False
        w = -1
        if 0 <= a < nx and 0 <= b < ny and 0 <= c < nz:
            w = (a * ny + b) * nz + c
            if use_mask:
                f = ld3(free3, a, b, c)
                if f == UNDECIDED:
                    f = BLOCKED if not empty and mask_hits(cube, masks, 27 + e) else FREE
                    st3(free3, a, b, c, f)
                ok = here and f == FREE and (empty or not mask_hits(cube, masks, 1 + e))
            elif here and _point_free(w, free3, occ, ptr, cells, boxes, base, m, sat):
                ok = not stencil_hits(i, j, k, 1 + e, ptr, cells, boxes, base, m, sat, occ)
        cv |= np.int64(1) << e
        if ok:
            bv |= np.int64(1) << e
        if w >= 0:
            stc(checked, w, a, b, c, ldc(checked, w, a, b, c) | (np.int64(1) << back))
            if ok:
                stc(bits, w, a, b, c, ldc(bits, w, a, b, c) | (np.int64(1) << back))
    stc(checked, v, i, j, k, cv)
    stc(bits, v, i, j, k, bv)


def search_masks(ptr, cells, m):
    """
    Return ``(reach, masks)`` of the searches' moves for :func:`_expand_bits`.

    Rows 0..26: the point (stencil move 0) and its 26 grid edges (moves 1..26); rows
    27..52: the point of each grid neighbour (move 0 shifted by ``m`` cells per grid step).
    """
    rows = [(mv, (0, 0, 0)) for mv in range(27)]
    rows += [(0, tuple(int(m) * o for o in off)) for off in OFFSETS_26]
    return move_masks(ptr, cells, rows)


_MASKS = {}


def kept_masks(kind, ptr, cells, arg, make):
    """Return ``make()``, the masks of a stencil, kept per stencil (as the stencils are)."""
    key = (kind, ptr.tobytes(), cells.tobytes(), int(arg))
    got = _MASKS.get(key)
    if got is None:
        if len(_MASKS) >= 16:
            _MASKS.pop(next(iter(_MASKS)))
        got = _MASKS[key] = make()
    return got


def kept_search_masks(ptr, cells, m):
    """Return :func:`search_masks` of a stencil (the grid searches' moves), kept."""
    return kept_masks('search', ptr, cells, m, lambda: search_masks(ptr, cells, m))


SEARCH_DONE, SEARCH_PAUSED, SEARCH_TIMED_OUT, SEARCH_FULL, SEARCH_SLICED, SEARCH_MET = range(6)
NO_MEET = np.full(3, -1.0)                              # search_resume: no other end


@njit(cache=True)
def search_resume(world, res, search, stops, h, other, tube):
    """
    Go on with a shortest-distance search (binary heap) over the grid edges.

    Its arguments are bundles: ``world`` the region's
    :class:`~aco_planner.core.search.state.SearchWorld` (its last field the objective's
    ``costs``), ``res`` the grid step [m]; ``search`` the state ``(dist, state, heap_k,
    heap_d, heap_v, size, order, count)`` (``dist`` and ``state`` per point, the heap of keys,
    distances and points, its ``size``, the settled points ``order[:count]``) of a
    :class:`~aco_planner.core.search.state.Search`; ``stops`` ``(pause_at, towards, bound,
    deadline, limit, budget, weight)``; ``h`` ``(h_dist, h_state)``; ``other`` ``(o_dist,
    o_state, meet, side)``; ``tube`` ``(coarse, fine, shift, lo)``: a point is reached only
    where the tube's two levels set it (:func:`~aco_planner.core.layering.tube.build_tube`;
    ``NO_TUBE``: everywhere).
    What ``towards``, ``bound``, ``h``, ``other``, ``weight`` and the outcomes mean: the module's.
    """
    free3, checked, bits, _, _, _, _, _, _, _, _, masks, costs = world
    dist, state, heap_k, heap_d, heap_v, size, order, count = search
    pause_at, towards, bound, deadline, limit, budget, weight = stops
    h_dist, h_state = h
    o_dist, o_state, meet, side = other
    tube_mask, tube_fine, tube_shift, tube_lo = tube
    tx, ty, tz = tube_mask.shape
    fm = tube_fine.shape[1] - 1               # (a cell's place in its block; NO_TUBE: 0)
    with_tube = tube_shift < NO_TUBE_SHIFT    # (NO_TUBE: no lookup an edge)
    nx, ny, nz = dims3(free3)
    n = nx * ny * nz
    with_h = points_of(h_state) == n          # (0: the stand-in for no other search)
    with_other = points_of(o_state) == n
    cube = np.zeros(max(masks.shape[1], 1), dtype=np.int64)
    ti, tj, tk = towards // (ny * nz), (towards // nz) % ny, towards % nz
    tie = TIE if towards >= 0 else 0.0
    popped = 0
    stop_at = count + budget if budget >= 0 else -1
    while size > 0:
        popped += 1
        if (popped & 1023) == 0 and deadline < np.inf and monotonic() > deadline:
            return heap_k, heap_d, heap_v, size, order, count, SEARCH_TIMED_OUT
        if heap_k[0] > bound:
            return heap_k, heap_d, heap_v, size, order, count, SEARCH_DONE
        if overflowed(state):             # (a write was dropped: nothing after it holds)
            return heap_k, heap_d, heap_v, size, order, count, SEARCH_FULL
        if count == stop_at:
            return heap_k, heap_d, heap_v, size, order, count, SEARCH_SLICED
        if with_other and meet[0] >= 0.0 and heap_k[0] >= meet[0] * (1.0 - tie):
            return heap_k, heap_d, heap_v, size, order, count, SEARCH_MET
        d = heap_d[0]
        v = heap_v[0]
        k = v % nz
        j = (v // nz) % ny
        i = v // (ny * nz)
        stale = ldc(state, v, i, j, k) == SETTLED or d > ldc(dist, v, i, j, k)
        if not stale and count >= limit:   # (v stays in the heap: a reset finds it there)
            return heap_k, heap_d, heap_v, size, order, count, SEARCH_FULL
        size = heap_pop(heap_k, heap_d, heap_v, size)
        if stale:
            continue
        stc(state, v, i, j, k, SETTLED)
        if count == order.shape[0]:
            order = np.concatenate((order, np.empty(count, dtype=np.int64)))
        order[count] = v
        count += 1
        if ldc(checked, v, i, j, k) != ALL_26:
            _expand_bits(v, i, j, k, world, cube)
        bv = ldc(bits, v, i, j, k)
        if with_other and ldc(o_state, v, i, j, k) == SETTLED:
            _meet(meet, d + ldc(o_dist, v, i, j, k), v, v, side)
        for e in range(26):
            if not (bv >> e) & 1:
                continue
            a, b, c = i + OFFSETS_26_NB[e, 0], j + OFFSETS_26_NB[e, 1], k + OFFSETS_26_NB[e, 2]
            if with_tube:
                ta, tb, tc = ((a - tube_lo[0]) >> tube_shift, (b - tube_lo[1]) >> tube_shift,
                              (c - tube_lo[2]) >> tube_shift)
                if ta < 0 or ta >= tx or tb < 0 or tb >= ty or tc < 0 or tc >= tz:
                    continue                  # outside the tube's box
                blk = tube_mask[ta, tb, tc]
                if blk == 0 or tube_fine[blk, (a - tube_lo[0]) & fm, (b - tube_lo[1]) & fm,
                                         (c - tube_lo[2]) & fm] == 0:
                    continue                  # outside the tube
            w = (a * ny + b) * nz + c
            nd = d + move_cost(costs, v, w, res * STEPS_26[e])
            if with_other and ldc(o_state, w, a, b, c) == SETTLED:
                _meet(meet, nd + ldc(o_dist, w, a, b, c), v, w, side)
            sw = ldc(state, w, a, b, c)
            if sw == SETTLED or (sw == OPEN and not nd < ldc(dist, w, a, b, c)):
                continue                      # (settled: final, even 1 ulp off the new sum)
            if towards >= 0:
                key = nd + weight * _octile(a, b, c, ti, tj, tk, res)
                if key > bound:
                    continue
                key -= tie * nd
            else:
                key = nd
                if with_h:
                    if (ldc(h_state, w, a, b, c) != SETTLED
                            or not nd + ldc(h_dist, w, a, b, c) <= bound):
                        continue
                elif nd > bound:
                    continue
            stc(dist, w, a, b, c, nd)
            stc(state, w, a, b, c, OPEN)
            heap_k, heap_d, heap_v, size = heap_push(heap_k, heap_d, heap_v, size, key, nd, w)
        if v == pause_at:
            return heap_k, heap_d, heap_v, size, order, count, SEARCH_PAUSED
    return heap_k, heap_d, heap_v, size, order, count, SEARCH_DONE


@njit(cache=True)
def rekey_heap(heap_k, heap_d, heap_v, size, dist, state, h_dist, h_state, bound):
    """
    Key the heap of ``Search.rekey``: the open points kept by distance.

    The others stay in the heap with key infinity (past any bound: the search ends before
    it pops them), so that ``Search.reset`` (:mod:`aco_planner.core.search.state`) still finds
    every point the search wrote.
    """
    for t in range(size):
        v = heap_v[t]
        d = heap_d[t]
        keep = (ld(state, v) == OPEN and d <= ld(dist, v) and ld(h_state, v) == SETTLED
                and d + ld(h_dist, v) <= bound)
        heap_k[t] = d if keep else np.inf
    for top in range((size - 2) // 2, -1, -1):       # heapify
        sift_down(heap_k, heap_d, heap_v, top, size, heap_k[top], heap_d[top], heap_v[top])
    return heap_k, heap_d, heap_v, size


@njit(cache=True)
def flat_box(flat, shape, lo, hi):
    """Widen the box ``lo``..``hi`` (grid indices) to the flat points ``flat`` of ``shape``."""
    ny, nz = shape[1], shape[2]
    for v in flat:
        ijk = (v // (ny * nz), (v // nz) % ny, v % nz)
        for a in range(3):
            lo[a] = min(lo[a], ijk[a])
            hi[a] = max(hi[a], ijk[a])


@njit(cache=True)
def _meet(meet, length, mine, theirs, side):
    """Keep the route through ``mine`` (this search's) and ``theirs`` if it is the shortest."""
    if meet[0] < 0.0 or length < meet[0]:
        meet[0] = length
        meet[1 + side] = mine
        meet[2 - side] = theirs


@njit(cache=True)
def backtrack(dist, state, bits, source, target, shape, res, costs):
    """Return the grid route source -> target of a search's settled distances (flat)."""
    nx, ny, nz = shape
    out = [target]
    v = target
    while v != source:
        k = v % nz
        j = (v // nz) % ny
        i = v // (ny * nz)
        pick = -1
        bv = ld(bits, v)
        for e in range(26):
            if not (bv >> e) & 1:
                continue
            a, b, c = i + OFFSETS_26_NB[e, 0], j + OFFSETS_26_NB[e, 1], k + OFFSETS_26_NB[e, 2]
            w = (a * ny + b) * nz + c
            step = move_cost(costs, v, w, res * STEPS_26[e])
            if ld(state, w) == SETTLED and (abs(ld(dist, w) + step - ld(dist, v))
                                            <= 1e-9 * max(ld(dist, v), 1.0)):
                pick = w
                break
        if pick < 0:
            return np.empty(0, dtype=np.int64)
        v = pick
        out.append(v)
    route = np.array(out)
    return route[::-1].copy()
