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
phi_start(P) + phi(P) <= min((1 + ``geodesic_slack``) L, L + ``geodesic_extra`` cells), L =
phi(start), where phi_start is the geodesic distance from the start (:func:`corridor_bound`).
The corridor keeps each point's next point on its shortest route, so the guarantees above
hold inside it.  L comes from two A* searches, one from each end, that take turns
(:func:`_race`).

Everything is built inside a *region* of the world grid: on a voxel world the whole world,
on the arrays of a :class:`~aco_planner.core.search.state.SearchMemory` that the planner keeps;
elsewhere the box around start and goal (:mod:`aco_planner.core.grid.region`), grown while it
may cut a shorter route off.  The grid searches are in :mod:`aco_planner.core.search.kernels`,
the Allowed rows' kernels in :mod:`aco_planner.core.layering.allowed_rows`; the ants' walk, the
deposit, the local search and the exact optimum, compiled loops (numba) over the graph's
compressed rows, in :mod:`aco_planner.core.method.colony_loops`.
"""

from dataclasses import dataclass
import time

import numpy as np

from .allowed_rows import (_as26, _window_pairs, _window_rows_voxels, kept_window_masks, node_box,
                           offset_lengths, window_offsets)
from ..grid.region import ellipse_region, Region
from ..grid.workspace import Grid
from ..method.colony import ColonyGraph
from ..method.colony_loops import _dag_cost_to_go
from ..search.kernels import (_backtrack, _edge_bits, _grid_pairs, BLOCKED, EDGE_WORD, flat_box,
                              FREE, HALF_26, kept_search_masks, OFFSETS_26, SEARCH_DONE,
                              SEARCH_FULL, SEARCH_MET, SEARCH_PAUSED, SEARCH_SLICED,
                              SEARCH_TIMED_OUT)
from ..search.state import _corridor, corridor_bound, Search, SearchMemory, sparse_zeros

# the share of a build's time that the search for the shortest grid route may take before,
# with no route known yet, a weighted A* looks for one (the answer of the time limit), and
# its weight: a route at most that many times the shortest, found with far fewer points
RACE_SHARE = 0.5
QUICK_WEIGHT = 3.0
# [s] per Allowed edge: the graph's arrays after its rows and the exact cost to go over it
# (about 30 ns measured here on a graph of 19 M edges; with a margin for a slower machine)
TAIL_S_PER_EDGE = 4e-8
# [s] per Allowed edge so far: growing the rows' arrays (a copy and the new pages, about 40 ns
# an edge measured here at 16 M edges), not begun when it would end past the limit
GROW_S_PER_EDGE = 4e-8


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
        The box of the world grid that holds the nodes (``coords`` are relative to it): the
        region the graph was built in, or on a voxel world, where that is the whole world,
        the box of the nodes.
    cell_node : ndarray of int, region shape
        1 + the node of every region grid point, 0 outside the corridor (zero-filled, so
        that its memory follows the corridor, not the region).
    order : ndarray (Nc,) of int
        The nodes sorted by phi, goal first (a topological order of the DAG, reversed).
    extent : Region
        The box of the grid points whose collisions the build decided (the points its
        searches settled, all of the region when it was decided at once): no change of
        the world outside it, grown by what a move reaches, changes the graph (default: the
        region).
    searched : int
        The number of grid points the searches settled.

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
    cell_node: np.ndarray
    order: np.ndarray
    extent: Region = None
    searched: int = 0

    def __post_init__(self):
        if self.extent is None:
            self.extent = self.region
        # 32-bit targets (a graph has fewer than 2^31 nodes): the compiled loops see one type,
        # and a graph of tens of millions of edges holds 4 bytes an edge less
        self.indices = np.asarray(self.indices, dtype=np.int32)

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

    def colony_graph(self) -> ColonyGraph:
        """Return the graph as the colony walks it: these rows, the region's cells, phi order."""
        # a walk rarely takes more points than the shortest route's cells times a few
        cap = int(4 * (self.phi[self.start_node] / max(float(self.dist.min()), 1e-9)) + 64)
        return ColonyGraph(indptr=self.indptr, indices=self.indices, dist=self.dist,
                           start=self.start_node, goal=self.goal_node, coords=self.coords,
                           cell_node=self.cell_node, order=self.order, walk_cap=cap,
                           shape=(self.node_count,))

    # ------------------------------------------------------------------ building
    @classmethod
    def build(cls, grid: Grid, region: Region, collision, start_idx, goal_idx, window: int,
              slack: float, deadline: float = np.inf, limit: int = 2 ** 62,
              memory: SearchMemory = None, extra: float = 0.0, soft=None) -> 'Build':
        """
        Build the graph between grid indices ``start_idx`` and ``goal_idx`` in ``region``.

        Returns a :class:`Build`: its ``graph`` is None when no route joins them inside the
        region (``total`` inf), when ``hold``, the box of every route no longer than the
        shortest grid route found (:func:`ellipse_region`), is not inside the region (a
        shorter route may leave it, so the caller grows the region first), when a search
        would settle more than ``limit`` grid points (``too_large``), or when the clock
        passed ``deadline`` (``timed_out``); ``route`` then holds the shortest grid route's
        points [m] if the first search had found it.  On a voxel world the region may be the
        whole world: every per-point array is zero-filled and only what the searches reach
        is written, so the memory follows the points touched.  ``memory`` (a
        :class:`~aco_planner.core.search.state.SearchMemory` of the region's size, held by the
        caller, who releases it) lends its arrays instead: the collision decisions of the
        plans before, and no new memory.  The two searches that look for the shortest grid
        route have until ``soft`` (default: ``RACE_SHARE`` of the time to ``deadline``); if
        they have not met by then, a weighted A* (``QUICK_WEIGHT``) looks for a route in the
        time that is left: ``timed_out``, with that ``route``.
        """
        shape = region.shape
        n = region.size
        sub_origin = grid.point(region.lo)           # the region's grid point (0, 0, 0) [m]
        s_loc = np.asarray(start_idx) - region.lo
        g_loc = np.asarray(goal_idx) - region.lo
        s_flat, g_flat = _flat(s_loc, shape), _flat(g_loc, shape)
        offs = window_offsets(window)
        # free points and grid edges: decided as the searches reach them from the cells each
        # move touches (a world of one voxel bitmap aligned with the grid), or all at once
        vox = collision.sole_voxel_grid()
        # the stencils and their masks depend on the world and the window alone: kept with
        # the world's search arrays
        setups = memory.setups if memory is not None and memory.n == n else {}
        if window not in setups:
            moves = np.concatenate([np.zeros((1, 3), np.int64), OFFSETS_26, offs])
            sten = None if vox is None else vox.stencils(sub_origin, grid.resolution, moves,
                                                         collision.radius)
            setups[window] = (sten, None, None) if sten is None else (
                sten, kept_search_masks(sten[0], sten[1], sten[4]),
                kept_window_masks(sten[0], sten[1], len(offs)))
        sten, search_masks_, window_masks_ = setups[window]
        lazy = sten is not None
        kept = lazy and memory is not None and memory.n == n
        if kept:
            checked, bits, free = memory.checked, memory.bits, memory.free
        else:
            checked = sparse_zeros(n, EDGE_WORD)
            bits = sparse_zeros(n, EDGE_WORD)          # bit d: the edge along OFFSETS_26[d]
        reach, masks = -1, np.zeros((0, 1), np.int64)
        if lazy:
            if not kept:
                free = sparse_zeros(n, np.int8)        # UNDECIDED
            occ, (ptr, cells, boxes, base, m, sat) = vox.occ, sten
            reach, masks = search_masks_
            pts = None
        else:
            idx3 = np.indices(shape).reshape(3, -1).T
            pts = sub_origin + grid.resolution * idx3
            free = np.where(collision.points_free(pts), FREE, BLOCKED).astype(np.int8)
            occ = np.zeros((1, 1, 1), np.uint8)
            ptr, cells, boxes, base, m = (np.zeros(1, np.int64), np.zeros((0, 3), np.int64),
                                          np.zeros((0, 6), np.int64), np.zeros(3, np.int64), 1)
            sat = np.zeros((1, 1, 1), np.int32)
        free[s_flat] = free[g_flat] = FREE             # the snapped points are known free
        free3 = free.reshape(shape)
        if not lazy:
            # a point whose ball of radius r + (longest grid edge) is free has all its grid
            # edges free: the batch test checks only the edges of the other points
            src, dst, direction = _grid_pairs(free3, HALF_26)
            clear = collision.points_clear(pts, collision.step_clearance(np.sqrt(3.0),
                                                                         grid.resolution))
            ok = collision.pairs_free(pts, src, dst, clear)
            bits = _edge_bits(src, dst, direction, ok, n)
            checked[:] = (np.int64(1) << 26) - 1
        world = (free3, checked, bits, occ, ptr, cells, boxes, base, m, sat, reach, masks)
        # the shortest grid route by two A* searches that take turns, one from each end
        # (which one settles fewer points depends on the map, by orders of magnitude): a
        # route is known once they meet, the shortest once the smallest key of one reaches
        # its length (or one settles its target); that one, resumed with the corridor's
        # bound, settles exactly the points of d + octile <= bound with their exact distance
        # d; the other search of the race, gone on as a Dijkstra over what a corridor route
        # may reach (what it settled in the race is exact), then gives the other distance.
        # phi is the one from the goal.
        res = grid.resolution
        new_search = memory.search if kept else (lambda source: Search(n, source))
        ends = (new_search(g_flat), new_search(s_flat))      # toward the start, the goal
        targets = (s_flat, g_flat)
        meet = np.full(3, -1.0)
        # the race has RACE_SHARE of the time left; if the searches have not met by then, a
        # weighted A* takes the rest for a route (the answer of the time limit)
        now = time.perf_counter()
        soft = now + RACE_SHARE * (deadline - now) if soft is None else min(soft, deadline)
        first, outcome = _race(ends, targets, world, res, soft, limit, meet)
        if outcome == SEARCH_TIMED_OUT and meet[0] >= 0.0 and soft < deadline:
            first, outcome = _race(ends, targets, world, res, deadline, limit, meet)

        def points(flat):
            return sub_origin + res * np.stack(np.unravel_index(flat, shape), axis=1)

        if outcome == SEARCH_TIMED_OUT and meet[0] < 0.0:
            # no route known: a weighted A* from the start, on the third search's arrays
            quick = new_search(s_flat)
            got = quick.resume(world, res, g_flat, g_flat, np.inf, deadline, limit,
                               weight=QUICK_WEIGHT)
            if got == SEARCH_PAUSED:
                route = points(_backtrack(quick.dist, quick.state, bits, s_flat, g_flat,
                                          np.array(shape, np.int64), res))
                return Build(None, np.inf, None, route, timed_out=True, weighted=True)
            if got == SEARCH_DONE:       # it ran out of points: no route exists
                return Build(None, np.inf, None)
        dims = np.array(shape, np.int64)

        def route():
            # the points [m] of the grid route known, start -> goal (None before the searches
            # have met or one has settled its target): built only for an answer without graph
            if outcome_race == SEARCH_PAUSED:        # the lead settled its target: its own
                flat = _backtrack(lead.dist, lead.state, bits, targets[1 - first], target,
                                  dims, res)               # source -> target
                return points(flat[::-1] if first == 0 else flat)
            if meet[0] >= 0.0:           # the two searches met: the route through the meeting
                half_g = _backtrack(ends[0].dist, ends[0].state, bits, g_flat, int(meet[1]),
                                    dims, res)
                half_s = _backtrack(ends[1].dist, ends[1].state, bits, s_flat, int(meet[2]),
                                    dims, res)
                return points(np.concatenate([half_s, half_g[::-1][int(meet[1] == meet[2]):]]))
            return None

        outcome_race = outcome
        lead, target = ends[first], targets[first]
        if outcome == SEARCH_TIMED_OUT:
            return Build(None, np.inf, None, route(), timed_out=True)
        if outcome == SEARCH_FULL:
            return Build(None, np.inf, None, route(), too_large=True)
        if outcome not in (SEARCH_PAUSED, SEARCH_MET):
            return Build(None, np.inf, None)
        total = float(lead.dist[target]) if outcome == SEARCH_PAUSED else float(meet[0])
        # no route leaves a region that is the whole grid: its box is needed elsewhere only
        whole = region.size == grid.size
        hold = (None if whole else
                ellipse_region(grid, grid.point(start_idx), grid.point(goal_idx), total))
        if hold is not None and not region.contains(hold):
            return Build(None, total, hold, route())
        bound = corridor_bound(total, slack, extra * res)
        outcome = lead.resume(world, res, -1, target, bound, deadline, limit)
        other = ends[1 - first]
        if outcome == SEARCH_DONE:
            # the other end's distances only where d + d_lead can stay within the bound: the
            # other search of the race goes on as that Dijkstra (what it settled is exact)
            other.rekey(lead, bound)
            outcome = other.resume(world, res, -1, -1, bound, deadline, limit, h=lead)
        if outcome == SEARCH_FULL:
            return Build(None, total, hold, route(), too_large=True)
        if outcome != SEARCH_DONE:
            return Build(None, total, hold, route(), timed_out=True)
        phi_search, start_search = (lead, other) if first == 0 else (other, lead)
        nodes = _corridor(other.settled(), phi_search.dist, start_search.dist, lead.state,
                          bound)
        phi = phi_search.dist[nodes]
        # Allowed(P): window offsets to corridor points of smaller phi with a free segment;
        # the grid edges among them are known from the bits above
        as26 = _as26(window)
        dims = np.array(shape, dtype=np.int64)
        if len(nodes) >= np.iinfo(np.int32).max:         # (the graph's 32-bit node indices)
            return Build(None, total, hold, route(), too_large=True)
        if lazy:                                   # checked in the same compiled pass
            # on the box of the nodes (the graph's region), not the world the searches ran in
            coords, lo, box_dims, cell_node, start_node, goal_node = node_box(
                nodes, dims, s_loc, g_loc)
            box = Region(region.lo + lo, region.lo + lo + box_dims - 1)
            wreach, wmasks = window_masks_
            indptr, e_dst, e_off, done = _window_rows_voxels(
                coords, cell_node.reshape(box.shape), phi, offs, as26, bits[nodes], occ, ptr,
                cells, boxes, base + m * lo, m, sat, wreach, wmasks, deadline, GROW_S_PER_EDGE)
            # what follows the rows (the graph's arrays, then the plan's exact cost to go) runs
            # without the clock, in time that grows with the edges: not begun if it would end
            # past the limit (the answer is then the grid route, in time)
            if not done or time.perf_counter() + TAIL_S_PER_EDGE * len(e_dst) > deadline:
                return Build(None, total, hold, route(), timed_out=True)
            start_node, goal_node = int(start_node), int(goal_node)
            if start_node < 0 or goal_node < 0:    # (the corridor holds both ends' routes)
                raise RuntimeError('the corridor misses the start or the goal')
            lo, hi = dims.copy(), np.zeros(3, dtype=np.int64)
            for e in ends:
                flat_box(e.settled(), dims, lo, hi)
            extent = Region(region.lo + lo, region.lo + hi)
            region = box
        else:
            coords = np.stack(np.unravel_index(nodes, shape), axis=1).astype(np.int64)
            cell_node = np.zeros(n, dtype=np.int64)
            cell_node[nodes] = np.arange(1, len(nodes) + 1)
            start_node, goal_node = int(cell_node[s_flat] - 1), int(cell_node[g_flat] - 1)
            strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
            known_src, known_dst, known_off, todo_src, todo_dst, todo_off = _window_pairs(
                coords, cell_node.reshape(shape), phi, offs, as26, bits, strides)
            longest = float(np.max(np.linalg.norm(offs, axis=1)))
            clear = np.zeros(n, dtype=bool)
            clear[nodes] = collision.points_clear(
                pts[nodes], collision.step_clearance(longest, grid.resolution))
            ok = collision.pairs_free(pts, nodes[todo_src], nodes[todo_dst], clear)
            e_src = np.concatenate([known_src, todo_src[ok]])
            e_dst = np.concatenate([known_dst, todo_dst[ok]])
            e_off = np.concatenate([known_off, todo_off[ok]])
            order = np.argsort(e_src, kind='stable')
            e_dst, e_off = e_dst[order], e_off[order]
            indptr = np.concatenate([[0], np.cumsum(np.bincount(e_src, minlength=len(nodes)))])
            extent = region
        dist = (grid.resolution * offset_lengths(window))[e_off]     # (one pass over edges)
        # (the nodes' flat indices are the world grid's when the searches ran on all of it)
        grid_flat = nodes if whole else np.ravel_multi_index(tuple((coords + region.lo).T),
                                                             grid.shape)
        graph = cls(points=grid.point(coords + region.lo), grid_flat=grid_flat, coords=coords,
                    phi=phi, indptr=indptr, indices=e_dst,
                    dist=dist, start_node=start_node, goal_node=goal_node, region=region,
                    cell_node=cell_node.reshape(region.shape),
                    order=np.argsort(phi, kind='stable'), extent=extent,
                    searched=int(ends[0].count + ends[1].count))
        return Build(graph, total, hold)


def _flat(idx, shape) -> int:
    """Return the flat (C order) index of the grid index ``idx`` in a box of ``shape``."""
    i, j, k = (int(v) for v in idx)
    return (i * shape[1] + j) * shape[2] + k


def _race(ends, targets, world, res, deadline, limit, meet, turn=4096, lead=3):
    """
    Run the searches ``ends`` toward their ``targets`` in turns of settled points.

    The one from the goal (``ends[0]``, whose distances are phi) settles ``lead`` times
    ``turn`` points a turn, the one from the start ``turn``.  Returns ``(i, outcome)``: the
    search that ended first (met: the route in ``meet`` is the shortest; paused at its
    target: a route; done: none exists) and how, or a time limit or ``limit`` that ended
    both (``meet`` then holds the route they met on, if any).
    """
    while True:
        for i in (0, 1):
            outcome = ends[i].resume(world, res, targets[i], targets[i], np.inf, deadline,
                                     limit, budget=turn * (lead if i == 0 else 1),
                                     other=ends[1 - i], meet=meet, side=i)
            if outcome != SEARCH_SLICED:
                return i, outcome


@dataclass
class Build:
    """
    The outcome of :meth:`GeodesicGraph.build`.

    ``graph`` (None when not built), ``total`` the shortest grid route [m] (inf: none in the
    region), ``hold`` the box of the routes no longer than it (None when the region is the
    whole grid), ``route`` that route's points [m] when no graph was built (None before it
    is known), ``timed_out`` whether the clock stopped the build,
    ``too_large`` whether a search reached its limit of grid points, ``weighted`` whether
    ``route`` is a weighted A*'s (a time limit's answer before the searches met).
    """

    graph: 'GeodesicGraph'
    total: float
    hold: 'Region'
    route: np.ndarray = None
    timed_out: bool = False
    too_large: bool = False
    weighted: bool = False
