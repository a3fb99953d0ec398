"""
The executable ``aco_planner_node``: signals are handled before anything heavy is imported.

Importing the node (numba, FCL, the message packages) and compiling its loops take seconds.
A SIGINT or SIGTERM in that time (a Ctrl-C, ``docker stop``, launch's escalation) would end
the process with a traceback or by the signal itself; here it ends the start cleanly with
exit code 0.  Once rclpy is initialised its own handlers take over, and
:func:`aco_planner.ros.main.main` turns every later signal into a clean shutdown.

Once that has run (the node destroyed, rclpy shut down), the process ends with
``os._exit``, its output flushed: the interpreter's finalisation, which resets the signal
handlers and then tears down what is left of the middleware's objects, is skipped.  A run
of the suite saw a node that had shut down on a doubled SIGINT still alive 30 s later, and
then ended by the next SIGINT (its handler already reset): a hang in that finalisation.
"""

import os
import signal
import sys


def _stop_starting(signum, frame):
    """Abandon the start: exit 0, and let no further signal interrupt the way out."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    raise SystemExit(0)


def main(args=None) -> int:
    """Run the node; a signal before it is up ends the start with exit code 0."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stop_starting)
    try:
        from .main import main as node_main
    except SystemExit:
        return 0
    code = node_main(args)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == '__main__':
    sys.exit(main())
