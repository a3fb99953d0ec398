"""
What the node says about a plan: Nav2's codes, the diagnostics, and the thread that sends them.

:data:`ERROR_CODES` are Nav2's ComputePathToPose codes (and two of aco_planner's own);
:func:`summary` and :func:`diagnostic_values` turn a plan's result into the level, message
and key-value pairs of its ``/diagnostics`` status, :func:`failure_values` a failure without
a result.  :class:`Outbox` is the publisher thread: the publications that follow an answer
(convergence, diagnostics, markers) go out from it, in order, after the answer.
"""

import math
import threading

from diagnostic_msgs.msg import DiagnosticStatus

from . import conversions as conv
from .job_thread import JobThread
from ..core.result import PlanStatus

# Nav2's ComputePathToPose error codes (nav2_msgs jazzy; ComputePathThroughPoses has the same
# names 100 higher, the action servers take them by name from the messages)
ERROR_CODES = {'NONE': 0, 'UNKNOWN': 200, 'INVALID_PLANNER': 201, 'TF_ERROR': 202,
               'START_OUTSIDE_MAP': 203, 'GOAL_OUTSIDE_MAP': 204, 'START_OCCUPIED': 205,
               'GOAL_OCCUPIED': 206, 'TIMEOUT': 207, 'NO_VALID_PATH': 208,
               # aco_planner's own, with the value of Nav2's UNKNOWN, which is what a client
               # that knows only Nav2's codes sees: the graph would exceed max_grid_points;
               # the node is not active (lifecycle); a goal cancelled or preempted
               'TOO_LARGE': 200, 'INACTIVE': 200, 'CANCELED': 200, 'PREEMPTED': 200}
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


def summary(result, code):
    """Return the diagnostics level and message of a plan's result with its code."""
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
    return DiagnosticStatus.ERROR, f'{code}: {result.error}'


def diagnostic_values(result, code, world, warm, start, goal):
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
        'min_clearance': result.min_clearance,
        'share_within_clearance': result.share_within_clearance,
        'cost': result.cost if math.isfinite(result.cost) else result.length,
        'poses': len(result.dense), 'path_spacing': result.path_spacing,
        'turn_radius_min': result.turn_radius_min,    # '' without min_turn_radius
    }


def failure_values(code, why, world_source, world_revision, start=None, goal=None,
                   value=None):
    """
    Return the key-value pairs of a failure's diagnostics (no plan result).

    ``value``: the code's value when not ComputePathToPose's (ComputePathThroughPoses').
    """
    values = {'status': code, 'error_code': code,
              'error_code_value': ERROR_CODES[code] if value is None else value,
              'reason': why, 'world_source': world_source, 'world_revision': world_revision}
    for key, p in (('start', start), ('goal', goal)):
        if p is not None:
            values[key] = xyz(p)
    return values


def world_refused_msg(stamp, why, world_source, world_revision):
    """Return the /diagnostics message that says a world was refused (the old one stays)."""
    values = failure_values('UNKNOWN', why, world_source, world_revision)
    return conv.diagnostics_msg(stamp, DiagnosticStatus.ERROR, f'world refused: {why}', values,
                                name='aco_planner: world')


class Outbox(JobThread):
    """
    The publisher thread: runs the jobs put into it, in order, one at a time.

    Once ``cancel`` is set (shutting down) queued publications are dropped; a job that
    fails is logged, never raised.
    """

    def __init__(self, log, cancel: threading.Event):
        super().__init__('aco_publisher', log, 'publication')
        self.cancel = cancel

    def skip(self, job) -> bool:
        """Drop the publications still queued once shutting down."""
        return self.cancel.is_set()

    def failed(self, exc):
        """Log a failed publication (unless shutting down)."""
        if not self.cancel.is_set():
            self.log.warning(f'publication failed: {exc}')

    def close(self, timeout=2.0):
        """End the thread after the jobs queued so far."""
        super().close(timeout)
