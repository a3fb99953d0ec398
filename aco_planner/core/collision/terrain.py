"""
A terrain in the collision world: a raised height mesh that bounds it, and its exact test.

The world file describes a terrain by a function, h(x, y) = g(x, y) where the sum of Gaussian
peaks g reaches ``floor`` and 0 elsewhere (:class:`~aco_planner.core.world.spec.Terrain`).  A path
is free of it when it never goes below that function, between lattice points too.

:class:`TerrainField` holds two things on the collision world's (x, y) lattice:

* ``heights``, a piecewise-linear mesh (each lattice cell split along its (i, j)-(i+1, j+1)
  diagonal) that lies on or above h everywhere.  Each vertex is raised above g by the proven
  bound on the linear interpolation error of its cells (:func:`interpolation_raise`), and
  cells on which g stays under ``floor`` are flat at 0.  Whatever is above this mesh is
  above the terrain: it gives the exact pre-screens (the highest vertex over a box, a
  segment above the mesh) and, for a robot radius, the FCL prisms of
  :mod:`aco_planner.core.collision.checker`, so that a capsule clear of them is clear of the
  terrain.
* :meth:`TerrainField.segments_below_surface`, the test of a segment (radius 0) against h
  itself: a branch and bound on the segment parameter with the same curvature bound, which
  proves a segment above the surface or finds a point of it below.

Points lying on the ground (z = h) are free: a segment is below the terrain when some point
of it lies more than ``TERRAIN_CONTACT_EPS`` under h, and the mesh is lowered by as much.

The bound (docs/paper.md, "Terrain geometry"): a peak a·exp(-r²/(2σ²)) has Hessian
eigenvalues (a/σ²)·e^(-r²/(2σ²))·{r²/σ² - 1, -1}, so its most negative curvature is at least
-(a/σ²)·e^(-r²/(2σ²)), and g's is at least the sum over peaks.  On a triangle T with
circumradius R where g's curvature is at least -k, g ≤ I_T g + k R²/2 (I_T: the linear
interpolant of g at T's vertices); the lattice's right triangles of leg s have R² = s²/2.
"""

import math

import fcl
import numpy as np

from .prescreens import RangeMax2D
from ..compiled import njit
from ..world.spec import Terrain

TERRAIN_CONTACT_EPS = 1e-6   # [m] the ground is walkable: points on it (z = h) are free
TERRAIN_RAISE_TARGET = 0.05  # [m] largest raise of the mesh a robot radius is planned with
MAX_BISECTIONS = 40          # segments_below_surface: halvings before a piece counts as below
_MAX_LATTICE = 1024          # vertices per axis of a mesh refined for a robot radius


def _peaks(terrain: Terrain):
    c = np.array([p.center for p in terrain.peaks], dtype=float).reshape(-1, 2)
    a = np.array([p.height for p in terrain.peaks], dtype=float)
    s = np.array([p.sigma for p in terrain.peaks], dtype=float)
    return c, a, s


def peak_sum(terrain: Terrain, x, y):
    """Return g(x, y), the sum of the terrain's Gaussian peaks without its floor [m]."""
    c, a, s = _peaks(terrain)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    g = np.zeros(np.broadcast(x, y).shape)
    for k in range(len(a)):
        g = g + a[k] * np.exp(-((x - c[k, 0]) ** 2 + (y - c[k, 1]) ** 2) / (2.0 * s[k] ** 2))
    return g


def interpolation_raise(terrain: Terrain, spacing: float, xs, ys):
    """
    Return the bound on g - I g over each lattice cell (len(xs)-1, len(ys)-1) [m].

    k·R²/2 with k the concavity bound over the cell and R² = s²/2 for its triangles; the
    peaks are summed one at a time, so that the memory follows the cells, not cells × peaks.
    """
    c, a, s = _peaks(terrain)
    k = np.zeros((len(xs) - 1, len(ys) - 1))
    for n in range(len(a)):
        dx = np.maximum(np.maximum(xs[:-1] - c[n, 0], c[n, 0] - xs[1:]), 0.0)
        dy = np.maximum(np.maximum(ys[:-1] - c[n, 1], c[n, 1] - ys[1:]), 0.0)
        dist2 = dx[:, None] ** 2 + dy[None, :] ** 2
        k += a[n] / s[n] ** 2 * np.exp(-dist2 / (2.0 * s[n] ** 2))
    return k * spacing ** 2 / 4.0


def spacing_for_radius(terrain: Terrain, xy_min, xy_max, spacing: float,
                       target: float = TERRAIN_RAISE_TARGET) -> float:
    """
    Return a lattice spacing (``spacing`` / n) whose mesh is raised by at most ``target`` [m].

    A robot radius is checked against the raised mesh alone (FCL prisms), so its raise is
    margin the robot keeps beyond its radius; the lattice is refined until that margin is at
    most ``target``, up to ``_MAX_LATTICE`` vertices per axis.
    """
    extent = float(np.max(np.asarray(xy_max, float) - np.asarray(xy_min, float)))
    n = 1
    while True:
        s = spacing / n
        if extent / s + 1 > _MAX_LATTICE:
            return spacing / max(n - 1, 1)
        field = TerrainField(terrain, xy_min, xy_max, s)
        if field.max_raise <= target:
            return s
        n = max(n + 1, int(math.ceil(n * math.sqrt(field.max_raise / target))))


class TerrainField:
    """
    One terrain on a regular (x, y) lattice: the raised mesh above it, and its exact test.

    ``heights`` are the raised mesh's vertex heights (lowered by ``TERRAIN_CONTACT_EPS``),
    ``surface`` the terrain's own heights h at the vertices (for drawing) and ``max_raise``
    the largest bound added to a vertex [m].
    """

    def __init__(self, terrain: Terrain, xy_min, xy_max, spacing: float):
        self.terrain = terrain
        self.floor = float(terrain.floor)
        self.spacing = float(spacing)
        self.origin = np.asarray(xy_min, dtype=float)
        n = np.ceil((np.asarray(xy_max, float) - self.origin) / spacing - 1e-9).astype(int)
        self.shape = (int(n[0]) + 1, int(n[1]) + 1)
        xs = self.origin[0] + spacing * np.arange(self.shape[0])
        ys = self.origin[1] + spacing * np.arange(self.shape[1])
        g = peak_sum(terrain, xs[:, None], ys[None, :])
        self.surface = np.where(g < self.floor, 0.0, g)
        raise_ = interpolation_raise(terrain, self.spacing, xs, ys)
        corners = np.maximum(np.maximum(g[:-1, :-1], g[1:, :-1]),
                             np.maximum(g[:-1, 1:], g[1:, 1:]))
        # a cell where g's bound stays under the floor is flat ground (h = 0 on all of it)
        active = corners + raise_ >= self.floor
        need = np.where(active, raise_, -np.inf)
        up = np.full(self.shape, -np.inf)             # the largest raise of a vertex's cells
        for a in (0, 1):
            for b in (0, 1):
                sl = (slice(a, self.shape[0] - 1 + a), slice(b, self.shape[1] - 1 + b))
                up[sl] = np.maximum(up[sl], need)
        mesh = np.where(np.isfinite(up), g + np.where(np.isfinite(up), up, 0.0), self.surface)
        self.max_raise = float(np.max(np.where(np.isfinite(up), up, 0.0), initial=0.0))
        self.heights = mesh - TERRAIN_CONTACT_EPS
        self.max_height = float(self.heights.max())
        self._range_max = RangeMax2D(self.heights)
        self._c, self._a, self._s = _peaks(terrain)

    def surface_height(self, x, y):
        """Return the terrain's own height h(x, y) [m] (the world file's function)."""
        return self.terrain.height(x, y)

    def max_height_over(self, lo, hi):
        """
        Return the highest raised-mesh vertex over each (x, y) box [lo, hi] (N, 2) [m].

        The mesh is linear between vertices and lies above the terrain, so no terrain point
        in the box lies higher.
        """
        i0 = np.floor((lo[:, 0] - self.origin[0]) / self.spacing).astype(np.int64)
        j0 = np.floor((lo[:, 1] - self.origin[1]) / self.spacing).astype(np.int64)
        i1 = np.ceil((hi[:, 0] - self.origin[0]) / self.spacing).astype(np.int64)
        j1 = np.ceil((hi[:, 1] - self.origin[1]) / self.spacing).astype(np.int64)
        nu, nv = self.shape
        return self._range_max.query(np.clip(i0, 0, nu - 1), np.clip(i1, 0, nu - 1),
                                     np.clip(j0, 0, nv - 1), np.clip(j1, 0, nv - 1))

    def height_at(self, x, y):
        """Return the raised mesh's height [m] at arrays x, y (points off the mesh: -inf)."""
        u = (np.asarray(x, float) - self.origin[0]) / self.spacing
        v = (np.asarray(y, float) - self.origin[1]) / self.spacing
        nu, nv = self.shape[0] - 1, self.shape[1] - 1
        outside = (u < 0) | (v < 0) | (u > nu) | (v > nv)
        i = np.clip(np.floor(u).astype(np.int64), 0, nu - 1)
        j = np.clip(np.floor(v).astype(np.int64), 0, nv - 1)
        fu = np.clip(u - i, 0.0, 1.0)
        fv = np.clip(v - j, 0.0, 1.0)
        hh = self.heights
        h00, h10, h01, h11 = hh[i, j], hh[i + 1, j], hh[i, j + 1], hh[i + 1, j + 1]
        lower = h00 + fu * (h10 - h00) + fv * (h11 - h10)   # triangle (i,j),(i+1,j),(i+1,j+1)
        upper = h00 + fv * (h01 - h00) + fu * (h11 - h01)   # triangle (i,j),(i,j+1),(i+1,j+1)
        h = np.where(fu >= fv, lower, upper)
        return np.where(outside, -np.inf, h)

    def segments_below(self, p0, p1, chunk=200_000):
        """
        Return True where the segment p0-p1 (N, 3) dips below the raised mesh (radius 0).

        Exact for the mesh: on each triangle both the segment's z and the surface are linear
        in the segment parameter t, so the minimum of z - h lies at an endpoint or where the
        segment's (x, y) projection crosses a lattice line (u or v integer) or a diagonal
        (u - v integer).  A segment not below the mesh is above the terrain.
        """
        out = np.zeros(len(p0), dtype=bool)
        for s in range(0, len(p0), chunk):
            out[s:s + chunk] = self._below_chunk(p0[s:s + chunk], p1[s:s + chunk])
        return out

    def _below_chunk(self, p0, p1):
        u0 = (p0[:, 0] - self.origin[0]) / self.spacing
        v0 = (p0[:, 1] - self.origin[1]) / self.spacing
        u1 = (p1[:, 0] - self.origin[0]) / self.spacing
        v1 = (p1[:, 1] - self.origin[1]) / self.spacing
        ts = [np.zeros_like(u0), np.ones_like(u0)]
        for w0, w1 in ((u0, u1), (v0, v1), (u0 - v0, u1 - v1)):
            dw = w1 - w0
            lo = np.minimum(w0, w1)
            hi = np.maximum(w0, w1)
            kmax = int(np.ceil(np.max(hi - lo, initial=0.0))) + 1
            safe = np.where(dw == 0.0, 1.0, dw)
            base = np.floor(lo) + 1.0
            for k in range(kmax):
                n = base + k
                t = (n - w0) / safe
                ts.append(np.where((n < hi) & (dw != 0.0), t, 0.0))
        t = np.clip(np.stack(ts, axis=1), 0.0, 1.0)                 # (N, M)
        d = (p1 - p0)[:, None, :]
        pts = p0[:, None, :] + t[..., None] * d
        h = self.height_at(pts[..., 0], pts[..., 1])
        return np.any(pts[..., 2] < h, axis=1)

    def segments_below_surface(self, p0, p1, tol=TERRAIN_CONTACT_EPS):
        """
        Return True where a point of segment p0-p1 (N, 3) lies more than ``tol`` under h.

        Below h means z < 0, or g > max(z, floor) (where g reaches the floor the surface is
        g, elsewhere it is 0).  psi(t) = max(z(t), floor) - g(p(t)) is split where z crosses
        the floor; on each piece z is linear, so psi'' = -d·H d <= k |d|² with d the (x, y)
        extent of the segment and k the concavity bound over the piece.  A piece [ta, tb]
        then lies on or above its chord minus k |d|² (t - ta)(tb - t) / 2: proven when that
        parabola stays >= -tol, found below when psi < -tol at a point, else halved (at most
        ``MAX_BISECTIONS`` times; a piece still undecided then counts as below).  Compiled:
        one loop over the segments, a stack of pieces each.
        """
        p0 = np.ascontiguousarray(p0, dtype=np.float64).reshape(-1, 3)
        p1 = np.ascontiguousarray(p1, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(len(p0), dtype=np.bool_)
        _below_surface(p0, p1, self._c, self._a, self._s, self.floor, float(tol),
                       MAX_BISECTIONS, out)
        return out


@njit(cache=True, inline='always')
def _psi(x0, y0, z0, dx, dy, dz, t, c, a, s, floor):
    """max(z, floor) - g at parameter t of a segment: below the terrain iff < 0."""
    x, y, z = x0 + t * dx, y0 + t * dy, z0 + t * dz
    g = 0.0
    for k in range(len(a)):
        rx, ry = x - c[k, 0], y - c[k, 1]
        g += a[k] * math.exp(-(rx * rx + ry * ry) / (2.0 * s[k] * s[k]))
    return max(z, floor) - g


@njit(cache=True)
def _concavity(ax, ay, bx, by, c, a, s):
    """Return k: every curvature of g >= -k on the (x, y) segment a-b (the module's bound)."""
    ex, ey = bx - ax, by - ay
    len2 = ex * ex + ey * ey
    k_sum = 0.0
    for k in range(len(a)):
        rx, ry = c[k, 0] - ax, c[k, 1] - ay
        w = 0.0
        if len2 > 0.0:
            w = min(max((rx * ex + ry * ey) / len2, 0.0), 1.0)
        ox, oy = rx - w * ex, ry - w * ey
        k_sum += a[k] / (s[k] * s[k]) * math.exp(-(ox * ox + oy * oy) / (2.0 * s[k] * s[k]))
    return k_sum


@njit(cache=True)
def _below_surface(p0, p1, c, a, s, floor, tol, max_depth, out):
    stack_t = np.empty((2 * max_depth + 8, 2))
    stack_f = np.empty((2 * max_depth + 8, 2))
    stack_d = np.empty(2 * max_depth + 8, dtype=np.int64)
    for n in range(len(p0)):
        x0, y0, z0 = p0[n, 0], p0[n, 1], p0[n, 2]
        dx, dy, dz = p1[n, 0] - x0, p1[n, 1] - y0, p1[n, 2] - z0
        if min(z0, z0 + dz) < -tol:
            out[n] = True
            continue
        d2 = dx * dx + dy * dy
        top = 0
        tc = 1.0
        if (z0 - floor) * (z0 + dz - floor) < 0.0:        # split where z crosses the floor
            tc = (floor - z0) / dz
            stack_t[top, 0], stack_t[top, 1], stack_d[top] = tc, 1.0, 0
            top += 1
        stack_t[top, 0], stack_t[top, 1], stack_d[top] = 0.0, tc, 0
        top += 1
        for i in range(top):
            stack_f[i, 0] = _psi(x0, y0, z0, dx, dy, dz, stack_t[i, 0], c, a, s, floor)
            stack_f[i, 1] = _psi(x0, y0, z0, dx, dy, dz, stack_t[i, 1], c, a, s, floor)
        while top > 0:
            top -= 1
            ta, tb = stack_t[top, 0], stack_t[top, 1]
            fa, fb = stack_f[top, 0], stack_f[top, 1]
            depth = stack_d[top]
            if fa < -tol or fb < -tol or depth > max_depth:
                out[n] = True
                break
            length = tb - ta
            k = _concavity(x0 + ta * dx, y0 + ta * dy, x0 + tb * dx, y0 + tb * dy,
                           c, a, s) * d2
            slope = (fb - fa) / length if length > 0.0 else 0.0
            lean = 0.5 * k * length - slope        # q(tau) = fa - lean tau + k tau^2 / 2
            if 0.0 < lean < k * length:
                qmin = fa - lean * lean / (2.0 * k)
            else:
                qmin = min(fa, fb)
            if qmin >= -tol:
                continue                           # this piece is proven above the terrain
            tm = 0.5 * (ta + tb)
            fm = _psi(x0, y0, z0, dx, dy, dz, tm, c, a, s, floor)
            stack_t[top, 0], stack_t[top, 1] = ta, tm
            stack_f[top, 0], stack_f[top, 1], stack_d[top] = fa, fm, depth + 1
            stack_t[top + 1, 0], stack_t[top + 1, 1] = tm, tb
            stack_f[top + 1, 0], stack_f[top + 1, 1], stack_d[top + 1] = fm, fb, depth + 1
            top += 2


def terrain_prisms(field, z_low: float, z_cut: float):
    """Return FCL convex prisms from ``z_low`` up to each triangle of ``field`` above ``z_cut``."""
    out = []
    hh = field.heights
    s = field.spacing
    x0, y0 = field.origin
    faces = np.array([3, 0, 2, 1, 3, 3, 4, 5, 4, 0, 1, 4, 3, 4, 1, 2, 5, 4, 4, 2, 0, 3, 5])
    for i in range(field.shape[0] - 1):
        for j in range(field.shape[1] - 1):
            corners = {(0, 0): hh[i, j], (1, 0): hh[i + 1, j], (0, 1): hh[i, j + 1],
                       (1, 1): hh[i + 1, j + 1]}
            for tri in (((0, 0), (1, 0), (1, 1)), ((0, 0), (1, 1), (0, 1))):
                tops = [corners[c] for c in tri]
                if max(tops) <= z_cut:
                    continue
                xy = [(x0 + (i + a) * s, y0 + (j + b) * s) for a, b in tri]
                verts = np.array([[x, y, z_low] for x, y in xy]
                                 + [[x, y, h] for (x, y), h in zip(xy, tops)])
                out.append(fcl.CollisionObject(fcl.Convex(verts, 5, faces),
                                               fcl.Transform()))
    return out
