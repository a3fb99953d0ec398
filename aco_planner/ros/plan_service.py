"""
The plan service of the node: admission, the planning thread, the answer, what follows it.

One plan runs at a time under a lock; up to ``max_queue`` more requests wait their turn and
further ones are refused.  An idle planner plans in the executor thread that took the request;
a request that must wait goes to a planning thread, and its callback waits without holding an
executor thread.  The answer goes out first (sent again when Fast DDS drops it); the
convergence, diagnostics and markers that follow it go out from a publisher thread.  While
the node is not active (a managed node before ``activate`` or after ``deactivate``) every
request is refused with the code ``INACTIVE``.
"""

from concurrent.futures import ThreadPoolExecutor
import math
import queue
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Path
import numpy as np
from rclpy.task import Future

from . import conversions as conv
from .resend import retrying_send
from ..core.result import PlanStatus

# Nav2 ComputePathToPose error codes
ERROR_CODES = {'NONE': 0, 'UNKNOWN': 300, 'TF_ERROR': 302, 'START_OUTSIDE_MAP': 303,
               'GOAL_OUTSIDE_MAP': 304, 'START_OCCUPIED': 305, 'GOAL_OCCUPIED': 306,
               'TIMEOUT': 307, 'NO_VALID_PATH': 308,
               # aco_planner's own, with the value of Nav2's UNKNOWN, which is what a client
               # that knows only Nav2's codes sees: the graph would exceed max_grid_points;
               # the node is not active (lifecycle)
               'TOO_LARGE': 300, 'INACTIVE': 300}
STATUS_CODE = {PlanStatus.EXACT: 'NONE', PlanStatus.TIMEOUT: 'TIMEOUT',
               PlanStatus.INVALID_START: 'START_OUTSIDE_MAP',
               PlanStatus.INVALID_GOAL: 'GOAL_OUTSIDE_MAP',
               PlanStatus.START_OCCUPIED: 'START_OCCUPIED',
               PlanStatus.GOAL_OCCUPIED: 'GOAL_OCCUPIED',
               PlanStatus.NO_VALID_PATH: 'NO_VALID_PATH',
               PlanStatus.TOO_LARGE: 'TOO_LARGE'}


def xyz(p) -> str:
    """Return a point as 'x,y,z' (the diagnostics' format)."""
    return ','.join(repr(float(v)) for v in p)


class PlanService:
    """
    Serves GetPlan for ``node`` and runs its plans (the timer's too).

    The node provides ``planner_cfg``, ``node_cfg``, ``world_inputs``, the publishers
    ``plan_pub``, ``diag_pub`` and ``conv_pub``, ``markers`` (a MarkerPublisher),
    ``count(name)``, ``is_active()`` and ``state_label()``.
    """

    def __init__(self, node, wake):
        self.node = node
        self.log = node.get_logger()
        self._wake = wake                          # a guard condition of the plan group
        self.lock = threading.Lock()               # one plan at a time
        self.cancel = threading.Event()            # set at shutdown: running plans stop
        self._queue_cond = threading.Condition()
        self._pending = 0
        self._in_flight = 0                        # requests taken and not answered yet
        self._planning = ThreadPoolExecutor(max_workers=1, thread_name_prefix='aco_plan')
        self._after_answer = {}
        self._last_pheromone = None                # (revision, array) for warm starts
        self._timer_state = None                   # (goal, start, revision) of the timer
        self.outbox = queue.Queue()                # publications that follow an answer
        self._publisher = threading.Thread(target=self._publish_loop, name='aco_publisher',
                                           daemon=True)
        self._publisher.start()

    def attach(self, service):
        """Send ``service``'s answers through :func:`retrying_send`."""
        service.send_response = retrying_send(service.send_response, self.log,
                                              sent=self._answer_sent,
                                              closing=self.cancel.is_set)

    @property
    def pending(self) -> int:
        """Return the requests admitted and not answered yet (the running one too)."""
        with self._queue_cond:
            return self._pending

    # ------------------------------------------------------------------ admission
    def _admit(self) -> bool:
        """Count a request in, or answer it at once (inactive, or max_queue waiting)."""
        if not self.node.is_active():
            self.report_failure('INACTIVE', f'the node is {self.node.state_label()}, not '
                                'active: activate it (lifecycle) to plan')
            return False
        with self._queue_cond:
            if self._pending > self.node.node_cfg.max_queue:
                why = (f'planner busy: {self._pending} requests running or waiting, max_queue '
                       f'= {self.node.node_cfg.max_queue}')
                self.report_failure('UNKNOWN', why)
                return False
            self._pending += 1
            return True

    def _done(self):
        with self._queue_cond:
            self._pending -= 1

    def make_plan(self, request, response):
        """Answer a request in the calling thread (as the service would, without waiting)."""
        if not self._admit():
            response.plan = self.empty_path()
            return response
        try:
            with self.lock:
                response.plan = self._guarded_plan(request)
        finally:
            self._done()
        return response

    async def serve(self, request, response):
        """Serve ``~/make_plan``; a request that must wait does so without an executor thread."""
        with self._queue_cond:
            self._in_flight += 1                   # until its answer is sent (_answer_sent)
        if not self._admit():
            response.plan = self.empty_path()
            return response
        if self.lock.acquire(blocking=False):
            # the planner is idle: plan right here (one executor thread at most, as the
            # plan lock lets one plan run); only requests that must wait go to the thread
            try:
                response.plan = self._guarded_plan(request)
            finally:
                self.lock.release()
                self._done()
            return response
        done = Future()
        after = []

        def job():
            try:
                with self.lock:
                    done.set_result(self._guarded_plan(request, after))
            except BaseException as exc:  # noqa: BLE001 - handed to the waiting callback
                done.set_result(Path())
                if not self.cancel.is_set():
                    self.log.error(f'make_plan failed: {exc}')
            finally:
                self._done()
                self._wake.trigger()        # the executor resumes the waiting callback
        try:
            self._planning.submit(job)
        except RuntimeError:                          # shutting down
            self._done()
            response.plan = Path()
            return response
        response.plan = await done
        # the publications that follow this answer wait until it is sent
        self._after_answer[id(response)] = after
        return response

    def _answer_sent(self, response):
        """Hand the publications that follow an answer to the publisher thread."""
        for job in self._after_answer.pop(id(response), ()):
            self.outbox.put(job)
        with self._queue_cond:
            self._in_flight -= 1
            self._queue_cond.notify_all()

    def wait_idle(self, timeout=5.0) -> bool:
        """
        Wait until no plan runs and every request taken has been answered; return whether.

        The executor's own shutdown does not wait for running callbacks: the node waits
        here before it is destroyed, so that no callback outlives the node's handles.
        """
        deadline = time.monotonic() + timeout
        if not self.lock.acquire(timeout=max(timeout, 0.0)):
            return False
        self.lock.release()
        with self._queue_cond:
            return self._queue_cond.wait_for(lambda: self._in_flight <= 0,
                                             max(deadline - time.monotonic(), 0.0))

    def _guarded_plan(self, request, after=None) -> Path:
        """Plan one request under the plan lock; any failure is an answer, never a crash."""
        if self.cancel.is_set():
            return self.empty_path()
        try:
            return self._plan_request(request, after)
        except Exception as exc:  # noqa: BLE001 - a request never takes the node down
            if self.cancel.is_set():                # shutting down: nothing to report
                return Path()
            self.log.error(f'make_plan failed: {type(exc).__name__}: {exc}')
            self.report_failure('UNKNOWN', f'{type(exc).__name__}: {exc}')
            return self.empty_path()

    def _plan_request(self, request, after=None) -> Path:
        node = self.node
        try:
            start = conv.pose_position(request.start, node.node_cfg.frame_id, orientation=False)
        except conv.ConversionError as exc:
            code = 'TF_ERROR' if isinstance(exc, conv.FrameError) else 'START_OUTSIDE_MAP'
            return self.fail(code, f'start: {exc}')
        try:
            goal = conv.pose_position(request.goal, node.node_cfg.frame_id, orientation=True)
        except conv.ConversionError as exc:
            code = ('TF_ERROR' if isinstance(exc, conv.FrameError) else
                    'GOAL_OUTSIDE_MAP' if isinstance(exc, conv.PositionError) else 'UNKNOWN')
            return self.fail(code, f'goal: {exc}')
        tol = float(request.tolerance)
        if not math.isfinite(tol) or tol < 0:
            self.log.warning(f'make_plan: tolerance {tol} taken as 0')
            tol = 0.0
        path, _ = self.plan(start, goal, request.goal.pose.orientation, tol, after=after)
        return path

    # ------------------------------------------------------------------ timer
    def replan(self, goal_msg, start_msg):
        """
        Plan for the timer: to ``goal_msg`` from ``start_msg`` or the ``start`` parameter.

        Skipped while a plan runs (the next tick tries again), without a goal or start, and
        when goal, start and world are those of the last timer plan; warm-started from that
        plan's pheromone when the world is unchanged.
        """
        if not self.lock.acquire(blocking=False):
            return                                   # a plan runs: try again next tick
        node = self.node
        try:
            if goal_msg is None:
                return
            if node.node_cfg.start_source == 'parameter':
                start = np.asarray(node.node_cfg.start, float)
            elif start_msg is not None:
                start = conv.point_of(start_msg.pose.position)
            else:
                return
            goal = conv.point_of(goal_msg.pose.position)
            key = (tuple(goal), tuple(start), node.world_revision)
            if key == self._timer_state:
                return                               # nothing changed since the last plan
            self._timer_state = key
            self.plan(start, goal, goal_msg.pose.orientation, 0.0, warm=True)
        except Exception as exc:  # noqa: BLE001 - the timer never takes the node down
            self.log.error(f'replanning failed: {type(exc).__name__}: {exc}')
        finally:
            self.lock.release()

    def forget_timer(self):
        """Forget the last timer plan (the next tick plans again)."""
        self._timer_state = None

    # ------------------------------------------------------------------ one plan
    def plan(self, start, goal, goal_orientation: Quaternion, tolerance, warm=False,
             after=None):
        """Plan on the current world snapshot; publish; return (Path, PlanResult or None)."""
        node = self.node
        world = node.world_inputs.snapshot
        if world is None:
            return self.fail('UNKNOWN', 'no world: set world_file or publish occupied_cells, '
                             'obstacles or map', start, goal), None
        self.log.debug(f'planning {xyz(start)} -> {xyz(goal)} on world revision '
                       f'{world.revision}')
        cfg = node.planner_cfg.replace(goal_tolerance=float(tolerance))
        try:
            planner = node.world_inputs.planner_for(world)
        except ValueError as exc:
            return self.fail('UNKNOWN', f'world revision {world.revision} unusable: {exc}',
                             start, goal), None
        init = None
        last = self._last_pheromone
        if warm and last is not None and last[0] == world.revision:
            init = last[1]
        result = planner.plan(start, goal, cfg, initial_pheromone=init,
                              should_stop=self.cancel.is_set)
        node.count('plans')
        if result.pheromone is not None:
            self._last_pheromone = (world.revision, result.pheromone)
        code = STATUS_CODE[result.status]
        stamp = node.get_clock().now().to_msg()
        frame = node.node_cfg.frame_id
        path = (conv.path_to_msg(result.path, frame, stamp, goal_orientation)
                if result.ok else self.empty_path())
        if result.ok and not self.cancel.is_set():
            node.plan_pub.publish(path)
        level, message = self._summary(result, code)
        values = _diagnostic_values(result, code, world, init is not None, start, goal)
        markers = node.node_cfg.publish_markers

        def publish_rest():
            node.conv_pub.publish(conv.convergence_msg(result.history_best))
            node.diag_pub.publish(conv.diagnostics_msg(stamp, level, message, values))
            if markers:
                node.markers.publish(world.spec, result.path if result.ok else None, start,
                                     goal)
        # the answer goes out first; convergence, diagnostics and markers follow it
        if after is not None:
            after.append(publish_rest)
        else:
            self.outbox.put(publish_rest)
        return path, result

    def _summary(self, result, code):
        """Return the diagnostics level and message of a result."""
        if result.status is PlanStatus.EXACT:
            return DiagnosticStatus.OK, (
                f'{result.variant} path of {result.length:.3f} m, '
                f'{result.gap_percent:.2f} % above the exact optimum of its graph')
        if result.status is PlanStatus.TIMEOUT and result.ok:
            return DiagnosticStatus.WARN, (
                f'TIMEOUT: best path so far {result.length:.3f} m after '
                f'{result.iterations} iterations' if result.path_source == 'aco' else
                f'TIMEOUT while building the graph: sent the shortest grid route, '
                f'{result.length:.3f} m' if result.path_source == 'grid' else
                f'TIMEOUT before any ant reached the goal: sent the exact optimum of the '
                f'graph, {result.length:.3f} m')
        if result.status is PlanStatus.TOO_LARGE and result.ok:
            return DiagnosticStatus.WARN, (
                f'TOO_LARGE: the graph would exceed max_grid_points; sent the grid route the '
                f'searches found, {result.length:.3f} m')
        message = f'{code}: {result.error}'
        self.log.warning(f'plan failed: {message}')
        return DiagnosticStatus.ERROR, message

    # ------------------------------------------------------------------ failures
    def fail(self, code, why, start=None, goal=None) -> Path:
        """Report a failure; return the empty path that answers it."""
        self.report_failure(code, why, start, goal)
        return self.empty_path()

    def report_failure(self, code, why, start=None, goal=None):
        """Log a failure and publish it on /diagnostics with its code."""
        node = self.node
        self.log.warning(f'plan failed: {code}: {why}')
        values = {'status': code, 'error_code': code, 'error_code_value': ERROR_CODES[code],
                  'reason': why, 'world_source': node.world_source,
                  'world_revision': node.world_revision}
        for key, p in (('start', start), ('goal', goal)):
            if p is not None:
                values[key] = xyz(p)
        node.diag_pub.publish(conv.diagnostics_msg(node.get_clock().now().to_msg(),
                                                   DiagnosticStatus.ERROR, f'{code}: {why}',
                                                   values))

    def empty_path(self) -> Path:
        """Return an empty path in the node's frame, stamped now."""
        p = Path()
        p.header.frame_id = self.node.node_cfg.frame_id
        p.header.stamp = self.node.get_clock().now().to_msg()
        return p

    # ------------------------------------------------------------------ publications
    def _publish_loop(self):
        while True:
            job = self.outbox.get()
            if job is None:
                return
            if self.cancel.is_set() and getattr(job, '__name__', '') != 'set':
                continue                     # shutting down: publications are dropped
            try:
                job()
            except Exception as exc:  # noqa: BLE001 - a failed publication is only logged
                if not self.cancel.is_set():
                    self.log.warning(f'publication failed: {exc}')

    def flush(self, timeout=5.0) -> bool:
        """Wait until the publications queued by finished plans are out."""
        done = threading.Event()
        self.outbox.put(done.set)
        return done.wait(timeout)

    def shutdown(self):
        """Cancel the running plan, then join the planning and publisher threads."""
        self.cancel.set()
        self._planning.shutdown(wait=True, cancel_futures=True)
        self.outbox.put(None)
        self._publisher.join(timeout=2.0)


def _diagnostic_values(result, code, world, warm, start, goal):
    """Return the key-value pairs of a plan's diagnostics."""
    return {
        'status': result.status.value, 'error_code': code,
        'error_code_value': ERROR_CODES[code], 'reason': result.error or '',
        'variant': result.variant, 'length': result.length, 'optimum': result.optimum,
        'gap_percent': result.gap_percent, 'iterations': result.iterations,
        'best_iteration': result.best_iteration,
        'planning_time_ms': 1e3 * result.planning_time_s, 'ants': result.ants,
        'dead_ants': result.dead_ants, 'allowed_edges': result.allowed_edges,
        'world_source': world.source, 'world_revision': world.revision,
        'world_stamp': world.stamp, 'seed': result.seed, 'warm_start': warm,
        'start': xyz(start), 'goal': xyz(goal), 'layering': result.layering,
        'region': ('' if result.region is None else
                   f'{xyz(result.region[0])}..{xyz(result.region[1])}'),
        'region_points': result.region_points, 'path_source': result.path_source,
        'build_ms': 1e3 * result.phase_times_s.get('build', 0.0),
    }
