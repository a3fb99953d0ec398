"""
A minimum turn radius: each corner of the final path becomes a circular arc (``min_turn_radius``).

Why arcs: a circular arc tangent to both legs of a corner is the tightest turn a vehicle of
that radius can make (Dubins' paths are made of such arcs and lines), its curvature is exactly
1/radius and no more, and its length and clearance are closed-form; a spline's curvature has
to be bounded by sampling, and a clothoid's continuity of curvature is a controller's
concern (Nav2's controllers and Fast-Planner's B-spline stage follow arcs and lines).

How a corner is rounded, :func:`round_corners`:

1. Corner P_i between the legs with unit directions u (in) and v (out) turns by
   phi = acos(u . v).  An arc of radius r tangent to both legs starts and ends
   t = r tan(phi / 2) from P_i; the two arcs of a leg share it in proportion to the
   lengths they want at the full radius, so that arcs never overlap (a leg too short for
   both gives each its share: a smaller radius).
2. A path pulled taut by the shortcut wraps round the obstacles at its corners, so that an
   arc inside the corner would cut into the obstacle the corner wraps.  The corner is
   therefore moved outward along its bisector by delta, in steps of the gap
   g = r (1 / cos(phi / 2) - 1) between the corner and the arc's midpoint (delta = g puts
   the arc through the old corner), and the arc is drawn on the moved corner: a turn of
   that radius round the obstacle, as a vehicle would make it.
3. Corners are taken in order along the path.  For each, the radii R, 0.7 R, 0.5 R, ..., 0
   are tried, each with the shifts 0, g/2, g, 1.5 g, 2 g, 3 g; the first whose stretch of the
   path (the arcs of the corner and of the two corners each side, which a move of the corner
   changes, and the legs between them) is collision-free with the robot radius, and, with a
   preferred clearance, comes no closer to the obstacles than that stretch did before or
   keeps the preferred clearance, is taken.  Radius 0 with no shift is the corner as it was:
   a corner that fits no arc stays a corner.
   Each arc is cut into equal chords no longer than ``spacing`` (the turning angle at a pose
   is then at most its spacing over the radius, to 1 % below a turn of 0.5 rad a chord),
   and the checks are of those chords: the path sent, not the ideal arc, whose chords lie
   inside it (towards the obstacle the corner wraps).
4. The whole path is checked again; a corner whose chords collide (a later corner's move can
   reach it) is set back to a corner with its neighbours, until the whole path is free.
   The input's corners are free, so this ends, at worst with the path as it came.
5. The path sent is then the same curve in equal steps of arc length between the corners
   left sharp (:func:`_uniform`), where that is free too: a pose's two neighbours are then
   equally far, also where a leg between two arcs is shorter than a step.  Where it is not,
   a leg far shorter than the chords beside it becomes one pose where that is free
   (:func:`_join_short`).

The result says the smallest radius achieved (``turn_radius_min``: 0 where a corner stayed
a corner, inf for a straight path).
"""

from dataclasses import dataclass
import math
import time

import numpy as np

from .dense import densify
from .shortcut import dedupe

# radius fractions tried at each corner, widest first (0: the corner kept)
SCALES = (1.0, 0.7, 0.5, 0.35, 0.25, 0.125, 0.0)
# the corner's outward shifts tried at each radius, in units of its gap g (module docstring)
SHIFTS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)
MAX_TURN = math.pi - 1e-3        # a U-turn is rounded as this turn (tan(phi / 2) stays finite)
STRAIGHT = 1e-6                  # [rad] a turn below this is no corner


@dataclass
class Rounded:
    """The rounded path (sampled), the smallest radius achieved [m], and the corners rounded."""

    path: np.ndarray
    radius_min: float
    corners: int = 0
    rounded: int = 0


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 1e-15)


class _Corners:
    """The rounded polygon: corners ``q`` (N, 3), each with its radius fraction (geometry)."""

    def __init__(self, q, radius, scale):
        self.q = q
        u = _unit(q[1:-1] - q[:-2])
        v = _unit(q[2:] - q[1:-1])
        cos = np.clip(np.einsum('ij,ij->i', u, v), -1.0, 1.0)
        self.phi = np.minimum(np.arccos(cos), MAX_TURN)
        half = np.tan(self.phi / 2.0)
        legs = np.linalg.norm(q[1:] - q[:-1], axis=1)
        want = np.concatenate([[0.0], radius * half, [0.0]])   # tangent lengths at full R
        with np.errstate(invalid='ignore', divide='ignore'):
            cap_in = np.nan_to_num(legs[:-1] * want[1:-1] / (want[:-2] + want[1:-1]))
            cap_out = np.nan_to_num(legs[1:] * want[1:-1] / (want[1:-1] + want[2:]))
        self.t = np.minimum(np.minimum(scale[1:-1] * radius * half, cap_in), cap_out)
        self.t[self.phi < STRAIGHT] = 0.0
        with np.errstate(invalid='ignore', divide='ignore'):
            self.r = np.where(self.phi >= STRAIGHT, self.t / half, np.inf)
        self.u, self.v = u, v
        self.n = _unit(v - cos[:, None] * u)          # towards the arc's centre
        self.t1 = q[1:-1] - u * self.t[:, None]
        self.t2 = q[1:-1] + v * self.t[:, None]

    def sharp(self, c) -> bool:
        """Return whether corner ``c`` (1..N-2) is a kink: a turn with no arc."""
        return self.phi[c - 1] >= STRAIGHT and self.t[c - 1] <= 1e-12

    def arc(self, c, alpha) -> np.ndarray:
        """Return the points of corner ``c``'s arc at the angles ``alpha`` (from its start)."""
        i = c - 1
        r = self.r[i]
        centre = self.t1[i] + r * self.n[i]
        a = np.asarray(alpha, dtype=float)[:, None]
        return centre - r * self.n[i] * np.cos(a) + r * self.u[i] * np.sin(a)

    def pieces(self, c0, c1):
        """
        Return the pieces from the end of corner ``c0``'s arc to the start of ``c1``'s.

        A piece is ('line', a, b, c), leading to corner c, or ('arc', c, length); corner 0
        and N-1 are the ends.
        """
        last = len(self.q) - 1
        at = self.q[0] if c0 == 0 else self.t2[c0 - 1]
        out = []
        for c in range(c0 + 1, c1):
            out.append(('line', at, self.t1[c - 1], c))
            if self.t[c - 1] > 1e-12:
                out.append(('arc', c, self.r[c - 1] * self.phi[c - 1]))
            at = self.t2[c - 1]
        out.append(('line', at, self.q[last] if c1 == last else self.t1[c1 - 1], c1))
        return out

    def chords(self, c0, c1, step):
        """
        Return the stretch ``c0``..``c1`` as a polyline and the corner of each of its chords.

        Each arc is cut into equal chords no longer than ``step`` (a line is one segment): the
        same chords whichever stretch holds the arc, so that a stretch checked is the path
        sent.  A chord's corner is the arc's; a line's, the corner it leads to.
        """
        pts, owner = [], []
        pieces = self.pieces(c0, c1)
        for piece in pieces:
            if piece[0] == 'line':
                pts.append(piece[1][None])
                owner.append([piece[3]])
            else:
                _, c, length = piece
                m = max(1, math.ceil(length / step - 1e-9))
                pts.append(self.arc(c, self.phi[c - 1] * np.arange(m) / m))
                owner.append([c] * m)
        pts.append(pieces[-1][2][None])
        pts, owner = np.vstack(pts), np.concatenate(owner).astype(np.int64)
        keep = np.linalg.norm(pts[1:] - pts[:-1], axis=1) > 1e-12   # (a leg used up)
        return np.vstack([pts[:1], pts[1:][keep]]), owner[keep]


def _uniform(corners: _Corners, spacing: float) -> np.ndarray:
    """
    Return the rounded path in equal steps of arc length no longer than ``spacing``.

    The steps restart at each corner left sharp (kept exactly) and at the ends, so that every
    pose between them is a spacing from its neighbours and turns by at most that over the
    radius, even where a leg between two arcs is shorter than a step.
    """
    last = len(corners.q) - 1
    breaks = [0] + [c for c in range(1, last) if corners.sharp(c)] + [last]
    out = [corners.q[:1]]
    for c0, c1 in zip(breaks[:-1], breaks[1:]):
        pieces = corners.pieces(c0, c1)
        lengths = np.array([np.linalg.norm(p[2] - p[1]) if p[0] == 'line' else p[2]
                            for p in pieces])
        ends = np.cumsum(lengths)
        steps = max(1, math.ceil(ends[-1] / spacing - 1e-9))
        at = np.arange(1, steps) * (ends[-1] / steps)
        which = np.minimum(np.searchsorted(ends, at), len(pieces) - 1)
        local = at - (ends - lengths)[which]
        run = np.empty((len(at), 3))
        for j, piece in enumerate(pieces):
            sel = which == j
            if not sel.any():
                continue
            if piece[0] == 'line':
                frac = local[sel] / max(lengths[j], 1e-300)
                run[sel] = piece[1] + (piece[2] - piece[1]) * frac[:, None]
            else:
                c = piece[1]
                run[sel] = corners.arc(c, np.minimum(local[sel] / corners.r[c - 1],
                                                     corners.phi[c - 1]))
        out += [run, pieces[-1][2][None]]
    return np.vstack(out)


def _crossing(p, i):
    """
    Return where the legs into corner ``i`` and out of corner ``i + 1`` (extended) meet.

    None when they do not: parallel, crossing behind either corner, or passing further apart
    than the leg between the corners is long (far from one plane); else the midpoint of their
    closest points.
    """
    a, d1 = p[i - 1], p[i] - p[i - 1]
    b, d2 = p[i + 2], p[i + 1] - p[i + 2]
    l1, l2 = np.linalg.norm(d1), np.linalg.norm(d2)
    if l1 < 1e-12 or l2 < 1e-12:
        return None
    d1, d2 = d1 / l1, d2 / l2
    w = a - b
    cross = float(d1 @ d2)
    den = 1.0 - cross * cross
    if den < 1e-9:
        return None
    s = (cross * float(d2 @ w) - float(d1 @ w)) / den
    t = (float(d2 @ w) - cross * float(d1 @ w)) / den
    x1, x2 = a + s * d1, b + t * d2
    if s <= l1 or t <= l2 or np.linalg.norm(x1 - x2) > np.linalg.norm(p[i + 1] - p[i]):
        return None
    return 0.5 * (x1 + x2)


def _merge_close(p, radius, segments_free, inside):
    """
    Return the polygon ``p`` with each two corners too close for their arcs made one.

    Two corners whose arcs at ``radius`` want more than the leg between them become the
    point where their outer legs meet (:func:`_crossing`), one wider turn, when the two new
    legs are free and inside the bounds: the sharp polygon stays a valid path.
    """
    changed = True
    while changed and len(p) > 3:
        changed = False
        geo = _Corners(p, radius, np.ones(len(p)))
        want = radius * np.tan(geo.phi / 2.0)
        legs = np.linalg.norm(p[1:] - p[:-1], axis=1)
        for i in range(1, len(p) - 2):
            if want[i - 1] + want[i] <= legs[i]:
                continue
            x = _crossing(p, i)
            if x is None or np.linalg.norm(x - p[i]) > 2.0 * (want[i - 1] + want[i]):
                continue
            a, b = np.array([p[i - 1], x]), np.array([x, p[i + 2]])
            if inside(b) and segments_free(a, b).all():
                p = np.vstack([p[:i], x[None], p[i + 2:]])
                changed = True
                break
    return p


def round_corners(path, radius: float, spacing: float, segments_free, distances=None,
                  clearance: float = 0.0, deadline: float = np.inf, bounds=None) -> Rounded:
    """
    Return ``path`` (N, 3) with its corners rounded to ``radius`` [m], sampled at ``spacing``.

    ``segments_free(p0, p1)`` is the world's check (the robot radius included);
    ``distances(points)`` [m] from the obstacles and ``clearance`` (robot radius plus the
    preferred clearance) honour a preferred clearance (module docstring, step 3).  Past
    ``deadline`` (``time.perf_counter()``) the corners not reached yet stay corners.
    ``bounds`` ((3,), (3,)) [m]: the box the path stays in.
    """
    p = dedupe(np.asarray(path, dtype=float).reshape(-1, 3))
    if len(p) < 3 or radius <= 0.0:
        return Rounded(p.copy(), math.inf)
    lo, hi = ((np.full(3, -np.inf), np.full(3, np.inf)) if bounds is None else
              (np.asarray(bounds[0], float) - 1e-9, np.asarray(bounds[1], float) + 1e-9))

    def inside(pts):
        return bool(np.all((pts >= lo) & (pts <= hi)))

    p = _merge_close(p, radius, segments_free, inside)
    n = len(p)
    scale = np.zeros(n)                                # every corner a corner to begin with
    shift = np.zeros(n)
    u = _unit(p[1:-1] - p[:-2])
    v = _unit(p[2:] - p[1:-1])
    out = np.zeros((n, 3))
    out[1:-1] = _unit(u - v)                           # each corner's outward bisector
    step = spacing if spacing > 0 else radius / 2.0

    def polygon():
        return _Corners(p + shift[:, None] * out, radius, scale)

    def stretch_ok(corners, c, floor):
        pts, _ = corners.chords(max(c - 3, 0), min(c + 3, n - 1), step)
        if not inside(pts) or not segments_free(pts[:-1], pts[1:]).all():
            return False, floor
        if distances is None or clearance <= 0.0:
            return True, floor
        near = float(np.min(distances(densify(pts, step / 2.0))))
        return near >= min(floor, clearance) - 1e-9, near

    base = polygon()
    corners = int(np.count_nonzero(base.phi >= STRAIGHT))
    for c in range(1, n - 1):
        if base.phi[c - 1] < STRAIGHT or time.perf_counter() > deadline:
            continue
        floor = np.inf
        if distances is not None and clearance > 0.0:
            window = base.chords(max(c - 3, 0), min(c + 3, n - 1), step)[0]
            floor = float(np.min(distances(densify(window, step / 2.0))))
        half = min(base.phi[c - 1], MAX_TURN) / 2.0
        for s in SCALES[:-1]:
            gap = s * radius * (1.0 / math.cos(half) - 1.0)
            done = False
            for f in SHIFTS:
                scale[c], shift[c] = s, f * gap
                trial = polygon()
                ok, _ = stretch_ok(trial, c, floor)
                if ok:
                    base, done = trial, True
                    break
            if done:
                break
        else:
            scale[c], shift[c] = 0.0, 0.0
            base = polygon()
    while True:                                        # step 4: the samples, checked
        pts, owner = base.chords(0, n - 1, step)
        bad = ~segments_free(pts[:-1], pts[1:]) | ~np.all((pts[1:] >= lo) & (pts[1:] <= hi), 1)
        if not bad.any():
            break
        hit = np.unique(np.concatenate([owner[bad] - 1, owner[bad], owner[bad] + 1]))
        hit = hit[(hit >= 1) & (hit <= n - 2)]
        if len(hit) == 0 or not np.any(scale[hit] > 0):
            hit = np.flatnonzero(scale > 0)            # unclaimed: set every corner back
            if len(hit) == 0:
                pts = p.copy()
                break
        scale[hit], shift[hit] = 0.0, 0.0
        base = polygon()
    if spacing > 0:                                    # equal steps, where they are free
        even = _uniform(base, spacing)
        if (np.all((even >= lo) & (even <= hi))
                and segments_free(even[:-1], even[1:]).all()):
            pts = even
        else:
            kept = [base.q[c] for c in range(1, n - 1) if base.sharp(c)]
            pts = _join_short(pts, kept, segments_free, inside)
    turns = base.phi >= STRAIGHT
    radius_min = float(np.min(base.r[turns])) if turns.any() else math.inf
    rounded = int(np.count_nonzero(turns & (base.t > 1e-12)))
    return Rounded(pts, radius_min, corners, rounded)


def _join_short(pts, kept, segments_free, inside, ratio=0.25):
    """
    Return ``pts`` with each segment far shorter than both its neighbours made one pose.

    A leg left between two arcs can be a few millimetres long: its two poses then each turn
    by half a chord's angle over that tiny spacing.  Such a segment (shorter than ``ratio``
    times both neighbours) becomes one pose: where the chords beside it meet when extended
    (:func:`_crossing`: outside the curve, away from what the arcs turn round), else its
    middle, where the two segments to it are free and inside the bounds; the ends and the
    corners ``kept`` sharp stay where they are.
    """
    pts = pts.copy()
    fixed = np.zeros(len(pts), dtype=bool)
    fixed[[0, -1]] = True
    for q in kept:
        fixed |= np.all(pts == q, axis=1)
    i = 1
    while i < len(pts) - 2:
        seg = np.linalg.norm(pts[i - 1:i + 3][1:] - pts[i - 1:i + 3][:-1], axis=1)
        if (not fixed[i] and not fixed[i + 1]
                and seg[1] < ratio * min(seg[0], seg[2])):
            joined = False
            for mid in (_crossing(pts, i), 0.5 * (pts[i] + pts[i + 1])):
                if mid is None:
                    continue
                a = np.array([pts[i - 1], mid])
                b = np.array([mid, pts[i + 2]])
                if inside(b) and segments_free(a, b).all():
                    pts = np.vstack([pts[:i], mid[None], pts[i + 2:]])
                    fixed = np.concatenate([fixed[:i], [False], fixed[i + 2:]])
                    joined = True
                    break
            if joined:
                continue
        i += 1
    return pts
