"""
The tube of a geodesic build: the grid points near the route the race found (beyond the paper).

On a grid, ties make the points of shortest routes a volume, not a line: between two points the
octile-shortest routes fill a parallelepiped whose width grows with the route's length, so the
corridor of routes at most ``geodesic_extra`` cells longer than the shortest holds millions of
points on a long route over open ground (every one of them searched twice and given Allowed
rows). With ``geodesic_tube`` r > 0, once a build's corridor searches have settled as many
points as a tube of radius r cells around the race's route holds, they start again inside that
tube: the grid points within r cells of the race's grid route or of its line of sight
(:func:`sight_line`), kept in two levels (:func:`build_tube`): blocks of 2^shift cells over the
box of the route, and for each block the tube meets, one byte a cell of it, so that the tube's
memory follows its length. The grid route lies in the tube, so the shortest route and the
corridor's bound are the same; the graph is the corridor's within the tube, and the plan's
``optimum`` is that graph's (the result says ``tube``). A build whose corridor is smaller than
the tube (or than :data:`MIN_POINTS`) never sees it.
"""

import math

import numpy as np

from ..compiled import njit

MAX_BLOCKS = 1 << 25                    # the coarse level's entries at most
FINE_SHIFT = 4                          # the smallest block: 16 x 16 x 16 cells
# a corridor of fewer points is kept whole, whatever the tube would hold: it is cheap (the
# largest of 100 Complex scenarios settles 60,010 points, race included) and the graph the
# paper's colony searches is then the whole corridor's (test/data/golden.json unchanged)
MIN_POINTS = 1 << 17


def tube_shift(shape) -> int:
    """Return the blocks' exponent: the smallest, at least FINE_SHIFT, that fits MAX_BLOCKS."""
    n = float(np.prod(np.asarray(shape, float)))
    shift = FINE_SHIFT
    while n / float(1 << (3 * shift)) > MAX_BLOCKS:
        shift += 1
    return shift


@njit(cache=True)
def _stamp(mask, p, reach, shift):
    """Set the blocks whose centre lies within ``reach`` cells of point ``p`` (cells)."""
    bs = float(1 << shift)
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    for a in range(3):
        lo[a] = max(int(math.floor((p[a] - reach) / bs)), 0)
        hi[a] = min(int(math.floor((p[a] + reach) / bs)), mask.shape[a] - 1)
    r2 = reach * reach
    for i in range(lo[0], hi[0] + 1):
        di = (i + 0.5) * bs - 0.5 - p[0]
        for j in range(lo[1], hi[1] + 1):
            dj = (j + 0.5) * bs - 0.5 - p[1]
            for k in range(lo[2], hi[2] + 1):
                dk = (k + 0.5) * bs - 0.5 - p[2]
                if di * di + dj * dj + dk * dk <= r2:
                    mask[i, j, k] = 1


@njit(cache=True)
def _stamp_cells(coarse, fine, p, radius, shift):
    """Set the cells within ``radius`` of point ``p`` (cells) in their blocks' fine masks."""
    bs = 1 << shift
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    top = (coarse.shape[0] << shift, coarse.shape[1] << shift, coarse.shape[2] << shift)
    for a in range(3):
        lo[a] = max(int(math.ceil(p[a] - radius)), 0)
        hi[a] = min(int(math.floor(p[a] + radius)), top[a] - 1)
    r2 = radius * radius
    for i in range(lo[0], hi[0] + 1):
        di = i - p[0]
        for j in range(lo[1], hi[1] + 1):
            dj = j - p[1]
            for k in range(lo[2], hi[2] + 1):
                dk = k - p[2]
                if di * di + dj * dj + dk * dk <= r2:
                    b = coarse[i >> shift, j >> shift, k >> shift]
                    if b > 0:
                        fine[b, i & (bs - 1), j & (bs - 1), k & (bs - 1)] = 1


@njit(cache=True)
def _fine_masks(polylines, starts, lo, coarse, radius, shift):
    """
    Return the fine masks of the tube's cells, the blocks of ``coarse`` numbered 1, 2, ...

    A cell is in the tube when it lies within ``radius`` of a point sampled every quarter
    cell along a segment (a segment's distance is then at most 1/8 cell closer).
    """
    count = 0
    for i in range(coarse.shape[0]):
        for j in range(coarse.shape[1]):
            for k in range(coarse.shape[2]):
                if coarse[i, j, k]:
                    count += 1
                    coarse[i, j, k] = count
    bs = 1 << shift
    fine = np.zeros((count + 1, bs, bs, bs), dtype=np.uint8)
    for p in _samples(polylines, starts, lo, 0.25):
        _stamp_cells(coarse, fine, p, radius + 0.125, shift)
    return fine


@njit(cache=True)
def _samples(polylines, starts, lo, spacing):
    """Return points every ``spacing`` cells (or closer) along the polylines, less ``lo``."""
    out = np.empty((0, 3))
    for fill in range(2):                    # (count, then write)
        at = 0
        for line in range(starts.shape[0] - 1):
            first, end = starts[line], starts[line + 1]
            for q in range(first, end):
                nxt = q + 1 if q + 1 < end else q
                a, b = polylines[q], polylines[nxt]
                length = math.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2
                                   + (b[2] - a[2]) ** 2)
                steps = int(math.ceil(length / spacing)) + 1
                for t in range(steps + 1):
                    if fill:
                        f = t / steps
                        for c in range(3):
                            out[at, c] = a[c] + (b[c] - a[c]) * f - lo[c]
                    at += 1
        if not fill:
            out = np.empty((at, 3))
    return out


@njit(cache=True)
def tube_mask(polylines, starts, lo, dims, radius, shift):
    """
    Return the blocks (uint8, 1: in the tube) within ``radius`` cells of the polylines.

    ``polylines`` holds the points (region-local grid coordinates, float) of every polyline
    one after the other, ``starts`` the index of each one's first point (and their end);
    block (i, j, k) covers the cells from ``lo`` + 2^shift (i, j, k), ``dims`` blocks along
    each axis.  A block is set when any cell of it may lie within ``radius`` of a segment:
    its centre within radius + the block's half diagonal of a point sampled every half block
    along it.
    """
    bs = 1 << shift
    mask = np.zeros((dims[0], dims[1], dims[2]), dtype=np.uint8)
    reach = radius + bs * math.sqrt(3.0) / 2.0 + bs / 4.0
    for p in _samples(polylines, starts, lo, bs / 2.0):
        _stamp(mask, p, reach, shift)
    return mask


def sight_line(route, segments_free) -> np.ndarray:
    """
    Return the corners of ``route`` (N, 3) [m] that a taut string through it keeps.

    From each corner, the farthest later point whose segment ``segments_free(p0, p1)`` (the
    world's batched check) passes, found by doubling then bisection: a few checks a corner.
    The tube's axis, not a path: a segment that the bisection skips over is never used.
    """
    route = np.asarray(route, dtype=float)
    n = len(route)
    out, i = [0], 0

    def free(j):
        return bool(segments_free(route[i:i + 1], route[j:j + 1])[0])

    while i < n - 1:
        good, step = i + 1, 1
        while good + step < n and free(good + step):
            good += step
            step *= 2
        bad = min(good + step, n)              # (n: past the end)
        while bad - good > 1:
            mid = (good + bad) // 2
            if free(mid):
                good = mid
            else:
                bad = mid
        out.append(good)
        i = good
    return route[out]


def build_tube(lines, shape, radius) -> tuple:
    """
    Return the ``(coarse, fine, shift, lo)`` of the tube of ``radius`` cells around ``lines``.

    ``lines``: polylines (each (N, 3), region-local grid coordinates) in a region of
    ``shape``.  ``coarse`` covers the box of the lines grown by the radius (cut to the
    region) in blocks of 2^shift cells (as small as :data:`MAX_BLOCKS` allows, at least
    2^FINE_SHIFT), 0 where the tube does not meet the block, else the block's entry of
    ``fine``: one byte a cell, 1 in the tube.  Point (i, j, k) is in the tube when
    ``fine[coarse[(i - lo[0]) >> shift, ...], (i - lo[0]) & (2^shift - 1), ...]`` is set.
    """
    lines = [np.asarray(x, dtype=np.float64).reshape(-1, 3) for x in lines if len(x)]
    pts = np.concatenate(lines) if lines else np.zeros((1, 3))
    shape = np.asarray(shape, dtype=np.int64)
    pad = int(math.ceil(radius)) + 1
    lo = np.clip(np.floor(pts.min(axis=0)).astype(np.int64) - pad, 0, shape - 1)
    hi = np.clip(np.ceil(pts.max(axis=0)).astype(np.int64) + pad, 0, shape - 1)
    shift = tube_shift(hi - lo + 1)
    dims = ((hi - lo) >> shift) + 1
    starts = np.cumsum([0] + [len(x) for x in lines]).astype(np.int64)
    coarse = tube_mask(pts, starts, lo, dims, float(radius), shift).astype(np.int32)
    fine = _fine_masks(pts, starts, lo, coarse, float(radius), shift)
    return coarse, fine, shift, lo


def in_tube(tube, cells) -> np.ndarray:
    """Return whether each region-local grid point of ``cells`` (N, 3) is in ``tube``."""
    coarse, fine, shift, lo = tube
    rel = np.asarray(cells, dtype=np.int64) - lo
    at = rel >> shift
    held = ((rel >= 0) & (at < coarse.shape)).all(axis=1)
    out = np.zeros(len(rel), dtype=bool)
    blk = coarse[tuple(at[held].T)]
    cell = rel[held] & ((1 << shift) - 1)
    out[np.flatnonzero(held)] = fine[blk, cell[:, 0], cell[:, 1], cell[:, 2]] == 1
    return out


def tube_budget(route_cells: float, radius: float) -> int:
    """
    Return the points a corridor may settle before the build cuts it to the tube.

    The points of a tube of ``radius`` cells around a route of ``route_cells`` cells (a
    cylinder and its two half balls), at least :data:`MIN_POINTS`.
    """
    r = float(radius)
    return max(int(math.pi * r * r * route_cells + 4.0 / 3.0 * math.pi * r ** 3), MIN_POINTS)
