"""
The geodesic layering: Allowed sets that admit every route, beside the paper's planes.

The paper's planes Pi_i are the level sets of one coordinate, so its ants can only follow
routes that are monotone along that axis.  Its algorithm needs no more than a potential that
every step decreases; this module takes the geodesic distance to the goal over the free grid:

* phi(P): the length of the shortest 26-connected route from P to the goal over grid edges
  that pass the collision check (a compiled Dijkstra over the region's free grid);
* Allowed(P): the grid points Q within ``max_lateral_step`` cells of P along every axis (the
  window of the planes, now a cube) with a collision-free segment P-Q and phi(Q) < phi(P).

An ant at P therefore always moves strictly closer to the goal: every walk ends at the goal
(P's next point on its shortest route is always Allowed), no ant dies in a dead end, and
every shortest grid route is a possible walk, while the window keeps any-angle moves (a step
of (2, 1, 0) cells).  The graph is a DAG ordered by phi; its exact shortest path is a
dynamic programme in that order, so every plan reports its gap as with the planes.

The graph is restricted to the *corridor* of near-optimal routes: the points P with
phi_start(P) + phi(P) <= (1 + ``geodesic_slack``) phi(start), where phi_start is the
geodesic distance from the start.  The corridor keeps each point's next point on its
shortest route, so the guarantees above hold inside it.

Everything is built inside a *region* of the world grid, the box around start and goal
(see :func:`region_boxes`), so that a whole voxel map or building scan is an ordinary world.
The ants' walk, the deposit, the local search and the exact optimum are compiled loops
(numba) over the graph's compressed rows.
"""

from dataclasses import dataclass
import math
import time

import numpy as np

from .voxelgrid import njit, objmode, stencil_hits
from .workspace import Grid

# the 13 offsets of one half of the 26-neighbourhood (the other half is their negation)
HALF_26 = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                    if (i, j, k) > (0, 0, 0)], dtype=np.int64)
OFFSETS_26 = np.concatenate([HALF_26, -HALF_26])        # bit d of a point's edge bits
OFFSETS_26_NB = OFFSETS_26.copy()                       # (module globals are constants in numba)
STEPS_26 = np.linalg.norm(OFFSETS_26, axis=1)
SQRT2, SQRT3 = math.sqrt(2.0), math.sqrt(3.0)
ALL_26 = (1 << 26) - 1


@dataclass
class Region:
    """A box of the world grid, inclusive grid indices ``lo``..``hi``."""

    lo: np.ndarray
    hi: np.ndarray

    @property
    def shape(self):
        """Return the number of grid points along each axis."""
        return tuple(int(v) for v in self.hi - self.lo + 1)

    @property
    def size(self) -> int:
        """Return the number of grid points."""
        return int(np.prod(self.hi - self.lo + 1))

    def contains(self, other: 'Region') -> bool:
        """Return whether ``other`` lies inside this box."""
        return bool(np.all(other.lo >= self.lo) and np.all(other.hi <= self.hi))

    def union(self, other: 'Region') -> 'Region':
        """Return the smallest box holding both."""
        return Region(np.minimum(self.lo, other.lo), np.maximum(self.hi, other.hi))

    def bounds(self, grid: Grid):
        """Return the box's corners [m]."""
        return grid.point(self.lo), grid.point(self.hi)


def box_region(grid: Grid, a_idx, b_idx, margin_cells) -> Region:
    """Return the box around grid indices ``a_idx`` and ``b_idx`` plus a margin, clipped."""
    top = np.asarray(grid.shape) - 1
    m = np.asarray(margin_cells, dtype=np.int64)
    lo = np.maximum(np.minimum(a_idx, b_idx) - m, 0)
    hi = np.minimum(np.maximum(a_idx, b_idx) + m, top)
    return Region(lo.astype(np.int64), hi.astype(np.int64))


def ellipse_region(grid: Grid, s_pt, g_pt, length: float, pad_cells: int = 1) -> Region:
    """
    Return the grid box around the ellipsoid {p : |p - s| + |p - g| <= length}.

    Every route from s to g no longer than ``length`` lies in that ellipsoid, so a region
    holding it cannot miss a shorter route than one of ``length``.
    """
    s_pt, g_pt = np.asarray(s_pt, float), np.asarray(g_pt, float)
    focal = 0.5 * np.linalg.norm(g_pt - s_pt)
    a = max(0.5 * length, focal)
    b = math.sqrt(max(a * a - focal * focal, 0.0))
    u = (g_pt - s_pt) / (2.0 * focal) if focal > 0 else np.zeros(3)
    half = np.sqrt(a * a * u * u + b * b * (1.0 - u * u))
    c = 0.5 * (s_pt + g_pt)
    lo = np.floor((c - half - grid.origin) / grid.resolution + 1e-9).astype(np.int64) - pad_cells
    hi = np.ceil((c + half - grid.origin) / grid.resolution - 1e-9).astype(np.int64) + pad_cells
    top = np.asarray(grid.shape) - 1
    return Region(np.clip(lo, 0, top), np.clip(hi, 0, top))


def window_offsets(window: int) -> np.ndarray:
    """Return the cube of offsets within ``window`` cells along every axis, without 0."""
    r = np.arange(-window, window + 1)
    offs = np.stack(np.meshgrid(r, r, r, indexing='ij'), -1).reshape(-1, 3)
    return offs[np.any(offs != 0, axis=1)]


@dataclass
class GeodesicGraph:
    """
    The Allowed sets of one plan on the geodesic layering, as compressed rows.

    Attributes
    ----------
    points : ndarray (Nc, 3)
        Position [m] of every node (the corridor's grid points).
    grid_flat : ndarray (Nc,) of int
        Flat index of every node in the world grid (pheromone lives on grid points).
    coords : ndarray (Nc, 3) of int
        Index of every node in the region grid.
    phi : ndarray (Nc,)
        Geodesic distance to the goal [m] (the potential).
    indptr, indices, dist : ndarray
        Allowed(P) of node P: ``indices[indptr[P]:indptr[P + 1]]``, each at ``dist`` [m].
    start_node, goal_node : int
        The snapped start and goal.
    region : Region
        The box of the world grid the graph was built in.
    region_index : ndarray of int, region shape
        Node of every region grid point (-1 outside the corridor).
    order : ndarray (Nc,) of int
        The nodes sorted by phi, goal first (a topological order of the DAG, reversed).

    """

    points: np.ndarray
    grid_flat: np.ndarray
    coords: np.ndarray
    phi: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    dist: np.ndarray
    start_node: int
    goal_node: int
    region: Region
    region_index: np.ndarray
    order: np.ndarray

    @property
    def edge_count(self) -> int:
        """Return the number of Allowed edges."""
        return int(len(self.indices))

    @property
    def node_count(self) -> int:
        """Return the number of nodes (corridor grid points)."""
        return int(len(self.points))

    def cost_to_go(self):
        """
        Return the shortest length [m] from every node to the goal and the edge that starts it.

        A dynamic programme over the nodes in increasing phi: every edge leads to a node of
        smaller phi, already final.  ``choice[P]`` is -1 at the goal and where no route exists.
        """
        ctg = np.full(self.node_count, np.inf)
        choice = np.full(self.node_count, -1, dtype=np.int64)
        _dag_cost_to_go(self.order, self.indptr, self.indices, self.dist, self.goal_node,
                        np.ones(self.node_count, dtype=np.bool_), ctg, choice)
        return ctg, choice

    def follow(self, choice) -> np.ndarray:
        """Return the nodes from the start along ``choice`` to the goal."""
        out = [self.start_node]
        n = self.start_node
        while n != self.goal_node:
            n = int(self.indices[choice[n]])
            out.append(n)
        return np.array(out, dtype=np.int64)

    def path_points(self, nodes) -> np.ndarray:
        """Return the positions [m] of a node sequence."""
        return self.points[np.asarray(nodes)]

    # ------------------------------------------------------------------ building
    @classmethod
    def build(cls, grid: Grid, region: Region, collision, start_idx, goal_idx, window: int,
              slack: float, deadline: float = np.inf) -> 'Build':
        """
        Build the graph between grid indices ``start_idx`` and ``goal_idx`` in ``region``.

        Returns a :class:`Build`: its ``graph`` is None when no route joins them inside the
        region (``total`` inf), when ``hold``, the box of every route no longer than the
        shortest grid route found (:func:`ellipse_region`), is not inside the region (a
        shorter route may leave it, so the caller grows the region first), or when the clock
        passed ``deadline`` (``timed_out``; ``route`` then holds the shortest grid route's
        points [m] if the first search had finished).
        """
        shape = region.shape
        n = region.size
        sub = Grid(grid.point(region.lo), grid.point(region.hi), grid.resolution)
        s_loc = np.asarray(start_idx) - region.lo
        g_loc = np.asarray(goal_idx) - region.lo
        s_flat = int(np.ravel_multi_index(tuple(s_loc), shape))
        g_flat = int(np.ravel_multi_index(tuple(g_loc), shape))
        offs = window_offsets(window)
        moves = np.concatenate([np.zeros((1, 3), np.int64), OFFSETS_26, offs])
        # free points (1) and grid edges: decided as the searches reach them from the cells
        # each move touches (a world of one voxel bitmap aligned with the grid), or all at once
        vox = collision.sole_voxel_grid()
        sten = None if vox is None else vox.stencils(sub.origin, grid.resolution, moves,
                                                     collision.radius)
        lazy = sten is not None
        checked = np.zeros(n, dtype=np.int64)
        bits = np.zeros(n, dtype=np.int64)             # bit d: the edge along OFFSETS_26[d]
        if lazy:
            free = np.full(n, -1, dtype=np.int8)       # -1: not decided yet
            occ, (ptr, cells, boxes, base, m, sat) = vox.occ, sten
            pts = None
        else:
            idx3 = np.indices(shape).reshape(3, -1).T
            pts = sub.point(idx3)
            free = collision.points_free(pts).astype(np.int8)
            occ = np.zeros((1, 1, 1), np.uint8)
            ptr, cells, boxes, base, m = (np.zeros(1, np.int64), np.zeros((0, 3), np.int64),
                                          np.zeros((0, 6), np.int64), np.zeros(3, np.int64), 1)
            sat = np.zeros((1, 1, 1), np.int32)
        free[s_flat] = free[g_flat] = 1                # the snapped points are known free
        free3 = free.reshape(shape)
        if not lazy:
            # a point whose ball of radius r + (longest grid edge) is free has all its grid
            # edges free: the batch test checks only the edges of the other points
            src, dst, direction = _grid_pairs(free3, HALF_26)
            clear = collision.points_clear(pts, _reach(collision, grid, np.sqrt(3.0)))
            ok = _checked(collision, pts, src, dst, clear)
            bits = _edge_bits(src, dst, direction, ok, n)
            checked[:] = (np.int64(1) << 26) - 1
        args = (free3, checked, bits, occ, ptr, cells, boxes, base, m, sat)
        # phi(start) by A*, then phi and phi_start over what a corridor route may reach
        d_s, done = _grid_search(*args, grid.resolution, s_flat, g_flat, -1, np.inf, deadline)
        if not done:
            return Build(None, np.inf, None, timed_out=True)
        total = float(d_s[g_flat])
        if not np.isfinite(total):
            return Build(None, total, None)
        route_flat = _backtrack(d_s, bits, s_flat, g_flat, np.array(shape, np.int64),
                                grid.resolution)
        route = sub.point(np.stack(np.unravel_index(route_flat, shape), axis=1))
        hold = ellipse_region(grid, grid.point(start_idx), grid.point(goal_idx), total)
        if not region.contains(hold):
            return Build(None, total, hold, route)
        bound = (1.0 + slack) * total + 1e-9 * max(total, 1.0)
        phi_all, done = _grid_search(*args, grid.resolution, g_flat, -1, s_flat, bound,
                                     deadline)
        if done:
            phi_s, done = _grid_search(*args, grid.resolution, s_flat, -1, g_flat, bound,
                                       deadline)
        if not done:
            return Build(None, total, hold, route, timed_out=True)
        in_corr = np.isfinite(phi_all) & np.isfinite(phi_s) & (phi_all + phi_s <= bound)
        nodes = np.flatnonzero(in_corr)
        local = np.full(n, -1, dtype=np.int64)
        local[nodes] = np.arange(len(nodes))
        phi = phi_all[nodes]
        coords = np.stack(np.unravel_index(nodes, shape), axis=1).astype(np.int64)
        # Allowed(P): window offsets to corridor points of smaller phi with a free segment;
        # the grid edges among them are known from the bits above
        as26 = np.array([_index26(o) for o in offs], dtype=np.int64)
        if lazy:                                   # checked in the same compiled pass
            indptr, e_dst, e_off, done = _window_rows_voxels(
                coords, local.reshape(shape), phi, offs, as26, bits, occ, ptr, cells, boxes,
                base, m, sat, deadline)
            if not done:
                return Build(None, total, hold, route, timed_out=True)
        else:
            strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
            known_src, known_dst, known_off, todo_src, todo_dst, todo_off = _window_pairs(
                coords, local.reshape(shape), phi, offs, as26, bits, strides)
            longest = float(np.max(np.linalg.norm(offs, axis=1)))
            clear = np.zeros(n, dtype=bool)
            clear[nodes] = collision.points_clear(pts[nodes], _reach(collision, grid, longest))
            ok = _checked(collision, pts, nodes[todo_src], nodes[todo_dst], clear)
            e_src = np.concatenate([known_src, todo_src[ok]])
            e_dst = np.concatenate([known_dst, todo_dst[ok]])
            e_off = np.concatenate([known_off, todo_off[ok]])
            order = np.argsort(e_src, kind='stable')
            e_dst, e_off = e_dst[order], e_off[order]
            indptr = np.concatenate([[0], np.cumsum(np.bincount(e_src, minlength=len(nodes)))])
        dist = (grid.resolution * np.linalg.norm(offs, axis=1))[e_off]
        grid_flat = np.ravel_multi_index(tuple((coords + region.lo).T), grid.shape)
        graph = cls(points=sub.point(coords), grid_flat=grid_flat, coords=coords, phi=phi,
                    indptr=indptr, indices=np.asarray(e_dst, dtype=np.int64), dist=dist,
                    start_node=int(local[s_flat]), goal_node=int(local[g_flat]), region=region,
                    region_index=local.reshape(shape), order=np.argsort(phi, kind='stable'))
        return Build(graph, total, hold, route)


@dataclass
class Build:
    """
    The outcome of :meth:`GeodesicGraph.build`.

    ``graph`` (None when not built), ``total`` the shortest grid route [m] (inf: none in the
    region), ``hold`` the box of the routes no longer than it, ``route`` that route's points
    [m] (None before it is known), ``timed_out`` whether the clock stopped the build.
    """

    graph: 'GeodesicGraph'
    total: float
    hold: 'Region'
    route: np.ndarray = None
    timed_out: bool = False


def _reach(collision, grid, cells):
    """Return the clearance [m] that makes every segment of ``cells`` grid steps free."""
    reach = collision.radius + cells * grid.resolution
    return reach * (1.0 + 1e-9) + 1e-12


def _checked(collision, pts, src, dst, clear=None, chunk=4_000_000):
    """
    Return whether each segment pts[src[i]]-pts[dst[i]] is free, in bounded batches.

    ``clear`` (per point): segments from or to a clear point are free without a test.
    """
    ok = np.ones(len(src), dtype=bool)
    todo = (np.arange(len(src)) if clear is None
            else np.flatnonzero(~(clear[src] | clear[dst])))
    for s in range(0, len(todo), chunk):
        part = todo[s:s + chunk]
        ok[part] = collision.pairs_free(pts, src[part], dst[part])
    return ok


def _index26(off):
    """Return the bit of offset ``off`` in the grid-edge bits (-1: not a grid edge)."""
    if np.max(np.abs(off)) != 1:
        return -1
    for d, h in enumerate(HALF_26):
        if np.array_equal(off, h):
            return d
        if np.array_equal(off, -h):
            return d + 13
    return -1                                         # pragma: no cover


@njit(cache=True)
def _grid_pairs(free3, half):
    """Return (src, dst, d) of every pair of free grid points P, P + half[d] (flat indices)."""
    nx, ny, nz = free3.shape
    total = 0
    for pass_ in range(2):
        if pass_ == 1:
            src = np.empty(total, dtype=np.int64)
            dst = np.empty(total, dtype=np.int64)
            dirs = np.empty(total, dtype=np.int64)
        at = 0
        for i in range(nx):
            for j in range(ny):
                for k in range(nz):
                    if not free3[i, j, k]:
                        continue
                    for d in range(half.shape[0]):
                        a, b, c = i + half[d, 0], j + half[d, 1], k + half[d, 2]
                        if a < 0 or a >= nx or b < 0 or b >= ny or c < 0 or c >= nz:
                            continue
                        if not free3[a, b, c]:
                            continue
                        if pass_ == 1:
                            src[at] = (i * ny + j) * nz + k
                            dst[at] = (a * ny + b) * nz + c
                            dirs[at] = d
                        at += 1
        total = at
    return src, dst, dirs


@njit(cache=True)
def _edge_bits(src, dst, dirs, ok, n):
    """Per grid point, bit d set when the edge along OFFSETS_26[d] passed the check."""
    bits = np.zeros(n, dtype=np.int64)
    for e in range(src.shape[0]):
        if ok[e]:
            bits[src[e]] |= np.int64(1) << dirs[e]
            bits[dst[e]] |= np.int64(1) << (dirs[e] + 13)
    return bits


@njit(cache=True)
def _octile(i, j, k, t, nz, ny, res):
    """Return the 26-connected free-space distance [m] from grid point (i, j, k) to flat t."""
    tk = t % nz
    tj = (t // nz) % ny
    ti = t // (ny * nz)
    a, b, c = abs(i - ti), abs(j - tj), abs(k - tk)
    if a < b:
        a, b = b, a
    if b < c:
        b, c = c, b
    if a < b:
        a, b = b, a
    return res * (SQRT3 * c + SQRT2 * (b - c) + (a - b))


@njit(cache=True)
def _point_free(v, free3, occ, ptr, cells, boxes, base, m, sat):
    """Whether grid point v is free; decided from its cells (move 0) on first use."""
    nx, ny, nz = free3.shape
    k = v % nz
    j = (v // nz) % ny
    i = v // (ny * nz)
    if free3[i, j, k] < 0:
        free3[i, j, k] = 0 if stencil_hits(i, j, k, 0, ptr, cells, boxes, base, m, sat,
                                           occ) else 1
    return free3[i, j, k] == 1


@njit(cache=True)
def _expand_bits(v, free3, checked, bits, occ, ptr, cells, boxes, base, m, sat):
    """Decide the unchecked grid edges of point v with the voxel cells, both ways."""
    nx, ny, nz = free3.shape
    k = v % nz
    j = (v // nz) % ny
    i = v // (ny * nz)
    here = _point_free(v, free3, occ, ptr, cells, boxes, base, m, sat)
    for e in range(26):
        if (checked[v] >> e) & 1:
            continue
        a, b, c = i + OFFSETS_26_NB[e, 0], j + OFFSETS_26_NB[e, 1], k + OFFSETS_26_NB[e, 2]
        back = e + 13 if e < 13 else e - 13
        ok = False
        w = -1
        if 0 <= a < nx and 0 <= b < ny and 0 <= c < nz:
            w = (a * ny + b) * nz + c
            if here and _point_free(w, free3, occ, ptr, cells, boxes, base, m, sat):
                ok = not stencil_hits(i, j, k, 1 + e, ptr, cells, boxes, base, m, sat, occ)
        checked[v] |= np.int64(1) << e
        if ok:
            bits[v] |= np.int64(1) << e
        if w >= 0:
            checked[w] |= np.int64(1) << back
            if ok:
                bits[w] |= np.int64(1) << back


@njit(cache=True)
def _now():
    """Return ``time.perf_counter()`` from compiled code."""
    with objmode(t='float64'):
        t = time.perf_counter()
    return t


@njit(cache=True)
def _grid_search(free3, checked, bits, occ, ptr, cells, boxes, base, m, sat, res, source,
                 target, other, bound, deadline=np.inf):
    """
    Shortest distances [m] from ``source`` over the grid edges (binary-heap Dijkstra).

    ``target`` >= 0: A* toward it with the octile heuristic, stopping when it is settled.
    Otherwise a Dijkstra that keeps only points w with d(w) + octile(w, ``other``) <=
    ``bound`` (nothing else can lie on a route of at most ``bound`` through ``other``).
    Points not settled stay inf.  Edges not in ``checked`` yet are decided on first use
    from the voxel cells of each move (``stencil_hits``).  Returns ``(dist, finished)``:
    the search looks at the clock every 4096 points and stops unfinished after
    ``deadline`` (a ``time.perf_counter()`` value).
    """
    nx, ny, nz = free3.shape
    n = nx * ny * nz
    dist = np.full(n, np.inf)
    done = np.zeros(n, dtype=np.bool_)
    heap_k = np.empty(64, dtype=np.float64)
    heap_d = np.empty(64, dtype=np.float64)
    heap_v = np.empty(64, dtype=np.int64)
    dist[source] = 0.0
    heap_k[0] = 0.0
    heap_d[0] = 0.0
    heap_v[0] = source
    size = 1
    popped = 0
    finished = True
    while size > 0:
        popped += 1
        if (popped & 4095) == 0 and deadline < np.inf and _now() > deadline:
            finished = False
            break
        d = heap_d[0]
        v = heap_v[0]
        size -= 1
        if size > 0:                                  # pop: sift the last element down
            lk, ld, lv = heap_k[size], heap_d[size], heap_v[size]
            i = 0
            while True:
                c = 2 * i + 1
                if c >= size:
                    break
                if c + 1 < size and heap_k[c + 1] < heap_k[c]:
                    c += 1
                if heap_k[c] < lk:
                    heap_k[i], heap_d[i], heap_v[i] = heap_k[c], heap_d[c], heap_v[c]
                    i = c
                else:
                    break
            heap_k[i], heap_d[i], heap_v[i] = lk, ld, lv
        if done[v] or d > dist[v]:
            continue
        done[v] = True
        if v == target:
            break
        if checked[v] != ALL_26:
            _expand_bits(v, free3, checked, bits, occ, ptr, cells, boxes, base, m, sat)
        bv = bits[v]
        if bv == 0:
            continue
        k = v % nz
        j = (v // nz) % ny
        i = v // (ny * nz)
        for e in range(26):
            if not (bv >> e) & 1:
                continue
            a, b, c = i + OFFSETS_26_NB[e, 0], j + OFFSETS_26_NB[e, 1], k + OFFSETS_26_NB[e, 2]
            w = (a * ny + b) * nz + c
            nd = d + res * STEPS_26[e]
            if not nd < dist[w]:
                continue
            if target >= 0:
                key = nd + _octile(a, b, c, target, nz, ny, res)
            else:
                key = nd
                if nd + _octile(a, b, c, other, nz, ny, res) > bound:
                    continue
            dist[w] = nd
            if size == heap_k.shape[0]:
                heap_k = np.concatenate((heap_k, np.empty(size, dtype=np.float64)))
                heap_d = np.concatenate((heap_d, np.empty(size, dtype=np.float64)))
                heap_v = np.concatenate((heap_v, np.empty(size, dtype=np.int64)))
            i2 = size                                 # push: sift up
            size += 1
            while i2 > 0:
                par = (i2 - 1) // 2
                if heap_k[par] > key:
                    heap_k[i2], heap_d[i2], heap_v[i2] = heap_k[par], heap_d[par], heap_v[par]
                    i2 = par
                else:
                    break
            heap_k[i2], heap_d[i2], heap_v[i2] = key, nd, w
    for v in range(n):
        if not done[v]:
            dist[v] = np.inf
    return dist, finished


@njit(cache=True)
def _backtrack(dist, bits, source, target, shape, res):
    """Return the grid route source -> target of a search's distances (flat indices)."""
    nx, ny, nz = shape
    out = [target]
    v = target
    while v != source:
        k = v % nz
        j = (v // nz) % ny
        i = v // (ny * nz)
        pick = -1
        for e in range(26):
            if not (bits[v] >> e) & 1:
                continue
            a, b, c = i + OFFSETS_26_NB[e, 0], j + OFFSETS_26_NB[e, 1], k + OFFSETS_26_NB[e, 2]
            w = (a * ny + b) * nz + c
            if abs(dist[w] + res * STEPS_26[e] - dist[v]) <= 1e-9 * max(dist[v], 1.0):
                pick = w
                break
        if pick < 0:
            return np.empty(0, dtype=np.int64)
        v = pick
        out.append(v)
    route = np.array(out)
    return route[::-1].copy()


@njit(cache=True)
def _window_target(p, i, j, k, o, offs, local3, phi):
    """Return the corridor node at window offset o from node p at (i, j, k) if phi drops."""
    nx, ny, nz = local3.shape
    a, b, c = i + offs[o, 0], j + offs[o, 1], k + offs[o, 2]
    if a < 0 or a >= nx or b < 0 or b >= ny or c < 0 or c >= nz:
        return -1
    q = local3[a, b, c]
    if q < 0 or not phi[q] < phi[p] - 1e-12:
        return -1
    return q


@njit(cache=True)
def _window_rows_voxels(coords, local3, phi, offs, as26, bits, occ, ptr, cells, boxes, base, m,
                        sat, deadline=np.inf):
    """
    Allowed(P) of every node as compressed rows, each move checked by its voxel cells.

    The same edges as :func:`_window_pairs` followed by the collision check, in one pass
    (window move o is stencil move 27 + o): returns (indptr, indices, offset index,
    finished); unfinished (the rows incomplete) when the clock passed ``deadline``.
    """
    nx, ny, nz = local3.shape
    n_nodes = coords.shape[0]
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    cap = max(16, 8 * n_nodes)
    indices = np.empty(cap, dtype=np.int64)
    offidx = np.empty(cap, dtype=np.int64)
    at = 0
    for p in range(n_nodes):
        if (p & 1023) == 1023 and deadline < np.inf and _now() > deadline:
            return indptr, indices[:at].copy(), offidx[:at].copy(), False
        i, j, k = coords[p, 0], coords[p, 1], coords[p, 2]
        flat = (i * ny + j) * nz + k
        for o in range(offs.shape[0]):
            q = _window_target(p, i, j, k, o, offs, local3, phi)
            if q < 0:
                continue
            if as26[o] >= 0:
                if not (bits[flat] >> as26[o]) & 1:
                    continue
            elif stencil_hits(i, j, k, 27 + o, ptr, cells, boxes, base, m, sat, occ):
                continue
            if at == indices.shape[0]:
                indices = np.concatenate((indices, np.empty(at, dtype=np.int64)))
                offidx = np.concatenate((offidx, np.empty(at, dtype=np.int64)))
            indices[at] = q
            offidx[at] = o
            at += 1
        indptr[p + 1] = at
    return indptr, indices[:at].copy(), offidx[:at].copy(), True


@njit(cache=True)
def _window_pairs(coords, local3, phi, offs, as26, bits, strides):
    """
    Return the candidate edges P -> P + off of the window with phi strictly decreasing.

    Grid edges (``as26 >= 0``) are decided by ``bits`` already: (known_src, known_dst,
    known_off); the others still need a collision check: (todo_src, todo_dst, todo_off).
    Node indices, not flat; ``*_off`` the index of the offset in ``offs``.
    """
    nx, ny, nz = local3.shape
    n_known = 0
    n_todo = 0
    for pass_ in range(2):
        if pass_ == 1:
            known_src = np.empty(n_known, dtype=np.int64)
            known_dst = np.empty(n_known, dtype=np.int64)
            known_off = np.empty(n_known, dtype=np.int64)
            todo_src = np.empty(n_todo, dtype=np.int64)
            todo_dst = np.empty(n_todo, dtype=np.int64)
            todo_off = np.empty(n_todo, dtype=np.int64)
        ak = 0
        at = 0
        for p in range(coords.shape[0]):
            i, j, k = coords[p, 0], coords[p, 1], coords[p, 2]
            flat = i * strides[0] + j * strides[1] + k * strides[2]
            for o in range(offs.shape[0]):
                q = _window_target(p, i, j, k, o, offs, local3, phi)
                if q < 0:
                    continue
                if as26[o] >= 0:
                    if (bits[flat] >> as26[o]) & 1:
                        if pass_ == 1:
                            known_src[ak] = p
                            known_dst[ak] = q
                            known_off[ak] = o
                        ak += 1
                else:
                    if pass_ == 1:
                        todo_src[at] = p
                        todo_dst[at] = q
                        todo_off[at] = o
                    at += 1
        n_known = ak
        n_todo = at
    return known_src, known_dst, known_off, todo_src, todo_dst, todo_off


def distance_factor_rows(graph: GeodesicGraph, pl: np.ndarray, mode: str = 'sum'):
    """
    Return D of Eq. 1 for every edge of ``graph``: D = 1 - PL / sum(PL) over Allowed(P).

    ``pl`` (Nc,) is each node's distance to the line L.  As with the planes, D = 1 where the
    formula breaks (a single candidate, or every candidate on L); ``mode`` 'max' is
    1 - PL / max(PL) (beyond the paper).
    """
    return _distance_factor_rows(graph.indptr, graph.indices, np.asarray(pl, dtype=float),
                                 mode == 'max')


@njit(cache=True)
def _distance_factor_rows(indptr, indices, pl, use_max):
    out = np.ones(indices.shape[0])
    for p in range(indptr.shape[0] - 1):
        lo, hi = indptr[p], indptr[p + 1]
        if hi - lo <= 1:
            continue                                  # a single candidate: D = 1
        total = 0.0
        for e in range(lo, hi):
            v = pl[indices[e]]
            total = max(total, v) if use_max else total + v
        if total <= 0.0:
            continue                                  # every candidate on L: D = 1
        for e in range(lo, hi):
            out[e] = 1.0 - pl[indices[e]] / total
    return out


# ---------------------------------------------------------------------- compiled loops
@njit(cache=True)
def _dag_cost_to_go(order, indptr, indices, dist, goal, allowed, ctg, choice):
    """Cost to go over the nodes ``allowed``, visited in ``order`` (increasing phi)."""
    ctg[goal] = 0.0
    for t in range(order.shape[0]):
        p = order[t]
        if p == goal or not allowed[p]:
            continue
        best = np.inf
        pick = -1
        for e in range(indptr[p], indptr[p + 1]):
            q = indices[e]
            if not allowed[q]:
                continue
            v = dist[e] + ctg[q]
            if v < best:
                best = v
                pick = e
        ctg[p] = best
        choice[p] = pick


@njit(cache=True)
def walk_ants(indptr, indices, dist, eta, tau, start, goal, seed, ants, max_steps,
              visited, counts, lengths, alive):
    """
    Walk ``ants`` ants from start to goal by Eq. 1's roulette: weight eta[e] * tau[to].

    ``visited[a, :counts[a]]`` are the nodes of ant a; ``alive[a]`` is False for an ant that
    met an empty Allowed set or ran past ``max_steps``.  The roulette's uniform numbers come
    from numba's generator seeded with ``seed`` (drawn from the plan's numpy Generator).
    """
    np.random.seed(seed)
    for a in range(ants):
        cur = start
        visited[a, 0] = cur
        n = 1
        total_len = 0.0
        ok = True
        while cur != goal:
            if n >= max_steps:
                ok = False
                break
            lo, hi = indptr[cur], indptr[cur + 1]
            total = 0.0
            for e in range(lo, hi):
                total += eta[e] * tau[indices[e]]
            if not total > 0.0:
                ok = False
                break
            r = (1.0 - np.random.random()) * total      # r in (0, total]
            acc = 0.0
            pick = hi - 1
            for e in range(lo, hi):
                acc += eta[e] * tau[indices[e]]
                if acc >= r:
                    pick = e
                    break
            total_len += dist[pick]
            cur = indices[pick]
            visited[a, n] = cur
            n += 1
        counts[a] = n
        lengths[a] = total_len
        alive[a] = ok


@njit(cache=True)
def deposit(tau, visited, counts, amounts):
    """Eq. 2's deposit: ``amounts[a]`` on every node that ant a passed."""
    for a in range(visited.shape[0]):
        for i in range(counts[a]):
            tau[visited[a, i]] += amounts[a]


@njit(cache=True)
def corridor_dp(path, radius, coords, region_index, order_rank, indptr, indices, dist,
                start, goal):
    """
    Local search: the shortest path of the graph within ``radius`` cells of ``path``.

    Marks the nodes within ``radius`` cells (every axis) of a node of ``path`` and runs the
    cost-to-go programme over them in increasing phi.  Returns (nodes, length).
    """
    nx, ny, nz = region_index.shape
    m = coords.shape[0]
    allowed = np.zeros(m, dtype=np.bool_)
    marked = []
    for p in path:
        cx, cy, cz = coords[p, 0], coords[p, 1], coords[p, 2]
        for i in range(max(cx - radius, 0), min(cx + radius, nx - 1) + 1):
            for j in range(max(cy - radius, 0), min(cy + radius, ny - 1) + 1):
                for k in range(max(cz - radius, 0), min(cz + radius, nz - 1) + 1):
                    q = region_index[i, j, k]
                    if q >= 0 and not allowed[q]:
                        allowed[q] = True
                        marked.append(q)
    sel = np.array(marked)
    ranks = np.empty(sel.shape[0], dtype=np.int64)
    for i in range(sel.shape[0]):
        ranks[i] = order_rank[sel[i]]
    local_order = sel[np.argsort(ranks)]
    ctg = np.full(m, np.inf)
    choice = np.full(m, -1, dtype=np.int64)
    _dag_cost_to_go(local_order, indptr, indices, dist, goal, allowed, ctg, choice)
    if not np.isfinite(ctg[start]):
        return path.copy(), np.inf
    out = [start]
    n = start
    while n != goal:
        n = indices[choice[n]]
        out.append(n)
    return np.array(out), ctg[start]
