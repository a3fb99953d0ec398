"""
The solver seam: what runs on one plan's graph once its layering is built.

:class:`~aco_planner.core.planner.Planner` builds the graph of a layering (the paper's planes
or the geodesic layering, :mod:`aco_planner.core.layering.plan_graph`) with its exact optimum,
then hands it to the solver that ``PlannerConfig.variant`` names, as Nav2's planner server
hands a costmap to the plugin a request names and OMPL's ``Planner::solve`` runs on a problem
definition.  A solver answers with a :class:`Solution`: the path in the graph's nodes, the
colony's run when there was one, and the plan's status.

==================  ===========================================================================
``exact``           :class:`ExactSolver`: the graph's optimum (its cost-to-go programme)
``improved``        :class:`ColonySolver`: the paper's fuzzy ACO (Eq. 1 with D, Eq. 2 with
                    fuzzy Q)
``conventional``    :class:`ColonySolver`: the conventional ACO (Eq. 1 without D, fixed Q)
==================  ===========================================================================

A new solver implements :class:`Solver` and is added to :data:`SOLVERS` (and to the
``variant`` choices of the schema, so that the node, the CLI and the config file offer it).
"""

from dataclasses import dataclass
import time
from typing import Callable, Dict, Optional

import numpy as np

from .method.colony import AcoRun, line_distance, run_aco
from .result import PlanStatus
from .schema import param as _p, Section


@dataclass(frozen=True)
class SolveTask:
    """What a solver is given besides the graph: the settings and the request's terms."""

    config: object                     # the PlannerConfig: its sections
    start: np.ndarray                  # [m], the request's own (not snapped)
    goal: np.ndarray
    deadline: float                    # time.perf_counter() value
    extra_nodes: int = 0               # path points outside the graph (the joins), in Nt
    initial_pheromone: Optional[np.ndarray] = None     # in the graph's node shape
    should_stop: Optional[Callable[[], bool]] = None


@dataclass
class Solution:
    """
    A solver's answer on one graph.

    ``nodes`` is the path in the layering's nodes (None: no path; then ``status`` says why),
    ``source`` where it came from ('exact' or 'aco'), ``run`` the colony's run (None for the
    exact solver, or when no time was left to run it).
    """

    nodes: Optional[np.ndarray]
    status: PlanStatus
    source: str
    run: Optional[AcoRun] = None


class Solver:
    """A solver on one plan's graph (:class:`~aco_planner.core.layering.plan_graph.Layering`)."""

    name = ''

    def solve(self, layering, task: SolveTask) -> Solution:
        """Return the path of ``layering``'s graph from its start node to its goal node."""
        raise NotImplementedError


class ExactSolver(Solver):
    """The exact optimum of the graph: its cost-to-go programme's path (no colony)."""

    name = 'exact'

    def solve(self, layering, task: SolveTask) -> Solution:
        """Return the optimum path (computed with the layering)."""
        return Solution(layering.exact_nodes(), PlanStatus.EXACT, 'exact')


class ColonySolver(Solver):
    """
    The ant colony of section 4 on the graph: improved (Eq. 1 with D, fuzzy Q) or conventional.

    With no time left after the build, or when the time limit ends before any ant reached the
    goal, the answer is the graph's exact path with status TIMEOUT; when every ant of every
    iteration met a dead end, NO_VALID_PATH (the run says how many).
    """

    def __init__(self, improved: bool):
        self.improved = bool(improved)
        self.name = 'improved' if improved else 'conventional'

    def solve(self, layering, task: SolveTask) -> Solution:
        """Run the colony on ``layering``'s graph (its dead ends pruned first where asked)."""
        if time.perf_counter() > task.deadline:
            return Solution(layering.exact_nodes(), PlanStatus.TIMEOUT, 'exact')
        cfg = task.config
        layering.prepare(cfg.graph)
        graph = layering.graph
        pl = line_distance(graph.points, task.start, task.goal) if self.improved else None
        run = run_aco(graph, cfg.colony, int(cfg.colony.seed), improved=self.improved, pl=pl,
                      straight=float(np.linalg.norm(task.goal - task.start)),
                      deadline=task.deadline, extra_nodes=task.extra_nodes,
                      initial_pheromone=task.initial_pheromone,
                      should_stop=task.should_stop, optimum=layering.optimum)
        status = PlanStatus.TIMEOUT if run.timed_out else PlanStatus.EXACT
        if run.best_nodes is not None:
            return Solution(run.best_nodes, status, 'aco', run)
        if run.timed_out:
            return Solution(layering.exact_nodes(), status, 'exact', run)
        return Solution(None, PlanStatus.NO_VALID_PATH, 'aco', run)


SOLVERS: Dict[str, Solver] = {s.name: s for s in (
    ExactSolver(), ColonySolver(improved=True), ColonySolver(improved=False))}


@dataclass(frozen=True)
class SolverSettings(Section):
    """Which registered solver answers a plan (:data:`SOLVERS`)."""

    title = 'Solver'

    variant: str = _p('improved', 'planner: improved (fuzzy ACO, Eq. 1 with the distance factor '
                      'and Eq. 2 with fuzzy Q), conventional (no distance factor, fixed Q) or '
                      'exact (shortest path of the layered graph by dynamic programming)',
                      choices=tuple(SOLVERS))


def solver_for(name: str) -> Solver:
    """Return the solver of a ``variant`` name; ValueError naming the known ones otherwise."""
    try:
        return SOLVERS[name]
    except KeyError:
        raise ValueError(f'no solver {name!r}; known: {sorted(SOLVERS)}') from None
