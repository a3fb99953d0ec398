"""
Building worlds off the executor: one daemon thread that loads world files and builds planners.

A world file changed at run time, or a topic world's collision world and Allowed sets, can
take seconds to build (a 100 MB ``.3dmap``, a million-point cloud).  :class:`WorldBuilder`
runs such jobs one at a time in its own thread, so that the executor keeps answering the
parameter services, GetPlan, cancels and ``/diagnostics`` meanwhile; a plan that needs a world
still being built waits for it at most its ``max_planning_time``
(:meth:`~aco_planner.ros.world_inputs.WorldInputs.planner_for`).  The thread is a daemon: a
build still running when the process ends is abandoned, never joined, so a shutdown never
waits for it.
"""

import queue
import threading


class WorldBuilder:
    """Runs world jobs in order on one daemon thread; ``busy`` while one runs."""

    def __init__(self, log):
        self.log = log
        self._jobs = queue.Queue()
        self._running = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name='aco_world', daemon=True)
        self._thread.start()

    @property
    def busy(self) -> bool:
        """Return whether a job runs or waits."""
        return self._running.is_set() or not self._jobs.empty()

    def submit(self, job):
        """Run ``job()`` on the builder's thread after the jobs before it (dropped once closed)."""
        if not self._closed:
            self._jobs.put(job)

    def close(self):
        """Take no more jobs; the running one is abandoned (the thread is a daemon)."""
        self._closed = True
        self._jobs.put(None)

    def _run(self):
        while True:
            job = self._jobs.get()
            if job is None:
                return
            self._running.set()
            try:
                job()
            except Exception as exc:  # noqa: BLE001 - a world job never ends the thread
                self.log.error(f'world build failed: {type(exc).__name__}: {exc}')
            finally:
                self._running.clear()
