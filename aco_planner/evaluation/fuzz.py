"""
Property-based bad-input cases (hypothesis) for every input of aco_planner.

For each input kind a strategy draws malformed and well-formed values, and a check feeds one
to the node's callback (or the world parser) and asserts the properties of the hardening
issue: no exception escapes, a rejected message leaves the previous world in place, an
accepted one is exactly what the converter accepts, every request gets an answer in time
(a collision-free path or an empty one with a code), a rejected parameter leaves the previous
value.  Used by ``test/evaluation/test_fuzz.py`` and by ``python -m aco_planner reliability``.
"""

import math
import struct
import time

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np

from ..core.collision.checker import CollisionWorld
from ..core.params import PlannerConfig, schema
from ..core.world.spec import parse_world, WorldError
from ..ros.node_config import NodeConfig

KINDS = ('world_file', 'point_cloud', 'marker_array', 'occupancy_grid', 'get_plan',
         'parameter')

_weird = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 50),
                   st.text(max_size=3), st.none(), st.booleans())
_finite = st.floats(-5, 25, allow_nan=False)
_any_float = st.one_of(_finite, st.sampled_from([float('nan'), float('inf'), -float('inf'),
                                                 0.0, -1.0, 1e9]))


def _vec(elem, n=3):
    return st.one_of(st.lists(elem, min_size=n, max_size=n), st.lists(elem, max_size=5), elem)


# ------------------------------------------------------------------ world files
_obstacle = st.fixed_dictionaries(
    {'type': st.sampled_from(['box', 'sphere', 'cylinder', 'terrain', 'voxels', 'cone', 3])},
    optional={'center': _vec(st.one_of(_finite, _weird)), 'size': _vec(st.one_of(_finite, _weird)),
              'radius': st.one_of(_finite, _weird), 'height': st.one_of(_finite, _weird),
              'rpy': _vec(_finite), 'floor': _any_float,
              'peaks': st.lists(st.fixed_dictionaries(
                  {'center': _vec(_finite, 2), 'height': _any_float, 'sigma': _any_float}),
                  max_size=2),
              'centers': st.lists(_vec(_finite), max_size=3), 'colour': _weird})
_world = st.fixed_dictionaries(
    {}, optional={'bounds': st.one_of(st.fixed_dictionaries({'min': _vec(_any_float),
                                                             'max': _vec(_any_float)}), _weird),
                  'resolution': st.one_of(st.floats(0.05, 5), _weird),
                  'robot_radius': st.one_of(st.floats(0, 1), _weird),
                  'frame_id': st.one_of(st.just('map'), _weird), 'start': _vec(_any_float),
                  'goal': _vec(_any_float), 'obstacles': st.one_of(st.lists(_obstacle,
                                                                            max_size=4), _weird),
                  'unknown': _weird})
_good_world = st.builds(
    lambda lo, span, res, obs: {'bounds': {'min': lo, 'max': [a + s for a, s in zip(lo, span)]},
                                'resolution': res, 'obstacles': obs},
    st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    st.lists(st.floats(0.5, 20), min_size=3, max_size=3), st.floats(0.02, 3),
    st.lists(_obstacle, max_size=3))


def check_world(data, max_grid_points=20000):
    """Parse a world: a WorldSpec or a WorldError, never another exception; caps hold."""
    from ..core.planner import Planner
    try:
        spec = parse_world(data, source='fuzz.yaml')
    except WorldError as exc:
        assert 'fuzz.yaml' in str(exc) and 'field' in str(exc), exc
        return 'rejected'
    for v in (*spec.bounds_min, *spec.bounds_max, spec.resolution, spec.robot_radius):
        assert math.isfinite(v)
    try:
        Planner(spec, PlannerConfig(max_grid_points=max_grid_points), precompute=False)
    except ValueError as exc:
        assert 'max_grid_points' in str(exc), exc
        return 'over the grid cap'
    return 'accepted'


# ------------------------------------------------------------------ PointCloud2
def _cloud_from(fields, width, height, point_step, row_step, data, big, frame):
    from sensor_msgs.msg import PointCloud2, PointField
    msg = PointCloud2()
    msg.header.frame_id = frame
    msg.fields = [PointField(name=n, offset=o, datatype=d, count=c) for n, o, d, c in fields]
    msg.width, msg.height, msg.point_step, msg.row_step = width, height, point_step, row_step
    msg.data = data
    msg.is_bigendian = big
    return msg


def _points_cloud(points, big, frame):
    from ..ros.conversions import points_to_cloud
    msg = points_to_cloud(np.array(points, dtype=float).reshape(-1, 3), frame)
    if big:
        arr = np.frombuffer(bytes(msg.data), dtype='<f4').astype('>f4')
        msg.data = arr.tobytes()
        msg.is_bigendian = True
    return msg


_field = st.tuples(st.sampled_from(['x', 'y', 'z', 'rgb', 'intensity']), st.integers(0, 20),
                   st.integers(0, 9), st.integers(0, 2))
_xyz_fields = st.just([('x', 0, 7, 1), ('y', 4, 7, 1), ('z', 8, 7, 1)])
_cloud = st.one_of(
    st.builds(_cloud_from, st.one_of(_xyz_fields, st.lists(_field, max_size=5)),
              st.integers(0, 4), st.integers(0, 3), st.integers(0, 24), st.integers(0, 100),
              st.binary(max_size=120), st.booleans(), st.sampled_from(['map', 'odom', ''])),
    st.builds(_points_cloud, st.lists(st.lists(_any_float, min_size=3, max_size=3),
                                      max_size=30), st.booleans(),
              st.sampled_from(['map', 'map', 'map', 'odom'])),
)


# The oracles below decide from the message alone, by the rules of docs/node.md, written
# apart from the node's converters (aco_planner.ros.conversions): a test that asked the
# converters would only show that the node agrees with itself.
def _expect_cloud(node, msg):
    """Return whether a cloud is taken: its frame, float32 x/y/z, sizes that agree."""
    n = node.node_cfg
    if msg.header.frame_id != n.frame_id:
        return False
    fields = {}
    for f in msg.fields:
        fields[f.name] = f                      # a repeated name: the last one counts
    for c in 'xyz':
        f = fields.get(c)
        if f is None or f.datatype != 7 or f.count not in (0, 1) or \
                f.offset + 4 > msg.point_step:
            return False
    if msg.width * msg.height > n.max_points_per_cloud:
        return False
    if msg.row_step < msg.width * msg.point_step:
        return False
    data = bytes(msg.data)
    if len(data) != msg.row_step * msg.height:
        return False
    fmt = '>f' if msg.is_bigendian else '<f'
    for row in range(msg.height):
        for col in range(msg.width):
            at = row * msg.row_step + col * msg.point_step
            for c in 'xyz':
                if not math.isfinite(struct.unpack_from(fmt, data, at + fields[c].offset)[0]):
                    return False
    return True


# ------------------------------------------------------------------ MarkerArray
def _marker(mtype, action, frame, pos, quat, scale, points, ns_id):
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker
    m = Marker()
    m.header.frame_id = frame
    m.ns, m.id = 'fuzz', ns_id
    m.type, m.action = mtype, action
    m.pose.position.x, m.pose.position.y, m.pose.position.z = pos
    (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
     m.pose.orientation.w) = quat
    m.scale.x, m.scale.y, m.scale.z = scale
    m.points = [Point(x=p[0], y=p[1], z=p[2]) for p in points]
    return m


_quat = st.one_of(st.just((0.0, 0.0, 0.0, 1.0)), st.just((0.0, 0.0, 0.0, 0.0)),
                  st.tuples(_any_float, _any_float, _any_float, _any_float))
_triple = st.tuples(_any_float, _any_float, _any_float)
_marker_s = st.builds(_marker, st.sampled_from([1, 2, 3, 6, 7, 0, 4, 9, 11, 99]),
                      st.sampled_from([0, 0, 0, 2, 3, 7]), st.sampled_from(['map', 'map', 'base']),
                      _triple, _quat,
                      st.one_of(st.tuples(*[st.floats(0.1, 3)] * 3), _triple),
                      st.lists(st.tuples(_finite, _finite, _finite), max_size=40),
                      st.integers(0, 3))


def _marker_array(markers):
    from visualization_msgs.msg import MarkerArray
    return MarkerArray(markers=markers)


_markers = st.builds(_marker_array, st.lists(_marker_s, max_size=4))


def _unit_quaternion(q):
    """Return the normalised (x, y, z, w), or None for a non-finite or zero quaternion."""
    v = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(c) for c in v):
        return None
    norm = math.sqrt(sum(c * c for c in v))
    return None if norm < 1e-9 else tuple(c / norm for c in v)


def _unrotated(q) -> bool:
    """Whether roll, pitch and yaw are all within 1e-8 rad of 0."""
    x, y, z, w = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return all(abs(a) <= 1e-8 for a in (roll, pitch, yaw))


def _is_cell_list(m) -> bool:
    """Return whether a marker is a CUBE_LIST to add, of one edge, not rotated (cells)."""
    if m.type != 6 or m.action != 0:
        return False
    scale = (m.scale.x, m.scale.y, m.scale.z)
    q = _unit_quaternion(m.pose.orientation)
    return (q is not None and all(math.isfinite(v) for v in scale)
            and all(abs(v - scale[0]) <= 1e-8 + 1e-5 * abs(scale[0]) for v in scale)
            and _unrotated(q))


def _expect_markers(node, msg):
    """
    Return whether a MarkerArray is taken: the caps hold, every marker a delete or usable.

    Usable: action ADD, the node's frame, a finite scale > 0 on every axis, a finite position,
    a non-zero finite orientation, type CUBE, SPHERE, CYLINDER, CUBE_LIST or SPHERE_LIST, and
    finite list points.  The caps: the cubes of cell lists against max_points_per_cloud,
    every other marker (or its list points) against max_markers_per_array.
    """
    n = node.node_cfg
    cells = sum(len(m.points) for m in msg.markers if _is_cell_list(m))
    others = sum(max(1, len(m.points)) for m in msg.markers if not _is_cell_list(m))
    if others > n.max_markers_per_array or cells > n.max_points_per_cloud:
        return False
    for m in msg.markers:
        if m.action in (2, 3):                  # DELETE, DELETEALL
            continue
        if m.action != 0 or m.header.frame_id != n.frame_id:
            return False
        scale = (m.scale.x, m.scale.y, m.scale.z)
        if not all(math.isfinite(v) and v > 0 for v in scale):
            return False
        p = m.pose.position
        if not all(math.isfinite(v) for v in (p.x, p.y, p.z)):
            return False
        if _unit_quaternion(m.pose.orientation) is None:
            return False
        if m.type not in (1, 2, 3, 6, 7):
            return False
        if m.type in (6, 7) and not all(math.isfinite(v) for q in m.points
                                        for v in (q.x, q.y, q.z)):
            return False
    return True


# ------------------------------------------------------------------ OccupancyGrid
def _grid(w, h, res, data, frame, quat, full):
    from nav_msgs.msg import OccupancyGrid
    g = OccupancyGrid()
    g.header.frame_id = frame
    g.info.width, g.info.height, g.info.resolution = w, h, res
    (g.info.origin.orientation.x, g.info.origin.orientation.y, g.info.origin.orientation.z,
     g.info.origin.orientation.w) = quat
    g.data = (list((data * (w * h))[:w * h]) if full and data else data)
    return g


_grid_s = st.builds(_grid, st.integers(0, 6), st.integers(0, 6),
                    st.one_of(st.floats(0.1, 2), _any_float),
                    st.one_of(st.lists(st.integers(-1, 100), min_size=1, max_size=40),
                              st.lists(st.integers(-128, 127), max_size=40)),
                    st.sampled_from(['map', 'map', 'odom']), _quat, st.booleans())


def _expect_grid(node, msg):
    """Return whether a map is taken: its frame, resolution > 0, w x h values in -1..100."""
    res = msg.info.resolution
    return (msg.header.frame_id == node.node_cfg.frame_id and math.isfinite(res) and res > 0
            and msg.info.width * msg.info.height == len(msg.data)
            and all(-1 <= v <= 100 for v in msg.data))


def check_message(node, kind, msg):
    """Feed one message to the node; assert the world changes exactly when it should."""
    callback, expect = {'point_cloud': (node.on_cloud, _expect_cloud),
                        'marker_array': (node.on_markers, _expect_markers),
                        'occupancy_grid': (node.on_map, _expect_grid)}[kind]
    errors = node.internal_errors
    before = node.world
    inputs = node.world_inputs
    topics, markers = dict(inputs.topic_obstacles), dict(inputs.marker_obstacles)
    accepted = expect(node, msg)
    callback(msg)
    assert node.internal_errors == errors, 'an exception escaped to the callback guard'
    if accepted:
        if node.world is before:
            # a message equal to what the world holds (or deletes of nothing) changes nothing
            assert inputs.topic_obstacles == topics and inputs.marker_obstacles == markers
            return 'accepted, no change'
        assert node.world_revision == before.revision + 1
        return 'accepted'
    assert node.world is before, 'a rejected message changed the world'
    return 'rejected'


# ------------------------------------------------------------------ GetPlan
def _request(start, goal, frames, quat, tol):
    from nav_msgs.srv import GetPlan
    req = GetPlan.Request()
    for pose, p, f in ((req.start, start, frames[0]), (req.goal, goal, frames[1])):
        pose.header.frame_id = f
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = p
    (req.goal.pose.orientation.x, req.goal.pose.orientation.y, req.goal.pose.orientation.z,
     req.goal.pose.orientation.w) = quat
    req.tolerance = tol
    return req


_pos = st.one_of(st.tuples(st.floats(-2, 22), st.floats(-2, 22), st.floats(-2, 10)), _triple,
                 st.just((0.0, 10.0, 0.0)), st.just((10.0, 7.0, 1.0)))
_request_s = st.builds(_request, _pos, _pos,
                       st.tuples(st.sampled_from(['map', 'map', '', 'odom']),
                                 st.sampled_from(['map', 'map', '', 'odom'])),
                       _quat, st.one_of(st.floats(0, 3), st.sampled_from(
                           [-1.0, float('nan'), float('inf'), 1e6])))


def check_request(node, req, margin=None):
    """
    Call the service callback; assert an answer, a free path or an empty one.

    With ``margin`` [s] also an answer within ``max_planning_time + margin`` (a figure of
    ``reliability``; the tests assert no time).
    """
    from nav_msgs.srv import GetPlan
    errors = node.internal_errors
    t0 = time.perf_counter()
    res = node.make_plan(req, GetPlan.Response())
    elapsed = time.perf_counter() - t0
    assert res is not None and res.plan.header.frame_id == node.node_cfg.frame_id
    if margin is not None:
        assert elapsed <= node.planner_cfg.max_planning_time + margin, elapsed
    assert node.internal_errors == errors, 'an exception escaped to the callback guard'
    if not res.plan.poses:
        return 'refused'
    pts = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                    for p in res.plan.poses])
    start = np.array([req.start.pose.position.x, req.start.pose.position.y,
                      req.start.pose.position.z])
    assert np.allclose(pts[0], start)
    cw = CollisionWorld(node.world.spec)
    assert cw.segments_free_reference(pts[:-1], pts[1:]).all(), 'the answer collides'
    return 'planned'


# ------------------------------------------------------------------ parameters
_names = [n for cls in (PlannerConfig, NodeConfig) for n, *_ in schema(cls)]
_param_value = st.one_of(st.integers(-10, 10 ** 7), st.floats(allow_nan=True,
                                                              allow_infinity=True),
                         st.booleans(), st.text(max_size=6),
                         st.sampled_from(['improved', 'exact', 'paper', 'y', 'parameter', '',
                                          'one_box', '/nonexistent.yaml']),
                         st.lists(st.floats(-1, 30), min_size=3, max_size=3),
                         st.lists(st.floats(-1, 30), max_size=4))
_defaults = {n: d for cls in (PlannerConfig, NodeConfig) for n, d, *_ in schema(cls)}


def _near_default(name, scale):
    d = _defaults[name]
    if isinstance(d, bool):
        return name, not d
    if isinstance(d, (int, float)):
        return name, type(d)(d * scale) if d else type(d)(scale)
    if isinstance(d, tuple):
        return name, [float(v * scale) for v in d]
    return name, d


_param = st.one_of(st.tuples(st.sampled_from(_names), _param_value),
                   st.builds(_near_default, st.sampled_from(_names),
                             st.sampled_from([0.5, 1.0, 1.5, 2.0, -1.0, 0.0, 3.0])))


def check_parameter(node, name, value):
    """Set one parameter; accepted iff the schema accepts it, else the old value stays."""
    from rclpy.parameter import Parameter
    from ..ros.parameters import STARTUP_ONLY
    from ..ros.parameters import VOLUME_PARAMS
    from ..ros.parameters import coerce as _coerce
    try:
        param = Parameter(name, value=value)
    except Exception:  # noqa: BLE001 - a value rclpy itself cannot carry is not a case
        return 'not a ROS value'
    cls, default = node.parameters.names[name]
    old_value = node.get_parameter(name).value
    old_cfg = (node.planner_cfg, node.node_cfg)
    errors = node.internal_errors
    try:
        current = node.planner_cfg if cls is PlannerConfig else node.node_cfg
        current.replace(**{name: _coerce(default, value)})
        schema_ok = True
    except (ValueError, TypeError):
        schema_ok = False
    result = node.set_parameters([param])[0]
    assert node.internal_errors == errors
    if result.successful:
        assert schema_ok, f'{name}={value!r} accepted against the schema'
        return 'accepted'
    assert result.reason, 'a refusal without a reason'
    assert node.get_parameter(name).value == old_value
    assert (node.planner_cfg, node.node_cfg) == old_cfg
    # the schema accepts, yet refused: the world file could not be (re)loaded, a
    # startup-only parameter, or a planning volume the world budget cannot hold
    assert not schema_ok or name in ('world_file', 'frame_id') + STARTUP_ONLY or (
        name in VOLUME_PARAMS and 'grid points' in result.reason), \
        (name, value, result.reason)
    return 'refused'


# ------------------------------------------------------------------ running
STRATEGIES = {'world_file': st.one_of(_world, _good_world), 'point_cloud': _cloud,
              'marker_array': _markers, 'occupancy_grid': _grid_s, 'get_plan': _request_s,
              'parameter': _param}


def run_kind(kind, node, examples, time_margin=None):
    """
    Run ``examples`` hypothesis cases of one input kind; return outcome counts.

    ``time_margin`` [s]: requests must also be answered within the time limit plus it.
    """
    counts = {}

    def record(outcome):
        counts[outcome] = counts.get(outcome, 0) + 1

    @settings(max_examples=examples, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(STRATEGIES[kind])
    def prop(case):
        if kind == 'world_file':
            record(check_world(case))
        elif kind == 'get_plan':
            record(check_request(node, case, time_margin))
        elif kind == 'parameter':
            record(check_parameter(node, *case))
        else:
            record(check_message(node, kind, case))
    prop()
    return counts
