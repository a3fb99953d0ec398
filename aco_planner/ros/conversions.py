"""
Message <-> numpy and message <-> core conversions (the markers are in ``markers``).

The core (``aco_planner.core``) imports no message types.  Every parser here raises
:class:`ConversionError` (or its kinds: FrameError, PositionError, OrientationError) with a
reason that the node logs before dropping the message.
"""

import math
from typing import Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped, Quaternion
from nav_msgs.msg import Path
import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import Marker, MarkerArray

from ..core.world.obstacles import rpy_to_matrix
from ..core.world.spec import Box, Cylinder, Sphere, Voxels


class ConversionError(ValueError):
    """A message that cannot be used; the message says why."""


class FrameError(ConversionError):
    """A message in a frame other than the node's ``frame_id``."""


class PositionError(ConversionError):
    """A position with a NaN or infinite component."""


class OrientationError(ConversionError):
    """An orientation that is no rotation (non-finite, or a zero quaternion)."""


# ------------------------------------------------------------------ geometry helpers
def quaternion_to_rpy(q):
    """Return roll, pitch, yaw [rad] of a geometry_msgs Quaternion (normalised first)."""
    v = np.array([q.x, q.y, q.z, q.w], dtype=float)
    if not np.all(np.isfinite(v)):
        raise OrientationError(f'orientation has a non-finite component {v.tolist()}')
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        raise OrientationError('orientation is a zero quaternion')
    x, y, z, w = v / n
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def rpy_to_quaternion(roll, pitch, yaw):
    """Return (x, y, z, w) of roll, pitch, yaw [rad] (numbers, or arrays: one each)."""
    cr, sr = np.cos(np.divide(roll, 2)), np.sin(np.divide(roll, 2))
    cp, sp = np.cos(np.divide(pitch, 2)), np.sin(np.divide(pitch, 2))
    cy, sy = np.cos(np.divide(yaw, 2)), np.sin(np.divide(yaw, 2))
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def point_of(msg_point):
    """Return a geometry_msgs Point as a float array (raises on NaN or inf)."""
    p = np.array([msg_point.x, msg_point.y, msg_point.z], dtype=float)
    if not np.all(np.isfinite(p)):
        raise PositionError(f'position has a non-finite component {p.tolist()}')
    return p


def pose_position(msg, frame_id: str, orientation: bool) -> np.ndarray:
    """
    Return a PoseStamped's position; FrameError, PositionError or OrientationError.

    An empty frame is taken as ``frame_id``; ``orientation``: the quaternion must be one.
    """
    frame = msg.header.frame_id
    if frame not in ('', frame_id):
        raise FrameError(f'frame {frame!r} is not {frame_id!r}')
    p = point_of(msg.pose.position)
    if orientation:
        quaternion_to_rpy(msg.pose.orientation)
    return p


def points_of(msg_points) -> np.ndarray:
    """Return geometry_msgs Points as an (N, 3) float array (raises on NaN or inf)."""
    p = np.column_stack([[q.x for q in msg_points], [q.y for q in msg_points],
                         [q.z for q in msg_points]]).astype(float)
    bad = ~np.all(np.isfinite(p), axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ConversionError(f'point {i} has a non-finite component {p[i].tolist()}')
    return p


# ------------------------------------------------------------------ PointCloud2
_FLOAT32 = PointField.FLOAT32


def cloud_to_points(msg: PointCloud2, max_points: int) -> np.ndarray:
    """
    Return the float32 x, y, z of a PointCloud2 as an (N, 3) float64 array.

    The layout of octomap_server's ``octomap_point_cloud_centers``; other fields are ignored;
    big-endian data is decoded.  Raises ConversionError on missing or non-float32 x/y/z
    fields, sizes that disagree, more than ``max_points`` points, NaN or inf.
    """
    fields = {f.name: f for f in msg.fields}
    for name in 'xyz':
        f = fields.get(name)
        if f is None:
            raise ConversionError(f'field {name!r} missing (fields: {sorted(fields)})')
        if f.datatype != _FLOAT32 or f.count not in (0, 1):
            raise ConversionError(f'field {name!r} must be one FLOAT32 (datatype 7), got '
                                  f'datatype {f.datatype} count {f.count}')
        if f.offset + 4 > msg.point_step:
            raise ConversionError(f'field {name!r} at offset {f.offset} does not fit in '
                                  f'point_step {msg.point_step}')
    n = int(msg.width) * int(msg.height)
    if n > max_points:
        raise ConversionError(f'{n} points exceed max_points_per_cloud = {max_points}')
    if msg.row_step < msg.width * msg.point_step:
        raise ConversionError(f'row_step {msg.row_step} < width {msg.width} x point_step '
                              f'{msg.point_step}')
    data = bytes(msg.data) if not isinstance(msg.data, (bytes, bytearray)) else msg.data
    if len(data) != msg.row_step * msg.height:
        raise ConversionError(f'data has {len(data)} bytes, row_step x height is '
                              f'{msg.row_step * msg.height}')
    if n == 0:
        return np.zeros((0, 3))
    order = '>' if msg.is_bigendian else '<'
    dtype = np.dtype({'names': ['x', 'y', 'z'], 'formats': [order + 'f4'] * 3,
                      'offsets': [fields[c].offset for c in 'xyz'],
                      'itemsize': msg.point_step})
    rows = np.frombuffer(data, dtype=np.uint8).reshape(msg.height, msg.row_step)
    rows = np.ascontiguousarray(rows[:, :msg.width * msg.point_step])
    rec = rows.reshape(-1).view(dtype)
    pts = np.stack([rec['x'], rec['y'], rec['z']], axis=1).astype(float)
    if not np.all(np.isfinite(pts)):
        bad = int((~np.isfinite(pts).all(axis=1)).sum())
        raise ConversionError(f'{bad} of {n} points are NaN or inf')
    return pts


def points_to_cloud(points, frame_id: str, stamp=None) -> PointCloud2:
    """Return an unorganised PointCloud2 of float32 x, y, z."""
    pts = np.asarray(points, dtype='<f4').reshape(-1, 3)
    msg = PointCloud2()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.height = 1
    msg.width = len(pts)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=_FLOAT32, count=1)
                  for i, n in enumerate('xyz')]
    msg.is_bigendian = False
    msg.point_step = 12
    msg.row_step = 12 * len(pts)
    msg.data = pts.tobytes()
    msg.is_dense = True
    return msg


# ------------------------------------------------------------------ MarkerArray
def markers_to_operations(msg: MarkerArray, frame_id: str, max_markers: int,
                          max_cells: Optional[int] = None):
    """
    Parse a MarkerArray into operations on the node's obstacle markers.

    Returns a list of ``('add', (ns, id), [obstacles])``, ``('delete', (ns, id))`` and
    ``('deleteall',)``.  CUBE, SPHERE, CYLINDER use the pose and scale (a sphere's radius is
    half its largest scale, a cylinder's half its largest x/y scale); CUBE_LIST and
    SPHERE_LIST place one cube or sphere at each point (in the marker's pose).  Raises
    ConversionError for the whole message when any marker is unusable.

    The caps: the cubes of cube lists that become voxels (one edge, not rotated: an
    octomap_server ``occupied_cells_vis_array``, taken in at once) count against
    ``max_cells`` (the node's ``max_points_per_cloud``; no cap when None), every other
    marker and list point, each an obstacle of its own, against ``max_markers``.
    """
    cells = sum(len(m.points) for m in msg.markers if _is_voxel_list(m))
    count = sum(max(1, len(m.points)) for m in msg.markers if not _is_voxel_list(m))
    if count > max_markers:
        raise ConversionError(f'{count} markers and list points exceed max_markers_per_array '
                              f'= {max_markers}')
    if max_cells is not None and cells > max_cells:
        raise ConversionError(f'{cells} cubes of cube lists exceed max_points_per_cloud '
                              f'= {max_cells}')
    ops = []
    for i, m in enumerate(msg.markers):
        where = f'marker {i} (ns {m.ns!r}, id {m.id})'
        if m.action == Marker.DELETEALL:
            ops.append(('deleteall',))
            continue
        if m.action == Marker.DELETE:
            ops.append(('delete', (m.ns, m.id)))
            continue
        if m.action not in (Marker.ADD, Marker.MODIFY):
            raise ConversionError(f'{where}: unknown action {m.action}')
        if m.header.frame_id != frame_id:
            raise ConversionError(f'{where}: frame {m.header.frame_id!r} is not {frame_id!r}')
        try:
            ops.append(('add', (m.ns, m.id), _marker_obstacles(m)))
        except ConversionError as exc:
            raise ConversionError(f'{where}: {exc}') from None
    return ops


def _floats(v):
    return tuple(float(x) for x in v)


def _is_voxel_list(m: Marker) -> bool:
    """Whether a marker is a CUBE_LIST that becomes one voxel entry (one edge, not rotated)."""
    if m.type != Marker.CUBE_LIST or m.action not in (Marker.ADD, Marker.MODIFY):
        return False
    scale = np.array([m.scale.x, m.scale.y, m.scale.z], dtype=float)
    try:
        rpy = quaternion_to_rpy(m.pose.orientation)
    except ConversionError:
        return False
    return bool(np.all(np.isfinite(scale)) and np.allclose(scale, scale[0])
                and np.allclose(rpy, 0.0))


def _marker_obstacles(m: Marker):
    scale = np.array([m.scale.x, m.scale.y, m.scale.z], dtype=float)
    if not np.all(np.isfinite(scale)) or np.any(scale <= 0):
        raise ConversionError(f'scale must be finite and > 0, got {scale.tolist()}')
    c = point_of(m.pose.position)
    rpy = quaternion_to_rpy(m.pose.orientation)
    centre, size = _floats(c), _floats(scale)
    if m.type == Marker.CUBE:
        return [Box(center=centre, size=size, rpy=rpy)]
    if m.type == Marker.SPHERE:
        return [Sphere(center=centre, radius=float(scale.max()) / 2)]
    if m.type == Marker.CYLINDER:
        return [Cylinder(center=centre, radius=float(scale[:2].max()) / 2,
                         height=float(scale[2]), rpy=rpy)]
    if m.type in (Marker.CUBE_LIST, Marker.SPHERE_LIST):
        if not m.points:
            return []
        local = points_of(m.points)
        pts = local @ rpy_to_matrix(rpy).T + c
        if m.type == Marker.SPHERE_LIST:
            r = float(scale.max()) / 2
            return [Sphere(center=_floats(p), radius=r) for p in pts]
        if np.allclose(scale, scale[0]) and np.allclose(rpy, 0.0):
            return [Voxels(centers=pts, size=float(scale[0]))]
        return [Box(center=_floats(p), size=size, rpy=rpy) for p in pts]
    raise ConversionError(f'type {m.type} is not CUBE, SPHERE, CYLINDER, CUBE_LIST or '
                          'SPHERE_LIST')


# ------------------------------------------------------------------ OccupancyGrid
def grid_to_obstacles(msg, frame_id: str, height: float, threshold: int,
                      unknown_occupied: bool, max_cells: int = 16_000_000,
                      max_boxes: int = 100_000):
    """
    Return the occupied cells of a 2D OccupancyGrid as boxes extruded to ``height``.

    Runs of occupied cells along a row become one box.  The boxes stand on the map origin's
    z and follow its yaw.  Raises ConversionError on a frame other than ``frame_id``,
    ``width x height != len(data)``, a resolution <= 0, values outside -1..100, NaN, more
    than ``max_cells`` cells or more than ``max_boxes`` runs (each a box of the collision
    world), before any box is made.
    """
    info = msg.info
    if msg.header.frame_id != frame_id:
        raise ConversionError(f'frame {msg.header.frame_id!r} is not {frame_id!r}')
    res = float(info.resolution)
    if not math.isfinite(res) or res <= 0:
        raise ConversionError(f'resolution must be > 0, got {res}')
    w, h = int(info.width), int(info.height)
    if w * h > max_cells or len(msg.data) > max_cells:
        raise ConversionError(f'{w} x {h} = {w * h} cells, more than max_map_cells = '
                              f'{max_cells}')
    data = np.asarray(msg.data, dtype=np.int16)
    if w * h != len(data):
        raise ConversionError(f'width x height = {w} x {h} = {w * h} but data has {len(data)} '
                              'cells')
    if len(data) and (data.min() < -1 or data.max() > 100):
        raise ConversionError(f'cell values must lie in -1..100, got {int(data.min())}..'
                              f'{int(data.max())}')
    origin = point_of(info.origin.position)
    roll, pitch, yaw = quaternion_to_rpy(info.origin.orientation)
    grid = data.reshape(h, w)
    occ = grid >= threshold
    if unknown_occupied:
        occ |= grid < 0
    rot = rpy_to_matrix((0.0, 0.0, yaw))
    runs = int(np.count_nonzero(np.diff(occ.astype(np.int8), axis=1, prepend=0,
                                        append=0) == 1))
    if runs > max_boxes:
        raise ConversionError(f'{runs} runs of occupied cells along the rows (a box each), '
                              f'more than max_markers_per_array = {max_boxes}')
    boxes = []
    for row in range(h):
        line = occ[row]
        if not line.any():
            continue
        edges = np.flatnonzero(np.diff(np.r_[0, line.astype(np.int8), 0]))
        for a, b in zip(edges[::2], edges[1::2]):
            local = np.array([(a + b) / 2 * res, (row + 0.5) * res, height / 2])
            c = origin + rot @ local
            boxes.append(Box(center=_floats(c), size=(float(b - a) * res, res, float(height)),
                             rpy=(0.0, 0.0, float(yaw))))
    return boxes


# ------------------------------------------------------------------ outputs
def path_to_msg(path, frame_id: str, stamp, goal_orientation=None) -> Path:
    """
    Return a nav_msgs/Path; each pose faces the next point, the last one the goal's way.

    Orientation along a segment: yaw about z, then pitch, so that x points along the path
    (roll 0); computed for all poses at once.
    """
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    pts = np.asarray(path, dtype=float).reshape(-1, 3)
    if len(pts) == 0:
        return msg
    nxt = np.minimum(np.arange(len(pts)) + 1, len(pts) - 1)
    d = pts[nxt] - pts[np.maximum(nxt - 1, 0)]          # the last pose: its incoming segment
    yaw = np.arctan2(d[:, 1], d[:, 0])
    pitch = -np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))
    quats = np.stack(rpy_to_quaternion(0.0, pitch, yaw), axis=1).tolist()
    header = msg.header
    poses = []
    for (x, y, z), (qx, qy, qz, qw) in zip(pts.tolist(), quats):
        ps = PoseStamped()
        ps.header = header
        ps.pose.position = Point(x=x, y=y, z=z)
        ps.pose.orientation = Quaternion(x=qx, y=qy, z=qz, w=qw)
        poses.append(ps)
    if goal_orientation is not None:
        poses[-1].pose.orientation = goal_orientation
    msg.poses = poses
    return msg


def path_points(msg: Path) -> np.ndarray:
    """Return the positions of a nav_msgs/Path as an (N, 3) array."""
    return np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                     for p in msg.poses], dtype=float).reshape(-1, 3)


def _fmt(v):
    if v is None:
        return ''
    if isinstance(v, float):
        return '' if math.isnan(v) else f'{v:.6g}'         # inf: 'inf'
    return str(v)


def diagnostics_msg(stamp, level, message, values: dict, hardware_id='aco_planner',
                    name='aco_planner: plan'):
    """Return a DiagnosticArray with one status named ``name`` (a plan's by default)."""
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    st = DiagnosticStatus()
    st.level = level
    st.name = name
    st.message = message
    st.hardware_id = hardware_id
    st.values = [KeyValue(key=k, value=_fmt(v)) for k, v in values.items()]
    arr.status = [st]
    return arr


def convergence_msg(history) -> Float64MultiArray:
    """Return the best-so-far length per iteration (NaN before the first path)."""
    msg = Float64MultiArray()
    msg.data = [float(v) if math.isfinite(v) else float('nan') for v in history]
    return msg
