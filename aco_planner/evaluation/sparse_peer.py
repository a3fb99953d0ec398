"""
The peer on maps too large for dense arrays: the compiled A* + shortcut, its state in hashes.

The search of :mod:`aco_planner.evaluation.astar_peer` (the 26-connected grid of the voxel
centres, the MovingAI benchmark's corner rule, move costs 1, sqrt(2), sqrt(3), the octile
heuristic, ties towards the larger g, a binary heap on flat arrays) with two changes that
let it run where the dense peer's arrays cannot be allocated (a 4000 x 4000 x 300 map needs
about 60 GiB of them): a cell's occupancy is read from the voxel grid's own bricks
(:func:`~aco_planner.core.blocks.occ_at`: memory that follows the occupied cells), and g,
the parents and the closed set live in an open-addressing hash table keyed by flat index,
kept at most half full (memory that follows the points visited), and the 26 moves of a point
whose 3 x 3 x 3 cube the bricks' summed table proves empty read no cell.  Then the same
greedy line-of-sight shortcut.  Radius 0 on a voxel map whose voxels are the grid's cells
(MovingAI maps, the ``scale`` maps).
"""

import contextlib
import resource
import time

import numpy as np

from .astar_peer import (BOX_CELLS, BOX_PTR, COST, heap_pop, heap_push, octile, OFFS,
                         sight_shortcut)
from ..core import blocks
from ..core.blocks import occ_at, occ_dims
from ..core.compiled import njit
from ..core.search.heap import TIE
from ..core.search.kernels import cube_empty

_GOLDEN = np.uint64(11400714819323198485)               # Fibonacci hashing's multiplier


@njit(cache=True)
def _slot(keys, key, bits):
    """Return the slot of ``key`` in the open-addressing table ``keys`` (-1: empty slots)."""
    mask = keys.shape[0] - 1
    h = np.int64((np.uint64(key) * _GOLDEN) >> np.uint64(64 - bits)) & mask
    while keys[h] != -1 and keys[h] != key:
        h = (h + 1) & mask
    return h


@njit(cache=True)
def _grown(keys, g, parent, closed, bits):
    """Return the table rehashed into twice the slots."""
    n_keys = np.full(keys.shape[0] * 2, -1, dtype=np.int64)
    n_g = np.empty(keys.shape[0] * 2)
    n_parent = np.empty(keys.shape[0] * 2, dtype=np.int64)
    n_closed = np.zeros(keys.shape[0] * 2, dtype=np.uint8)
    for h in range(keys.shape[0]):
        if keys[h] != -1:
            q = _slot(n_keys, keys[h], bits + 1)
            n_keys[q], n_g[q], n_parent[q], n_closed[q] = keys[h], g[h], parent[h], closed[h]
    return n_keys, n_g, n_parent, n_closed


@njit(cache=True)
def _free(occ, lo, dims, i, j, k):
    """Whether grid point (i, j, k) is inside the grid and its voxel cell is free."""
    if i < 0 or i >= dims[0] or j < 0 or j >= dims[1] or k < 0 or k >= dims[2]:
        return False
    a, b, c = i + lo[0], j + lo[1], k + lo[2]
    nx, ny, nz = occ_dims(occ)
    if a < 0 or a >= nx or b < 0 or b >= ny or c < 0 or c >= nz:
        return True
    return occ_at(occ, a, b, c) == 0


@njit(cache=True)
def _sparse_astar(occ, sat, lo, dims, s, t):
    """
    Return the A* path (flat indices) from s to t and the points it closed; empty: none.

    ``occ`` and ``sat``: the voxel grid's occupancy (dense or bricks) and summed table.
    """
    ny, nz = dims[1], dims[2]
    ti, tj, tk = t // (ny * nz), (t // nz) % ny, t % nz
    bits = 16                                        # a table of 2^bits slots, half full
    keys = np.full(1 << bits, -1, dtype=np.int64)    # flat index of the point in a slot
    g = np.empty(1 << bits)
    parent = np.empty(1 << bits, dtype=np.int64)
    closed = np.zeros(1 << bits, dtype=np.uint8)
    used = 0
    n_closed = 0
    cap = 1024
    hf = np.empty(cap)
    hg = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    h = _slot(keys, s, bits)
    keys[h], g[h], parent[h] = s, 0.0, -1
    used = 1
    hf[0], hg[0], hv[0] = octile(s // (ny * nz), (s // nz) % ny, s % nz, ti, tj, tk), 0.0, s
    size = 1
    found = False
    while size > 0:
        gv, v = hg[0], hv[0]
        size = heap_pop(hf, hg, hv, size)
        hv_slot = _slot(keys, v, bits)
        if closed[hv_slot] or gv > g[hv_slot]:
            continue
        closed[hv_slot] = 1
        n_closed += 1
        if v == t:
            found = True
            break
        vi, vj, vk = v // (ny * nz), (v // nz) % ny, v % nz
        # no occupied cell in the 3 x 3 x 3 cube round v (the bricks' summed table): every
        # move inside the grid is free, and no cell is read
        empty = cube_empty(occ, sat, vi + lo[0], vj + lo[1], vk + lo[2], 1)
        for e in range(OFFS.shape[0]):
            a, b, c = vi + OFFS[e, 0], vj + OFFS[e, 1], vk + OFFS[e, 2]
            if empty:
                if a < 0 or a >= dims[0] or b < 0 or b >= dims[1] or c < 0 or c >= dims[2]:
                    continue
            elif not _free(occ, lo, dims, a, b, c):
                continue
            ok = True
            for q in range(BOX_PTR[e], 0 if empty else BOX_PTR[e + 1]):   # the corner rule
                if not _free(occ, lo, dims, vi + BOX_CELLS[q, 0], vj + BOX_CELLS[q, 1],
                             vk + BOX_CELLS[q, 2]):
                    ok = False
                    break
            if not ok:
                continue
            w = (a * ny + b) * nz + c
            nd = gv + COST[e]
            q = _slot(keys, w, bits)
            if keys[q] == w and (closed[q] or not nd < g[q]):
                continue
            if keys[q] != w:
                if 2 * (used + 1) > keys.shape[0]:    # keep the table at most half full
                    keys, g, parent, closed = _grown(keys, g, parent, closed, bits)
                    bits += 1
                    q = _slot(keys, w, bits)
                keys[q] = w
                closed[q] = 0
                used += 1
            g[q] = nd
            parent[q] = v
            key = nd + octile(a, b, c, ti, tj, tk) - TIE * nd
            hf, hg, hv, size = heap_push(hf, hg, hv, size, key, nd, w)
    if not found:
        return np.empty(0, dtype=np.int64), n_closed
    n = 1
    v = t
    while parent[_slot(keys, v, bits)] >= 0:
        v = parent[_slot(keys, v, bits)]
        n += 1
    out = np.empty(n, dtype=np.int64)
    v = t
    for i in range(n - 1, -1, -1):
        out[i] = v
        v = parent[_slot(keys, v, bits)]
    return out, n_closed


class SparseAStarShortcut:
    """
    The sparse peer on one voxel map: ``plan(start, goal)`` returns the A* path and its shortcut.

    ``spec``: a world of voxels of the grid's resolution on its lattice, radius 0 (else
    ``ValueError``).  Nothing is allocated over the map; ``closed`` is the last query's
    closed points.
    """

    def __init__(self, spec):
        from ..core.collision.checker import CollisionWorld
        self.collision = CollisionWorld(spec)
        vox = self.collision.sole_voxel_grid()
        res = float(spec.resolution)
        self.origin = np.asarray(spec.bounds_min, float)
        shift = None if vox is None else (self.origin - vox.origin) / vox.size
        if (vox is None or vox.size != res or not np.allclose(shift, np.round(shift))
                or self.collision.radius != 0.0):
            raise ValueError('the sparse peer needs voxels of the grid resolution on its '
                             'lattice, radius 0')
        self.lo = np.round(shift).astype(np.int64)
        self.dims = np.array([int(round((b - a) / res)) + 1
                              for a, b in zip(spec.bounds_min, spec.bounds_max)], np.int64)
        self.res = res
        self.closed = 0
        self._vox = vox

    def _flat(self, p):
        i = np.rint((np.asarray(p, float) - self.origin) / self.res).astype(np.int64)
        return int(np.ravel_multi_index(tuple(i), tuple(self.dims)))

    def plan(self, start, goal):
        """Return ``(grid_path, shortcut_path)`` [m] as (N, 3) arrays; both empty when none."""
        v = self._vox
        flat, self.closed = _sparse_astar(v.occ, v.summed(), self.lo, self.dims,
                                          self._flat(start), self._flat(goal))
        if len(flat) == 0:
            return np.zeros((0, 3)), np.zeros((0, 3))
        pts = self.origin + self.res * np.stack(np.unravel_index(flat, tuple(self.dims)),
                                                axis=1)
        short = sight_shortcut(np.ascontiguousarray(pts), 0.0, v.occ, v.origin, v.size)
        return pts, short


def peer_figures(world, start, goal) -> dict:
    """
    Plan one query with the sparse peer on the map file ``world``; return its figures.

    The peer's loops are compiled (or loaded from numba's cache) on a small map first, for
    dense occupancy and for bricks, as the planner's are before its plan is timed.
    ``peer_s`` the query's time (A* and shortcut), ``peer_length`` and ``peer_grid_length``
    [m], ``closed`` the points the A* closed, ``peak_rss_mib`` this process's peak resident
    memory.
    """
    from ..core.world.files import load_world
    from ..core.world.spec import Voxels, WorldSpec
    small = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(5.0, 5.0, 2.0), resolution=1.0,
                      obstacles=(Voxels(np.array([[2.0, 2.0, 1.0]]), 1.0),))
    for kind in (contextlib.nullcontext, blocks.forced):    # dense, then bricks
        with kind():
            SparseAStarShortcut(small).plan((0.0, 0.0, 1.0), (5.0, 5.0, 1.0))
    peer = SparseAStarShortcut(load_world(world))
    t0 = time.perf_counter()
    grid_path, short = peer.plan(start, goal)
    took = time.perf_counter() - t0

    def length(p):
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0
    return {'peer_s': took, 'peer_length': length(short), 'peer_grid_length': length(grid_path),
            'closed': int(peer.closed), 'found': bool(len(short)),
            'peak_rss_mib': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
