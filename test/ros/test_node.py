"""The node in process, with real publishers, subscribers and service clients."""

import math
import struct
import time
import warnings

from aco_planner.core.collision.checker import CollisionWorld
from aco_planner.core.world.files import load_world
from aco_planner.core.world.spec import Box, Cylinder, Sphere, Voxels, WorldSpec
from aco_planner.ros.conversions import path_points, points_to_cloud
from aco_planner.ros.resend import retrying_send
from aco_planner.ros.ros_client import diag_values
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from msg_yaml import message_from_yaml
from nav_msgs.msg import OccupancyGrid, Path as PathMsg
from nav_msgs.srv import GetPlan
from node_harness import harness_fixture, NodeHarness
import numpy as np
from paths import EXAMPLES, WORLDS
import pytest
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import Marker, MarkerArray

EXAMPLES = EXAMPLES

# the worlds of msg_examples, written out here (not converted by the node's code)
EXAMPLE_CELLS = WorldSpec(
    bounds_min=(0.0, 0.0, 0.0), bounds_max=(20.0, 20.0, 20.0), resolution=1.0,
    obstacles=(Voxels(np.array([[10.0, y, z] for y in (9, 10, 11) for z in (9, 10, 11)]),
                      1.0),))
EXAMPLE_MARKERS = WorldSpec(
    bounds_min=(0.0, 0.0, 0.0), bounds_max=(20.0, 20.0, 20.0), resolution=1.0,
    obstacles=(Box(center=(5.0, 10.0, 10.0), size=(1.0, 6.0, 6.0), rpy=(0.0, 0.0, math.pi / 4)),
               Sphere(center=(10.0, 10.0, 10.0), radius=2.0),
               Cylinder(center=(15.0, 10.0, 10.0), radius=1.5, height=8.0),
               Voxels(np.array([[12.5, 10.0, 10.0], [12.5, 11.0, 10.0], [12.5, 9.0, 10.0]]),
                      1.0),
               Sphere(center=(17.5, 10.0, 13.0), radius=0.5),
               Sphere(center=(17.5, 10.0, 7.0), radius=0.5)))


@pytest.fixture
def harness():
    yield from harness_fixture(
        lambda **params: NodeHarness({'replan_period': 0.0, **params}))


def assert_free(spec_or_world, pts):
    world = spec_or_world if isinstance(spec_or_world, CollisionWorld) else \
        CollisionWorld(spec_or_world)
    assert world.segments_free_reference(pts[:-1], pts[1:]).all()


def test_make_plan_on_the_default_world(harness):
    h = harness()
    path, diag = h.plan([0, 10, 0], [20, 8, 0])
    pts = path_points(path)
    assert path.header.frame_id == 'map' and len(pts) >= 2
    paper = load_world(WORLDS
                       / 'paper_terrain.yaml')
    assert_free(paper, pts)                      # the world file, read by the test
    np.testing.assert_allclose(pts[0], [0, 10, 0])
    np.testing.assert_allclose(pts[-1], [20, 8, 0])
    for p in path.poses:
        q = p.pose.orientation
        assert math.isclose(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2, 1.0, rel_tol=1e-6)
    # each pose but the last faces the next point: its x axis is the direction of travel
    q = path.poses[0].pose.orientation
    yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y ** 2 + q.z ** 2))
    d = pts[1] - pts[0]
    assert yaw == pytest.approx(math.atan2(d[1], d[0]), abs=1e-6)
    assert diag['status'] == 'EXACT' and diag['error_code'] == 'NONE'
    assert diag['world_source'] == 'file' and diag['variant'] == 'improved'
    for key in ('length', 'optimum', 'gap_percent', 'iterations', 'best_iteration',
                'planning_time_ms', 'ants', 'dead_ants', 'allowed_edges', 'world_source'):
        assert key in diag
    # shortened by line of sight (the default): at most the graph's optimum (+2 %), at least
    # the straight line
    assert float(diag['length']) <= 1.02 * float(diag['optimum'])
    assert float(diag['length']) >= np.linalg.norm([20.0, -2.0, 0.0]) - 1e-9
    assert h.client.wait_for('/plan', 1) and h.client.wait_for('/aco_planner/convergence', 1)
    conv = h.client.messages('/aco_planner/convergence', Float64MultiArray)[-1]
    assert len(conv.data) == int(diag['iterations'])
    # the world's markers, then the plan's; the topic is latched with depth 1, so a client that
    # matches late sees only the newest of them: wait for the one that holds the path

    def newest_kinds():
        received = h.client.messages('/aco_planner/markers', MarkerArray)
        return {(m.ns, m.type) for m in received[-1].markers} if received else set()
    assert h.client.wait_until(lambda: ('path', Marker.LINE_STRIP) in newest_kinds(), 5)
    markers = h.client.messages('/aco_planner/markers', MarkerArray)[-1].markers
    kinds = {(m.ns, m.type) for m in markers}
    assert ('terrain', Marker.TRIANGLE_LIST) in kinds and ('path', Marker.LINE_STRIP) in kinds
    assert markers[0].action == Marker.DELETEALL


def test_last_pose_takes_the_goal_orientation(harness):
    h = harness()
    req = message_from_yaml(EXAMPLES / 'get_plan_request.yaml', GetPlan.Request)
    req.goal.pose.orientation.z, req.goal.pose.orientation.w = 0.6, 0.8
    path, _ = h.client.call_request(req)
    o = path.poses[-1].pose.orientation
    assert (o.z, o.w) == pytest.approx((0.6, 0.8))


def test_world_from_occupied_cells(harness):
    h = harness(world_file='')
    empty, diag = h.plan([0, 10, 10], [20, 10, 10])
    assert not empty.poses and 'no world' in diag['reason']
    cloud = message_from_yaml(EXAMPLES / 'occupied_cells.yaml', PointCloud2)
    h.wait_world(h.publish('occupied_cells', PointCloud2, cloud))
    path, diag = h.plan([0, 10, 10], [20, 10, 10])
    assert diag['world_source'] == 'occupied_cells' and diag['status'] == 'EXACT'
    pts = path_points(path)
    assert_free(EXAMPLE_CELLS, pts)
    assert float(diag['length']) > 20.0          # the wall piece forces a detour


def test_world_from_markers_with_delete(harness):
    h = harness(world_file='')
    ma = message_from_yaml(EXAMPLES / 'obstacles.yaml', MarkerArray)
    h.wait_world(h.publish('obstacles', MarkerArray, ma))
    spec = h.node.world.spec
    assert len(spec.obstacles) == 3 + 1 + 2      # CUBE_LIST -> one voxels entry, SPHERE_LIST -> 2
    path, diag = h.plan([0, 10, 10], [20, 10, 10])
    assert diag['world_source'] == 'obstacles' and path.poses
    assert_free(EXAMPLE_MARKERS, path_points(path))
    assert not CollisionWorld(EXAMPLE_MARKERS).segments_free_reference(
        [[0, 10, 10]], [[20, 10, 10]])[0]        # the straight line would hit them
    h.wait_world(h.publish('obstacles', MarkerArray,
                           message_from_yaml(EXAMPLES / 'obstacles_delete.yaml', MarkerArray)))
    assert len(h.node.world.spec.obstacles) == 5
    clear = MarkerArray(markers=[Marker(action=Marker.DELETEALL)])
    h.wait_world(h.publish('obstacles', MarkerArray, clear))
    assert h.node.world.spec.obstacles == ()
    _, diag = h.plan([0, 10, 10], [20, 10, 10])
    assert float(diag['length']) == pytest.approx(20.0)


def test_volatile_world_topics(harness):
    h = harness(world_file='', world_topics_volatile=True)
    pub = h.client.node.create_publisher(PointCloud2, '/occupied_cells', 10)   # volatile
    cloud = message_from_yaml(EXAMPLES / 'occupied_cells.yaml', PointCloud2)
    before = h.node.world_revision
    # volatile: a message sent before the subscription matched is lost, so send it until
    # the node takes it (each wait ends as soon as the world's revision changes)
    for _ in range(100):
        pub.publish(cloud)
        if h.client.wait_until(lambda: h.node.world_revision != before, 0.1):
            break
    assert h.node.world_source == 'occupied_cells'


def test_world_from_map(harness):
    h = harness(world_file='', bounds_max=[19.0, 19.0, 1.0], map_height=2.0)
    grid = message_from_yaml(EXAMPLES / 'map.yaml', OccupancyGrid)
    h.wait_world(h.publish('map', OccupancyGrid, grid))
    path, diag = h.plan([2, 5, 0.5], [18, 5, 0.5])
    pts = path_points(path)
    assert diag['world_source'] == 'map' and len(pts)
    assert pts[:, 1].max() >= 15.0               # around the wall's open end at y = 15
    wall = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(19.0, 19.0, 1.0), resolution=1.0,
                     obstacles=(Box(center=(10.5, 7.5, 1.0), size=(1.0, 15.0, 2.0)),))
    assert_free(wall, pts)


@pytest.mark.parametrize('topic, msg_type, make', [
    ('occupied_cells', PointCloud2,
     lambda: points_to_cloud([[1, 1, 1], [float('nan'), 1, 1]], 'map')),
    ('occupied_cells', PointCloud2, lambda: points_to_cloud([[1, 1, 1]], 'odom')),
    ('occupied_cells', PointCloud2,
     lambda: _truncated(points_to_cloud([[1, 1, 1], [2, 2, 2]], 'map'))),
    ('obstacles', MarkerArray, lambda: _marker_array(scale=0.0)),
    ('obstacles', MarkerArray, lambda: _marker_array(frame='odom')),
    ('obstacles', MarkerArray, lambda: _marker_array(quat_w=0.0)),
    ('obstacles', MarkerArray, lambda: _marker_array(mtype=Marker.ARROW)),
    ('map', OccupancyGrid, lambda: _grid(data=[0, 0, 0])),
    ('map', OccupancyGrid, lambda: _grid(data=[0, 0, 0, 101])),
    ('map', OccupancyGrid, lambda: _grid(resolution=0.0)),
])
def test_bad_messages_are_dropped_and_the_world_kept(harness, topic, msg_type, make):
    h = harness()
    before = h.node.world_revision
    h.publish_and_wait(topic, msg_type, make())
    assert h.node.world_revision == before and h.node.world_source == 'file'
    path, diag = h.plan([0, 10, 0], [20, 8, 0])
    assert path.poses and diag['status'] == 'EXACT'


def _truncated(cloud):
    cloud.data = bytes(cloud.data)[:-4]
    return cloud


def _marker_array(scale=1.0, frame='map', quat_w=1.0, mtype=Marker.CUBE):
    m = Marker()
    m.header.frame_id = frame
    m.type = mtype
    m.pose.position.x = m.pose.position.y = m.pose.position.z = 5.0
    m.pose.orientation.w = quat_w
    m.scale.x = m.scale.y = m.scale.z = scale
    return MarkerArray(markers=[m])


def _grid(data=(0, 0, 0, 0), resolution=1.0):
    g = OccupancyGrid()
    g.header.frame_id = 'map'
    g.info.width = g.info.height = 2
    g.info.resolution = resolution
    g.info.origin.orientation.w = 1.0
    g.data = list(data)
    return g


@pytest.mark.parametrize('start, goal, tol, frame, code', [
    ([-5, 10, 0], [20, 8, 0], 0.0, 'map', 'START_OUTSIDE_MAP'),
    ([0, 10, 0], [20, 8, 30], 0.0, 'map', 'GOAL_OUTSIDE_MAP'),
    ([10, 7, 1], [20, 8, 0], 0.0, 'map', 'START_OCCUPIED'),
    ([0, 10, 0], [10, 7, 1], 0.0, 'map', 'GOAL_OCCUPIED'),
    ([0, 10, 0], [20, 8, 0], 0.0, 'odom', 'TF_ERROR'),
    ([float('nan'), 10, 0], [20, 8, 0], 0.0, 'map', 'START_OUTSIDE_MAP'),
])
def test_failures_answer_an_empty_path_with_a_code(harness, start, goal, tol, frame, code):
    h = harness()
    path, diag = h.plan(start, goal, tolerance=tol, frame=frame)
    assert not path.poses
    assert diag['error_code'] == code and diag['reason']


def test_goal_tolerance_through_the_service(harness):
    h = harness()
    # (10, 7, 1) lies deep in the hill (h ~ 7); the surface is within 7 m straight up
    path, diag = h.plan([0, 10, 0], [10, 7, 1], tolerance=7.0)
    assert path.poses and diag['status'] == 'EXACT'
    end = path_points(path)[-1]
    assert np.linalg.norm(end - [10, 7, 1]) <= 7.0


def test_a_preferred_clearance_through_the_node(harness):
    """The clearance parameter reaches the plan; diagnostics and the marker report it."""
    h = harness(clearance=1.0, clearance_weight=2.0, world_file='one_box')
    path, diag = h.plan([0, 3, 3], [8, 3, 3])
    assert path.poses and diag['status'] == 'EXACT'
    assert float(diag['min_clearance']) > 0.5               # round the box, not along it
    assert 0.0 <= float(diag['share_within_clearance']) < 0.5
    assert float(diag['cost']) >= float(diag['length']) > 8.0
    assert h.node.set_parameters([Parameter('clearance', value=0.0)])[0].successful
    _, hugging = h.plan([0, 3, 3], [8, 3, 3])
    assert float(hugging['min_clearance']) < 0.1 < float(diag['min_clearance'])
    assert float(hugging['length']) < float(diag['length'])

    def path_marker():
        received = h.client.messages('/aco_planner/markers', MarkerArray)
        got = [m for m in received[-1].markers if m.ns == 'path'] if received else []
        return got[0] if got else None
    assert h.client.wait_until(lambda: path_marker() is not None, 5)
    m = path_marker()
    assert len(m.colors) == len(m.points) and len(m.points) >= 2


def test_timer_replanning_and_warm_start(harness):
    h = harness(replan_period=0.2, start_source='parameter', start=[0.0, 10.0, 0.0])
    goal = message_from_yaml(EXAMPLES / 'goal_pose.yaml', PoseStamped)
    pub = h.client.node.create_publisher(PoseStamped, '/goal_pose', 10)
    pub.publish(goal)
    assert h.client.wait_for('/plan', 1, 10.0)
    first = h.client.messages('/plan', PathMsg)[-1]
    np.testing.assert_allclose(path_points(first)[-1], [20, 8, 0])
    plans, ticks = h.node.handled_count('plans'), h.node.handled_count('on_timer')
    assert h.client.wait_until(lambda: h.node.handled_count('on_timer') >= ticks + 3)
    assert h.node.handled_count('plans') == plans == 1   # nothing changed: no new plan
    assert len(h.client.received['/plan']) == 1
    goal.pose.position.y = 12.0
    pub.publish(goal)
    assert h.client.wait_for('/plan', 2, 10.0)
    diags = h.wait_diagnostics(2)
    assert diags[0]['warm_start'] == 'False' and diags[-1]['warm_start'] == 'True'


def test_parameters_are_validated_at_run_time(harness):
    h = harness()
    bad = h.node.set_parameters([Parameter('rho', value=1.5)])[0]
    assert not bad.successful and 'rho' in bad.reason          # the descriptor's range
    edge = h.node.set_parameters([Parameter('rho', value=1.0)])[0]
    assert not edge.successful and 'rho must be < 1' in edge.reason   # the schema's (0, 1)
    assert h.node.get_parameter('rho').value == pytest.approx(0.7)
    wrong = h.node.set_parameters([Parameter('ants', value='many')])[0]
    assert not wrong.successful and 'ants must be an integer' in wrong.reason
    ok = h.node.set_parameters([Parameter('ants', value=7),
                                Parameter('max_lateral_step', value=1)])
    assert all(r.successful for r in ok)
    _, diag = h.plan([0, 10, 0], [20, 8, 0])
    assert diag['ants'] == '7'
    nofile = h.node.set_parameters([Parameter('world_file', value='/nonexistent.yaml')])[0]
    assert not nofile.successful and 'nonexistent.yaml' in nofile.reason
    assert h.node.world_source == 'file'


def test_a_map_too_big_for_max_memory_mb_is_refused_and_the_world_stays(harness, tmp_path):
    huge = tmp_path / 'huge.3dmap'
    huge.write_text('voxel 40000 40000 2000\n10 10 0\n10 11 0\n')
    h = harness(max_memory_mb=1024)
    revision = h.node.world_revision
    # read and built off the executor: taken, then refused once the file is read, and
    # world_file set back to the file in use
    assert h.node.set_parameters([Parameter('world_file', value=str(huge))])[0].successful
    assert h.client.wait_until(lambda: any(
        s.name == 'aco_planner: world' and 'huge.3dmap' in s.message
        and 'max_memory_mb' in s.message for d in h.client.diagnostics() for s in d.status),
        10.0)
    assert h.client.wait_until(
        lambda: h.node.get_parameter('world_file').value == 'paper_terrain', 5.0)
    assert h.node.world_revision == revision and h.node.world_source == 'file'
    path, diag = h.plan([0, 10, 0], [20, 8, 0])          # the paper world still plans
    assert path.poses and diag['status'] == 'EXACT'


def test_startup_with_an_invalid_parameter_uses_the_default(harness):
    h = harness(rho=3.0, ants=5)
    assert h.node.planner_cfg.rho == pytest.approx(0.7) and h.node.planner_cfg.ants == 5
    assert h.node.get_parameter('rho').value == pytest.approx(0.7)


def test_paper_preset_parameter(harness):
    h = harness(preset='paper', max_lateral_step=2)
    cfg = h.node.planner_cfg
    assert cfg.rho == 0.7 and not cfg.local_search and not cfg.prune_dead_ends
    assert cfg.max_lateral_step == 2             # given explicitly: it wins over the preset
    assert h.node.get_parameter('local_search').value is False


def test_requests_beyond_the_queue_are_refused(harness):
    h = harness(max_queue=0, stall_iterations=0, iterations=100000, stop_at_optimum=False,
                max_planning_time=1.5)
    req = message_from_yaml(EXAMPLES / 'get_plan_request.yaml', GetPlan.Request)
    slow = h.client.client.call_async(req)
    assert h.client.wait_until(lambda: h.node.busy)   # the first plan runs
    refused, _ = h.client.call_request(req, timeout=5.0)
    assert refused is not None and not refused.poses
    assert not slow.done()                           # refused while the first plan still runs
    assert h.client.wait_until(slow.done, 10.0)
    assert slow.result().plan.poses                  # TIMEOUT with the best path so far
    diags = h.wait_diagnostics(2)
    codes = [d['error_code'] for d in diags]
    assert 'UNKNOWN' in codes and 'TIMEOUT' in codes
    assert any('max_queue = 0' in d['reason'] for d in diags)


def test_a_world_update_never_changes_a_plan_in_progress(harness):
    h = harness(stall_iterations=0, iterations=100000, max_planning_time=3.0,
                stop_at_optimum=False)
    req = message_from_yaml(EXAMPLES / 'get_plan_request.yaml', GetPlan.Request)
    running = h.client.client.call_async(req)
    assert h.client.wait_until(lambda: h.node.busy)
    cloud = points_to_cloud([[x, y, z] for x in range(21) for y in range(21) for z in (0, 1, 2)],
                            'map')
    h.wait_world(h.publish('occupied_cells', PointCloud2, cloud))
    # the update landed while the plan ran (it has 3 s to run; the world takes milliseconds)
    assert h.node.world_revision == 2 and h.node.busy and not running.done()
    assert h.client.wait_until(running.done, 10.0)
    pts = path_points(running.result().plan)
    diag = h.wait_diagnostics(1)[-1]
    assert diag['world_revision'] == '1' and diag['world_source'] == 'file'
    assert len(pts) and h.node.world_revision == 2


class _Log:
    def __init__(self):
        self.lines = []

    def info(self, msg):
        self.lines.append(('info', msg))

    def error(self, msg):
        self.lines.append(('error', msg))


def _flaky_send(drops):
    """Return a send_response that warns like rclpy for its first ``drops`` calls."""
    sent = []

    def send(response, header):
        if len(sent) < drops:
            sent.append(None)
            warnings.warn('failed to send response (timeout): client will not receive response',
                          RuntimeWarning)
        else:
            sent.append((response, header))
    return send, sent


def test_an_answer_dropped_before_the_client_matched_is_sent_again():
    send, sent = _flaky_send(drops=3)
    log = _Log()
    retrying_send(send, log)('answer', 'header')
    assert sent == [None, None, None, ('answer', 'header')]
    assert log.lines == [('info', 'answer sent on attempt 4 (the client had not matched yet)')]


def test_an_answer_that_cannot_be_sent_is_logged_and_other_warnings_pass():
    send, sent = _flaky_send(drops=100)
    log = _Log()
    retrying_send(send, log, attempts=5)('answer', 'header')
    assert len(sent) == 5 and log.lines[0][0] == 'error' and '5 attempts' in log.lines[0][1]

    def other(response, header):
        warnings.warn('something else', UserWarning)
    with pytest.warns(UserWarning, match='something else'):
        retrying_send(other, log)('answer', 'header')


def test_the_dropped_answer_warning_of_rclpy_is_recognised():
    """A best-effort service never matches a reliable client's reader: rclpy's real warning."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('drop_test', context=ctx)
    try:
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        service = node.create_service(GetPlan, 'drop_test_plan', lambda req, res: res,
                                      qos_profile=qos)
        log = _Log()
        service.send_response = retrying_send(service.send_response, log, attempts=2)
        client = node.create_client(GetPlan, 'drop_test_plan')
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        future = client.call_async(GetPlan.Request())
        deadline = time.monotonic() + 15
        while not log.lines and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert log.lines and log.lines[0][0] == 'error', log.lines
        assert 'after 2 attempts: failed to send response (timeout)' in log.lines[0][1]
        assert not future.done()
        executor.shutdown()
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def test_plans_on_a_movingai_map_world_file(harness, tmp_path):
    """world_file takes a .3dmap: a route through the one gap of a wall, planned via GetPlan."""
    cells = [f'3 {y} {z}' for y in range(5) for z in range(3) if (y, z) != (4, 1)]
    path = tmp_path / 'wall.3dmap'
    path.write_text('voxel 7 5 3\n' + '\n'.join(cells) + '\n')
    h = harness(world_file=str(path))
    plan, diag = h.plan([0, 0, 1], [6, 0, 1])
    pts = path_points(plan)
    assert diag['status'] == 'EXACT' and diag['world_source'] == 'file'
    # through the gap: where the path crosses x = 3 it is inside the gap's cell
    k = int(np.flatnonzero(np.diff(np.sign(pts[:, 0] - 3.0)))[0])
    u = (3.0 - pts[k, 0]) / (pts[k + 1, 0] - pts[k, 0]) if pts[k + 1, 0] != pts[k, 0] else 0.0
    crossing = pts[k] + u * (pts[k + 1] - pts[k])
    assert 3.5 <= crossing[1] <= 4.5 and 0.5 <= crossing[2] <= 1.5, crossing
    cells_here = np.array([[3, y, z] for y in range(5) for z in range(3) if (y, z) != (4, 1)])
    world = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(6.0, 4.0, 2.0), resolution=1.0,
                      obstacles=(Voxels(cells_here.astype(float), 1.0),))
    assert CollisionWorld(world).segments_free(pts[:-1], pts[1:]).all()
    assert diag['layering'] in ('planes', 'geodesic') and int(diag['region_points']) > 0
    bad = tmp_path / 'bad.3dmap'
    bad.write_text('voxel 7 5 3\n3 9 1\n')
    revision = h.node.world_revision
    assert h.node.set_parameters([Parameter('world_file', value=str(bad))])[0].successful
    assert h.client.wait_until(
        lambda: h.node.get_parameter('world_file').value == str(path), 10.0)
    assert h.node.world_revision == revision


def test_messages_that_change_nothing_keep_the_world(harness):
    """An empty MarkerArray, deletes of unknown markers, the same cloud again: no new world."""
    h = harness()
    before = h.node.world
    for msg in (MarkerArray(), MarkerArray(markers=[Marker(action=Marker.DELETE, id=7)])):
        h.node.on_markers(msg)
        assert h.node.world is before and h.node.world_source == 'file'
    cloud = message_from_yaml(EXAMPLES / 'occupied_cells.yaml', PointCloud2)
    h.node.on_cloud(cloud)
    rev = h.node.world_revision
    assert rev == before.revision + 1 and h.node.world_source == 'occupied_cells'
    h.node.on_cloud(cloud)                             # republished, as octomap_server does
    assert h.node.world_revision == rev


@pytest.mark.parametrize('phase', [0.0, 0.5])     # cells centred on the grid, or half-offset
def test_a_cloud_changed_far_from_a_route_keeps_its_graph(harness, phase):
    h = harness(world_file='', bounds_max=[40.0, 20.0, 20.0])
    cells = [[10, y, z] for y in range(5, 16) for z in range(5, 16)]      # a wall piece
    cells = (np.array(cells, float) + phase).tolist()
    h.node.on_cloud(points_to_cloud(cells, 'map'))
    path, diag = h.plan([0, 10, 10], [20, 10, 10])
    assert diag['layering'] == 'geodesic' and path.poses
    old = h.node.planner()
    keys = old.cached_graphs()
    far, near = [38 + phase, 2 + phase, 2 + phase], [12 + phase, 10 + phase, 10 + phase]
    h.node.on_cloud(points_to_cloud(cells + [far], 'map'))              # far from the region
    new = h.node.planner()
    assert new is not old and keys <= new.cached_graphs()
    h.node.on_cloud(points_to_cloud(cells + [far, near], 'map'))        # on it
    newer = h.node.planner()
    assert not keys & newer.cached_graphs()
    path, diag = h.plan([0, 10, 10], [20, 10, 10])
    assert_free(h.node.world.spec, path_points(path))


def test_plans_on_an_octomap_world_file_with_the_parameters(harness, tmp_path):
    from aco_planner.core.world.mapfiles import save_octomap
    g = np.indices((2, 40, 20)).reshape(3, -1).T
    wall = (g + [20, 0, 0] + 0.5) * 0.05
    hole = (np.abs(wall[:, 1] - 1.0) < 0.25) & (np.abs(wall[:, 2] - 0.5) < 0.25)
    corners = np.array([[0.025, 0.025, 0.025], [1.975, 1.975, 0.975]])
    bt = tmp_path / 'scan.bt'
    save_octomap(np.vstack([wall[~hole], corners]), 0.05, bt)
    h = harness(world_file=str(bt), resolution=0.1, robot_radius=0.05)
    path, diag = h.plan([0.3, 0.3, 0.5], [1.7, 0.3, 0.5])
    spec = h.node.world.spec
    assert diag['status'] == 'EXACT' and spec.resolution == 0.1 and spec.robot_radius == 0.05
    assert_free(spec, path_points(path))
    rev = h.node.world_revision                       # a new radius re-reads the file
    assert h.node.set_parameters([Parameter('robot_radius', value=0.3)])[0].successful
    h.wait_world(rev)
    assert h.node.world_revision == rev + 1 and h.node.world.spec.robot_radius == 0.3
    cut = tmp_path / 'cut.bt'
    cut.write_bytes(bt.read_bytes()[:50])
    assert h.node.set_parameters([Parameter('world_file', value=str(cut))])[0].successful
    assert h.client.wait_until(lambda: any(
        s.name == 'aco_planner: world' and str(cut) in s.message
        for d in h.client.diagnostics() for s in d.status), 10.0)
    assert h.client.wait_until(
        lambda: h.node.get_parameter('world_file').value == str(bt), 5.0)


def test_map_and_cloud_parameters_convert_the_last_message_again(harness):
    h = harness(world_file='', bounds_max=[19.0, 19.0, 4.0], map_height=2.0)
    h.node.on_map(message_from_yaml(EXAMPLES / 'map.yaml', OccupancyGrid))
    low = h.node.world.spec
    assert h.node.set_parameters([Parameter('map_height', value=3.5)])[0].successful
    high = h.node.world.spec
    assert high is not low and h.node.world_source == 'map'
    assert max(o.center[2] + o.size[2] / 2 for o in high.obstacles) == pytest.approx(3.5)
    # a cloud, then a bigger cell size: the same centres, cubes of the new edge
    h.node.on_cloud(points_to_cloud([[5, 5, 1], [6, 5, 1]], 'map'))
    assert h.node.world.spec.obstacles[0].size == 1.0
    assert h.node.set_parameters([Parameter('cell_size', value=3.0)])[0].successful
    assert h.node.world.spec.obstacles[0].size == 3.0


def test_world_file_emptied_at_run_time_means_no_world(harness):
    h = harness()
    assert h.node.world_source == 'file'
    assert h.node.set_parameters([Parameter('world_file', value='')])[0].successful
    empty, diag = h.plan([0, 10, 0], [20, 8, 0])
    assert not empty.poses and 'no world' in diag['reason']


def test_frame_changes_drop_topic_worlds_and_refuse_an_empty_frame(harness):
    h = harness()                                # the paper world file, frame map
    h.node.on_cloud(points_to_cloud([[5, 5, 5]], 'map'))
    assert h.node.world_source == 'occupied_cells'
    res = h.node.set_parameters([Parameter('frame_id', value='odom')])[0]
    assert res.successful, res.reason            # the file is not in use: not validated
    assert h.node.world_source == 'none' and h.node.node_cfg.frame_id == 'odom'
    refused = h.node.set_parameters([Parameter('frame_id', value='')])[0]
    assert not refused.successful and 'frame_id' in refused.reason
    h.node.on_cloud(points_to_cloud([[5, 5, 5]], 'odom'))
    assert h.node.world_source == 'occupied_cells'
    _, diag = h.plan([0, 10, 0], [20, 8, 0], frame='odom')
    assert diag['status'] == 'EXACT'


def test_parameters_that_do_not_apply_change_nothing(harness):
    h = harness()                                # a YAML world: its own radius and resolution
    rev = h.node.world_revision
    for name, value in (('robot_radius', 3.0), ('resolution', 0.5)):
        assert h.node.set_parameters([Parameter(name, value=value)])[0].successful
        assert h.node.world_revision == rev and h.node.world_source == 'file'
    assert h.node.world.spec.robot_radius == 0.0


def test_plans_never_take_the_threads_of_parameters_and_topics(harness):
    """max_queue raised at run time: waiting plans leave the executor's threads free."""
    h = harness(max_planning_time=3.0, stall_iterations=0, iterations=1000000,
                stop_at_optimum=False,
                local_search=False)
    assert h.node.set_parameters([Parameter('max_queue', value=20)])[0].successful
    client = h.client
    futures = []
    for _ in range(10):
        req = GetPlan.Request()
        req.start.header.frame_id = req.goal.header.frame_id = 'map'
        req.start.pose.position.y = 10.0
        req.goal.pose.position.x, req.goal.pose.position.y = 20.0, 8.0
        req.goal.pose.orientation.w = 1.0
        futures.append(client.client.call_async(req))
    assert client.wait_until(lambda: h.node.pending == 10)   # the first plan runs, nine wait
    assert not any(f.done() for f in futures)
    # a parameter change and a world message are served while they wait
    params = client.node.create_client(SetParameters, '/aco_planner/set_parameters')
    assert params.wait_for_service(10.0)
    got = params.call_async(SetParameters.Request(parameters=[
        Parameter('replan_period', value=0.0).to_parameter_msg()]))
    rev = h.node.world_revision
    h.publish('obstacles', MarkerArray, _marker_array())
    assert client.wait_until(got.done, 20.0)      # (on a starved executor: never)
    assert got.result().results[0].successful
    assert client.wait_until(lambda: h.node.world_revision != rev, 20.0)
    assert h.node.world_revision == rev + 1
    assert sum(f.done() for f in futures) <= 1    # both before the plans were through
    h.node.shutdown_plans()                          # end the waiting plans quickly


def test_pruned_octomap_leaves_in_a_cloud_fill_their_blocks(harness):
    # octomap_server's centres of a slab x 8..16 m of 8 m pruned leaves (at 1 m cells: centred
    # on multiples of 4 m, y and z 0..24 m) and of one finest cell: the slab seals the volume
    h = harness(world_file='', cell_size=1.0)
    leaves = [[12.0, y, z] for y in (4.0, 12.0, 20.0) for z in (4.0, 12.0, 20.0)]
    h.wait_world(h.publish('occupied_cells', PointCloud2,
                           points_to_cloud(leaves + [[2.5, 2.5, 2.5]], 'map')))
    voxels = h.node.world.spec.obstacles[0]
    assert len(voxels.centers) == 8 * 21 * 21 + 1   # the cells within a cell of the volume
    sealed, diag = h.plan([0, 10, 10], [20, 10, 10])
    assert not sealed.poses and diag['error_code'] == 'NO_VALID_PATH'
    # read as one cell a point (the old reading), the slab is nine cubes with room around them
    assert h.node.set_parameters([Parameter('cloud_cells', value='uniform')])[0].successful
    assert len(h.node.world.spec.obstacles[0].centers) == 10
    path, diag = h.plan([0, 10, 10], [20, 10, 10])
    assert path.poses and diag['world_source'] == 'occupied_cells'
    # octree forced on a cloud with a point that is no leaf centre: refused, world kept
    h.node.on_cloud(points_to_cloud(leaves + [[3.2, 2.5, 2.5]], 'map'))
    assert len(h.node.world.spec.obstacles[0].centers) == 10
    res = h.node.set_parameters([Parameter('cloud_cells', value='octree')])[0]
    assert not res.successful and 'not centres of OctoMap leaves' in res.reason


def test_octomap_server_cloud_and_vis_array_give_the_scan_itself(harness, tmp_path):
    from aco_planner.core.world.mapfiles import save_octomap
    from aco_planner.evaluation.building import octomap_server_messages
    # a wall 0.4 m thick of 0.1 m cells with a hole: the tree prunes it into bigger leaves
    g = np.indices((4, 20, 10)).reshape(3, -1).T
    wall = (g + [8, 0, 0] + 0.5) * 0.1
    hole = (np.abs(wall[:, 1] - 1.0) < 0.3) & (np.abs(wall[:, 2] - 0.5) < 0.3)
    cells = wall[~hole]
    bt = tmp_path / 'wall.bt'
    save_octomap(cells, 0.1, bt)
    centres, per_size, markers = octomap_server_messages(bt)
    assert len(per_size) > 1 and len(centres) < len(cells)        # pruned leaves among them
    lengths = []
    h = harness(world_file='', bounds_max=[2.0, 2.0, 1.0], resolution=0.1, cell_size=0.1,
                robot_radius=0.05, max_markers_per_array=len(centres) - 1)   # cubes: cells
    for feed in ('cloud', 'markers'):                  # the latest world wins
        if feed == 'cloud':
            h.node.on_cloud(points_to_cloud(centres, 'map'))
        else:
            h.node.on_markers(markers)
        collision = h.node.planner().collision
        assert collision.sole_voxel_grid() is not None                 # one bitmap
        assert collision.voxel_grids[0].count == len(cells)            # every cell, once
        path, diag = h.plan([0.3, 0.3, 0.5], [1.7, 0.3, 0.5])
        assert diag['status'] == 'EXACT'
        assert diag['world_source'] == ('occupied_cells' if feed == 'cloud' else 'obstacles')
        pts = path_points(path)
        assert_free(h.node.world.spec, pts)
        crossing = pts[np.argmin(np.abs(pts[:, 0] - 1.0))]
        assert abs(crossing[1] - 1.0) < 0.3                             # through the hole
        lengths.append(float(diag['length']))
    assert lengths[0] == pytest.approx(lengths[1])


# ---------------------------------------------------------------- conversions, by hand
def _row_map(values, width):
    g = OccupancyGrid()
    g.header.frame_id = 'map'
    g.info.width, g.info.height, g.info.resolution = width, len(values) // width, 1.0
    g.info.origin.orientation.w = 1.0
    g.data = list(values)
    return g


@pytest.mark.parametrize('unknown, boxes', [
    (False, [((1.5, 0.5, 1.0), (1.0, 1.0, 2.0)), ((3.5, 0.5, 1.0), (1.0, 1.0, 2.0))]),
    (True, [((2.5, 0.5, 1.0), (3.0, 1.0, 2.0))]),
])
def test_map_cells_64_free_65_occupied_and_unknown(harness, unknown, boxes):
    """Row [64, 65, -1, 100] at the default threshold 65: cells 1 and 3 (and 2 if -1 is)."""
    h = harness(world_file='', bounds_max=[4.0, 1.0, 2.0], map_height=2.0,
                map_unknown_is_occupied=unknown)
    h.publish_and_wait('map', OccupancyGrid, _row_map([64, 65, -1, 100], 4))
    got = [(o.center, o.size) for o in h.node.world.spec.obstacles]
    assert len(got) == len(boxes)
    for (c, s), (want_c, want_s) in zip(got, boxes):
        assert c == pytest.approx(want_c) and s == pytest.approx(want_s)


def test_marker_radii_and_types_as_written_here(harness):
    """SPHERE radius = half its scale, CYLINDER = half its x/y scale and its z height."""
    h = harness(world_file='')
    h.publish_and_wait('obstacles', MarkerArray,
                       message_from_yaml(EXAMPLES / 'obstacles.yaml', MarkerArray))
    got = h.node.world.spec.obstacles
    want = EXAMPLE_MARKERS.obstacles
    assert [type(o) for o in got] == [type(o) for o in want]
    for a, b in zip(got, want):
        if isinstance(b, Voxels):
            np.testing.assert_allclose(a.centers, b.centers)
            assert a.size == b.size
            continue
        assert a.center == pytest.approx(b.center)
        for name in ('radius', 'height', 'size', 'rpy'):
            if hasattr(b, name):
                assert getattr(a, name) == pytest.approx(getattr(b, name), abs=1e-6), name


def test_a_big_endian_cloud_is_decoded(harness):
    h = harness(world_file='')
    pts = np.array([[3.0, 4.0, 5.0], [6.0, 7.0, 8.0]])
    cloud = PointCloud2()
    cloud.header.frame_id = 'map'
    cloud.height, cloud.width = 1, 2
    cloud.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                    for i, n in enumerate('xyz')]
    cloud.is_bigendian = True
    cloud.point_step, cloud.row_step = 12, 24
    cloud.data = struct.pack('>6f', *pts.reshape(-1))
    h.publish_and_wait('occupied_cells', PointCloud2, cloud)
    (voxels,) = h.node.world.spec.obstacles
    np.testing.assert_array_equal(voxels.centers, pts)


def test_an_empty_request_frame_means_frame_id(harness):
    h = harness()
    req = message_from_yaml(EXAMPLES / 'get_plan_request.yaml', GetPlan.Request)
    req.start.header.frame_id = req.goal.header.frame_id = ''
    path, _ = h.client.call_request(req)
    assert path.poses and path.header.frame_id == 'map'
    np.testing.assert_allclose(path_points(path)[[0, -1]], [[0, 10, 0], [20, 8, 0]])


def test_diagnostics_levels(harness):
    """EXACT: OK; TIMEOUT with a path: WARN; a failure: ERROR."""
    h = harness(stall_iterations=0, iterations=1000000, max_planning_time=0.3,
                stop_at_optimum=False)
    h.plan([0, 10, 0], [20, 8, 0])
    h.node.set_parameters([Parameter('iterations', value=3)])
    h.plan([0, 10, 0], [20, 8, 0])
    h.plan([-5, 10, 0], [20, 8, 0])
    got = [(diag_values(d)['status'], d.status[0].level) for d in h.client.diagnostics()]
    assert got == [('TIMEOUT', DiagnosticStatus.WARN), ('EXACT', DiagnosticStatus.OK),
                   ('INVALID_START', DiagnosticStatus.ERROR)]


def test_no_warm_start_after_a_world_change(harness):
    h = harness(replan_period=0.1, start_source='parameter', start=[0.0, 10.0, 0.0])
    goal = message_from_yaml(EXAMPLES / 'goal_pose.yaml', PoseStamped)
    pub = h.client.node.create_publisher(PoseStamped, '/goal_pose', 10)
    pub.publish(goal)
    assert h.wait_diagnostics(1)[0]['warm_start'] == 'False'
    goal.pose.position.y = 12.0
    pub.publish(goal)
    assert h.wait_diagnostics(2)[1]['warm_start'] == 'True'
    h.publish_and_wait('occupied_cells', PointCloud2, points_to_cloud([[15, 15, 15]], 'map'))
    third = h.wait_diagnostics(3)[2]
    assert third['world_revision'] == '2' and third['warm_start'] == 'False'


def test_the_full_queue_is_refused_for_max_queue_1(harness):
    h = harness(max_queue=1, stall_iterations=0, iterations=1000000, max_planning_time=1.0,
                stop_at_optimum=False)
    req = message_from_yaml(EXAMPLES / 'get_plan_request.yaml', GetPlan.Request)
    first = h.client.client.call_async(req)
    assert h.client.wait_until(lambda: h.node.busy)
    second = h.client.client.call_async(req)
    assert h.client.wait_until(lambda: h.node.pending == 2)       # one runs, one waits
    refused, _ = h.client.call_request(req, timeout=5.0)
    assert refused is not None and not refused.poses
    assert h.client.wait_until(lambda: first.done() and second.done(), 10.0)
    assert first.result().plan.poses and second.result().plan.poses
    diags = h.wait_diagnostics(3)
    busy = [d for d in diags if d['error_code'] == 'UNKNOWN']
    assert len(busy) == 1 and 'max_queue = 1' in busy[0]['reason']
    assert sorted(d['status'] for d in diags if d is not busy[0]) == ['TIMEOUT', 'TIMEOUT']


def test_a_plan_too_large_is_not_no_valid_path(harness):
    """max_grid_points ends a plan with TOO_LARGE (Nav2's UNKNOWN value), not NO_VALID_PATH."""
    h = harness(world_file='', max_grid_points=50)
    h.publish_and_wait('occupied_cells', PointCloud2, points_to_cloud([[10, 10, 10]], 'map'))
    # the searches from both ends meet within the cap: the answer is the route they met on
    path, diag = h.plan([0, 10, 10], [20, 10, 10])
    assert [p.pose.position.x for p in path.poses][::len(path.poses) - 1] == [0.0, 20.0]
    assert diag['status'] == 'TOO_LARGE' and diag['error_code'] == 'TOO_LARGE'
    assert diag['error_code_value'] == '200' and 'max_grid_points = 50' in diag['reason']
    assert diag['path_source'] == 'grid'
    # round a wall the searches reach the cap before they meet: refused, no path
    h.publish_and_wait('occupied_cells', PointCloud2, points_to_cloud(
        [[10, y, z] for y in range(4, 17) for z in range(4, 17)], 'map'))
    path, diag = h.plan([0, 10, 10], [20, 10, 10])
    assert not path.poses
    assert diag['status'] == 'TOO_LARGE' and 'max_grid_points = 50' in diag['reason']


def test_a_large_mostly_empty_map_loads_in_bricks_and_plans(harness, tmp_path):
    # 2000 x 2000 x 200 cells (8 x 10^8): bricks and paged search arrays, where the dense
    # structures would need tens of GiB; the node serves it as any other map
    big = tmp_path / 'open.3dmap'
    pillars = [(x, y, z) for x0, y0 in ((100, 90), (1900, 1850)) for x in (x0, x0 + 1)
               for y in (y0, y0 + 1) for z in range(150)]
    big.write_text('voxel 2000 2000 200\n' + ''.join(f'{x} {y} {z}\n' for x, y, z in pillars))
    h = harness(max_planning_time=60.0)
    revision = h.node.world_revision
    res = h.node.set_parameters([Parameter('world_file', value=str(big))])[0]
    assert res.successful, res.reason
    h.wait_world(revision, 120.0)                     # read and built off the executor
    planner = h.node.planner()
    assert planner.collision.voxel_grids[0].bricked
    path, diag = h.plan([2, 2, 1], [1997, 1997, 1])
    assert diag['status'] == 'EXACT' and path.poses
    assert planner._graphs.memory.paged
    pts = path_points(path)
    assert planner.collision.segments_free(pts[:-1], pts[1:]).all()
