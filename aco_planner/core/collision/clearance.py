"""
Distance from the obstacles: the preferred clearance's penalty on the grid, and a path's clearance.

With a preferred ``clearance`` c beyond the robot radius r, a point at distance d from the
nearest obstacle surface carries the penalty

    pen(d) = min(1, (r + c - d) / c) ** 2   for d < r + c,   0 beyond,

1 at the robot radius (and closer), falling to 0 at r + c.  The objective's clearance term
(:mod:`aco_planner.core.objective`) makes a move of length L between grid points a and b cost
L (1 + w (pen(a) + pen(b)) / 2), w the ``clearance_weight``: a stretch that runs at the
robot radius costs (1 + w) times its length, so the planner takes a detour of up to w times
such a stretch to keep c from the obstacles, and goes closer only where the map leaves no
room.  :func:`penalty_field` is pen on every point of the world grid,
exact where it is not 0: each obstacle writes the grid points within r + c of it (voxels and
terrain samples by a compiled pass, primitives by their own distance functions), so its cost
follows the obstacles' surface, not the map's volume.  :class:`ClearanceReport` measures a
path's exact distance from the obstacles (``min_clearance``, ``share_within_clearance``).
"""

import math
import threading
import time

import numpy as np

from ..compiled import njit
from ..world.obstacles import families

# the terrain is sampled at this share of the grid spacing (and at most TERRAIN_SAMPLE_MAX)
# for its distance: within that spacing of the exact distance to its surface
TERRAIN_SAMPLE_SHARE = 0.25
TERRAIN_SAMPLE_MAX = 0.1
# penalty_field writes each cell's or sample's window of grid points (a few ns a point) unless
# that costs more than the exact distance of every grid point by the k-d trees (about this
# many window points' time a grid point): a wide clearance on a fine map stays bounded
DISTANCE_QUERY_COST = 10000.0
SEGMENT_STEP_SHARE = 0.25         # a path's clearance: a sample every quarter of a grid step


def penalty(d, radius: float, clearance: float):
    """Return pen(d) of distances ``d`` [m] from the obstacles' surfaces (module docstring)."""
    d = np.asarray(d, dtype=float)
    if clearance <= 0:
        return (d < radius).astype(float)
    v = np.clip((radius + clearance - d) / clearance, 0.0, 1.0)
    return v * v


def penalty_field(collision, grid, clearance: float, report=None) -> np.ndarray:
    """
    Return pen on every point of ``grid`` (float32, the grid's shape; 0 beyond r + c).

    Voxel obstacles on a lattice and the terrain's surface samples are written by a compiled
    pass over the grid points within r + c of each; boxes, spheres and cylinders by their
    exact distance over the grid points of their bounding box grown by r + c.  When those
    windows would hold more points than ``DISTANCE_QUERY_COST`` times the grid (a clearance
    wide for the map's cells), every grid point's exact distance is taken from the k-d trees
    of :class:`ClearanceReport` instead (``report``, the world's, when given): the same field,
    in time that follows the grid.
    """
    r, c = float(collision.radius), float(clearance)
    pen = np.zeros(grid.shape, dtype=np.float32)
    if c <= 0:
        return pen
    band = r + c
    origin = np.asarray(grid.origin, dtype=float)
    shape = np.asarray(grid.shape, dtype=np.int64)
    res = float(grid.resolution)
    if _window_work(collision, grid, band) > DISTANCE_QUERY_COST * grid.size:
        return _penalty_by_distances(report or ClearanceReport(collision, grid), r, c)
    for vox in collision.voxel_grids:
        idx = vox.cells()
        centres = vox.origin + vox.size * idx
        _raster_boxes(centres, 0.5 * vox.size, origin, res, shape, r, c, pen)
    fam = families(collision.spec.obstacles)
    for obs in fam.surfaces:
        _terrain_penalty(obs, grid, r, c, pen)
    for obs in _loose_cells(collision, fam):
        _raster_boxes(obs.centres(), 0.5 * obs.size, origin, res, shape, r, c, pen)
    for obs in fam.solids:
        lo, hi = obs.bounds()
        sub = _sub_grid(grid, lo - band, hi + band)
        if sub is None:
            continue
        sl, pts = sub
        d = obs.distance(pts.reshape(-1, 3)).reshape(pts.shape[:3])
        np.maximum(pen[sl], penalty(d, r, c).astype(np.float32), out=pen[sl])
    return pen


def _loose_cells(collision, fam):
    """Return the cells obstacles that no voxel bitmap of ``collision`` holds."""
    return [o for o in fam.cells if not any(o is v for v in collision.lattice_voxels)]


def _window_work(collision, grid, band) -> float:
    """Return how many grid points the raster passes would visit (cells and samples)."""
    window = float(np.prod(np.minimum(2.0 * band / grid.resolution + 2.0, grid.shape)))
    boxes = sum(vox.count for vox in collision.voxel_grids)
    spacing = _terrain_spacing(grid)
    extent = np.asarray(grid.shape[:2], float) * grid.resolution + 2.0 * band
    fam = families(collision.spec.obstacles)
    boxes += len(fam.surfaces) * float(np.prod(extent / spacing + 1.0))
    boxes += sum(len(o.centers) for o in _loose_cells(collision, fam))
    return boxes * window


def _penalty_by_distances(report, r, c, chunk=200_000) -> np.ndarray:
    """Return the field from every grid point's exact distance (a :class:`ClearanceReport`)."""
    grid = report.grid
    pts = grid.all_points().reshape(-1, 3)
    pen = np.empty(len(pts), dtype=np.float32)
    for a in range(0, len(pts), chunk):
        pen[a:a + chunk] = penalty(report.distances(pts[a:a + chunk]), r, c)
    return pen.reshape(grid.shape)


def _sub_grid(grid, lo, hi):
    """Return (slices, points) of the grid points in the box lo..hi, or None when none."""
    a = np.maximum(np.ceil((lo - grid.origin) / grid.resolution - 1e-9), 0).astype(int)
    b = np.minimum(np.floor((hi - grid.origin) / grid.resolution + 1e-9),
                   np.asarray(grid.shape) - 1).astype(int)
    if np.any(b < a):
        return None
    sl = tuple(slice(int(a[i]), int(b[i]) + 1) for i in range(3))
    axes = [grid.origin[i] + grid.resolution * np.arange(a[i], b[i] + 1) for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1)
    return sl, pts


def _terrain_spacing(grid) -> float:
    return min(TERRAIN_SAMPLE_SHARE * grid.resolution, TERRAIN_SAMPLE_MAX)


def _terrain_penalty(terrain, grid, r, c, pen):
    """Write the penalty of a terrain: its surface samples, and 1 under the surface."""
    band = r + c
    lo = np.asarray(grid.origin, float)[:2] - band
    hi = np.asarray(grid.point(np.asarray(grid.shape) - 1), float)[:2] + band
    samples = terrain.samples(lo, hi, _terrain_spacing(grid))
    _raster_boxes(samples, 0.0, np.asarray(grid.origin, float),
                  float(grid.resolution), np.asarray(grid.shape, np.int64), r, c, pen)
    pts = grid.all_points()
    under = pts[..., 2] <= terrain.height(pts[..., 0], pts[..., 1])
    pen[under] = 1.0


@njit(cache=True)
def _raster_boxes(centres, half, origin, res, shape, r, c, pen):
    """Write max(pen, pen(d)) at every grid point within r + c of an axis-aligned cube."""
    band = r + c
    for n in range(centres.shape[0]):
        lo = np.empty(3, dtype=np.int64)
        hi = np.empty(3, dtype=np.int64)
        for a in range(3):
            lo[a] = max(int(math.ceil((centres[n, a] - half - band - origin[a]) / res)), 0)
            hi[a] = min(int(math.floor((centres[n, a] + half + band - origin[a]) / res)),
                        shape[a] - 1)
        for i in range(lo[0], hi[0] + 1):
            dx = max(abs(origin[0] + res * i - centres[n, 0]) - half, 0.0)
            for j in range(lo[1], hi[1] + 1):
                dy = max(abs(origin[1] + res * j - centres[n, 1]) - half, 0.0)
                for k in range(lo[2], hi[2] + 1):
                    dz = max(abs(origin[2] + res * k - centres[n, 2]) - half, 0.0)
                    d = math.sqrt(dx * dx + dy * dy + dz * dz)
                    if d < band:
                        v = min((band - d) / c, 1.0)
                        v = v * v
                        if v > pen[i, j, k]:
                            pen[i, j, k] = v


class ClearanceReport:
    """
    A world's exact distance from its obstacles' surfaces, for the clearance of paths.

    Voxels by the nearest cubes of a k-d tree of their centres (the exact distance to each
    cube among the candidates that can be nearest), primitives by their own distance
    functions, a terrain by the nearest of its surface samples (within the samples'
    spacing of the exact distance; 0 under the surface).  Built on first use, kept with the
    planner's world.
    """

    def __init__(self, collision, grid):
        self.collision, self.grid = collision, grid
        self._lock = threading.Lock()
        self._parts = None

    def prepare(self):
        """Build the k-d trees now (a world builder's thread), not on the first path's report."""
        with self._lock:
            if self._parts is None:
                self._parts = self._build()

    def _build(self):
        from scipy.spatial import cKDTree
        parts = []
        for vox in self.collision.voxel_grids:
            centres = vox.origin + vox.size * vox.cells()
            if len(centres):
                parts.append(('cubes', cKDTree(centres), centres, 0.5 * vox.size))
        fam = families(self.collision.spec.obstacles)
        for obs in fam.surfaces:
            band = 4.0 * self.grid.resolution
            lo = np.asarray(self.grid.origin, float)[:2] - band
            hi = np.asarray(self.grid.point(np.asarray(self.grid.shape) - 1))[:2] + band
            samples = obs.samples(lo, hi, _terrain_spacing(self.grid))
            parts.append(('terrain', cKDTree(samples), obs))
        for obs in _loose_cells(self.collision, fam):
            centres = obs.centres()
            if len(centres):
                parts.append(('cubes', cKDTree(centres), centres, 0.5 * obs.size))
        parts.extend(('solid', obs) for obs in fam.solids)
        return parts

    def distances(self, points, upto=None) -> np.ndarray:
        """
        Return the distance [m] of each point (N, 3) from the nearest obstacle (inf: none).

        With ``upto`` [m], exact where it is at most ``upto`` or the smallest of all, and
        elsewhere a lower bound above ``upto``: the voxels' exact distances then only near
        the points that can matter (:func:`_cube_distances`).
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        self.prepare()
        out = np.full(len(pts), np.inf)
        for part in self._parts:
            if part[0] == 'solid':
                d = part[1].distance(pts)
            elif part[0] == 'terrain':
                d, _ = part[1].query(pts)
                h = part[2].height(pts[:, 0], pts[:, 1])
                d = np.where(pts[:, 2] <= h, 0.0, d)
            else:
                d = _cube_distances(part[1], part[2], part[3], pts, upto=upto)
            np.minimum(out, d, out=out)
        return out

    def path(self, path, radius: float, clearance: float):
        """
        Return ``(min_clearance, share_within)`` of a path [m, 0-1].

        The distance from the obstacles' surfaces at a sample every quarter of a grid step
        (and the vertices); ``share_within`` is the share of the path's length whose samples
        are closer than ``radius + clearance``.
        """
        path = np.asarray(path, dtype=float).reshape(-1, 3)
        if len(path) == 0:
            return float('nan'), float('nan')
        if len(path) == 1:
            d = self.distances(path)
            return float(d[0]), 0.0
        seg = np.diff(path, axis=0)
        lengths = np.linalg.norm(seg, axis=1)
        step = SEGMENT_STEP_SHARE * self.grid.resolution
        pieces = np.maximum(np.ceil(lengths / step).astype(np.int64), 1)
        owner = np.repeat(np.arange(len(seg)), pieces)
        first = np.repeat(np.cumsum(pieces) - pieces, pieces)
        t = (np.arange(len(owner)) - first + 0.5) / pieces[owner]
        mids = path[owner] + t[:, None] * seg[owner]
        # (exact where a sample may be within the clearance or the closest of all)
        d_mid = self.distances(mids, upto=radius + clearance)
        d_min = min(float(d_mid.min()), float(self.distances(path, upto=0.0).min()))
        total = float(lengths.sum())
        if total <= 0:
            return d_min, 0.0
        close = (lengths[owner] / pieces[owner])[d_mid < radius + clearance].sum()
        return d_min, float(close / total)


def _cube_distances(tree, centres, half, pts, k=27, upto=None):
    """
    Exact distance from points to the nearest of axis-aligned cubes (half edge ``half``).

    With ``upto``: exact only at the points whose nearest centre (one query of the tree,
    bounded by ``reach``: a far point's query ends early) lies within ``cut`` + half sqrt(3),
    ``cut`` the larger of ``upto`` and the smallest upper bound (that centre's distance -
    half: its cube holds the ball of radius half); elsewhere that centre's distance (or
    ``reach``) - half sqrt(3), a lower bound above ``cut`` (the cube lies in the ball of
    radius half sqrt(3)).  So every distance at most ``upto``, and the smallest, is exact.
    """
    if upto is not None and len(pts) and len(centres):
        diag = half * math.sqrt(3.0)
        reach = float(upto) + 2.0 * diag
        dc, _ = tree.query(pts, k=1, distance_upper_bound=reach)
        cut = max(float(upto), float(dc.min()) - half)
        if cut + diag >= reach:           # every point far: the nearest one is needed
            dc, _ = tree.query(pts, k=1)
            reach = np.inf
        low = np.where(np.isinf(dc), reach, dc) - diag
        near = low <= cut
        low[near] = _cube_distances(tree, centres, half, pts[near], k)
        return low
    k = min(k, len(centres))
    dc, idx = tree.query(pts, k=k)
    dc, idx = dc.reshape(len(pts), k), idx.reshape(len(pts), k)
    gap = np.maximum(np.abs(pts[:, None, :] - centres[idx]) - half, 0.0)
    d = np.sqrt((gap * gap).sum(axis=2)).min(axis=1)
    # the nearest cube's centre lies within d + half sqrt(3) of a point, and d <= dc - half:
    # the k nearest centres hold it unless the k-th is still within dc_min + half (sqrt3 - 1)
    short = (k < len(centres)) & (dc[:, -1] <= dc[:, 0] + half * (math.sqrt(3.0) - 1.0))
    for p in np.flatnonzero(short):
        cand = tree.query_ball_point(pts[p], dc[p, 0] + half * (math.sqrt(3.0) - 1.0))
        g = np.maximum(np.abs(pts[p] - centres[cand]) - half, 0.0)
        d[p] = min(d[p], float(np.sqrt((g * g).sum(axis=1)).min()))
    return d


class WorldClearance:
    """
    A loaded world's clearance: its penalty field per preferred clearance, its report.

    ``penalty(c)`` computes the field once per clearance (the last few kept) and
    ``report`` measures paths.
    """

    KEPT = 2

    def __init__(self, collision, grid):
        self.collision, self.grid = collision, grid
        self.report = ClearanceReport(collision, grid)
        self._fields = {}
        self._lock = threading.Lock()

    def penalty(self, clearance: float) -> np.ndarray:
        """Return the penalty field of ``clearance`` [m] (computed on first use)."""
        key = round(float(clearance), 12)
        with self._lock:
            got = self._fields.get(key)
        if got is None:
            got = penalty_field(self.collision, self.grid, key, self.report)
            with self._lock:
                self._fields[key] = got
                while len(self._fields) > self.KEPT:
                    self._fields.pop(next(iter(self._fields)))
        return got

    def fill(self, res, cfg, objective=None):
        """
        Fill a plan result's clearance figures (a path's); return it.

        ``min_clearance`` [m] from the obstacles' surfaces and ``share_within_clearance`` of
        the path's length closer than robot_radius + ``cfg.clearance``; under an
        ``objective`` with terms, ``cost``, the path's cost along it
        (:meth:`~aco_planner.core.objective.Objective.path_cost`).  A result that has them
        already is left alone.
        """
        if not res.ok or np.isfinite(res.min_clearance):
            return res
        t1 = time.perf_counter()
        res.min_clearance, res.share_within_clearance = self.report.path(
            res.path, self.collision.radius, cfg.clearance)
        if objective is not None and objective.weighted:
            res.cost = objective.path_cost(res.path)
        res.phase_times_s['report'] = time.perf_counter() - t1
        return res
