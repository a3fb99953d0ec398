"""
``python -m aco_planner terrain``: the planned paths against the terrain the world file writes.

For the paper world and two made terrains (steep narrow peaks between lattice points, a ridge
that the straight line grazes), every variant and layering, ``--seeds`` seeds: the plan the
command line makes (the core's ``Planner.plan``), and with ``--node`` the node's GetPlan
answer (one node process a world, its ``variant`` and ``seed`` set through its parameter
service), each checked against the world file's function h(x, y) at points every ``--step``
metres along every segment.  Prints the count of paths that go more than 1e-6 m under h and
the lowest clearance z - h found.  A measurement, not a test.
"""

import argparse
import math
import os
from pathlib import Path as FsPath
import random
import sys
import tempfile

import numpy as np
import yaml

ROOT = FsPath(__file__).resolve().parents[2]
CONTACT = 1e-6       # [m] the world format's contact tolerance: ground points are free

STEEP = [{'center': [6.5, 10.4], 'height': 6.0, 'sigma': 0.6},
         {'center': [10.5, 9.6], 'height': 8.0, 'sigma': 0.45},
         {'center': [14.4, 10.5], 'height': 5.0, 'sigma': 0.7}]
RIDGE = [{'center': [10.0, 1.5 * k], 'height': 4.0, 'sigma': 1.3} for k in range(14)]


def made_worlds():
    """Return {name: world mapping} of the made terrains (start and goal on the ground)."""
    def world(peaks, start, goal):
        return {'bounds': {'min': [0, 0, 0], 'max': [20, 20, 12]}, 'resolution': 1.0,
                'start': start, 'goal': goal,
                'obstacles': [{'type': 'terrain', 'floor': 0.5, 'peaks': peaks}]}
    return {'steep': world(STEEP, [0.0, 10.0, 0.0], [20.0, 10.0, 0.0]),
            'ridge': world(RIDGE, [0.0, 9.0, 0.0], [20.0, 11.0, 0.0])}


def function_height(entry, x, y):
    """h(x, y) of a world file's terrain entry, as the format defines it."""
    h = np.zeros(np.shape(x))
    for p in entry['peaks']:
        (cx, cy), a, s = p['center'], p['height'], p['sigma']
        h = h + a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * s * s))
    return np.where(h < entry.get('floor', 0.5), 0.0, h)


def lowest_clearance(path, entries, step):
    """Return the least z - h over points every ``step`` m along ``path`` [m] (inf: none)."""
    path = np.asarray(path, float).reshape(-1, 3)
    worst = math.inf
    for a, b in zip(path[:-1], path[1:]):
        n = max(2, int(math.ceil(np.linalg.norm(b - a) / step)) + 1)
        q = a + (b - a) * np.linspace(0.0, 1.0, n)[:, None]
        for entry in entries:
            low = q[:, 2] - function_height(entry, q[:, 0], q[:, 1])
            worst = min(worst, float(np.min(low)))
    return worst


def _core_paths(spec, seeds):
    from ..core.params import PlannerConfig
    from ..core.planner import Planner
    planner = Planner(spec)
    for layering in ('planes', 'geodesic'):
        for variant in ('improved', 'conventional', 'exact'):
            for seed in range(seeds):
                res = planner.plan(config=PlannerConfig(seed=seed, variant=variant,
                                                        layering=layering))
                yield f'{layering} {variant}', res.path if res.ok else None


def _node_paths(world_file, start, goal, seeds, log):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    import rclpy

    from ..ros.conversions import path_points
    from ..ros.ros_client import NodeProcess, PlanClient, use_ros_env
    env = use_ros_env(int(os.environ.get('ROS_DOMAIN_ID', random.randint(100, 199))))
    with NodeProcess(['-p', f'world_file:={world_file}'], log_path=log, env=env) as node:
        rclpy.init()
        client = PlanClient()
        params = client.node.create_client(SetParameters, '/aco_planner/set_parameters')
        try:
            if not client.wait_for_service(60.0):
                raise RuntimeError(f'the node did not offer its service (see {log})')
            for layering in ('planes', 'geodesic'):
                for variant in ('improved', 'conventional', 'exact'):
                    for seed in range(seeds):
                        req = SetParameters.Request()
                        for name, value in (('layering', layering), ('variant', variant)):
                            req.parameters.append(Parameter(name=name, value=ParameterValue(
                                type=ParameterType.PARAMETER_STRING, string_value=value)))
                        req.parameters.append(Parameter(name='seed', value=ParameterValue(
                            type=ParameterType.PARAMETER_INTEGER, integer_value=seed)))
                        future = params.call_async(req)
                        client.wait_until(future.done, 10.0)
                        if not future.done() or not all(r.successful for r in
                                                        future.result().results):
                            raise RuntimeError(f'setting {variant} seed {seed} failed')
                        path, _ = client.call(start, goal)
                        pts = path_points(path) if path is not None else np.zeros((0, 3))
                        yield f'{layering} {variant}', pts if len(pts) else None
        finally:
            client.close()
            rclpy.try_shutdown()
        node.stop()


def main(argv=None) -> int:
    """Plan and check; print one row per world, source, layering and variant; returns 0."""
    parser = argparse.ArgumentParser(prog='python -m aco_planner terrain', description=__doc__)
    parser.add_argument('--seeds', type=int, default=10, help='seeds per variant (default 10)')
    parser.add_argument('--step', type=float, default=0.01,
                        help='sampling step along each segment [m] (default 0.01)')
    parser.add_argument('--node', action='store_true',
                        help="also check the node's GetPlan answers (ROS 2)")
    args = parser.parse_args(argv)
    if args.seeds < 1 or not args.step > 0:
        parser.error('--seeds must be >= 1 and --step > 0')
    from ..core.world.spec import parse_world
    from ..core.world.files import load_world
    worlds = {'paper_terrain': yaml.safe_load(open(ROOT / 'config' / 'worlds' /
                                                   'paper_terrain.yaml'))}
    worlds.update(made_worlds())
    print(f'{"world":<14} {"source":<5} {"layering variant":<22} {"paths":>5} '
          f'{"below h":>7} {"lowest z - h [m]":>17}')
    total_below = 0
    with tempfile.TemporaryDirectory(prefix='aco_terrain_') as tmp:
        for name, data in worlds.items():
            path = FsPath(tmp) / f'{name}.yaml'
            path.write_text(yaml.safe_dump(data))
            spec = load_world(path) if name == 'paper_terrain' else parse_world(data,
                                                                                str(path))
            entries = [o for o in data['obstacles'] if o['type'] == 'terrain']
            sources = [('cli', _core_paths(spec, args.seeds))]
            if args.node:
                sources.append(('node', _node_paths(str(path), spec.start, spec.goal,
                                                    args.seeds, FsPath(tmp) / 'node.log')))
            for source, paths in sources:
                rows = {}
                for label, pts in paths:
                    row = rows.setdefault(label, [0, 0, math.inf])
                    if pts is None:
                        continue
                    low = lowest_clearance(pts, entries, args.step)
                    row[0] += 1
                    row[1] += low < -CONTACT
                    row[2] = min(row[2], low)
                for label, (n, below, low) in rows.items():
                    total_below += below
                    print(f'{name:<14} {source:<5} {label:<22} {n:>5} {below:>7} '
                          f'{low:>17.6f}')
                    sys.stdout.flush()
    print(f'paths below the function: {total_below}')
    return 0
