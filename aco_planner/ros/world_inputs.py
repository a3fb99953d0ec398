"""
The world a node plans on: a world file or the last world message, and its revisions.

:class:`WorldInputs` keeps the world in use as an immutable :class:`WorldSnapshot` (a plan in
progress keeps the one it started with), the last message of each world topic (to convert
again when a parameter that its conversion reads changes), and the lattice difference
between two voxel worlds, which lets the next planner keep the graphs that no changed cell
touches.  It needs no node: a logger and a function returning the current configurations.
"""

from dataclasses import dataclass
import threading
from typing import Callable, Optional, Tuple

import numpy as np

from . import conversions as conv
from .node_config import NodeConfig
from .world_builder import Planners, prepare, WorldBuilder
from ..core import budget
from ..core.params import PlannerConfig
from ..core.planner import Planner
from ..core.world.files import check_regular, load_world
from ..core.world.mapfiles import changed_cells, occupied_cells
from ..core.world.spec import Voxels, world_file_path, WorldError, WorldSpec


@dataclass(frozen=True)
class WorldSnapshot:
    """The world in use: its spec, revision, source (file or a topic) and message stamp."""

    spec: WorldSpec
    revision: int
    source: str
    stamp: str = ''


class WorldInputs:
    """
    The world in use and the inputs it comes from.

    ``configs()`` returns the current ``(PlannerConfig, NodeConfig)``; ``on_world(snapshot)``
    is called after every new world (the node publishes its markers).  World changes come
    from one thread at a time (the node's world callback group); readers take ``snapshot``,
    which is replaced, never changed.
    """

    def __init__(self, logger, configs: Callable[[], Tuple[PlannerConfig, NodeConfig]],
                 on_world: Optional[Callable[[WorldSnapshot], None]] = None,
                 on_refused: Optional[Callable[[str], None]] = None,
                 on_file_failed: Optional[Callable[[str, Optional[str]], None]] = None):
        self.log = logger
        self.configs = configs
        self.on_world = on_world
        self.on_refused = on_refused              # a world refused (its size, its file): why
        self.on_file_failed = on_file_failed      # world_file (its name) could not be loaded
        self.builder = WorldBuilder(logger)       # file loads and planner builds, off the executor
        self._file_token = 0                      # the newest world_file load asked for
        self.lock = threading.Lock()
        self.snapshot: Optional[WorldSnapshot] = None
        self.revision = 0
        self.topic_obstacles = {}                 # source -> obstacle list of that topic
        self.topic_msgs = {}                      # source -> its last message, to convert again
        self.topic_stamps = {}                    # source -> header stamp of its message
        self.marker_obstacles = {}                # (ns, id) -> obstacles
        # each revision's planner, built on the builder's thread
        self.planners = Planners(self.builder, configs, logger, lambda: self.snapshot)

    @property
    def source(self) -> str:
        """Return where the world in use came from (file, occupied_cells, obstacles, map)."""
        s = self.snapshot
        return 'none' if s is None else s.source

    # ------------------------------------------------------------------ worlds
    def load_world_file(self, ncfg: NodeConfig) -> WorldSpec:
        """
        Read ``ncfg.world_file`` (WorldError names the file and field when it is bad).

        Regular files of at most ``max_world_file_mb`` only; a world that would need more
        memory than ``max_memory_mb`` is a WorldError too, so that the world in use stays.
        """
        path = world_file_path(ncfg.world_file)
        cap = int(ncfg.max_world_file_mb) * 2 ** 20
        if path.suffix.lower() in ('.bt', '.ot'):
            # an OctoMap holds cells, not a plan's settings: those come from the parameters
            spec = load_world(path, resolution=ncfg.resolution, robot_radius=ncfg.robot_radius,
                              unknown_is_occupied=ncfg.octomap_unknown_is_occupied,
                              max_bytes=cap)
        else:
            spec = load_world(path, max_bytes=cap)
        if spec.frame_id != ncfg.frame_id:
            raise WorldError(f"{path}: field 'frame_id': the file's frame is not the "
                             f"node's frame_id {ncfg.frame_id!r}")
        try:
            budget.check(spec, self.configs()[0])
        except budget.WorldTooLarge as exc:
            raise WorldError(str(exc)) from None
        return spec

    def check_world_file(self, ncfg: NodeConfig):
        """
        Refuse (WorldError) a ``world_file`` that is not a regular file within the size cap.

        Only ``stat``, in the parameter callback: the file is read and built afterwards, off
        the executor (:meth:`load_file_async`).
        """
        what = 'OctoMap file' if ncfg.world_file.lower().endswith(('.bt', '.ot')) else \
            'world file'
        check_regular(world_file_path(ncfg.world_file), int(ncfg.max_world_file_mb) * 2 ** 20,
                      what)

    def load_file_async(self, ncfg: NodeConfig, previous: Optional[str] = None):
        """
        Load and build ``ncfg.world_file`` on the builder's thread, then use it.

        A file that cannot be used is logged, said on /diagnostics (``on_refused``) and handed
        to ``on_file_failed(name, previous)`` (the node sets ``world_file`` back to
        ``previous``, its value before the change); the world in use stays.  A
        later call supersedes an earlier one still loading.
        """
        with self.lock:
            self._file_token += 1
            token = self._file_token

        def job():
            try:
                spec = self.load_world_file(ncfg)
                planner = prepare(Planner(spec, self.configs()[0]))
            except (WorldError, ValueError) as exc:
                if token == self._file_token:
                    self.log.error(f'world_file {ncfg.world_file!r} not loaded, the world in '
                                   f'use kept: {exc}')
                    self._refused(exc)
                    if self.on_file_failed is not None:
                        self.on_file_failed(ncfg.world_file, previous)
                return
            if token == self._file_token:
                self.set_world(spec, 'file', planner=planner)
        self.builder.submit(job)

    @property
    def loading(self) -> bool:
        """Return whether a world file or a planner is being built."""
        return self.builder.busy

    def _refused(self, exc):
        if self.on_refused is not None:
            self.on_refused(str(exc))

    def set_world(self, spec: WorldSpec, source: str, stamp: str = '', changed=None,
                  planner: Optional[Planner] = None):
        """
        Use ``spec`` from ``source``; a file world's planner is built at once (or given).

        A topic world's planner is built on the builder's thread, starting now.

        A world that would need more memory than ``max_memory_mb`` is refused before anything
        is built (:func:`~aco_planner.core.budget.check`): the old world stays, the reason is
        logged and returned as the ``WorldTooLarge``.
        """
        pcfg, _ = self.configs()
        try:
            budget.check(spec, pcfg)
        except budget.WorldTooLarge as exc:
            self.log.error(f'world from {source} refused, the previous one kept: {exc}')
            self._refused(exc)
            return exc
        if source == 'file' and planner is None:
            # loaded once: build the collision world and Allowed sets now, not on the first
            # request (topic worlds are built on the builder's thread)
            try:
                planner = prepare(Planner(spec, pcfg))
            except ValueError as exc:
                self.log.error(f'world from {spec.source} unusable: {exc}')
        with self.lock:
            self.revision += 1
            snapshot = WorldSnapshot(spec, self.revision, source, stamp)
            # cells that differ from the previous world: its planner's unaffected graphs are
            # taken over by the next one
            self.planners.new_world(snapshot, changed, planner)
            self.snapshot = snapshot
        self.log.info(f'world revision {snapshot.revision} from {source}: '
                      f'{len(spec.obstacles)} obstacle entries')
        if planner is None:
            self.planners.schedule(snapshot)
        if self.on_world is not None:
            self.on_world(snapshot)
        return snapshot

    def replace_world(self, spec: Optional[WorldSpec]):
        """Use the file world ``spec``, or no world (None): plans answer 'no world'."""
        if spec is not None:
            return self.set_world(spec, 'file')
        with self.lock:
            self.revision += 1
            self.snapshot = None
            self.planners.forget()
            self._file_token += 1                # a file still loading is not used
        self.log.info(f'world revision {self.revision}: no world until a world topic '
                      'delivers one')
        return None

    def clear(self):
        """Drop the world, the topics' last messages and the planner (a node's cleanup)."""
        self.topic_obstacles.clear()
        self.topic_msgs.clear()
        self.topic_stamps.clear()
        self.marker_obstacles = {}
        self.replace_world(None)

    def drop_planner(self):
        """Forget the planner built for the world in use (it is built again on the next plan)."""
        self.planners.drop()

    def planner_for(self, snapshot: WorldSnapshot, timeout: Optional[float] = None,
                    should_stop: Optional[Callable[[], bool]] = None) -> Planner:
        """Return the planner of ``snapshot`` (:meth:`Planners.get`: waits at most ``timeout``)."""
        return self.planners.get(snapshot, timeout, should_stop)

    # ------------------------------------------------------------------ topics
    def topic_spec(self, obstacles, ncfg: NodeConfig) -> WorldSpec:
        """Return the world of a topic's obstacles in the node's volume and settings."""
        return WorldSpec(bounds_min=ncfg.bounds_min, bounds_max=ncfg.bounds_max,
                         resolution=ncfg.resolution, robot_radius=ncfg.robot_radius,
                         frame_id=ncfg.frame_id, obstacles=tuple(obstacles), source='topics')

    def rebuild_topic_world(self, source, stamp=None, changed=None):
        """Build the world of ``source`` from its obstacles with the current settings."""
        if stamp is not None:
            self.topic_stamps[source] = stamp
        _, ncfg = self.configs()
        return self.set_world(self.topic_spec(self.topic_obstacles.get(source, []), ncfg),
                              source, self.topic_stamps.get(source, ''), changed)

    def cloud_obstacles(self, msg, ncfg: NodeConfig):
        """Convert an occupied_cells cloud with the settings ``ncfg`` (ConversionError)."""
        if msg.header.frame_id != ncfg.frame_id:
            raise conv.FrameError(f'frame {msg.header.frame_id!r} is not {ncfg.frame_id!r}')
        pts = conv.cloud_to_points(msg, ncfg.max_points_per_cloud)
        size = ncfg.cell_size or ncfg.resolution
        try:
            pts, pruned = occupied_cells(pts, size, ncfg.cloud_cells, ncfg.max_points_per_cloud)
        except ValueError as exc:
            raise conv.ConversionError(f'cloud_cells {ncfg.cloud_cells}: {exc}') from None
        if pruned:
            self.log.debug(f'occupied_cells: {pruned} pruned OctoMap leaves expanded to their '
                           'cells')
        lo = np.asarray(ncfg.bounds_min) - size - ncfg.robot_radius
        hi = np.asarray(ncfg.bounds_max) + size + ncfg.robot_radius
        inside = np.all((pts >= lo) & (pts <= hi), axis=1)
        if not inside.all():
            self.log.info(f'occupied_cells: {int((~inside).sum())} points outside the planning '
                          'volume ignored')
        return [Voxels(centers=pts[inside], size=float(size))] if inside.any() else []

    @staticmethod
    def map_obstacles(msg, ncfg: NodeConfig):
        """Convert a map with the settings ``ncfg`` (ConversionError)."""
        return conv.grid_to_obstacles(msg, ncfg.frame_id, ncfg.map_height,
                                      ncfg.map_occupied_threshold, ncfg.map_unknown_is_occupied,
                                      ncfg.max_map_cells, ncfg.max_markers_per_array)

    def take_topic_world(self, source, msg, obstacles, stamp):
        """Use a converted world message, unless it equals the world in use."""
        previous = self.topic_obstacles.get(source)
        self.topic_msgs[source] = msg
        if self.source == source and previous == obstacles:
            self.log.debug(f'{source}: the same world again, unchanged')
            return
        self.topic_obstacles[source] = obstacles
        changed = changed_cells(previous, obstacles) if self.source == source else None
        self.rebuild_topic_world(source, stamp, changed)

    def _drop(self, topic, why):
        self.log.warning(f'{topic}: message dropped, world unchanged (revision '
                         f'{0 if self.snapshot is None else self.snapshot.revision}): {why}')

    def _take(self, topic, convert, msg):
        """Convert a world message with ``convert``, take it, or drop it with the reason."""
        try:
            obstacles = convert(msg, self.configs()[1])
        except conv.ConversionError as exc:
            return self._drop(topic, exc)
        self.take_topic_world(topic, msg, obstacles, _stamp(msg.header.stamp))

    def take_cloud(self, msg):
        """Take an occupied_cells cloud, or drop it with the reason (ConversionError)."""
        return self._take('occupied_cells', self.cloud_obstacles, msg)

    def take_map(self, msg):
        """Take an OccupancyGrid, or drop it with the reason."""
        return self._take('map', self.map_obstacles, msg)

    def take_marker_array(self, msg):
        """Take an obstacles MarkerArray, or drop it with the reason."""
        n = self.configs()[1]
        try:
            ops = conv.markers_to_operations(msg, n.frame_id, n.max_markers_per_array,
                                             n.max_points_per_cloud)
        except conv.ConversionError as exc:
            return self._drop('obstacles', exc)
        self.take_markers(msg, ops, _stamp(msg.markers[0].header.stamp) if msg.markers else '')

    def take_markers(self, msg, ops, stamp):
        """Apply a MarkerArray's operations (ADD, DELETE, DELETEALL) to the marker world."""
        state = dict(self.marker_obstacles)
        for op in ops:
            if op[0] == 'deleteall':
                state.clear()
            elif op[0] == 'delete':
                if state.pop(op[1], None) is None:
                    self.log.debug(f'obstacles: DELETE of unknown marker {op[1]}')
            else:
                state[op[1]] = op[2]
        if state == self.marker_obstacles and (self.source == 'obstacles' or not state):
            # empty, or deletes of markers that do not exist, or the same markers again
            self.log.debug('obstacles: no change, world unchanged')
            return
        self.marker_obstacles = state
        self.topic_msgs['obstacles'] = msg
        self.topic_obstacles['obstacles'] = [o for obs in state.values() for o in obs]
        self.rebuild_topic_world('obstacles', stamp)


def _stamp(t) -> str:
    return f'{t.sec}.{t.nanosec:09d}'
