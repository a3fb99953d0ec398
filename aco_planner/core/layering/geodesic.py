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
(:func:`race`).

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
from typing import NamedTuple

import numpy as np

from . import tube as tubes
from .allowed_rows import offset_lengths
from .geodesic_build import (Build, decide_collisions, GridRoute, rows_in_batch,
                             rows_on_voxels)
from ..blocks import is_paged
from ..grid.region import ellipse_region, Region
from ..grid.workspace import Grid
from ..method.colony import ColonyGraph
from ..method.colony_loops import dag_cost_to_go
from ..search.kernels import SEARCH_DONE, SEARCH_FULL
from ..search.state import corridor_bound, corridor_nodes, SearchMemory


# a route of at least this many tube radii whose tube holds more than tube.MIN_POINTS points
# is searched inside its tube at once (GeodesicGraph.build)
FIRST_TUBE_LENGTHS = 100


class Corridor(NamedTuple):
    """
    The corridor a geodesic graph spans.

    ``window``: the grid steps of a move; ``slack``: routes up to (1 + slack) times the
    shortest; ``extra``: grid steps added to the bound
    (:func:`~aco_planner.core.search.state.corridor_bound`).
    """

    window: int
    slack: float
    extra: float = 0.0
    tube: float = 0.0           # cells; 0: the whole corridor (:mod:`.tube`)


def _corridor_searches(b, corridor: Corridor, total, bound, deadline, limit):
    """
    Run the corridor's two searches after the race; return their outcome and whether tubed.

    The lead, resumed with the corridor's ``bound``, then the other end's search as the
    Dijkstra that the lead's distances prune; past a tube's worth of points (with
    ``corridor.tube``) both again inside the tube, or there at once on a long route.
    """
    cells = total / b.res
    cap = limit if corridor.tube <= 0 else min(limit, tubes.tube_budget(cells, corridor.tube))
    other = b.ends[1 - b.first]
    # a long route whose tube holds more than MIN_POINTS is cut to it at once: over open
    # ground its corridor is wider than the tube (the grid's ties widen it with the
    # route's length), and the tube's worth of points would be searched in vain first
    first_tube = (corridor.tube > 0 and tubes.MIN_POINTS < cap < limit
                  and cells >= FIRST_TUBE_LENGTHS * corridor.tube)
    outcome = (SEARCH_FULL if first_tube else
               b.lead.resume(b.world, b.res, -1, b.target, bound, deadline, cap))
    if outcome == SEARCH_DONE:
        # the other end's distances only where d + d_lead can stay within the bound: the
        # other search of the race goes on as that Dijkstra (what it settled is exact)
        other.rekey(b.lead, bound)
        outcome = other.resume(b.world, b.res, -1, -1, bound, deadline, cap, h=b.lead)
    tubed = first_tube or (outcome == SEARCH_FULL and cap < limit
                           and max(b.lead.count, other.count) >= cap)
    if tubed:             # the corridor holds more than the tube: both again inside it
        outcome = b.in_tube(bound, deadline, limit, corridor.tube)
    return outcome, tubed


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
    build_times : dict
        The build's steps [s]: ``route`` (the collision setup and the race for the shortest
        grid route), ``corridor`` (the corridor's searches and nodes), ``rows`` (the Allowed
        rows and the graph's arrays); handed once to the plan that built the graph
        (:meth:`take_build_times`), empty afterwards.
    tube : float
        The radius [cells] of the tube around the route the graph was cut to
        (:mod:`aco_planner.core.layering.tube`; 0: the whole corridor).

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
    tube: float = 0.0
    build_times: dict = None

    def __post_init__(self):
        if self.extent is None:
            self.extent = self.region
        if self.build_times is None:
            self.build_times = {}
        # 32-bit targets (a graph has fewer than 2^31 nodes): the compiled loops see one type,
        # and a graph of tens of millions of edges holds 4 bytes an edge less
        self.indices = np.asarray(self.indices, dtype=np.int32)

    def take_build_times(self) -> dict:
        """Return :attr:`build_times` and empty it: a plan on the kept graph built none."""
        times, self.build_times = self.build_times, {}
        return times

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
        dag_cost_to_go(self.order, self.indptr, self.indices, self.dist, self.goal_node,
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
    def build(cls, grid: Grid, region: Region, collision, start_idx, goal_idx,
              corridor: Corridor, deadline: float = np.inf, limit: int = 2 ** 62,
              memory: SearchMemory = None, soft=None, objective=None) -> 'Build':
        """
        Build the graph between grid indices ``start_idx`` and ``goal_idx`` in ``region``.

        ``corridor`` (:class:`Corridor`): its window, slack and extra.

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
        time that is left: ``timed_out``, with that ``route``.  ``objective`` (an
        :class:`~aco_planner.core.objective.Objective`; default: lengths) gives every edge its
        cost: the searches, phi, the corridor and the Allowed rows' ``dist`` are costs.

        The steps: the collision decisions (:func:`decide_collisions`), the shortest grid route
        (:class:`GridRoute`), the corridor, the Allowed rows (:func:`rows_on_voxels` where the
        searches decided the collisions, :func:`rows_in_batch` otherwise).
        """
        window, slack, extra = corridor.window, corridor.slack, corridor.extra
        t0 = time.perf_counter()
        decided = decide_collisions(grid, region, collision, window, memory, start_idx,
                                    goal_idx, objective)
        b = GridRoute(grid, region, collision, start_idx, goal_idx, decided, memory)
        early = b.search(deadline, soft, limit)
        if early is not None:
            return early
        total = b.total
        # no route leaves a region that is the whole grid: its box is needed elsewhere only
        whole = region.size == grid.size
        hold = (None if whole else
                ellipse_region(grid, grid.point(start_idx), grid.point(goal_idx), total))
        if hold is not None and not region.contains(hold):
            return Build(None, total, hold, b.route())
        bound = corridor_bound(total, slack, extra * grid.resolution)
        t1 = time.perf_counter()
        raced = int(b.ends[0].count + b.ends[1].count)
        outcome, tubed = _corridor_searches(b, corridor, total, bound, deadline, limit)
        other = b.ends[1 - b.first]
        if outcome == SEARCH_FULL:
            return Build(None, total, hold, b.route(), too_large=True)
        if outcome != SEARCH_DONE:
            return Build(None, total, hold, b.route(), timed_out=True)
        phi_search, start_search = (b.lead, other) if b.first == 0 else (other, b.lead)
        nodes = corridor_nodes(other.settled(), phi_search.dist, start_search.dist,
                               b.lead.state, bound)
        if len(nodes) >= np.iinfo(np.int32).max:         # (the graph's 32-bit node indices)
            return Build(None, total, hold, b.route(), too_large=True)
        phi = phi_search.dists(nodes)
        # the nodes in phi order, the goal first: the rows an ant walks through one after
        # another, and those of the exact cost to go, lie near one another in memory
        by = np.argsort(phi, kind='stable')
        nodes, phi = nodes[by], phi[by]
        t2 = time.perf_counter()
        # Allowed(P): window offsets to corridor points of smaller phi with a free segment;
        # the grid edges among them are known from the searches' bits
        rows = (rows_on_voxels if b.dec.lazy else rows_in_batch)(b, nodes, phi, window, deadline)
        if rows is None:
            return Build(None, total, hold, b.route(), timed_out=True)
        dist = (grid.resolution * offset_lengths(window))[rows.e_off]   # (one pass over edges)
        # (the nodes' flat indices are the world grid's when the searches ran on all of it)
        region = rows.region
        grid_flat = nodes if whole else np.ravel_multi_index(
            tuple((rows.coords + region.lo).T), grid.shape)
        if objective is not None and objective.weighted:
            # the edges' costs (the objective's): P's row to its Allowed points
            dist = objective.edge_costs(dist, np.repeat(grid_flat, np.diff(rows.indptr)),
                                        grid_flat[rows.e_dst])
        graph = cls(points=grid.point(rows.coords + region.lo), grid_flat=grid_flat,
                    coords=rows.coords, phi=phi, indptr=rows.indptr, indices=rows.e_dst,
                    dist=dist, start_node=rows.start_node, goal_node=rows.goal_node,
                    region=region, cell_node=rows.cell_node if is_paged(rows.cell_node)
                    else rows.cell_node.reshape(region.shape),
                    order=np.arange(len(phi)), extent=rows.extent,
                    searched=int(b.ends[0].count + b.ends[1].count) + (raced if tubed else 0),
                    tube=float(corridor.tube) if tubed else 0.0)
        graph.build_times = {'route': t1 - t0, 'corridor': t2 - t1,
                             'rows': time.perf_counter() - t2}
        return Build(graph, total, hold)
