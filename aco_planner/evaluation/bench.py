"""
``python -m aco_planner bench``: aco_planner against the planners users would pick instead.

On each world of :mod:`aco_planner.evaluation.benchworlds` (the paper world, a forest,
floating spheres and a wall, and the city scaling series): aco_planner with its defaults
over ``--seeds`` seeds, the exact layered planner, aco_planner with path shortcutting, A* and
Theta* on the same grid occupancy (``pathfinding3d``), and OMPL's RRT* and BIT* (``ompl``)
with a validity checker backed by the same FCL world at 0.5 s and 2 s.  Every path is checked
collision-free with FCL and the robot radius before its length counts.  The scaling series is
also planned in a fresh process each, to measure its peak memory.

Writes ``bench.md``, ``bench.json``, ``scaling.png`` (time against grid points, log-log) and
``length_time.png`` into ``--out``.  The peers (``pathfinding3d``, ``ompl``) are the optional
``bench`` dependencies (``requirements-bench.txt``); planners whose package is missing are
skipped with a note.
"""

import argparse
import json
from pathlib import Path
import statistics
import sys
import time

import numpy as np

from ..core.params import PlannerConfig
from ..core.planner import path_length, Planner


def _bar(i, n, label):
    width = 30
    done = int(width * i / max(n, 1))
    sys.stderr.write(f'\r[{"#" * done}{"." * (width - done)}] {i}/{n} {label[:48]:<48}')
    sys.stderr.flush()
    if i >= n:
        sys.stderr.write('\n')


def check_path(planner, path):
    """Return whether every segment of ``path`` is free (FCL, the robot radius)."""
    path = np.asarray(path, float).reshape(-1, 3)
    if len(path) < 2:
        return False
    inside = np.all([planner.spec.contains(p) for p in path])
    return bool(inside and planner.collision.segments_free(path[:-1], path[1:]).all())


def run_grid_search(planner, kind, time_limit):
    """Run A* or Theta* (pathfinding3d) on the free-point grid; return (path, s, note)."""
    from pathfinding3d.core.diagonal_movement import DiagonalMovement
    from pathfinding3d.core.grid import Grid
    from pathfinding3d.finder.a_star import AStarFinder
    from pathfinding3d.finder.theta_star import ThetaStarFinder
    spec = planner.spec
    s = planner.snap(spec.start)
    g = planner.snap(spec.goal)
    t0 = time.perf_counter()
    grid = Grid(matrix=planner.point_free.astype(np.int8))
    finder = (AStarFinder if kind == 'A*' else ThetaStarFinder)(
        diagonal_movement=DiagonalMovement.only_when_no_obstacle, time_limit=time_limit)
    try:
        nodes, _ = finder.find_path(grid.node(*map(int, s)), grid.node(*map(int, g)), grid)
    except Exception as exc:  # noqa: BLE001 - the library raises on its time limit
        return [], time.perf_counter() - t0, f'{type(exc).__name__}'
    seconds = time.perf_counter() - t0
    if not nodes:
        return [], seconds, 'no path'
    pts = planner.grid.point(np.array([[n.x, n.y, n.z] for n in nodes]))
    return np.vstack([spec.start, pts, spec.goal]), seconds, ''


_OMPL_SEEDED = []


def run_ompl(planner, kind, budget, seed):
    """RRT* or BIT* (OMPL) in R^3 with the FCL sphere check; returns (path, seconds, note)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou
    ou.setLogLevel(ou.LOG_WARN)
    spec = planner.spec
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for i in range(3):
        bounds.setLow(i, float(spec.bounds_min[i]))
        bounds.setHigh(i, float(spec.bounds_max[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    collision = planner.collision

    def valid(state):
        return collision.point_free((state[0], state[1], state[2]))
    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    extent = float(np.linalg.norm(np.subtract(spec.bounds_max, spec.bounds_min)))
    si.setStateValidityCheckingResolution(min(0.25 * spec.resolution / extent, 0.05))
    start, goal = space.allocState(), space.allocState()
    for i in range(3):
        start[i], goal[i] = float(spec.start[i]), float(spec.goal[i])
    ss.setStartAndGoalStates(start, goal)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setPlanner(og.RRTstar(si) if kind == 'RRT*' else og.BITstar(si))
    if not _OMPL_SEEDED:
        # OMPL takes a seed only before its first random number in a process: the runs of
        # one bench are one seeded sequence, so a repeated bench draws the same samples
        ou.RNG.setSeed(1)
        _OMPL_SEEDED.append(True)
    t0 = time.perf_counter()
    solved = ss.solve(float(budget))
    seconds = time.perf_counter() - t0
    if not solved or not ss.haveExactSolutionPath():
        return [], seconds, 'no exact solution'
    path = ss.getSolutionPath()
    pts = [[path.getState(i)[j] for j in range(3)] for i in range(path.getStateCount())]
    return np.array(pts), seconds, ''


_CHILD = """
import json, sys, time
# a forked child starts with its parent's resident-set high-water mark: reset it (Linux)
with open('/proc/self/clear_refs', 'w') as fh:
    fh.write('5')
from aco_planner.evaluation.benchworlds import city
from aco_planner.core.planner import Planner
spec = city(*json.loads(sys.argv[1]))
t0 = time.perf_counter()
planner = Planner(spec)
load = time.perf_counter() - t0
res = planner.plan()
hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM:')][0]
print(json.dumps({'load_s': load, 'plan_s': res.planning_time_s,
                  'peak_rss_mib': int(hwm.split()[1]) / 1024.0,
                  'length': res.length, 'optimum': res.optimum}))
"""


def scaling_in_fresh_process(size):
    """Load and plan one city of ``size`` in a new interpreter: times and peak memory."""
    import subprocess
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, '-c', _CHILD, json.dumps(list(size))], cwd=root,
                         capture_output=True, text=True, timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    """Run the benchmark; returns 0."""
    parser = argparse.ArgumentParser(prog='python -m aco_planner bench', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--quick', action='store_true',
                        help='the smallest worlds, fewer seeds, short budgets (seconds)')
    parser.add_argument('--out', default='out/bench')
    parser.add_argument('--seeds', type=int, default=None, help='aco_planner seeds (10)')
    parser.add_argument('--ompl-seeds', type=int, default=None, help='OMPL seeds (3)')
    parser.add_argument('--grid-time-limit', type=float, default=60.0,
                        help='time limit of A* and Theta* [s]')
    args = parser.parse_args(argv)
    from .benchworlds import SCALING, suite
    seeds = args.seeds or (2 if args.quick else 10)
    ompl_seeds = args.ompl_seeds or (1 if args.quick else 3)
    budgets = (0.2,) if args.quick else (0.5, 2.0)
    worlds = suite(quick=args.quick)
    peers = []
    try:
        import pathfinding3d  # noqa: F401
        peers += ['A*', 'Theta*']
    except ImportError:
        print('note: pathfinding3d not installed, A* and Theta* skipped', file=sys.stderr)
    try:
        import ompl  # noqa: F401
        peers += ['RRT*', 'BIT*']
    except ImportError:
        print('note: ompl not installed, RRT* and BIT* skipped', file=sys.stderr)
    n_grid = sum(p in ('A*', 'Theta*') for p in peers)
    n_ompl = sum(p in ('RRT*', 'BIT*') for p in peers) * len(budgets) * ompl_seeds
    total = len(worlds) * (1 + 2 * seeds + 1 + n_grid + n_ompl)
    done = [0]

    def tick(label):
        done[0] += 1
        _bar(done[0], total, label)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, records = [], []
    for name, spec, scaling in worlds:
        t0 = time.perf_counter()
        planner = Planner(spec, PlannerConfig())
        load_s = time.perf_counter() - t0
        tick(f'{name}: load')
        opt = planner.plan(config=PlannerConfig(variant='exact', shortcut=False))  # the optimum
        optimum = opt.optimum
        tick(f'{name}: exact')

        def record(planner_name, path, seconds, note='', extra=None):
            ok = check_path(planner, path) if len(path) else False
            if len(path) and not ok:
                note = note or 'path fails the FCL check'
            length = path_length(np.asarray(path, float).reshape(-1, 3)) if ok else None
            rec = {'world': name, 'grid_points': planner.grid.size, 'planner': planner_name,
                   'length': length, 'time_s': seconds,
                   'collision_free': ok, 'solved': bool(len(path)), 'note': note}
            rec.update(extra or {})
            records.append(rec)
            return rec

        record('exact layered', opt.path, opt.planning_time_s)
        for label, cfg in (('aco_planner', PlannerConfig(shortcut=False)),
                           ('aco_planner + shortcut', PlannerConfig(shortcut=True))):
            for s in range(seeds):
                r = planner.plan(config=cfg.replace(seed=s))
                record(label, r.path, r.planning_time_s, r.status.value if not r.ok else '',
                       {'seed': s, 'load_s': load_s, 'iterations': r.iterations})
                tick(f'{name}: {label} seed {s}')
        for peer in peers:
            if peer in ('A*', 'Theta*'):
                path, sec, note = run_grid_search(planner, peer, args.grid_time_limit)
                record(peer, path, sec, note)
                tick(f'{name}: {peer}')
                continue
            for budget in budgets:
                for s in range(ompl_seeds):
                    path, sec, note = run_ompl(planner, peer, budget, s)
                    record(f'{peer} {budget:g} s', path, sec, note, {'seed': s})
                    tick(f'{name}: {peer} {budget:g} s seed {s}')
        rows.append({'world': name, 'grid_points': planner.grid.size,
                     'grid_shape': list(planner.grid.shape), 'optimum': optimum,
                     'load_s': load_s, 'scaling': scaling})
    scaling = []
    if not args.quick:
        for size in SCALING:
            scaling.append({'shape': list(size), 'grid_points': int(np.prod(size)),
                            **scaling_in_fresh_process(size)})
    summary = summarise(records, rows)
    (out / 'bench.json').write_text(json.dumps({'worlds': rows, 'runs': records,
                                                'summary': summary, 'scaling': scaling},
                                               indent=1))
    md = markdown(summary, rows, scaling, seeds, ompl_seeds)
    (out / 'bench.md').write_text(md)
    plot(summary, rows, records, out)
    print(md)
    print(f'wrote {out}/bench.md, bench.json, scaling.png, length_time.png')
    return 0


def summarise(records, rows):
    """Group runs by (world, planner): median and best length, median time, solved counts."""
    groups = {}
    for r in records:
        groups.setdefault((r['world'], r['planner']), []).append(r)
    out = []
    opt = {w['world']: w['optimum'] for w in rows}
    for (world, name), rs in groups.items():
        lens = [r['length'] for r in rs if r['length'] is not None]
        med = statistics.median(lens) if lens else None
        out.append({'world': world, 'planner': name, 'runs': len(rs),
                    'collision_free': sum(r['collision_free'] for r in rs),
                    'solved': sum(r['solved'] for r in rs),
                    'median_length': med, 'best_length': min(lens) if lens else None,
                    'median_time_s': statistics.median(r['time_s'] for r in rs),
                    'gap_percent': (100 * (med - opt[world]) / opt[world]
                                    if med is not None and opt[world] else None),
                    'grid_points': rs[0]['grid_points'],
                    'notes': sorted({r['note'] for r in rs if r['note']})})
    return out


def markdown(summary, rows, scaling, seeds, ompl_seeds):
    """Return the benchmark as Markdown."""
    lines = [f'aco_planner: defaults, {seeds} seeds; OMPL: {ompl_seeds} seeds per budget; '
             'length = median of the collision-free paths (best in brackets); gap to the '
             'exact layered optimum; collision-free = paths that pass the FCL check / runs.',
             '', '| world | grid points | planner | length [m] | gap | time | '
             'collision-free |', '|---|---|---|---|---|---|---|']
    for s in summary:
        length = ('-' if s['median_length'] is None else
                  f'{s["median_length"]:.2f} ({s["best_length"]:.2f})')
        gap = '-' if s['gap_percent'] is None else f'{s["gap_percent"]:+.1f} %'
        t = s['median_time_s']
        tt = f'{1e3 * t:.0f} ms' if t < 1 else f'{t:.2f} s'
        note = f' ({", ".join(s["notes"])})' if s['notes'] else ''
        lines.append(f'| {s["world"]} | {s["grid_points"]} | {s["planner"]} | {length} | {gap} '
                     f'| {tt} | {s["collision_free"]}/{s["runs"]}{note} |')
    lines += ['', '| world | grid | load (Allowed sets included) |', '|---|---|---|']
    for w in rows:
        lines.append(f'| {w["world"]} | {"x".join(map(str, w["grid_shape"]))} | '
                     f'{w["load_s"]:.2f} s |')
    if scaling:
        lines += ['', 'Scaling series, each in a fresh process (one plan, seed 0):', '',
                  '| grid | points | load | plan | peak memory | gap |',
                  '|---|---|---|---|---|---|']
        for s in scaling:
            gap = 100 * (s['length'] - s['optimum']) / s['optimum']
            lines.append(f'| {"x".join(map(str, s["shape"]))} | {s["grid_points"]} | '
                         f'{s["load_s"]:.2f} s | {s["plan_s"]:.2f} s | '
                         f'{s["peak_rss_mib"]:.0f} MiB | {gap:+.1f} % |')
    return '\n'.join(lines) + '\n'


def plot(summary, rows, records, out):
    """Write scaling.png (log-log time against grid points) and length_time.png."""
    from .plotting import pyplot
    plt = pyplot()
    scal = {w['world'] for w in rows if w['scaling']}
    fig, ax = plt.subplots(figsize=(7, 4.6))
    names = sorted({s['planner'] for s in summary})
    for name in names:
        pts = sorted((s['grid_points'], s['median_time_s']) for s in summary
                     if s['planner'] == name and s['world'] in scal)
        if len(pts) > 1:
            ax.loglog(*zip(*pts), '-o', label=name, ms=4)
    loads = sorted((w['grid_points'], w['load_s']) for w in rows if w['scaling'])
    if len(loads) > 1:
        ax.loglog(*zip(*loads), 'k--', label='aco_planner load (Allowed sets)')
        x = np.array([p[0] for p in loads], float)
        ax.loglog(x, loads[-1][1] * x / x[-1], ':', color='0.5', label='linear in grid points')
    ax.set_xlabel('grid points')
    ax.set_ylabel('median time [s]')
    ax.set_title('City scaling series')
    ax.grid(alpha=0.3, which='both')
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / 'scaling.png', dpi=100)
    plt.close(fig)
    worlds = [w['world'] for w in rows]
    cols = min(3, len(worlds))
    nrow = (len(worlds) + cols - 1) // cols
    fig, axes = plt.subplots(nrow, cols, figsize=(4.2 * cols, 3.4 * nrow), squeeze=False)
    for ax, world in zip(axes.ravel(), worlds):
        for name in names:
            rs = [r for r in records if r['world'] == world and r['planner'] == name
                  and r['length'] is not None]
            if rs:
                ax.scatter([r['time_s'] for r in rs], [r['length'] for r in rs], s=14,
                           label=name)
        ax.set_xscale('log')
        ax.set_title(world, fontsize=9)
        ax.set_xlabel('time [s]', fontsize=8)
        ax.set_ylabel('length [m]', fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(worlds):]:
        ax.axis('off')
    axes.ravel()[0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / 'length_time.png', dpi=100)
    plt.close(fig)
