"""
The plan service of the node: admission, the planning thread, the answer, what follows it.

One plan runs at a time under a lock; up to ``max_queue`` more requests wait their turn and
further ones are refused.  Every plan (GetPlan's, the actions' goals) runs on the planning
thread, a daemon thread of its own, and its callback waits without holding an executor
thread: the executor keeps taking requests, goals, cancels and parameter calls while a plan
runs, and a plan that does not stop at a shutdown is abandoned, never joined.  A plan whose
world is still being built waits for it at most ``max_planning_time`` and then answers
TIMEOUT with the reason (:meth:`~aco_planner.ros.world_inputs.WorldInputs.planner_for`).
The answer goes out first (sent again when Fast DDS drops it); the
convergence, diagnostics and markers that follow it go out from the publisher thread
(:class:`~aco_planner.ros.plan_report.Outbox`).  While the node is not active (a managed
node before ``activate`` or after ``deactivate``) every request is refused with the code
``INACTIVE``.
"""

from dataclasses import dataclass
import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Path
import numpy as np

from . import conversions as conv
from .job_thread import PlanningThread
from .plan_report import diagnostic_values, failure_values, Outbox, STATUS_CODE, summary, xyz
from .resend import retrying_send
from .world_builder import WorldNotReady, WorldSuperseded
from ..core.problem import Problem


@dataclass(frozen=True)
class PlanFailure:
    """A plan that ended before the colony ran: Nav2's code name and why."""

    code: str
    why: str
    ok = False


class PlanPorts:
    """
    The few things the plan service takes from its node (live values through callables).

    ``settings()`` the current ``(PlannerConfig, NodeConfig)``, ``active()`` and ``state()``
    the lifecycle's, ``world()`` the world's ``(source, revision)``, ``world_inputs`` the
    snapshot and planners, ``count(name)`` the node's counters, ``now()`` a stamp; the
    publishers of ``/plan``, ``~/convergence`` and ``/diagnostics``, and ``markers`` (a
    :class:`~aco_planner.ros.markers.MarkerPublisher`).
    """

    def __init__(self, *, log, settings, active, state, world, world_inputs, count, now,
                 plan_pub, conv_pub, diag_pub, markers):
        self.log, self._settings, self.active, self.state = log, settings, active, state
        self._world, self.world_inputs, self.count, self.now = world, world_inputs, count, now
        self.plan_pub, self.conv_pub, self.diag_pub = plan_pub, conv_pub, diag_pub
        self.markers = markers

    planner_cfg = property(lambda self: self._settings()[0])
    node_cfg = property(lambda self: self._settings()[1])
    world_source = property(lambda self: self._world()[0])
    world_revision = property(lambda self: self._world()[1])


class PlanService:
    """Serves GetPlan, runs the node's plans (the timer's too) through its PlanPorts."""

    def __init__(self, io: 'PlanPorts', wake):
        self.io = io
        self.log = io.log
        self.cancel = threading.Event()            # set at shutdown: running plans stop
        self._planning = PlanningThread(self.log, wake, self.cancel)   # every plan runs here
        self.lock = self._planning.lock            # one plan at a time
        self._queue_cond = threading.Condition()
        self._pending = 0
        self._in_flight = 0                        # requests taken and not answered yet
        self._after_answer = {}
        self._last_pheromone = None                # (revision, array) for warm starts
        self.timer = TimerPlans(self)              # the replanning timer's plans
        self.outbox = Outbox(self.log, self.cancel)    # publications that follow an answer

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
        if not self.io.active():
            self.report_failure('INACTIVE', f'the node is {self.io.state()}, not '
                                'active: activate it (lifecycle) to plan')
            return False
        with self._queue_cond:
            if self._pending > self.io.node_cfg.max_queue:
                why = (f'planner busy: {self._pending} requests running or waiting, max_queue '
                       f'= {self.io.node_cfg.max_queue}')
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
        after = []
        try:
            response.plan = await self.in_plan_thread(
                lambda: self._guarded_plan(request, after))
        except RuntimeError:                          # shutting down
            response.plan = Path()
        finally:
            self._done()
        # the publications that follow this answer wait until it is sent
        self._after_answer[id(response)] = after
        return response

    async def in_plan_thread(self, job, ticket=None):
        """Return ``job()`` run on the planning thread under the plan lock (PlanningThread.run)."""
        return await self._planning.run(job, ticket)

    def answer_before_turn(self, ticket, value) -> bool:
        """Answer a job still waiting for its turn (PlanningThread.answer_before_turn)."""
        return self._planning.answer_before_turn(ticket, value)

    def abandon_waiting(self) -> int:
        """Settle every plan not answered yet with a shutdown error (PlanningThread.abandon)."""
        return self._planning.abandon()

    @property
    def jobs_waiting(self) -> int:
        """Return the plans (GetPlan's, the goals') taken and not answered yet."""
        return self._planning.waiting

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
        io = self.io
        try:
            start = conv.pose_position(request.start, io.node_cfg.frame_id, orientation=False)
        except conv.ConversionError as exc:
            code = 'TF_ERROR' if isinstance(exc, conv.FrameError) else 'START_OUTSIDE_MAP'
            return self.fail(code, f'start: {exc}')
        try:
            goal = conv.pose_position(request.goal, io.node_cfg.frame_id, orientation=True)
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

    # ------------------------------------------------------------------ one plan
    def plan(self, start, goal, goal_orientation: Quaternion, tolerance, warm=False,
             after=None, stop=None, cfg=None, publish=True):
        """
        Plan on the current world snapshot; publish; return (Path, PlanResult or None).

        ``stop()``, polled between colony iterations, returns why the plan must end ('' to
        go on: an action goal cancelled or preempted); a plan so stopped answers an empty
        path, publishes none, and says why on /diagnostics.  ``cfg`` replaces the node's
        planner settings; ``publish`` false keeps the path off ``plan`` (the legs of a path
        through poses, published whole by their caller).
        """
        io = self.io
        t0 = time.monotonic()
        cfg = io.planner_cfg if cfg is None else cfg
        should_stop = (self.cancel.is_set if stop is None else
                       (lambda: self.cancel.is_set() or bool(stop())))
        while True:
            world = io.world_inputs.snapshot
            if world is None:
                return self._failed('UNKNOWN', 'no world: set world_file or publish '
                                    'occupied_cells, obstacles or map', start, goal)
            self.log.debug(f'planning {xyz(start)} -> {xyz(goal)} on world revision '
                           f'{world.revision}')
            try:
                planner = io.world_inputs.planner_for(
                    world, timeout=max(cfg.max_planning_time - (time.monotonic() - t0), 0.0),
                    should_stop=should_stop)
                break
            except WorldSuperseded:
                continue                            # a newer world came: plan on it
            except WorldNotReady as exc:
                why = stop() if stop is not None else ''
                if why:                             # a goal cancelled or preempted meanwhile
                    self.report_failure('CANCELED' if why == 'canceled' else 'PREEMPTED',
                                        f'the goal was {why} while world revision '
                                        f'{world.revision} was being built', start, goal,
                                        level=DiagnosticStatus.WARN)
                    return self.empty_path(), PlanFailure('UNKNOWN', str(exc))
                if self.cancel.is_set():            # shutting down: nothing to report
                    return self.empty_path(), PlanFailure('UNKNOWN', str(exc))
                return self._failed('TIMEOUT', str(exc), start, goal)
            except ValueError as exc:
                return self._failed('UNKNOWN', f'world revision {world.revision} unusable: '
                                    f'{exc}', start, goal)
        waited = time.monotonic() - t0
        if waited > 0.01:       # the world's build took part of the time limit
            cfg = cfg.replace(max_planning_time=max(cfg.max_planning_time - waited, 1e-3))
        init = None
        last = self._last_pheromone
        if warm and last is not None and last[0] == world.revision:
            init = last[1]
        result = planner.solve(Problem(start, goal, float(tolerance)), cfg,
                               initial_pheromone=init, should_stop=should_stop,
                               report=False)
        io.count('plans')
        why = stop() if stop is not None else ''
        if why:
            self.report_failure('CANCELED' if why == 'canceled' else 'PREEMPTED',
                                f'the goal was {why} after {result.iterations} iterations, '
                                f'{1e3 * result.planning_time_s:.0f} ms', start, goal,
                                level=DiagnosticStatus.WARN)
            return self.empty_path(), result
        if result.pheromone is not None:
            self._last_pheromone = (world.revision, result.pheromone)
        code = STATUS_CODE[result.status]
        stamp = io.now()
        frame = io.node_cfg.frame_id
        path = (conv.path_to_msg(result.dense, frame, stamp, goal_orientation)
                if result.ok else self.empty_path())
        if result.ok and publish and not self.cancel.is_set():
            io.plan_pub.publish(path)
        level, message = summary(result, code)
        if level == DiagnosticStatus.ERROR:
            self.log.warning(f'plan failed: {message}')
        markers = io.node_cfg.publish_markers
        warm_start = init is not None

        def publish_rest():
            planner.report(result, cfg)            # the path's clearance, after the answer
            values = diagnostic_values(result, code, world, warm_start, start, goal)
            io.conv_pub.publish(conv.convergence_msg(result.history_best))
            io.diag_pub.publish(conv.diagnostics_msg(stamp, level, message, values))
            if markers:
                shade = None
                if result.ok:       # the path coloured by its clearance
                    shade = (planner.clearance.report.distances(result.path),
                             planner.collision.radius,
                             planner.collision.radius + cfg.clearance)
                io.markers.publish(world.spec, result.path if result.ok else None, start,
                                   goal, shade)
        # the answer goes out first; convergence, diagnostics and markers follow it
        if after is not None:
            after.append(publish_rest)
        else:
            self.outbox.put(publish_rest)
        return path, result

    # ------------------------------------------------------------------ failures
    def _failed(self, code, why, start=None, goal=None):
        """Report a failure before the colony ran; return (empty path, PlanFailure)."""
        return self.fail(code, why, start, goal), PlanFailure(code, why)

    def fail(self, code, why, start=None, goal=None) -> Path:
        """Report a failure; return the empty path that answers it."""
        self.report_failure(code, why, start, goal)
        return self.empty_path()

    def report_failure(self, code, why, start=None, goal=None, level=DiagnosticStatus.ERROR,
                       value=None):
        """
        Log a failure (or a stop: ``level`` WARN) and publish it on /diagnostics.

        ``value``: the code's value where it is not ComputePathToPose's.
        """
        io = self.io
        if level == DiagnosticStatus.ERROR:
            self.log.warning(f'plan failed: {code}: {why}')
        else:
            self.log.info(f'plan ended: {code}: {why}')
        values = failure_values(code, why, io.world_source, io.world_revision, start, goal,
                                value)
        io.diag_pub.publish(conv.diagnostics_msg(io.now(), level, f'{code}: {why}', values))

    def empty_path(self) -> Path:
        """Return an empty path in the node's frame, stamped now."""
        p = Path()
        p.header.frame_id = self.io.node_cfg.frame_id
        p.header.stamp = self.io.now()
        return p

    def flush(self, timeout=5.0) -> bool:
        """Wait until the publications queued by finished plans are out."""
        return self.outbox.flush(timeout)

    def shutdown(self, timeout=2.0):
        """
        Cancel the running plan, end the planning thread, close the publisher thread.

        The planning thread is joined at most ``timeout`` seconds (a daemon: a plan that does
        not stop in time is abandoned); jobs still waiting are settled with a shutdown error.
        """
        self.cancel.set()
        self._planning.close(timeout)
        self.abandon_waiting()
        self.outbox.close()


class TimerPlans:
    """The replanning timer's plans, made through a :class:`PlanService` ``plans``."""

    def __init__(self, plans: PlanService):
        self.plans = plans
        self._state = None                         # (goal, start, revision) of the last plan

    def replan(self, goal_msg, start_msg):
        """
        Plan for the timer: to ``goal_msg`` from ``start_msg`` or the ``start`` parameter.

        Skipped while a plan runs (the next tick tries again), without a goal or start, and
        when goal, start and world are those of the last timer plan; warm-started from that
        plan's pheromone when the world is unchanged.
        """
        plans = self.plans
        if not plans.lock.acquire(blocking=False):
            return                                   # a plan runs: try again next tick
        io = plans.io
        try:
            if goal_msg is None:
                return
            if io.node_cfg.start_source == 'parameter':
                start = np.asarray(io.node_cfg.start, float)
            elif start_msg is not None:
                start = conv.point_of(start_msg.pose.position)
            else:
                return
            goal = conv.point_of(goal_msg.pose.position)
            key = (tuple(goal), tuple(start), io.world_revision)
            if key == self._state:
                return                               # nothing changed since the last plan
            self._state = key
            plans.plan(start, goal, goal_msg.pose.orientation, 0.0, warm=True)
        except Exception as exc:  # noqa: BLE001 - the timer never takes the node down
            plans.log.error(f'replanning failed: {type(exc).__name__}: {exc}')
        finally:
            plans.lock.release()

    def forget(self):
        """Forget the last timer plan (the next tick plans again)."""
        self._state = None
