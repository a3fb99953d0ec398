"""
Paged per-point arrays: pages of ``PAGE`` points behind a page table, taken on write.

A page holds a brick of the array's shape (2^sx x 2^sy x 2^sz points, sx + sy + sz =
``PAGE_SHIFT``: 8 x 8 x 8 for a 3-D grid, 512 consecutive points for a 1-D array), so that a
search's band of points along a route fills the pages it takes, whatever the route's
direction.  Every table entry starts at page 0, which stays all zeros, and a page is taken
from a pool on its first non-zero write; when the pool is used up a write is dropped and the
arrays' ``overflow`` flag set (:func:`overflowed`), which the searches read as their limit.
Arrays made ``like`` another share its table and meta: a page taken is taken for all.
Compiled loops read and write them through :func:`ld`, :func:`st`, :func:`ld3`, :func:`st3`,
:func:`dims3`, :func:`points_of` and :func:`overflowed`, which numba resolves by the
argument's type (plain indexing for a numpy array); Python code through :func:`gather` and
:func:`scatter`.  See :mod:`aco_planner.core.blocks`.
"""

import numpy as np

from ..compiled import njit

try:  # pragma: no cover - numba is a pinned requirement
    from numba import types
    from numba.extending import overload
except ImportError:  # pragma: no cover
    types = overload = None

PAGE_SHIFT = 9
PAGE = 1 << PAGE_SHIFT                # points a page of a paged array
# meta of a paged array: the next free page, the pool's pages, the overflow flag, the shape,
# the page's brick (log2 of its points along each axis), the page table's bricks along y, z
NEXT, CAPACITY, OVERFLOW, DIMS, SHIFTS, BY, BZ = 0, 1, 2, 3, 6, 9, 10


def paged_pages(n) -> int:
    """Return the pages that ``n`` points fill."""
    return -(-int(n) // PAGE)


def page_shifts(shape) -> tuple:
    """
    Return the page's brick ``(sx, sy, sz)`` for an array of ``shape``: sx + sy + sz = PAGE_SHIFT.

    Up to 2^3 points along z, then up to half of the rest along y (no more than an axis
    holds), x the rest: 8 x 8 x 8 on a 3-D grid, 512 points along x of a 1-D array.
    """
    _, ny, nz = (int(s) for s in shape)
    sz = min(3, max(nz - 1, 0).bit_length())
    sy = min((PAGE_SHIFT - sz) // 2, max(ny - 1, 0).bit_length())
    return PAGE_SHIFT - sy - sz, sy, sz


def page_table_entries(shape) -> int:
    """Return the page-table entries of a paged array of ``shape``: its bricks."""
    out = 1
    for s, b in zip(shape, page_shifts(shape)):
        out *= -(-int(s) >> b)
    return out


def paged_array(n, dtype, pool, shape=None, like=None, table=None):
    """
    Return a paged array of ``n`` points (zero) on ``pool``, a zero (pages, ``PAGE``) array.

    ``pool[0]`` is the zero page and is never written; ``shape`` (3 ints, product ``n``) is
    what :func:`dims3` returns.  The tuple ``(table, pool, meta)`` is what compiled loops take.
    ``like``: a paged array whose page table and meta this one shares (its pool has as many
    pages): a page taken is taken for both.  ``table``: the zero page table to use (e.g. one
    whose memory follows the entries written), else a new one.
    """
    shape = (int(n), 1, 1) if shape is None else tuple(int(s) for s in shape)
    if pool.ndim != 2 or pool.shape[1] != PAGE or pool.shape[0] < 1:
        raise ValueError('a paged array needs a pool of (pages >= 1, PAGE) values')
    if pool.dtype != np.dtype(dtype):
        raise ValueError('the pool has another dtype')
    if like is not None:
        if (like[1].shape[0] != pool.shape[0]
                or tuple(like[2][DIMS:DIMS + 3]) != shape):
            raise ValueError('a shared page table needs pools of as many pages')
        return like[0], pool, like[2]
    if table is None:
        table = np.zeros(page_table_entries(shape), dtype=np.int32)
    elif table.shape != (page_table_entries(shape),) or table.dtype != np.int32:
        raise ValueError('a page table is page_table_entries(shape) int32 values (zero)')
    sx, sy, sz = page_shifts(shape)
    meta = np.array([1, pool.shape[0], 0, *shape, sx, sy, sz, -(-shape[1] >> sy),
                     -(-shape[2] >> sz)], dtype=np.int64)
    return table, pool, meta


def is_paged(a) -> bool:
    """Return whether ``a`` is a paged array or a brick occupancy (not a numpy array)."""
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
    idx = np.ascontiguousarray(idx, dtype=np.int64)
    return _gather_paged(a, idx.reshape(-1)).reshape(idx.shape)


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


def ld(a, v):
    """Return ``a[v]`` (flat index) of a numpy or paged array."""
    return get1(a, v)


def st(a, v, x):
    """Set ``a[v] = x`` (flat index) in a numpy or paged array."""
    scatter(a, v, x)


def ldc(a, v, i, j, k):
    """Return ``a[v]``, point v = (i, j, k) given both ways: dense reads v, paged (i, j, k)."""
    return ld(a, v)


def stc(a, v, i, j, k, x):
    """Set ``a[v] = x``, point v = (i, j, k) given both ways (as :func:`ldc`)."""
    st(a, v, x)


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


def points_of(a):
    """Return the points of a 1-D numpy array or of a paged array."""
    if not is_paged(a):
        return a.shape[0]
    d = a[2][DIMS:DIMS + 3]
    return int(d[0] * d[1] * d[2])


@njit(cache=True)
def _gather_paged(a, idx):
    table, pool, meta = a
    out = np.empty(idx.shape[0], dtype=pool.dtype)
    for t in range(idx.shape[0]):
        p, slot = _at(meta, idx[t])
        out[t] = pool[table[p], slot]
    return out


@njit(cache=True)
def _scatter_paged(a, idx, values):
    for t in range(idx.shape[0]):
        _st_paged(a, idx[t], values[t])


@njit(cache=True, inline='always')
def _at3(meta, i, j, k):
    """Return the page-table entry and the slot of point (i, j, k) (:func:`page_shifts`)."""
    sx, sy, sz = meta[SHIFTS], meta[SHIFTS + 1], meta[SHIFTS + 2]
    p = ((i >> sx) * meta[BY] + (j >> sy)) * meta[BZ] + (k >> sz)
    slot = (((i & ((1 << sx) - 1)) << (sy + sz)) | ((j & ((1 << sy) - 1)) << sz)
            | (k & ((1 << sz) - 1)))
    return p, slot


@njit(cache=True, inline='always')
def _at(meta, v):
    """Return the page-table entry and the slot of flat index v."""
    nz = meta[DIMS + 2]
    ny = meta[DIMS + 1]
    if ny == 1 and nz == 1:                   # (a 1-D array: pages of consecutive points)
        return v >> PAGE_SHIFT, v & (PAGE - 1)
    col = v // nz
    i = col // ny
    return _at3(meta, i, col - i * ny, v - col * nz)


@njit(cache=True, inline='always')
def _st_slot(a, p, slot, x):
    table, pool, meta = a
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
    pool[t, slot] = x


@njit(cache=True, inline='always')
def _st_paged(a, v, x):
    p, slot = _at(a[2], v)
    _st_slot(a, p, slot, x)


if overload is not None:
    def _paged(a):
        return isinstance(a, types.BaseTuple)

    @overload(ld)
    def _ld_impl(a, v):
        if _paged(a):
            def impl(a, v):
                p, slot = _at(a[2], v)
                return a[1][a[0][p], slot]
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

    @overload(ldc)
    def _ldc_impl(a, v, i, j, k):
        if _paged(a):
            def impl(a, v, i, j, k):
                p, slot = _at3(a[2], i, j, k)
                return a[1][a[0][p], slot]
        else:
            def impl(a, v, i, j, k):
                return a[v]
        return impl

    @overload(stc)
    def _stc_impl(a, v, i, j, k, x):
        if _paged(a):
            def impl(a, v, i, j, k, x):
                p, slot = _at3(a[2], i, j, k)
                _st_slot(a, p, slot, x)
        else:
            def impl(a, v, i, j, k, x):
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
                p, slot = _at3(a[2], i, j, k)
                return a[1][a[0][p], slot]
        else:
            def impl(a, i, j, k):
                return a[i, j, k]
        return impl

    @overload(st3)
    def _st3_impl(a, i, j, k, x):
        if _paged(a):
            def impl(a, i, j, k, x):
                p, slot = _at3(a[2], i, j, k)
                _st_slot(a, p, slot, x)
        else:
            def impl(a, i, j, k, x):
                a[i, j, k] = x
        return impl

    @overload(is_paged)
    def _is_paged_impl(occ):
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

    @overload(overflowed)
    def _overflowed_impl(a):
        if _paged(a):
            def impl(a):
                return a[2][OVERFLOW] != 0
        else:
            def impl(a):
                return False
        return impl
