"""
Nav2 planner-server parity, checked through ROS as a Nav2 stack calls it.

IsPathValid on the node's world, dense paths from GetPlan and the actions, a planner per
``planner_id``, and ``min_turn_radius``; the node runs as its own process on the paper world.
"""

from aco_planner.core.planner import Planner
from aco_planner.core.world.files import load_world
from aco_planner.ros.conversions import path_points, path_to_msg
from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Time
import numpy as np
from paths import WORLDS
import pytest
from test_actions import node_fixture, pose, run

nav2_srv = pytest.importorskip('nav2_msgs.srv', reason='nav2_msgs: source scripts/ros_env.sh')
nav2 = pytest.importorskip('nav2_msgs.action', reason='nav2_msgs: source scripts/ros_env.sh')
IsPathValid, ToPose = nav2_srv.IsPathValid, nav2.ComputePathToPose
PAPER = ['-p', 'world_file:=paper_terrain', '-p', 'replan_period:=0.0']
START, GOAL = (0.0, 10.0, 0.0), (20.0, 8.0, 0.0)


@pytest.fixture(scope='module')
def paper(tmp_path_factory):
    yield from node_fixture(PAPER, 'paper', tmp_path_factory)


@pytest.fixture(scope='module')
def turning(tmp_path_factory):
    # (and IsPathValid's requests through rclpy's own conversion)
    args = PAPER + ['-r', '__node:=aco_turn', '-p', 'min_turn_radius:=2.0', '-p',
                    'fast_path_reader:=false']
    yield from node_fixture(args, 'turning', tmp_path_factory, 'aco_turn')


@pytest.fixture(scope='module')
def world():
    spec = load_world(WORLDS / 'paper_terrain.yaml')
    return spec, Planner(spec)


def goal_to(planner_id='', start=START, goal=GOAL):
    return ToPose.Goal(goal=pose(goal), start=pose(start), use_start=True,
                       planner_id=planner_id)


def is_valid(client, path, node='aco_planner'):
    response, _ = client.call_service(IsPathValid, f'/{node}/is_path_valid',
                                      IsPathValid.Request(path=path), timeout=30.0)
    assert response is not None
    return response.is_valid, list(response.invalid_pose_indices)


def dense_and_above(path, world, spacing=1.0):
    spec, planner = world
    pts = path_points(path)
    np.testing.assert_allclose(pts[[0, -1]], [START, GOAL])
    assert np.linalg.norm(np.diff(pts, axis=0), axis=1).max() <= spacing + 1e-9
    assert planner.collision.points_free(pts).all()                  # above the terrain
    assert planner.collision.segments_free_reference(pts[:-1], pts[1:]).all()
    return pts


def test_getplan_and_the_action_give_dense_paths_above_the_terrain(paper, world):
    client, to_pose_name = paper
    path, _ = client.call(START, GOAL)
    assert path is not None and len(path.poses) > 15        # more than the corners
    dense_and_above(path, world)
    status, result = run(client, ToPose, to_pose_name, goal_to())
    assert status == GoalStatus.STATUS_SUCCEEDED
    dense_and_above(result.path, world)


def test_the_nodes_own_plan_is_valid_and_a_line_through_the_hills_is_not(paper, world):
    client, _ = paper
    path, _ = client.call(START, GOAL)
    assert is_valid(client, path) == (True, [])
    xs = np.linspace(0.0, 20.0, 81)
    line = np.stack([xs, np.full_like(xs, 10.0), np.zeros_like(xs)], axis=1)
    valid, bad = is_valid(client, path_to_msg(line, 'map', path.header.stamp))
    in_hill = np.flatnonzero(~world[1].collision.points_free(line))
    assert not valid and len(in_hill) > 0 and set(in_hill) <= set(bad)


def test_a_path_leaving_the_map_an_empty_path_and_another_frame_are_invalid(paper):
    client, _ = paper
    up = np.array([[10.0, 10.0, 15.0], [10.0, 10.0, 19.5], [10.0, 10.0, 21.0]])
    valid, bad = is_valid(client, path_to_msg(up, 'map', Time()))
    assert not valid and bad == [1, 2]
    assert is_valid(client, path_to_msg(up[:0], 'map', Time())) == (False, [])
    assert is_valid(client, path_to_msg(up[:2], 'odom', Time())) == (False, [])
    assert is_valid(client, path_to_msg(up[:2], 'map', Time())) == (True, [])


@pytest.mark.parametrize('planner_id', ['GridBased', 'improved', 'conventional', 'exact'])
def test_each_planner_id_plans(paper, planner_id):
    client, to_pose_name = paper
    status, result = run(client, ToPose, to_pose_name, goal_to(planner_id))
    assert status == GoalStatus.STATUS_SUCCEEDED, result.error_msg
    assert result.error_code == ToPose.Result.NONE and len(result.path.poses) > 2


def test_an_unknown_planner_id_is_invalid_planner(paper):
    client, to_pose_name = paper
    status, result = run(client, ToPose, to_pose_name, goal_to('no_such_planner'))
    assert status == GoalStatus.STATUS_ABORTED
    assert result.error_code == ToPose.Result.INVALID_PLANNER
    assert 'no_such_planner' in result.error_msg


def test_min_turn_radius_bounds_the_turning_angle(turning, paper, world):
    client, to_pose_name = turning
    status, result = run(client, ToPose, to_pose_name, goal_to())
    assert status == GoalStatus.STATUS_SUCCEEDED, result.error_msg
    pts = dense_and_above(result.path, world)
    d = np.diff(pts, axis=0)
    length = np.linalg.norm(d, axis=1)
    cos = np.einsum('ij,ij->i', d[:-1], d[1:]) / (length[:-1] * length[1:])
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    assert np.all(angle <= 0.5 * (length[:-1] + length[1:]) / 2.0 * 1.1)
    assert is_valid(client, result.path, 'aco_turn') == (True, [])
    plain, _ = paper[0].call(START, GOAL)
    assert length.sum() <= 1.15 * np.linalg.norm(np.diff(path_points(plain), axis=0),
                                                 axis=1).sum()
