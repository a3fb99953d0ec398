"""
The planning facade: load a world once, then plan between any start and goal.

:class:`Planner` owns the collision world and the world's grid; for worlds whose grid fits
``max_grid_points`` also the free-point mask and a cache of the planes' Allowed sets per
(sweep axis, window), built once per world ("loading").  A plan snaps start and goal to free
grid points (joined by collision-checked segments), builds the graph of its layering (the
paper's planes between their planes, or the geodesic layering in a region around them),
computes the graph's exact optimum, and runs the chosen planner on it.

Examples
--------
>>> from aco_planner.core.world.spec import parse_world
>>> spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [4, 2, 2]}, 'resolution': 1})
>>> r = Planner(spec).plan([0, 1, 1], [4, 1, 1])
>>> r.status.value, round(r.length, 6), round(r.optimum, 6)
('EXACT', 4.0, 4.0)

"""

import errno
import math
import threading
import time
from typing import Optional, Sequence

import numpy as np

from . import blocks, budget
from .collision.checker import CollisionWorld
from .collision.clearance import WorldClearance
from .grid.region import Region
from .grid.snapping import EndsRefused, plan_ends, snap
from .grid.workspace import AXES, build_axis_allowed, Grid
from .layering.graphs import GeodesicGraphs
from .layering.plan_graph import AXIS_NAMES, Geodesic, LayeringError, Planes
from .layering.planes import LayeredGraph
from .objective import Objective, Term
from .params import PlannerConfig
from .problem import Problem
from .result import PlanResult, PlanStatus
from .smoothing.finish import finish_path
from .smoothing.shortcut import dedupe, path_length, shorten
from .solvers import Solution, solver_for, SolveTask
from .world.spec import WorldSpec

# layering auto: the planes are tried when the world grid has at most this many times the
# points of the geodesic layering's first region (or their Allowed sets are built already)
AUTO_PLANES_RATIO = 8.0
SHORTCUT_GRACE = (0.08, 0.02)         # the shortcut's time beyond the limit: 8 % + 20 ms


class Planner:
    """
    Plans on one loaded world.

    Parameters
    ----------
    spec : WorldSpec
        The world.
    config : PlannerConfig
        Default settings of :meth:`plan`; its ``max_lateral_step`` and ``sweep_axis`` decide
        which Allowed sets are precomputed at load when the world names a start and goal.
    robot_radius : float, optional
        Overrides the world's robot radius [m].
    precompute : bool
        Build the planes' Allowed sets of the world's own start/goal at load.
    terms : sequence of :class:`~aco_planner.core.objective.Term`, optional
        Cost terms beyond the settings' own (the preferred clearance) that every plan's
        objective adds (:meth:`objective`).

    """

    def __init__(self, spec: WorldSpec, config: Optional[PlannerConfig] = None, *,
                 robot_radius: Optional[float] = None, precompute: bool = True,
                 terms: Sequence[Term] = ()):
        t0 = time.perf_counter()
        self.spec = spec
        self.config = config or PlannerConfig()
        need = budget.check(spec, self.config, robot_radius)   # before anything is allocated
        self.grid = Grid(spec.bounds_min, spec.bounds_max, spec.resolution)
        self.collision = CollisionWorld(spec, robot_radius=robot_radius)
        self.clearance = WorldClearance(self.collision, self.grid)
        self.terms = tuple(terms)
        self._objectives = {}
        self._point_free = None
        self._allowed = {}
        self._lock = threading.Lock()
        self._graphs = GeodesicGraphs(self.grid, self.collision, self._lock,
                                      capacity=budget.search_capacity(need, self.config))
        if self.config.graph.layering != 'planes':
            self._graphs.map_memory()          # a small voxel world's: mapped at load
        if (precompute and spec.start is not None and spec.goal is not None
                and self.grid.size <= self.config.limits.max_grid_points
                and (self.config.graph.layering == 'planes' or (
                    self.config.graph.layering == 'auto'
                    and self.collision.sole_voxel_grid() is None))):
            axis = self._axis_order(np.asarray(spec.start), np.asarray(spec.goal),
                                    self.config.graph.sweep_axis)[0]
            self.allowed(axis, self.config.graph.max_lateral_step)
        self.load_time_s = time.perf_counter() - t0

    def adopt(self, previous: 'Planner', changed_points, cell: float = 0.0) -> int:
        """
        Take over the cached graphs of ``previous`` that a world change cannot touch.

        ``changed_points`` (N, 3) [m]: the centres of the cells (cubes of edge ``cell``) that
        differ between the two worlds (on the same grid).  The geodesic graphs no change
        reaches are kept (:meth:`GeodesicGraphs.adopt`), the planes' Allowed sets, which span
        the whole world, only when nothing changed.  Returns the number of graphs kept.
        """
        if (previous is None or previous.grid.shape != self.grid.shape
                or not np.allclose(previous.grid.origin, self.grid.origin)
                or previous.grid.resolution != self.grid.resolution
                or previous.collision.radius != self.collision.radius):
            return 0
        pts = np.asarray(changed_points, dtype=float).reshape(-1, 3)
        kept = self._graphs.adopt(previous._graphs, pts, cell)
        if len(pts) == 0:
            with previous._lock:
                allowed = dict(previous._allowed)
            with self._lock:
                self._allowed.update(allowed)
        return kept

    def cached_graphs(self) -> frozenset:
        """Return the keys of the geodesic graphs kept for the next plans."""
        with self._lock:
            return frozenset(self._geodesic)

    def shortcut(self, path, deadline=np.inf, objective=None):
        """Return ``path`` shortened by line of sight on this world (:func:`shorten`)."""
        return shorten(path, self.collision, self.grid.resolution, deadline, objective)

    def objective(self, cfg: Optional[PlannerConfig] = None) -> Objective:
        """
        Return the objective of the settings ``cfg`` on this world (kept per settings).

        The preferred clearance's term when ``clearance`` and ``clearance_weight`` are > 0,
        and the planner's own ``terms``; none: every cost is the length.
        """
        cfg = cfg or self.config
        key = (cfg.objective.clearance, cfg.objective.clearance_weight)
        with self._lock:
            got = self._objectives.get(key)
            if got is None:
                if len(self._objectives) >= 4:
                    self._objectives.pop(next(iter(self._objectives)))
                got = self._objectives[key] = Objective.of(self.grid, cfg.objective,
                                                           self.clearance, self.terms)
        return got

    # ------------------------------------------------------------------ building blocks
    @property
    def uses_blocks(self) -> bool:
        """
        Return whether this world runs the loops' versions for bricks and pages (a large map).

        :func:`aco_planner.core.warmup.warm_for` compiles them, once a process, before the
        first plan on such a world.
        """
        return (any(v.bricked for v in self.collision.voxel_grids)
                or self.grid.size > blocks.dense_max_points())

    @property
    def point_free(self) -> np.ndarray:
        """Return whether each point of the world grid is free (computed on first use)."""
        with self._lock:
            if self._point_free is None:
                self._point_free = self.collision.points_free(
                    self.grid.all_points().reshape(-1, 3)).reshape(self.grid.shape)
        return self._point_free

    def allowed(self, axis: int, window: int):
        """Return the planes' Allowed sets along ``axis`` with lateral ``window`` (cached)."""
        key = (int(axis), int(window))
        point_free = self.point_free
        with self._lock:
            got = self._allowed.get(key)
            if got is None:
                got = build_axis_allowed(self.grid, point_free,
                                         self.collision.segments_free, axis, window)
                self._allowed[key] = got
        return got

    @staticmethod
    def _axis_order(start, goal, sweep_axis):
        if sweep_axis != 'auto':
            return [AXES[sweep_axis]]
        diff = np.abs(np.asarray(goal, float) - np.asarray(start, float))
        return [int(a) for a in np.argsort(-diff, kind='stable')]

    def snap(self, point, search_cells: int = 2, free=None):
        """
        Return the nearest free grid index whose join segment from ``point`` is free.

        Grid points within ``search_cells`` cells are tried in order of distance; None when
        none qualifies (:func:`aco_planner.core.grid.snapping.snap`; ``free``: whether ``point``
        is free, when known).
        """
        return snap(self.grid, self.collision, point, search_cells, self._point_free, free)

    def first_region(self, s_idx, g_idx, cfg: PlannerConfig) -> Region:
        """Return the geodesic layering's first region (:class:`GeodesicGraphs`)."""
        return self._graphs.first_region(s_idx, g_idx, cfg)

    def geodesic_graph(self, s_idx, g_idx, cfg: PlannerConfig, deadline: float = np.inf,
                       objective=None):
        """
        Return ``(graph, region, error)`` of the geodesic layering between two grid indices.

        :meth:`GeodesicGraphs.graph`: built in a region (the whole world on a voxel world),
        kept for the next plans; ``error`` a :class:`LayeringError` when there is no graph.
        """
        return self._graphs.graph(s_idx, g_idx, cfg, deadline, objective)

    @property
    def _geodesic(self) -> dict:
        """Return the geodesic graphs kept for the next plans, by their inputs."""
        return self._graphs.kept

    @property
    def _memory(self):
        """Return the voxel searches' arrays (None until a voxel plan, or the load, maps them)."""
        return self._graphs.memory

    # ------------------------------------------------------------------ planning
    def plan(self, start=None, goal=None, config: Optional[PlannerConfig] = None, *,
             goal_tolerance: float = 0.0, initial_pheromone=None,
             should_stop=None) -> PlanResult:
        """
        Plan from ``start`` to ``goal`` [m] (default: the world's own): :meth:`solve`.

        ``goal_tolerance`` [m]: see :class:`~aco_planner.core.problem.Problem`.
        """
        return self.solve(Problem(start, goal, goal_tolerance), config,
                          initial_pheromone=initial_pheromone, should_stop=should_stop)

    def solve(self, problem: Problem, config: Optional[PlannerConfig] = None, *,
              initial_pheromone=None, should_stop=None, report: bool = True) -> PlanResult:
        """
        Answer ``problem`` with the settings ``config`` (default: the planner's).

        The phases: the ends checked and snapped to free grid points; the graph of the
        layering built with its exact optimum (:meth:`layering`); the solver that
        ``config.solver.variant`` names run on it (:mod:`aco_planner.core.solvers`); the path
        shortened.  ``initial_pheromone`` (a previous result's ``pheromone``, a
        :class:`Pheromone`, or an array of the grid's shape) warm-starts the colony;
        ``should_stop()``, polled after every iteration, ends the run early like the time limit
        (status TIMEOUT).  Never raises on a bad start or goal: the result's status and
        ``error`` say what is wrong.  ``report`` False leaves the clearance figures to a
        later :meth:`report` (the node answers first).
        """
        cfg = config or self.config
        res = self._solve(problem, cfg, initial_pheromone, should_stop)
        return self.report(res, cfg) if report else res

    def _solve(self, problem, cfg, initial_pheromone, should_stop) -> PlanResult:
        solver = solver_for(cfg.solver.variant)
        t0 = time.perf_counter()
        deadline = t0 + cfg.limits.max_planning_time
        phases = {}
        named = {'variant': cfg.solver.variant, 'seed': cfg.colony.seed, 'ants': cfg.colony.ants}

        def fail(status, why, **extra):
            return PlanResult(status=status, error=why, phase_times_s=phases,
                              planning_time_s=time.perf_counter() - t0, **{**named, **extra})

        try:
            start, goal, s_idx, g_idx = plan_ends(
                self.spec, self.grid, self.collision, problem, cfg.limits.max_grid_points,
                self._point_free)
        except EndsRefused as exc:
            return fail(exc.status, str(exc))
        s_pt, g_pt = self.grid.point(s_idx), self.grid.point(g_idx)
        if np.array_equal(s_idx, g_idx):
            path = dedupe(np.array([start, s_pt, goal]))
            length = path_length(path)
            return PlanResult(status=PlanStatus.EXACT, path=path, length=length, optimum=length,
                              planning_time_s=time.perf_counter() - t0, phase_times_s=phases,
                              layering=cfg.graph.layering, **named)
        join_s, join_g = math.dist(s_pt, start), math.dist(goal, g_pt)
        joins = join_s + join_g
        objective = self.objective(cfg)
        if objective.weighted:
            # every edge's length becomes a cost (the joins too); the field made on first use
            t1 = time.perf_counter()
            joins = float(objective.segment_costs(np.array([start, g_pt]),
                                                  np.array([s_pt, goal])).sum())
            phases['clearance'] = time.perf_counter() - t1
        task = SolveTask(problem, self, objective, cfg, start, goal, s_idx, g_idx, deadline,
                         joins=joins, extra_nodes=int(join_s > 0) + int(join_g > 0),
                         initial_pheromone=initial_pheromone, should_stop=should_stop,
                         phases=phases)
        sol = _solve_in_memory(solver, task)
        lay = sol.layering
        base = dict(named) if lay is None else {
            **named, 'sweep_axis': lay.sweep_axis, 'allowed_edges': lay.edge_count,
            'layering': lay.name, 'region': lay.region_bounds(self.grid),
            'region_points': lay.region_points, 'tube': lay.tube}
        if sol.path is None:
            res = fail(sol.status, sol.error, **({
                'layering': sol.layering_name, 'sweep_axis': sol.sweep_axis} if lay is None
                else base))
            if sol.run is not None:
                _fill_run(res, sol.run, joins)
            if lay is not None:
                res.optimum = lay.optimum + joins
            return res
        path = dedupe(np.vstack([start, sol.path, goal]))
        graph_length = path_length(path)
        done = finish_path(path, self.collision, self.grid.resolution, cfg,
                           _shortcut_deadline(t0, cfg), objective, self.clearance.report.distances)
        phases.update(done.phases)
        path = done.path
        res = PlanResult(status=sol.status, path=path, length=path_length(path),
                         dense_path=done.dense, path_spacing=done.spacing,
                         turn_radius_min=done.turn_radius_min,
                         planning_time_s=time.perf_counter() - t0, phase_times_s=phases,
                         path_source=sol.source, error=sol.error,
                         **(base if lay is not None else {**base, 'layering': sol.layering_name}))
        if lay is not None:
            res.optimum, res.graph_length = lay.optimum + joins, graph_length
        if objective.weighted and np.isfinite(sol.graph_cost):
            res.graph_cost = float(sol.graph_cost) + joins     # the path in the graph's costs
        if sol.run is not None:
            _fill_run(res, sol.run, joins)
        res.pheromone = sol.pheromone
        return res

    def report(self, res: PlanResult, cfg: Optional[PlannerConfig] = None) -> PlanResult:
        """
        Fill a result's clearance figures (after its planning time: they measure, not plan).

        :meth:`WorldClearance.fill <aco_planner.core.collision.clearance.WorldClearance.fill>`.
        """
        cfg = cfg or self.config
        return self.clearance.fill(res, cfg.objective, self.objective(cfg))

    def layering(self, s_idx, g_idx, cfg: PlannerConfig, deadline: float, objective=None):
        """
        Return ``(layering, errors, sweep axis)``: the plan's graph with its exact optimum.

        ``layering`` auto takes the paper's planes where they are cheap (their Allowed sets
        built already, or the world grid not much bigger than the geodesic region would be
        and its obstacles not all voxels, which the geodesic layering checks only where its
        searches go) and hold a path; the geodesic layering otherwise.  ``layering`` is None
        when none could be built; ``errors`` (:class:`LayeringError`) say why.  ``objective``:
        the edges' costs.
        """
        return _choose_layering(self, s_idx, g_idx, cfg, deadline, objective)


def _solve_in_memory(solver, task) -> Solution:
    """
    Return ``solver.solve(task)``, or a TOO_LARGE answer that says so if memory was refused.

    (An address-space limit below what the world's budget allowed for: the planner stays
    usable.)
    """
    try:
        return solver.solve(task)
    except (MemoryError, OSError) as exc:
        if isinstance(exc, OSError) and exc.errno != errno.ENOMEM:
            raise
        return Solution(None, PlanStatus.TOO_LARGE, '', error=(
            f'the plan ran out of memory ({exc}); lower max_memory_mb below the process '
            'limit, or raise the limit'))


def _choose_layering(planner: Planner, s_idx, g_idx, cfg, deadline, objective):
    """Return :meth:`Planner.layering`'s ``(layering, errors, sweep axis)``."""
    lay, errors, sweep = None, [], ''
    fits = planner.grid.size <= cfg.limits.max_grid_points
    use_planes = cfg.graph.layering == 'planes' or (
        cfg.graph.layering == 'auto' and fits and (
            _planes_cached(planner, s_idx, g_idx, cfg)
            or (planner.collision.sole_voxel_grid() is None
                and planner.grid.size <= AUTO_PLANES_RATIO
                * planner.first_region(s_idx, g_idx, cfg).size)))
    if use_planes:
        lay, why, sweep = _planes_candidate(planner, s_idx, g_idx, cfg, fits, objective)
        if lay is None:
            errors.append(why)
    if cfg.graph.layering == 'geodesic' or (cfg.graph.layering == 'auto' and lay is None):
        graph, region, why = planner.geodesic_graph(s_idx, g_idx, cfg, deadline, objective)
        if graph is not None:
            ctg, choice = graph.cost_to_go()
            lay = Geodesic(graph, ctg, choice)
        else:
            errors.append(why)
    return lay, errors, sweep


def _planes_cached(planner: Planner, s_idx, g_idx, cfg) -> bool:
    """Return whether the planes' Allowed sets of this plan's sweep axis are built."""
    if not planner._allowed:
        return False
    axes = [a for a in planner._axis_order(s_idx, g_idx, cfg.graph.sweep_axis)
            if s_idx[a] != g_idx[a]]
    with planner._lock:
        return bool(axes) and (axes[0], int(cfg.graph.max_lateral_step)) in planner._allowed


def _planes_candidate(planner: Planner, s_idx, g_idx, cfg, fits, objective=None):
    """Return ``(layering, None, axis)`` for the paper's planes, or ``(None, why, axis)``."""
    if not fits:
        return None, LayeringError(
            PlanStatus.TOO_LARGE, f'the planes need the whole world grid: {planner.grid.size} '
            f'points {planner.grid.shape}, more than max_grid_points = '
            f'{cfg.limits.max_grid_points}; '
            f'use layering geodesic or raise the resolution'), ''

    axes = [a for a in planner._axis_order(s_idx, g_idx, cfg.graph.sweep_axis)
            if s_idx[a] != g_idx[a]]
    if not axes:
        return None, LayeringError(
            PlanStatus.NO_VALID_PATH, f'start and goal lie on the same plane '
            f'perpendicular to {cfg.graph.sweep_axis}; use sweep_axis auto'), ''
    axis = axes[0]
    graph = LayeredGraph.build(planner.grid, planner.allowed(axis, cfg.graph.max_lateral_step),
                               s_idx, g_idx, objective)
    ctg, choice = graph.cost_to_go()
    lay = Planes(graph, ctg, choice, axis)
    if not np.isfinite(lay.optimum):
        return None, LayeringError(
            PlanStatus.NO_VALID_PATH, f'no collision-free path through the planes along '
            f'{AXIS_NAMES[axis]} (max_lateral_step {cfg.graph.max_lateral_step})'), \
            AXIS_NAMES[axis]
    return lay, None, AXIS_NAMES[axis]


def _shortcut_deadline(t0, cfg) -> float:
    """
    Return when the shortcut must stop: inside the overrun the time limit allows.

    A plan may end ``SHORTCUT_GRACE`` = (8 % of ``max_planning_time`` + 20 ms) after its
    limit, within the 10 % + 50 ms that ``max_planning_time`` promises, so a plan whose ants
    used the whole limit still has its path shortened as far as that time goes.
    """
    limit = cfg.limits.max_planning_time
    return t0 + limit + SHORTCUT_GRACE[0] * limit + SHORTCUT_GRACE[1]


def _fill_run(res, run, joins):
    res.iterations = run.iterations
    res.best_iteration = run.best_iteration
    res.history_best = [v + joins for v in run.history_best]
    res.history_mean = [v + joins for v in run.history_mean]
    res.dead_ants = run.dead_ants
