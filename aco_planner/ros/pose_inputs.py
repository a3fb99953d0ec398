"""
The poses a node takes: ``goal_pose`` and ``start_pose`` for timer replanning, odometry.

Each pose is checked (its frame, a finite position; the goal's rotation too) before it is
kept; a bad one is logged and dropped and the last good one stays.  ``start_pose`` and
odometry also feed the robot's current pose of the Nav2 actions
(:class:`~aco_planner.ros.current_pose.CurrentPose`), where it is given.
"""

import threading
from typing import Callable, Optional

from . import conversions as conv
from .current_pose import CurrentPose


class PoseInputs:
    """
    The last good ``goal_pose`` and ``start_pose`` (PoseStamped), taken from any thread.

    ``frames()`` returns the current ``(frame_id, odom_topic)``; ``current_pose`` (or None)
    is told of every good start pose and odometry message.
    """

    def __init__(self, log, frames: Callable[[], tuple],
                 current_pose: Optional[CurrentPose] = None):
        self.log = log
        self.frames = frames
        self.current_pose = current_pose
        self._lock = threading.Lock()
        self._goal = self._start = None

    def take(self, topic: str, msg) -> bool:
        """Keep a ``goal_pose`` or ``start_pose`` message, or drop it with the reason."""
        try:
            conv.pose_position(msg, self.frames()[0], orientation=topic == 'goal_pose')
        except conv.ConversionError as exc:
            self.log.warning(f'{topic}: pose ignored: {exc}')
            return False
        with self._lock:
            if topic == 'goal_pose':
                self._goal = msg
            else:
                self._start = msg
        if topic == 'start_pose' and self.current_pose is not None:
            self.current_pose.take('start_pose', msg.header, msg.pose)
        return True

    def take_odometry(self, msg) -> bool:
        """Take an Odometry message as the robot's current pose, or drop it with the reason."""
        try:
            conv.point_of(msg.pose.pose.position)
        except conv.ConversionError as exc:
            self.log.warning(f'{self.frames()[1]}: pose ignored: {exc}')
            return False
        if self.current_pose is not None:
            self.current_pose.take('odometry', msg.header, msg.pose.pose)
        return True

    def latest(self):
        """Return the last good ``(goal_pose, start_pose)`` (None where none came)."""
        with self._lock:
            return self._goal, self._start

    def forget(self):
        """Forget every pose taken (a node's cleanup)."""
        with self._lock:
            self._goal = self._start = None
        if self.current_pose is not None:
            self.current_pose.forget()
