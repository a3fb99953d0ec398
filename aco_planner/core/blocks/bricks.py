"""
Brick occupancy: cells in bricks of ``BRICK`` ** 3 behind a brick table, and a summed table.

Entry 0 of the brick table is the empty brick; the summed-volume table of the bricks' counts
answers "is this box of cells empty?" in eight reads (:func:`box_empty`, for a box rounded
out to whole bricks: it may fail to prove a free box free, never the reverse).  8 bytes a
brick for the two tables, ``BRICK`` ** 3 bytes a brick that holds an occupied cell.
Compiled loops read an occupancy, dense or in bricks, through :func:`occ_at`,
:func:`occ_dims` and :func:`box_empty`.  See :mod:`aco_planner.core.blocks`.
"""

import math

import numpy as np

from .paged import is_paged
from ..compiled import njit

try:  # pragma: no cover - numba is a pinned requirement
    from numba import types
    from numba.extending import overload
except ImportError:  # pragma: no cover
    types = overload = None

BRICK_SHIFT = 4
BRICK = 1 << BRICK_SHIFT              # cells along a brick's edge
BRICK_CELLS = BRICK ** 3
is_bricks = is_paged          # (the one test: a tuple, not a numpy array)


def occ_at(occ, a, b, c):
    """Return cell (a, b, c) of a dense or brick occupancy (inside its shape)."""
    if not is_paged(occ):
        return occ[a, b, c]
    table, pool, _, _ = occ
    return pool[table[a >> BRICK_SHIFT, b >> BRICK_SHIFT, c >> BRICK_SHIFT],
                _brick_offset(a, b, c)]


def occ_dims(occ):
    """Return the cells along each axis of a dense or brick occupancy."""
    if not is_paged(occ):
        return occ.shape
    d = occ[3]
    return int(d[0]), int(d[1]), int(d[2])


def box_empty(occ, sat, a0, a1, a2, b0, b1, b2):
    """
    Return True when the cells [a, b) (inside the shape, not empty) are proven free.

    A dense occupancy reads its summed-volume table ``sat`` (when it has one: False
    otherwise, nothing proven), a brick occupancy the table of its bricks' counts (a box
    whose bricks are empty is empty).
    """
    if not is_paged(occ):
        if sat.shape[0] != occ.shape[0] + 1:
            return False
        return _sat_sum(sat, a0, a1, a2, b0, b1, b2) == 0
    csat = occ[2]
    return _sat_sum(csat, a0 >> BRICK_SHIFT, a1 >> BRICK_SHIFT, a2 >> BRICK_SHIFT,
                    ((b0 - 1) >> BRICK_SHIFT) + 1, ((b1 - 1) >> BRICK_SHIFT) + 1,
                    ((b2 - 1) >> BRICK_SHIFT) + 1) == 0


@njit(cache=True, inline='always')
def _brick_offset(a, b, c):
    m = BRICK - 1
    return (((a & m) << BRICK_SHIFT | (b & m)) << BRICK_SHIFT) | (c & m)


@njit(cache=True, inline='always')
def _sat_sum(sat, a0, a1, a2, b0, b1, b2):
    return (sat[b0, b1, b2] - sat[a0, b1, b2] - sat[b0, a1, b2] - sat[b0, b1, a2]
            + sat[a0, a1, b2] + sat[a0, b1, a2] + sat[b0, a1, a2] - sat[a0, a1, a2])


if overload is not None:
    def _paged(a):
        return isinstance(a, types.BaseTuple)

    @overload(occ_at)
    def _occ_at_impl(occ, a, b, c):
        if _paged(occ):
            def impl(occ, a, b, c):
                return occ[1][occ[0][a >> BRICK_SHIFT, b >> BRICK_SHIFT, c >> BRICK_SHIFT],
                              _brick_offset(a, b, c)]
        else:
            def impl(occ, a, b, c):
                return occ[a, b, c]
        return impl

    @overload(occ_dims)
    def _occ_dims_impl(occ):
        if _paged(occ):
            def impl(occ):
                d = occ[3]
                return d[0], d[1], d[2]
        else:
            def impl(occ):
                return occ.shape
        return impl

    @overload(box_empty)
    def _box_empty_impl(occ, sat, a0, a1, a2, b0, b1, b2):
        if _paged(occ):
            def impl(occ, sat, a0, a1, a2, b0, b1, b2):
                return _sat_sum(occ[2], a0 >> BRICK_SHIFT, a1 >> BRICK_SHIFT,
                                a2 >> BRICK_SHIFT, ((b0 - 1) >> BRICK_SHIFT) + 1,
                                ((b1 - 1) >> BRICK_SHIFT) + 1,
                                ((b2 - 1) >> BRICK_SHIFT) + 1) == 0
        else:
            def impl(occ, sat, a0, a1, a2, b0, b1, b2):
                if sat.shape[0] != occ.shape[0] + 1:
                    return False
                return _sat_sum(sat, a0, a1, a2, b0, b1, b2) == 0
        return impl


def brick_keys(idx, shape, shifts=(BRICK_SHIFT,) * 3) -> np.ndarray:
    """
    Return the flat index of the brick of each cell ``idx`` (N, 3) in a lattice box of ``shape``.

    Bricks of 2^shifts[a] cells along axis a (default: the occupancy's ``BRICK``; a paged
    array's pages: :func:`~aco_planner.core.blocks.paged.page_shifts`).  One int64 a cell:
    ``np.unique`` of them sorts numbers (and lets other threads run), where that of the
    (N, 3) rows sorts records with the GIL held (a second on 12,000 pillars).
    """
    idx = np.asarray(idx, dtype=np.int64).reshape(-1, 3)
    shifts = np.asarray(shifts, dtype=np.int64)
    bdims = -(-np.asarray(shape, dtype=np.int64) >> shifts)
    bricks = idx >> shifts
    return (bricks[:, 0] * bdims[1] + bricks[:, 1]) * bdims[2] + bricks[:, 2]


def brick_occupancy(idx, shape):
    """
    Return the brick occupancy of the cells ``idx`` (N, 3) in a lattice box of ``shape``.

    The tuple ``(table, pool, csat, dims)`` that compiled loops take: ``table`` (bricks
    along each axis) holds each brick's row of ``pool`` (row 0: the empty brick), ``pool``
    (bricks + 1, ``BRICK_CELLS``) the cells (uint8), ``csat`` the summed-volume table of
    the bricks' counts, ``dims`` the shape.
    """
    idx = np.ascontiguousarray(idx, dtype=np.int64).reshape(-1, 3)
    shape = np.asarray(shape, dtype=np.int64)
    bdims = -(-shape // BRICK)
    used, row = np.unique(brick_keys(idx, shape), return_inverse=True)
    table = np.zeros(int(np.prod(bdims)), dtype=np.int32)
    table[used] = np.arange(1, len(used) + 1, dtype=np.int32)
    pool = np.zeros((len(used) + 1, BRICK_CELLS), dtype=np.uint8)
    m = BRICK - 1
    off = (((idx[:, 0] & m) << BRICK_SHIFT | (idx[:, 1] & m)) << BRICK_SHIFT) | (idx[:, 2] & m)
    pool[row + 1, off] = 1
    counts = np.zeros(int(np.prod(bdims)), dtype=np.int32)
    counts[used] = pool[1:].sum(axis=1, dtype=np.int32)        # (``used``: each brick once)
    csat = np.zeros(tuple(int(b) + 1 for b in bdims), dtype=np.int32)
    csat[1:, 1:, 1:] = counts.reshape(tuple(int(b) for b in bdims))
    for ax in range(3):
        np.cumsum(csat, axis=ax, out=csat)
    return table.reshape(tuple(int(b) for b in bdims)), pool, csat, shape.copy()


def bricks_of(cells_box) -> int:
    """Return the bricks of a lattice box of ``cells_box`` cells along each axis."""
    return math.prod(-(-int(s) // BRICK) for s in cells_box)


def brick_bytes(cells_box, bricks_used) -> int:
    """Return the bytes [B] of a brick occupancy: its two tables and the occupied bricks."""
    return 8 * bricks_of(cells_box) + BRICK_CELLS * int(bricks_used)


def occupied_cells(occ) -> np.ndarray:
    """Return the occupied cells (N, 3) of a dense or brick occupancy."""
    if not is_paged(occ):
        return np.argwhere(occ)
    table, pool, _, dims = occ
    bi, bj, bk = np.nonzero(table)
    rows = table[bi, bj, bk]
    r, off = np.nonzero(pool[rows])
    m = BRICK - 1
    base = np.stack([bi, bj, bk], axis=1).astype(np.int64)[r] << BRICK_SHIFT
    local = np.stack([off >> (2 * BRICK_SHIFT), (off >> BRICK_SHIFT) & m, off & m], axis=1)
    return base + local


def dense_crop(occ, lo, hi) -> np.ndarray:
    """Return the cells [lo, hi) of a dense or brick occupancy as a dense uint8 array."""
    lo = np.maximum(np.asarray(lo, dtype=np.int64), 0)
    hi = np.minimum(np.asarray(hi, dtype=np.int64), np.asarray(occ_dims(occ), np.int64))
    if not is_paged(occ):
        return occ[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
    out = np.zeros(tuple(int(v) for v in np.maximum(hi - lo, 0)), dtype=np.uint8)
    if out.size:
        _crop_bricks(occ, lo, out)
    return out


@njit(cache=True)
def _crop_bricks(occ, lo, out):
    for a in range(out.shape[0]):
        for b in range(out.shape[1]):
            for c in range(out.shape[2]):
                out[a, b, c] = occ_at(occ, lo[0] + a, lo[1] + b, lo[2] + c)
