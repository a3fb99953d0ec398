"""
SIGINT with goals in flight: every accepted goal gets its result before the process exits.

The node runs as its own process; an rclpy ActionClient in this one sends the goals.
"""

import sys

from aco_planner.ros.conversions import points_to_cloud
from aco_planner.ros.ros_client import NodeProcess, PlanClient
from action_msgs.msg import GoalStatus
from node_harness import LATCHED
from paths import ROOT
import pytest
import rclpy
from rclpy.context import Context
from sensor_msgs.msg import PointCloud2

nav2 = pytest.importorskip('nav2_msgs.action', reason='nav2_msgs: source scripts/ros_env.sh')
ToPose = nav2.ComputePathToPose
ACTION = '/aco_planner/compute_path_to_pose'
SLOW = ['-p', 'world_file:=one_box', '-p', 'replan_period:=0.0', '-p', 'iterations:=1000000',
        '-p', 'stall_iterations:=0', '-p', 'stop_at_optimum:=false', '-p',
        'max_planning_time:=30.0']


def _goal(p):
    goal = ToPose.Goal(use_start=True)
    for pose, xyz in ((goal.goal, p), (goal.start, (0, 3, 3))):
        pose.header.frame_id = 'map'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, xyz)
        pose.pose.orientation.w = 1.0
    return goal


@pytest.fixture
def client():
    ctx = Context()
    rclpy.init(context=ctx)
    c = PlanClient(node_name='shutdown_client', context=ctx,
                   record=('/plan', '/diagnostics', '/aco_planner/markers'))
    yield c
    if c.close():                 # (else its handles are left to the exit)
        rclpy.shutdown(context=ctx)


def _publish_world(client):
    """Publish a one-cell cloud; wait until the node has taken it (its world's markers)."""
    pub = client.node.create_publisher(PointCloud2, '/occupied_cells', LATCHED)
    pub.publish(points_to_cloud([[5, 5, 5]], 'map'))
    assert client.wait_until(lambda: client.received['/aco_planner/markers'], 30.0)


def _sigint_with_a_goal(client, node, log, before=None):
    assert client.wait_for_action(ToPose, ACTION, 60.0), log.read_text()
    if before is not None:
        before()
    handle = client.send_goal(ToPose, ACTION, _goal((7, 3, 3)))
    assert handle is not None and handle.accepted
    result = handle.get_result_async()
    client.spin_for(0.5)                            # the goal plans (or waits on its world)
    assert not result.done()
    node.proc.send_signal(2)
    assert client.wait_until(lambda: result.done() or node.proc.poll() is not None, 10.0)
    client.spin_for(0.2)
    assert result.done(), 'the goal got no result before the process exited'
    code, _ = node.stop(timeout=5.0)                # (SIGKILL past 5 s: code -9)
    return result.result(), code


def test_sigint_aborts_a_planning_goal_with_a_result(client, tmp_path):
    log = tmp_path / 'node.log'
    with NodeProcess(SLOW, log_path=log) as node:
        got, code = _sigint_with_a_goal(client, node, log)
    assert got.status == GoalStatus.STATUS_ABORTED
    assert 'shutting down' in got.result.error_msg
    assert code == 0, log.read_text()


def test_sigint_during_a_world_build_that_never_ends(client, tmp_path):
    """A goal waiting on a stuck build is aborted with a result; the process exits 0."""
    log = tmp_path / 'node.log'
    args = ['-p', "world_file:=''", '-p', 'replan_period:=0.0', '-p', 'max_planning_time:=30.0']
    command = [sys.executable, str(ROOT / 'test' / 'stuck_build_node.py')]

    with NodeProcess(args, command=command, log_path=log) as node:
        got, code = _sigint_with_a_goal(client, node, log, lambda: _publish_world(client))
    assert got.status == GoalStatus.STATUS_ABORTED
    assert 'shutting down' in got.result.error_msg
    assert code == 0, log.read_text()


def test_getplan_on_a_stuck_build_answers_timeout(client, tmp_path):
    log = tmp_path / 'node.log'
    args = ['-p', "world_file:=''", '-p', 'replan_period:=0.0', '-p', 'max_planning_time:=0.5']
    command = [sys.executable, str(ROOT / 'test' / 'stuck_build_node.py')]
    with NodeProcess(args, command=command, log_path=log) as node:
        assert client.wait_for_service(60.0), log.read_text()
        _publish_world(client)
        path, _ = client.call([0, 10, 0], [20, 8, 0], timeout=30.0)
        assert path is not None and not path.poses            # answered, not hung
        code, _ = node.stop(timeout=5.0)
    assert code == 0, log.read_text()
    assert 'still being built' in log.read_text()
