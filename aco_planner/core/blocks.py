"""
Block-sparse arrays over a large grid: memory that follows the occupied and the searched space.

Two structures stand in for a dense array where a world's box is too large for one:

* a **paged array** (:func:`paged_array`) of per-point values, written by the grid searches:
  pages of ``PAGE`` consecutive flat indices behind a page table; every table entry starts at
  page 0, which stays all zeros, and a page is taken from a pool on its first non-zero write.
  Its address space is the pool's, sized to the memory limit, not the grid: a 4.8 G-point
  grid's table is 37.5 MB, shared by every array of its searches.  When the pool is used up
  a write is dropped and the arrays' ``overflow`` flag set (:func:`overflowed`), which the
  searches read as their limit;
* a **brick occupancy** (:func:`brick_occupancy`): cells in bricks of ``BRICK`` ** 3
  behind a brick table (entry 0, the empty brick), with a summed-volume table of the bricks'
  counts that answers "is this box of cells empty?" in eight reads of the coarse table.  It
  costs 4 bytes a brick for the table and 4 for the coarse sum, and ``BRICK`` ** 3 bytes a
  brick that holds an occupied cell.

Compiled loops read and write them through :func:`ld`, :func:`st`, :func:`ld3`, :func:`st3`,
:func:`dims3` (paged arrays) and :func:`occ_at`, :func:`occ_dims`, :func:`box_empty`
(occupancy).  These dispatch on the argument's type when numba compiles a loop: given a numpy
array they are plain indexing, so a loop compiled for a dense world is the code it was before
(the loops take either; numba compiles one version per kind).  Python code reads them with
:func:`gather` and writes them with :func:`scatter`.

Why these two: a search touches a thin band of points in the flat order it already computes
(one shift and one table read a point: no division for a brick's coordinates in the search's
hot loop), while occupancy is read by cell coordinates around a point, where a brick keeps a
ground plane or a pillar to the few bricks it meets (a page of flat indices along the last
axis would hold a piece of the ground in every page).  docs/paper.md ("Scale") says more,
docs/scale.md has the measurements.
"""

import contextlib
import threading

import numpy as np

from .compiled import njit

try:  # pragma: no cover - numba is a pinned requirement
    from numba import types
    from numba.extending import overload
except ImportError:  # pragma: no cover
    types = overload = None

PAGE_SHIFT = 9
PAGE = 1 << PAGE_SHIFT                # points a page of a paged array
BRICK_SHIFT = 4
BRICK = 1 << BRICK_SHIFT              # cells along a brick's edge
BRICK_CELLS = BRICK ** 3
# meta of a paged array: the next free page, the pool's pages, the overflow flag, the shape
NEXT, CAPACITY, OVERFLOW, DIMS = 0, 1, 2, 3
# a lattice box of more cells than this keeps its occupancy as bricks: 8 bytes a brick of 4,096
# cells and 4,096 bytes a brick that holds an occupied cell, where a dense bitmap and its
# summed table take 5 bytes a cell; a grid of more points than this keeps its searches' arrays
# paged: below, one lazily mapped array a kind (36 bytes a point of address space) is the
# faster (scale.md)
DENSE_MAX_CELLS = 1 << 27
DENSE_MAX_POINTS = 1 << 27
_FORCED = threading.local()


def dense_max_cells() -> int:
    """Return the most cells a dense occupancy holds (0 inside :func:`forced`)."""
    return 0 if getattr(_FORCED, 'on', False) else DENSE_MAX_CELLS


def dense_max_points() -> int:
    """Return the most points of a grid whose searches' arrays are dense (0 if forced)."""
    return 0 if getattr(_FORCED, 'on', False) else DENSE_MAX_POINTS


@contextlib.contextmanager
def forced():
    """
    Make every world this thread builds inside use bricks and paged arrays, whatever its size.

    For the warm-up (the compiled loops' versions for these kinds) and the tests (the same
    answers from both kinds); other threads are not affected.
    """
    kept = getattr(_FORCED, 'on', False)
    _FORCED.on = True
    try:
        yield
    finally:
        _FORCED.on = kept


def paged_pages(n) -> int:
    """Return the page-table entries of a paged array of ``n`` points."""
    return -(-int(n) // PAGE)


def paged_array(n, dtype, pool, shape=None, like=None):
    """
    Return a paged array of ``n`` points (zero) on ``pool``, a zero (pages, ``PAGE``) array.

    ``pool[0]`` is the zero page and is never written; ``shape`` (3 ints, product ``n``) is
    what :func:`dims3` returns.  The tuple ``(table, pool, meta)`` is what compiled loops take.
    ``like``: a paged array whose page table and meta this one shares (its pool has as many
    pages): a page taken is taken for both.
    """
    shape = (int(n), 1, 1) if shape is None else tuple(int(s) for s in shape)
    if pool.ndim != 2 or pool.shape[1] != PAGE or pool.shape[0] < 1:
        raise ValueError('a paged array needs a pool of (pages >= 1, PAGE) values')
    if pool.dtype != np.dtype(dtype):
        raise ValueError('the pool has another dtype')
    if like is not None:
        if like[1].shape[0] != pool.shape[0] or like[0].shape[0] != paged_pages(n):
            raise ValueError('a shared page table needs pools of as many pages')
        return like[0], pool, like[2]
    table = np.zeros(paged_pages(n), dtype=np.int32)
    meta = np.array([1, pool.shape[0], 0, *shape], dtype=np.int64)
    return table, pool, meta


def is_paged(a) -> bool:
    """Return whether ``a`` is a paged array (not a numpy array)."""
    return isinstance(a, tuple)


def overflowed(a) -> bool:
    """Return whether a write to the paged array ``a`` found its pool used up."""
    return is_paged(a) and bool(a[2][OVERFLOW])


def pages_used(a) -> int:
    """Return the pages a paged array has taken (the zero page not counted)."""
    return int(a[2][NEXT]) - 1


def gather(a, idx) -> np.ndarray:
    """Return ``a[idx]`` of a numpy or paged array (``idx`` an int array)."""
    if not is_paged(a):
        return a[idx]
    idx = np.asarray(idx, dtype=np.int64)
    table, pool, _ = a
    return pool[table[idx >> PAGE_SHIFT], idx & (PAGE - 1)]


def scatter(a, idx, value):
    """Set ``a[idx] = value`` in a numpy or paged array (``idx`` an int or int array)."""
    if not is_paged(a):
        a[idx] = value
        return
    idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
    values = np.broadcast_to(np.asarray(value, dtype=a[1].dtype), idx.shape)
    _scatter_paged(a, idx, np.ascontiguousarray(values))


def get1(a, v):
    """Return one value ``a[v]`` of a numpy or paged array."""
    return gather(a, np.array([v]))[0] if is_paged(a) else a[v]


# ------------------------------------------------------------------ the compiled accessors
def ld(a, v):
    """Return ``a[v]`` (flat index) of a numpy or paged array."""
    return get1(a, v)


def st(a, v, x):
    """Set ``a[v] = x`` (flat index) in a numpy or paged array."""
    scatter(a, v, x)


def ld3(a, i, j, k):
    """Return ``a[i, j, k]`` of a 3-D numpy array or a paged array of that shape."""
    if not is_paged(a):
        return a[i, j, k]
    nx, ny, nz = dims3(a)
    return get1(a, (i * ny + j) * nz + k)


def st3(a, i, j, k, x):
    """Set ``a[i, j, k] = x`` in a 3-D numpy array or a paged array of that shape."""
    if not is_paged(a):
        a[i, j, k] = x
        return
    nx, ny, nz = dims3(a)
    scatter(a, (i * ny + j) * nz + k, x)


def dims3(a):
    """Return the shape of a 3-D numpy array or of a paged array."""
    if not is_paged(a):
        return a.shape
    m = a[2]
    return int(m[DIMS]), int(m[DIMS + 1]), int(m[DIMS + 2])


def is_bricks(occ) -> bool:
    """Return whether ``occ`` is a brick occupancy (not a numpy array)."""
    return isinstance(occ, tuple)


def points_of(a):
    """Return the points of a 1-D numpy array or of a paged array."""
    if not is_paged(a):
        return a.shape[0]
    d = a[2][DIMS:DIMS + 3]
    return int(d[0] * d[1] * d[2])


def overflow_of(a):
    """Return :func:`overflowed` (False for a numpy array)."""
    return overflowed(a)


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


@njit(cache=True)
def _scatter_paged(a, idx, values):
    for t in range(idx.shape[0]):
        _st_paged(a, idx[t], values[t])


@njit(cache=True, inline='always')
def _st_paged(a, v, x):
    table, pool, meta = a
    p = v >> PAGE_SHIFT
    t = table[p]
    if t == 0:
        if x == 0:
            return                        # (the zero page reads zero already)
        if meta[NEXT] >= meta[CAPACITY]:
            meta[OVERFLOW] = 1
            return
        t = meta[NEXT]
        meta[NEXT] = t + 1
        table[p] = t
    pool[t, v & (PAGE - 1)] = x


if overload is not None:
    def _paged(a):
        return isinstance(a, types.BaseTuple)

    @overload(ld)
    def _ld_impl(a, v):
        if _paged(a):
            def impl(a, v):
                return a[1][a[0][v >> PAGE_SHIFT], v & (PAGE - 1)]
        else:
            def impl(a, v):
                return a[v]
        return impl

    @overload(st)
    def _st_impl(a, v, x):
        if _paged(a):
            def impl(a, v, x):
                _st_paged(a, v, x)
        else:
            def impl(a, v, x):
                a[v] = x
        return impl

    @overload(dims3)
    def _dims3_impl(a):
        if _paged(a):
            def impl(a):
                m = a[2]
                return m[DIMS], m[DIMS + 1], m[DIMS + 2]
        else:
            def impl(a):
                return a.shape
        return impl

    @overload(ld3)
    def _ld3_impl(a, i, j, k):
        if _paged(a):
            def impl(a, i, j, k):
                m = a[2]
                v = (i * m[DIMS + 1] + j) * m[DIMS + 2] + k
                return a[1][a[0][v >> PAGE_SHIFT], v & (PAGE - 1)]
        else:
            def impl(a, i, j, k):
                return a[i, j, k]
        return impl

    @overload(st3)
    def _st3_impl(a, i, j, k, x):
        if _paged(a):
            def impl(a, i, j, k, x):
                m = a[2]
                _st_paged(a, (i * m[DIMS + 1] + j) * m[DIMS + 2] + k, x)
        else:
            def impl(a, i, j, k, x):
                a[i, j, k] = x
        return impl

    @overload(is_bricks)
    def _is_bricks_impl(occ):
        if _paged(occ):
            def impl(occ):
                return True
        else:
            def impl(occ):
                return False
        return impl

    @overload(points_of)
    def _points_of_impl(a):
        if _paged(a):
            def impl(a):
                m = a[2]
                return m[DIMS] * m[DIMS + 1] * m[DIMS + 2]
        else:
            def impl(a):
                return a.shape[0]
        return impl

    @overload(overflow_of)
    def _overflow_of_impl(a):
        if _paged(a):
            def impl(a):
                return a[2][OVERFLOW] != 0
        else:
            def impl(a):
                return False
        return impl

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


# ------------------------------------------------------------------ brick occupancy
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
    bricks = idx >> BRICK_SHIFT
    flat_b = (bricks[:, 0] * bdims[1] + bricks[:, 1]) * bdims[2] + bricks[:, 2]
    used, row = np.unique(flat_b, return_inverse=True)
    table = np.zeros(int(np.prod(bdims)), dtype=np.int32)
    table[used] = np.arange(1, len(used) + 1, dtype=np.int32)
    pool = np.zeros((len(used) + 1, BRICK_CELLS), dtype=np.uint8)
    m = BRICK - 1
    off = (((idx[:, 0] & m) << BRICK_SHIFT | (idx[:, 1] & m)) << BRICK_SHIFT) | (idx[:, 2] & m)
    pool[row + 1, off] = 1
    counts = np.zeros(int(np.prod(bdims)), dtype=np.int32)
    np.add.at(counts, used, pool[1:].sum(axis=1, dtype=np.int32))
    csat = np.zeros(tuple(int(b) + 1 for b in bdims), dtype=np.int32)
    csat[1:, 1:, 1:] = counts.reshape(tuple(int(b) for b in bdims))
    for ax in range(3):
        np.cumsum(csat, axis=ax, out=csat)
    return table.reshape(tuple(int(b) for b in bdims)), pool, csat, shape.copy()


def brick_bytes(cells_box, bricks_used) -> int:
    """Return the bytes [B] of a brick occupancy: its two tables and the occupied bricks."""
    bricks = int(np.prod([-(-int(s) // BRICK) for s in cells_box]))
    return 8 * bricks + BRICK_CELLS * int(bricks_used)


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
