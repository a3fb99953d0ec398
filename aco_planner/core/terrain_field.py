"""
A terrain's height mesh: vertex heights on a regular (x, y) lattice, and exact tests on it.

:class:`TerrainField` samples a :class:`~aco_planner.core.world.Terrain` on the collision
world's lattice; the collision world asks it for the highest vertex over a box and whether a
segment dips below the surface, without FCL (its FCL prisms are built in
:mod:`aco_planner.core.collision`).  The surface is lowered by ``TERRAIN_CONTACT_EPS`` so
that a point lying on the ground is free, as the world format requires.
"""

import numpy as np

from .prescreens import RangeMax2D
from .world import Terrain

TERRAIN_CONTACT_EPS = 1e-6  # [m] the ground is walkable: points on it are free


class TerrainField:
    """
    The height mesh of one terrain: vertex heights on a regular (x, y) lattice.

    Each lattice cell is split along its (i, j)-(i+1, j+1) diagonal; the surface is the
    linear interpolation of the vertex heights on each triangle.
    """

    def __init__(self, terrain: Terrain, xy_min, xy_max, spacing: float):
        self.spacing = float(spacing)
        self.origin = np.asarray(xy_min, dtype=float)
        n = np.ceil((np.asarray(xy_max, float) - self.origin) / spacing - 1e-9).astype(int)
        self.shape = (int(n[0]) + 1, int(n[1]) + 1)
        xs = self.origin[0] + spacing * np.arange(self.shape[0])
        ys = self.origin[1] + spacing * np.arange(self.shape[1])
        self.heights = terrain.height(xs[:, None], ys[None, :]) - TERRAIN_CONTACT_EPS
        self.max_height = float(self.heights.max())
        self._range_max = RangeMax2D(self.heights)

    def max_height_over(self, lo, hi):
        """
        Return the highest mesh vertex over each (x, y) box [lo, hi] (N, 2) [m].

        The mesh is linear between vertices, so no surface point in the box lies higher.
        """
        i0 = np.floor((lo[:, 0] - self.origin[0]) / self.spacing).astype(np.int64)
        j0 = np.floor((lo[:, 1] - self.origin[1]) / self.spacing).astype(np.int64)
        i1 = np.ceil((hi[:, 0] - self.origin[0]) / self.spacing).astype(np.int64)
        j1 = np.ceil((hi[:, 1] - self.origin[1]) / self.spacing).astype(np.int64)
        nu, nv = self.shape
        return self._range_max.query(np.clip(i0, 0, nu - 1), np.clip(i1, 0, nu - 1),
                                     np.clip(j0, 0, nv - 1), np.clip(j1, 0, nv - 1))

    def height_at(self, x, y):
        """Return the mesh height [m] at arrays x, y (points off the mesh: -inf)."""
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
        Return True where the segment p0-p1 (N, 3) dips below the surface (radius 0).

        Exact for the mesh: on each triangle both the segment's z and the surface are linear
        in the segment parameter t, so the minimum of z - h lies at an endpoint or where the
        segment's (x, y) projection crosses a lattice line (u or v integer) or a diagonal
        (u - v integer).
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
