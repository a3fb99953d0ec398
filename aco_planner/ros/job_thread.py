"""
One daemon thread that runs the callables put into it, in order, one at a time.

The node's three workers are such threads: the planning thread (every plan), the world
builder (world files and planners) and the publisher thread (what follows an answer).  A
daemon is never joined at the interpreter's exit, so a job that does not end (a plan inside a
compiled loop) never holds the process; a job that fails is logged, never raised.
"""

import queue
import threading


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
