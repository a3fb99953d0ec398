"""
The rclpy node ``aco_planner``: world inputs in, GetPlan and timer replanning, Path out.

A thin node that wires its rooms together: the parameters
(:mod:`aco_planner.ros.parameters`), the world inputs (:mod:`aco_planner.ros.world_inputs`)
and what a parameter change does to them (:mod:`aco_planner.ros.world_changes`), the poses
(:mod:`aco_planner.ros.pose_inputs`), the plan service (:mod:`aco_planner.ros.plan_service`),
the Nav2 actions (:mod:`aco_planner.ros.plan_actions`) and IsPathValid
(:mod:`aco_planner.ros.path_validity`); messages are converted by
:mod:`aco_planner.ros.conversions` and plans made by the core.

It is a lifecycle node.  With ``managed`` false (the default) it configures and activates
itself at startup and serves at once; with ``managed`` true it waits, as Nav2's servers do,
for a lifecycle manager or ``ros2 lifecycle set``: ``configure`` loads the world file,
compiles the planner's loops (the process has compiled them at its start, ``ros/main.py``;
a node made in another process compiles them here) and subscribes to the world topics;
``activate`` starts the replanning timer and the plan, convergence and marker publishers;
``deactivate`` stops them,
and GetPlan is answered with an empty path and the code ``INACTIVE`` in every state but
active; ``cleanup`` drops the world; ``shutdown`` ends the process.

Threads: world topics and parameter changes run in one mutually exclusive callback group;
GetPlan requests in a reentrant group (see the plan service); the replanning timer in its own
group skips a tick while a plan runs.  A world message only swaps in a new, immutable world
snapshot; the plan in progress keeps the one it started with.
"""

import threading
from typing import Optional

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from nav_msgs.srv import GetPlan
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import MarkerArray

from . import conversions as conv
from . import path_validity, plan_actions
from .current_pose import CurrentPose
from .job_thread import Counts, ReplanTimer
from .lifecycle_guard import guard_change_state
from .markers import MarkerPublisher
from .parameters import ParameterHandler, ParameterRefused
from .plan_report import world_refused_msg
from .plan_service import PlanPorts, PlanService
from .pose_inputs import PoseInputs
from .world_changes import world_action
from .world_inputs import WorldInputs, WorldSnapshot
from ..core.planner import Planner
from ..core.warmup import warm_up
from ..core.world.spec import WorldError

NODE_NAME = 'aco_planner'


def _guarded(callback):
    """
    Log and count any exception at a callback's edge: input never takes the node down.

    Every call is counted in ``handled_count(callback name)`` once it returns, taken or
    dropped, so that a caller can wait for a message to have been dealt with.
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
            self.count(callback.__name__)
    wrapper.__name__ = callback.__name__
    wrapper.__doc__ = callback.__doc__
    return wrapper


class AcoPlannerNode(LifecycleNode):
    """
    ROS 2 node planning collision-free 3D paths with the fuzzy ACO.

    Public seams for tools and tests: ``on_cloud``, ``on_markers``, ``on_map``, ``on_goal``
    and ``on_start`` take a message as its subscription does; ``make_plan(request,
    response)`` answers a GetPlan request in the calling thread; ``world`` is the world
    snapshot in use, ``planner()`` its planner; ``handled_count``, ``busy`` and ``pending``
    tell what has been dealt with.  The plan service takes :class:`PlanPorts`, not the node.
    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.parameters = ParameterHandler(self)
        self.planner_cfg, self.node_cfg = self.parameters.initial_configs()
        self.managed = bool(self.node_cfg.managed)
        self.internal_errors = 0                  # exceptions caught at a callback's edge
        self._handled = Counts()                  # callback name -> calls that returned
        self.count = self._handled.add            # count one call of a name (handled_count)
        self._active = False
        self._configured = False
        self.finished = threading.Event()         # set by the shutdown transition
        self._subscriptions_made = []
        self.poses = PoseInputs(self.get_logger(),
                                lambda: (self.node_cfg.frame_id, self.node_cfg.odom_topic),
                                CurrentPose(self) if plan_actions.available() else None)
        self.world_inputs = WorldInputs(self.get_logger(),
                                        lambda: (self.planner_cfg, self.node_cfg),
                                        self._on_new_world, self._on_world_refused,
                                        self.parameters.set_back_world_file)

        self.io_group = MutuallyExclusiveCallbackGroup()
        self.plan_group = ReentrantCallbackGroup()
        self.timer = ReplanTimer(self, lambda: self.node_cfg.replan_period, self.on_timer,
                                 MutuallyExclusiveCallbackGroup())
        plan_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)
        self.plan_pub = self.create_lifecycle_publisher(Path, 'plan', plan_qos)
        # diagnostics in every state: a refusal while inactive says why
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.conv_pub = self.create_lifecycle_publisher(Float64MultiArray, '~/convergence', 10)
        marker_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.marker_pub = self.create_lifecycle_publisher(MarkerArray, '~/markers', marker_qos)
        self.markers = MarkerPublisher(
            self.marker_pub, lambda: (self.node_cfg.frame_id, self.node_cfg.max_marker_cubes),
            lambda: self.get_clock().now().to_msg(), self.get_logger(),
            lambda: self.plans.cancel.is_set())
        # a plan done on the planning thread wakes the executor to send its answer
        wake = self.create_guard_condition(lambda: None, callback_group=self.plan_group)
        self.plans = PlanService(_plan_ports(self), wake)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        guard_change_state(self)
        if not self.managed:
            self.trigger_configure()
            self.trigger_activate()
        # advertised once an unmanaged node serves (a client that sees it can plan); a
        # managed node's answers INACTIVE until it is activated
        service = self.create_service(GetPlan, '~/make_plan', self.plans.serve,
                                      callback_group=self.plan_group)
        self.plans.attach(service)
        self.actions, served = _serve_actions(self)
        served += _serve_path_validity(self)
        self.get_logger().info(
            f'{"waiting for configure (managed)" if self.managed else "ready"}: service '
            f'{self.resolve_service_name("~/make_plan")}{served}, world {self.world_source}')

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state) -> TransitionCallbackReturn:
        """Load the world file, compile the planner's loops, subscribe to the world topics."""
        took = warm_up()                          # done already when ros/main.py runs it
        if took > 0.0:
            (self.get_logger().info if took > 1.0 else self.get_logger().debug)(
                f'planner loops compiled in {took:.2f} s')
        if self.node_cfg.world_file:
            try:
                self.world_inputs.set_world(
                    self.world_inputs.load_world_file(self.node_cfg), 'file')
            except WorldError as exc:
                self._on_world_refused(str(exc))
                self.get_logger().error(f'world_file not loaded: {exc}' + (
                    '' if self.managed else '; waiting for world topics'))
                if self.managed:
                    return TransitionCallbackReturn.FAILURE
        world_qos = QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=(DurabilityPolicy.VOLATILE if self.node_cfg.world_topics_volatile
                        else DurabilityPolicy.TRANSIENT_LOCAL))
        for kind, topic, callback, qos in (
                (PointCloud2, 'occupied_cells', self.on_cloud, world_qos),
                (MarkerArray, 'obstacles', self.on_markers, world_qos),
                (OccupancyGrid, 'map', self.on_map, world_qos),
                (PoseStamped, 'goal_pose', self.on_goal, 10),
                (PoseStamped, 'start_pose', self.on_start, 10)):
            self._subscriptions_made.append(self.create_subscription(
                kind, topic, callback, qos, callback_group=self.io_group))
        self._configured = True
        return super().on_configure(state)

    def on_activate(self, state) -> TransitionCallbackReturn:
        """Publish and serve: the publishers, the replanning timer, GetPlan."""
        result = super().on_activate(state)
        self._active = True
        self.timer.start()
        snapshot = self.world_inputs.snapshot
        if snapshot is not None:
            self._on_new_world(snapshot)          # its markers, now that they can go out
        return result

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Stop the timer and the publishers; GetPlan answers INACTIVE."""
        self._active = False
        self.timer.stop()
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        """Drop the world and the world topics' subscriptions."""
        self._unconfigure()
        return super().on_cleanup(state)

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        """Stop everything; the process ends once the transition is answered."""
        self._active = False
        self.timer.stop()
        self.plans.cancel.set()
        if self._configured:
            self._unconfigure()
        self.finished.set()
        return super().on_shutdown(state)

    def _unconfigure(self):
        for sub in self._subscriptions_made:
            self.destroy_subscription(sub)
        self._subscriptions_made = []
        self._configured = False
        self.poses.forget()
        self.plans.timer.forget()
        self.world_inputs.clear()

    def is_active(self) -> bool:
        """Return whether the node plans (the lifecycle state is active)."""
        return self._active

    def state_label(self) -> str:
        """Return the lifecycle state's label (unconfigured, inactive, active, finalized)."""
        return self._state_machine.current_state[1]

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params):
        try:
            return self._set_parameters(params)
        except Exception as exc:  # noqa: BLE001 - a parameter never takes the node down
            self.internal_errors += 1
            self.get_logger().error(f'parameter change failed: {type(exc).__name__}: {exc}')
            return SetParametersResult(successful=False, reason=f'{type(exc).__name__}: {exc}')

    def _set_parameters(self, params):
        if self.parameters.setting_back():
            # world_file set back after its file failed to load: nothing to load
            change = self.parameters.validate(params, self.planner_cfg, self.node_cfg)
            self.planner_cfg, self.node_cfg = change.planner_cfg, change.node_cfg
            return SetParametersResult(successful=True)
        try:
            change = self.parameters.validate(params, self.planner_cfg, self.node_cfg)
            action = (world_action(self.world_inputs, change.changed, self.node_cfg,
                                   change.node_cfg)
                      if self._configured else (lambda: None))
        except ParameterRefused as exc:
            self.get_logger().warning(f'parameter change refused: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        except (WorldError, conv.ConversionError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        old_period = self.node_cfg.replan_period
        self.planner_cfg, self.node_cfg = change.planner_cfg, change.node_cfg
        action()
        if 'max_grid_points' in change.changed:
            self.world_inputs.drop_planner()
        if self.node_cfg.replan_period != old_period and self._active:
            self.timer.start()
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ world inputs
    @property
    def world(self) -> Optional[WorldSnapshot]:
        """Return the world snapshot in use (None before any); replaced, never changed."""
        return self.world_inputs.snapshot

    @property
    def world_source(self) -> str:
        """Return where the world in use came from (file, occupied_cells, obstacles, map)."""
        return self.world_inputs.source

    @property
    def world_revision(self) -> int:
        """Return the revision of the world in use (increases with every new world)."""
        w = self.world_inputs.snapshot
        return 0 if w is None else w.revision

    def planner(self) -> Optional[Planner]:
        """Return the planner of the world in use (built on first use), or None."""
        w = self.world_inputs.snapshot
        return None if w is None else self.world_inputs.planner_for(w)

    def _on_world_refused(self, why: str):
        """Say on /diagnostics that a world was refused for its size (the old one stays)."""
        self.diag_pub.publish(world_refused_msg(self.get_clock().now().to_msg(), why,
                                                self.world_source, self.world_revision))

    def _on_new_world(self, snapshot):
        if self.node_cfg.publish_markers and self._active:
            # from the publisher thread, so that a big world is taken in without waiting for
            # its markers; a world replaced before its turn publishes none
            def publish_world_markers():
                if self.world_revision == snapshot.revision:
                    self.markers.publish(snapshot.spec)
            self.plans.outbox.put(publish_world_markers)

    @_guarded
    def on_cloud(self, msg: PointCloud2):
        """Take an occupied_cells cloud (the world becomes its cells)."""
        self.world_inputs.take_cloud(msg)

    @_guarded
    def on_markers(self, msg: MarkerArray):
        """Take an obstacles MarkerArray (ADD, DELETE, DELETEALL on the marker world)."""
        self.world_inputs.take_marker_array(msg)

    @_guarded
    def on_map(self, msg: OccupancyGrid):
        """Take an OccupancyGrid (extruded to map_height)."""
        self.world_inputs.take_map(msg)

    @_guarded
    def on_goal(self, msg: PoseStamped):
        """Take a goal_pose for timer replanning."""
        self.poses.take('goal_pose', msg)

    @_guarded
    def on_start(self, msg: PoseStamped):
        """Take a start_pose for timer replanning."""
        self.poses.take('start_pose', msg)

    @_guarded
    def on_odom(self, msg: Odometry):
        """Take an odometry message: the robot's current pose for the Nav2 actions."""
        self.poses.take_odometry(msg)

    # ------------------------------------------------------------------ planning
    def make_plan(self, request, response):
        """Answer a GetPlan request in the calling thread (tools and tests call it)."""
        return self.plans.make_plan(request, response)

    def on_timer(self):
        """Replan to the last goal_pose when the goal, the start or the world changed."""
        try:
            goal_msg, start_msg = self.poses.latest()
            if self._active:
                self.plans.timer.replan(goal_msg, start_msg)
        finally:
            self.count('on_timer')

    def handled_count(self, name) -> int:
        """
        Return how often ``name`` has been dealt with since startup.

        ``name`` is a callback (``on_cloud``, ``on_markers``, ``on_map``, ``on_goal``,
        ``on_start``, ``on_timer``: counted once it returns, message taken or dropped) or
        ``plans`` (plans run, by the service or the timer).
        """
        return self._handled.get(name)

    @property
    def busy(self) -> bool:
        """Return whether a plan is running."""
        return self.plans.lock.locked()

    @property
    def pending(self) -> int:
        """Return the GetPlan requests admitted and not answered yet (the running one too)."""
        return self.plans.pending

    def flush(self, timeout=5.0):
        """Wait until the publications queued by finished plans are out."""
        return self.plans.flush(timeout)

    def shutdown_plans(self):
        """Cancel the running plan and refuse new ones (the first step of a shutdown)."""
        self.plans.cancel.set()

    def destroy_node(self):
        """Cancel the running plan, join the planning and publisher threads, then destroy."""
        self.plans.shutdown()
        self.world_inputs.builder.close()
        if self.actions is not None:
            self.actions.destroy()
        return super().destroy_node()


def _plan_ports(node: AcoPlannerNode) -> PlanPorts:
    """Return the ports the plan service takes from ``node`` (its publishers made first)."""
    return PlanPorts(
        log=node.get_logger(), settings=lambda: (node.planner_cfg, node.node_cfg),
        active=node.is_active, state=node.state_label,
        world=lambda: (node.world_source, node.world_revision),
        world_inputs=node.world_inputs, count=node.count,
        now=lambda: node.get_clock().now().to_msg(), plan_pub=node.plan_pub,
        conv_pub=node.conv_pub, diag_pub=node.diag_pub, markers=node.markers)


def _serve_path_validity(node) -> str:
    """Serve Nav2's IsPathValid where nav2_msgs is installed; return the log's text."""
    if not path_validity.available():
        return ''
    checks = path_validity.PathValidity(node.plans.io)
    service = node.create_service(path_validity.IsPathValid, '~/is_path_valid', checks.serve,
                                  callback_group=node.plan_group)
    if node.node_cfg.fast_path_reader and not checks.attach(service):
        node.get_logger().debug('is_path_valid: requests converted by rclpy (the message '
                                'layout did not check out)')
    return ', ' + node.resolve_service_name('~/is_path_valid')


def _serve_actions(node):
    """Serve the Nav2 actions where nav2_msgs is installed: return (PlanActions, log text)."""
    if not plan_actions.available():
        node.get_logger().warning(
            'nav2_msgs not found: the Nav2 actions ComputePathToPose and '
            'ComputePathThroughPoses are off (ROS 2 from apt: rosdep install nav2_msgs; '
            'PyPI wheels: source scripts/ros_env.sh); GetPlan serves')
        return None, ''
    actions = plan_actions.PlanActions(
        node.plans.io, node.plans, node.poses.current_pose,
        lambda action, name, **kw: ActionServer(node, action, name,
                                                callback_group=node.plan_group, **kw))
    if node.node_cfg.odom_topic:
        node.create_subscription(Odometry, node.node_cfg.odom_topic, node.on_odom, 10,
                                 callback_group=node.io_group)
    return actions, ', actions ' + ', '.join(map(node.resolve_service_name, actions.names()))
