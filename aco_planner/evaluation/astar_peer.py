"""
The peer a user would pick instead: a compiled 3D grid A* followed by a line-of-sight shortcut.

* A* on the 26-connected grid of the voxel centres with the MovingAI benchmark's rule (a move
  is allowed when every voxel of its bounding box is free: no corner cutting), move costs 1,
  sqrt(2), sqrt(3), the exact octile heuristic (consistent), ties broken towards the larger g
  (among keys equal to a relative ``heap.TIE``, as the planner's searches break them), a
  binary heap on flat arrays; the cost and state arrays span the whole map and are
  allocated once, then reused by every query (a stamp per query marks what is current).
* The greedy line-of-sight shortcut ("string pulling"): from the last kept vertex, the path
  goes straight on for as long as it sees the next vertex of the A* path, decided by the
  exact segment-against-voxel test of :mod:`aco_planner.core.collision.voxelgrid` (closed cubes:
  touching counts as contact), with the robot radius.

Both run in one compiled call per query, so a query costs what its search visits.
"""

import math

import numpy as np

from ..core.collision.voxelgrid import capsule_hits
from ..core.compiled import njit
from ..core.objective import LENGTHS, move_cost
from ..core.search.heap import heap_pop, heap_push, TIE
from ..core.smoothing.shortcut import shortcut_path, shortcut_path_voxels

OFFS = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                 if (i, j, k) != (0, 0, 0)], dtype=np.int64)


def _box_cells():
    """Per move, the voxels of its bounding box other than the start (relative offsets)."""
    ptr, cells = [0], []
    for off in OFFS:
        rng = [range(min(0, o), max(0, o) + 1) for o in off]
        for c in ((a, b, d) for a in rng[0] for b in rng[1] for d in rng[2]):
            if c != (0, 0, 0):
                cells.append(c)
        ptr.append(len(cells))
    return np.array(ptr, dtype=np.int64), np.array(cells, dtype=np.int64)


BOX_PTR, BOX_CELLS = _box_cells()
COST = np.linalg.norm(OFFS, axis=1)


@njit(cache=True)
def octile(i, j, k, gi, gj, gk):
    """Return the 26-connected free-space distance [cells] between two grid points."""
    a, b, c = abs(i - gi), abs(j - gj), abs(k - gk)
    if a < b:
        a, b = b, a
    if b < c:
        b, c = c, b
    if a < b:
        a, b = b, a
    return math.sqrt(3.0) * c + math.sqrt(2.0) * (b - c) + (a - b)


@njit(cache=True)
def _euclid(i, j, k, gi, gj, gk):
    return math.sqrt((i - gi) ** 2 + (j - gj) ** 2 + (k - gk) ** 2)


@njit(cache=True)
def _astar(free, work, offs, cost, box_ptr, box_cells, s, t, any_angle, sight, costs):
    """
    Return the A* path from flat index s to t on ``free`` (3D uint8), or an empty one.

    ``work``: the per-point arrays ``(g, parent, seen, closed)`` kept between searches and
    this search's ``stamp`` (a point's ``seen`` or ``closed`` entry equal to it is current).

    With ``any_angle``, Theta* (Nash et al. 2007, basic): a point reached from v takes v's
    parent as its own when that parent sees it (``sight`` = radius, voxel bitmap, its origin
    and size, the grid's origin and resolution: the exact segment test), with the
    Euclidean length and heuristic; ``cost`` is then in cells.  ``costs``: the planner's
    objective on this grid (:class:`~aco_planner.core.objective.Costs`; ``LENGTHS``: none),
    a move's cost :func:`~aco_planner.core.objective.move_cost` of its length.
    """
    g, parent, seen, closed, stamp = work
    nx, ny, nz = free.shape
    ti, tj, tk = t // (ny * nz), (t // nz) % ny, t % nz
    r, occ, vorigin, vsize, gorigin, res = sight
    cap = 1024
    hf = np.empty(cap)
    hg = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    size = 0
    g[s] = 0.0
    seen[s] = stamp
    parent[s] = -1
    si, sj, sk = s // (ny * nz), (s // nz) % ny, s % nz
    hf[0], hg[0], hv[0] = octile(si, sj, sk, ti, tj, tk), 0.0, s
    size = 1
    found = False
    while size > 0:
        gv, v = hg[0], hv[0]
        size = heap_pop(hf, hg, hv, size)
        if closed[v] == stamp or gv > g[v]:
            continue
        closed[v] = stamp
        if v == t:
            found = True
            break
        vi, vj, vk = v // (ny * nz), (v // nz) % ny, v % nz
        pv = parent[v]
        pi, pj, pk = pv // (ny * nz), (pv // nz) % ny, pv % nz
        for e in range(offs.shape[0]):
            a, b, c = vi + offs[e, 0], vj + offs[e, 1], vk + offs[e, 2]
            if a < 0 or a >= nx or b < 0 or b >= ny or c < 0 or c >= nz:
                continue
            ok = True
            for q in range(box_ptr[e], box_ptr[e + 1]):     # the benchmark's corner rule
                if not free[vi + box_cells[q, 0], vj + box_cells[q, 1], vk + box_cells[q, 2]]:
                    ok = False
                    break
            if not ok:
                continue
            w = (a * ny + b) * nz + c
            if closed[w] == stamp:
                continue
            nd = gv + move_cost(costs, v, w, cost[e])
            via = v
            if any_angle and pv >= 0 and not capsule_hits(
                    gorigin[0] + res * pi, gorigin[1] + res * pj, gorigin[2] + res * pk,
                    gorigin[0] + res * a, gorigin[1] + res * b, gorigin[2] + res * c,
                    r, occ, vorigin, vsize):
                nd = g[pv] + _euclid(a, b, c, pi, pj, pk)
                via = pv
            if seen[w] == stamp and not nd < g[w]:
                continue
            seen[w] = stamp
            g[w] = nd
            parent[w] = via
            key = (nd + _euclid(a, b, c, ti, tj, tk) if any_angle else
                   nd + octile(a, b, c, ti, tj, tk) - TIE * nd)
            hf, hg, hv, size = heap_push(hf, hg, hv, size, key, nd, w)
    if not found:
        return np.empty(0, dtype=np.int64)
    n = 1
    v = t
    while v != s:
        v = parent[v]
        n += 1
    out = np.empty(n, dtype=np.int64)
    v = t
    for i in range(n - 1, -1, -1):
        out[i] = v
        v = parent[v]
    return out


@njit(cache=True)
def sight_shortcut(pts, r, occ, origin, e):
    """Greedy line of sight: keep a vertex only where the straight segment stops seeing."""
    n = pts.shape[0]
    keep = np.zeros(n, dtype=np.bool_)
    keep[0] = True
    keep[n - 1] = True
    a = 0
    k = 1
    while k < n - 1:
        if capsule_hits(pts[a, 0], pts[a, 1], pts[a, 2], pts[k + 1, 0], pts[k + 1, 1],
                        pts[k + 1, 2], r, occ, origin, e):
            keep[k] = True
            a = k
        k += 1
    return pts[keep]


class AStarShortcut:
    """
    The peer on one voxel map: ``plan(start, goal)`` returns the A* path and its shortcut.

    ``spec`` is a world of unit voxels on the integer lattice (a MovingAI map, or any world
    whose voxel centres are grid points of its resolution); the arrays over the whole map are
    allocated here, once.
    """

    def __init__(self, spec, robot_radius=0.0):
        from ..core.collision.checker import CollisionWorld
        self.collision = CollisionWorld(spec, robot_radius=robot_radius)
        vox = self.collision.sole_voxel_grid()
        if vox is None:
            raise ValueError('the A* peer needs a world of voxels on one lattice')
        res = float(spec.resolution)
        self.origin = np.asarray(spec.bounds_min, float)
        self.dims = tuple(int(round((b - a) / res)) + 1
                          for a, b in zip(spec.bounds_min, spec.bounds_max))
        self.res = res
        self.free = self._free_points(vox, res)
        n = self.free.size
        self._g = np.empty(n)
        self._parent = np.empty(n, dtype=np.int32)
        self._seen = np.zeros(n, dtype=np.int32)
        self._closed = np.zeros(n, dtype=np.int32)
        self._stamp = 0
        self._vox = vox

    def _free_points(self, vox, res):
        """Return 1 where a grid point is free: its own voxel (the lattice is the grid's)."""
        shift = (self.origin - vox.origin) / vox.size
        if vox.size == res and np.allclose(shift, np.round(shift)) and \
                self.collision.radius == 0.0:
            free = np.ones(self.dims, dtype=np.uint8)
            lo = np.round(shift).astype(np.int64)
            a = np.maximum(lo, 0)
            b = np.minimum(lo + np.asarray(self.dims), np.asarray(vox.shape))
            src = vox.crop(a, b)
            o = a - lo
            free[o[0]:o[0] + src.shape[0], o[1]:o[1] + src.shape[1],
                 o[2]:o[2] + src.shape[2]] = 1 - src
            return free
        idx = np.indices(self.dims).reshape(3, -1).T
        occ = ~self.collision.points_free(self.origin + res * idx)
        free = np.ones(self.dims, dtype=np.uint8)
        free.reshape(-1)[occ] = 0
        return free

    def _flat(self, p):
        i = np.rint((np.asarray(p, float) - self.origin) / self.res).astype(np.int64)
        return int(np.ravel_multi_index(tuple(i), self.dims))

    def _search(self, start, goal, any_angle, costs=LENGTHS):
        """Return the grid points [m] of the A* (or Theta*) path, (N, 3); empty when none."""
        self._stamp += 1
        v = self._vox
        sight = (float(self.collision.radius), v.occ, np.asarray(v.origin, float),
                 float(v.size), self.origin, self.res)
        work = (self._g, self._parent, self._seen, self._closed, int(self._stamp))
        flat = _astar(self.free, work, OFFS, COST if any_angle else COST * self.res,
                      BOX_PTR, BOX_CELLS, self._flat(start), self._flat(goal), any_angle,
                      sight, costs)
        if len(flat) == 0:
            return np.zeros((0, 3))
        return self.origin + self.res * np.stack(np.unravel_index(flat, self.dims), axis=1)

    def plan(self, start, goal):
        """Return ``(grid_path, shortcut_path)`` [m] as (N, 3) arrays; both empty when none."""
        pts = self._search(start, goal, False)
        if len(pts) == 0:
            return pts, pts
        v = self._vox
        short = sight_shortcut(np.ascontiguousarray(pts), float(self.collision.radius),
                               v.occ, v.origin, v.size)
        return pts, short

    def plan_cost(self, start, goal, objective):
        """
        Return ``(grid_path, shortened)`` under the planner's ``objective``: the same-cost peer.

        The A* on the planner's edge cost (:meth:`Objective.costs
        <aco_planner.core.objective.Objective.costs>` of the same grid), then the planner's
        own cost-aware shortcut (no step raises the path's cost), as a Nav2 Smac user with a
        cost penalty would run.
        """
        pts = self._search(start, goal, False, objective.costs())
        if len(pts) == 0:
            return pts, pts
        r = float(self.collision.radius)
        short = shortcut_path(pts, lambda a, b: self._vox.segments_free(a, b, r),
                              1e-3 * self.res, cost=objective.segment_costs)
        return pts, short

    def any_angle(self, start, goal):
        """
        Return ``(theta_path, shortened)``: Theta*'s path and the planner's own shortcut of it.

        The any-angle reference of the benchmark: Theta* (:func:`_astar` with ``any_angle``)
        on the same grid and corner rule, then :func:`~aco_planner.core.smoothing.shortcut.
        shortcut_path_voxels` (greedy, corner cutting, greedy) with the robot radius, the
        simplifier every default plan of the ACO runs.
        """
        pts = self._search(start, goal, True)
        if len(pts) == 0:
            return pts, pts
        return pts, shortcut_path_voxels(pts, self._vox, self.collision.radius)


def path_length(path) -> float:
    """Return the length of a polyline [m]."""
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0
