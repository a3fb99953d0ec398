"""The parameter schema: validation names the bad value; presets differ where documented."""

import dataclasses
import pickle

from aco_planner.core.budget import LimitSettings
from aco_planner.core.layering.settings import LayeringSettings
from aco_planner.core.method.settings import ColonySettings
from aco_planner.core.objective import ObjectiveSettings
from aco_planner.core.params import PlannerConfig, PRESETS, schema
from aco_planner.core.smoothing.settings import SmoothingSettings
from aco_planner.core.solvers import SolverSettings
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


def test_the_settings_are_sections_owned_by_their_rooms():
    cfg = PlannerConfig(ants=7, layering='planes', clearance=0.5, max_grid_points=1000)
    kinds = {name: type(getattr(cfg, name)) for name, _ in PlannerConfig.SECTIONS}
    assert kinds == {'solver': SolverSettings, 'colony': ColonySettings,
                     'graph': LayeringSettings, 'objective': ObjectiveSettings,
                     'smoothing': SmoothingSettings, 'limits': LimitSettings}
    # flat names route to their section and read back
    assert cfg.colony.ants == cfg.ants == 7 and cfg.graph.layering == 'planes'
    assert cfg.objective.clearance == 0.5 and cfg.limits.max_grid_points == 1000
    # every flat name is in exactly one section, in the schema's order
    names = [n for n, *_ in schema()]
    assert len(names) == len(set(names)) == len(PlannerConfig.OWNER)
    assert list(cfg.to_dict()) == names
    # a section replaced whole, or one setting of it; the rest kept
    other = cfg.replace(colony=ColonySettings(ants=3), rho=0.5)
    assert other.ants == 3 and other.rho == 0.5 and other.graph == cfg.graph
    assert cfg.replace(seed=4) != cfg and cfg.replace(seed=4).replace(seed=0) == cfg
    assert pickle.loads(pickle.dumps(cfg)) == cfg and hash(cfg) == hash(cfg.replace())


def test_settings_are_frozen_and_unknown_names_refused():
    cfg = PlannerConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.ants = 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.colony.ants = 3
    with pytest.raises(ValueError, match=r"unknown setting\(s\) \['antz'\]"):
        PlannerConfig(antz=3)
    with pytest.raises(ValueError, match='colony must be a ColonySettings'):
        PlannerConfig(colony=LayeringSettings())
    with pytest.raises(AttributeError, match='no setting'):
        getattr(cfg, 'antz')


def test_paper_preset_is_the_paper():
    paper = PlannerConfig.preset('paper')
    assert paper.rho == 0.7 and paper.max_lateral_step == -1
    assert not (paper.prune_dead_ends or paper.local_search or paper.shortcut)
    assert paper.tau_min_ratio == 0.0 and paper.elitist_weight == 0.0
    assert paper.ants == 20 and paper.iterations == 100
    assert set(PRESETS) == {'default', 'paper'}
    with pytest.raises(ValueError, match='preset must be one of'):
        PlannerConfig.preset('fastest')


def test_the_core_imports_no_ros():
    """The core modules run without rclpy and message packages."""
    import subprocess
    import sys
    code = ('import sys\n'
            'class Block:\n'
            '    def find_spec(self, name, path=None, target=None):\n'
            '        if name.split(".")[0] in ("rclpy", "nav_msgs", "geometry_msgs", '
            '"sensor_msgs", "visualization_msgs", "diagnostic_msgs", "std_msgs"):\n'
            '            raise ImportError("blocked " + name)\n'
            'sys.meta_path.insert(0, Block())\n'
            'import aco_planner.cli, aco_planner.evaluation.perf\n'
            'import aco_planner.evaluation.reproduce, aco_planner.evaluation.bench\n'
            'from aco_planner import Planner, load_world\n'
            'from aco_planner.core.world.spec import bundled_world_path\n'
            'print(Planner(load_world(bundled_world_path())).plan().status.value)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'EXACT'
