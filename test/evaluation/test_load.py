"""Load and faults, as deployed (processes); resource caps named in every refusal."""

from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.result import PlanStatus
from aco_planner.core.world.spec import parse_world
from aco_planner.evaluation.reliability import (kill_scenario, load_scenario, sigint_scenario,
                                                timeout_scenario)
from aco_planner.ros.conversions import (cloud_to_points, ConversionError, markers_to_operations,
                                         points_to_cloud)
from aco_planner.ros.node import AcoPlannerNode
from nav_msgs.srv import GetPlan
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from visualization_msgs.msg import Marker, MarkerArray


def test_load_with_world_updates_and_a_publisher_restart(tmp_path):
    f = load_scenario(clients=4, calls=125, workdir=tmp_path)
    assert f['calls'] == 500 and f['answers'] == 500
    assert f['unanswered'] == 0 and f['wrong_answers'] == 0, f
    assert f['worlds_planned_in'] > 10 and f['worlds_after_publisher_restart'] > 0, f
    assert f['node_alive_at_end'] and f['node_exit_code'] == 0


def test_node_killed_mid_plan_and_restarted(tmp_path):
    f = kill_scenario(tmp_path)
    assert f['killed_mid_plan'] and f['restarted_service'] and f['answer_after_restart']
    assert f['exit_code_after_restart'] == 0


def test_sigint_ends_the_node_with_exit_code_0(tmp_path):
    f = sigint_scenario(tmp_path)
    assert f['planning_when_signalled']
    assert f['busy_exit_code'] == 0 and f['idle_exit_code'] == 0
    assert f['busy_log_noise'] == []           # quiet: cancel, join, then destroy


def test_max_planning_time_answers_timeout_with_the_best_path_so_far():
    # how close the answer comes to the limit is a figure of `reliability`, not a test
    for row in timeout_scenario(limits=(0.5,)):
        assert row['status'] == 'TIMEOUT' and row['has_path']


def test_grid_point_cap_is_named():
    """max_grid_points bounds the region of a plan (and the planes' whole grid), not the world."""
    spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [10, 10, 10]}, 'resolution': 0.1})
    pl = Planner(spec, PlannerConfig(max_grid_points=5000))       # a world of 1,030,301 points
    near = pl.plan([1, 1, 1], [1.5, 1.2, 1.1])
    assert near.ok and near.layering == 'geodesic' and near.region_points <= 5000
    far = pl.plan([1, 1, 1], [9, 9, 9])
    assert far.status is PlanStatus.TOO_LARGE and 'max_grid_points = 5000' in far.error
    planes = pl.plan([1, 1, 1], [9, 9, 9], pl.config.replace(layering='planes'))
    assert 'max_grid_points = 5000' in planes.error


def test_cloud_and_marker_caps_are_named():
    with pytest.raises(ConversionError, match='max_points_per_cloud = 5'):
        cloud_to_points(points_to_cloud([[1, 1, 1]] * 6, 'map'), 5)
    m = Marker(type=Marker.SPHERE_LIST)
    m.points = [m.pose.position] * 9
    with pytest.raises(ConversionError, match='max_markers_per_array = 8'):
        markers_to_operations(MarkerArray(markers=[m]), 'map', 8)
    # the cubes of a voxel cube list (octomap_server's vis array) count as cells instead
    m.type = Marker.CUBE_LIST
    m.header.frame_id = 'map'
    m.scale.x = m.scale.y = m.scale.z = 0.5
    assert len(markers_to_operations(MarkerArray(markers=[m]), 'map', 8, 9)) == 1
    with pytest.raises(ConversionError, match='9 cubes of cube lists exceed max_points_per_cl'):
        markers_to_operations(MarkerArray(markers=[m]), 'map', 8, 8)
    m.pose.orientation.z, m.pose.orientation.w = 0.6, 0.8      # rotated: a box per point
    with pytest.raises(ConversionError, match='max_markers_per_array = 8'):
        markers_to_operations(MarkerArray(markers=[m]), 'map', 8, 100)


def test_list_points_are_read_at_once_and_a_bad_one_is_named():
    from geometry_msgs.msg import Point
    m = Marker(type=Marker.CUBE_LIST, id=3)
    m.header.frame_id = 'map'
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = 0.5
    m.points = [Point(x=float(i), y=1.0, z=2.0) for i in range(1000)]
    (op,) = markers_to_operations(MarkerArray(markers=[m]), 'map', 10_000)
    (voxels,) = op[2]
    assert voxels.size == 0.5 and voxels.centers.shape == (1000, 3)
    assert voxels.centers[999].tolist() == [999.0, 1.0, 2.0]
    m.points[7] = Point(x=1.0, y=float('inf'), z=2.0)
    with pytest.raises(ConversionError, match=r'marker 0 \(ns .*, id 3\): point 7 has a non-fin'):
        markers_to_operations(MarkerArray(markers=[m]), 'map', 10_000)


def test_node_refuses_over_the_caps():
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = AcoPlannerNode(context=ctx, parameter_overrides=[
            Parameter('replan_period', value=0.0), Parameter('max_points_per_cloud', value=5)])
        before = node.world
        node.on_cloud(points_to_cloud([[1, 1, 1]] * 6, 'map'))
        assert node.world is before and node.internal_errors == 0
        assert node.set_parameters([Parameter('max_grid_points', value=100)])[0].successful
        req = GetPlan.Request()
        req.start.header.frame_id = req.goal.header.frame_id = 'map'
        req.goal.pose.position.x = 20.0
        req.goal.pose.orientation.w = 1.0
        res = node.make_plan(req, GetPlan.Response())
        assert not res.plan.poses            # the world is over the cap: an empty answer
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_big_voxel_worlds_are_drawn_in_coarser_cubes_that_cover_them():
    from aco_planner.core.world.spec import Voxels, WorldSpec
    from aco_planner.ros.markers import display_cubes, obstacle_markers
    rng = np.random.default_rng(2)
    cells = (np.unique(rng.integers(0, 60, (5000, 3)), axis=0) + 0.5) * 0.05
    centres, edge = display_cubes(cells, 0.05, 600)
    assert len(centres) <= 600 and edge in (0.1, 0.2, 0.4, 0.8)
    k = 2 * round(edge / 0.1)                        # cells per block edge: a power of two
    assert k & (k - 1) == 0
    blocks = set(map(tuple, np.floor(centres / edge).astype(int)))
    assert all(tuple(b) in blocks for b in np.floor(cells / edge).astype(int))   # all covered
    assert display_cubes(cells, 0.05, len(cells))[1] == 0.05                      # under the cap
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(3.0, 3.0, 3.0), resolution=0.1,
                     obstacles=(Voxels(cells, 0.05),))
    (m,) = obstacle_markers(spec, [], 'map', None, 600)
    assert m.type == Marker.CUBE_LIST and m.scale.x == edge and len(m.points) == len(centres)
