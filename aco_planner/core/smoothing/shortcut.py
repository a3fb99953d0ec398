"""
Line-of-sight path shortening: the simplifier every default plan runs on its final path.

:func:`shortcut_path` works in three steps, each move checked by the world's exact test:

1. greedy: from each kept vertex, the farthest vertex that it sees;
2. corner cutting, for up to ``passes`` passes over the path: at each inner vertex P, between
   the point kept before it (A) and the next vertex (B), P goes when A sees B; otherwise the
   largest t in (0, 1) (to 2^-``steps``: bisection in the compiled simplifier, two batches
   of candidates in :func:`shortcut_path`) for which P + t (A - P) sees P + t (B - P)
   replaces P by those two points, when that saves more than ``min_gain``.
   The segments A - P + t (A - P) and P + t (B - P) - B lie on the path's own, so only the
   new one is checked.  The passes stop after one that saved no more than ``min_gain``, and
   no pass makes the path longer than ``max_points`` vertices (each cut adds one);
3. the greedy step again, which drops the vertices the cuts made needless.

The cuts pull the path taut round the corners it bends at, the way a string pulled at both
ends lies, which a vertex-to-vertex shortcut cannot do (it keeps the grid's corners).
``segments_free(p0, p1)`` is the world's exact check, so the result is collision-free
whenever the input is.  :func:`shortcut_path_voxels` is the same simplifier as one compiled
call on a voxel bitmap (no Python work per segment), with ``PASSES`` passes where
:func:`shortcut_path`, which calls the world's check for every step, makes ``FCL_PASSES``.

Under an objective with terms (:mod:`aco_planner.core.objective`: a preferred clearance),
:func:`shortcut_path` takes its ``cost(p0, p1)``, the cost of segments: a straight segment
replaces a stretch of the path only if it costs no more than the stretch (the greedy step),
and a corner is cut only where the cut costs no more than the two pieces it replaces, so
that the shortcut does not pull the path back onto the wall it keeps away from.
"""

import time

import numpy as np

from ..collision.voxelgrid import capsule_hits_sat
from ..compiled import monotonic, njit

PASSES, STEPS = 30, 8          # corner cutting: most passes, bisection halvings per corner
# on worlds checked by FCL every corner costs two calls of the world's check (about a
# millisecond each with terrain or spheres); three passes gave the bench worlds nearly all of
# the thirty's gain (paper 26.320 against 26.306 m, spheres_wall 44.436 against 44.401,
# measured with the bisection, for a third of its calls)
FCL_PASSES = 3
# [m] clearance a shortcut on a voxel world keeps beyond the robot radius: its segments join
# points anywhere along the path, and FCL's answer (the tests' one-by-one reference) is
# unreliable within about 1e-4 m of a cube (a segment 6e-5 m from one was a collision to it)
SHORTCUT_MARGIN = 1e-3


def _steps(path) -> np.ndarray:
    """Return the length [m] of each segment of a polyline (N, 3)."""
    d = path[1:] - path[:-1]
    return np.sqrt(np.einsum('ij,ij->i', d, d))


def dedupe(path):
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = _steps(path) > 1e-12
    return path[keep]


def path_length(path) -> float:
    """Return the length [m] of a polyline (N, 3)."""
    path = np.asarray(path, dtype=float)
    return float(_steps(path).sum()) if len(path) > 1 else 0.0


def exact_check(collision):
    """
    Return the segment check a final path is held to: the world's, with the robot radius.

    On a world of voxels on one lattice it keeps ``SHORTCUT_MARGIN`` beyond the radius (FCL's
    reference is unsure that close to a cube).
    """
    vox = collision.sole_voxel_grid()
    if vox is None:
        return collision.segments_free
    return lambda a, b: vox.segments_free(a, b, collision.radius + SHORTCUT_MARGIN)


def shorten(path, collision, resolution: float, deadline=np.inf, objective=None):
    """
    Return ``path`` shortened by line of sight on the world ``collision`` checks.

    On a world of voxels on one lattice the whole simplifier is one compiled call
    (:func:`shortcut_path_voxels`), with the robot radius plus ``SHORTCUT_MARGIN``; on others
    :func:`shortcut_path` calls the world's batched check (FCL's, which the one-by-one
    reference agrees with) with the robot radius.  Corners are cut while a cut saves more
    than a thousandth of the grid ``resolution``.  Past ``deadline`` (a
    ``time.perf_counter()`` value) the simplifier stops where it is (the compiled one reads
    the clock every 64 tests of its greedy step, every 8 corners).  Under an ``objective``
    with terms (:class:`~aco_planner.core.objective.Objective`) no step raises the path's
    cost: the batched simplifier with its segment costs, on every world.
    """
    min_gain = 1e-3 * resolution
    vox = collision.sole_voxel_grid()
    if objective is not None and objective.weighted:
        return shortcut_path(path, exact_check(collision), min_gain, deadline=deadline,
                             cost=objective.segment_costs)
    if vox is not None:
        return shortcut_path_voxels(path, vox, collision.radius + SHORTCUT_MARGIN, min_gain,
                                    deadline=deadline)
    return shortcut_path(path, collision.segments_free, min_gain, deadline=deadline)


def shortcut_path(path, segments_free, min_gain=1e-3, passes=FCL_PASSES, steps=STEPS,
                  deadline=np.inf, cost=None):
    """
    Shorten a path by line-of-sight shortcuts, checked with ``segments_free``.

    The greedy step, corner cutting and the greedy step again (module docstring).
    ``segments_free(p0, p1)`` is the world's exact check with the robot radius, so the result
    is collision-free whenever the input is.  Once the clock (``time.perf_counter()``) passes
    ``deadline`` the path is returned as it stands, every step so far being checked.
    ``cost(p0, p1)``: the cost of segments (default their length); no step raises the
    path's cost, and ``min_gain`` is then in its units.
    """
    path = _greedy_shortcut(np.asarray(path, dtype=float), segments_free, deadline, cost=cost)
    max_points = 4 * len(path) + 16
    for _ in range(passes):
        if len(path) < 3 or time.perf_counter() > deadline:
            break
        path, gained = _cut_pass(path, segments_free, min_gain, steps, max_points, deadline,
                                 cost)
        if gained <= min_gain:
            break
    return _greedy_shortcut(dedupe(path), segments_free, deadline, cost=cost)


def _cut_pass(path, segments_free, min_gain, steps, max_points, deadline, cost=None):
    """
    One pass of corner cutting (module docstring); returns the path and what it saved.

    Each corner costs two calls of the world's check instead of a bisection's ``steps``:
    A-B with the cuts at t = k / 2^h (h = ceil(steps / 2), k = 1 .. 2^h - 1), then, after
    the largest t0 of those whose cut is free (0 if none), the cuts at t0 + j / 2^steps;
    the largest free t is taken (any free cut is a valid one: its other two segments lie on
    the path's own).
    """
    out = [path[0]]
    gained = 0.0
    n = len(path)
    h = (steps + 1) // 2
    coarse = np.arange(1, 2 ** h) / 2.0 ** h
    fine = np.arange(1, 2 ** (steps - h)) / 2.0 ** steps
    for i in range(1, n - 1):
        a, p, b = out[-1], path[i], path[i + 1]
        if time.perf_counter() > deadline:
            out.extend(path[i:-1])                 # the rest as it was
            break
        room = len(out) + (n - i) + 1 < max_points
        ts = np.concatenate([[1.0], coarse if room else coarse[:0]])
        ok = _cuts_ok(a, p, b, ts, segments_free, cost)
        if ok[0]:
            gained += _corner(a, p, b, 1.0, cost)
            continue                               # P is needless
        t = 0.0
        if room:
            free = np.flatnonzero(ok[1:])
            t = float(ts[1:][free[-1]]) if len(free) else 0.0
            if len(fine):
                tf = t + fine
                okf = _cuts_ok(a, p, b, tf, segments_free, cost)
                if okf.any():
                    t = float(tf[np.flatnonzero(okf)[-1]])
        gain = _corner(a, p, b, t, cost)
        if t > 0.0 and gain > min_gain:
            out.extend([p + t * (a - p), p + t * (b - p)])
            gained += gain
        else:
            out.append(p)
    out.append(path[-1])
    return dedupe(np.array(out)), gained


def _cuts_ok(a, p, b, ts, segments_free, cost):
    """Return, for each t, whether the cut P + t (A - P) -> P + t (B - P) is free, and cheap."""
    q0, q1 = p + ts[:, None] * (a - p), p + ts[:, None] * (b - p)
    whole = ts == 1.0
    q0[whole], q1[whole] = a, b                    # A-B itself, exactly
    ok = segments_free(q0, q1)
    if cost is not None and ok.any():
        # the cut replaces q0-P-q1: it must not cost more than those two pieces
        pp = np.broadcast_to(p, q0.shape)
        ok &= cost(q0, q1) <= cost(q0, pp) + cost(pp, q1) + 1e-12
    return ok


def _corner(a, p, b, t, cost=None):
    """Return what cutting the corner a-p-b at t saves [m, or the cost's units]."""
    q0, q1 = p + t * (a - p), p + t * (b - p)
    if cost is None:
        return t * (np.linalg.norm(a - p) + np.linalg.norm(b - p)) - np.linalg.norm(q1 - q0)
    q0, q1, pp = q0[None], q1[None], p[None]
    return float(cost(q0, pp)[0] + cost(pp, q1)[0] - cost(q0, q1)[0])


def _greedy_shortcut(path, segments_free, deadline=np.inf, chunk=16, cost=None):
    """
    Keep, from each kept vertex, the farthest vertex that it sees (until ``deadline``).

    The candidates are checked farthest first in batches of ``chunk``, the clock read
    between batches; the first batch with a visible vertex gives the farthest one.  With a
    ``cost``, a vertex counts as seen only when the straight segment to it costs no more
    than the path between them.
    """
    out = [path[0]]
    i, n = 0, len(path)
    cum = None
    if cost is not None and n > 1:
        cum = np.concatenate([[0.0], np.cumsum(cost(path[:-1], path[1:]))])
    while i < n - 1:
        j = i + 1
        for hi in range(n - 1, i + 1, -chunk):
            if time.perf_counter() > deadline:
                out.extend(path[i + 1:])           # the rest as it was
                return np.array(out)
            cand = np.arange(hi, max(hi - chunk, i + 1), -1)
            src = np.broadcast_to(path[i], (len(cand), 3))
            if cum is not None:
                ok = cost(src, path[cand]) <= cum[cand] - cum[i] + 1e-12
                if ok.any():
                    ok[ok] = segments_free(src[ok], path[cand][ok])
            else:
                ok = segments_free(src, path[cand])
            if ok.any():
                j = int(cand[np.argmax(ok)])
                break
        out.append(path[j])
        i = j
    return np.array(out)


def shortcut_path_voxels(path, vox, radius, min_gain=1e-3, passes=PASSES, steps=STEPS,
                         deadline=np.inf):
    """
    Return :func:`shortcut_path` of ``path`` on the voxel bitmap ``vox``, compiled.

    The clock is read every 64 segment tests of the greedy step and every 8 corners: past
    ``deadline`` the path is returned as it stands, every step so far being checked.
    """
    pts = np.ascontiguousarray(path, dtype=float)
    if len(pts) < 2:
        return pts
    return _shortcut_voxels(pts, float(radius), vox.occ, vox.origin, float(vox.size),
                            vox.summed(), float(min_gain), int(passes), int(steps),
                            float(deadline))


@njit(cache=True)
def _sees(a, b, r, occ, origin, e, sat):
    return not capsule_hits_sat(a[0], a[1], a[2], b[0], b[1], b[2], r, occ, origin, e, sat)


@njit(cache=True)
def _past(deadline):
    """Whether the clock is past ``deadline`` (read only for a finite one)."""
    return deadline < np.inf and monotonic() > deadline


@njit(cache=True)
def _greedy_voxels(path, r, occ, origin, e, sat, deadline):
    n = path.shape[0]
    keep = [0]
    i = 0
    tests = 0
    late = False
    while i < n - 1:
        j = i + 1
        if not late:
            for c in range(n - 1, i + 1, -1):
                tests += 1
                if (tests & 63) == 63 and _past(deadline):      # the clock every 64 tests
                    late = True                           # the rest as it is
                    break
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
def _norm(d):
    return np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])


@njit(cache=True)
def _shortcut_voxels(path, r, occ, origin, e, sat, min_gain, passes, steps, deadline):
    path = _greedy_voxels(path, r, occ, origin, e, sat, deadline)
    max_points = 4 * path.shape[0] + 16
    late = False
    for _ in range(passes):
        n = path.shape[0]
        if n < 3 or late:
            break
        out = np.empty((2 * n, 3))
        out[0] = path[0]
        m = 1
        gained = 0.0
        for i in range(1, n - 1):
            a, p, b = out[m - 1].copy(), path[i], path[i + 1]
            # the clock every 8 corners (at most 9 tests each)
            if late or ((i & 7) == 7 and _past(deadline)):
                late = True                               # the rest as it is
                out[m] = p
                m += 1
                continue
            if _sees(a, b, r, occ, origin, e, sat):
                gained += _norm(p - a) + _norm(b - p) - _norm(b - a)
                continue                                  # P is needless
            t = 0.0
            if m + (n - i) + 1 < max_points:
                lo, hi = 0.0, 1.0
                for _s in range(steps):
                    mid = 0.5 * (lo + hi)
                    if _sees(p + mid * (a - p), p + mid * (b - p), r, occ, origin, e, sat):
                        lo = mid
                    else:
                        hi = mid
                t = lo
            q0 = p + t * (a - p)
            q1 = p + t * (b - p)
            gain = t * (_norm(a - p) + _norm(b - p)) - _norm(q1 - q0)
            if t > 0.0 and gain > min_gain:
                out[m] = q0
                out[m + 1] = q1
                m += 2
                gained += gain
            else:
                out[m] = p
                m += 1
        out[m] = path[n - 1]
        m += 1
        path = _dedupe_c(out[:m].copy())
        if gained <= min_gain:
            break
    return _greedy_voxels(path, r, occ, origin, e, sat, deadline)


@njit(cache=True)
def _dedupe_c(path):
    n = path.shape[0]
    keep = np.ones(n, dtype=np.bool_)
    for t in range(1, n):
        d = path[t] - path[t - 1]
        keep[t] = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) > 1e-12
    return path[keep]
