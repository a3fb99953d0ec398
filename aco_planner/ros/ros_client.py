"""
Using the node from another process: start it, call it, record topics to a rosbag2.

Calls: GetPlan, and the Nav2 actions (ComputePathToPose, ComputePathThroughPoses).

Used by ``python -m aco_planner demo``, ``python -m aco_planner node-bench`` and the tests.
Round trips use ``client.call_async`` and ``executor.spin_once`` (flat in time, unlike
``spin_until_future_complete`` in this rclpy).
"""

import os
from pathlib import Path as FsPath
import signal
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import MarkerArray

MSG_TYPES = {'/plan': 'nav_msgs/msg/Path', '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
             '/aco_planner/convergence': 'std_msgs/msg/Float64MultiArray'}


def ros_env(domain_id=None):
    """Return an environment for ROS processes on this machine only."""
    env = dict(os.environ)
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    return env


def use_ros_env(domain_id=None):
    """Put :func:`ros_env` into this process's environment (before rclpy.init); return it."""
    env = ros_env(domain_id)
    for key in ('AMENT_PREFIX_PATH', 'ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        if key in env:
            os.environ[key] = env[key]
    return env


class NodeProcess:
    """
    The node as its own process; a context manager that stops it with SIGINT.

    ``command`` defaults to ``python -m aco_planner node``, run in ``cwd`` (default: this
    checkout; another checkout's directory runs its node); ``ros_args`` follow
    ``--ros-args``.  The process output goes to ``log_path``.
    """

    def __init__(self, ros_args=(), command=None, log_path=None, env=None, cwd=None):
        self.command = list(command or [sys.executable, '-m', 'aco_planner', 'node'])
        self.args = ['--ros-args', *ros_args] if ros_args else []
        self.log_path = log_path
        self.env = env or ros_env()
        self.cwd = str(cwd or FsPath(__file__).resolve().parents[2])
        self.proc = None
        self._log = None

    def __enter__(self):
        """Start the process."""
        self._log = (open(self.log_path, 'w', encoding='utf-8') if self.log_path
                     else subprocess.DEVNULL)
        self.proc = subprocess.Popen(self.command + self.args, env=self.env, stdout=self._log,
                                     stderr=subprocess.STDOUT,
                                     cwd=self.cwd)
        return self

    def stop(self, timeout=5.0):
        """SIGINT, then SIGKILL after ``timeout`` s; return (exit code, seconds to exit)."""
        if self.proc is None or self.proc.poll() is not None:
            return (None if self.proc is None else self.proc.returncode), 0.0
        t0 = time.perf_counter()
        self.proc.send_signal(signal.SIGINT)
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        return code, time.perf_counter() - t0

    def __exit__(self, *exc):
        """Stop the process and close its log."""
        self.stop()
        if self._log not in (None, subprocess.DEVNULL):
            self._log.close()


class PlanClient:
    """
    A client node: GetPlan calls, and the node's ``plan`` and ``/diagnostics`` as raw CDR.

    ``received`` maps each topic to a list of (receive time [ns], raw bytes).
    """

    def __init__(self, node_name='aco_planner_client', service='/aco_planner/make_plan',
                 plan_topic='/plan', record=('/plan', '/diagnostics'), context=None):
        if context is None and not rclpy.ok():
            rclpy.init()
        self.node = Node(node_name, context=context)
        self.client = self.node.create_client(GetPlan, service)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._action_clients = {}
        self._service_clients = {}
        self.received = {t: [] for t in record}
        types = {'/plan': Path, plan_topic: Path, '/diagnostics': DiagnosticArray,
                 '/aco_planner/convergence': Float64MultiArray,
                 '/aco_planner/markers': MarkerArray}
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        for topic in record:
            self.node.create_subscription(
                types[topic], topic,
                lambda raw, t=topic: self.received[t].append((time.time_ns(), raw)),
                latched if topic.endswith('/markers') else qos, raw=True)

    def messages(self, topic, msg_type):
        """Return the messages received on ``topic``, deserialised."""
        return [deserialize_message(raw, msg_type) for _, raw in self.received[topic]]

    def wait_for_service(self, timeout=30.0) -> bool:
        """Spin until the service is ready; return whether it is."""
        deadline = time.monotonic() + timeout
        while not self.client.service_is_ready():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def wait_for_publishers(self, topics, timeout=10.0) -> bool:
        """
        Spin until every topic of ``topics`` has a publisher; return whether they all do.

        A message published before discovery has matched this client's subscription to its
        publisher is not received (the topics are volatile): wait for this before a call whose
        answer's topics matter.
        """
        return self.wait_until(
            lambda: all(self.node.count_publishers(t) > 0 for t in topics), timeout)

    def call(self, start, goal, tolerance=0.0, frame_id='map', timeout=30.0):
        """Call GetPlan from ``start`` to ``goal`` [m]; return (Path or None, seconds)."""
        req = GetPlan.Request()
        for pose, p in ((req.start, start), (req.goal, goal)):
            pose.header.frame_id = frame_id
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, p)
            pose.pose.orientation.w = 1.0
        req.tolerance = float(tolerance)
        return self.call_request(req, timeout)

    def call_request(self, req, timeout=30.0):
        """Send a prepared GetPlan request; return (Path or None on timeout, seconds)."""
        t0 = time.perf_counter()
        future = self.client.call_async(req)
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                self.client.remove_pending_request(future)
                return None, time.perf_counter() - t0
            self.executor.spin_once(timeout_sec=0.01)
        return future.result().plan, time.perf_counter() - t0

    def call_service(self, srv_type, name, request, timeout=30.0):
        """Call service ``name`` of ``srv_type``; return (response or None on timeout, s)."""
        key = (srv_type, name)
        client = self._service_clients.get(key)
        if client is None:
            client = self._service_clients[key] = self.node.create_client(srv_type, name)
            deadline = time.monotonic() + timeout
            while not client.service_is_ready() and time.monotonic() < deadline:
                self.executor.spin_once(timeout_sec=0.05)
        t0 = time.perf_counter()
        future = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                client.remove_pending_request(future)
                return None, time.perf_counter() - t0
            self.executor.spin_once(timeout_sec=0.01)
        return future.result(), time.perf_counter() - t0

    def spin_for(self, seconds):
        """Spin the client for a while (to receive topics)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_for(self, topic, count, timeout=10.0) -> bool:
        """Spin until ``count`` messages of ``topic`` arrived; return whether they did."""
        deadline = time.monotonic() + timeout
        while len(self.received[topic]) < count:
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def wait_until(self, predicate, timeout=10.0) -> bool:
        """Spin until ``predicate()`` holds; return whether it did before ``timeout``."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    # ------------------------------------------------------------------ Nav2 actions
    def action_client(self, action, name):
        """Return (made once) an ActionClient of ``action`` (a nav2_msgs action) at ``name``."""
        from rclpy.action import ActionClient
        key = (action, name)
        if key not in self._action_clients:
            self._action_clients[key] = ActionClient(self.node, action, name)
        return self._action_clients[key]

    def wait_for_action(self, action, name, timeout=30.0) -> bool:
        """
        Spin until the action server at ``name`` is ready; return whether it is.

        Ready says that the server's readers matched this client's writers; its answers'
        writers may not have matched this client's readers yet (a goal's response sent then
        is lost, and the goal never answers here): a moment more of discovery follows.
        """
        client = self.action_client(action, name)
        if not self.wait_until(client.server_is_ready, timeout):
            return False
        self.spin_for(0.5)
        return True

    def send_goal(self, action, name, goal, timeout=30.0):
        """Send ``goal``; return its ClientGoalHandle (``accepted`` says whether), or None."""
        future = self.action_client(action, name).send_goal_async(goal)
        if not self.wait_until(future.done, timeout):
            return None
        return future.result()

    def goal_result(self, handle, timeout=60.0):
        """Spin until the goal of ``handle`` ends; return (GoalStatus value, Result) or None."""
        future = handle.get_result_async()
        if not self.wait_until(future.done, timeout):
            return None
        response = future.result()
        return response.status, response.result

    def cancel_goal(self, handle, timeout=10.0):
        """Ask to cancel the goal of ``handle``; return the CancelGoal response, or None."""
        future = handle.cancel_goal_async()
        if not self.wait_until(future.done, timeout):
            return None
        return future.result()

    def storm(self, action, name, goals, rate=100.0, cancel_share=1 / 3, seed=0,
              timeout=60.0):
        """
        Send ``goals`` at ``rate`` per second, cancel a share of the accepted ones at random.

        The client's action queues are ``depth`` 1000 (a burst must not be lost on this
        side).  Returns the counts: goals sent, goal responses, accepted, results (of the
        accepted), cancels asked, the results by status, and the longest wait [s] from a
        goal to its response.
        """
        import random
        from rclpy.action import ActionClient
        deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        client = ActionClient(self.node, action, name, goal_service_qos_profile=deep,
                              result_service_qos_profile=deep,
                              cancel_service_qos_profile=deep)
        rng = random.Random(seed)
        try:
            if not self.wait_until(client.server_is_ready, 30.0):
                raise RuntimeError(f'no action server at {name}')
            sent, handles, results, cancels, waits = [], {}, {}, 0, []
            t0 = time.perf_counter()
            i = 0
            deadline = None
            while True:
                now = time.perf_counter()
                while i < len(goals) and now - t0 >= i / rate:
                    sent.append((client.send_goal_async(goals[i]), now))
                    i += 1
                for k, (future, at) in enumerate(sent):
                    if k in handles or not future.done():
                        continue
                    handle = future.result()
                    handles[k] = handle
                    waits.append(now - at)
                    if handle.accepted:
                        results[k] = handle.get_result_async()
                        if rng.random() < cancel_share:
                            handle.cancel_goal_async()
                            cancels += 1
                done = len(handles) == len(goals) and all(f.done() for f in results.values())
                if done:
                    break
                if i == len(goals) and deadline is None:
                    deadline = now + timeout
                if deadline is not None and now > deadline:
                    break
                self.executor.spin_once(timeout_sec=0.002)
            statuses = {}
            for f in results.values():
                if f.done():
                    st = int(f.result().status)
                    statuses[st] = statuses.get(st, 0) + 1
            return {'goals': len(goals), 'responses': len(handles),
                    'accepted': len(results),
                    'results': sum(f.done() for f in results.values()),
                    'cancels': cancels, 'statuses': statuses,
                    'response_wait_max_s': max(waits) if waits else None}
        finally:
            client.destroy()

    def diagnostics(self):
        """Return the received DiagnosticArray messages, deserialised."""
        return [deserialize_message(raw, DiagnosticArray)
                for _, raw in self.received.get('/diagnostics', [])]

    def close(self, timeout: float = 10.0) -> bool:
        """
        Destroy the client node; return whether the middleware let go within ``timeout``.

        Fast DDS has been seen to block for good in a publisher's destruction once its peer
        process was gone (``rcl_publisher_fini``): the handles are destroyed on a daemon
        thread, and when it does not end in time they are left to the process's exit (do
        not shut the context down then).
        """
        def destroy():
            for client in self._action_clients.values():
                client.destroy()
            self.executor.remove_node(self.node)
            self.node.destroy_node()

        worker = threading.Thread(target=destroy, name='plan_client_close', daemon=True)
        worker.start()
        worker.join(timeout)
        return not worker.is_alive()


def diag_values(msg: DiagnosticArray) -> dict:
    """Return the KeyValues of the first status of a DiagnosticArray as a dict."""
    return {kv.key: kv.value for kv in msg.status[0].values}


def write_bag(path, received, types):
    """
    Write raw CDR messages into a rosbag2 (MCAP) directory with the rosbags library.

    ``received`` maps topic -> [(timestamp ns, bytes)], ``types`` topic -> 'pkg/msg/Type'.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for topic, items in received.items():
            conn = writer.add_connection(topic, types[topic], typestore=store)
            for stamp, raw in items:
                writer.write(conn, stamp, bytes(raw))
