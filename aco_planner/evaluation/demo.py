"""
``python -m aco_planner demo``: the node as a user runs it, end to end.

Starts the node as its own process on the default world with ``config/aco_planner.yaml``,
sends one GetPlan request through ROS, prints the answer's summary, records ``/plan`` and
``/diagnostics`` into a rosbag2 (MCAP) with the ``rosbags`` library, and stops the node with
SIGINT.  While the node starts, runs the paper's protocol in this process (the core, no ROS:
the paper preset, the improved and the conventional ACO, ``--paper-seeds`` seeds each); then
writes one PNG: the node's path on the world, the node's convergence with its planning time,
and the paper preset's convergence of both variants.
"""

import argparse
import os
from pathlib import Path as FsPath
import random
import shutil
import sys


ROOT = FsPath(__file__).resolve().parents[2]


def main(argv=None) -> int:
    """Run the demo; returns 0 when the node answered with a path and exited cleanly."""
    parser = argparse.ArgumentParser(prog='python -m aco_planner demo', description=__doc__)
    parser.add_argument('--out', default='out', help='output directory (default: out)')
    parser.add_argument('--params-file', default=str(ROOT / 'config' / 'aco_planner.yaml'))
    parser.add_argument('--start', nargs=3, type=float, default=[0.0, 10.0, 0.0])
    parser.add_argument('--goal', nargs=3, type=float, default=[20.0, 8.0, 0.0])
    parser.add_argument('--paper-seeds', type=int, default=10,
                        help="seeds per variant of the paper preset's convergence panel "
                             "(default 10, as the paper's Table 2; 0: no such panel)")
    args = parser.parse_args(argv)
    if args.paper_seeds < 0:
        parser.error(f'--paper-seeds must be >= 0, got {args.paper_seeds}')

    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from ..ros.conversions import path_points
    from ..ros.ros_client import diag_values, MSG_TYPES, NodeProcess, PlanClient, use_ros_env, \
        write_bag
    import rclpy

    out = FsPath(args.out)
    out.mkdir(parents=True, exist_ok=True)
    domain = int(os.environ.get('ROS_DOMAIN_ID', random.randint(100, 199)))
    env = use_ros_env(domain)                # this process is the client
    log = out / 'node.log'
    topics = ('/plan', '/diagnostics', '/aco_planner/convergence')
    with NodeProcess(['--params-file', args.params_file], log_path=log, env=env) as node:
        # the paper preset's runs while the node starts (on a first start it compiles its
        # loops for half a minute and more, in its own process)
        paper = _paper_convergence(args.paper_seeds) if args.paper_seeds else None
        rclpy.init()
        client = PlanClient(record=topics)
        try:
            if not client.wait_for_service(60.0):
                print(f'error: the node did not offer its service (see {log})', file=sys.stderr)
                return 1
            # the answer's topics are volatile: their publishers matched before the call
            client.wait_for_publishers(('/diagnostics', '/aco_planner/convergence'), 10.0)
            path, seconds = client.call(args.start, args.goal)
            client.wait_for('/diagnostics', 1, 5.0)
            client.wait_for('/aco_planner/convergence', 1, 5.0)
            client.spin_for(0.2)
        finally:
            client.close()
            rclpy.try_shutdown()
        code, stop_s = node.stop()
    if path is None:
        print('error: no answer from the node', file=sys.stderr)
        return 1
    if not client.received['/diagnostics']:
        print(f'error: no /diagnostics from the node after its answer (see {log})',
              file=sys.stderr)
        return 1
    diag = diag_values(deserialize_message(client.received['/diagnostics'][-1][1],
                                           DiagnosticArray))
    conv = client.received['/aco_planner/convergence']
    history = (list(deserialize_message(conv[-1][1], Float64MultiArray).data) if conv else [])
    pts = path_points(path)
    print(f"status {diag.get('status')} ({diag.get('error_code')}), {len(pts)} poses in "
          f'{path.header.frame_id!r}')
    print(f"length {diag.get('length')} m, layered optimum {diag.get('optimum')} m, gap "
          f"{diag.get('gap_percent')} %, {diag.get('iterations')} iterations (best at "
          f"{diag.get('best_iteration')}), {diag.get('dead_ants')} dead ants")
    print(f"planning {diag.get('planning_time_ms')} ms in the node, round trip "
          f'{1e3 * seconds:.1f} ms; world {diag.get("world_source")} revision '
          f"{diag.get('world_revision')}")
    png = out / 'plan.png'
    _plot(pts, history, diag, paper, png)
    bag = out / 'plan_bag'
    if bag.exists():
        shutil.rmtree(bag)
    write_bag(bag, {t: client.received[t] for t in ('/plan', '/diagnostics')}, MSG_TYPES)
    print(f'wrote {png} and {bag} (MCAP: /plan {len(client.received["/plan"])} message(s), '
          f'/diagnostics {len(client.received["/diagnostics"])})')
    print(f'node stopped by SIGINT: exit code {code} after {stop_s:.2f} s')
    return 0 if (len(pts) and code == 0) else 1


def _paper_convergence(seeds):
    """Run the paper preset's improved and conventional ACO (Table 2's protocol) in-process."""
    import statistics
    import time

    from ..core.params import PlannerConfig
    from ..core.planner import Planner
    from ..core.world.spec import bundled_world_path
    from ..core.world.files import load_world
    from .reproduce import run_variants
    t0 = time.perf_counter()
    # a first start compiles the loops inside the first plan: a limit that leaves it room
    cfg = PlannerConfig.preset('paper', ants=20, iterations=100, layering='planes',
                               max_planning_time=120.0)
    data = run_variants(Planner(load_world(bundled_world_path()), cfg), cfg, seeds)
    for variant in ('improved', 'conventional'):
        lengths = [v for v in data[variant]['lengths'] if v is not None]
        best_it = statistics.median(data[variant]['iterations'])
        print(f'paper preset, {variant}: median best {statistics.median(lengths):.3f} m '
              f'({len(lengths)}/{seeds} seeds), best found at iteration {best_it:g} (median)'
              if lengths else f'paper preset, {variant}: no path in {seeds} seeds')
    print(f'paper preset: {2 * seeds} plans in {time.perf_counter() - t0:.1f} s (in this '
          'process, no ROS)')
    return data


def _plot(pts, history, diag, paper, filename):
    from ..core.planner import Planner
    from .plotting import pyplot, draw_convergence, draw_path, draw_world
    from .reproduce import draw_variant_convergence
    from ..core.world.spec import bundled_world_path
    from ..core.world.files import load_world
    plt = pyplot()
    planner = Planner(load_world(bundled_world_path()), precompute=False)
    panels = 3 if paper else 2
    fig = plt.figure(figsize=(5.8 * panels, 5.2))
    ax = fig.add_subplot(1, panels, 1, projection='3d')
    draw_world(ax, planner)
    draw_path(ax, pts, label=f"/plan: {diag.get('length')} m")
    ax.set_title(f"aco_planner node: {diag.get('status')}")
    ax.legend(loc='upper left')
    ms = diag.get('planning_time_ms')
    draw_convergence(fig.add_subplot(1, panels, 2), history, optimum=diag.get('optimum') or None,
                     label='best so far (~/convergence)')
    conv = fig.axes[-1]
    if diag.get('length'):
        conv.axhline(float(diag['length']), color='crimson', ls=':', lw=1.5,
                     label=f"/plan after the shortcut: {float(diag['length']):.2f} m")
        conv.legend()
    conv.xaxis.get_major_locator().set_params(integer=True)
    n_it = diag.get('iterations')
    conv.set_title(f"the node's plan (default preset): {n_it} iteration"
                   f"{'' if str(n_it) == '1' else 's'}, {float(ms):.0f} ms" if ms
                   else "the node's plan")
    conv.set_xlim(0.5, max(len(history), 4) + 0.5)
    if paper:
        draw_variant_convergence(fig.add_subplot(1, panels, 3), paper,
                                 paper['improved']['optimum'],
                                 'paper preset (Table 2): improved vs conventional')
    fig.tight_layout()
    fig.savefig(filename, dpi=100)
    plt.close(fig)
