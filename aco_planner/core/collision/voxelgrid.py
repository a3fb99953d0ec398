"""
Exact batched collision of segments (and capsules) against voxel obstacles.

Voxel obstacles (``voxels`` in world files, ``occupied_cells`` clouds, ``.3dmap`` maps) are
closed axis-aligned cubes whose centres lie on a lattice ``origin + k * size``.  They are
stored as an occupancy bitmap over that lattice, and a segment is decided by the cells it can
touch, as OctoMap's ``computeRayKeys`` does, in one compiled loop over all segments:

* the segment is cut into pieces no longer than one cell, so that each piece's box, grown by
  the robot radius, covers a handful of cells (the pieces' capsules cover the segment's);
* every occupied cell in a piece's box is tested exactly against the whole segment: for a
  zero radius, the closed slab test (the segment meets the closed cube); with a radius
  ``r``, the squared distance from the segment to the cube, the minimum of a convex
  piecewise quadratic in the segment parameter, minimised on each of its pieces, compared
  with ``r**2``.

Touching counts as a collision, as FCL reports it.  The answers equal one-by-one
``fcl.collide`` of a capsule and the cubes up to contacts of zero measure
(``test/core/collision/test_voxelgrid.py``).  The loops are compiled by numba when it is
installed (it is in ``requirements.txt``); without it the same functions run as Python,
slowly but correctly.
"""

import math
import threading

import numpy as np

from .. import blocks
from ..blocks import (box_empty, brick_occupancy, bricks_of, dense_crop, is_bricks, occ_at,
                      occ_dims, occupied_cells)
from ..compiled import njit

LATTICE_TOL = 1e-4   # centres within this fraction of a cell of the lattice lie on it
#                      (float32 clouds are a few 1e-7 of a cell off)
MAX_BRICKS = 1 << 31                 # (the brick table's int32 rows)
NO_SAT = np.zeros((0, 0, 0), dtype=np.int32)  # capsule_hits_sat: no table
SAT_FROM_CELLS = 32  # the summed-volume table is read first for moves of more cells


class VoxelGrid:
    """
    Occupancy bitmap of cubic voxels of edge ``size`` on the lattice ``origin + k * size``.

    ``occ`` is a dense uint8 array over the lattice box, or for a box of more than
    ``blocks.DENSE_MAX_CELLS`` cells a brick occupancy (:func:`~aco_planner.core.blocks.
    brick_occupancy`): the same answers, with memory that follows the occupied bricks.

    Parameters
    ----------
    centers : ndarray (N, 3)
        Voxel centres [m], on one lattice.
    size : float
        Edge [m].

    Examples
    --------
    >>> g = VoxelGrid.from_centers(np.array([[1.0, 0.0, 0.0]]), 1.0)
    >>> g.segments_free(np.array([[0.0, 0.0, 0.0], [0.0, 2.0, 0.0]]),
    ...                 np.array([[2.0, 0.0, 0.0], [2.0, 2.0, 0.0]]), 0.0).tolist()
    [False, True]

    """

    def __init__(self, occ, origin, size: float):
        self.occ = occ if is_bricks(occ) else np.ascontiguousarray(occ, dtype=np.uint8)
        self.origin = np.asarray(origin, dtype=float)
        self.size = float(size)
        self._sat = None

    @classmethod
    def from_centers(cls, centers, size: float) -> 'VoxelGrid':
        """Build the bitmap; raise ValueError when the centres are not on one lattice."""
        size = float(size)
        if len(np.asarray(centers).reshape(-1, 3)) == 0:
            return cls(np.zeros((1, 1, 1), np.uint8), np.zeros(3), size)
        idx, origin, shape = lattice_cells(centers, size)
        if math.prod(int(s) for s in shape) > blocks.dense_max_cells():
            if bricks_of(shape) > MAX_BRICKS:
                raise ValueError(f'voxel bitmap of {tuple(shape)} cells is too large')
            return cls(brick_occupancy(idx, shape), origin, size)
        occ = np.zeros(tuple(int(s) for s in shape), dtype=np.uint8)
        occ[idx[:, 0], idx[:, 1], idx[:, 2]] = 1
        return cls(occ, origin, size)

    @property
    def shape(self) -> tuple:
        """Return the lattice box's cells along each axis."""
        return tuple(int(v) for v in occ_dims(self.occ))

    @property
    def bricked(self) -> bool:
        """Return whether the occupancy is kept as bricks (a large box)."""
        return is_bricks(self.occ)

    @property
    def count(self) -> int:
        """Return the number of occupied cells."""
        if self.bricked:
            return int(self.occ[2][-1, -1, -1])
        return int(self.occ.sum())

    def cells(self) -> np.ndarray:
        """Return the lattice indices (N, 3) of the occupied cells."""
        return occupied_cells(self.occ)

    def crop(self, lo, hi) -> np.ndarray:
        """Return the cells [lo, hi) (lattice indices, clipped) as a dense uint8 array."""
        return dense_crop(self.occ, lo, hi)

    @property
    def nbytes(self) -> int:
        """Return the bytes [B] of the occupancy and its summed table."""
        if self.bricked:
            return sum(a.nbytes for a in self.occ)
        return self.occ.nbytes + (0 if self._sat is None else self._sat.nbytes)

    def pairs_free(self, points, src, dst, radius: float, out=None) -> np.ndarray:
        """Return whether each segment points[src[i]]-points[dst[i]] is free (and ``out``)."""
        points = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
        if out is None:
            out = np.ones(len(src), dtype=np.bool_)
        if len(src):
            _pairs_free(points, np.ascontiguousarray(src, dtype=np.int64),
                        np.ascontiguousarray(dst, dtype=np.int64), float(radius), self.occ,
                        self.origin, self.size, out)
        return out

    def stencils(self, point, spacing: float, offsets, radius: float):
        """
        Return the cells that each grid move touches, for a grid aligned with the lattice.

        For a grid of ``spacing`` (a whole multiple m of the voxel size) through ``point``,
        every grid point lies at the same place relative to its lattice cell, so the cells
        that the capsule of a move ``offsets[k]`` (in grid cells) touches are the same cells
        relative to the start's cell.  Returns ``(ptr, cells, boxes, base, m, sat)``: move k
        touches the cells ``base + m * grid_index + cells[ptr[k]:ptr[k + 1]]``, all inside
        the box ``boxes[k]`` (lo, hi); ``sat`` is the bitmap's summed-volume table; or None
        when the grid is not aligned.  A move is free iff none of its cells is occupied.
        The cells are kept per voxel size, grid phase, spacing and radius, for all bitmaps.
        """
        ratio = float(spacing) / self.size
        m = int(round(ratio))
        if m < 1 or abs(ratio - m) > 1e-9 * max(ratio, 1.0):
            return None
        point = np.asarray(point, dtype=float)
        rel = (point - self.origin) / self.size
        base = np.floor(rel + 1e-6).astype(np.int64)
        offsets = np.asarray(offsets, dtype=np.int64).reshape(-1, 3)
        # the cells relative to the start's depend only on where a grid point lies in its
        # cell: computed on a lattice through the origin, and kept for every bitmap (a
        # changed scan of the same lattice reuses them)
        phase = tuple(np.round(np.clip(rel - base, 0.0, None), 6).tolist())
        got = _stencil_cells(self.size, phase, float(spacing), float(radius), offsets)
        return got[0], got[1], got[2], base, m, self.summed()

    def summed(self) -> np.ndarray:
        """
        Return the summed-volume table of the bitmap, shape (nx + 1, ny + 1, nz + 1).

        A brick occupancy has its bricks' table instead: this returns ``NO_SAT``.
        """
        if self._sat is None:
            self._sat = NO_SAT if self.bricked else _summed(self.occ)
        return self._sat

    def segments_free(self, p0, p1, radius: float) -> np.ndarray:
        """Return, per segment p0[i]-p1[i] [m], whether its capsule of ``radius`` is free."""
        p0 = np.ascontiguousarray(p0, dtype=float).reshape(-1, 3)
        p1 = np.ascontiguousarray(p1, dtype=float).reshape(-1, 3)
        out = np.ones(len(p0), dtype=np.bool_)
        if len(p0):
            _segments_free(p0, p1, float(radius), self.occ, self.origin, self.size, out)
        return out

    def point_free(self, x: float, y: float, z: float, radius: float) -> bool:
        """Return whether the ball of ``radius`` at (x, y, z) [m] is free (one point)."""
        return _point_free(float(x), float(y), float(z), float(radius), self.occ, self.origin,
                           self.size)


def lattice_cells(centers, size: float):
    """
    Return ``(idx, origin, shape)`` of voxel centres on one lattice of cells ``size``.

    ``idx`` (N, 3) the cells in a box of ``shape`` cells whose cell (0, 0, 0) is centred at
    ``origin`` [m], a free cell of margin on each side; ValueError when the centres are not
    on one lattice (or there are none).
    """
    c = np.asarray(centers, dtype=float).reshape(-1, 3)
    if len(c) == 0:
        raise ValueError('no voxel centres')
    phase = c[0] - size * np.round(c[0] / size)
    k = (c - phase) / size
    ki = np.round(k)
    if np.max(np.abs(k - ki)) > LATTICE_TOL:
        raise ValueError('voxel centres are not on one lattice')
    ki = ki.astype(np.int64)
    lo = ki.min(axis=0) - 1
    return ki - lo, phase + size * lo, ki.max(axis=0) - lo + 2


@njit(cache=True)
def _segment_box_dist2(ax, ay, az, dx, dy, dz, cx, cy, cz, h):
    """Squared distance from the segment a + t d, t in [0, 1], to the cube (c, half edge h)."""
    # breakpoints of the piecewise-quadratic distance: where a coordinate crosses a face plane
    ts = np.empty(8)
    n = 0
    ts[n] = 0.0
    n += 1
    ts[n] = 1.0
    n += 1
    a = (ax, ay, az)
    d = (dx, dy, dz)
    c = (cx, cy, cz)
    for i in range(3):
        if d[i] != 0.0:
            for s in (-h, h):
                t = (c[i] + s - a[i]) / d[i]
                if 0.0 < t < 1.0:
                    ts[n] = t
                    n += 1
    ts[:n].sort()
    best = math.inf
    for j in range(n - 1):
        t0, t1 = ts[j], ts[j + 1]
        tm = 0.5 * (t0 + t1)
        # on (t0, t1) each axis is below, inside or above the cube: g_i = alpha + beta t
        sab, sbb = 0.0, 0.0
        alphas = np.zeros(3)
        betas = np.zeros(3)
        for i in range(3):
            x = a[i] + tm * d[i]
            if x < c[i] - h:
                alphas[i] = c[i] - h - a[i]
                betas[i] = -d[i]
            elif x > c[i] + h:
                alphas[i] = a[i] - c[i] - h
                betas[i] = d[i]
            sab += alphas[i] * betas[i]
            sbb += betas[i] * betas[i]
        t = tm
        if sbb > 0.0:
            t = min(max(-sab / sbb, t0), t1)
        f = 0.0
        for i in range(3):
            x = a[i] + t * d[i]
            g = max(c[i] - h - x, x - c[i] - h, 0.0)
            f += g * g
        if f < best:
            best = f
    return best


@njit(cache=True)
def _segment_meets_box(ax, ay, az, dx, dy, dz, lx, ly, lz, hx, hy, hz):
    """Whether the segment a + t d, t in [0, 1], meets the closed box [l, h] (slab test)."""
    t0, t1 = 0.0, 1.0
    a = (ax, ay, az)
    d = (dx, dy, dz)
    lo = (lx, ly, lz)
    hi = (hx, hy, hz)
    for i in range(3):
        if d[i] == 0.0:
            if a[i] < lo[i] or a[i] > hi[i]:
                return False
        else:
            u = (lo[i] - a[i]) / d[i]
            v = (hi[i] - a[i]) / d[i]
            if u > v:
                u, v = v, u
            if u > t0:
                t0 = u
            if v < t1:
                t1 = v
            if t0 > t1:
                return False
    return True


@njit(cache=True)
def capsule_hits(ax, ay, az, fx, fy, fz, r, occ, origin, e):
    """Whether the capsule of radius r along a-f meets an occupied cell of ``occ``."""
    return capsule_hits_sat(ax, ay, az, fx, fy, fz, r, occ, origin, e, NO_SAT)


@njit(cache=True)
def capsule_hits_sat(ax, ay, az, fx, fy, fz, r, occ, origin, e, sat):
    """
    :func:`capsule_hits`, skipping the pieces whose box of cells ``sat`` shows empty.

    ``sat`` is the bitmap's summed-volume table (:meth:`VoxelGrid.summed`), or ``NO_SAT``;
    it is read for pieces whose box holds more than ``SAT_FROM_CELLS`` cells (a robot radius
    of several cells), where eight reads replace hundreds.
    """
    nx, ny, nz = occ_dims(occ)
    use_sat = sat.shape[0] == nx + 1 or is_bricks(occ)
    h = 0.5 * e
    r2 = r * r
    dx, dy, dz = fx - ax, fy - ay, fz - az
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    pieces = max(1, int(math.ceil(length / e)))
    for q in range(pieces):
        u0 = q / pieces
        u1 = (q + 1) / pieces
        bx, by, bz = ax + u0 * dx, ay + u0 * dy, az + u0 * dz
        ex, ey, ez = ax + u1 * dx, ay + u1 * dy, az + u1 * dz
        # lattice cells whose closed cube meets the piece's box grown by r
        i0 = max(int(math.ceil((min(bx, ex) - r - origin[0]) / e - 0.5)), 0)
        i1 = min(int(math.floor((max(bx, ex) + r - origin[0]) / e + 0.5)), nx - 1)
        j0 = max(int(math.ceil((min(by, ey) - r - origin[1]) / e - 0.5)), 0)
        j1 = min(int(math.floor((max(by, ey) + r - origin[1]) / e + 0.5)), ny - 1)
        k0 = max(int(math.ceil((min(bz, ez) - r - origin[2]) / e - 0.5)), 0)
        k1 = min(int(math.floor((max(bz, ez) + r - origin[2]) / e + 0.5)), nz - 1)
        if i1 < i0 or j1 < j0 or k1 < k0:
            continue
        if use_sat and (i1 - i0 + 1) * (j1 - j0 + 1) * (k1 - k0 + 1) > SAT_FROM_CELLS:
            if box_empty(occ, sat, i0, j0, k0, i1 + 1, j1 + 1, k1 + 1):
                continue
        for i in range(i0, i1 + 1):
            cx = origin[0] + i * e
            for j in range(j0, j1 + 1):
                cy = origin[1] + j * e
                for k in range(k0, k1 + 1):
                    if occ_at(occ, i, j, k) == 0:
                        continue
                    cz = origin[2] + k * e
                    # the whole segment against the cell: the pieces only enumerate the
                    # cells, so no rounding of piece ends enters the test
                    if r == 0.0:
                        if _segment_meets_box(ax, ay, az, dx, dy, dz, cx - h, cy - h,
                                              cz - h, cx + h, cy + h, cz + h):
                            return True
                    elif _segment_box_dist2(ax, ay, az, dx, dy, dz, cx, cy, cz, h) <= r2:
                        return True
    return False


@njit(cache=True)
def _segments_free(p0, p1, r, occ, origin, e, out):
    for s in range(p0.shape[0]):
        if out[s]:
            out[s] = not capsule_hits(p0[s, 0], p0[s, 1], p0[s, 2], p1[s, 0], p1[s, 1],
                                      p1[s, 2], r, occ, origin, e)


@njit(cache=True)
def _point_free(x, y, z, r, occ, origin, e):
    return not capsule_hits(x, y, z, x, y, z, r, occ, origin, e)


@njit(cache=True)
def _pairs_free(points, src, dst, r, occ, origin, e, out):
    for s in range(src.shape[0]):
        if out[s]:
            a, b = src[s], dst[s]
            out[s] = not capsule_hits(points[a, 0], points[a, 1], points[a, 2], points[b, 0],
                                      points[b, 1], points[b, 2], r, occ, origin, e)


_STENCILS = {}
_STENCILS_LOCK = threading.Lock()


def _stencil_cells(size, phase, spacing, radius, offsets):
    """
    Return ``(ptr, cells, boxes)`` of :meth:`VoxelGrid.stencils`, kept per geometry.

    The moves start at ``phase`` (in cells) inside cell 0 of a lattice of cells ``size``
    through the origin; the cells touched depend on nothing else.
    """
    key = (float(size), phase, spacing, radius, offsets.tobytes())
    with _STENCILS_LOCK:
        got = _STENCILS.get(key)
    if got is not None:
        return got
    origin = np.zeros(3)
    ref = size * np.asarray(phase, dtype=float)
    ptr, cells, boxes = [0], [], []
    for off in offsets:
        end = ref + spacing * off
        lo = np.minimum(ref, end) - radius
        hi = np.maximum(ref, end) + radius
        c0 = np.ceil(lo / size - 0.5 - 1e-9).astype(np.int64)
        c1 = np.floor(hi / size + 0.5 + 1e-9).astype(np.int64)
        touched = _cells_touched(ref, end, radius, origin, size, c0, c1)
        cells.append(touched)
        ptr.append(ptr[-1] + len(touched))
        boxes.append(np.concatenate([touched.min(axis=0), touched.max(axis=0)])
                     if len(touched) else np.array([1, 1, 1, 0, 0, 0]))
    got = (np.array(ptr, dtype=np.int64), np.vstack(cells).astype(np.int64),
           np.array(boxes, dtype=np.int64))
    with _STENCILS_LOCK:
        if len(_STENCILS) >= 32:
            _STENCILS.pop(next(iter(_STENCILS)))
        _STENCILS[key] = got
    return got


@njit(cache=True)
def _summed(occ):
    """Return the summed-volume table of ``occ``, shape (nx + 1, ny + 1, nz + 1), int32."""
    nx, ny, nz = occ.shape
    sat = np.zeros((nx + 1, ny + 1, nz + 1), dtype=np.int32)
    for i in range(1, nx + 1):
        for j in range(1, ny + 1):
            run = 0
            for k in range(1, nz + 1):
                run += occ[i - 1, j - 1, k - 1]
                sat[i, j, k] = run + sat[i - 1, j, k] + sat[i, j - 1, k] - sat[i - 1, j - 1, k]
    return sat


@njit(cache=True)
def _cells_touched(a, f, r, origin, e, c0, c1):
    """Return the lattice cells in c0..c1 whose closed cube the capsule a-f of radius r meets."""
    h = 0.5 * e
    out = []
    d0, d1, d2 = f[0] - a[0], f[1] - a[1], f[2] - a[2]
    for i in range(c0[0], c1[0] + 1):
        cx = origin[0] + i * e
        for j in range(c0[1], c1[1] + 1):
            cy = origin[1] + j * e
            for k in range(c0[2], c1[2] + 1):
                cz = origin[2] + k * e
                if r == 0.0:
                    hit = _segment_meets_box(a[0], a[1], a[2], d0, d1, d2, cx - h, cy - h,
                                             cz - h, cx + h, cy + h, cz + h)
                else:
                    hit = _segment_box_dist2(a[0], a[1], a[2], d0, d1, d2, cx, cy, cz,
                                             h) <= r * r
                if hit:
                    out.append((i, j, k))
    res = np.empty((len(out), 3), dtype=np.int64)
    for n in range(len(out)):
        res[n, 0], res[n, 1], res[n, 2] = out[n]
    return res
