"""
The node's process: rclpy up, the node spun, and a clean exit on every signal.

:func:`main` runs :class:`~aco_planner.ros.node.AcoPlannerNode` until SIGINT, SIGTERM, the
lifecycle ``shutdown`` transition or rclpy's shutdown, and exits with code 0 in each case.
"""

import ctypes
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

from .node import AcoPlannerNode

# after the shutdown transition, the executor runs this long more so that its answer goes out
FINAL_SPIN_S = 0.3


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


def spin(node, executor):
    """Spin until rclpy shuts down or the node has gone through its shutdown transition."""
    while rclpy.ok() and not node.finished.is_set():
        executor.spin_once(timeout_sec=0.2)
    if node.finished.is_set():
        end = node.get_clock().now().nanoseconds + int(FINAL_SPIN_S * 1e9)
        while rclpy.ok() and node.get_clock().now().nanoseconds < end:
            executor.spin_once(timeout_sec=0.05)


def main(args=None) -> int:
    """
    Run the node until SIGINT, SIGTERM, the shutdown transition or shutdown; return 0.

    Every way a signal can end the node exits with code 0 and no traceback: before rclpy is
    up (the start is abandoned), while the node is being built (rclpy's handler shuts the
    context down under the constructor, whose error is then the signal's doing, not a
    fault), while it spins (``ExternalShutdownException`` or ``KeyboardInterrupt``), and a
    second signal during the cleanup (a terminal's Ctrl-C reaches the whole process group,
    then ``ros2 launch`` sends its own): the cleanup ignores further SIGINT and SIGTERM.
    Any other failure raises (exit code 1, with its traceback).
    """
    if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, _stop_starting)   # run directly, not via ros/entry.py
    limit_malloc_arenas()
    argv = normalise_args(sys.argv if args is None else args)
    node = executor = None
    try:
        rclpy.init(args=argv)
        node = AcoPlannerNode()
        # plans run on the node's planning thread, so a few executor threads serve the
        # service's admission, parameters, world topics, the lifecycle and the timer
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        spin(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
        pass
    except Exception:  # noqa: BLE001 - re-raised unless a signal caused it
        if rclpy.ok():
            raise
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):     # the cleanup runs to its end
            signal.signal(sig, signal.SIG_IGN)
        if node is not None:
            node.shutdown_plans()                   # cancel: a running plan ends at once
            if executor is not None:
                executor.shutdown(timeout_sec=2.0)  # no new callbacks
            node.plans.wait_idle(3.0)               # the running ones end (rclpy does not
            node.destroy_node()                     # wait for them), then destroy
        rclpy.try_shutdown()
    return 0


def _stop_starting(signum, frame):
    """Abandon the start: exit 0, and let no further signal interrupt the way out."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    raise SystemExit(0)


if __name__ == '__main__':
    sys.exit(main())
