"""
The rclpy node ``aco_planner``: world inputs in, GetPlan and timer replanning, Path out.

It converts messages (:mod:`aco_planner.ros.conversions`) and delegates to the core
(:class:`aco_planner.core.planner.Planner`).  Parameters are declared by looping over the one
schema (:mod:`aco_planner.core.params`).

Threads: world topics and parameter changes run in one mutually exclusive callback group;
GetPlan requests in a reentrant group, planning one at a time under a lock (up to
``max_queue`` more wait their turn, further ones are refused); the replanning timer in its own
group skips a tick while a plan runs.  A world message only swaps in a new, immutable world
snapshot; the plan in progress keeps the one it started with.
"""

from concurrent.futures import ThreadPoolExecutor
import ctypes
from dataclasses import fields
import math
import queue
import signal
import sys
import threading
from typing import Optional
import warnings

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Quaternion
from nav_msgs.msg import OccupancyGrid, Path
from nav_msgs.srv import GetPlan
import numpy as np
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import MarkerArray

from . import conversions as conv
from ..core.collision import TerrainField
from ..core.mapfiles import occupied_cells
from ..core.params import NodeConfig, PlannerConfig, PRESETS, schema
from ..core.planner import Planner, warm_up
from ..core.result import PlanStatus
from ..core.world import Terrain, Voxels, world_file_path, WorldError, WorldSpec
from ..core.worldfiles import load_world

NODE_NAME = 'aco_planner'

# Nav2 ComputePathToPose error codes
ERROR_CODES = {'NONE': 0, 'UNKNOWN': 300, 'TF_ERROR': 302, 'START_OUTSIDE_MAP': 303,
               'GOAL_OUTSIDE_MAP': 304, 'START_OCCUPIED': 305, 'GOAL_OCCUPIED': 306,
               'TIMEOUT': 307, 'NO_VALID_PATH': 308,
               # aco_planner's own: the graph would exceed max_grid_points; its value is
               # Nav2's UNKNOWN, which is what a client that knows only Nav2's codes sees
               'TOO_LARGE': 300}
_STATUS_CODE = {PlanStatus.EXACT: 'NONE', PlanStatus.TIMEOUT: 'TIMEOUT',
                PlanStatus.INVALID_START: 'START_OUTSIDE_MAP',
                PlanStatus.INVALID_GOAL: 'GOAL_OUTSIDE_MAP',
                PlanStatus.START_OCCUPIED: 'START_OCCUPIED',
                PlanStatus.GOAL_OCCUPIED: 'GOAL_OCCUPIED',
                PlanStatus.NO_VALID_PATH: 'NO_VALID_PATH',
                PlanStatus.TOO_LARGE: 'TOO_LARGE'}
# parameters whose change rebuilds the world from its source
_WORLD_PARAMS = {'frame_id', 'world_file', 'bounds_min', 'bounds_max', 'resolution',
                 'robot_radius', 'cell_size', 'cloud_cells', 'map_height',
                 'map_occupied_threshold', 'map_unknown_is_occupied', 'max_grid_points',
                 'octomap_unknown_is_occupied'}
# the parameters that each conversion reads (a change converts the last message again)
_CLOUD_PARAMS = {'cell_size', 'cloud_cells', 'resolution', 'bounds_min', 'bounds_max',
                 'robot_radius'}
_MAP_PARAMS = {'map_height', 'map_occupied_threshold', 'map_unknown_is_occupied'}
_SPEC_PARAMS = {'bounds_min', 'bounds_max', 'resolution', 'robot_radius'}  # every topic world
_OCTOMAP_PARAMS = {'resolution', 'robot_radius', 'octomap_unknown_is_occupied'}


def _descriptor(name, default, description, meta):
    d = ParameterDescriptor(name=name, description=description, dynamic_typing=True)
    lo, hi = meta.get('lo'), meta.get('hi')
    if meta.get('choices'):
        d.additional_constraints = f'one of {list(meta["choices"])}'
    elif lo is not None or hi is not None:
        d.additional_constraints = (f'{"(" if meta.get("lo_open") else "["}'
                                    f'{lo if lo is not None else "-inf"}, '
                                    f'{hi if hi is not None else "inf"}'
                                    f'{")" if meta.get("hi_open") else "]"}')
        if lo is not None and hi is not None and not isinstance(default, bool):
            if isinstance(default, int):
                d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                             to_value=float(hi), step=0.0)]
    return d


def _ros_value(default):
    return list(default) if isinstance(default, tuple) else default


def _coerce(default, value):
    """Map a ROS parameter value onto the schema's type (an int is taken for a double)."""
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, tuple) and isinstance(value, (list, tuple, np.ndarray)):
        return tuple(float(v) if isinstance(v, (int, float)) and not isinstance(v, bool)
                     else v for v in value)
    return value


def _stamp(t) -> str:
    return f'{t.sec}.{t.nanosec:09d}'


def _changed_cells(before, after):
    """Return the centres of the cells in one of two voxel worlds but not both, or None."""
    if not before or not after or len(before) != 1 or len(after) != 1:
        return None
    a, b = before[0], after[0]
    if a.size != b.size or not len(a.centers) or not len(b.centers):
        return None
    size = a.size
    # the lattice of the first world (centres at phase + k size: an OctoMap's are half-offset)
    phase = a.centers[0] - size * np.round(a.centers[0] / size)
    ka, kb = _lattice_keys(a.centers, phase, size), _lattice_keys(b.centers, phase, size)
    if ka is None or kb is None:
        return None
    # each cell as one integer (its index in the box of both worlds): a sort, not a row compare
    lo = np.minimum(ka.min(axis=0), kb.min(axis=0))
    dims = np.maximum(ka.max(axis=0), kb.max(axis=0)) - lo + 1
    if float(np.prod(dims.astype(float))) >= 2.0 ** 62:
        return None
    ia = np.ravel_multi_index(tuple((ka - lo).T), tuple(dims))
    ib = np.ravel_multi_index(tuple((kb - lo).T), tuple(dims))
    total = int(np.prod(dims))
    if total <= 64 * (len(ia) + len(ib)) + 1_000_000:      # a bitmap of the box: no sort
        marks = np.zeros(total, dtype=np.uint8)
        marks[ia] = 1
        marks[ib] |= 2
        diff = np.flatnonzero((marks == 1) | (marks == 2))
    else:
        diff = np.setxor1d(ia, ib)
    k = np.stack(np.unravel_index(diff, tuple(dims)), axis=1) + lo
    return k * size + phase


def _lattice_keys(centers, phase, size):
    """Return the lattice indices of cell centres at phase + k size, or None if off it."""
    q = (np.asarray(centers, dtype=float) - phase) / size
    k = np.rint(q)
    if np.max(np.abs(q - k)) > 1e-3:
        return None
    return k.astype(np.int64)


def _xyz(p) -> str:
    return ','.join(repr(float(v)) for v in p)


def _guarded(callback):
    """
    Log and count any exception at a callback's edge: input never takes the node down.

    Every call is counted in ``handled[callback name]`` once it returns, taken or dropped,
    so that a caller can wait for a message to have been dealt with.
    """
    def wrapper(self, *args):
        try:
            return callback(self, *args)
        except Exception as exc:  # noqa: BLE001
            self.internal_errors += 1
            self.get_logger().error(f'{callback.__name__}: {type(exc).__name__}: {exc} '
                                    '(message dropped)')
            return None
        finally:
            self._count(callback.__name__)
    wrapper.__name__ = callback.__name__
    wrapper.__doc__ = callback.__doc__
    return wrapper


# Fast DDS drops an answer when the client's response reader has not matched the server's
# writer within 100 ms (``failed to send response (timeout)``, a RuntimeWarning from rclpy),
# which happens when a client calls right after discovering the service on a busy machine.
# Nothing is written in that case, so sending again is safe.  ``catch_warnings`` swaps
# process-wide state, hence one lock around every send.
RESPONSE_ATTEMPTS = 20
_SEND_LOCK = threading.Lock()


def retrying_send(send, logger, attempts=RESPONSE_ATTEMPTS, sent=None, closing=None):
    """
    Wrap ``Service.send_response`` so that an answer dropped on a timeout is sent again.

    ``sent(response)``, when given, is called once the answer is out (or given up); while
    ``closing()`` is true (the node shuts down) an answer that cannot be sent is dropped
    quietly.
    """
    def send_response(response, header):
        try:
            _send(response, header)
        except Exception:  # noqa: BLE001 - re-raised unless the node is shutting down
            if closing is None or not closing():
                raise
        finally:
            if sent is not None:
                sent(response)

    def _send(response, header):
        for attempt in range(1, attempts + 1):
            with _SEND_LOCK, warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter('always')
                send(response, header)
            dropped = [w for w in caught if issubclass(w.category, RuntimeWarning)
                       and 'failed to send response' in str(w.message)]
            for w in caught:
                if w not in dropped:
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            if not dropped:
                if attempt > 1:
                    logger.info(f'answer sent on attempt {attempt} (the client had not '
                                'matched yet)')
                return
        logger.error(f'answer dropped after {attempts} attempts: {dropped[-1].message}')
    return send_response


class AcoPlannerNode(Node):
    """ROS 2 node planning collision-free 3D paths with the fuzzy ACO."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._names = {}
        for cls in (PlannerConfig, NodeConfig):
            for name, default, description, meta in schema(cls):
                desc = _descriptor(name, default, description, meta)
                try:
                    self.declare_parameter(name, _ros_value(default), desc)
                except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
                    # a bad value from the command line or a parameters file: keep the default
                    self.get_logger().error(f'parameter {name}: {exc}; using the default '
                                            f'{_ros_value(default)!r}')
                    self.declare_parameter(name, _ros_value(default), desc, ignore_override=True)
                self._names[name] = (cls, default)
        self.planner_cfg, self.node_cfg = self._initial_configs()

        self._state_lock = threading.Lock()       # world snapshot, goal, start, markers
        self._plan_lock = threading.Lock()        # one plan at a time
        self._planning = ThreadPoolExecutor(max_workers=1, thread_name_prefix='aco_plan')
        self._queue_cond = threading.Condition()
        self._pending = 0
        self._world = None                        # (WorldSpec, revision, source)
        self._revision = 0
        self._topic_obstacles = {}                # source -> obstacle list of that topic
        self._topic_msgs = {}                     # source -> its last message, to convert again
        self._topic_stamps = {}                   # source -> header stamp of its message
        self.internal_errors = 0                  # exceptions caught at a callback's edge
        self.handled = {}                         # callback name -> calls that returned
        self._handled_lock = threading.Lock()
        self._cancel = threading.Event()          # set at shutdown: running plans stop
        self._marker_obstacles = {}               # (ns, id) -> obstacles
        self._planner = None                      # (revision, Planner)
        self._delta = None                        # (revision, previous Planner, changed cells)
        self._goal = None                         # PoseStamped of goal_pose
        self._start_pose = None
        self._timer_state = None                  # (goal key, start key, revision)
        self._last_pheromone = None               # (revision, array) for warm starts
        self._obstacle_markers = None             # (WorldSpec, cap, [Marker]), once a world
        self._outbox = queue.Queue()              # publications that follow an answer
        self._publisher = threading.Thread(target=self._publish_loop, name='aco_publisher',
                                           daemon=True)
        self._publisher.start()

        self._io_group = MutuallyExclusiveCallbackGroup()
        self._plan_group = ReentrantCallbackGroup()
        self._timer_group = MutuallyExclusiveCallbackGroup()
        world_qos = QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=(DurabilityPolicy.VOLATILE if self.node_cfg.world_topics_volatile
                        else DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_subscription(PointCloud2, 'occupied_cells', self._on_cloud, world_qos,
                                 callback_group=self._io_group)
        self.create_subscription(MarkerArray, 'obstacles', self._on_markers, world_qos,
                                 callback_group=self._io_group)
        self.create_subscription(OccupancyGrid, 'map', self._on_map, world_qos,
                                 callback_group=self._io_group)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, 10,
                                 callback_group=self._io_group)
        self.create_subscription(PoseStamped, 'start_pose', self._on_start, 10,
                                 callback_group=self._io_group)
        plan_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)
        self.plan_pub = self.create_publisher(Path, 'plan', plan_qos)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.conv_pub = self.create_publisher(Float64MultiArray, '~/convergence', 10)
        marker_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.marker_pub = self.create_publisher(MarkerArray, '~/markers', marker_qos)
        # the compiled loops first, so that the first plan is not charged for compiling them
        # (seconds on the first start after an install, then read from numba's cache)
        took = warm_up()
        (self.get_logger().info if took > 1.0 else self.get_logger().debug)(
            f'planner loops compiled in {took:.2f} s')
        # a plan done on the planning thread wakes the executor to send its answer
        self._wake = self.create_guard_condition(lambda: None, callback_group=self._plan_group)
        service = self.create_service(GetPlan, '~/make_plan', self._serve_make_plan,
                                      callback_group=self._plan_group)
        self._after_answer = {}
        service.send_response = retrying_send(service.send_response, self.get_logger(),
                                              sent=self._answer_sent,
                                              closing=self._cancel.is_set)
        self._timer = None
        self._make_timer()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        if self.node_cfg.world_file:
            try:
                self._set_world(self._load_world_file(self.node_cfg), 'file')
            except WorldError as exc:
                self.get_logger().error(f'world_file not loaded, waiting for world topics: '
                                        f'{exc}')
        self.get_logger().info(
            f'ready: service {self.resolve_service_name("~/make_plan")}, world '
            f'{self.world_source}')

    # ------------------------------------------------------------------ parameters
    def _initial_configs(self):
        values = {name: _coerce(default, self.get_parameter(name).value)
                  for name, (_, default) in self._names.items()}
        if values['preset'] in PRESETS:
            explicit = set(getattr(self, '_parameter_overrides', {}) or {})
            preset = {k: v for k, v in PRESETS[values['preset']].items() if k not in explicit}
            values.update(preset)
            self.set_parameters([rclpy.parameter.Parameter(k, value=_ros_value(v))
                                 for k, v in preset.items()])
        configs = []
        for cls in (PlannerConfig, NodeConfig):
            own = {f.name: values[f.name] for f in fields(cls)}
            try:
                configs.append(cls(**own))
            except ValueError:
                # keep every valid value, fall back to the default for each invalid one
                good = {}
                for name, value in own.items():
                    try:
                        cls(**{**good, name: value})
                        good[name] = value
                    except ValueError as exc:
                        self.get_logger().error(f'parameter {name}: {exc}; using the default '
                                                f'{_ros_value(self._names[name][1])!r}')
                        self.set_parameters([rclpy.parameter.Parameter(
                            name, value=_ros_value(self._names[name][1]))])
                configs.append(cls(**good))
        return configs

    def _on_set_parameters(self, params):
        try:
            return self._set_parameters(params)
        except Exception as exc:  # noqa: BLE001 - a parameter never takes the node down
            self.internal_errors += 1
            self.get_logger().error(f'parameter change failed: {type(exc).__name__}: {exc}')
            return SetParametersResult(successful=False, reason=f'{type(exc).__name__}: {exc}')

    def _set_parameters(self, params):
        changes = {}
        for p in params:
            if p.name not in self._names:
                continue
            changes[p.name] = _coerce(self._names[p.name][1], p.value)
        if 'preset' in changes and changes['preset'] != self.node_cfg.preset:
            return SetParametersResult(successful=False, reason=(
                'preset applies at startup only; set the planner parameters themselves'))
        try:
            pcfg = self.planner_cfg.replace(**{k: v for k, v in changes.items()
                                               if self._names[k][0] is PlannerConfig})
            ncfg = self.node_cfg.replace(**{k: v for k, v in changes.items()
                                            if self._names[k][0] is NodeConfig})
        except (ValueError, TypeError) as exc:
            self.get_logger().warning(f'parameter change refused: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        changed = {k for k, v in changes.items()
                   if v != getattr(self.node_cfg if self._names[k][0] is NodeConfig
                                   else self.planner_cfg, k)}
        try:
            action = self._world_action(changed, ncfg)
        except (WorldError, conv.ConversionError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        old_period = self.node_cfg.replan_period
        self.planner_cfg, self.node_cfg = pcfg, ncfg
        action()
        if 'max_grid_points' in changed:
            self._planner = None
        if ncfg.replan_period != old_period:
            self._make_timer()
        return SetParametersResult(successful=True)

    def _world_action(self, changed, ncfg):
        """
        Decide what a parameter change does to the world; return it as a function to run.

        Validates against the source in use only, and raises (WorldError, ConversionError)
        to refuse the change.  A change that does not apply to the world in use is a warning
        that names the source whose values win, and changes nothing.
        """
        source = self.world_source
        nothing = (lambda: None)
        if 'frame_id' in changed:
            # topic worlds arrived in the old frame: they are dropped, not reinterpreted
            if source not in ('file', 'none') or self._topic_msgs:
                self.get_logger().warning(
                    f'frame_id {self.node_cfg.frame_id!r} -> {ncfg.frame_id!r}: the world from '
                    f'{source} is in the old frame and is dropped')
            spec = self._load_world_file(ncfg) if ncfg.world_file and source in (
                'file', 'none') else None

            def new_frame():
                self._topic_obstacles.clear()
                self._topic_msgs.clear()
                self._marker_obstacles = {}
                self._replace_world(spec)
            return new_frame
        if 'world_file' in changed:
            if source not in ('file', 'none'):
                self.get_logger().info(f'world_file {ncfg.world_file!r} set; the world from '
                                       f'{source} stays in use until the file is loaded')
            if not ncfg.world_file:
                if source != 'file':
                    return nothing
                return lambda: self._replace_world(None)
            spec = self._load_world_file(ncfg)
            return lambda: self._set_world(spec, 'file')
        world_params = changed & _WORLD_PARAMS - {'max_grid_points'}
        if not world_params:
            return nothing
        if source == 'file':
            name = str(world_file_path(ncfg.world_file))
            if name.lower().endswith(('.bt', '.ot')) and world_params & _OCTOMAP_PARAMS:
                spec = self._load_world_file(ncfg)
                return lambda: self._set_world(spec, 'file')
            self.get_logger().warning(
                f'{", ".join(sorted(world_params))}: the world in use comes from the file '
                f'{name}, whose own values win; the parameter applies to topic worlds'
                + (' and OctoMap files' if not name.endswith(('.bt', '.ot')) else ''))
            return nothing
        if source == 'none':
            return nothing
        # a topic world: convert its last message again with the new settings, then rebuild
        msg = self._topic_msgs.get(source)
        if source == 'occupied_cells' and msg is not None and world_params & _CLOUD_PARAMS:
            obstacles = self._cloud_obstacles(msg, ncfg)
        elif source == 'map' and msg is not None and world_params & _MAP_PARAMS:
            obstacles = self._map_obstacles(msg, ncfg)
        else:
            obstacles = None
        if obstacles is None and not world_params & _SPEC_PARAMS:
            return nothing

        def rebuild():
            if obstacles is not None:
                self._topic_obstacles[source] = obstacles
            self._rebuild_topic_world(source)
        return rebuild

    def _replace_world(self, spec):
        """Use the file world ``spec``, or no world (None): plans answer 'no world'."""
        if spec is not None:
            return self._set_world(spec, 'file')
        with self._state_lock:
            self._revision += 1
            self._world = None
            self._planner = None
            self._delta = None
        self.get_logger().info(f'world revision {self._revision}: no world until a world '
                               'topic delivers one')

    def _make_timer(self):
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if self.node_cfg.replan_period > 0:
            self._timer = self.create_timer(self.node_cfg.replan_period, self._on_timer,
                                            callback_group=self._timer_group)

    # ------------------------------------------------------------------ world inputs
    @property
    def world_source(self) -> str:
        """Return where the world in use came from (file, occupied_cells, obstacles, map)."""
        w = self._world
        return 'none' if w is None else w[2]

    @property
    def world_spec(self) -> Optional[WorldSpec]:
        """Return the world in use (None before any)."""
        w = self._world
        return None if w is None else w[0]

    @property
    def world_revision(self) -> int:
        """Return the revision of the world in use (increases with every new world)."""
        w = self._world
        return 0 if w is None else w[1]

    def _load_world_file(self, ncfg) -> WorldSpec:
        name = ncfg.world_file
        path = world_file_path(name)
        if path.suffix.lower() in ('.bt', '.ot'):
            # an OctoMap holds cells, not a plan's settings: those come from the parameters
            spec = load_world(path, resolution=ncfg.resolution, robot_radius=ncfg.robot_radius,
                              unknown_is_occupied=ncfg.octomap_unknown_is_occupied)
        else:
            spec = load_world(path)
        if spec.frame_id != ncfg.frame_id:
            raise WorldError(f"{path}: field 'frame_id': {spec.frame_id!r} is not the "
                             f"node's frame_id {ncfg.frame_id!r}")
        return spec

    def _topic_spec(self, obstacles) -> WorldSpec:
        n = self.node_cfg
        return WorldSpec(bounds_min=n.bounds_min, bounds_max=n.bounds_max,
                         resolution=n.resolution, robot_radius=n.robot_radius,
                         frame_id=n.frame_id, obstacles=tuple(obstacles), source='topics')

    def _set_world(self, spec: WorldSpec, source: str, stamp: str = '', changed=None):
        planner = None
        if source == 'file':
            # loaded once: build the collision world and Allowed sets now, not on the first
            # request (topic worlds, which may change often, are built on their first plan)
            try:
                planner = Planner(spec, self.planner_cfg)
            except ValueError as exc:
                self.get_logger().error(f'world from {spec.source} unusable: {exc}')
        with self._state_lock:
            self._revision += 1
            self._world = (spec, self._revision, source, stamp)
            # cells that differ from the previous world: its planner's unaffected graphs are
            # taken over by the next one (see _planner_for)
            previous = self._planner
            self._delta = (None if changed is None or previous is None else
                           (self._revision, previous[1], changed, spec.obstacles[0].size))
            if planner is not None:
                self._planner = (self._revision, planner)
        revision = self._revision
        self.get_logger().info(f'world revision {revision} from {source}: '
                               f'{len(spec.obstacles)} obstacle entries')
        if self.node_cfg.publish_markers:
            # from the publisher thread, so that a big world is taken in without waiting for
            # its markers; a world replaced before its turn publishes none
            def publish_world_markers():
                if self.world_revision == revision:
                    self._publish_markers(spec)
            self._outbox.put(publish_world_markers)

    def _rebuild_topic_world(self, source, stamp=None, changed=None):
        if stamp is not None:
            self._topic_stamps[source] = stamp
        self._set_world(self._topic_spec(self._topic_obstacles.get(source, [])), source,
                        self._topic_stamps.get(source, ''), changed)

    def _drop(self, topic, why):
        self.get_logger().warning(f'{topic}: message dropped, world unchanged '
                                  f'(revision {self.world_revision}): {why}')

    def _cloud_obstacles(self, msg: PointCloud2, n: NodeConfig):
        """Convert an occupied_cells cloud with the node settings ``n`` (ConversionError)."""
        if msg.header.frame_id != n.frame_id:
            raise conv.ConversionError(f'frame {msg.header.frame_id!r} is not {n.frame_id!r}')
        pts = conv.cloud_to_points(msg, n.max_points_per_cloud)
        size = n.cell_size or n.resolution
        try:
            pts, pruned = occupied_cells(pts, size, n.cloud_cells, n.max_points_per_cloud)
        except ValueError as exc:
            raise conv.ConversionError(f'cloud_cells {n.cloud_cells}: {exc}') from None
        if pruned:
            self.get_logger().debug(f'occupied_cells: {pruned} pruned OctoMap leaves expanded '
                                    f'to their cells')
        lo = np.asarray(n.bounds_min) - size - n.robot_radius
        hi = np.asarray(n.bounds_max) + size + n.robot_radius
        inside = np.all((pts >= lo) & (pts <= hi), axis=1)
        if not inside.all():
            self.get_logger().info(f'occupied_cells: {int((~inside).sum())} points outside '
                                   'the planning volume ignored')
        return [Voxels(centers=pts[inside], size=float(size))] if inside.any() else []

    def _map_obstacles(self, msg: OccupancyGrid, n: NodeConfig):
        """Convert a map with the node settings ``n`` (ConversionError)."""
        return conv.grid_to_obstacles(msg, n.frame_id, n.map_height, n.map_occupied_threshold,
                                      n.map_unknown_is_occupied)

    def _take_topic_world(self, source, msg, obstacles, stamp):
        """Use a converted world message, unless it equals the world in use."""
        previous = self._topic_obstacles.get(source)
        self._topic_msgs[source] = msg
        if self.world_source == source and previous == obstacles:
            self.get_logger().debug(f'{source}: the same world again, unchanged')
            return
        self._topic_obstacles[source] = obstacles
        changed = (_changed_cells(previous, obstacles) if self.world_source == source
                   else None)
        self._rebuild_topic_world(source, stamp, changed)

    @_guarded
    def _on_cloud(self, msg: PointCloud2):
        try:
            obstacles = self._cloud_obstacles(msg, self.node_cfg)
        except conv.ConversionError as exc:
            return self._drop('occupied_cells', exc)
        self._take_topic_world('occupied_cells', msg, obstacles, _stamp(msg.header.stamp))

    @_guarded
    def _on_markers(self, msg: MarkerArray):
        try:
            ops = conv.markers_to_operations(msg, self.node_cfg.frame_id,
                                             self.node_cfg.max_markers_per_array,
                                             self.node_cfg.max_points_per_cloud)
        except conv.ConversionError as exc:
            return self._drop('obstacles', exc)
        state = dict(self._marker_obstacles)
        for op in ops:
            if op[0] == 'deleteall':
                state.clear()
            elif op[0] == 'delete':
                if state.pop(op[1], None) is None:
                    self.get_logger().debug(f'obstacles: DELETE of unknown marker {op[1]}')
            else:
                state[op[1]] = op[2]
        if state == self._marker_obstacles and (self.world_source == 'obstacles' or not state):
            # empty, or deletes of markers that do not exist, or the same markers again
            self.get_logger().debug('obstacles: no change, world unchanged')
            return
        self._marker_obstacles = state
        self._topic_msgs['obstacles'] = msg
        self._topic_obstacles['obstacles'] = [o for obs in state.values() for o in obs]
        self._rebuild_topic_world('obstacles', _stamp(msg.markers[0].header.stamp)
                                  if msg.markers else '')

    @_guarded
    def _on_map(self, msg: OccupancyGrid):
        try:
            boxes = self._map_obstacles(msg, self.node_cfg)
        except conv.ConversionError as exc:
            return self._drop('map', exc)
        self._take_topic_world('map', msg, boxes, _stamp(msg.header.stamp))

    @_guarded
    def _on_goal(self, msg: PoseStamped):
        self._on_pose('goal_pose', msg)

    @_guarded
    def _on_start(self, msg: PoseStamped):
        self._on_pose('start_pose', msg)

    def _on_pose(self, topic, msg):
        try:
            self._check_pose(msg, orientation=topic == 'goal_pose')
        except conv.ConversionError as exc:
            self.get_logger().warning(f'{topic}: pose ignored: {exc}')
            return
        with self._state_lock:
            if topic == 'goal_pose':
                self._goal = msg
            else:
                self._start_pose = msg

    def _check_pose(self, msg, orientation):
        frame = msg.header.frame_id
        if frame not in ('', self.node_cfg.frame_id):
            raise conv.FrameError(f'frame {frame!r} is not {self.node_cfg.frame_id!r}')
        p = conv.point_of(msg.pose.position)
        if orientation:
            conv.quaternion_to_rpy(msg.pose.orientation)
        return p

    # ------------------------------------------------------------------ planning
    def _admit(self) -> bool:
        """Count a request in, or answer it at once when max_queue requests wait already."""
        with self._queue_cond:
            if self._pending > self.node_cfg.max_queue:
                why = (f'planner busy: {self._pending} requests running or waiting, max_queue '
                       f'= {self.node_cfg.max_queue}')
                self._report_failure('UNKNOWN', why)
                return False
            self._pending += 1
            return True

    def _run_request(self, request, after=None) -> Path:
        """
        Plan one admitted request (one plan at a time); count it out.

        ``after`` (a list) collects the publications that follow the answer, for the caller
        to hand to the publisher thread once the answer is sent; by default they go at once.
        """
        try:
            with self._plan_lock:
                return self._plan_locked(request, after)
        except Exception as exc:  # noqa: BLE001 - a request never takes the node down
            if self._cancel.is_set():                # shutting down: nothing to report
                return Path()
            self.get_logger().error(f'make_plan failed: {type(exc).__name__}: {exc}')
            self._report_failure('UNKNOWN', f'{type(exc).__name__}: {exc}')
            return self._empty_path()
        finally:
            with self._queue_cond:
                self._pending -= 1

    def _plan_locked(self, request, after=None) -> Path:
        if self._cancel.is_set():
            return self._empty_path()
        return self._plan_request(request, after)

    def _on_make_plan(self, request, response):
        """Answer a GetPlan request in the calling thread (tests and tools call it directly)."""
        response.plan = self._run_request(request) if self._admit() else self._empty_path()
        return response

    async def _serve_make_plan(self, request, response):
        """
        Serve ``~/make_plan``; requests that must wait do so without an executor thread.

        An idle planner plans in the calling executor thread (the plan lock lets one plan
        run at a time, so one thread at most); a request that arrives while a plan runs is
        admitted (or refused when the queue is full) and handed to the planning thread, and
        its callback waits without holding a thread.  So parameters, world topics and the
        refusal of further requests are served whatever max_queue is.
        """
        if not self._admit():
            response.plan = self._empty_path()
            return response
        if self._plan_lock.acquire(blocking=False):
            # the planner is idle: plan right here (one executor thread at most, as the
            # plan lock lets one plan run); only requests that must wait go to the thread
            try:
                response.plan = self._plan_locked(request)
            except Exception as exc:  # noqa: BLE001 - a request never takes the node down
                if not self._cancel.is_set():
                    self.get_logger().error(f'make_plan failed: {type(exc).__name__}: {exc}')
                    self._report_failure('UNKNOWN', f'{type(exc).__name__}: {exc}')
                response.plan = self._empty_path()
            finally:
                self._plan_lock.release()
                with self._queue_cond:
                    self._pending -= 1
            return response
        done = Future()
        after = []

        def job():
            try:
                done.set_result(self._run_request(request, after))
            except BaseException as exc:  # noqa: BLE001 - handed to the waiting callback
                done.set_result(Path())
                if not self._cancel.is_set():
                    self.get_logger().error(f'make_plan failed: {exc}')
            finally:
                self._wake.trigger()        # the executor resumes the waiting callback
        try:
            self._planning.submit(job)
        except RuntimeError:                          # shutting down
            with self._queue_cond:
                self._pending -= 1
            response.plan = Path()
            return response
        response.plan = await done
        # the publications that follow this answer wait until it is sent (see send_answer)
        self._after_answer[id(response)] = after
        return response

    def _answer_sent(self, response):
        """Hand the publications that follow an answer to the publisher thread."""
        for job in self._after_answer.pop(id(response), ()):
            self._outbox.put(job)

    def _plan_request(self, request, after=None) -> Path:
        try:
            start = self._check_pose(request.start, orientation=False)
        except conv.ConversionError as exc:
            code = 'TF_ERROR' if isinstance(exc, conv.FrameError) else 'START_OUTSIDE_MAP'
            return self._fail(code, f'start: {exc}')
        try:
            goal = self._check_pose(request.goal, orientation=True)
        except conv.ConversionError as exc:
            code = ('TF_ERROR' if isinstance(exc, conv.FrameError) else
                    'GOAL_OUTSIDE_MAP' if isinstance(exc, conv.PositionError) else 'UNKNOWN')
            return self._fail(code, f'goal: {exc}')
        tol = float(request.tolerance)
        if not math.isfinite(tol) or tol < 0:
            self.get_logger().warning(f'make_plan: tolerance {tol} taken as 0')
            tol = 0.0
        path, _ = self._plan(start, goal, request.goal.pose.orientation, tol, after=after)
        return path

    def _on_timer(self):
        if not self._plan_lock.acquire(blocking=False):
            self._count('_on_timer')
            return                                   # a plan runs: try again next tick
        try:
            with self._state_lock:
                goal_msg, start_msg = self._goal, self._start_pose
            if goal_msg is None:
                return
            if self.node_cfg.start_source == 'parameter':
                start = np.asarray(self.node_cfg.start, float)
            elif start_msg is not None:
                start = conv.point_of(start_msg.pose.position)
            else:
                return
            goal = conv.point_of(goal_msg.pose.position)
            key = (tuple(goal), tuple(start), self.world_revision)
            if key == self._timer_state:
                return                               # nothing changed since the last plan
            self._timer_state = key
            self._plan(start, goal, goal_msg.pose.orientation, 0.0, warm=True)
        except Exception as exc:  # noqa: BLE001 - the timer never takes the node down
            self.get_logger().error(f'replanning failed: {type(exc).__name__}: {exc}')
        finally:
            self._plan_lock.release()
            self._count('_on_timer')

    def _count(self, name):
        with self._handled_lock:
            self.handled[name] = self.handled.get(name, 0) + 1

    def handled_count(self, name) -> int:
        """
        Return how often ``name`` has been dealt with since startup.

        ``name`` is a callback (``_on_cloud``, ``_on_markers``, ``_on_map``, ``_on_goal``,
        ``_on_start``, ``_on_timer``: counted once it returns, message taken or dropped) or
        ``plans`` (plans run, by the service or the timer).
        """
        with self._handled_lock:
            return self.handled.get(name, 0)

    @property
    def busy(self) -> bool:
        """Return whether a plan is running."""
        return self._plan_lock.locked()

    @property
    def pending(self) -> int:
        """Return the GetPlan requests admitted and not answered yet (the running one too)."""
        with self._queue_cond:
            return self._pending

    def _planner_for(self, spec, revision):
        cached = self._planner
        if cached is not None and cached[0] == revision:
            return cached[1]
        planner = Planner(spec, self.planner_cfg, precompute=False)
        delta = self._delta
        if delta is not None and delta[0] == revision:
            kept = planner.adopt(delta[1], delta[2], cell=delta[3])
            self.get_logger().debug(f'world revision {revision}: {len(delta[2])} cells changed, '
                                    f'{kept} cached graph(s) kept')
        self._planner = (revision, planner)
        return planner

    def _plan(self, start, goal, goal_orientation: Quaternion, tolerance, warm=False,
              after=None):
        """Plan on the current world snapshot; publish; return (Path, PlanResult or None)."""
        world = self._world
        if world is None:
            return self._fail('UNKNOWN', 'no world: set world_file or publish occupied_cells, '
                              'obstacles or map', start, goal), None
        spec, revision, source, world_stamp = world
        self.get_logger().debug(f'planning {_xyz(start)} -> {_xyz(goal)} on world revision '
                                f'{revision}')
        cfg = self.planner_cfg.replace(goal_tolerance=float(tolerance))
        try:
            planner = self._planner_for(spec, revision)
        except ValueError as exc:
            return self._fail('UNKNOWN', f'world revision {revision} unusable: {exc}', start,
                              goal), None
        init = None
        if warm and self._last_pheromone is not None and self._last_pheromone[0] == revision:
            init = self._last_pheromone[1]
        result = planner.plan(start, goal, cfg, initial_pheromone=init,
                              should_stop=self._cancel.is_set)
        self._count('plans')
        if result.pheromone is not None:
            self._last_pheromone = (revision, result.pheromone)
        code = _STATUS_CODE[result.status]
        stamp = self.get_clock().now().to_msg()
        path = (conv.path_to_msg(result.path, self.node_cfg.frame_id, stamp, goal_orientation)
                if result.ok else self._empty_path())
        if result.ok and not self._cancel.is_set():
            self.plan_pub.publish(path)
        if result.status is PlanStatus.EXACT:
            level, message = DiagnosticStatus.OK, (
                f'{result.variant} path of {result.length:.3f} m, '
                f'{result.gap_percent:.2f} % above the exact optimum of its graph')
        elif result.status is PlanStatus.TIMEOUT and result.ok:
            level, message = DiagnosticStatus.WARN, (
                f'TIMEOUT: best path so far {result.length:.3f} m after '
                f'{result.iterations} iterations' if result.path_source == 'aco' else
                f'TIMEOUT while building the graph: sent the shortest grid route, '
                f'{result.length:.3f} m' if result.path_source == 'grid' else
                f'TIMEOUT before any ant reached the goal: sent the exact optimum of the '
                f'graph, {result.length:.3f} m')
        else:
            level, message = DiagnosticStatus.ERROR, f'{code}: {result.error}'
            self.get_logger().warning(f'plan failed: {message}')
        values = {
            'status': result.status.value, 'error_code': code,
            'error_code_value': ERROR_CODES[code], 'reason': result.error or '',
            'variant': result.variant, 'length': result.length, 'optimum': result.optimum,
            'gap_percent': result.gap_percent, 'iterations': result.iterations,
            'best_iteration': result.best_iteration,
            'planning_time_ms': 1e3 * result.planning_time_s, 'ants': result.ants,
            'dead_ants': result.dead_ants, 'allowed_edges': result.allowed_edges,
            'world_source': source, 'world_revision': revision, 'world_stamp': world_stamp,
            'seed': result.seed, 'warm_start': init is not None,
            'start': _xyz(start), 'goal': _xyz(goal), 'layering': result.layering,
            'region': ('' if result.region is None else
                       f'{_xyz(result.region[0])}..{_xyz(result.region[1])}'),
            'region_points': result.region_points, 'path_source': result.path_source,
            'build_ms': 1e3 * result.phase_times_s.get('build', 0.0),
        }
        markers = self.node_cfg.publish_markers

        def publish_rest():
            self.conv_pub.publish(conv.convergence_msg(result.history_best))
            self.diag_pub.publish(conv.diagnostics_msg(stamp, level, message, values))
            if markers:
                self._publish_markers(spec, result.path if result.ok else None, start, goal)
        # the answer goes out first; convergence, diagnostics and markers follow it
        if after is not None:
            after.append(publish_rest)
        else:
            self._outbox.put(publish_rest)
        return path, result

    def _publish_loop(self):
        while True:
            job = self._outbox.get()
            if job is None:
                return
            if self._cancel.is_set() and getattr(job, '__name__', '') != 'set':
                continue                     # shutting down: publications are dropped
            try:
                job()
            except Exception as exc:  # noqa: BLE001 - a failed publication is only logged
                if not self._cancel.is_set():
                    self.get_logger().warning(f'publication failed: {exc}')

    def flush(self, timeout=5.0):
        """Wait until the publications queued by finished plans are out."""
        done = threading.Event()
        self._outbox.put(done.set)
        return done.wait(timeout)

    def shutdown_plans(self):
        """Cancel the running plan and refuse new ones (the first step of a shutdown)."""
        self._cancel.set()

    def destroy_node(self):
        """Cancel the running plan, join the planning and publisher threads, then destroy."""
        self._cancel.set()
        self._planning.shutdown(wait=True, cancel_futures=True)
        self._outbox.put(None)
        self._publisher.join(timeout=2.0)
        return super().destroy_node()

    def _fail(self, code, why, start=None, goal=None) -> Path:
        self._report_failure(code, why, start, goal)
        return self._empty_path()

    def _report_failure(self, code, why, start=None, goal=None):
        self.get_logger().warning(f'plan failed: {code}: {why}')
        values = {'status': code, 'error_code': code, 'error_code_value': ERROR_CODES[code],
                  'reason': why, 'world_source': self.world_source,
                  'world_revision': self.world_revision}
        for key, p in (('start', start), ('goal', goal)):
            if p is not None:
                values[key] = _xyz(p)
        self.diag_pub.publish(conv.diagnostics_msg(self.get_clock().now().to_msg(),
                                                   DiagnosticStatus.ERROR, f'{code}: {why}',
                                                   values))

    def _empty_path(self) -> Path:
        p = Path()
        p.header.frame_id = self.node_cfg.frame_id
        p.header.stamp = self.get_clock().now().to_msg()
        return p

    def _publish_markers(self, spec, path=None, start=None, goal=None):
        try:
            cached = self._obstacle_markers
            cap = self.node_cfg.max_marker_cubes
            if cached is None or cached[0] is not spec or cached[1] != cap:
                bmin, bmax = np.asarray(spec.bounds_min), np.asarray(spec.bounds_max)
                fields_ = [TerrainField(o, bmin[:2], bmax[:2], spec.resolution)
                           for o in spec.obstacles if isinstance(o, Terrain)]
                cached = (spec, cap, conv.obstacle_markers(
                    spec, fields_, self.node_cfg.frame_id, self.get_clock().now().to_msg(), cap))
                self._obstacle_markers = cached
            self.marker_pub.publish(conv.world_markers(
                spec, (), self.node_cfg.frame_id, self.get_clock().now().to_msg(),
                path=path, start=start, goal=goal, obstacles=cached[2]))
        except Exception as exc:  # noqa: BLE001 - markers are best effort
            if not self._cancel.is_set():
                self.get_logger().warning(f'markers not published: {exc}')


def _normalise_args(argv):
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


def main(args=None) -> int:
    """
    Run the node until SIGINT, SIGTERM or shutdown; returns the exit code.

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
    argv = _normalise_args(sys.argv if args is None else args)
    node = executor = None
    try:
        rclpy.init(args=argv)
        node = AcoPlannerNode()
        # plans run on the node's planning thread, so a few executor threads serve the
        # service's admission, parameters, world topics and the timer whatever max_queue is
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        executor.spin()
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
                executor.shutdown(timeout_sec=2.0)  # join the callbacks
            node.destroy_node()                     # then destroy
        rclpy.try_shutdown()
    return 0


def _stop_starting(signum, frame):
    """Abandon the start: exit 0, and let no further signal interrupt the way out."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    raise SystemExit(0)


if __name__ == '__main__':
    sys.exit(main())
