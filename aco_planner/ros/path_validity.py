"""
Nav2's ``IsPathValid`` service (nav2_msgs/srv/IsPathValid): whether a path is still free.

Nav2's planner server serves it, and its behaviour trees replan when the path in use becomes
invalid (the ``IsPathValid`` condition) instead of on a timer alone.  The node serves it as
``~/is_path_valid`` beside the actions:

- every pose and every segment between two poses is checked against the node's current
  world with the robot radius (:func:`aco_planner.core.validity.invalid_poses`):
  ``invalid_pose_indices`` holds each pose that is not finite, lies outside the bounds, is
  in collision, or begins a segment that collides or leaves the bounds; ``is_valid`` is true
  when there is none;
- an empty path is invalid (no index); so is a path in a frame other than ``frame_id`` (an
  empty frame is ``frame_id``), said in the log, and each pose whose own frame is another;
  a path of more than ``path_reader.MAX_POSES`` (10^6) poses is invalid without a check;
- the request is read straight into numpy (:mod:`aco_planner.ros.path_reader`: no Python
  object per pose) where the message layout checks out, with rclpy's conversion otherwise;
- the answer is made in the service's callback, beside a plan that runs (no plan lock);
  while the world is being built the callback waits for it at most ``max_planning_time``,
  as a plan does, then answers invalid with the reason in the log; a node that is not active
  answers invalid.
"""

import numpy as np

from .path_reader import fast_type, path_request, PathRequest
from ..core.validity import invalid_poses

try:            # rosdep's nav2_msgs, or scripts/build_interfaces.sh's on the PyPI wheels
    from nav2_msgs.srv import IsPathValid
except ImportError:                     # pragma: no cover - depends on the install
    IsPathValid = None


def available() -> bool:
    """Return whether nav2_msgs' IsPathValid can be imported here."""
    return IsPathValid is not None


class PathValidity:
    """Answers ``~/is_path_valid`` through the plan service's ports ``io`` (PlanPorts)."""

    def __init__(self, io):
        self.io = io
        self.log = io.log

    def attach(self, service):
        """Read ``service``'s requests fast where the layout checks out; return whether."""
        fast = fast_type(IsPathValid)
        if fast is not None:
            service.srv_type = fast
        return fast is not None

    def serve(self, request, response):
        """Answer one IsPathValid request; a request never takes the node down."""
        try:
            path = request if isinstance(request, PathRequest) else path_request(request.path)
            valid, bad = self.check(path)
        except Exception as exc:  # noqa: BLE001
            self.log.error(f'is_path_valid: {type(exc).__name__}: {exc} (answered invalid)')
            valid, bad = False, []
        response.is_valid = bool(valid)
        response.invalid_pose_indices = bad
        self.io.count('is_path_valid')
        return response

    def check(self, path: PathRequest):
        """Return ``(is_valid, invalid pose indices)`` of a path (module docstring)."""
        io = self.io
        cfg = io.node_cfg
        if path.error:
            self.log.warning(f'is_path_valid: the request could not be read ({path.error}): '
                             'invalid')
            return False, []
        if not io.active():
            self.log.warning(f'is_path_valid: the node is {io.state()}, not active: invalid')
            return False, []
        if len(path.positions) == 0:
            self.log.debug('is_path_valid: an empty path is invalid')
            return False, []
        if path.frame_id not in ('', cfg.frame_id):
            self.log.warning(f'is_path_valid: the path is in frame {path.frame_id!r}, not '
                             f'{cfg.frame_id!r}: invalid')
            return False, []
        world = io.world_inputs.snapshot
        if world is None:
            self.log.warning('is_path_valid: no world yet: invalid')
            return False, []
        try:
            planner = io.world_inputs.planner_for(world, timeout=io.planner_cfg.max_planning_time)
        except Exception as exc:  # noqa: BLE001 - WorldNotReady, a world unusable
            self.log.warning(f'is_path_valid: {exc}: invalid')
            return False, []
        bad = np.zeros(len(path.positions), dtype=bool)
        bad[invalid_poses(path.positions, planner.spec, planner.collision)] = True
        if path.frames is not None and set(path.frames) - {'', cfg.frame_id}:
            bad |= np.array([f not in ('', cfg.frame_id) for f in path.frames])
        return not bad.any(), np.flatnonzero(bad).astype(np.int32).tolist()
