"""
The geodesic layering's build, step by step: what :meth:`GeodesicGraph.build` runs.

:func:`decide_collisions` (the region's free points and grid edges, or the means to decide
them as the searches go), :class:`GridRoute` (the race of two A* searches for the shortest
grid route, the weighted A* of a time limit, the route), :func:`rows_on_voxels` and
:func:`rows_in_batch` (the Allowed rows of the corridor), and :class:`Build`, the outcome.
The graph itself and the build's order are in :mod:`aco_planner.core.layering.geodesic`.
"""

from dataclasses import dataclass
import time
from typing import NamedTuple, Optional

import numpy as np

from .allowed_rows import (as26_index, flat_view, kept_window_masks, node_box, window_offsets,
                           window_pairs, window_rows_voxels)
from .tube import build_tube, sight_line
from ..blocks import gather, is_paged, scatter
from ..grid.region import Region
from ..objective import LENGTHS
from ..search.kernels import (backtrack, BLOCKED, edge_bits, EDGE_WORD, flat_box, FREE,
                              grid_pairs, HALF_26, kept_search_masks, OFFSETS_26, SEARCH_DONE,
                              SEARCH_FULL, SEARCH_MET, SEARCH_PAUSED, SEARCH_SLICED,
                              SEARCH_TIMED_OUT)
from ..search.state import Search, SearchMemory, SearchWorld, sparse_zeros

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


class Decisions(NamedTuple):
    """The collision decisions a build starts from (:func:`decide_collisions`)."""

    world: SearchWorld
    lazy: bool                  # decided as the searches reach them (one voxel bitmap)
    memory: object              # the SearchMemory whose arrays the searches use (or None)
    pts: np.ndarray             # (batch: every region point [m]; lazy: None)
    offs: np.ndarray            # the window's offsets
    window_masks: tuple         # (lazy) the Allowed rows' kept masks


def decide_collisions(grid, region, collision, window, memory, start_idx, goal_idx,
                      objective=None) -> Decisions:
    """
    Return the free points and grid edges of ``region``, or the means to decide them lazily.

    On a world of one voxel bitmap aligned with the grid they are decided as the searches
    reach them, from the cells each move touches (and kept in ``memory`` for the next
    plans); otherwise all at once here, by the world's batched checks.
    """
    shape, n = region.shape, region.size
    sub_origin = grid.point(region.lo)           # the region's grid point (0, 0, 0) [m]
    offs = window_offsets(window)
    vox = collision.sole_voxel_grid()
    # the stencils and their masks depend on the world and the window alone: kept with the
    # world's search arrays
    setups = memory.setups if memory is not None and memory.n == n else {}
    if window not in setups:
        moves = np.concatenate([np.zeros((1, 3), np.int64), OFFSETS_26, offs])
        sten = None if vox is None else vox.stencils(sub_origin, grid.resolution, moves,
                                                     collision.radius)
        setups[window] = (sten, None, None) if sten is None else (
            sten, kept_search_masks(sten[0], sten[1], sten[4]),
            kept_window_masks(sten[0], sten[1], len(offs)))
    sten, search_masks, window_masks = setups[window]
    lazy = sten is not None
    kept = lazy and memory is not None and memory.n == n
    if lazy and not kept:
        # arrays of this build alone (paged on a large grid, as the planner's are)
        memory = SearchMemory(n, shape=shape)
    if lazy:
        checked, bits, free = memory.checked, memory.bits, memory.free
    else:
        memory = None
        checked = sparse_zeros(n, EDGE_WORD)
        bits = sparse_zeros(n, EDGE_WORD)          # bit d: the edge along OFFSETS_26[d]
    if lazy:
        ptr, cells, boxes, base, m, sat = sten
        occ, (reach, masks), pts = vox.occ, search_masks, None
    else:
        idx3 = np.indices(shape).reshape(3, -1).T
        pts = sub_origin + grid.resolution * idx3
        free = np.where(collision.points_free(pts), FREE, BLOCKED).astype(np.int8)
        occ = np.zeros((1, 1, 1), np.uint8)
        ptr, cells, boxes, base, m = (np.zeros(1, np.int64), np.zeros((0, 3), np.int64),
                                      np.zeros((0, 6), np.int64), np.zeros(3, np.int64), 1)
        sat = np.zeros((1, 1, 1), np.int32)
        reach, masks = -1, np.zeros((0, 1), np.int64)
    s_flat = flat_index(np.asarray(start_idx) - region.lo, shape)
    g_flat = flat_index(np.asarray(goal_idx) - region.lo, shape)
    # the snapped points are known free
    scatter(free if is_paged(free) else free.reshape(-1), np.array([s_flat, g_flat]), FREE)
    free3 = free if is_paged(free) else free.reshape(shape)
    if not lazy:
        # a point whose ball of radius r + (longest grid edge) is free has all its grid edges
        # free: the batch test checks only the edges of the other points
        src, dst, direction = grid_pairs(free3, HALF_26)
        clear = collision.points_clear(pts, collision.step_clearance(np.sqrt(3.0),
                                                                     grid.resolution))
        ok = collision.pairs_free(pts, src, dst, clear)
        bits = edge_bits(src, dst, direction, ok, n)
        checked[:] = (np.int64(1) << 26) - 1
    costs = LENGTHS if objective is None else objective.costs(region)
    world = SearchWorld(free3, checked, bits, occ, ptr, cells, boxes, base, m, sat, reach,
                        masks, costs)
    return Decisions(world, lazy, memory, pts, offs, window_masks)


class GridRoute:
    """
    The shortest grid route of a build: two A* searches that take turns, one from each end.

    Which one settles fewer points depends on the map, by orders of magnitude: a route is
    known once they meet, the shortest once the smallest key of one reaches its length (or
    one settles its target); that one (``lead``), resumed with the corridor's bound, settles
    exactly the points of d + octile <= bound with their exact distance d; the other search
    of the race, gone on as a Dijkstra over what a corridor route may reach (what it settled
    in the race is exact), then gives the other distance.  phi is the one from the goal.
    """

    def __init__(self, grid, region, collision, start_idx, goal_idx, dec: Decisions, memory):
        self.grid, self.region, self.collision = grid, region, collision
        self.dec, self.world = dec, dec.world
        self.shape = region.shape
        self.dims = np.array(self.shape, np.int64)
        self.res = grid.resolution
        self.s_loc = np.asarray(start_idx) - region.lo
        self.g_loc = np.asarray(goal_idx) - region.lo
        self.s_flat = flat_index(self.s_loc, self.shape)
        self.g_flat = flat_index(self.g_loc, self.shape)
        n = region.size
        self.new_search = (dec.memory.search if dec.memory is not None else
                           (lambda source: Search(n, source)))
        self.ends = (self.new_search(self.g_flat), self.new_search(self.s_flat))
        self.targets = (self.s_flat, self.g_flat)       # toward the start, the goal
        self.meet = np.full(3, -1.0)
        self.first = 0
        self.outcome = None
        self.total = np.inf
        self.tube = None                                # (mask, shift) once cut to a tube

    @property
    def lead(self):
        """Return the search that ended the race."""
        return self.ends[self.first]

    @property
    def target(self) -> int:
        """Return the lead search's target."""
        return self.targets[self.first]

    def points(self, flat):
        """Return the positions [m] of region points by flat index."""
        return (self.grid.point(self.region.lo)
                + self.res * np.stack(np.unravel_index(flat, self.shape), axis=1))

    def search(self, deadline, soft, limit):
        """
        Run the race; return a :class:`Build` when it ends the build, None when a route is known.

        The race has ``RACE_SHARE`` of the time left (or until ``soft``); if the searches have
        not met by then, a weighted A* takes the rest for a route (the time limit's answer).
        """
        now = time.perf_counter()
        soft = now + RACE_SHARE * (deadline - now) if soft is None else min(soft, deadline)
        w, res, meet = self.world, self.res, self.meet
        first, outcome = race(self.ends, self.targets, w, res, soft, limit, meet)
        if outcome == SEARCH_TIMED_OUT and meet[0] >= 0.0 and soft < deadline:
            first, outcome = race(self.ends, self.targets, w, res, deadline, limit, meet)
        self.first, self.outcome = first, outcome
        if outcome == SEARCH_TIMED_OUT and meet[0] < 0.0:
            # no route known: a weighted A* from the start, on the third search's arrays
            quick = self.new_search(self.s_flat)
            got = quick.resume(w, res, self.g_flat, self.g_flat, np.inf, deadline, limit,
                               weight=QUICK_WEIGHT)
            if got == SEARCH_PAUSED:
                route = self.points(backtrack(quick.dist, quick.state, w.bits, self.s_flat,
                                              self.g_flat, self.dims, res, w.costs))
                return Build(None, np.inf, None, route, timed_out=True, weighted=True)
            if got == SEARCH_DONE:       # it ran out of points: no route exists
                return Build(None, np.inf, None)
        if outcome == SEARCH_TIMED_OUT:
            return Build(None, np.inf, None, self.route(), timed_out=True)
        if outcome == SEARCH_FULL:
            return Build(None, np.inf, None, self.route(), too_large=True)
        if outcome not in (SEARCH_PAUSED, SEARCH_MET):
            return Build(None, np.inf, None)
        self.total = (self.lead.at(self.target) if outcome == SEARCH_PAUSED
                      else float(meet[0]))
        return None

    def in_tube(self, bound, deadline, limit, radius):
        """
        Search the corridor again inside the tube around the race's route; return the outcome.

        The tube (:mod:`aco_planner.core.layering.tube`) holds the points within ``radius``
        cells of the grid route and of its line of sight.  Both searches start
        again, the lead as the A* with the corridor's ``bound``, then the other as the
        Dijkstra that the lead's distances prune, as the corridor's first searches do.
        """
        route = self.route()
        origin = self.grid.point(self.region.lo)
        cut = sight_line(route, self.collision.segments_free)
        lines = [(route - origin) / self.res, (np.asarray(cut, float) - origin) / self.res]
        self.tube = build_tube(lines, self.shape, radius)
        for e in self.ends:
            e.restart()
        w, res, lead = self.world, self.res, self.lead
        outcome = lead.resume(w, res, -1, self.target, bound, deadline, limit, tube=self.tube)
        if outcome == SEARCH_DONE:
            other = self.ends[1 - self.first]
            outcome = other.resume(w, res, -1, -1, bound, deadline, limit, h=lead,
                                   tube=self.tube)
        return outcome

    def route(self):
        """
        Return the points [m] of the grid route known, start -> goal.

        None before the searches have met or one has settled its target: built only for an
        answer without a graph.
        """
        bits, dims, res, meet = self.world.bits, self.dims, self.res, self.meet
        if self.outcome == SEARCH_PAUSED:        # the lead settled its target: its own route
            lead = self.ends[self.first]
            flat = backtrack(lead.dist, lead.state, bits, self.targets[1 - self.first],
                             self.targets[self.first], dims, res,
                             self.world.costs)      # source -> target
            return self.points(flat[::-1] if self.first == 0 else flat)
        if meet[0] >= 0.0:           # the two searches met: the route through the meeting
            costs = self.world.costs
            half_g = backtrack(self.ends[0].dist, self.ends[0].state, bits, self.g_flat,
                               int(meet[1]), dims, res, costs)
            half_s = backtrack(self.ends[1].dist, self.ends[1].state, bits, self.s_flat,
                               int(meet[2]), dims, res, costs)
            return self.points(np.concatenate([half_s, half_g[::-1][int(meet[1] == meet[2]):]]))
        return None


class AllowedRows(NamedTuple):
    """A graph's Allowed rows and where its nodes lie."""

    coords: np.ndarray          # every node's index in ``region``
    cell_node: np.ndarray       # 1 + the node of every region point, 0 elsewhere
    start_node: int
    goal_node: int
    indptr: np.ndarray
    e_dst: np.ndarray
    e_off: np.ndarray           # the window offset of every edge
    region: Region              # the box of the graph's nodes' coordinates
    extent: Region              # the box of the points whose collisions the build decided


def rows_on_voxels(b: GridRoute, nodes, phi, window, deadline) -> Optional[AllowedRows]:
    """
    Return the Allowed rows on a voxel world, checked in the rows' own compiled pass.

    The rows are built on the box of the nodes (the graph's region), not the world the
    searches ran in.  None when the clock stops them, or when what follows them (the graph's
    arrays, then the plan's exact cost to go, run without the clock in time that grows with
    the edges) would end past ``deadline``: the answer is then the grid route, in time.
    """
    w, region = b.world, b.region
    coords, lo, box_dims, cell_node, start_node, goal_node = node_box(
        nodes, b.dims, b.s_loc, b.g_loc)
    box = Region(region.lo + lo, region.lo + lo + box_dims - 1)
    wreach, wmasks = b.dec.window_masks
    indptr, e_dst, e_off, done = window_rows_voxels(
        coords, cell_node, flat_view(cell_node), phi, b.dec.offs, as26_index(window),
        gather(w.bits, nodes),
        (w.occ, w.ptr, w.cells, w.boxes, w.base + w.m * lo, w.m, w.sat, wreach, wmasks),
        float(deadline), GROW_S_PER_EDGE)
    if not done or time.perf_counter() + TAIL_S_PER_EDGE * len(e_dst) > deadline:
        return None
    start_node, goal_node = int(start_node), int(goal_node)
    if start_node < 0 or goal_node < 0:    # (the corridor holds both ends' routes)
        raise RuntimeError('the corridor misses the start or the goal')
    lo, hi = b.dims.copy(), np.zeros(3, dtype=np.int64)
    for e in b.ends:
        flat_box(e.settled(), b.dims, lo, hi)
    return AllowedRows(coords, cell_node, start_node, goal_node, indptr, e_dst, e_off, box,
                       Region(region.lo + lo, region.lo + hi))


def rows_in_batch(b: GridRoute, nodes, phi, window, deadline) -> AllowedRows:
    """Return the Allowed rows where every point was decided before: one batched check."""
    shape, n, w = b.shape, b.region.size, b.world
    offs, pts, collision = b.dec.offs, b.dec.pts, b.collision
    coords = np.stack(np.unravel_index(nodes, shape), axis=1).astype(np.int64)
    cell_node = np.zeros(n, dtype=np.int64)
    cell_node[nodes] = np.arange(1, len(nodes) + 1)
    start_node, goal_node = int(cell_node[b.s_flat] - 1), int(cell_node[b.g_flat] - 1)
    strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
    known_src, known_dst, known_off, todo_src, todo_dst, todo_off = window_pairs(
        coords, cell_node.reshape(shape), phi, offs, as26_index(window), w.bits, strides)
    longest = float(np.max(np.linalg.norm(offs, axis=1)))
    clear = np.zeros(n, dtype=bool)
    clear[nodes] = collision.points_clear(
        pts[nodes], collision.step_clearance(longest, b.grid.resolution))
    ok = collision.pairs_free(pts, nodes[todo_src], nodes[todo_dst], clear)
    e_src = np.concatenate([known_src, todo_src[ok]])
    e_dst = np.concatenate([known_dst, todo_dst[ok]])
    e_off = np.concatenate([known_off, todo_off[ok]])
    order = np.argsort(e_src, kind='stable')
    indptr = np.concatenate([[0], np.cumsum(np.bincount(e_src, minlength=len(nodes)))])
    return AllowedRows(coords, cell_node, start_node, goal_node, indptr, e_dst[order],
                       e_off[order], b.region, b.region)


def flat_index(idx, shape) -> int:
    """Return the flat (C order) index of the grid index ``idx`` in a box of ``shape``."""
    i, j, k = (int(v) for v in idx)
    return (i * shape[1] + j) * shape[2] + k


def race(ends, targets, world, res, deadline, limit, meet, turn=256, most=16384, share=2.0):
    """
    Run the searches ``ends`` toward their ``targets`` in turns of settled points.

    A turn settles ``turn`` points, doubled every second turn up to ``most``, and goes to the
    search whose heap is the smaller (Pohl's cardinality rule: the front that grows slower)
    while it has settled at most ``share`` times what the other has, plus a turn; else to the
    other.  A search that wanders (from an end in a pocket) so settles at most about
    ``share`` times what the other needs, whichever front is the smaller, and a long race
    takes few turns.  Returns ``(i, outcome)``: the search that ended first (met: the route in
    ``meet`` is the shortest; paused at its target: a route; done: none exists) and how, or a
    time limit or ``limit`` that ended both (``meet`` then holds the route they met on, if
    any).  ``ends[0]`` is the one from the goal (its distances are phi).
    """
    turns = 0
    while True:
        i = 0 if ends[0].size <= ends[1].size else 1
        if ends[i].count > share * ends[1 - i].count + turn:
            i = 1 - i
        outcome = ends[i].resume(world, res, targets[i], targets[i], np.inf, deadline,
                                 limit, budget=turn, race=(ends[1 - i], meet, i))
        if outcome != SEARCH_SLICED:
            return i, outcome
        turns += 1
        if turns % 2 == 0:
            turn = min(2 * turn, most)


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

    graph: object                  # a GeodesicGraph
    total: float
    hold: 'Region'
    route: np.ndarray = None
    timed_out: bool = False
    too_large: bool = False
    weighted: bool = False
