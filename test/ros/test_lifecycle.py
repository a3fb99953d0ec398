"""The managed (lifecycle) node: every transition as a manager calls it, a plan in each state."""

import time

from aco_planner.ros.conversions import path_points
from aco_planner.ros.node import AcoPlannerNode
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from node_harness import harness_fixture, NodeHarness
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

START, GOAL = (0.0, 10.0, 0.0), (20.0, 10.0, 0.0)


class Managed(NodeHarness):
    """A managed node spinning in a thread, driven through its lifecycle services."""

    def __init__(self, **params):
        super().__init__({'managed': True, 'replan_period': 0.0, **params},
                         record=('/plan', '/diagnostics'), threads=4)
        self.change = self.client.node.create_client(ChangeState, '/aco_planner/change_state')
        self.get = self.client.node.create_client(GetState, '/aco_planner/get_state')

    def _call(self, client, request, timeout=60.0):
        deadline = time.monotonic() + timeout
        # ready once discovered; past 10 s the request goes out anyway and its answer
        # decides: in the full suite (many nodes of this name made and destroyed in one
        # process) service_is_ready stayed false for a whole minute once, on a live node
        ready_by = time.monotonic() + 10.0
        while not client.service_is_ready() and time.monotonic() < ready_by:
            self.client.executor.spin_once(timeout_sec=0.05)
        future = client.call_async(request)
        while not future.done():
            assert time.monotonic() < deadline, 'no answer'
            self.client.executor.spin_once(timeout_sec=0.05)
        return future.result()

    def transition(self, transition_id) -> bool:
        """Call change_state as nav2_lifecycle_manager does; return its success."""
        return self._call(self.change, ChangeState.Request(
            transition=Transition(id=transition_id))).success

    def state(self) -> str:
        return self._call(self.get, GetState.Request()).current_state.label

    def plan(self, start=START, goal=GOAL, tolerance=0.0, frame='map'):
        """Call GetPlan (START to GOAL by default); return (path, its diagnostics)."""
        return super().plan(start, goal, tolerance, frame)


@pytest.fixture
def managed():
    yield from harness_fixture(Managed)


def assert_refused(m, state):
    plans = m.node.handled_count('plans')
    path, diag = m.plan()
    assert not path.poses
    assert diag['error_code'] == 'INACTIVE' and diag['error_code_value'] == '200'
    assert f'the node is {state}' in diag['reason']
    assert m.node.handled_count('plans') == plans          # refused before any planning


def assert_plans(m):
    published = len(m.client.received['/plan'])
    path, diag = m.plan()
    assert diag['status'] == 'EXACT' and len(path.poses) >= 2
    assert tuple(path_points(path)[0]) == START and tuple(path_points(path)[-1]) == GOAL
    assert m.client.wait_for('/plan', published + 1, 10.0)      # published while active


def test_every_transition_and_a_plan_in_every_state(managed):
    m = managed()
    assert m.state() == 'unconfigured' and m.node.world_source == 'none'
    assert_refused(m, 'unconfigured')
    assert not m.transition(Transition.TRANSITION_ACTIVATE)      # not from unconfigured
    assert m.state() == 'unconfigured'

    assert m.transition(Transition.TRANSITION_CONFIGURE)
    assert m.state() == 'inactive' and m.node.world_source == 'file'    # the world loaded
    assert_refused(m, 'inactive')
    published = len(m.client.received['/plan'])

    assert m.transition(Transition.TRANSITION_ACTIVATE)
    assert m.state() == 'active'
    assert len(m.client.received['/plan']) == published
    assert_plans(m)

    assert m.transition(Transition.TRANSITION_DEACTIVATE)
    assert m.state() == 'inactive'
    assert_refused(m, 'inactive')
    assert m.transition(Transition.TRANSITION_ACTIVATE)            # and back
    assert_plans(m)
    assert m.transition(Transition.TRANSITION_DEACTIVATE)

    assert m.transition(Transition.TRANSITION_CLEANUP)
    assert m.state() == 'unconfigured' and m.node.world_source == 'none'   # world dropped
    assert m.node.world is None
    assert_refused(m, 'unconfigured')

    assert m.transition(Transition.TRANSITION_CONFIGURE)            # configured again
    assert m.node.world_source == 'file'
    assert m.transition(Transition.TRANSITION_ACTIVATE)
    assert_plans(m)

    assert not m.node.finished.is_set()
    assert m.transition(Transition.TRANSITION_ACTIVE_SHUTDOWN)
    assert m.state() == 'finalized' and m.node.finished.is_set()
    assert_refused(m, 'finalized')


@pytest.mark.parametrize('via', ['unconfigured', 'inactive'])
def test_shutdown_from_every_primary_state(managed, via):
    m = managed()
    if via == 'inactive':
        assert m.transition(Transition.TRANSITION_CONFIGURE)
    ids = {'unconfigured': Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
           'inactive': Transition.TRANSITION_INACTIVE_SHUTDOWN}
    assert m.transition(ids[via])
    assert m.state() == 'finalized' and m.node.finished.is_set()


def test_a_bad_world_file_fails_configure_and_stays_unconfigured(managed, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('bounds: {min: [0, 0, 0]}\n')
    m = managed(world_file=str(bad))
    assert not m.transition(Transition.TRANSITION_CONFIGURE)
    assert m.state() == 'unconfigured'
    assert_refused(m, 'unconfigured')


def test_world_topics_are_taken_only_once_configured(managed):
    from aco_planner.ros.conversions import points_to_cloud
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2
    m = managed(world_file='')
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = m.client.node.create_publisher(PointCloud2, '/occupied_cells', latched)
    pub.publish(points_to_cloud([[10.0, 10.0, 0.0]], 'map'))    # before configure: kept
    assert pub.get_subscription_count() == 0 and m.node.world_source == 'none'
    assert m.transition(Transition.TRANSITION_CONFIGURE)        # subscribes, gets it
    assert m.client.wait_until(lambda: m.node.world_source == 'occupied_cells', 10.0)
    assert m.transition(Transition.TRANSITION_CLEANUP)
    assert m.node.world_source == 'none'
    assert m.client.wait_until(lambda: pub.get_subscription_count() == 0, 10.0)


def test_the_unmanaged_node_is_active_at_once_and_managed_is_read_at_startup():
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = AcoPlannerNode(context=ctx, parameter_overrides=[
            Parameter('replan_period', value=0.0)])
        assert node.state_label() == 'active' and node.is_active()
        result = node.set_parameters([Parameter('managed', value=True)])[0]
        assert not result.successful and 'startup only' in result.reason
        assert node.get_parameter('managed').value is False
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
