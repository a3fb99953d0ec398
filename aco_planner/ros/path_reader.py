"""
IsPathValid's request read without a Python object per pose.

rclpy turns every request it takes into Python messages through its type's ``_CONVERT_TO_PY``:
six objects a pose (PoseStamped, Header, Time, Pose, Point, Quaternion), 28 µs a pose on
the development machine, 280 ms for the 10,000 poses of a long path whose check takes
1.4 ms.  :func:`fast_type` gives a service type whose request is read straight from the C
message rclpy has taken (the ``rosidl_runtime_c`` structs of nav_msgs/Path) into numpy: a
:class:`PathRequest` with the path's frame, its positions (N, 3) and its poses' frames.

The struct layout is not guessed: :func:`fast_type` first writes a known request through
the type's own ``_CONVERT_FROM_PY`` and reads it back, and returns None (the service keeps
rclpy's conversion) when anything differs, ctypes is unusable, or the message type is not
the one this layout describes.  A request that cannot be read becomes a
:class:`PathRequest` with ``error`` set (answered invalid), never an exception inside rclpy.
"""

import ctypes

import numpy as np

from .conversions import path_points
from ..core.smoothing.dense import MAX_DENSE_POINTS

# a path of more poses is answered invalid before it is read (the node's own paths have at
# most this many: the dense paths' cap)
MAX_POSES = MAX_DENSE_POINTS

# nav_msgs/Path in C: Header (Time: int32, uint32; String: char *, size_t, size_t), then the
# poses' sequence (PoseStamped *, size_t, size_t); a PoseStamped is a Header and a Pose
# (Point: 3 doubles, Quaternion: 4 doubles): 88 bytes on a 64-bit machine
_PATH_WORDS = 7                 # 8-byte words of a Path: stamp, frame (3), poses (3)
_POSE = np.dtype({'names': ['frame_data', 'frame_size', 'x', 'y', 'z'],
                  'formats': ['<u8', '<u8', '<f8', '<f8', '<f8'],
                  'offsets': [8, 16, 32, 40, 48], 'itemsize': 88})


class PathRequest:
    """A path taken from the wire: ``frame_id``, ``positions`` (N, 3), ``frames`` or error."""

    def __init__(self, frame_id='', positions=None, frames=None, error=''):
        self.frame_id = frame_id
        self.positions = np.zeros((0, 3)) if positions is None else positions
        self.frames = frames            # each pose's frame (None: every one empty)
        self.error = error


def _read(address: int) -> PathRequest:
    words = (ctypes.c_uint64 * _PATH_WORDS).from_address(address)
    frame_data, frame_size, poses, count = words[1], words[2], words[4], words[5]
    frame = ctypes.string_at(frame_data, frame_size).decode() if frame_size else ''
    if count == 0:
        return PathRequest(frame)
    if count > MAX_POSES:
        return PathRequest(frame, error=f'{count} poses, more than {MAX_POSES}')
    raw = np.frombuffer((ctypes.c_char * (_POSE.itemsize * count)).from_address(poses),
                        dtype=_POSE, count=count)
    positions = np.stack([raw['x'], raw['y'], raw['z']], axis=1)      # (a copy)
    frames = None
    if raw['frame_size'].any():
        frames = [ctypes.string_at(int(d), int(s)).decode() if s else ''
                  for d, s in zip(raw['frame_data'].tolist(), raw['frame_size'].tolist())]
    return PathRequest(frame, positions, frames)


def _convert(address):
    try:
        return _read(address)
    except Exception as exc:  # noqa: BLE001 - never an exception inside rclpy's take
        return PathRequest(error=f'{type(exc).__name__}: {exc}')


_CONVERT = ctypes.CFUNCTYPE(ctypes.py_object, ctypes.c_void_p)
_callback = _CONVERT(_convert)            # kept alive as long as the module


def _capsule_api():
    api = ctypes.pythonapi
    api.PyCapsule_New.restype = ctypes.py_object
    api.PyCapsule_New.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]
    api.PyCapsule_GetPointer.restype = ctypes.c_void_p
    api.PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
    return api


def _round_trip(meta, request) -> PathRequest:
    """Write ``request`` into a C message with the type's own functions and read it back."""
    api = _capsule_api()
    create = ctypes.PYFUNCTYPE(ctypes.c_void_p)(
        api.PyCapsule_GetPointer(meta._CREATE_ROS_MESSAGE, None))
    destroy = ctypes.PYFUNCTYPE(None, ctypes.c_void_p)(
        api.PyCapsule_GetPointer(meta._DESTROY_ROS_MESSAGE, None))
    from_py = ctypes.PYFUNCTYPE(ctypes.c_bool, ctypes.py_object, ctypes.c_void_p)(
        api.PyCapsule_GetPointer(meta._CONVERT_FROM_PY, None))
    message = create()
    try:
        if not message or not from_py(request, message):
            raise ValueError('the type would not convert its own request')
        return _read(message)
    finally:
        if message:
            destroy(message)


def _layout_holds(srv_type) -> bool:
    from geometry_msgs.msg import PoseStamped
    request = srv_type.Request()
    request.path.header.frame_id = 'map'
    for i, frame in enumerate(('', 'odom_frame', 'map')):
        ps = PoseStamped()
        ps.header.frame_id = frame
        ps.header.stamp.sec, ps.header.stamp.nanosec = 7 + i, 11
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = 1.5 + i, -2.25, 1e6 * i
        ps.pose.orientation.w = 0.5
        request.path.poses.append(ps)
    got = _round_trip(type(srv_type.Request), request)
    return (got.frame_id == 'map' and got.frames == ['', 'odom_frame', 'map']
            and np.array_equal(got.positions, [[1.5, -2.25, 0.0], [2.5, -2.25, 1e6],
                                               [3.5, -2.25, 2e6]]))


def fast_type(srv_type):
    """
    Return a stand-in for ``srv_type`` (IsPathValid) whose requests are PathRequests, or None.

    Set it as the rclpy Service's ``srv_type`` after the service is made with the real type:
    rclpy takes each request through the stand-in's ``Request`` (its metaclass holds the
    real type support and this module's conversion) and sends the real ``Response``.
    """
    try:
        if (ctypes.sizeof(ctypes.c_void_p) != 8 or
                list(srv_type.Request.get_fields_and_field_types()) != ['path']):
            return None
        meta = type(srv_type.Request)
        meta.__import_type_support__()
        if not _layout_holds(srv_type):
            return None
        convert = _capsule_api().PyCapsule_New(ctypes.cast(_callback, ctypes.c_void_p),
                                               None, None)
    except Exception:  # noqa: BLE001 - any doubt: rclpy's own conversion
        return None
    fast_meta = type('FastPathMeta', (type,), {
        '_CREATE_ROS_MESSAGE': meta._CREATE_ROS_MESSAGE,
        '_DESTROY_ROS_MESSAGE': meta._DESTROY_ROS_MESSAGE,
        '_CONVERT_FROM_PY': meta._CONVERT_FROM_PY, '_TYPE_SUPPORT': meta._TYPE_SUPPORT,
        '_CONVERT_TO_PY': convert})
    request = fast_meta('FastPathRequest', (), {'__doc__': 'A request read as a PathRequest.'})
    return type('FastPathService', (), {'Request': request, 'Response': srv_type.Response,
                                        '__doc__': f'{srv_type.__name__}, read fast.'})


def path_request(path) -> PathRequest:
    """Return a nav_msgs/Path message as a :class:`PathRequest` (rclpy's conversion taken)."""
    if len(path.poses) > MAX_POSES:
        return PathRequest(path.header.frame_id,
                           error=f'{len(path.poses)} poses, more than {MAX_POSES}')
    positions = path_points(path)
    frames = [q.header.frame_id for q in path.poses]
    return PathRequest(path.header.frame_id, positions, frames if any(frames) else None)
