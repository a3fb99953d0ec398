"""
``python -m aco_planner node-bench``: what the node adds to the core's planning time.

Starts the node as its own process (``config/aco_planner.yaml``, the paper world), makes
``--calls`` GetPlan calls and as many Nav2 ComputePathToPose goals through ROS, in turn,
after a warm-up, and pairs each round trip with the core's planning time that the node
reports in ``/diagnostics``.  Prints the medians and the overhead (round trip minus planning
time) of each.  Then, on plans that run to a 5 s limit, ``--cancels`` goals cancelled after
1 s: the time from the cancel request to the CANCELED result beside one colony iteration's
time; and ``--mixed`` goals sent in the order success, cancel, preempt (plans of 0.3 s):
how each ended.  Then ``--storm`` goals at ``--storm-rate`` per second, a third cancelled
at random: goal responses and results (nothing may be lost); and ComputePathThroughPoses
with ``--through`` goals under a 5 s limit: the time its answer took against the one
deadline, and how long a GetPlan sent meanwhile waited; IsPathValid of a valid path and of one
through the hills of ``--valid-poses`` poses.  Last, ``--big-markers`` cube
markers (a collision box each) as the world: how long the first GetPlan took to answer
while that world is built, a get_parameters round trip meanwhile, and the exit code and
time of SIGINT with the build still running.  A measurement, not a test.
"""

import argparse
import json
import os
from pathlib import Path as FsPath
import random
import statistics
import sys
import time

from .node_bench_report import describe
from .validity_bench import is_path_valid

ROOT = FsPath(__file__).resolve().parents[2]


def main(argv=None) -> int:
    """Measure and print; returns 0 when every call was answered."""
    parser = argparse.ArgumentParser(prog='python -m aco_planner node-bench',
                                     description=__doc__)
    parser.add_argument('--calls', type=int, default=50)
    parser.add_argument('--warmup', type=int, default=3)
    parser.add_argument('--params-file', default=str(ROOT / 'config' / 'aco_planner.yaml'))
    parser.add_argument('--cancels', type=int, default=10)
    parser.add_argument('--mixed', type=int, default=100)
    parser.add_argument('--storm', type=int, default=200)
    parser.add_argument('--storm-rate', type=float, default=100.0)
    parser.add_argument('--through', type=int, default=1000)
    parser.add_argument('--valid-poses', type=int, default=10_000,
                        help='IsPathValid of paths of this many poses (0: skipped)')
    parser.add_argument('--big-markers', type=int, default=100_000)
    parser.add_argument('--big-map', default=None, metavar='MAP.3dmap',
                        help='last, set world_file to this large map and plan corner to '
                        'corner on it (to 97.5 %% and 95 %% of its x and y, z 5) under a 20 s '
                        'limit: get_parameters round trips, a goal cancelled and a second '
                        'GetPlan while that plan runs')
    parser.add_argument('--package', default=None, metavar='DIR',
                        help='run the node of another checkout (its directory): the same '
                        'measurements of an earlier version, for a before and after')
    parser.add_argument('--ros-param', action='append', default=[], metavar='NAME:=VALUE',
                        help="a node parameter beyond the file's (repeatable)")
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args(argv)

    import rclpy

    from ..ros.ros_client import NodeProcess, PlanClient, use_ros_env

    env = use_ros_env(int(os.environ.get('ROS_DOMAIN_ID', random.randint(100, 199))))
    extra = [a for p in args.ros_param for a in ('-p', p)]
    with NodeProcess(['--params-file', args.params_file, '-p', 'replan_period:=0.0'] + extra,
                     env=env, cwd=args.package) as node:
        rclpy.init()
        client = PlanClient(record=('/diagnostics',))
        try:
            out = _overheads(client, args)
            if out is not None and nav2 is not None:
                for count, scenario in ((args.cancels, _cancels), (args.mixed, _mixed),
                                        (args.storm, _storm), (args.through, _through)):
                    if count > 0:                        # (0: that scenario is skipped)
                        out.update(scenario(client, args))
                if args.valid_poses > 0:
                    out.update(is_path_valid(client, args, START, GOAL))
            if out is not None and args.big_map:
                out.update(_big_map(client, args))
            if out is not None and args.big_markers:
                out.update(_big_world(client, args))
                code, seconds = node.stop(timeout=10.0)
                out.update({'big_sigint_exit_code': code, 'big_sigint_exit_s': seconds})
        finally:
            client.close()
            rclpy.try_shutdown()
    if out is None:
        return 1
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        describe(out)
    return 0


try:
    from nav2_msgs.action import ComputePathToPose as _ToPose
    nav2 = True
except ImportError:                       # GetPlan only: source scripts/ros_env.sh
    nav2 = _ToPose = None


def _goal(start, goal):
    msg = _ToPose.Goal(use_start=True)
    for pose, p in ((msg.start, start), (msg.goal, goal)):
        pose.header.frame_id = 'map'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, p)
        pose.pose.orientation.w = 1.0
    return msg


def _median_p90(values):
    return statistics.median(values), sorted(values)[int(0.9 * (len(values) - 1))]


def _overheads(client, args):
    """Make GetPlan calls and ComputePathToPose goals in turn: round trips, planning times."""
    from ..ros.ros_client import diag_values
    if not client.wait_for_service(60.0) or (
            nav2 and not client.wait_for_action(_ToPose, ACTION, 30.0)):
        print('error: no service or action server', file=sys.stderr)
        return None
    kinds = ('getplan', 'action') if nav2 else ('getplan',)
    trips = {k: [] for k in kinds}
    plans = {k: [] for k in kinds}
    for i in range(args.warmup + args.calls):
        for kind in kinds:
            before = len(client.received['/diagnostics'])
            t0 = time.perf_counter()
            if kind == 'getplan':
                path, _ = client.call(START, GOAL)
                ok = path is not None
            else:
                handle = client.send_goal(_ToPose, ACTION, _goal(START, GOAL))
                ended = handle is not None and client.goal_result(handle, 30.0)
                ok = bool(ended) and ended[1].error_code == 0
            seconds = time.perf_counter() - t0
            if not ok or not client.wait_for('/diagnostics', before + 1, 5.0):
                print(f'error: {kind} call {i} unanswered', file=sys.stderr)
                return None
            if i >= args.warmup:
                trips[kind].append(1e3 * seconds)
                plans[kind].append(float(diag_values(client.diagnostics()[-1])
                                         ['planning_time_ms']))
    out = {'calls': args.calls}
    for kind in kinds:
        over = [t - p for t, p in zip(trips[kind], plans[kind])]
        out[f'{kind}_round_trip_ms_median'] = statistics.median(trips[kind])
        out[f'{kind}_planning_ms_median'] = statistics.median(plans[kind])
        (out[f'{kind}_overhead_ms_median'],
         out[f'{kind}_overhead_ms_p90']) = _median_p90(over)
    return out


def _set(client, strict=True, **params):
    """Set the node's parameters through its set_parameters service (all, if ``strict``)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    srv = client.node.create_client(SetParameters, '/aco_planner/set_parameters')
    assert client.wait_until(srv.service_is_ready, 10.0)
    future = srv.call_async(SetParameters.Request(parameters=[
        Parameter(k, value=v).to_parameter_msg() for k, v in params.items()]))
    assert client.wait_until(future.done, 10.0)
    assert not strict or all(r.successful for r in future.result().results), future.result()
    client.node.destroy_client(srv)


def _cancels(client, args):
    """Goals cancelled 1 s into plans of a 5 s limit: cancel to result, iteration time."""
    import re
    _set(client, iterations=1000000, stall_iterations=0, stop_at_optimum=False,
         max_planning_time=5.0)
    latency, iteration = [], []
    for _ in range(args.cancels):
        before = len(client.received['/diagnostics'])
        handle = client.send_goal(_ToPose, ACTION, _goal(START, GOAL))
        client.spin_for(1.0)
        t0 = time.perf_counter()
        result = client.cancel_goal(handle)
        ended = client.goal_result(handle, 10.0)
        latency.append(1e3 * (time.perf_counter() - t0))
        assert result is not None and ended is not None and ended[0] == CANCELED, ended
        assert client.wait_for('/diagnostics', before + 1, 5.0)
        message = client.diagnostics()[-1].status[0].message
        n, ms = map(float, re.search(r'after (\d+) iterations, (\d+) ms', message).groups())
        iteration.append(ms / n)
    return {'cancels': args.cancels, 'cancel_to_end_ms_median': statistics.median(latency),
            'cancel_to_end_ms_max': max(latency),
            'iteration_ms_median': statistics.median(iteration),
            'iteration_ms_max': max(iteration)}


def _mixed(client, args):
    """Goals in turn success, cancel, preempt (plans of 0.3 s): how each one ended."""
    _set(client, max_planning_time=0.3)
    before = len(client.received['/diagnostics'])
    handles = []
    for i in range(args.mixed):
        kind = ('success', 'cancel', 'preempt')[i % 3]
        handle = client.send_goal(_ToPose, ACTION, _goal(START, GOAL))
        handles.append(handle)
        if kind == 'success':
            ended = client.goal_result(handle, 10.0)
            handle.ended = ended
        elif kind == 'cancel':
            client.spin_for(0.05)
            client.cancel_goal(handle)
        else:
            client.spin_for(0.05)             # the next goal preempts this one
    names = {SUCCEEDED: 'succeeded', CANCELED: 'canceled', ABORTED: 'aborted'}
    ends = {}
    once = True
    for handle in handles:
        ended = getattr(handle, 'ended', None) or client.goal_result(handle, 10.0)
        once = once and ended is not None
        label = 'unanswered' if ended is None else names.get(ended[0], str(ended[0]))
        ends[label] = ends.get(label, 0) + 1
    # the node's side: one /diagnostics status a goal (its plan, its stop), none twice
    client.wait_for('/diagnostics', before + args.mixed, 10.0)
    client.spin_for(0.5)
    statuses = len(client.received['/diagnostics']) - before
    return {'mixed': args.mixed, 'mixed_ends': ends, 'mixed_diagnostics': statuses,
            'mixed_each_once': once and statuses == args.mixed}


def _storm(client, args):
    """``--storm`` goals at ``--storm-rate``/s, a third cancelled: nothing may be lost."""
    _set(client, max_planning_time=0.3)
    goals = [_goal(START, GOAL) for _ in range(args.storm)]
    got = client.storm(_ToPose, ACTION, goals, rate=args.storm_rate, cancel_share=1 / 3,
                       seed=0)
    return {'storm_rate': args.storm_rate, **{f'storm_{k}': v for k, v in got.items()}}


def _through(client, args):
    """Send ThroughPoses of ``--through`` goals under 5 s, and a GetPlan meanwhile."""
    from nav2_msgs.action import ComputePathThroughPoses
    limit = 5.0
    # the colony's own stops again (the cancels ran to the limit)
    _set(client, max_planning_time=limit, iterations=100, stall_iterations=15,
         stop_at_optimum=True)
    _set(client, strict=False, max_poses=max(args.through, 1))     # (an earlier version: none)
    rng = random.Random(0)
    goal = ComputePathThroughPoses.Goal(use_start=True, start=_goal(START, GOAL).start)
    for _ in range(args.through):          # above the paper world's hills
        pose = _goal(START, (rng.uniform(1, 19), rng.uniform(1, 19), rng.uniform(17, 20))).goal
        goal.goals.append(pose)
    name = '/aco_planner/compute_path_through_poses'
    assert client.wait_for_action(ComputePathThroughPoses, name, 10.0)
    t0 = time.perf_counter()
    handle = client.send_goal(ComputePathThroughPoses, name, goal)
    result = handle.get_result_async()
    client.spin_for(0.5)
    t1 = time.perf_counter()
    path, _ = client.call(START, GOAL, timeout=60.0)
    getplan = time.perf_counter() - t1
    client.wait_until(result.done, 60.0)
    answer = time.perf_counter() - t0
    res = result.result().result
    codes = {v: k for k, v in vars(ComputePathThroughPoses.Result).items()
             if k.isupper() and isinstance(v, int)}
    return {'through_goals': args.through, 'through_limit_s': limit,
            'through_answer_s': answer, 'through_code': codes.get(res.error_code,
                                                                  res.error_code),
            'through_msg': res.error_msg[:80], 'through_getplan_s': getplan,
            'through_getplan_answered': path is not None}


def _big_world(client, args):
    """``--big-markers`` cubes as the world: GetPlan and get_parameters while it builds."""
    from ..ros.ros_client import diag_values
    from rcl_interfaces.srv import GetParameters
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from visualization_msgs.msg import Marker, MarkerArray
    limit = 5.0
    _set(client, max_planning_time=limit, max_markers_per_array=max(args.big_markers, 1))
    rng = random.Random(0)
    msg = MarkerArray()
    for i in range(args.big_markers):
        m = Marker(ns='bench', id=i, type=Marker.CUBE, action=Marker.ADD)
        m.header.frame_id = 'map'
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (
            rng.uniform(2, 18), rng.uniform(0, 20), rng.uniform(2, 18))
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 0.05
        msg.markers.append(m)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = client.node.create_publisher(MarkerArray, '/obstacles', latched)
    pub.publish(msg)
    # the first GetPlan on the new world: calls until one is answered on it (the node
    # converts the array first; calls before that plan on the world before)
    end = time.perf_counter() + 120.0
    while time.perf_counter() < end:
        before = len(client.received['/diagnostics'])
        t0 = time.perf_counter()
        path, _ = client.call(START, GOAL, timeout=120.0)
        getplan = time.perf_counter() - t0
        client.wait_for('/diagnostics', before + 1, 10.0)
        values = diag_values(client.diagnostics()[-1])
        if values.get('world_source') == 'obstacles':
            break
        client.spin_for(0.05)
    code = values.get('error_code', '?')
    srv = client.node.create_client(GetParameters, '/aco_planner/get_parameters')
    assert client.wait_until(srv.service_is_ready, 10.0)
    t0 = time.perf_counter()
    future = srv.call_async(GetParameters.Request(names=['max_planning_time']))
    client.wait_until(future.done, 60.0)
    params = time.perf_counter() - t0
    return {'big_markers': args.big_markers, 'big_limit_s': limit, 'big_getplan_s': getplan,
            'big_getplan_code': code, 'big_getplan_answered': path is not None,
            'big_get_parameters_s': params}


def _big_map(client, args):
    """``--big-map``: a large map as the world; what answers while one long plan runs."""
    from ..ros.ros_client import diag_values
    from nav_msgs.srv import GetPlan
    from rcl_interfaces.srv import GetParameters
    with open(args.big_map, encoding='ascii') as f:
        dims = [int(v) for v in f.readline().split()[1:4]]     # 'voxel X Y Z'
    start, goal = (2, 2, 1), (int(0.975 * dims[0]), int(0.95 * dims[1]), 5)
    near = (12, 12, 1)
    limit = 20.0
    params = client.node.create_client(GetParameters, '/aco_planner/get_parameters')
    assert client.wait_until(params.service_is_ready, 10.0)

    def get_parameters():
        t1 = time.perf_counter()
        future = params.call_async(GetParameters.Request(names=['max_planning_time']))
        client.wait_until(future.done, 30.0)
        return time.perf_counter() - t1
    t0 = time.perf_counter()
    _set(client, world_file=str(FsPath(args.big_map).resolve()), max_planning_time=limit)
    loading = []
    while True:                 # short plans until one is on the map (loaded off the executor)
        loading.append(get_parameters())        # (while the world is read and built)
        before = len(client.received['/diagnostics'])
        path, _ = client.call(start, near, timeout=120.0)
        client.wait_for('/diagnostics', before + 1, 10.0)
        source = diag_values(client.diagnostics()[-1]).get('world_source')
        if source == 'file' and path is not None and path.poses and \
                abs(path.poses[-1].pose.position.x - near[0]) < 1e-6:
            break
        if time.perf_counter() - t0 > 300.0:
            return {}
    load = time.perf_counter() - t0

    def request(a, b):
        req = GetPlan.Request()
        for pose, p in ((req.start, a), (req.goal, b)):
            pose.header.frame_id = 'map'
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, p)
            pose.pose.orientation.w = 1.0
        return req
    before = len(client.received['/diagnostics'])
    t_plan = time.perf_counter()
    ends = {}

    def ended(name, t):
        return lambda _: ends.setdefault(name, time.perf_counter() - t)
    long_plan = client.client.call_async(request(start, goal))
    long_plan.add_done_callback(ended('plan', t_plan))
    client.spin_for(1.0)
    handle = client.send_goal(_ToPose, ACTION, _goal(start, goal)) if nav2 else None
    t_second = time.perf_counter()
    second = client.client.call_async(request(start, near))
    second.add_done_callback(ended('second', t_second))
    cancel = {}
    if handle is not None:
        t_cancel = time.perf_counter()
        future = handle.cancel_goal_async()
        client.wait_until(future.done, 10.0)
        cancel['response'] = time.perf_counter() - t_cancel
        result = handle.get_result_async()
        result.add_done_callback(ended('cancel', t_cancel))
    trips = []
    while not (long_plan.done() and second.done() and (handle is None or result.done())):
        if time.perf_counter() - t_plan > 4 * limit:
            break
        trip = get_parameters()
        if not long_plan.done():
            trips.append(trip)
        client.spin_for(0.2)
    client.wait_for('/diagnostics', before + 3, 10.0)
    codes = [diag_values(m).get('error_code', '?') for m in client.diagnostics()[before:]]
    plan = long_plan.result().plan if long_plan.done() else None
    return {'map': FsPath(args.big_map).name, 'map_load_s': load, 'map_limit_s': limit,
            'map_load_get_parameters_s_max': max(loading),
            'map_plan_s': ends.get('plan', float('nan')),
            'map_plan_poses': len(plan.poses) if plan is not None else None,
            'map_codes': codes,
            'map_get_parameters': len(trips),
            'map_get_parameters_s_median': statistics.median(trips) if trips else float('nan'),
            'map_get_parameters_s_max': max(trips) if trips else float('nan'),
            'map_cancel_response_s': cancel.get('response', float('nan')),
            'map_cancel_status': (result.result().status if handle is not None
                                  and result.done() else None),
            'map_cancel_result_s': ends.get('cancel', float('nan')) - cancel.get('response', 0),
            'map_second_s': ends.get('second', float('nan'))}


START, GOAL = (0, 10, 0), (20, 8, 0)
ACTION = '/aco_planner/compute_path_to_pose'
SUCCEEDED, CANCELED, ABORTED = 4, 5, 6            # action_msgs/GoalStatus
