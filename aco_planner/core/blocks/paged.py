"""
Paged per-point arrays: pages of ``PAGE`` flat indices behind a page table, taken on write.

Every table entry starts at page 0, which stays all zeros, and a page is taken from a pool on
its first non-zero write; when the pool is used up a write is dropped and the arrays'
``overflow`` flag set (:func:`overflowed`), which the searches read as their limit.  Arrays
made ``like`` another share its table and meta: a page taken is taken for all.  Compiled
loops read and write them through :func:`ld`, :func:`st`, :func:`ld3`, :func:`st3`,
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
# meta of a paged array: the next free page, the pool's pages, the overflow flag, the shape
NEXT, CAPACITY, OVERFLOW, DIMS = 0, 1, 2, 3
# meta of a paged array: the next free page, the pool's pages, the overflow flag, the shape
NEXT, CAPACITY, OVERFLOW, DIMS = 0, 1, 2, 3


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


def points_of(a):
    """Return the points of a 1-D numpy array or of a paged array."""
    if not is_paged(a):
        return a.shape[0]
    d = a[2][DIMS:DIMS + 3]
    return int(d[0] * d[1] * d[2])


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
