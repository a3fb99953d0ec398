"""
Load and fault scenarios, as deployed (processes), and ``python -m aco_planner reliability``.

* ``load``: GetPlan calls from several client processes while another process publishes
  world updates (``occupied_cells``) at 10 Hz; once every client has made a third of its
  calls the publisher is killed and a new one takes over.  Every answer must arrive and be
  collision-free in the world it was planned in
  (the node reports the world message's stamp in ``/diagnostics``); the node's resident
  memory is sampled after warm-up and at the end.
* ``kill``: the node is killed in the middle of a plan and restarted; it serves again.
* ``sigint``: SIGINT during a plan ends the node with exit code 0.
* ``timeout``: ``max_planning_time`` against the measured planning time on a large world.

The functions return plain dicts of figures; ``test/evaluation/test_load.py`` asserts on them
and the command prints them, together with the bad-input cases of
:mod:`aco_planner.evaluation.fuzz`.
"""

import argparse
import contextlib
import json
from pathlib import Path
import random
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
LOAD_PARAMS = {'world_file': '', 'bounds_min': [0.0, 0.0, 0.0],
               'bounds_max': [12.0, 12.0, 12.0], 'resolution': 1.0, 'replan_period': 0.0,
               'max_planning_time': 2.0, 'max_queue': 8}
GOAL = (12.0, 6.0, 6.0)


def world_cells(k):
    """Return the occupied cell centres of world update ``k`` (deterministic)."""
    rng = np.random.default_rng(k)
    cells = rng.integers(2, 11, (40, 3)).astype(float)
    return cells[np.linalg.norm(cells - np.array(GOAL), axis=1) > 2.5]


def client_start(client, call):
    """Return the start of one call: unique per (client, call), always free."""
    return (0.0, 1.0 + (call % 10), 1.0 + client + 0.001 * (call // 10))


def _write_params(path, params):
    lines = ['aco_planner:', '  ros__parameters:']
    lines += [f'    {k}: {json.dumps(v)}' for k, v in params.items()]
    Path(path).write_text('\n'.join(lines) + '\n')


def _rss_mib(pid):
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as fh:
            for line in fh:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def publisher_main(first, rate):
    """Publish world updates first, first + 1, ... at ``rate`` Hz (a separate process)."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2

    from ..ros.conversions import points_to_cloud
    rclpy.init()
    node = rclpy.create_node('world_publisher')
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(PointCloud2, '/occupied_cells', qos)
    k = first
    try:
        while rclpy.ok():
            msg = points_to_cloud(world_cells(k), 'map')
            msg.header.stamp.sec = k
            pub.publish(msg)
            k += 1
            time.sleep(1.0 / rate)
    except (KeyboardInterrupt, Exception):  # noqa: BLE001 - killed at the end of the run
        pass
    return 0


def client_main(client, calls, out_path):
    """Make ``calls`` GetPlan calls; write answers and their diagnostics as JSON."""
    import rclpy

    from ..ros.conversions import path_points
    from ..ros.ros_client import diag_values, PlanClient
    rclpy.init()
    c = PlanClient(node_name=f'load_client_{client}', record=('/diagnostics',))
    out = []
    try:
        c.wait_for_service(60.0)
        # the scenario begins once the node has a world: it may start, and the publisher's
        # first update reach it, seconds apart on a loaded machine (not a call of the count)
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            path, _ = c.call((0.0, 0.5, 1.0 + client), GOAL, timeout=30.0)
            if path is not None and path.poses:
                break
            c.spin_for(0.2)
        for j in range(calls):
            if j == calls // 3:
                Path(out_path).with_suffix('.third').touch()    # the restart's cue
            start = client_start(client, j)
            seen = len(c.received['/diagnostics'])      # this call's report comes after
            path, seconds = c.call(start, GOAL, timeout=30.0)
            entry = {'start': start, 'answered': path is not None, 'seconds': seconds,
                     'path': path_points(path).tolist() if path is not None else None}
            key = ','.join(repr(float(v)) for v in start)
            deadline = time.monotonic() + 5.0
            diag = None
            while diag is None and time.monotonic() < deadline:
                diags = c.diagnostics()
                for d in diags[seen:]:
                    v = diag_values(d)
                    if v.get('start') == key:
                        diag = v
                        break
                if diag is None:
                    c.spin_for(0.01)
            entry['diag'] = diag
            out.append(entry)
    finally:
        Path(out_path).write_text(json.dumps(out))
        c.close()
        rclpy.try_shutdown()
    return 0


def _spawn(code, env, log):
    return subprocess.Popen([sys.executable, '-c', code], cwd=str(ROOT), env=env,
                            stdout=log, stderr=subprocess.STDOUT)


def load_scenario(clients=4, calls=125, rate=10.0, workdir=None):
    """Run the load scenario; return its figures (see the module docstring)."""
    from ..core.collision.checker import CollisionWorld
    from ..ros.ros_client import NodeProcess, ros_env
    from ..core.world.spec import Voxels, WorldSpec
    work = Path(workdir or tempfile.mkdtemp(prefix='aco_load_'))
    work.mkdir(parents=True, exist_ok=True)
    env = ros_env(random.randint(100, 199))
    params = work / 'params.yaml'
    _write_params(params, LOAD_PARAMS)
    log = open(work / 'processes.log', 'w', encoding='utf-8')
    pub_code = 'from aco_planner.evaluation.reliability import publisher_main as m; m({}, {})'
    figures = {'clients': clients, 'calls': clients * calls}
    with NodeProcess(['--params-file', str(params)], log_path=work / 'node.log',
                     env=env) as node:
        publisher = _spawn(pub_code.format(0, rate), env, log)
        workers = [_spawn('from aco_planner.evaluation.reliability import client_main as m; '
                          f'm({i}, {calls}, {str(work / f"client{i}.json")!r})', env, log)
                   for i in range(clients)]
        t0 = time.monotonic()
        rss = []
        restarted = False
        cues = [work / f'client{i}.third' for i in range(clients)]
        while any(w.poll() is None for w in workers):
            time.sleep(0.5)
            rss.append((time.monotonic() - t0, _rss_mib(node.proc.pid)))
            if not restarted and all(c.exists() for c in cues):
                publisher.kill()                 # the world publisher dies ...
                publisher.wait()
                time.sleep(1.0)
                publisher = _spawn(pub_code.format(1000, rate), env, log)   # ... and returns
                restarted = True
            if time.monotonic() - t0 > 600:
                break
        for w in workers:
            if w.poll() is None:
                w.kill()
        publisher.kill()
        publisher.wait()
        alive = node.proc.poll() is None
        code, _ = node.stop()
    log.close()
    answers = []
    for i in range(clients):
        f = work / f'client{i}.json'
        answers += json.loads(f.read_text()) if f.exists() else []
    worlds = {}
    wrong, unanswered, stamps, details = 0, 0, set(), []
    for a in answers:
        if not a['answered'] or a['diag'] is None:
            unanswered += 1
            continue
        stamp = a['diag'].get('world_stamp', '')
        stamps.add(stamp)
        if not a['path']:
            wrong += 1                            # start and goal are always free here
            details.append({'why': 'empty path', 'diag': a['diag']})
            continue
        k = int(float(stamp)) if stamp else None
        if k not in worlds:
            obs = (Voxels(centers=world_cells(k), size=1.0),) if k is not None else ()
            worlds[k] = CollisionWorld(WorldSpec(
                bounds_min=tuple(LOAD_PARAMS['bounds_min']),
                bounds_max=tuple(LOAD_PARAMS['bounds_max']), resolution=1.0,
                obstacles=obs))
        pts = np.array(a['path'])
        ok = (np.allclose(pts[0], a['start']) and np.allclose(pts[-1], GOAL)
              and worlds[k].segments_free_reference(pts[:-1], pts[1:]).all())
        wrong += not ok
        if not ok:
            details.append({'why': 'collides or misses its ends', 'path': a['path'],
                            'world_stamp': stamp})
    total = rss[-1][0] if rss else 0.0
    warm = [m for t, m in rss if m is not None and t >= 0.25 * total]   # after warm-up
    figures.update({
        'answers': len(answers), 'unanswered': figures['calls'] - len(answers) + unanswered,
        'wrong_answers': wrong, 'wrong_details': details[:5],
        'worlds_planned_in': len(stamps),
        'worlds_after_publisher_restart': sum(1 for s in stamps if s and float(s) >= 1000),
        'node_alive_at_end': alive, 'node_exit_code': code,
        'rss_after_warmup_mib': warm[0] if warm else None,
        'rss_end_mib': warm[-1] if warm else None,
        'rss_growth_mib': (warm[-1] - warm[0]) if warm else None,
        'rss_peak_above_warmup_mib': (max(warm) - warm[0]) if warm else None,
        'seconds': rss[-1][0] if rss else None, 'workdir': str(work)})
    return figures


SLOW = ['-p', 'replan_period:=0.0', '-p', 'stop_at_optimum:=false',
        '-p', 'stall_iterations:=0', '-p', 'iterations:=1000000',
        '-p', 'max_planning_time:=20.0']     # a plan that runs until something stops it


@contextlib.contextmanager
def _fault_run(workdir, prefix):
    """Yield (work dir, ROS environment, client) for a fault scenario on its own domain."""
    import rclpy
    from rclpy.context import Context

    from ..ros.ros_client import PlanClient, use_ros_env
    work = Path(workdir or tempfile.mkdtemp(prefix=prefix))
    work.mkdir(parents=True, exist_ok=True)
    env = use_ros_env(random.randint(100, 199))
    ctx = Context()
    rclpy.init(context=ctx)
    client = PlanClient(context=ctx, record=())
    try:
        yield work, env, client
    finally:
        client.close()
        rclpy.shutdown(context=ctx)


def _start_long_plan(client):
    client.wait_for_service(60.0)
    future = client.client.call_async(_request())
    client.spin_for(1.0)
    return future


def kill_scenario(workdir=None):
    """Kill the node in the middle of a plan, restart it, and plan again."""
    from ..ros.ros_client import NodeProcess
    out = {}
    with _fault_run(workdir, 'aco_kill_') as (work, env, client):
        with NodeProcess(SLOW, log_path=work / 'node1.log', env=env) as node:
            future = _start_long_plan(client)
            node.proc.kill()                       # killed in the middle of the plan
            node.proc.wait()
            out['killed_mid_plan'] = not future.done()
            client.client.remove_pending_request(future)
        with NodeProcess(['-p', 'replan_period:=0.0'], log_path=work / 'node2.log',
                         env=env) as again:
            out['restarted_service'] = client.wait_for_service(60.0)
            # the killed server may linger in discovery until its lease ends: a client
            # retries a call that got no answer
            t0 = time.monotonic()
            path = None
            while path is None and time.monotonic() - t0 < 90.0:
                path, _ = client.call((0, 10, 0), (20, 8, 0), timeout=5.0)
            out['answer_after_restart'] = path is not None and len(path.poses) > 0
            out['seconds_to_first_answer'] = time.monotonic() - t0
            out['exit_code_after_restart'], _ = again.stop()
    return out


def _request():
    from nav_msgs.srv import GetPlan
    req = GetPlan.Request()
    req.start.header.frame_id = req.goal.header.frame_id = 'map'
    req.start.pose.position.y = 10.0
    req.goal.pose.position.x, req.goal.pose.position.y = 20.0, 8.0
    req.goal.pose.orientation.w = 1.0
    return req


_SHUTDOWN_NOISE = ('[ERROR]', 'Traceback', 'never retrieved', 'InvalidHandle',
                   'context is invalid', 'not published')


def sigint_scenario(workdir=None):
    """SIGINT while a long plan runs, and while idle: exit codes and seconds to exit."""
    from ..ros.ros_client import NodeProcess
    out = {}
    with _fault_run(workdir, 'aco_sigint_') as (work, env, client):
        with NodeProcess(SLOW, log_path=work / 'busy.log', env=env) as node:
            future = _start_long_plan(client)
            out['planning_when_signalled'] = not future.done()
            out['busy_exit_code'], out['busy_exit_s'] = node.stop(timeout=10.0)
            client.client.remove_pending_request(future)
        log = (work / 'busy.log').read_text(errors='replace')
        out['busy_log_noise'] = [line for line in log.splitlines()
                                 if any(w in line for w in _SHUTDOWN_NOISE)]
        with NodeProcess(['-p', 'replan_period:=0.0'], log_path=work / 'idle.log',
                         env=env) as node:
            client.wait_for_service(60.0)
            out['idle_exit_code'], out['idle_exit_s'] = node.stop(timeout=10.0)
    return out


def timeout_scenario(limits=(0.5, 1.0, 2.0)):
    """``max_planning_time`` against the planning time measured on the 81 x 81 x 41 city."""
    from .benchworlds import city
    from ..core.params import PlannerConfig
    from ..core.planner import Planner
    planner = Planner(city(81, 81, 41))
    rows = []
    for limit in limits:
        cfg = PlannerConfig(max_planning_time=limit, stall_iterations=0, iterations=1000000,
                            stop_at_optimum=False)
        res = planner.plan(config=cfg)
        rows.append({'limit_s': limit, 'planning_s': res.planning_time_s,
                     'error_percent': 100 * (res.planning_time_s - limit) / limit,
                     'status': res.status.value, 'has_path': res.ok,
                     'iterations': res.iterations})
    return rows


def fuzz_figures(scale=1.0):
    """Run the bad-input cases of every kind against in-process nodes; return the counts."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    try:
        from .fuzz import run_kind
    except ImportError as exc:       # hypothesis is a test dependency, not a run-time one
        return {'skipped': {'cases': 0, 'crashes': 0, 'failures': 0,
                            'error': f'bad-input cases need hypothesis ({exc}): '
                                     f'pip install hypothesis'}}
    from ..ros.node import AcoPlannerNode
    cases = {'world_file': 600, 'point_cloud': 400, 'marker_array': 400, 'occupancy_grid': 300,
             'get_plan': 200, 'parameter': 300}
    ctx = Context()
    rclpy.init(context=ctx)
    out = {}
    try:
        for kind, n in cases.items():
            params = {'replan_period': 0.0, 'max_markers_per_array': 30,
                      'max_points_per_cloud': 20, 'max_planning_time': 0.3, 'iterations': 20}
            node = AcoPlannerNode(context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in params.items()])
            try:
                counts = run_kind(kind, None if kind == 'world_file' else node,
                                  max(1, int(n * scale)), time_margin=2.0)
                out[kind] = {'cases': sum(counts.values()), 'outcomes': counts,
                             'crashes': node.internal_errors, 'failures': 0}
            except AssertionError as exc:
                out[kind] = {'cases': None, 'crashes': node.internal_errors, 'failures': 1,
                             'error': str(exc)[:300]}
            finally:
                node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    return out


def main(argv=None) -> int:
    """Run every scenario and print the figures; returns 0 when all of them hold."""
    parser = argparse.ArgumentParser(prog='python -m aco_planner reliability',
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--calls', type=int, default=125, help='calls per client (4 clients)')
    parser.add_argument('--json', metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args(argv)
    figures = {'bad_input': fuzz_figures()}
    figures['load'] = load_scenario(calls=args.calls)
    figures['kill'] = kill_scenario()
    figures['sigint'] = sigint_scenario()
    figures['timeout'] = timeout_scenario()
    print("bad input (hypothesis cases fed to the node's callbacks):")
    for kind, f in figures['bad_input'].items():
        print(f"  {kind:<15} cases {f['cases']!s:>5}  crashes {f['crashes']}  property "
              f"failures {f['failures']}  {f.get('outcomes', f.get('error'))}")
    ld = figures['load']
    print(f"load: {ld['calls']} GetPlan calls from {ld['clients']} client processes, world "
          f'updates at 10 Hz, publisher killed and restarted once every client made a third '
          'of its calls:')
    print(f"  answers {ld['answers']}, unanswered {ld['unanswered']}, wrong answers "
          f"{ld['wrong_answers']} (each checked in the world it was planned in), "
          f"{ld['worlds_planned_in']} distinct worlds, "
          f"{ld['worlds_after_publisher_restart']} from the restarted publisher")
    print(f"  node alive at the end: {ld['node_alive_at_end']}, SIGINT exit code "
          f"{ld['node_exit_code']}; resident memory {ld['rss_after_warmup_mib']:.1f} MiB after "
          f"warm-up, {ld['rss_end_mib']:.1f} MiB at the end, growth "
          f"{ld['rss_growth_mib']:.1f} MiB (peak {ld['rss_peak_above_warmup_mib']:.1f} MiB above "
          f"the warm-up sample); {ld['seconds']:.0f} s")
    k = figures['kill']
    print(f"kill: killed mid-plan {k['killed_mid_plan']}, restarted {k['restarted_service']}, "
          f"answer after restart {k['answer_after_restart']}")
    s = figures['sigint']
    print(f"sigint: during a plan exit code {s['busy_exit_code']} in {s['busy_exit_s']:.2f} s; "
          f"idle exit code {s['idle_exit_code']} in {s['idle_exit_s']:.2f} s")
    print('timeout (city 81x81x41):')
    for r in figures['timeout']:
        print(f"  max_planning_time {r['limit_s']:.1f} s: planned {r['planning_s']:.3f} s "
              f"({r['error_percent']:+.1f} %), {r['status']}, path {r['has_path']}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))
    ok = (all(f['failures'] == 0 and f['crashes'] == 0 for f in figures['bad_input'].values())
          and ld['unanswered'] == 0 and ld['wrong_answers'] == 0 and ld['node_alive_at_end']
          and k['answer_after_restart'] and s['busy_exit_code'] == 0
          and s['idle_exit_code'] == 0)
    return 0 if ok else 1
