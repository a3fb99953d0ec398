"""
The robot's current pose, where a Nav2 goal with ``use_start`` false starts.

As Nav2's planner server does, from TF: the transform ``frame_id`` -> ``robot_base_frame``,
where tf2_ros is installed (a ROS 2 system install).  The PyPI wheels have no tf2, and a TF
lookup may find nothing: then the newest of the last ``start_pose`` message and the last
odometry message (``odom_topic``), each in ``frame_id``.  With none of them the goal is
answered with Nav2's TF_ERROR and says what was tried.
"""

import threading

import numpy as np
from rclpy.time import Time

from . import conversions as conv

try:                                    # a system install; not among the PyPI wheels
    import tf2_ros
except ImportError:                     # pragma: no cover - depends on the install
    tf2_ros = None


class NoCurrentPose(Exception):
    """The node knows no current pose of the robot (Nav2's TF_ERROR)."""


class CurrentPose:
    """The robot's current pose in ``frame_id``: TF, else the newest pose message."""

    def __init__(self, node):
        self._node = node
        self._lock = threading.Lock()
        self._last = {}                 # source -> (receive order, PoseStamped-like pose)
        self._order = 0
        self._buffer = None
        if tf2_ros is not None:
            self._buffer = tf2_ros.Buffer()
            self._listener = tf2_ros.TransformListener(self._buffer, node, spin_thread=False)

    def take(self, source: str, header, pose):
        """Remember ``pose`` (a geometry_msgs Pose) in ``header``'s frame from ``source``."""
        with self._lock:
            self._order += 1
            self._last[source] = (self._order, header.frame_id, conv.point_of(pose.position))

    def forget(self):
        """Forget the poses taken (cleanup)."""
        with self._lock:
            self._last.clear()

    def get(self, frame_id: str, base_frame: str) -> np.ndarray:
        """Return the robot's position in ``frame_id``; :class:`NoCurrentPose` if unknown."""
        tried = []
        if self._buffer is not None:
            try:
                t = self._buffer.lookup_transform(frame_id, base_frame, Time()).transform
                p = np.array([t.translation.x, t.translation.y, t.translation.z], float)
                if np.all(np.isfinite(p)):
                    return p
                tried.append(f'TF {frame_id} -> {base_frame}: not finite')
            except Exception as exc:  # noqa: BLE001 - tf2's lookup errors are many
                tried.append(f'TF {frame_id} -> {base_frame}: {type(exc).__name__}')
        else:
            tried.append('TF: tf2_ros is not installed')
        with self._lock:
            last = sorted(self._last.items(), key=lambda kv: -kv[1][0])
        if not last:
            tried.append('no start_pose or odometry message yet')
        for source, (_, frame, p) in last:
            if frame not in ('', frame_id):
                tried.append(f'the last {source} is in frame {frame!r}, not {frame_id!r}')
                continue
            return p
        raise NoCurrentPose('no current pose of the robot (use_start false): '
                            + '; '.join(tried))
