"""Bad input, property-based (hypothesis): over 1,000 generated cases across every input."""

from aco_planner.evaluation.fuzz import run_kind
from aco_planner.ros.node import AcoPlannerNode
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

# 2,200 generated cases across the inputs (the issue asks for at least 1,000)
CASES = {'world_file': 600, 'point_cloud': 400, 'marker_array': 400, 'occupancy_grid': 300,
         'get_plan': 200, 'parameter': 300}


@pytest.fixture
def make_node():
    made = []
    ctx = Context()
    rclpy.init(context=ctx)

    def make(**params):
        params.setdefault('replan_period', 0.0)
        node = AcoPlannerNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        made.append(node)
        return node
    yield make
    for n in made:
        n.destroy_node()
    rclpy.shutdown(context=ctx)


def test_world_files():
    counts = run_kind('world_file', None, CASES['world_file'])
    assert sum(counts.values()) == CASES['world_file']
    assert counts.get('rejected', 0) > 50 and counts.get('accepted', 0) > 20, counts


@pytest.mark.parametrize('kind', ['point_cloud', 'marker_array', 'occupancy_grid'])
def test_world_messages(make_node, kind):
    node = make_node(max_markers_per_array=30, max_points_per_cloud=20)
    counts = run_kind(kind, node, CASES[kind])
    assert sum(counts.values()) == CASES[kind]
    taken = counts.get('accepted', 0) + counts.get('accepted, no change', 0)
    assert counts.get('rejected', 0) > 10 and taken > 5, counts
    assert node.internal_errors == 0


def test_get_plan_requests(make_node):
    node = make_node(max_planning_time=0.3, iterations=20)
    counts = run_kind('get_plan', node, CASES['get_plan'])
    assert sum(counts.values()) == CASES['get_plan']
    assert counts.get('refused', 0) > 10 and counts.get('planned', 0) > 5, counts


def test_parameters(make_node):
    node = make_node()
    counts = run_kind('parameter', node, CASES['parameter'])
    assert sum(counts.values()) == CASES['parameter']
    assert counts.get('refused', 0) > 10 and counts.get('accepted', 0) > 10, counts
