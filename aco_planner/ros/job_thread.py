"""
One daemon thread that runs the callables put into it, in order, one at a time.

:class:`PlanningThread` is the planning thread's kind: a coroutine awaits a job's outcome
without holding an executor thread, and a shutdown can settle every job still waiting.

The node's three workers are such threads: the planning thread (every plan), the world
builder (world files and planners) and the publisher thread (what follows an answer).  A
daemon is never joined at the interpreter's exit, so a job that does not end (a plan inside a
compiled loop) never holds the process; a job that fails is logged, never raised.
"""

import queue
import threading
from typing import Callable

from rclpy.task import Future


class Counts:
    """Thread-safe counts by name (what a node has dealt with)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._counts = {}

    def add(self, name: str):
        """Count one more ``name``."""
        with self._lock:
            self._counts[name] = self._counts.get(name, 0) + 1

    def get(self, name: str) -> int:
        """Return how many ``name`` were counted."""
        with self._lock:
            return self._counts.get(name, 0)


class ReplanTimer:
    """
    A node's replanning timer, made and destroyed with the lifecycle.

    ``start`` makes it with the period ``period()`` returns (none for 0), ``stop`` destroys
    it; ``callback`` runs in the callback group ``group``.
    """

    def __init__(self, node, period: Callable[[], float], callback, group):
        self._node, self._period, self._callback, self._group = node, period, callback, group
        self._timer = None

    def start(self):
        """(Re)make the timer with the current period."""
        self.stop()
        if self._period() > 0:
            self._timer = self._node.create_timer(self._period(), self._callback,
                                                  callback_group=self._group)

    def stop(self):
        """Destroy the timer, if there is one."""
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None


class JobThread:
    """Runs ``put`` callables on a daemon thread named ``name``; ``busy`` while one runs."""

    def __init__(self, name: str, log, what: str = 'job'):
        self.log = log
        self.what = what
        self._jobs = queue.Queue()
        self._running = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    @property
    def busy(self) -> bool:
        """Return whether a job runs or waits."""
        return self._running.is_set() or not self._jobs.empty()

    def put(self, job):
        """Run ``job()`` after the jobs before it (dropped once closed)."""
        if not self._closed:
            self._jobs.put(job)

    def flush(self, timeout=5.0) -> bool:
        """Wait until the jobs put so far have run; return whether they did in time."""
        done = threading.Event()
        self._jobs.put(_Marker(done.set))
        return done.wait(timeout)

    def close(self, timeout=None):
        """Take no more jobs, end the thread after the queued ones; join at most ``timeout``."""
        self._closed = True
        self._jobs.put(None)
        if timeout is not None:
            self._thread.join(timeout)

    def skip(self, job) -> bool:
        """Return whether to drop ``job`` instead of running it (subclasses decide)."""
        return False

    def failed(self, exc):
        """Log a job's exception."""
        self.log.error(f'{self.what} failed: {type(exc).__name__}: {exc}')

    def _loop(self):
        while True:
            job = self._jobs.get()
            if job is None:
                return
            if not isinstance(job, _Marker) and self.skip(job):
                continue
            self._running.set()
            try:
                job()
            except Exception as exc:  # noqa: BLE001 - a job never ends the thread
                self.failed(exc)
            finally:
                self._running.clear()


class _Marker:
    """A flush's marker: always run, never skipped."""

    def __init__(self, fn):
        self.fn = fn

    def __call__(self):
        self.fn()


class PlanningThread(JobThread):
    """
    The planning thread: jobs under one plan lock, their outcomes awaited by coroutines.

    ``wake`` (a guard condition of the executor) is triggered when an outcome is ready;
    ``cancel`` is the node's shutdown flag (no job is taken once it is set).
    """

    def __init__(self, log, wake, cancel: threading.Event):
        super().__init__('aco_plan', log, 'plan')
        self.lock = threading.Lock()               # one plan at a time
        self.cancel = cancel
        self._wake = wake
        self._waiting = set()                      # futures of jobs not answered yet
        self._waiting_lock = threading.Lock()
        self._tickets = {}                         # ticket -> [future, started] of a job

    async def run(self, job, ticket=None):
        """
        Return ``job()`` run on this thread under the plan lock.

        The coroutine holds no executor thread while it waits.  An exception of ``job`` is
        raised here; a shutdown before its turn, or one that abandons it (:meth:`abandon`),
        raises :class:`RuntimeError`.  A job with a ``ticket`` (a hashable) can be answered
        before its turn (:meth:`answer_before_turn`); it is then never run.
        """
        if self.cancel.is_set():
            raise RuntimeError('shutting down')
        done = Future()
        entry = [done, False]                      # (its future, whether it started)
        with self._waiting_lock:
            self._waiting.add(done)
            if ticket is not None:
                self._tickets[ticket] = entry
        self.put(lambda: self._run(job, entry, ticket))
        value, exc = await done
        if exc is not None:
            raise exc
        return value

    def _settle(self, done, value, exc):
        """Give ``done`` its outcome once (a job abandoned at shutdown is settled already)."""
        with self._waiting_lock:
            if done not in self._waiting:
                return
            self._waiting.discard(done)
            done.set_result((value, exc))
        self._wake.trigger()

    def _run(self, job, entry, ticket=None):
        """Run ``job`` under the plan lock unless it was answered already; settle its future."""
        done = entry[0]
        try:
            with self.lock:
                with self._waiting_lock:
                    self._tickets.pop(ticket, None)
                    if done not in self._waiting:  # answered before its turn, or abandoned
                        return
                    entry[1] = True
                value = job()
            self._settle(done, value, None)
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting coroutine
            self._settle(done, None, exc)

    def answer_before_turn(self, ticket, value) -> bool:
        """
        Answer the job of ``ticket`` with ``value`` if it has not started; return whether.

        A cancelled goal waiting behind a long plan ends now, not when its turn comes; its
        job is then skipped.
        """
        with self._waiting_lock:
            entry = self._tickets.pop(ticket, None)
            if entry is None or entry[1] or entry[0] not in self._waiting:
                return False
            self._waiting.discard(entry[0])
            entry[0].set_result((value, None))
        self._wake.trigger()
        return True

    def abandon(self) -> int:
        """
        Settle every job not answered yet with a shutdown error; return how many.

        The last step of a shutdown whose running plan did not stop in time (a plan cannot be
        interrupted inside a compiled loop): its waiting callbacks answer, the goals abort.
        """
        with self._waiting_lock:
            waiting, self._waiting = list(self._waiting), set()
        for done in waiting:
            done.set_result((None, RuntimeError('shutting down')))
        if waiting:
            self._wake.trigger()
        return len(waiting)

    @property
    def waiting(self) -> int:
        """Return the jobs taken and not answered yet."""
        with self._waiting_lock:
            return len(self._waiting)
