"""
The geodesic layering's graphs of one world: built in regions, kept for the next plans.

:class:`GeodesicGraphs` belongs to a :class:`~aco_planner.core.planner.Planner`: it builds a
plan's graph (:meth:`GeodesicGraphs.graph`: the region of interest, grown while it may cut a
shorter route off, or on a voxel world the whole world), keeps the last few graphs for the
next plans (within an edge budget), and holds the searches' arrays that the plans on a voxel
world share (:class:`~aco_planner.core.search.state.SearchMemory`).
"""

import threading
import weakref

import numpy as np

from .geodesic import Corridor, GeodesicGraph
from .plan_graph import LayeringError
from ..grid.region import box_region, ellipse_region, Region
from ..result import PlanStatus
from ..search.state import SearchMemory

# the graphs kept for the next plans hold at most this many Allowed edges per
# max_grid_points in all (about 16 bytes each): a few large graphs of long routes on a big
# map would otherwise stay resident beside the searches' arrays
KEPT_EDGES_PER_POINT = 2
# a voxel world of at most this many grid points maps its searches' arrays whole (72
# MB): its plans then take no page faults; a larger one maps the pages its searches touch
RESIDENT_POINTS = 2_000_000
# a renewal waits at most this long for the freeing thread to drop the old arrays (it takes
# microseconds; the bound is for a reference to them that something else still holds)
RELEASE_WAIT_S = 1.0


class GeodesicGraphs:
    """
    The geodesic graphs of one world (grid and collision world), and the arrays they share.

    ``kept`` maps a plan's inputs (start and goal grid points and settings) to its
    ``(graph, region, error)``, the last four and within the edge budget; ``memory`` is the
    :class:`SearchMemory` of the voxel searches (made on first use).  ``lock`` is the
    planner's, shared with its other caches.
    """

    def __init__(self, grid, collision, lock, capacity=None):
        self.grid = grid
        self.collision = collision
        self.capacity = capacity             # the points paged search arrays may hold
        self.kept = {}                       # a few recent geodesic graphs, by their inputs
        self.memory = None                   # the voxel searches' arrays
        self._lazy = None                    # whether they decide collisions from voxel cells
        self._lock = lock

    def voxel_searches(self) -> bool:
        """Whether the geodesic searches decide collisions from one voxel bitmap's cells."""
        if self._lazy is None:              # the world's and the grid's: decided once
            vox = self.collision.sole_voxel_grid()
            self._lazy = vox is not None and vox.stencils(
                self.grid.origin, self.grid.resolution, np.zeros((1, 3), np.int64),
                self.collision.radius) is not None
        return self._lazy

    def first_region(self, s_idx, g_idx, cfg) -> Region:
        """
        Return the first region of the geodesic layering between two grid indices.

        The start-goal box plus ``region_margin`` cells, and the box of every route up to
        ``1 + geodesic_slack`` times the shortest route in free space.
        """
        g = self.grid
        free_space = _octile_length(s_idx, g_idx) * g.resolution
        return box_region(g, s_idx, g_idx, max(int(cfg.graph.region_margin), 1)).union(
            ellipse_region(g, g.point(s_idx), g.point(g_idx),
                           (1.0 + cfg.graph.geodesic_slack) * free_space))

    def graph(self, s_idx, g_idx, cfg, deadline: float = np.inf,
              objective=None):
        """
        Return ``(graph, region, error)`` of the geodesic layering between two grid indices.

        The region starts as the start-goal box plus ``region_margin`` cells (and the box of
        the routes up to ``1 + geodesic_slack`` times the free-space distance); its margin is
        doubled while it holds no route, and it is grown to the box of the ellipsoid of routes
        no longer than the shortest grid route found, so that no shorter route leaves it.  On
        a voxel world the region is the whole world from the start, the searches run on the
        world's :class:`SearchMemory` and settle at most ``max_grid_points`` points.
        ``graph`` is None (and ``error``
        says why) when no route exists, or the region (on other worlds) or the searches (on a
        voxel world) exceed ``max_grid_points``; ``error`` is then a :class:`LayeringError`,
        whose ``status`` is NO_VALID_PATH (a search proved that no route exists), TOO_LARGE,
        or TIMEOUT when the clock passed ``deadline`` (a ``time.perf_counter()`` value)
        during the build; its ``route`` is then the points [m] of the last grid route the
        searches found (where they met, or in a smaller region before the one that timed
        out).  Results that timed out are not kept.  ``objective``: the edges' costs
        (:class:`~aco_planner.core.objective.Objective`; default: lengths).
        """
        lay, limits = cfg.graph, cfg.limits
        window = lay.max_lateral_step if lay.max_lateral_step >= 1 else 2
        key = (tuple(int(v) for v in s_idx), tuple(int(v) for v in g_idx), window,
               lay.geodesic_slack, lay.geodesic_extra, lay.geodesic_tube, lay.region_margin,
               limits.max_grid_points,
               () if objective is None else objective.key,
               0.0 if objective is None else objective.reach)
        budget = KEPT_EDGES_PER_POINT * cfg.limits.max_grid_points
        with self._lock:
            got = self.kept.get(key)
            if got is None:
                # a new graph is built: the kept ones beyond the budget go first (the newest
                # too, kept for its own query's replanning), not after it beside the new one
                self._evict(budget, keep_newest=False)
        if got is not None:
            return got
        g = self.grid
        world = Region(np.zeros(3, dtype=np.int64), np.asarray(g.shape, dtype=np.int64) - 1)
        margin = max(int(cfg.graph.region_margin), 1)
        # on a voxel world, where the searches decide collisions as they go, the region is
        # the whole world (max_grid_points bounds the points the searches settle), on the
        # arrays of the world's SearchMemory: its memory follows the points touched, and the
        # collision decisions of earlier plans serve again; elsewhere a box of the world,
        # grown while it may cut routes off
        lazy = self.voxel_searches()
        region = world if lazy else self.first_region(s_idx, g_idx, cfg)
        route = None                        # the last grid route found, for a time limit
        while True:
            if not lazy and region.size > cfg.limits.max_grid_points:
                out = (None, region, LayeringError(
                    PlanStatus.TOO_LARGE, f'the region {list(region.shape)} has {region.size} '
                    f'grid points, more than max_grid_points = {cfg.limits.max_grid_points}'))
                break
            built, full, capacity = self._build_in(region, s_idx, g_idx, window, cfg, deadline,
                                                   lazy, objective)
            if isinstance(built, LayeringError):
                return None, region, built
            if built.graph is not None:
                out = (built.graph, region, None)
                break
            if built.route is not None:
                route = built.route         # a collision-free route, if not the shortest
            if built.timed_out:
                known = ('' if route is None else
                         "; the answer is a weighted A*'s route (the searches for the shortest "
                         'had not met by half of the time)' if built.weighted else
                         '; the answer is the shortest grid route the searches found')
                return None, region, LayeringError(
                    PlanStatus.TIMEOUT, f'max_planning_time {limits.max_planning_time} s ran out '
                    f'while building the graph in the region {list(region.shape)}{known}',
                    route=route)
            if built.too_large:
                known = ('' if route is None else
                         '; the answer is the grid route the searches found')
                what = (f'the searches filled the {capacity:,} grid points that '
                        f'max_memory_mb leaves their paged arrays' if full else
                        f'the searches would settle more than max_grid_points = '
                        f'{cfg.limits.max_grid_points} grid points')
                out = (None, region, LayeringError(PlanStatus.TOO_LARGE, what + known,
                                                   route=route))
                break
            if built.hold is not None and not region.contains(built.hold):
                region = region.union(built.hold)  # a shorter route may leave the region
                continue
            if world.contains(region) and region.contains(world):
                out = (None, region, LayeringError(
                    PlanStatus.NO_VALID_PATH,
                    'no collision-free route joins start and goal in the world'))
                break
            margin *= 2
            region = region.union(box_region(g, s_idx, g_idx, margin))
        with self._lock:
            self.kept[key] = out
            self._evict(budget, keep_newest=True)
        return out

    def _build_in(self, region, s_idx, g_idx, window, cfg, deadline, lazy, objective):
        """
        Build the graph in ``region`` (:meth:`GeodesicGraph.build`) on the searches' arrays.

        Returns ``(Build, whether the paged arrays overflowed, their capacity)``, or a
        :class:`LayeringError` first when the arrays could not be mapped.
        """
        g = self.grid
        try:
            memory = self.take_memory(cfg.limits.max_grid_points) if lazy else None
            if lazy and memory is None:   # another plan holds the world's: its own
                memory = SearchMemory(g.size, shape=g.shape, capacity=self.capacity)
                memory.take()
        except OSError as exc:            # (the system refused the arrays' mapping)
            return LayeringError(
                PlanStatus.TOO_LARGE, f"the searches' arrays could not be mapped "
                f'({exc.strerror or exc}); lower max_memory_mb or raise the resolution'), False, 0
        try:
            corridor = Corridor(window, cfg.graph.geodesic_slack, cfg.graph.geodesic_extra,
                                cfg.graph.geodesic_tube)
            built = GeodesicGraph.build(g, region, self.collision, s_idx, g_idx, corridor,
                                        deadline,
                                        limit=cfg.limits.max_grid_points if lazy else 2 ** 62,
                                        memory=memory, objective=objective)
            full = memory is not None and memory.overflowed
        finally:
            if memory is not None:
                memory.release()
        return built, full, (0 if memory is None else memory.capacity)

    def adopt(self, previous: 'GeodesicGraphs', changed_points, cell: float) -> int:
        """
        Keep the graphs of ``previous`` (the same grid, before a world change) it cannot touch.

        A graph is kept when no changed cell (centres ``changed_points``, cubes of edge
        ``cell``) comes within its extent grown by the robot radius, one window of moves, a
        grid step and its clearance: building it again would give the same graph.  Returns
        how many.
        """
        with previous._lock:
            entries = list(previous.kept.items())
        kept = 0
        for key, (graph, region, why) in entries:
            if graph is None:
                continue
            lo, hi = graph.extent.bounds(self.grid)
            # (a graph of costs reads the obstacles within its objective's reach too)
            pad = (self.collision.radius + self.grid.resolution * (key[2] + 1) + 0.5 * cell
                   + key[-1])         # (key[-1]: the objective's reach)
            if not np.any(np.all((changed_points >= lo - pad) & (changed_points <= hi + pad),
                                 axis=1)):
                with self._lock:
                    self.kept[key] = (graph, region, why)
                kept += 1
        return kept

    def _evict(self, budget, keep_newest):
        """
        Drop the oldest kept graphs (the caller holds the lock).

        What stays: the last four, and of those as many of the newest as hold at most
        ``budget`` Allowed edges in all; with ``keep_newest`` the newest whatever its size.
        """
        least = 1 if keep_newest else 0
        while len(self.kept) > 4 or (len(self.kept) > least and sum(
                0 if got[0] is None else got[0].edge_count
                for got in self.kept.values()) > budget):
            self.kept.pop(next(iter(self.kept)))

    def map_memory(self):
        """Make the resident :class:`SearchMemory` of a small voxel world now (at load)."""
        with self._lock:
            if (self.memory is None and self.grid.size <= RESIDENT_POINTS
                    and self.voxel_searches()):
                self.memory = SearchMemory(self.grid.size, resident=True,
                                           shape=self.grid.shape, capacity=self.capacity)

    def take_memory(self, budget: int):
        """
        Return the world's :class:`SearchMemory`, taken for one build (None while it is held).

        It is made anew once its searches have settled more than ``budget`` points since it
        was made, which gives its memory back: in a thread of its own (unmapping a gigabyte
        of pages takes a third of a second here, which is not the plan's), which has dropped
        the old arrays before this plan goes on.  Their one ``munmap`` then runs without the
        GIL, so this plan's compiled loops (which hold it) cannot put it off until the new
        arrays are filled too, a peak of both.  The new arrays are mapped first: a mapping
        made during the ``munmap`` waits for it (the kernel's lock of the address space;
        50-65 ms here on the tiled map, against 3-6 ms this way).  On a grid of at most
        ``RESIDENT_POINTS`` points its arrays are mapped whole when made (36 bytes a
        point) and kept: the plans then take no page faults.
        """
        with self._lock:
            ws = self.memory
            if ws is not None and (ws.resident or ws.settled <= budget) and not ws.worn:
                return ws if ws.take() else None
            if ws is not None and not ws.take():
                return None               # another plan holds them: renewed after it
            new = SearchMemory(self.grid.size, resident=self.grid.size <= RESIDENT_POINTS,
                               shape=self.grid.shape, capacity=self.capacity)
            if ws is not None:
                ws.release()
                # the thread's reference is the last; this plan goes on once the thread has
                # dropped it (its arrays' munmap follows in that thread)
                dropped = threading.Event()
                weakref.finalize(ws, dropped.set)
                held, self.memory = [ws], None
                del ws
                threading.Thread(target=_let_go, args=(held,), daemon=True,
                                 name='aco_planner-free').start()
                dropped.wait(RELEASE_WAIT_S)  # (unless a reference outlives the plans)
            self.memory = new
            new.take()
            return new


def _octile_length(a, b) -> float:
    """Return the 26-connected free-space distance between grid indices, in cells."""
    d = np.sort(np.abs(np.asarray(a) - np.asarray(b)))[::-1]
    return float(np.sqrt(3.0) * d[2] + np.sqrt(2.0) * (d[1] - d[2]) + (d[0] - d[1]))


def _let_go(held: list):
    """Drop the last references in ``held`` (their memory is given back in this thread)."""
    held.clear()
