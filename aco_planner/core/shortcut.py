"""
Line-of-sight path shortening: the simplifier every default plan runs on its final path.

:func:`shortcut_path` first keeps, from each kept vertex, the farthest vertex that it sees;
then, for up to ``rounds`` rounds, it draws ``tries`` pairs of points anywhere along the path
(as OMPL's path simplifier does) and the pair that saves most and sees each other replaces
the stretch between them; the rounds stop after ``patience`` rounds in a row that found
nothing; then the first pass again drops the vertices those rounds made needless.
``segments_free(p0, p1)`` is the world's exact check, so the result is collision-free
whenever the input is.  :func:`shortcut_path_voxels` is the same simplifier as one compiled
call on a voxel bitmap (no Python work per segment), its random numbers from numba's
generator seeded by ``seed``.
"""

import time

import numpy as np

from .voxelgrid import _capsule_hits_sat, njit


def _dedupe(path):
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12
    return path[keep]


def path_length(path) -> float:
    """Return the length [m] of a polyline (N, 3)."""
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0


def shortcut_path(path, segments_free, rng=None, rounds=60, tries=32, patience=10,
                  deadline=np.inf):
    """
    Shorten a path by line-of-sight shortcuts, checked with ``segments_free``.

    First greedily from each kept vertex to the farthest visible one; then, for ``rounds``
    rounds, ``tries`` random pairs of points anywhere along the path (as OMPL's path
    simplifier does): the pair that saves most and sees each other replaces the stretch
    between them; then the greedy pass again, which drops the vertices those rounds made
    needless.  The rounds stop early after ``patience`` rounds in a row that found nothing.
    ``segments_free(p0, p1)`` is the world's exact check with the robot radius, so the result
    is collision-free whenever the input is.  Once the clock (``time.perf_counter()``) passes
    ``deadline`` the path is returned as it stands, every step so far being checked.
    """
    path = _greedy_shortcut(path, segments_free, deadline)
    rng = rng or np.random.default_rng(0)
    idle = 0
    for _ in range(rounds):
        if idle >= patience or time.perf_counter() > deadline:
            break
        idle += 1
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        arc = np.r_[0.0, np.cumsum(seg)]
        if len(path) < 3 or arc[-1] <= 0:
            break
        s = np.sort(rng.uniform(0, arc[-1], (tries, 2)), axis=1)
        idx = np.clip(np.searchsorted(arc, s, side='right') - 1, 0, len(seg) - 1)
        frac = (s - arc[idx]) / np.where(seg[idx] > 0, seg[idx], 1.0)
        pts = path[idx] + frac[..., None] * (path[idx + 1] - path[idx])
        gain = (s[:, 1] - s[:, 0]) - np.linalg.norm(pts[:, 1] - pts[:, 0], axis=1)
        keep = (gain > 1e-9) & (idx[:, 1] > idx[:, 0])
        if not keep.any():
            continue
        cand = np.flatnonzero(keep)
        ok = segments_free(pts[cand, 0], pts[cand, 1])
        if not ok.any():
            continue
        best = cand[ok][np.argmax(gain[cand[ok]])]
        idle = 0
        a, b = idx[best]
        path = np.vstack([path[:a + 1], pts[best], path[b + 1:]])
    return _greedy_shortcut(_dedupe(path), segments_free, deadline)


def _greedy_shortcut(path, segments_free, deadline=np.inf, chunk=16):
    """
    Keep, from each kept vertex, the farthest vertex that it sees (until ``deadline``).

    The candidates are checked farthest first in batches of ``chunk``, the clock read
    between batches; the first batch with a visible vertex gives the farthest one.
    """
    out = [path[0]]
    i, n = 0, len(path)
    while i < n - 1:
        j = i + 1
        for hi in range(n - 1, i + 1, -chunk):
            if time.perf_counter() > deadline:
                out.extend(path[i + 1:])           # the rest as it was
                return np.array(out)
            cand = np.arange(hi, max(hi - chunk, i + 1), -1)
            ok = segments_free(np.broadcast_to(path[i], (len(cand), 3)), path[cand])
            if ok.any():
                j = int(cand[np.argmax(ok)])
                break
        out.append(path[j])
        i = j
    return np.array(out)


def shortcut_path_voxels(path, vox, radius, seed=0, rounds=60, tries=32, patience=10):
    """Return :func:`shortcut_path` of ``path`` on the voxel bitmap ``vox``, compiled."""
    pts = np.ascontiguousarray(path, dtype=float)
    if len(pts) < 2:
        return pts
    return _shortcut_voxels(pts, float(radius), vox.occ, vox.origin, float(vox.size),
                            vox.summed(), int(seed), rounds, tries, patience)


@njit(cache=True)
def _sees(a, b, r, occ, origin, e, sat):
    return not _capsule_hits_sat(a[0], a[1], a[2], b[0], b[1], b[2], r, occ, origin, e, sat)


@njit(cache=True)
def _greedy_voxels(path, r, occ, origin, e, sat):
    n = path.shape[0]
    keep = [0]
    i = 0
    while i < n - 1:
        j = i + 1
        for c in range(n - 1, i + 1, -1):
            if _sees(path[i], path[c], r, occ, origin, e, sat):
                j = c
                break
        keep.append(j)
        i = j
    out = np.empty((len(keep), 3))
    for t in range(len(keep)):
        out[t] = path[keep[t]]
    return out


@njit(cache=True)
def _shortcut_voxels(path, r, occ, origin, e, sat, seed, rounds, tries, patience):
    np.random.seed(seed)
    path = _greedy_voxels(path, r, occ, origin, e, sat)
    idle = 0
    for _ in range(rounds):
        if idle >= patience or path.shape[0] < 3:
            break
        idle += 1
        n = path.shape[0]
        arc = np.zeros(n)
        for t in range(1, n):
            d = path[t] - path[t - 1]
            arc[t] = arc[t - 1] + np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        total = arc[n - 1]
        if total <= 0.0:
            break
        # the round's pairs first (the same draws as one by one), then their visibility in
        # decreasing gain: the first pair that sees is the best one that does
        gains = np.zeros(tries)
        ends = np.zeros((tries, 2, 3))
        at = np.zeros((tries, 2), dtype=np.int64)
        for t in range(tries):
            s0, s1 = np.random.random() * total, np.random.random() * total
            if s0 > s1:
                s0, s1 = s1, s0
            i0 = min(max(np.searchsorted(arc, s0, side='right') - 1, 0), n - 2)
            i1 = min(max(np.searchsorted(arc, s1, side='right') - 1, 0), n - 2)
            if i1 <= i0:
                continue
            seg0, seg1 = arc[i0 + 1] - arc[i0], arc[i1 + 1] - arc[i1]
            f0 = (s0 - arc[i0]) / seg0 if seg0 > 0 else 0.0
            f1 = (s1 - arc[i1]) / seg1 if seg1 > 0 else 0.0
            ends[t, 0] = path[i0] + f0 * (path[i0 + 1] - path[i0])
            ends[t, 1] = path[i1] + f1 * (path[i1 + 1] - path[i1])
            d = ends[t, 1] - ends[t, 0]
            gains[t] = (s1 - s0) - np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            at[t, 0], at[t, 1] = i0, i1
        best = -1
        for t in np.argsort(-gains, kind='mergesort'):
            if not gains[t] > 1e-9:
                break
            if _sees(ends[t, 0], ends[t, 1], r, occ, origin, e, sat):
                best = t
                break
        if best < 0:
            continue
        idle = 0
        bi0, bi1 = at[best, 0], at[best, 1]
        bp0, bp1 = ends[best, 0], ends[best, 1]
        out = np.empty((bi0 + 1 + 2 + (n - bi1 - 1), 3))
        out[:bi0 + 1] = path[:bi0 + 1]
        out[bi0 + 1] = bp0
        out[bi0 + 2] = bp1
        out[bi0 + 3:] = path[bi1 + 1:]
        path = _dedupe_c(out)
    return _greedy_voxels(path, r, occ, origin, e, sat)


@njit(cache=True)
def _dedupe_c(path):
    n = path.shape[0]
    keep = np.ones(n, dtype=np.bool_)
    for t in range(1, n):
        d = path[t] - path[t - 1]
        keep[t] = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) > 1e-12
    return path[keep]
