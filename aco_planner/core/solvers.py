"""
The solver seam: what answers one plan once its ends are on the grid.

:class:`~aco_planner.core.planner.Planner` checks and snaps the request's ends and makes its
objective, then hands a :class:`SolveTask` (the problem, the world, the objective, the
limits) to the solver that ``variant`` names, as Nav2's planner server hands a costmap to
the plugin a request names and OMPL's ``Planner::solve`` runs on a problem definition.  A
solver builds what it needs: the solvers of a layered graph (:class:`GraphSolver`) build the
layering with its exact optimum (``task.world.layering``), a solver that needs no graph (a
sampling planner) reads the world's collision checks alone.  It answers with a
:class:`Solution`: the path's points between the snapped ends, its status, and what it
built and ran.

==================  ===========================================================================
``exact``           :class:`ExactSolver`: the graph's optimum (its cost-to-go programme)
``improved``        :class:`ColonySolver`: the paper's fuzzy ACO (Eq. 1 with D, Eq. 2 with
                    fuzzy Q)
``conventional``    :class:`ColonySolver`: the conventional ACO (Eq. 1 without D, fixed Q)
==================  ===========================================================================

A solver is registered once, by :func:`register`: the ``variant`` setting's choices are the
registry itself, so the node, the CLI, the config file and the warm-up offer it.
"""

from dataclasses import dataclass, field
import time
from typing import Callable, Dict, Optional

import numpy as np

from .method.colony import (AcoRun, ColonyVariant, CONVENTIONAL, IMPROVED, line_distance,
                            run_aco)
from .problem import Problem
from .result import Pheromone, PlanStatus
from .schema import param as _p, Section


@dataclass(frozen=True)
class SolveTask:
    """
    What a solver is given: the problem, the world, the objective and the limits.

    ``world`` is the :class:`~aco_planner.core.planner.Planner` (its grid, collision world
    and caches, ``layering`` to build a graph); ``start``/``goal`` the request's ends [m],
    ``s_idx``/``g_idx`` the free grid points they snapped to; ``joins`` the cost of the two
    joins between them; ``deadline`` a ``time.perf_counter()`` value; ``phases`` the plan's
    phase times, which the solver adds to.
    """

    problem: Problem
    world: object
    objective: object
    config: object                     # the PlannerConfig: its sections
    start: np.ndarray
    goal: np.ndarray
    s_idx: np.ndarray
    g_idx: np.ndarray
    deadline: float
    joins: float = 0.0
    extra_nodes: int = 0               # path points outside the graph (the joins), in Nt
    initial_pheromone: object = None   # a Pheromone, an array of the grid's shape, or None
    should_stop: Optional[Callable[[], bool]] = None
    phases: dict = field(default_factory=dict)


@dataclass
class Solution:
    """
    A solver's answer.

    ``path`` the points [m] between the snapped ends (their own included; None: no path,
    ``status`` and ``error`` say why), ``source`` where it came from ('exact', 'aco',
    'grid'), ``run`` the colony's run, ``layering`` the graph it was found on (None when the
    solver built none), ``graph_cost`` the path's cost in that graph (without the joins),
    ``pheromone`` the colony's for a warm start; ``layering_name`` and ``sweep_axis`` name
    what was tried when there is no graph.
    """

    path: Optional[np.ndarray]
    status: PlanStatus
    source: str
    run: Optional[AcoRun] = None
    layering: object = None
    error: Optional[str] = None
    graph_cost: float = float('nan')
    pheromone: Optional[Pheromone] = None
    layering_name: str = ''
    sweep_axis: str = ''


class Solver:
    """A solver (module docstring): registered under its ``name``."""

    name = ''

    def solve(self, task: SolveTask) -> Solution:
        """Return the path between ``task``'s snapped ends."""
        raise NotImplementedError


class GraphSolver(Solver):
    """A solver on a layered graph: builds the layering and its exact optimum first."""

    def solve(self, task: SolveTask) -> Solution:
        """Build the layering (``task.world.layering``), then :meth:`on_graph`."""
        t1 = time.perf_counter()
        lay, errors, sweep = task.world.layering(task.s_idx, task.g_idx, task.config,
                                                 task.deadline, task.objective)
        task.phases['build'] = time.perf_counter() - t1
        if lay is None:
            return _no_graph(errors, sweep, task.config)
        # the geodesic build's steps, where this plan built its graph
        task.phases.update({f'build.{k}': v for k, v in lay.build_times().items()})
        sol = self.on_graph(lay, task)
        sol.layering = lay
        if task.objective.weighted and sol.path is not None and np.isnan(sol.graph_cost):
            sol.graph_cost = lay.optimum
        return sol

    def on_graph(self, lay, task: SolveTask) -> Solution:
        """Return the path on the graph ``lay`` (:mod:`~aco_planner.core.layering.plan_graph`)."""
        raise NotImplementedError


def _no_graph(errors, sweep, cfg) -> Solution:
    """Return the answer without a graph: a time limit's grid route, or why none was built."""
    why = errors[-1] if errors else None
    if why is not None and (why.status is PlanStatus.TIMEOUT or (
            why.status is PlanStatus.TOO_LARGE and why.route is not None)):
        # the time limit ran out building, or the searches reached max_grid_points: the
        # grid route they found, if they found one
        route = None if why.route is None or len(why.route) == 0 else why.route
        return Solution(route, why.status if route is not None else PlanStatus.TIMEOUT,
                        'grid', error=str(why), layering_name='geodesic')
    # the last layering tried says whether it proved that no route exists (NO_VALID_PATH)
    # or could not be built (TOO_LARGE)
    return Solution(None, errors[-1].status, '', error='; '.join(map(str, errors)),
                    layering_name=cfg.graph.layering, sweep_axis=sweep)


class ExactSolver(GraphSolver):
    """The exact optimum of the graph: its cost-to-go programme's path (no colony)."""

    name = 'exact'

    def on_graph(self, lay, task: SolveTask) -> Solution:
        """Return the optimum path (computed with the layering)."""
        return Solution(lay.path_points(lay.exact_nodes()), PlanStatus.EXACT, 'exact')


class ColonySolver(GraphSolver):
    """
    The ant colony of section 4 on the graph, of one :class:`ColonyVariant`.

    With no time left after the build, or when the time limit ends before any ant reached the
    goal, the answer is the graph's exact path with status TIMEOUT; when every ant of every
    iteration met a dead end, NO_VALID_PATH (the run says how many).
    """

    def __init__(self, variant: ColonyVariant):
        self.variant = variant
        self.name = variant.name

    def on_graph(self, lay, task: SolveTask) -> Solution:
        """Run the colony on ``lay``'s graph (its dead ends pruned first where asked)."""
        if time.perf_counter() > task.deadline:
            return Solution(lay.path_points(lay.exact_nodes()), PlanStatus.TIMEOUT, 'exact')
        cfg = task.config
        grid = task.world.grid
        init = _pheromone_on(task.initial_pheromone, grid.shape, lay.grid_flat)
        t1 = time.perf_counter()
        lay.prepare(cfg.graph)
        graph = lay.graph
        pl = (line_distance(graph.points, task.start, task.goal)
              if self.variant.distance_factor else None)
        run = run_aco(graph, cfg.colony, int(cfg.colony.seed), variant=self.variant, pl=pl,
                      straight=float(np.linalg.norm(task.goal - task.start)),
                      deadline=task.deadline, extra_nodes=task.extra_nodes,
                      initial_pheromone=init, should_stop=task.should_stop,
                      optimum=lay.optimum)
        task.phases['aco'] = time.perf_counter() - t1
        pheromone = None if run.pheromone is None else Pheromone(
            grid.shape, task.initial_pheromone if init is not None else cfg.colony.tau0,
            lay.grid_flat, run.pheromone)
        status = PlanStatus.TIMEOUT if run.timed_out else PlanStatus.EXACT
        if run.best_nodes is not None:
            return Solution(lay.path_points(run.best_nodes), status, 'aco', run,
                            graph_cost=run.best_length, pheromone=pheromone)
        if run.timed_out:
            return Solution(lay.path_points(lay.exact_nodes()), status, 'exact', run,
                            pheromone=pheromone)
        optimum = lay.optimum + task.joins
        return Solution(None, PlanStatus.NO_VALID_PATH, 'aco', run, pheromone=pheromone,
                        error=f'no ant reached the goal in {run.iterations} iterations '
                              f'({run.dead_ants} dead ends; the exact optimum of the graph is '
                              f'{optimum:.3f} m)')


def _pheromone_on(initial, shape, grid_flat):
    """Return a warm start's pheromone at the graph's grid points (None: no warm start)."""
    if isinstance(initial, Pheromone):
        return initial.at(grid_flat) if initial.shape == shape else None
    if initial is not None and np.shape(initial) == shape:
        return np.asarray(initial, float).reshape(-1)[grid_flat]
    return None


SOLVERS: Dict[str, Solver] = {}


def register(solver: Solver) -> Solver:
    """Register ``solver`` under its name (the ``variant`` choices are the registry)."""
    if not solver.name:
        raise ValueError('a solver needs a name')
    SOLVERS[solver.name] = solver
    return solver


for _solver in (ExactSolver(), ColonySolver(IMPROVED), ColonySolver(CONVENTIONAL)):
    register(_solver)


def solver_for(name: str) -> Solver:
    """Return the solver of a ``variant`` name; ValueError naming the known ones otherwise."""
    try:
        return SOLVERS[name]
    except KeyError:
        raise ValueError(f'no solver {name!r}; known: {sorted(SOLVERS)}') from None


@dataclass(frozen=True)
class SolverSettings(Section):
    """Which registered solver answers a plan (:data:`SOLVERS`)."""

    title = 'Solver'

    variant: str = _p('improved', 'planner: improved (fuzzy ACO, Eq. 1 with the distance factor '
                      'and Eq. 2 with fuzzy Q), conventional (no distance factor, fixed Q) or '
                      'exact (shortest path of the layered graph by dynamic programming)',
                      choices=SOLVERS)
