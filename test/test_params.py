"""The parameter schema: validation names the bad value; presets differ where documented."""

from aco_planner.params import PlannerConfig, PRESETS, schema
import pytest


@pytest.mark.parametrize('changes, words', [
    ({'rho': 0.0}, 'rho must be > 0'),
    ({'rho': 1.0}, 'rho must be < 1'),
    ({'ants': 0}, 'ants must be >= 1'),
    ({'ants': 2.5}, 'ants must be an integer'),
    ({'iterations': True}, 'iterations must be an integer'),
    ({'variant': 'fast'}, 'variant must be one of'),
    ({'sweep_axis': 'w'}, 'sweep_axis must be one of'),
    ({'max_lateral_step': -2}, 'max_lateral_step must be >= -1'),
    ({'tau0': float('nan')}, 'tau0 must be finite'),
    ({'q_max': 'big'}, 'q_max must be a number'),
    ({'prune_dead_ends': 1}, 'prune_dead_ends must be true or false'),
    ({'fuzzy_d_points': (0.5, 0.2, 1.0)}, 'fuzzy_d_points must be 3 fractions'),
    ({'fuzzy_q_points': (0.0, 1.0)}, 'fuzzy_q_points must be 3 finite numbers'),
    ({'max_planning_time': 0.0}, 'max_planning_time must be > 0'),
])
def test_validation_names_the_parameter(changes, words):
    with pytest.raises(ValueError, match=words):
        PlannerConfig(**changes)


def test_every_field_has_a_description():
    names = [name for name, _, description, _ in schema() if description]
    assert len(names) == len(list(schema())) >= 20


def test_paper_preset_is_the_paper():
    paper = PlannerConfig.preset('paper')
    assert paper.rho == 0.7 and paper.max_lateral_step == -1
    assert not (paper.prune_dead_ends or paper.local_search or paper.shortcut)
    assert paper.tau_min_ratio == 0.0 and paper.elitist_weight == 0.0
    assert paper.ants == 20 and paper.iterations == 100
    assert set(PRESETS) == {'default', 'paper'}
    with pytest.raises(ValueError, match='preset must be one of'):
        PlannerConfig.preset('fastest')
