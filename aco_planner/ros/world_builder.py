"""
Building worlds off the executor: one daemon thread that loads world files and builds planners.

A world file changed at run time, or a topic world's collision world and Allowed sets, can
take seconds to build (a 100 MB ``.3dmap``, a million-point cloud).  :class:`WorldBuilder`
runs such jobs one at a time in its own thread, so that the executor keeps answering the
parameter services, GetPlan, cancels and ``/diagnostics`` meanwhile.  :class:`Planners`
keeps each world revision's planner, built there; a plan that needs a world still being built
waits for it at most its ``max_planning_time`` (:meth:`Planners.get`).  The thread is a
daemon: a build still running when the process ends is abandoned, never joined, so a
shutdown never waits for it.
"""

from dataclasses import dataclass
import threading
import time
from typing import Callable, Optional

import numpy as np

from .job_thread import JobThread
from ..core.planner import Planner
from ..core.warmup import warm_for


def prepare(planner: Planner) -> Planner:
    """
    Make ``planner`` ready for its first plan on the builder's thread; return it.

    A large map's loops compiled (:func:`~aco_planner.core.warmup.warm_for`: tens of
    seconds the first time after an install, which a plan would otherwise spend inside its
    time limit, holding the interpreter) and the k-d trees of the clearance report built (a
    second on a million voxels, which the first answer's report would take).
    """
    warm_for(planner)
    planner.clearance.report.prepare()
    return planner


class WorldBuilder(JobThread):
    """The builder's daemon thread: world files and planners, one job at a time."""

    def __init__(self, log):
        super().__init__('aco_world', log, 'world build')

    def submit(self, job):
        """Run ``job()`` on the builder's thread after the jobs before it."""
        self.put(job)


@dataclass(frozen=True)
class WorldDelta:
    """The cells in which revision ``revision`` differs from the world of ``previous``."""

    revision: int
    previous: Planner
    changed: np.ndarray
    cell: float


@dataclass(frozen=True)
class CachedPlanner:
    """The planner built for one world revision."""

    revision: int
    planner: Planner


class WorldNotReady(Exception):
    """The planner of a world is still being built (or the wait for it was stopped)."""


class WorldSuperseded(Exception):
    """A newer world came before this one's planner was built: plan on the newer one."""


class _Build:
    """The build of one revision's planner: done, and its planner or its error."""

    def __init__(self):
        self.done = threading.Event()
        self.planner = None
        self.error = None


class Planners:
    """
    The planner of each world revision, built on a :class:`WorldBuilder`'s thread.

    ``configs()`` returns the current ``(PlannerConfig, NodeConfig)``, ``current()`` the
    world snapshot in use (a build of an older one is skipped).  The newest planner is kept
    (one at a time), with the cells in which the next world differs from its world, so that
    the next planner takes over the graphs that no changed cell touches.
    """

    def __init__(self, builder: WorldBuilder, configs, log, current):
        self.builder = builder
        self.configs = configs
        self.log = log
        self.current = current
        self._lock = threading.Lock()
        self._planner: Optional[CachedPlanner] = None
        self._delta: Optional[WorldDelta] = None
        self._builds = {}                          # revision -> _Build of its planner

    def new_world(self, snapshot, changed=None, planner: Optional[Planner] = None):
        """
        Take note of a new world: its planner when built already, its changed cells.

        ``changed`` (N, 3): the centres of the cells that differ from the previous world (a
        voxel world of the same lattice), or None.
        """
        with self._lock:
            previous = self._planner
            self._delta = (None if changed is None or previous is None else
                           WorldDelta(snapshot.revision, previous.planner, changed,
                                      snapshot.spec.obstacles[0].size))
            if planner is not None:
                self._planner = CachedPlanner(snapshot.revision, planner)
            # builds of older worlds nobody waits for any more
            self._builds = {r: b for r, b in self._builds.items() if not b.done.is_set()}

    def forget(self):
        """Forget the planner and the changed cells (no world is in use)."""
        with self._lock:
            self._planner = None
            self._delta = None

    def drop(self):
        """Forget the planner and the builds (built again on the next plan)."""
        with self._lock:
            self._planner = None
            self._builds = {}

    def schedule(self, snapshot) -> _Build:
        """Return the build of ``snapshot``'s planner, submitted to the builder if new."""
        with self._lock:
            build = self._builds.get(snapshot.revision)
            if build is not None:
                return build
            build = self._builds[snapshot.revision] = _Build()

        def job():
            try:
                current = self.current()
                if current is not None and current.revision > snapshot.revision:
                    build.error = WorldSuperseded(f'world revision {snapshot.revision} was '
                                                  f'replaced by {current.revision}')
                    return
                build.planner = self._build(snapshot)
            except Exception as exc:  # noqa: BLE001 - handed to the plan that waits
                build.error = exc
            finally:
                build.done.set()
        self.builder.submit(job)
        return build

    def _build(self, snapshot) -> Planner:
        """Build ``snapshot``'s planner, keeping the previous one's unaffected graphs."""
        with self._lock:
            delta = self._delta
        pcfg, _ = self.configs()
        planner = Planner(snapshot.spec, pcfg, precompute=False)
        prepare(planner)
        if delta is not None and delta.revision == snapshot.revision:
            kept = planner.adopt(delta.previous, delta.changed, cell=delta.cell)
            self.log.debug(f'world revision {snapshot.revision}: {len(delta.changed)} cells '
                           f'changed, {kept} cached graph(s) kept')
        with self._lock:
            if self._planner is None or self._planner.revision < snapshot.revision:
                self._planner = CachedPlanner(snapshot.revision, planner)
        return planner

    def get(self, snapshot, timeout: Optional[float] = None,
            should_stop: Optional[Callable[[], bool]] = None) -> Planner:
        """
        Return the planner of ``snapshot``, built on the builder's thread.

        Waits for the build at most ``timeout`` seconds (None: until it is done) and while
        ``should_stop()`` is false; otherwise raises :class:`WorldNotReady` (the build goes on,
        and the next plan uses it).  :class:`WorldSuperseded` when a newer world came first;
        ValueError when the world cannot be used.
        """
        with self._lock:
            cached = self._planner
        if cached is not None and cached.revision == snapshot.revision:
            return cached.planner
        build = self.schedule(snapshot)
        t0 = time.monotonic()
        while not build.done.wait(0.02):
            waited = time.monotonic() - t0
            if should_stop is not None and should_stop():
                raise WorldNotReady(f'stopped while world revision {snapshot.revision} was '
                                    'being built')
            if timeout is not None and waited >= timeout:
                raise WorldNotReady(
                    f'world revision {snapshot.revision} from {snapshot.source} is still being '
                    f'built after {waited:.2f} s (max_planning_time); it is used as soon as '
                    'it is built: plan again')
        if build.error is not None:
            raise build.error
        return build.planner
