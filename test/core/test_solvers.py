"""The solver seam (core/solvers.py) and the problem type (core/problem.py)."""

from aco_planner.core import solvers
from aco_planner.core.params import PlannerConfig, schema
from aco_planner.core.planner import Planner
from aco_planner.core.problem import Problem
from aco_planner.core.result import PlanStatus
from aco_planner.core.world.spec import parse_world
import numpy as np
import pytest

BOX = {'bounds': {'min': [0, 0, 0], 'max': [8, 4, 4]}, 'resolution': 1,
       'obstacles': [{'type': 'box', 'center': [4, 1.5, 2], 'size': [2, 3, 4]}]}


@pytest.fixture(scope='module')
def planner():
    return Planner(parse_world(BOX), PlannerConfig(layering='geodesic', shortcut=False))


def test_every_variant_has_a_solver():
    """The schema's variant choices and the solvers agree, and an unknown name is refused."""
    meta = {name: m for name, _, _, m in schema()}['variant']
    assert set(meta['choices']) == set(solvers.SOLVERS)
    with pytest.raises(ValueError, match="no solver 'rrt'.*conventional"):
        solvers.solver_for('rrt')


def test_the_planner_runs_the_solver_its_variant_names(planner, monkeypatch):
    """A solver put under a name is what Planner.solve runs; its answer becomes the result."""
    seen = []

    class Reverse(solvers.GraphSolver):
        name = 'exact'

        def on_graph(self, lay, task):
            seen.append((lay.name, task.config.variant, task.deadline > 0,
                         task.objective.weighted))
            return solvers.Solution(lay.path_points(lay.exact_nodes()), PlanStatus.TIMEOUT,
                                    'exact')

    monkeypatch.setitem(solvers.SOLVERS, 'exact', Reverse())
    r = planner.plan([0.5, 3.5, 2], [7.5, 3.5, 2], planner.config.replace(variant='exact'))
    assert seen == [('geodesic', 'exact', True, False)]
    assert r.status is PlanStatus.TIMEOUT and r.path_source == 'exact'
    assert r.length == pytest.approx(r.optimum)


class Straight(solvers.Solver):
    """A solver that builds nothing: the straight segment between the ends, if it is free."""

    name = 'straight'

    def solve(self, task):
        a, b = task.world.grid.point(task.s_idx), task.world.grid.point(task.g_idx)
        if task.world.collision.segments_free([a], [b])[0]:
            return solvers.Solution(np.array([a, b]), PlanStatus.EXACT, 'straight')
        return solvers.Solution(None, PlanStatus.NO_VALID_PATH, 'straight',
                                error='the straight segment is blocked')


def test_a_solver_that_builds_no_graph_is_one_registration(planner, monkeypatch):
    """Registered once: a valid variant, run by the planner, its answer the result."""
    with pytest.raises(ValueError, match='variant must be one of'):
        PlannerConfig(variant='straight')
    monkeypatch.setitem(solvers.SOLVERS, 'straight', None)   # (taken out again after the test)
    solvers.register(Straight())
    cfg = planner.config.replace(variant='straight')
    assert 'straight' in {n: m for n, _, _, m in schema()}['variant']['choices']
    free = planner.plan([0, 4, 2], [8, 4, 2], cfg)
    assert free.ok and free.path_source == 'straight' and len(free.path) == 2
    assert free.layering == '' and free.optimum is None      # no graph was built
    blocked = planner.plan([0.5, 0.5, 2], [7.5, 0.5, 2], cfg)
    assert blocked.status is PlanStatus.NO_VALID_PATH and 'blocked' in blocked.error


def test_colony_with_no_time_left_answers_the_exact_path(planner):
    """Past the deadline before the colony starts: the graph's exact path, TIMEOUT."""
    a, b = np.array([0.5, 3.5, 2.0]), np.array([7.5, 3.5, 2.0])
    s, g = planner.snap(a), planner.snap(b)

    def task(deadline):
        return solvers.SolveTask(Problem(a, b), planner, planner.objective(), planner.config,
                                 a, b, s, g, deadline)

    sol = solvers.SOLVERS['improved'].solve(task(0.0))
    assert sol.status is PlanStatus.TIMEOUT and sol.source == 'exact' and sol.run is None
    np.testing.assert_array_equal(sol.path, sol.layering.path_points(
        sol.layering.exact_nodes()))
    ran = solvers.SOLVERS['conventional'].solve(task(float('inf')))
    assert ran.status is PlanStatus.EXACT and ran.source == 'aco' and ran.run.iterations > 0


def test_a_problem_keeps_the_settings_as_they_are(planner):
    """The tolerance rides in the problem: the planner's settings object is not rebuilt."""
    cfg = planner.config
    goal_in_box = [4.0, 1.5, 2.0]
    refused = planner.solve(Problem([0.5, 3.5, 2], goal_in_box), cfg)
    assert refused.status is PlanStatus.GOAL_OCCUPIED and 'tolerance' not in refused.error
    moved = planner.solve(Problem([0.5, 3.5, 2], goal_in_box, goal_tolerance=2.6), cfg)
    assert moved.ok and planner.collision.point_free(moved.path[-1])
    assert planner.config is cfg


@pytest.mark.parametrize('tol', [-0.1, float('nan'), float('inf'), True, '1'])
def test_a_bad_tolerance_is_refused_by_name(tol):
    with pytest.raises(ValueError, match='goal_tolerance'):
        Problem([0, 0, 0], [1, 1, 1], tol)


@pytest.mark.parametrize('start, words', [([1, 2], '3 finite numbers'),
                                          ('abc', '3 finite numbers'),
                                          ([1, float('nan'), 1], '3 finite numbers'),
                                          ([-1, 1, 1], 'outside the bounds')])
def test_a_bad_start_is_a_status_not_an_exception(planner, start, words):
    r = planner.solve(Problem(start, [7.5, 3.5, 2]))
    assert r.status is PlanStatus.INVALID_START and words in r.error


def test_a_graph_solver_finding_no_path_keeps_the_graphs_figures(planner, monkeypatch):
    """No path on a built graph: the solver's status and reason, the graph's optimum kept."""
    class Nothing(solvers.GraphSolver):
        name = 'nothing'

        def on_graph(self, lay, task):
            return solvers.Solution(None, PlanStatus.NO_VALID_PATH, 'aco', error='no ant')

    monkeypatch.setitem(solvers.SOLVERS, 'nothing', Nothing())
    r = planner.plan([0.5, 3.5, 2], [7.5, 3.5, 2], planner.config.replace(variant='nothing'))
    assert r.status is PlanStatus.NO_VALID_PATH and r.error == 'no ant' and not r.ok
    assert r.layering == 'geodesic' and r.variant == 'nothing' and r.optimum > 7.0
