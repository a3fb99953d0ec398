"""
Nav2's planner actions: ``ComputePathToPose`` and ``ComputePathThroughPoses`` (nav2_msgs).

The node serves them beside GetPlan, as Nav2's planner server does, so that a Nav2 behaviour
tree's ComputePathToPose node can call it:

- ``planner_id`` empty or the node's ``planner_id`` parameter: the configured ``variant``; a
  variant's name (``improved``, ``conventional``, ``exact``: the solvers registered) plans
  that variant for this goal, as Nav2's planner server hosts a planner per id; another id:
  INVALID_PLANNER.
- ``use_start`` false: the robot's current pose (:mod:`aco_planner.ros.current_pose`).
- Each failure answers Nav2's code for it (the action's own constants, by name);
  ``planning_time`` is the time from the goal's turn to its answer.
- Through poses: one path through every goal in order, each leg planned by the colony from
  the end of the last, all legs within one ``max_planning_time`` (one deadline for the goal:
  a leg that would start past it ends the goal TIMEOUT, with how many legs were planned);
  published whole on ``plan``; an empty list of goals: NO_VIAPOINTS_GIVEN; more than
  ``max_poses`` goals: UNKNOWN with the reason, before any is read.
- Cancel: the colony stops after its current iteration and the goal ends CANCELED.
- Preempt, as Nav2's simple action server: a new goal of an action ends the goal of that
  action that runs or waits (ABORTED, error_msg "preempted by a newer goal") and runs next.
  Every goal ends exactly once; /diagnostics says what happened (CANCELED, PREEMPTED).

Goals are planned one at a time with GetPlan's requests and the timer (the plan service's
lock, on its planning thread); a waiting goal holds no executor thread.  The goal, cancel and
result services keep ``SERVICE_DEPTH`` requests (rclpy's default keeps 10: a burst of goals
lost most of their responses), so that every goal of a storm gets its response and every
accepted goal its result.  At a shutdown every goal still running or waiting ends ABORTED
("the node is shutting down") before the process exits (:meth:`PlanActions.in_flight`).
"""

import math
import threading
import time

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.action import CancelResponse, GoalResponse
from rclpy.qos import QoSProfile, ReliabilityPolicy

from . import conversions as conv
from .current_pose import CurrentPose, NoCurrentPose
from .plan_report import STATUS_CODE
from .plan_service import PlanFailure
from ..core.solvers import SOLVERS

try:            # rosdep's nav2_msgs, or scripts/build_interfaces.sh's on the PyPI wheels
    from nav2_msgs.action import ComputePathThroughPoses, ComputePathToPose
except ImportError:                     # pragma: no cover - depends on the install
    ComputePathThroughPoses = ComputePathToPose = None

# requests each action service keeps while the executor takes them (goals, cancels, results)
SERVICE_DEPTH = 1000
PREEMPTED = 'preempted'
CANCELED = 'canceled'
SHUTDOWN = 'shut down'


def available() -> bool:
    """Return whether nav2_msgs' planner actions can be imported here."""
    return ComputePathToPose is not None


class _Goal:
    """One accepted goal: its handle, its action, and why it must stop."""

    def __init__(self, handle, action):
        self.handle = handle
        self.action = action
        self.preempted = False

    def stop_reason(self) -> str:
        """Return why the goal must stop now: canceled, preempted, or '' (go on)."""
        if self.handle.is_cancel_requested:      # the client's own word comes first
            return CANCELED
        if self.preempted:
            return PREEMPTED
        return ''


_BEFORE_TURN = object()          # a goal's answer when it is cancelled before its turn


def _wait_for_cancel_state(handle, timeout=1.0):
    """
    Wait (briefly) until the handle is CANCELING.

    A goal answered before its turn is settled from the cancel callback, which returns
    before rclpy moves the goal to CANCELING.
    """
    deadline = time.monotonic() + timeout
    while not handle.is_cancel_requested and time.monotonic() < deadline:
        time.sleep(0.001)


class _Failure(Exception):
    """A goal's answer without a path: Nav2's code name, why, and whether /diagnostics has it."""

    def __init__(self, code, why, reported=False):
        super().__init__(why)
        self.code = code
        self.reported = reported


class PlanActions:
    """
    The two action servers of a node, planning through its plan service ``plans``.

    It takes the plan service's ports ``io`` (:class:`~aco_planner.ros.plan_service.PlanPorts`),
    the robot's ``current_pose`` (for ``use_start`` false) and ``make_server(action, name,
    **callbacks and QoS)``, which returns an rclpy ``ActionServer`` of the node in the goals'
    callback group (reentrant).
    """

    def __init__(self, io, plans, current_pose: CurrentPose, make_server):
        self.io = io
        self.plans = plans
        self.log = io.log
        self.current_pose = current_pose
        self._lock = threading.Lock()
        self._latest = {}                 # action -> the _Goal that runs or waits
        self._goals = {}                  # goal id -> _Goal
        self._in_flight = 0               # goals accepted and not ended yet
        deep = QoSProfile(depth=SERVICE_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.servers = [
            make_server(action, name, execute_callback=self._execute,
                        goal_callback=self._on_goal,
                        handle_accepted_callback=lambda h, a=action: self._accepted(h, a),
                        cancel_callback=self._on_cancel, goal_service_qos_profile=deep,
                        result_service_qos_profile=deep, cancel_service_qos_profile=deep)
            for action, name in zip((ComputePathToPose, ComputePathThroughPoses),
                                    self.names())]

    def names(self):
        """Return the names of the action servers (to pose, through poses), as configured."""
        cfg = self.io.node_cfg
        return [cfg.compute_path_to_pose_action, cfg.compute_path_through_poses_action]

    @property
    def in_flight(self) -> int:
        """Return the goals accepted and not ended yet (running or waiting their turn)."""
        with self._lock:
            return self._in_flight

    def destroy(self):
        """Destroy the action servers."""
        for server in self.servers:
            server.destroy()
        self.servers = []

    # ------------------------------------------------------------------ goal states
    def _on_goal(self, request):
        if not self.io.active() or self.plans.cancel.is_set():
            self.log.warning(f'goal rejected: the node is {self.io.state()}, not active')
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_cancel(self, handle):
        # a goal still waiting for its turn ends now (its plan is never run), not after the
        # plans before it
        self.plans.answer_before_turn(bytes(handle.goal_id.uuid), _BEFORE_TURN)
        return CancelResponse.ACCEPT

    def _accepted(self, handle, action):
        goal = _Goal(handle, action)
        with self._lock:
            old = self._latest.get(action)
            self._latest[action] = goal
            self._goals[bytes(handle.goal_id.uuid)] = goal
            self._in_flight += 1
        if old is not None:
            old.preempted = True          # ends after its current iteration, or at its turn
        handle.execute()

    async def _execute(self, handle):
        try:
            return await self._execute_goal(handle)
        finally:
            with self._lock:
                self._in_flight -= 1

    async def _execute_goal(self, handle):
        with self._lock:
            goal = self._goals.pop(bytes(handle.goal_id.uuid))
        Result = goal.action.Result
        try:
            result = await self.plans.in_plan_thread(lambda: self._answer(goal),
                                                     bytes(handle.goal_id.uuid))
            if result is _BEFORE_TURN:             # cancelled while it waited for its turn
                _wait_for_cancel_state(handle)
                self.plans.report_failure('CANCELED', 'canceled before its turn',
                                          value=getattr(Result, 'CANCELED', Result.UNKNOWN),
                                          level=DiagnosticStatus.WARN)
                result = Result(error_msg='canceled before its turn')
        except Exception as exc:  # noqa: BLE001 - a goal never takes the node down
            result = Result(error_code=Result.UNKNOWN, error_msg=(
                'the node is shutting down' if isinstance(exc, RuntimeError)
                else f'{type(exc).__name__}: {exc}'))
        with self._lock:
            if self._latest.get(goal.action) is goal:
                del self._latest[goal.action]
        why = goal.stop_reason() or (SHUTDOWN if self.plans.cancel.is_set() else '')
        if why == CANCELED:
            result.error_code, result.error_msg = Result.NONE, 'canceled'
            result.path = self.plans.empty_path()
            handle.canceled()
        elif why:
            result.error_code = Result.UNKNOWN
            result.error_msg = ('preempted by a newer goal' if why == PREEMPTED
                                else 'the node is shutting down')
            result.path = self.plans.empty_path()
            handle.abort()
        elif result.error_code == Result.NONE:
            handle.succeed()
        else:
            handle.abort()
        self.io.count('goals')
        return result

    # ------------------------------------------------------------------ planning
    def _answer(self, goal):
        """Plan ``goal`` (on the planning thread, under the plan lock); return its Result."""
        t0 = time.monotonic()
        Result = goal.action.Result
        try:
            path, status = self._plan_goal(goal, t0)
            result = Result(path=path, error_code=getattr(Result, status[0]),
                            error_msg=status[1])
        except _Failure as exc:
            value = getattr(Result, exc.code, Result.UNKNOWN)
            if not exc.reported:          # one status a goal on /diagnostics
                stop = exc.code in ('CANCELED', 'PREEMPTED')
                self.plans.report_failure(exc.code, str(exc), value=value, level=(
                    DiagnosticStatus.WARN if stop else DiagnosticStatus.ERROR))
            result = Result(path=self.plans.empty_path(), error_code=value,
                            error_msg=str(exc))
        result.planning_time = _duration(time.monotonic() - t0)
        return result

    def _plan_goal(self, goal, t0):
        """Return (Path, (code name, message)) for a goal; :class:`_Failure` before a plan."""
        request = goal.handle.request
        node_cfg = self.io.node_cfg
        if goal.stop_reason():
            raise _Failure(goal.stop_reason().upper(), f'{goal.stop_reason()} before its turn')
        base = self._planner_of(request.planner_id, node_cfg)
        start = self._start(request, node_cfg)
        if goal.action is ComputePathToPose:
            targets = [request.goal]
        else:
            if len(request.goals) > node_cfg.max_poses:
                raise _Failure('UNKNOWN', f'goals holds {len(request.goals)} poses, more than '
                               f'max_poses = {node_cfg.max_poses}')
            targets = list(request.goals)
            if not targets:
                raise _Failure('NO_VIAPOINTS_GIVEN', 'goals is empty')
        points = []
        for i, target in enumerate(targets):
            where = 'goal' if goal.action is ComputePathToPose else f'goals[{i}]'
            try:
                points.append(conv.pose_position(target, node_cfg.frame_id, orientation=True))
            except conv.ConversionError as exc:
                raise _Failure(_code_of(exc, 'GOAL_OUTSIDE_MAP'), f'{where}: {exc}') from None
        poses, messages = [], []
        limit = base.max_planning_time
        for i, (target, p) in enumerate(zip(targets, points)):
            left = limit - (time.monotonic() - t0)
            if left <= 0.0:                      # one deadline for the whole goal
                raise _Failure('TIMEOUT', f'max_planning_time ({limit:g} s) reached after {i} '
                               f'of {len(points)} legs')
            cfg = base
            if len(points) > 1:
                # the legs share the time limit: each gets the time left over the legs left
                cfg = cfg.replace(max_planning_time=max(left / (len(points) - i), 1e-3))
            path, result = self.plans.plan(start, p, target.pose.orientation, 0.0,
                                           stop=goal.stop_reason, cfg=cfg,
                                           publish=len(points) == 1)
            if goal.stop_reason():           # the plan service has said so
                raise _Failure(goal.stop_reason().upper(), goal.stop_reason(), reported=True)
            if not result.ok:
                failure = isinstance(result, PlanFailure)
                code = result.code if failure else STATUS_CODE[result.status]
                code = code if code in _NAV2_CODES else 'UNKNOWN'
                leg = '' if len(points) == 1 else f'leg {i} (to goals[{i}]): '
                raise _Failure(code, leg + (result.why if failure else result.error or code),
                               reported=True)
            if result.status.value == 'TIMEOUT':
                messages.append(f'leg {i}: time limit reached, best path so far'
                                if len(points) > 1 else 'time limit reached, best path so far')
            poses.extend(path.poses if not poses else path.poses[1:])
            start = p
        path.poses = poses
        if len(points) > 1 and not self.plans.cancel.is_set():
            self.io.plan_pub.publish(path)
        return path, ('NONE', '; '.join(messages))

    def _planner_of(self, planner_id, node_cfg):
        """Return the planner settings a goal's ``planner_id`` names (INVALID_PLANNER: none)."""
        cfg = self.io.planner_cfg
        if planner_id in ('', node_cfg.planner_id):
            return cfg
        if planner_id in SOLVERS:
            return cfg.replace(variant=planner_id)
        raise _Failure('INVALID_PLANNER', f'planner_id {planner_id!r} is none of '
                       f'{node_cfg.planner_id!r} (the configured variant, {cfg.variant}), '
                       f'{", ".join(sorted(SOLVERS))} or empty')

    def _start(self, request, node_cfg):
        if request.use_start:
            try:
                return conv.pose_position(request.start, node_cfg.frame_id, orientation=False)
            except conv.ConversionError as exc:
                raise _Failure(_code_of(exc, 'START_OUTSIDE_MAP'), f'start: {exc}') from None
        try:
            return self.current_pose.get(node_cfg.frame_id, node_cfg.robot_base_frame)
        except NoCurrentPose as exc:
            raise _Failure('TF_ERROR', str(exc)) from None


# the codes a plan's status maps to that both actions define
_NAV2_CODES = ('NONE', 'UNKNOWN', 'INVALID_PLANNER', 'TF_ERROR', 'START_OUTSIDE_MAP',
               'GOAL_OUTSIDE_MAP', 'START_OCCUPIED', 'GOAL_OCCUPIED', 'TIMEOUT',
               'NO_VALID_PATH')


def _code_of(exc, position_code):
    """Return Nav2's code for a pose that does not convert: its frame, position, rotation."""
    return ('TF_ERROR' if isinstance(exc, conv.FrameError) else
            position_code if isinstance(exc, conv.PositionError) else 'UNKNOWN')


def _duration(seconds) -> Duration:
    sec = int(math.floor(seconds))
    return Duration(sec=sec, nanosec=int((seconds - sec) * 1e9))
