"""
``python -m aco_planner node-bench``: what the node adds to the core's planning time.

Starts the node as its own process (``config/aco_planner.yaml``, the paper world), makes
``--calls`` GetPlan calls through ROS after a warm-up, and pairs each round trip with the
core's planning time that the node reports in ``/diagnostics``.  Prints the medians and the
overhead (round trip minus planning time).  A measurement, not a test.
"""

import argparse
import json
import os
from pathlib import Path as FsPath
import random
import statistics
import sys

ROOT = FsPath(__file__).resolve().parents[2]


def main(argv=None) -> int:
    """Measure and print; returns 0 when every call was answered."""
    parser = argparse.ArgumentParser(prog='python -m aco_planner node-bench',
                                     description=__doc__)
    parser.add_argument('--calls', type=int, default=50)
    parser.add_argument('--warmup', type=int, default=3)
    parser.add_argument('--params-file', default=str(ROOT / 'config' / 'aco_planner.yaml'))
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args(argv)

    import rclpy

    from ..ros.ros_client import diag_values, NodeProcess, PlanClient, use_ros_env

    env = use_ros_env(int(os.environ.get('ROS_DOMAIN_ID', random.randint(100, 199))))
    trips, plans = [], []
    with NodeProcess(['--params-file', args.params_file,
                      '-p', 'replan_period:=0.0'], env=env):
        rclpy.init()
        client = PlanClient(record=('/diagnostics',))
        try:
            if not client.wait_for_service(60.0):
                print('error: no service', file=sys.stderr)
                return 1
            for i in range(args.warmup + args.calls):
                before = len(client.received['/diagnostics'])
                path, seconds = client.call([0, 10, 0], [20, 8, 0])
                if path is None or not client.wait_for('/diagnostics', before + 1, 5.0):
                    print(f'error: call {i} unanswered', file=sys.stderr)
                    return 1
                if i >= args.warmup:
                    diag = diag_values(client.diagnostics()[-1])
                    trips.append(1e3 * seconds)
                    plans.append(float(diag['planning_time_ms']))
        finally:
            client.close()
            rclpy.try_shutdown()
    over = [t - p for t, p in zip(trips, plans)]
    out = {'calls': len(trips), 'round_trip_ms_median': statistics.median(trips),
           'planning_ms_median': statistics.median(plans),
           'overhead_ms_median': statistics.median(over),
           'overhead_ms_p90': sorted(over)[int(0.9 * (len(over) - 1))]}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{out['calls']} GetPlan calls on the paper world, node in its own process:")
        print(f"round trip median {out['round_trip_ms_median']:.2f} ms, core planning median "
              f"{out['planning_ms_median']:.2f} ms")
        print(f"overhead (round trip - planning) median {out['overhead_ms_median']:.2f} ms, "
              f"90th percentile {out['overhead_ms_p90']:.2f} ms")
    return 0
