"""
The node's process: rclpy up, the node spun, and a clean exit on every signal.

:func:`main` runs :class:`~aco_planner.ros.node.AcoPlannerNode` until SIGINT, SIGTERM, the
lifecycle ``shutdown`` transition or rclpy's shutdown, and exits with code 0 in each case.

The process handles SIGINT and SIGTERM itself (rclpy is initialised with
``SignalHandlerOptions.NO``): a signal is a request to stop that the main thread takes up
between its steps.  rclpy's own handler would shut the context down from its signal thread
at any moment, under the node's constructor or a publisher thread still sending, and chain
to the Python handler that raised in the middle of the main thread's work; a doubled SIGINT
(a terminal's Ctrl-C reaches the process group under ``ros2 launch``, then launch sends its
own) could then end the process with SIGSEGV or leave it hanging.
"""

import ctypes
import os
import signal
import sys
import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.logging import get_logger
from rclpy.signals import SignalHandlerOptions

from .node import AcoPlannerNode, NODE_NAME
from ..core.warmup import warm_up

# after the shutdown transition, the executor runs this long more so that its answer goes out
FINAL_SPIN_S = 0.3
# the longest a stop request waits for the executor's wait to return
SPIN_STEP_S = 0.1
# at a stop, the executor spins on this long at most for the requests and goals in flight to
# be answered (a plan stops within an iteration of the cancel); past ANSWER_GRACE_S the ones
# still waiting on a plan that does not stop are answered as shut down
DRAIN_S = 3.0
ANSWER_GRACE_S = 2.0
# after the last answer, the executor spins this long more so that the results go out
FLUSH_S = 0.3
# a compile still running after this long is a first start (numba's cache on disk is empty
# or stale): the process says so, rather than be silent for a minute
COMPILE_NOTICE_S = 2.0
COMPILE_NOTICE = ("compiling the planner's loops (numba): a minute or more at the first "
                  'start after an install or an update, a second or two afterwards, from '
                  'the cache on disk')


def normalise_args(argv):
    """Accept ``--params-file F`` outside ``--ros-args`` by moving it inside."""
    argv = list(argv)
    out, extra, i = [], [], 0
    inside = False
    while i < len(argv):
        a = argv[i]
        if a == '--ros-args':
            inside = True
        elif a == '--':
            inside = False
        if not inside and a == '--params-file' and i + 1 < len(argv):
            extra += ['--params-file', argv[i + 1]]
            i += 2
            continue
        out.append(a)
        i += 1
    if extra:
        out += ['--ros-args'] + extra
    return out


def limit_malloc_arenas(arenas=2):
    """
    Cap glibc's malloc arenas (M_ARENA_MAX) for this long-running, multi-threaded process.

    Each executor thread that plans would otherwise get an arena of its own, and resident
    memory creeps up as more threads take turns (measured in docs/reliability.md).
    """
    try:
        libc = ctypes.CDLL(None)
        libc.mallopt(ctypes.c_int(-8), ctypes.c_int(arenas))   # -8: M_ARENA_MAX
    except (OSError, AttributeError):
        pass                                                   # not glibc: nothing to cap


class StopRequest:
    """
    SIGINT and SIGTERM as a request to stop, taken up by the main thread between its steps.

    ``requested`` is set by the first signal and stays set; later signals change nothing.
    """

    def __init__(self):
        self.requested = threading.Event()

    def install(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self)

    def __call__(self, signum, frame):
        self.requested.set()


def compile_loops(stop, notice=None):
    """
    Compile the planner's loops (:func:`warm_up`) in a thread; return its seconds, or None.

    None when a stop request came first: the main thread waits on the request, so that a
    signal is taken up at once even while the compile is inside one long call of LLVM (the
    Python handler runs only between bytecodes of the main thread, and the optimisation of
    the colony's loop alone takes tens of seconds here with an empty cache).  ``notice()``
    is called once if the compile still runs after ``COMPILE_NOTICE_S``.
    """
    out = {}

    def run():
        try:
            out['took'] = warm_up()
        except BaseException as exc:  # noqa: B902 - handed to the main thread
            out['error'] = exc

    worker = threading.Thread(target=run, name='aco_planner-compile', daemon=True)
    worker.start()
    waited = 0.0
    while worker.is_alive():
        if stop.requested.wait(SPIN_STEP_S):
            return None
        waited += SPIN_STEP_S
        if notice is not None and waited >= COMPILE_NOTICE_S:
            notice()
            notice = None
    if 'error' in out:
        raise out['error']
    return out['took']


def spin(node, executor, stop):
    """Spin until a stop request, rclpy's shutdown or the node's shutdown transition."""
    while rclpy.ok() and not stop.is_set() and not node.finished.is_set():
        executor.spin_once(timeout_sec=SPIN_STEP_S)
    if node.finished.is_set() and not stop.is_set():
        end = node.get_clock().now().nanoseconds + int(FINAL_SPIN_S * 1e9)
        while rclpy.ok() and not stop.is_set() and node.get_clock().now().nanoseconds < end:
            executor.spin_once(timeout_sec=0.05)


def drain(node, executor):
    """
    Spin until every GetPlan request and action goal in flight has its answer (at a stop).

    The running plan is cancelled already (``node.shutdown_plans``): it ends within an
    iteration, each goal then ends ABORTED ("the node is shutting down") and its result goes
    out.  A plan that does not stop within ``ANSWER_GRACE_S`` (inside a compiled loop) is
    abandoned: the requests and goals waiting on it are answered as shut down.
    """
    t0 = time.monotonic()
    abandoned = False

    def in_flight():
        goals = node.actions.in_flight if node.actions is not None else 0
        return goals + node.plans.jobs_waiting

    try:
        if not in_flight():
            return                                  # nothing to answer: no flush either
        while in_flight() and time.monotonic() - t0 < DRAIN_S:
            if not abandoned and time.monotonic() - t0 > ANSWER_GRACE_S:
                node.plans.abandon_waiting()
                abandoned = True
            executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + FLUSH_S
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    except Exception:  # noqa: BLE001 - the context is gone: nothing more can go out
        pass


def main(args=None) -> int:
    """
    Run the node until SIGINT, SIGTERM, the shutdown transition or shutdown; return 0.

    Every way a signal can end the node exits with code 0 and no traceback: before rclpy is
    up (``ros/entry.py`` abandons the imports), while the loops compile (abandoned at once:
    the process ends without waiting for the compile's thread),
    while the node is being built (it is finished, then destroyed), while it spins or plans
    (the running plan is cancelled), and again during the cleanup (it runs to its end).  Any
    other failure raises (exit code 1, with its traceback).
    """
    stop = StopRequest()
    stop.install()
    limit_malloc_arenas()
    argv = normalise_args(sys.argv if args is None else args)
    node = executor = None
    abandoned = False
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        if not stop.requested.is_set():
            took = compile_loops(                   # before the node joins the graph
                stop, lambda: get_logger(NODE_NAME).info(COMPILE_NOTICE))
            abandoned = took is None
            if not abandoned:
                (get_logger(NODE_NAME).info if took > 1.0 else get_logger(NODE_NAME).debug)(
                    f'planner loops compiled in {took:.2f} s')
        if not stop.requested.is_set():
            node = AcoPlannerNode()
            # plans run on the node's planning thread, so a few executor threads serve the
            # service's admission, parameters, world topics, the lifecycle and the timer
            executor = MultiThreadedExecutor(num_threads=4)
            executor.add_node(node)
            spin(node, executor, stop.requested)
    except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
        pass
    finally:
        if node is not None:
            node.shutdown_plans()                   # cancel: a running plan ends at once
            if executor is not None:
                if rclpy.ok():
                    drain(node, executor)           # every request and goal answered
                executor.shutdown(timeout_sec=1.0)  # no new callbacks
            node.plans.wait_idle(1.0)               # the running ones end (rclpy does not
            node.destroy_node()                     # wait for them), then destroy
        rclpy.try_shutdown()
    if abandoned:
        # the compile's thread is still in numba: no interpreter finalisation under it
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    return 0


if __name__ == '__main__':
    sys.exit(main())
