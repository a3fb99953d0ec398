"""config/aco_planner.yaml lists every parameter of the schema at its default."""

from aco_planner.core.params import PlannerConfig, schema
from aco_planner.ros.node_config import NodeConfig, params_markdown, params_yaml
from paths import ROOT
import yaml


def test_config_file_and_schema_agree():
    data = yaml.safe_load((ROOT / 'config' / 'aco_planner.yaml').read_text())
    params = data['aco_planner']['ros__parameters']
    expected = {}
    for cls in (PlannerConfig, NodeConfig):
        for name, default, _, _ in schema(cls):
            expected[name] = list(default) if isinstance(default, tuple) else default
    assert params == expected
    assert (ROOT / 'config' / 'aco_planner.yaml').read_text() == params_yaml()


def test_planner_and_node_parameters_do_not_collide():
    a = {n for n, *_ in schema(PlannerConfig)}
    b = {n for n, *_ in schema(NodeConfig)}
    assert not a & b


def test_parameters_page_is_generated_from_the_schema():
    page = (ROOT / 'docs' / 'parameters.md').read_text()
    assert page == params_markdown()
    for cls in (PlannerConfig, NodeConfig):
        for name, *_ in schema(cls):
            assert f'| `{name}` |' in page
