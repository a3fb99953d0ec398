"""The objective owns the cost of a move: a new term, given to it alone, reaches every part."""

from aco_planner.core.grid.workspace import Grid
from aco_planner.core.objective import Costs, LENGTHS, Objective, Term
from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.world.spec import parse_world
import numpy as np
import pytest


class Altitude(Term):
    """A toy term: flying high costs (f = z / top), a drone told to stay low."""

    reach = 0.0                            # the field does not depend on the obstacles

    def __init__(self, weight):
        self.weight = float(weight)

    @property
    def key(self):
        return ('altitude', self.weight)

    def field(self, grid):
        z = grid.all_points()[..., 2]
        return (z / z.max()).astype(np.float32)


def open_world():
    return parse_world({'bounds': {'min': [0, 0, 0], 'max': [12, 4, 6]}, 'resolution': 0.5})


A, B = (0.5, 2.0, 5.0), (11.5, 2.0, 5.0)    # both ends high up


@pytest.mark.parametrize('layering', ['planes', 'geodesic'])
@pytest.mark.parametrize('variant', ['exact', 'improved'])
def test_a_term_given_to_the_objective_alone_is_honoured_by_every_layering(layering, variant):
    spec = open_world()
    cfg = PlannerConfig(layering=layering, variant=variant, seed=1)
    plain = Planner(spec, cfg).plan(A, B)
    low = Planner(spec, cfg, terms=[Altitude(3.0)])
    r = low.plan(A, B)
    assert plain.ok and r.ok, (plain.error, r.error)
    # without the term the straight line; with it the path dips to where moves cost less
    assert np.abs(plain.path[:, 2] - 5.0).max() < 1e-9
    assert r.path[:, 2].min() < 2.5
    objective = low.objective()
    assert objective.weighted and objective.key == (('altitude', 3.0),)
    # the reported cost is the objective's of the path, below the straight line's
    assert r.cost == pytest.approx(objective.path_cost(r.path), rel=1e-9)
    assert r.cost < objective.path_cost(np.array([A, B]))
    assert objective.lower_bound(A, B) <= r.cost
    # the graph's optimum is a cost too: the exact solver's graph path costs it, the
    # colony's no less
    if variant == 'exact':
        assert r.graph_cost == pytest.approx(r.optimum, rel=1e-9)
    else:
        assert r.graph_cost >= r.optimum * (1 - 1e-9)


def test_the_shortcut_never_raises_the_objectives_cost():
    spec = open_world()
    low = Planner(spec, PlannerConfig(variant='exact', shortcut=False), terms=[Altitude(3.0)])
    r = low.plan(A, B)
    short = low.shortcut(r.path, objective=low.objective())
    cost = low.objective().path_cost
    assert cost(short) <= cost(r.path) + 1e-9
    assert short[:, 2].min() < 2.5               # the shortcut keeps the dip


def test_costs_are_lengths_without_terms():
    grid = Grid((0, 0, 0), (4, 4, 4), 1.0)
    objective = Objective(grid)
    assert not objective.weighted and objective.costs() is LENGTHS
    assert objective.edge_factors(np.array([0]), np.array([1])) is None
    np.testing.assert_allclose(objective.segment_costs([[0, 0, 0]], [[3, 4, 0]]), [5.0])
    assert objective.path_cost([[0, 0, 0], [3, 4, 0], [3, 4, 2]]) == pytest.approx(7.0)


def test_several_terms_sum_their_weighted_fields():
    grid = Grid((0, 0, 0), (4, 4, 4), 1.0)
    objective = Objective(grid, [Altitude(1.0), Altitude(3.0)])
    f = Altitude(1.0).field(grid).reshape(-1)
    costs = objective.costs()
    assert isinstance(costs, Costs) and costs.weight == 4.0
    # F = 1 f + 3 f = 4 f: a move between two points costs L (1 + 4 (f(a) + f(b)) / 2)
    a, b = 0, len(f) - 1
    got = objective.edge_costs(np.array([2.0]), np.array([a]), np.array([b]))
    assert got[0] == pytest.approx(2.0 * (1 + 2.0 * (f[a] + f[b])), rel=1e-6)


def test_a_term_that_gives_a_bad_field_is_refused():
    class Negative(Altitude):
        def field(self, grid):
            return -super().field(grid)

    objective = Objective(Grid((0, 0, 0), (4, 4, 4), 1.0), [Negative(1.0)])
    with pytest.raises(ValueError, match='field >= 0'):
        objective.costs()


@pytest.mark.parametrize('weight', [float('nan'), float('inf'), -1.0])
def test_a_bad_term_weight_is_refused(weight):
    with pytest.raises(ValueError, match='finite and >= 0'):
        Objective(Grid((0, 0, 0), (4, 4, 4), 1.0), [Altitude(weight)])


def test_a_term_of_weight_zero_is_no_term():
    objective = Objective(Grid((0, 0, 0), (4, 4, 4), 1.0), [Altitude(0.0)])
    assert objective.terms == () and objective.costs() is LENGTHS
