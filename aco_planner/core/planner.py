"""
The planning facade: load a world once, then plan between any start and goal.

:class:`Planner` owns the FCL collision world, the grid, the free-point mask and a cache of
Allowed sets per (sweep axis, window), all built once per world ("loading").  A plan snaps
start and goal to free grid points (joined by FCL-checked segments), builds the layered graph
between their planes, computes the exact layered optimum, and runs the chosen planner.

Examples
--------
>>> from aco_planner.core.world import parse_world
>>> spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [4, 2, 2]}, 'resolution': 1})
>>> r = Planner(spec).plan([0, 1, 1], [4, 1, 1])
>>> r.status.value, round(r.length, 6), round(r.optimum, 6)
('EXACT', 4.0, 4.0)

"""

import threading
import time
from typing import Optional

import numpy as np

from .aco import line_distance, run_aco
from .collision import CollisionWorld
from .layered import LayeredGraph
from .params import PlannerConfig
from .result import PlanResult, PlanStatus
from .workspace import AXES, build_axis_allowed, Grid
from .world import WorldSpec

AXIS_NAMES = 'xyz'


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
        Build the Allowed sets of the world's own start/goal at load.

    """

    def __init__(self, spec: WorldSpec, config: Optional[PlannerConfig] = None, *,
                 robot_radius: Optional[float] = None, precompute: bool = True):
        t0 = time.perf_counter()
        self.spec = spec
        self.config = config or PlannerConfig()
        self.grid = Grid(spec.bounds_min, spec.bounds_max, spec.resolution,
                         max_points=self.config.max_grid_points)
        self.collision = CollisionWorld(spec, robot_radius=robot_radius)
        self.point_free = self.collision.points_free(
            self.grid.all_points().reshape(-1, 3)).reshape(self.grid.shape)
        self._allowed = {}
        self._lock = threading.Lock()
        if precompute and spec.start is not None and spec.goal is not None:
            axis = self._axis_order(np.asarray(spec.start), np.asarray(spec.goal),
                                    self.config.sweep_axis)[0]
            self.allowed(axis, self.config.max_lateral_step)
        self.load_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ building blocks
    def allowed(self, axis: int, window: int):
        """Return the Allowed sets along ``axis`` with lateral ``window`` (cached)."""
        key = (int(axis), int(window))
        with self._lock:
            got = self._allowed.get(key)
            if got is None:
                got = build_axis_allowed(self.grid, self.point_free,
                                         self.collision.segments_free, axis, window)
                self._allowed[key] = got
        return got

    @staticmethod
    def _axis_order(start, goal, sweep_axis):
        if sweep_axis != 'auto':
            return [AXES[sweep_axis]]
        diff = np.abs(np.asarray(goal, float) - np.asarray(start, float))
        return [int(a) for a in np.argsort(-diff, kind='stable')]

    def snap(self, point, search_cells: int = 2):
        """
        Return the nearest free grid index whose join segment from ``point`` is free.

        Grid points within ``search_cells`` cells are tried in order of distance; None when
        none qualifies.
        """
        p = np.asarray(point, float)
        g = self.grid
        base = np.floor((p - g.origin) / g.resolution).astype(int)
        rng = np.arange(-search_cells + 1, search_cells + 1)
        offs = np.stack(np.meshgrid(rng, rng, rng, indexing='ij'), -1).reshape(-1, 3)
        idx = base + offs
        inside = np.all((idx >= 0) & (idx < np.asarray(g.shape)), axis=1)
        idx = idx[inside]
        idx = idx[self.point_free[tuple(idx.T)]]
        if len(idx) == 0:
            return None
        pts = g.point(idx)
        order = np.argsort(np.linalg.norm(pts - p, axis=1), kind='stable')
        idx, pts = idx[order], pts[order]
        ok = self.collision.segments_free(np.broadcast_to(p, pts.shape), pts)
        hit = np.flatnonzero(ok)
        return None if len(hit) == 0 else idx[hit[0]]

    def _nearest_free_within(self, point, tolerance):
        p = np.asarray(point, float)
        g = self.grid
        cells = int(np.ceil(tolerance / g.resolution)) + 1
        lo = np.maximum(np.floor((p - g.origin) / g.resolution).astype(int) - cells, 0)
        hi = np.minimum(lo + 2 * cells + 2, np.asarray(g.shape))
        sub = np.indices(hi - lo).reshape(3, -1).T + lo
        sub = sub[self.point_free[tuple(sub.T)]]
        if len(sub) == 0:
            return None
        d = np.linalg.norm(g.point(sub) - p, axis=1)
        j = int(np.argmin(d))
        return None if d[j] > tolerance else g.point(sub[j])

    # ------------------------------------------------------------------ planning
    def plan(self, start=None, goal=None, config: Optional[PlannerConfig] = None, *,
             initial_pheromone: Optional[np.ndarray] = None, should_stop=None) -> PlanResult:
        """
        Plan from ``start`` to ``goal`` [m] (default: the world's own).

        ``initial_pheromone`` (an array of the grid's shape, e.g. a previous result's
        ``pheromone``) warm-starts the ACO.  ``should_stop()``, polled after every iteration,
        ends the run early like the time limit (status TIMEOUT).  Never raises on bad start
        or goal: the result's status and ``error`` say what is wrong.
        """
        cfg = config or self.config
        t0 = time.perf_counter()
        deadline = t0 + cfg.max_planning_time
        phases = {}
        start = self.spec.start if start is None else start
        goal = self.spec.goal if goal is None else goal

        def fail(status, why):
            return PlanResult(status=status, variant=cfg.variant, error=why, seed=cfg.seed,
                              ants=cfg.ants, planning_time_s=time.perf_counter() - t0,
                              phase_times_s=phases)

        checked = {}
        for name, p, bad in (('start', start, PlanStatus.INVALID_START),
                             ('goal', goal, PlanStatus.INVALID_GOAL)):
            if p is None:
                return fail(bad, f'no {name} given and the world names none')
            arr = np.asarray(p, dtype=float).reshape(-1)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                return fail(bad, f'{name} must be 3 finite numbers, got {p!r}')
            if not self.spec.contains(arr):
                return fail(bad, f'{name} {arr.tolist()} lies outside the bounds '
                                 f'{list(self.spec.bounds_min)}..{list(self.spec.bounds_max)}')
            checked[name] = arr
        start, goal = checked['start'], checked['goal']
        r = self.collision.radius
        if not self.collision.point_free(start):
            return fail(PlanStatus.START_OCCUPIED,
                        f'start {start.tolist()} is in an obstacle (robot radius {r} m)')
        if not self.collision.point_free(goal):
            alt = (self._nearest_free_within(goal, cfg.goal_tolerance)
                   if cfg.goal_tolerance > 0 else None)
            if alt is None:
                return fail(PlanStatus.GOAL_OCCUPIED,
                            f'goal {goal.tolist()} is in an obstacle (robot radius {r} m)'
                            + (f' and no free grid point lies within the tolerance '
                               f'{cfg.goal_tolerance} m' if cfg.goal_tolerance > 0 else ''))
            goal = alt
        s_idx, g_idx = self.snap(start), self.snap(goal)
        if s_idx is None:
            return fail(PlanStatus.NO_VALID_PATH,
                        f'no free grid point near the start {start.tolist()} can be joined')
        if g_idx is None:
            return fail(PlanStatus.NO_VALID_PATH,
                        f'no free grid point near the goal {goal.tolist()} can be joined')
        s_pt, g_pt = self.grid.point(s_idx), self.grid.point(g_idx)
        axes = [a for a in self._axis_order(start, goal, cfg.sweep_axis) if s_idx[a] != g_idx[a]]
        if not axes:
            if np.array_equal(s_idx, g_idx):
                path = _dedupe(np.array([start, s_pt, goal]))
                length = path_length(path)
                return PlanResult(status=PlanStatus.EXACT, variant=cfg.variant, path=path,
                                  length=length, optimum=length, seed=cfg.seed, ants=cfg.ants,
                                  planning_time_s=time.perf_counter() - t0,
                                  phase_times_s=phases)
            return fail(PlanStatus.NO_VALID_PATH,
                        f'start and goal lie on the same plane perpendicular to '
                        f'{cfg.sweep_axis}; use sweep_axis auto')
        axis = axes[0]

        t1 = time.perf_counter()
        allowed = self.allowed(axis, cfg.max_lateral_step)
        graph = LayeredGraph.build(self.grid, allowed, s_idx, g_idx)
        phases['allowed_sets'] = time.perf_counter() - t1
        t1 = time.perf_counter()
        ctg, choice = graph.cost_to_go()
        joins = float(np.linalg.norm(s_pt - start) + np.linalg.norm(goal - g_pt))
        layered_opt = float(ctg[0, graph.start_node])
        phases['exact'] = time.perf_counter() - t1
        base = {'variant': cfg.variant, 'seed': cfg.seed, 'ants': cfg.ants,
                'sweep_axis': AXIS_NAMES[axis], 'allowed_edges': graph.edge_count}
        if not np.isfinite(layered_opt):
            res = fail(PlanStatus.NO_VALID_PATH,
                       f'no collision-free path through the planes along {AXIS_NAMES[axis]} '
                       f'(max_lateral_step {cfg.max_lateral_step})')
            res.sweep_axis, res.allowed_edges = base['sweep_axis'], base['allowed_edges']
            return res
        optimum = layered_opt + joins
        extra = int(np.linalg.norm(s_pt - start) > 0) + int(np.linalg.norm(goal - g_pt) > 0)

        status = PlanStatus.EXACT
        if cfg.variant == 'exact':
            nodes = graph.follow(choice)
            run = None
        else:
            t1 = time.perf_counter()
            if cfg.prune_dead_ends:
                graph.mask &= np.isfinite(ctg[1:][:, graph.nbr])
            pl = (line_distance(graph.points, start, goal) if cfg.variant == 'improved'
                  else None)
            init = None
            if initial_pheromone is not None and np.shape(initial_pheromone) == self.grid.shape:
                init = np.asarray(initial_pheromone, float).reshape(-1)[graph.grid_flat]
            run = run_aco(graph, cfg, np.random.default_rng(cfg.seed),
                          improved=cfg.variant == 'improved', pl=pl,
                          straight=float(np.linalg.norm(goal - start)), deadline=deadline,
                          extra_nodes=extra, initial_pheromone=init, should_stop=should_stop)
            phases['aco'] = time.perf_counter() - t1
            nodes = run.best_nodes
            if run.timed_out:
                status = PlanStatus.TIMEOUT
            if nodes is None:
                res = fail(PlanStatus.TIMEOUT if run.timed_out else PlanStatus.NO_VALID_PATH,
                           f'no ant reached the goal in {run.iterations} iterations '
                           f'({run.dead_ants} dead ends; the layered optimum is '
                           f'{optimum:.3f} m)')
                _fill_run(res, run, joins)
                res.optimum = optimum
                res.sweep_axis, res.allowed_edges = base['sweep_axis'], base['allowed_edges']
                return res
        path = _dedupe(np.vstack([start, graph.path_points(nodes), goal]))
        if cfg.shortcut:
            t1 = time.perf_counter()
            path = shortcut_path(path, self.collision.segments_free,
                                 np.random.default_rng(cfg.seed))
            phases['shortcut'] = time.perf_counter() - t1
        res = PlanResult(status=status, path=path, length=path_length(path), optimum=optimum,
                         planning_time_s=time.perf_counter() - t0, phase_times_s=phases,
                         **base)
        if run is not None:
            _fill_run(res, run, joins)
            if run.pheromone is not None:
                tau3 = (np.array(initial_pheromone, float, copy=True)
                        if init is not None else np.full(self.grid.shape, cfg.tau0))
                tau3.reshape(-1)[graph.grid_flat] = run.pheromone
                res.pheromone = tau3
        return res


def _fill_run(res, run, joins):
    res.iterations = run.iterations
    res.best_iteration = run.best_iteration
    res.history_best = [v + joins for v in run.history_best]
    res.history_mean = [v + joins for v in run.history_mean]
    res.dead_ants = run.dead_ants


def _dedupe(path):
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12
    return path[keep]


def path_length(path) -> float:
    """Return the length [m] of a polyline (N, 3)."""
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0


def shortcut_path(path, segments_free, rng=None, rounds=60, tries=32):
    """
    Shorten a path by line-of-sight shortcuts, checked with ``segments_free``.

    First greedily from each kept vertex to the farthest visible one; then, for ``rounds``
    rounds, ``tries`` random pairs of points anywhere along the path (as OMPL's path
    simplifier does): the pair that saves most and sees each other replaces the stretch
    between them.  ``segments_free(p0, p1)`` is the FCL check with the robot radius, so the
    result is collision-free whenever the input is.
    """
    out = [path[0]]
    i, n = 0, len(path)
    while i < n - 1:
        cand = np.arange(n - 1, i, -1)
        ok = segments_free(np.broadcast_to(path[i], (len(cand), 3)), path[cand])
        j = int(cand[np.argmax(ok)]) if ok.any() else i + 1
        out.append(path[j])
        i = j
    path = np.array(out)
    rng = rng or np.random.default_rng(0)
    for _ in range(rounds):
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        arc = np.r_[0.0, np.cumsum(seg)]
        if len(path) < 3 or arc[-1] <= 0:
            break
        s = np.sort(rng.uniform(0, arc[-1], (tries, 2)), axis=1)
        idx = np.clip(np.searchsorted(arc, s, side='right') - 1, 0, len(seg) - 1)
        frac = (s - arc[idx]) / np.where(seg[idx] > 0, seg[idx], 1.0)
        pts = path[idx] + frac[..., None] * (path[idx + 1] - path[idx])
        gain = (s[:, 1] - s[:, 0]) - np.linalg.norm(pts[:, 1] - pts[:, 0], axis=1)
        keep = (gain > 1e-9) & (idx[:, 1] > idx[:, 0])
        if not keep.any():
            continue
        cand = np.flatnonzero(keep)
        ok = segments_free(pts[cand, 0], pts[cand, 1])
        if not ok.any():
            continue
        best = cand[ok][np.argmax(gain[cand[ok]])]
        a, b = idx[best]
        path = np.vstack([path[:a + 1], pts[best], path[b + 1:]])
    return _dedupe(path)
