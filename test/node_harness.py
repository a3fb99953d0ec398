"""The one node harness of the tests: a node spinning in a thread and a client driving it."""

import threading

from aco_planner.ros.node import AcoPlannerNode
from aco_planner.ros.ros_client import diag_values, PlanClient
import rclpy
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# the map convention of the world topics: reliable, transient local, depth 1
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
TOPICS = ('/plan', '/diagnostics', '/aco_planner/convergence', '/aco_planner/markers')
# the node's callback of each world topic (handled_count's names)
CALLBACKS = {'occupied_cells': 'on_cloud', 'obstacles': 'on_markers', 'map': 'on_map'}


class NodeHarness:
    """
    An :class:`AcoPlannerNode` in its own context, spun by a thread, and a :class:`PlanClient`.

    ``params`` are the node's parameter overrides; ``record`` the topics the client keeps.
    """

    def __init__(self, params, record=TOPICS, threads=8):
        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.node = AcoPlannerNode(context=self.ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        self.executor = MultiThreadedExecutor(num_threads=threads, context=self.ctx)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()
        self.client = PlanClient(record=record, context=self.ctx)
        self.pubs = {}
        assert self.client.wait_for_service(20.0)

    def publish(self, topic, msg_type, msg):
        """Publish ``msg`` on ``/topic`` (world topics latched); return the revision before."""
        if topic not in self.pubs:
            qos = LATCHED if topic in CALLBACKS else 10
            self.pubs[topic] = self.client.node.create_publisher(msg_type, '/' + topic, qos)
        before = self.node.world_revision
        self.pubs[topic].publish(msg)
        return before

    def wait_world(self, before, timeout=10.0):
        """Wait until the node's world revision differs from ``before``."""
        assert self.client.wait_until(lambda: self.node.world_revision != before, timeout), \
            'world not updated'

    def publish_and_wait(self, topic, msg_type, msg, timeout=10.0):
        """Publish a world message and wait until the node has dealt with it (taken or not)."""
        callback = CALLBACKS[topic]
        seen = self.node.handled_count(callback)
        self.publish(topic, msg_type, msg)
        assert self.client.wait_until(lambda: self.node.handled_count(callback) > seen,
                                      timeout), f'{topic}: message not handled'

    def wait_diagnostics(self, count, timeout=10.0):
        """Wait for ``count`` diagnostics in all; return them."""
        self.node.flush()
        assert self.client.wait_for('/diagnostics', count, timeout)
        return [diag_values(d) for d in self.client.diagnostics()]

    def plan(self, start, goal, tolerance=0.0, frame='map'):
        """Call GetPlan; return (path, the diagnostics that followed it)."""
        n = len(self.client.received['/diagnostics'])
        path, _ = self.client.call(start, goal, tolerance, frame)
        assert path is not None, 'no answer'
        self.node.flush()
        assert self.client.wait_for('/diagnostics', n + 1, 10.0)
        return path, diag_values(self.client.diagnostics()[-1])

    def close(self):
        """Stop the executor and the node, and shut the context down."""
        self.client.close()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def harness_fixture(make):
    """Yield a factory of harnesses built by ``make(**params)``; close them afterwards."""
    made = []

    def factory(**params):
        h = make(**params)
        made.append(h)
        return h
    yield factory
    for h in made:
        h.close()
