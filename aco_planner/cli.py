"""
Command line of aco_planner: the core called from argparse, never a second implementation.

``python -m aco_planner plan --world FILE ...`` plans once and prints the result;
``python -m aco_planner perf ...`` measures loading and planning on a world.
Every planner parameter of :mod:`aco_planner.core.params` is an option (``--max-lateral-step``,
``--rho``, ...), generated from the schema.
"""

import argparse
import importlib
import json
import sys

from .core.params import PlannerConfig, PRESETS, schema
from .core.world.files import load_world
from .core.world.spec import bundled_world_path, WorldError

EXIT_OK, EXIT_NO_PATH, EXIT_USAGE = 0, 1, 2

# the commands that own their arguments: name -> (module with main(argv), help)
DELEGATED = {
    'node': ('.ros.entry', 'run the ROS 2 node (then: --ros-args -p name:=value, '
                           '--params-file FILE)'),
    'demo': ('.evaluation.demo', 'start the node, call GetPlan through ROS, write a PNG and '
                                 'a rosbag2'),
    'node-bench': ('.evaluation.node_bench', "measure the node's overhead over the core"),
    'reliability': ('.evaluation.reliability', 'bad input, load and fault scenarios, with '
                                               'figures'),
    'bench': ('.evaluation.bench', 'aco_planner against A*, Theta*, RRT* and BIT*'),
    'reproduce': ('.evaluation.reproduce', "the paper's Table 2 and figures on this "
                                           'implementation'),
    'building': ('.evaluation.building', 'a synthetic building scan: load, plan, and the node '
                                         'on its cloud and updates'),
    'movingai': ('.evaluation.movingai', 'whole MovingAI 3D voxel maps against the published '
                                         'optima and a grid-search peer'),
    'mutants': ('.evaluation.mutants', "change one rule of the paper's method at a time and "
                                       'check that the core tests fail'),
    'terrain': ('.evaluation.terrain', 'paths on terrain worlds checked against the world '
                                       "file's function, from the CLI and the node"),
    'clearance': ('.evaluation.clearance', 'a preferred clearance against clearance 0 and a '
                                           'same-cost peer, on a voxel map or the building'),
    'turns': ('.evaluation.turns', 'the minimum turn radius against the plain path: length, '
                                   'radius achieved, turning angles, collisions'),
    'scale': ('.evaluation.scale', 'large mostly empty maps planned corner to corner under an '
                                   'address-space limit: memory, time, refusals'),
}


def add_config_options(parser: argparse.ArgumentParser):
    """Add one option per schema parameter (default: unset, i.e. the preset's value)."""
    group = parser.add_argument_group('planner parameters (defaults: the preset)')
    group.add_argument('--preset', choices=sorted(PRESETS), default='default',
                       help='default: the best measured settings; paper: the paper-faithful ones')
    for name, default, description, meta in schema():
        flag = '--' + name.replace('_', '-')
        kw = {'dest': name, 'default': None, 'help': f'{description} (default {default!r})'}
        if isinstance(default, bool):
            kw['action'] = argparse.BooleanOptionalAction
        elif isinstance(default, tuple):
            kw.update(type=float, nargs=3, metavar=('F0', 'F1', 'F2'))
        elif meta['choices']:
            kw['choices'] = meta['choices']
        else:
            kw['type'] = type(default)
        group.add_argument(flag, **kw)


def config_from_args(args) -> PlannerConfig:
    """Build the PlannerConfig of a preset with the options given on the command line."""
    changes = {}
    for name, default, _, _ in schema():
        value = getattr(args, name, None)
        if value is not None:
            changes[name] = tuple(value) if isinstance(default, tuple) else value
    return PlannerConfig.preset(args.preset, **changes)


def add_world_options(parser: argparse.ArgumentParser):
    """Add the options that override a world file's planning resolution, radius and bounds."""
    group = parser.add_argument_group("world overrides (default: the world file's values)")
    group.add_argument('--resolution', type=float, metavar='M', help='grid spacing [m]')
    group.add_argument('--robot-radius', type=float, metavar='M', help='robot radius [m]')
    group.add_argument('--bounds-min', nargs=3, type=float, metavar=('X', 'Y', 'Z'),
                       help='lower corner of the planning volume [m]')
    group.add_argument('--bounds-max', nargs=3, type=float, metavar=('X', 'Y', 'Z'),
                       help='upper corner of the planning volume [m]')
    group.add_argument('--unknown-is-occupied', action='store_true',
                       help='OctoMap files: treat unknown space as occupied (default: free)')


def world_overrides(args) -> dict:
    """Return the world overrides given on the command line."""
    return {k: getattr(args, k) for k in ('resolution', 'robot_radius', 'bounds_min',
                                          'bounds_max') if getattr(args, k, None) is not None}


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``python -m aco_planner``."""
    parser = argparse.ArgumentParser(prog='python -m aco_planner', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='command', required=True)
    for name, (_, text) in DELEGATED.items():
        sub.add_parser(name, help=text, add_help=False)
    sub.add_parser('params', help='print every parameter at its default (a parameters file, '
                   'or docs/parameters.md with --markdown)', add_help=False)

    plan = sub.add_parser('plan', help='plan one path and print it')
    plan.add_argument('--world', default=None,
                      help='world YAML, MovingAI .3dmap or OctoMap .bt/.ot file (default: '
                           'the bundled paper_terrain world)')
    plan.add_argument('--start', nargs=3, type=float, metavar=('X', 'Y', 'Z'),
                      help="start [m] (default: the world file's)")
    plan.add_argument('--goal', nargs=3, type=float, metavar=('X', 'Y', 'Z'),
                      help="goal [m] (default: the world file's)")
    plan.add_argument('--goal-tolerance', type=float, default=0.0, metavar='M',
                      help='if the goal is occupied, plan to the nearest free grid point within '
                           'this distance [m] (3D; default 0: an occupied goal is refused)')
    plan.add_argument('--json', action='store_true', help='print one JSON object')
    plan.add_argument('--plot', metavar='FILE.png', help='write the world, path and convergence')
    add_world_options(plan)
    add_config_options(plan)

    perf = sub.add_parser('perf', help='measure loading and planning times and path lengths')
    perf.add_argument('--world', default=None,
                      help='world YAML file (default: paper_terrain) or a benchmark world: '
                           'forest, spheres_wall, city21, city41, city81, city101')
    perf.add_argument('--repeats', type=int, default=10, help='timed repetitions (median)')
    perf.add_argument('--seeds', type=int, default=10, help='seeds per variant')
    perf.add_argument('--json', action='store_true', help='print one JSON object')
    perf.add_argument('--ablation', action='store_true',
                      help='instead: switch the departures from the paper on one at a time, '
                           'from the paper preset to the defaults, and print the effects')
    add_world_options(perf)
    add_config_options(perf)
    return parser


def _load(world_arg, args=None):
    """Load a world file, or generate a benchmark world by name (forest, city41, ...)."""
    from .core.world.spec import with_overrides
    from .evaluation.benchworlds import by_name
    overrides = world_overrides(args) if args is not None else {}
    if world_arg and by_name(world_arg) is not None:
        return with_overrides(by_name(world_arg), **overrides)
    return load_world(world_arg if world_arg else bundled_world_path(),
                      unknown_is_occupied=bool(getattr(args, 'unknown_is_occupied', False)),
                      **overrides)


def cmd_plan(args) -> int:
    """Run ``plan``: load the world, plan, print, optionally plot."""
    from .core.budget import WorldTooLarge
    from .core.planner import Planner
    from .core.problem import Problem
    from .core.warmup import warm_for, warm_up
    cfg = config_from_args(args)
    spec = _load(args.world, args)
    try:
        planner = Planner(spec, cfg)
    except WorldTooLarge as exc:           # a map too big for the machine: one line, exit 2
        print(f'aco_planner plan: {exc}', file=sys.stderr)
        return EXIT_USAGE
    # the compiled loops are loaded once per process, as the node does at startup, so that
    # planning_time_s and max_planning_time count the plan, not numba's loading
    warm_up()
    warm_for(planner)
    try:
        problem = Problem(args.start, args.goal, args.goal_tolerance)
    except ValueError as exc:
        print(f'aco_planner plan: {exc}', file=sys.stderr)
        return EXIT_USAGE
    result = planner.solve(problem)
    if args.plot:
        from .evaluation.plotting import plot_result
        plot_result(planner, result, args.plot)
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        print(summary(result, spec.source))
    return EXIT_OK if result.ok else EXIT_NO_PATH


def cmd_params(argv) -> int:
    """Run ``params``: print the parameters file (default) or docs/parameters.md."""
    from .ros.node_config import params_markdown, params_yaml
    parser = argparse.ArgumentParser(prog='aco_planner params',
                                     description='print every parameter at its default')
    parser.add_argument('--markdown', action='store_true',
                        help='the docs/parameters.md table instead of the ROS parameters file')
    args = parser.parse_args(argv)
    print(params_markdown() if args.markdown else params_yaml(), end='')
    return EXIT_OK


def summary(result, source='') -> str:
    """Return a short human-readable account of a result."""
    lines = [f'world: {source}', f'variant: {result.variant}  seed: {result.seed}  '
             f'status: {result.status.value}']
    if result.error:
        lines.append(f'error: {result.error}')
    if result.ok:
        gap = result.gap_percent
        lines.append(f'length: {result.length:.3f} m  optimum: {result.optimum:.3f} m  '
                     f'gap: {gap:.2f} %  points: {len(result.path)}')
        turns = ('' if result.turn_radius_min != result.turn_radius_min else
                 f'  turn radius at least {result.turn_radius_min:.3f} m')
        lines.append(f'dense path: {len(result.dense)} poses at most '
                     f'{result.path_spacing:g} m apart{turns}')
        lines.append(f'iterations: {result.iterations}  best found at: '
                     f'{result.best_iteration}  dead ants: {result.dead_ants}  '
                     f'sweep axis: {result.sweep_axis}  allowed edges: {result.allowed_edges}')
    phases = '  '.join(f'{k} {v * 1e3:.1f} ms' for k, v in result.phase_times_s.items())
    lines.append(f'planning time: {result.planning_time_s * 1e3:.1f} ms  ({phases})')
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Entry point of ``python -m aco_planner``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['node']:
        # the ROS node takes ROS arguments (--ros-args -p name:=value, --params-file F);
        # its entry module handles signals before the node's heavy imports
        from .ros.entry import main as node_main
        return node_main(['aco_planner_node'] + argv[1:])
    if argv[:1] == ['params']:
        return cmd_params(argv[1:])
    if argv[:1] and argv[0] in DELEGATED:
        module = importlib.import_module(DELEGATED[argv[0]][0], __package__)
        return module.main(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == 'plan':
            return cmd_plan(args)
        if args.command == 'perf':
            from .evaluation.perf import run_ablation, run_perf
            run = run_ablation if args.ablation else run_perf
            return run(args, config_from_args(args), _load(args.world, args))
    except (WorldError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    parser.error(f'unknown command {args.command}')
    return EXIT_USAGE
