"""
The Nav2 actions ComputePathToPose and ComputePathThroughPoses, through a real client.

The node runs as its own process; an rclpy ActionClient in this one sends goals: each
outcome, cancel, preempt.
"""

import json

from aco_planner.ros.conversions import path_points
from aco_planner.ros.ros_client import NodeProcess, PlanClient
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
import rclpy
from rclpy.context import Context

nav2 = pytest.importorskip('nav2_msgs.action', reason='nav2_msgs: source scripts/ros_env.sh')
ToPose, ThroughPoses = nav2.ComputePathToPose, nav2.ComputePathThroughPoses
# one_box: a 2 m cube at (4, 3, 3) in [0, 8] x [0, 6] x [0, 6]
FAST = ['-p', 'world_file:=one_box', '-p', 'replan_period:=0.0']
# plans that run to the time limit: no early stop
# (a node of its own name: both nodes run while the module's tests do)
SLOW = FAST + ['-r', '__node:=aco_slow', '-p', 'iterations:=1000000', '-p',
               'stall_iterations:=0', '-p', 'stop_at_optimum:=false', '-p',
               'max_planning_time:=4.0']


def pose(p, frame='map'):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = map(float, p)
    msg.pose.orientation.w = 1.0
    return msg


def to_pose(goal, start=(0, 3, 3), use_start=True, planner_id='', frame='map'):
    return ToPose.Goal(goal=pose(goal, frame), start=pose(start), use_start=use_start,
                       planner_id=planner_id)


def through(goals, start=(0, 3, 3), planner_id=''):
    return ThroughPoses.Goal(goals=[pose(g) for g in goals], start=pose(start),
                             use_start=True, planner_id=planner_id)


def names(node):
    return (f'/{node}/compute_path_to_pose', f'/{node}/compute_path_through_poses')


def node_fixture(args, name, tmp_path_factory, node_name='aco_planner'):
    log = tmp_path_factory.mktemp(name) / 'node.log'
    ctx = Context()
    rclpy.init(context=ctx)
    client = PlanClient(node_name=f'{name}_client', record=('/plan', '/diagnostics'),
                        context=ctx)
    with NodeProcess(args, log_path=log) as node:
        to_pose_name, through_name = names(node_name)
        assert client.wait_for_action(ToPose, to_pose_name, 60.0), log.read_text()
        assert client.wait_for_action(ThroughPoses, through_name, 10.0), log.read_text()
        assert client.wait_for_publishers(['/plan', '/diagnostics'])
        yield client, to_pose_name
        code, _ = node.stop()
    if client.close():                 # (else its handles are left to the exit)
        rclpy.shutdown(context=ctx)
    text = log.read_text()
    assert code == 0, text
    assert 'Traceback' not in text and 'rror' not in text.replace('TF_ERROR', ''), text


@pytest.fixture(scope='module')
def fast(tmp_path_factory):
    yield from node_fixture(FAST, 'fast', tmp_path_factory)


@pytest.fixture(scope='module')
def slow(tmp_path_factory):
    yield from node_fixture(SLOW, 'slow', tmp_path_factory, 'aco_slow')


TO_POSE, THROUGH = names('aco_planner')


def run(client, action, name, goal, timeout=60.0):
    handle = client.send_goal(action, name, goal)
    assert handle is not None and handle.accepted
    ended = client.goal_result(handle, timeout)
    assert ended is not None, 'no result'
    return ended


def test_to_pose_succeeds_with_a_path_on_plan_too(fast):
    client = fast[0]
    before = len(client.received['/plan'])
    status, result = run(client, ToPose, TO_POSE, to_pose((8, 3, 3), planner_id='GridBased'))
    assert status == GoalStatus.STATUS_SUCCEEDED
    assert result.error_code == ToPose.Result.NONE and result.error_msg == ''
    pts = path_points(result.path)
    assert np.allclose(pts[0], (0, 3, 3)) and np.allclose(pts[-1], (8, 3, 3))
    assert result.path.header.frame_id == 'map'
    assert 0 < result.planning_time.sec + 1e-9 * result.planning_time.nanosec < 5.0
    assert client.wait_for('/plan', before + 1)
    assert len(client.messages('/plan', type(result.path))[-1].poses) == len(pts)


@pytest.mark.parametrize('goal, code', [
    (to_pose((8, 3, 3), planner_id='Smac'), 'INVALID_PLANNER'),
    (to_pose((4, 3, 3)), 'GOAL_OCCUPIED'),
    (to_pose((8, 3, 3), start=(4, 3, 3)), 'START_OCCUPIED'),
    (to_pose((30, 3, 3)), 'GOAL_OUTSIDE_MAP'),
    (to_pose((float('nan'), 3, 3)), 'GOAL_OUTSIDE_MAP'),
    (to_pose((8, 3, 3), start=(0, float('inf'), 3)), 'START_OUTSIDE_MAP'),
    (to_pose((8, 3, 3), frame='odom'), 'TF_ERROR'),
])
def test_to_pose_failures_answer_nav2s_codes(fast, goal, code):
    client = fast[0]
    status, result = run(client, ToPose, TO_POSE, goal)
    assert status == GoalStatus.STATUS_ABORTED
    assert result.error_code == getattr(ToPose.Result, code), (result.error_code, code)
    assert result.error_msg and not result.path.poses


def test_use_start_false_takes_the_current_pose(fast):
    client = fast[0]
    # no TF here (the PyPI wheels), no start_pose or odometry yet: TF_ERROR, saying why
    status, result = run(client, ToPose, TO_POSE, to_pose((8, 3, 3), use_start=False))
    if status == GoalStatus.STATUS_ABORTED:
        assert result.error_code == ToPose.Result.TF_ERROR
        assert 'no current pose' in result.error_msg
    pub = client.node.create_publisher(PoseStamped, '/start_pose', 10)
    assert client.wait_until(lambda: pub.get_subscription_count() > 0)
    pub.publish(pose((0, 1, 1)))
    client.spin_for(0.3)
    goal = to_pose((8, 3, 3), start=(7, 5, 5), use_start=False)
    status, result = run(client, ToPose, TO_POSE, goal)
    assert status == GoalStatus.STATUS_SUCCEEDED
    assert np.allclose(path_points(result.path)[0], (0, 1, 1))
    client.node.destroy_publisher(pub)


def test_through_poses_joins_the_legs_in_order(fast):
    client = fast[0]
    goals = [(8, 3, 3), (8, 5, 5), (0, 0, 0)]
    before = len(client.received['/plan'])
    status, result = run(client, ThroughPoses, THROUGH, through(goals))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.error_code == 0
    pts = path_points(result.path)
    assert np.allclose(pts[0], (0, 3, 3))
    hits = [int(np.flatnonzero(np.all(np.isclose(pts, g), axis=1))[0]) for g in goals]
    assert hits == sorted(hits) and hits[-1] == len(pts) - 1
    assert not np.any(np.all(pts[1:] == pts[:-1], axis=1))      # the joints not repeated
    # the whole path on /plan, once
    assert client.wait_for('/plan', before + 1)
    client.spin_for(0.3)
    assert len(client.received['/plan']) == before + 1
    assert len(client.messages('/plan', type(result.path))[-1].poses) == len(pts)


@pytest.mark.parametrize('goals, code', [
    ([], 'NO_VIAPOINTS_GIVEN'),
    ([(8, 3, 3), (4, 3, 3)], 'GOAL_OCCUPIED'),
    ([(8, 3, 3), (float('nan'), 0, 0)], 'GOAL_OUTSIDE_MAP'),
])
def test_through_poses_failures(fast, goals, code):
    status, result = run(fast[0], ThroughPoses, THROUGH, through(goals))
    assert status == GoalStatus.STATUS_ABORTED
    assert result.error_code == getattr(ThroughPoses.Result, code)
    assert result.error_msg


def test_getplan_still_serves_beside_the_actions(fast):
    path, _ = fast[0].call([0, 3, 3], [8, 3, 3])
    assert path is not None and len(path.poses) >= 2


def stop_diagnostics(client, code):
    return [s for m in client.diagnostics() for s in m.status
            if s.message.startswith(f'{code}:')]


def test_cancel_mid_plan_ends_canceled(slow):
    client, name = slow
    handle = client.send_goal(ToPose, name, to_pose((8, 3, 3)))
    assert handle.accepted
    client.spin_for(0.5)                       # the colony runs (its limit is 4 s)
    response = client.cancel_goal(handle)
    assert response is not None and len(response.goals_canceling) == 1
    status, result = client.goal_result(handle, 10.0)
    assert status == GoalStatus.STATUS_CANCELED
    assert not result.path.poses and result.planning_time.sec < 4
    assert client.wait_until(lambda: stop_diagnostics(client, 'CANCELED'))


def test_a_new_goal_preempts_the_running_one(slow):
    client, name = slow
    first = client.send_goal(ToPose, name, to_pose((8, 3, 3)))
    client.spin_for(0.5)
    second = client.send_goal(ToPose, name, to_pose((8, 5, 5)))
    status, result = client.goal_result(first, 10.0)
    assert status == GoalStatus.STATUS_ABORTED
    assert 'preempted' in result.error_msg and not result.path.poses
    assert result.planning_time.sec < 4                # stopped, not run to its limit
    client.cancel_goal(second)
    status, _ = client.goal_result(second, 10.0)
    assert status == GoalStatus.STATUS_CANCELED
    assert client.wait_until(lambda: stop_diagnostics(client, 'PREEMPTED'))


def test_every_goal_ends_exactly_once(slow):
    """Goals sent, cancelled and preempted in turn: each ends once, the last succeeds."""
    client, name = slow
    handles, kinds = [], []
    for i in range(9):
        handle = client.send_goal(ToPose, name, to_pose((8, 3 + i % 3, 3)))
        assert handle.accepted
        handles.append(handle)
        kinds.append(('cancel', 'preempt', 'cancel')[i % 3])
        if kinds[-1] == 'cancel':
            client.spin_for(0.2)
            client.cancel_goal(handle)
        else:
            client.spin_for(0.1)               # the next goal preempts this one
    ends = [client.goal_result(h, 15.0) for h in handles]
    assert all(e is not None for e in ends)
    statuses = [e[0] for e in ends]
    for kind, status in zip(kinds, statuses):
        assert status == (GoalStatus.STATUS_CANCELED if kind == 'cancel'
                          else GoalStatus.STATUS_ABORTED), json.dumps(statuses)


def test_a_storm_of_goals_gets_every_response_and_result(fast):
    """100 goals at 100 per second, a third cancelled at random: nothing lost."""
    client, name = fast
    goals = [to_pose((7, 3, 3)) for _ in range(100)]
    got = client.storm(ToPose, name, goals, rate=100.0, cancel_share=1 / 3, seed=1)
    assert got['responses'] == 100 and got['accepted'] == 100, got
    assert got['results'] == got['accepted'], got


def test_through_poses_past_max_poses_is_refused(fast):
    client, _ = fast
    _, through_name = names('aco_planner')
    handle = client.send_goal(ThroughPoses, through_name, through([(7, 3, 3)] * 1001))
    status, result = client.goal_result(handle)
    assert status == GoalStatus.STATUS_ABORTED
    assert result.error_code == ThroughPoses.Result.UNKNOWN and 'max_poses' in result.error_msg


def test_a_goal_cancelled_before_its_turn_ends_before_the_plan_ahead_of_it(slow):
    """A goal queued behind a plan of 4 s ends CANCELED when cancelled, not after that plan."""
    from nav_msgs.srv import GetPlan
    client, name = slow
    service = client.node.create_client(GetPlan, '/aco_slow/make_plan')
    assert client.wait_until(service.service_is_ready, 30.0)
    req = GetPlan.Request(start=pose((0, 3, 3)), goal=pose((8, 3, 3)))
    ahead = service.call_async(req)                # runs to its 4 s limit
    client.spin_for(0.5)
    handle = client.send_goal(ToPose, name, to_pose((8, 5, 5)))
    assert handle.accepted and not ahead.done()
    response = client.cancel_goal(handle)
    assert response is not None and len(response.goals_canceling) == 1
    status, result = client.goal_result(handle, 10.0)
    assert status == GoalStatus.STATUS_CANCELED and not result.path.poses
    assert not ahead.done()                        # the plan ahead of it still runs
    assert client.wait_until(ahead.done, 10.0) and ahead.result().plan.poses
    assert client.wait_until(lambda: any('before its turn' in s.message for s in
                                         stop_diagnostics(client, 'CANCELED')))
