"""
The exact pre-screens of the collision world's batch queries (no FCL call here).

Each answers for many segments at once what an FCL call would, where it can be sure, and
leaves the rest to FCL (:mod:`aco_planner.core.collision.checker`): :class:`BoxCountTable` (a
summed-volume table of the obstacles' bounding boxes: a capsule whose box meets none is
free), :class:`Bins` (the boxes a query box may meet), :class:`BoxShape` and
:class:`SphereShape` (a capsule surely inside or surely outside a primitive), and
:class:`RangeMax2D` (the highest terrain vertex under a box in x and y).
"""

import numpy as np

from ..compiled import njit


class Bins:
    """
    Boxes (N, 3) sorted into a uniform lattice of bins by their lower corner.

    ``overlapping(lo, hi)`` returns the indices of the boxes that meet [lo, hi], exactly,
    looking only at the bins that can hold such boxes.
    """

    def __init__(self, lo, hi, cell):
        self.lo, self.hi = lo, hi
        self.ext = (hi - lo).max(axis=0)              # the largest box extent per axis
        self.size = max(float(cell) * 4.0, float(self.ext.max()))
        self.origin = lo.min(axis=0)
        idx = np.floor((lo - self.origin) / self.size).astype(np.int64)
        self.shape = idx.max(axis=0) + 1
        flat = np.ravel_multi_index(tuple(idx.T), tuple(self.shape))
        self.order = np.argsort(flat, kind='stable')
        self.sorted = flat[self.order]

    def overlapping(self, qlo, qhi):
        # a box meeting [qlo, qhi] has its lower corner in [qlo - ext, qhi]
        a = np.floor((np.asarray(qlo) - self.ext - self.origin) / self.size).astype(np.int64)
        b = np.floor((np.asarray(qhi) - self.origin) / self.size).astype(np.int64)
        a = np.maximum(a, 0)
        b = np.minimum(b, self.shape - 1)
        if np.any(b < a):
            return np.zeros(0, dtype=np.int64)
        grid = np.stack(np.meshgrid(*[np.arange(a[i], b[i] + 1) for i in range(3)],
                                    indexing='ij'), -1).reshape(-1, 3)
        ids = np.ravel_multi_index(tuple(grid.T), tuple(self.shape))
        left = np.searchsorted(self.sorted, ids, 'left')
        right = np.searchsorted(self.sorted, ids, 'right')
        keep = right > left
        if not keep.any():
            return np.zeros(0, dtype=np.int64)
        counts = right[keep] - left[keep]
        starts = np.repeat(left[keep] - np.cumsum(np.r_[0, counts[:-1]]), counts)
        sel = self.order[starts + np.arange(counts.sum())]
        meet = np.all((self.lo[sel] <= qhi) & (self.hi[sel] >= qlo), axis=1)
        return np.sort(sel[meet])


def _slab_hit(a, d, half):
    """Whether segments a + t d, t in [0, 1] (N, 3), meet the box |x_i| <= half_i."""
    tmin = np.zeros(len(a))
    tmax = np.ones(len(a))
    hit = np.ones(len(a), dtype=bool)
    for i in range(3):
        di, ai, hi = d[:, i], a[:, i], half[i]
        flat = np.abs(di) < 1e-15
        hit &= ~(flat & (np.abs(ai) > hi))
        safe = np.where(flat, 1.0, di)
        t1 = (-hi - ai) / safe
        t2 = (hi - ai) / safe
        tmin = np.where(flat, tmin, np.maximum(tmin, np.minimum(t1, t2)))
        tmax = np.where(flat, tmax, np.minimum(tmax, np.maximum(t1, t2)))
    return hit & (tmin <= tmax)


class BoxShape:
    """
    Exact verdicts for a capsule against an oriented box or cylinder, where cheap.

    In the shape's frame: the segment missing the box of half extents ``outer + r`` proves
    the capsule free (that box contains the shape grown by r); the segment crossing the box
    of half extents ``inner`` (inside the shape) proves a collision.  Between: unknown (0).
    """

    def __init__(self, centre, rot, outer, inner, cylinder=False):
        self.c, self.rot, self.outer, self.inner = centre, rot, outer, inner
        self.cylinder = cylinder

    def classify(self, p0, p1, r):
        a = (p0 - self.c) @ self.rot
        d = (p1 - p0) @ self.rot
        verdict = np.zeros(len(a), dtype=np.int8)
        verdict[~_slab_hit(a, d, self.outer + r)] = -1
        verdict[_slab_hit(a, d, self.inner)] = 1
        # a sphere (a segment of length 0): its centre's exact distance to the shape decides
        pt = np.flatnonzero((verdict == 0) & ~np.any(d != 0.0, axis=1))
        if len(pt):
            q = np.abs(a[pt])
            if self.cylinder:
                gap = np.stack([np.hypot(q[:, 0], q[:, 1]) - self.outer[0],
                                q[:, 2] - self.outer[2]], axis=1)
            else:
                gap = q - self.outer
            gap = np.maximum(gap, 0.0)
            verdict[pt] = np.where(np.einsum('ij,ij->i', gap, gap) <= r * r, 1, -1)
        return verdict


class SphereShape:
    """Exact verdict for a capsule against a sphere: the segment's distance to the centre."""

    def __init__(self, centre, radius):
        self.c, self.radius = centre, radius

    def classify(self, p0, p1, r):
        d = p1 - p0
        dd = np.einsum('ij,ij->i', d, d)
        t = np.clip(np.einsum('ij,ij->i', self.c - p0, d) / np.where(dd > 0, dd, 1.0), 0, 1)
        gap = np.linalg.norm(p0 + t[:, None] * d - self.c, axis=1)
        return np.where(gap <= self.radius + r, 1, -1).astype(np.int8)


class RangeMax2D:
    """Sparse table answering the maximum of a 2D array over index boxes in O(1)."""

    def __init__(self, a):
        self.levels = {}
        nu, nv = a.shape
        row = [a]
        lu = 0
        while True:
            cur = row[-1]
            cols = [cur]
            lv = 0
            while (2 << lv) <= nv:
                prev = cols[-1]
                half = 1 << lv
                cols.append(np.maximum(prev[:, :-half], prev[:, half:]))
                lv += 1
            for lvv, arr in enumerate(cols):
                self.levels[(lu, lvv)] = arr
            if (2 << lu) > nu:
                break
            half = 1 << lu
            row.append(np.maximum(cur[:-half], cur[half:]))
            lu += 1

    def query(self, i0, i1, j0, j1):
        """Max over a[i0:i1+1, j0:j1+1] for index arrays (inclusive bounds)."""
        du = np.floor(np.log2(np.maximum(i1 - i0 + 1, 1))).astype(np.int64)
        dv = np.floor(np.log2(np.maximum(j1 - j0 + 1, 1))).astype(np.int64)
        out = np.full(len(i0), -np.inf)
        for lu, lv in set(zip(du.tolist(), dv.tolist())):
            sel = np.flatnonzero((du == lu) & (dv == lv))
            t = self.levels[(lu, lv)]
            a0, b0 = i0[sel], j0[sel]
            a1, b1 = i1[sel] - (1 << lu) + 1, j1[sel] - (1 << lv) + 1
            out[sel] = np.maximum(np.maximum(t[a0, b0], t[a1, b0]),
                                  np.maximum(t[a0, b1], t[a1, b1]))
        return out


class BoxCountTable:
    """
    Summed-volume table of obstacle bounding boxes rasterised on a lattice.

    ``any_overlap`` is conservative in the safe direction: a query box that meets no
    obstacle box always counts zero, so "no overlap" proves the capsule free.

    The table is uint32, summed in place (4 bytes a cell, no copy while it is built): its
    sums wrap modulo 2^32, and inclusion-exclusion still gives a query box's count exactly
    whenever that count is below 2^32; a query box whose cells times the most boxes on one
    cell could reach 2^32 answers "overlap" without reading the table.
    """

    def __init__(self, boxes, lo, hi, cell):
        self.lo = np.asarray(lo, float)
        self.cell = float(cell)
        n = np.maximum(np.ceil((np.asarray(hi, float) - self.lo) / cell).astype(int), 1)
        sat = np.zeros(n + 1, dtype=np.uint32)
        occ = sat[1:, 1:, 1:]                       # the counts, summed below in place
        for blo, bhi in boxes:
            a = np.clip(np.floor((np.asarray(blo) - self.lo) / cell).astype(int), 0, n - 1)
            b = np.clip(np.floor((np.asarray(bhi) - self.lo) / cell).astype(int), 0, n - 1)
            occ[a[0]:b[0] + 1, a[1]:b[1] + 1, a[2]:b[2] + 1] += 1
        self.max_count = int(occ.max()) if occ.size else 0
        for axis in range(3):
            np.add.accumulate(sat, axis=axis, out=sat)
        self.sat = sat
        self.n = n

    def any_overlap(self, qlo, qhi):
        return _sat_any(self.sat, self.lo, self.cell, self.n.astype(np.int64),
                        np.ascontiguousarray(qlo, dtype=float),
                        np.ascontiguousarray(qhi, dtype=float), max(self.max_count, 1))


@njit(cache=True)
def _sat_any(s, lo, cell, n, qlo, qhi, max_count):
    """Whether the summed-volume table ``s`` counts a box in each query box [qlo, qhi]."""
    out = np.empty(qlo.shape[0], dtype=np.bool_)
    a = np.empty(3, dtype=np.int64)
    b = np.empty(3, dtype=np.int64)
    wrap = np.int64(1) << 32
    for i in range(qlo.shape[0]):
        for k in range(3):
            ak = np.int64(np.floor((qlo[i, k] - lo[k]) / cell))
            bk = np.int64(np.floor((qhi[i, k] - lo[k]) / cell))
            a[k] = min(max(ak, 0), n[k] - 1)
            b[k] = min(max(bk, 0), n[k] - 1) + 1
        if (b[0] - a[0]) * (b[1] - a[1]) * (b[2] - a[2]) * max_count >= wrap:
            out[i] = True                   # the count could wrap: not proven free
            continue
        total = (np.int64(s[b[0], b[1], b[2]]) - np.int64(s[a[0], b[1], b[2]])
                 - np.int64(s[b[0], a[1], b[2]]) - np.int64(s[b[0], b[1], a[2]])
                 + np.int64(s[a[0], a[1], b[2]]) + np.int64(s[a[0], b[1], a[2]])
                 + np.int64(s[b[0], a[1], a[2]]) - np.int64(s[a[0], a[1], a[2]]))
        out[i] = (total % wrap) > 0
    return out
