"""
IsPathValid timed through ROS: ``python -m aco_planner node-bench`` (``--valid-poses``).

Two paths of about ``--valid-poses`` poses on the paper world: the node's own plan, made
dense to that many poses (its corners kept: valid), and a straight line at the ground
through the hills (invalid).
Each is sent ``--calls`` times.  A call's time splits into the client's send (this Python
client converting the 10,000-pose message to C: a cost of the client, which a C++ behaviour
tree does not have) and the time from sent to answered (the wire, the node's read and check,
the answer); both are reported at the median, the 95th percentile and the maximum.
"""

import statistics
import time

import numpy as np


def _stats(values):
    ordered = sorted(values)
    return (statistics.median(ordered), ordered[int(round(0.95 * (len(ordered) - 1)))],
            ordered[-1])


def is_path_valid(client, args, start, goal) -> dict:
    """Return the figures of IsPathValid calls on two paths of ``args.valid_poses`` poses."""
    from nav2_msgs.srv import IsPathValid

    from ..core.smoothing.dense import densify
    from ..ros.conversions import path_points, path_to_msg

    plan, _ = client.call(start, goal)
    if plan is None or not plan.poses:
        return {}
    n = args.valid_poses
    corners = path_points(plan)
    length = float(np.linalg.norm(np.diff(corners, axis=0), axis=1).sum())
    dense = densify(corners, length / max(n - len(corners), 1))     # about n poses
    xs = np.linspace(start[0], goal[0], n)
    line = np.stack([xs, np.full(n, float(start[1])), np.zeros(n)], axis=1)
    srv = client.node.create_client(IsPathValid, '/aco_planner/is_path_valid')
    if not client.wait_until(srv.service_is_ready, 10.0):
        return {}
    out = {'valid_poses': n, 'valid_calls': args.calls}
    for kind, pts in (('valid', dense), ('invalid', line)):
        request = IsPathValid.Request(path=path_to_msg(pts, 'map', plan.header.stamp))
        sends, trips, invalid = [], [], []
        for i in range(args.warmup + args.calls):
            t0 = time.perf_counter()
            future = srv.call_async(request)
            t1 = time.perf_counter()
            if not client.wait_until(future.done, 30.0):
                return {}
            t2 = time.perf_counter()
            if i >= args.warmup:
                sends.append(1e3 * (t1 - t0))
                trips.append(1e3 * (t2 - t0))
                invalid.append(len(future.result().invalid_pose_indices))
        for key, values in (('send', sends), ('round_trip', trips),
                            ('after_send', [t - s for t, s in zip(trips, sends)])):
            (out[f'{kind}_{key}_ms_median'], out[f'{kind}_{key}_ms_p95'],
             out[f'{kind}_{key}_ms_max']) = _stats(values)
        out[f'{kind}_invalid_median'] = statistics.median(invalid)
        out[f'{kind}_poses'] = len(pts)
    client.node.destroy_client(srv)
    return out
