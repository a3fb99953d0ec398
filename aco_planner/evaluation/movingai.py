"""
``python -m aco_planner movingai MAP.3dmap``: the MovingAI 3D voxel benchmark, whole maps.

Loads the whole map once, plans a sample of its scenarios spread over their lengths (the
scenarios sorted by published optimal length and cut into ``--n`` equal groups, one drawn
from each with ``--seed``), checks every returned path collision-free with the exact voxel
test, and prints, and writes to ``--out`` (``MAP.md``, ``MAP.json``, ``MAP.png``):

* the share of scenarios with a path;
* length / published optimum (median, 95th percentile, max); the published optimum is the
  26-connected grid optimum without corner cutting, so any-angle paths may be shorter;
* the ACO's gap to the exact optimum of its own graph (its path in the graph, before the
  shortcut), and the share within 2 %;
* load time and per-query plan time (median, 95th percentile, max), the compiled loops
  loaded before (:func:`~aco_planner.core.warmup.warm_up`), as the node does at startup;
* the peer on the same queries, the planner a user would pick instead: a compiled grid A*
  (26-connected, the benchmark's corner rule, octile heuristic, flat arrays reused across
  queries) followed by a greedy line-of-sight shortcut with the same exact voxel test
  (:mod:`aco_planner.evaluation.astar_peer`); its grid lengths equal the published optima
  (checked), and the figures are per query: the ACO's time / the peer's, and the ACO's
  length / the peer's shortened length (median, 95th percentile, max), and the share of
  queries where the ACO's path is shorter, and the ACO's time split into the build's steps
  (the race for the shortest grid route, the corridor's searches, the Allowed rows) and
  what follows it (the colony, the exact optimum, the shortcut), each / the peer's whole
  query.  Queries alternate between the two, in the same process;
* with ``--any-angle``, the any-angle reference on the same queries: Theta* on the same grid
  and corner rule (a point takes its predecessor's parent when that sees it), shortened by
  the planner's own shortcut (:meth:`~aco_planner.evaluation.astar_peer.AStarShortcut.
  any_angle`): its length / the peer's, the ACO's length / its, and the time ratio.  It is
  not a planner to beat on time (it checks a line of sight for every neighbour it opens),
  but a measure of how short paths on this grid get when the route is chosen by Euclidean
  rather than grid length;
* with ``--finer F``, after the timed queries, the any-angle reference on a crop of the map
  around each query at the map's resolution and F times finer
  (:func:`~aco_planner.evaluation.finer.finer_reference`): what paths gain by bending between
  the grid's points (fine / coarse, and each against the peer), on the queries whose fine
  crop fits in memory.

The map files are not part of the repository: give their paths (the test suite reads the
two maps of ``../shared/data/movingai`` when they are there).
"""

import argparse
import json
from pathlib import Path
import resource
import sys
import time

import numpy as np

from .astar_peer import AStarShortcut, path_length
from .finer import finer_reference
from ..core.params import PlannerConfig
from ..core.planner import Planner
from ..core.problem import Problem
from ..core.warmup import warm_for, warm_up
from ..core.world.mapfiles import load_3dmap, load_3dscen


def sample_scenarios(scenarios, n, seed):
    """Return ``n`` scenarios spread over the published lengths (one per length group)."""
    order = sorted(range(len(scenarios)), key=lambda i: scenarios[i].optimal_length)
    rng = np.random.default_rng(seed)
    groups = np.array_split(np.array(order), min(n, len(order)))
    return [scenarios[int(rng.choice(g))] for g in groups if len(g)]


def tile_map(map_path, reps, out_dir, pairs=300, seed=0):
    """
    Write a larger map: ``map_path`` tiled ``reps`` (nx, ny, nz) times, with scenarios.

    The scenarios are ``pairs`` random pairs of free voxels (uniform over the map, plus the
    pairs of opposite corner regions, so that the longest routes are among them); their
    optimal lengths come from the A* peer (the benchmark's 26-connected rule), and pairs
    that no route joins are dropped.  Returns the paths of the ``.3dmap`` and ``.3dscen``.
    """
    from ..core.world.mapfiles import save_3dmap
    from ..core.world.spec import Voxels, WorldSpec
    map_path, out_dir = Path(map_path), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    spec = load_3dmap(map_path)
    dims = np.array([int(round(b)) + 1 for b in spec.bounds_max])
    cells = np.vstack([o.centers for o in spec.obstacles])
    shifts = np.array([(i, j, k) for i in range(reps[0]) for j in range(reps[1])
                       for k in range(reps[2])]) * dims
    big = np.vstack([cells + sh for sh in shifts])
    big_dims = dims * np.asarray(reps)
    tiled = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=tuple(float(d - 1) for d in big_dims),
                      resolution=1.0, obstacles=(Voxels(big, 1.0),))
    name = f'{map_path.stem}_{reps[0]}x{reps[1]}x{reps[2]}'
    out_map = out_dir / f'{name}.3dmap'
    save_3dmap(tiled, out_map)
    peer = AStarShortcut(tiled)
    rng = np.random.default_rng(seed)
    free3 = peer.free.reshape(tuple(int(d) for d in big_dims))
    lines = ['version 1', out_map.name]
    corner = big_dims // 4

    def draw(lo, hi):
        """Return a free voxel drawn uniformly from the box lo..hi - 1 (None if none is found)."""
        for _ in range(10_000):
            p = rng.integers(lo, hi)
            if free3[tuple(p)]:
                return p
        return None

    for t in range(pairs):
        if t % 4 == 0:      # far corners: among the longest routes of the map
            a, b = draw(np.zeros(3, int), corner), draw(big_dims - corner, big_dims)
        else:
            a, b = draw(np.zeros(3, int), big_dims), draw(np.zeros(3, int), big_dims)
        if a is None or b is None:
            continue
        grid_path, _ = peer.plan(a.astype(float), b.astype(float))
        if len(grid_path) == 0 or np.array_equal(a, b):
            continue
        length = path_length(grid_path)
        d = np.sort(np.abs(b - a))[::-1]
        octile = np.sqrt(3) * d[2] + np.sqrt(2) * (d[1] - d[2]) + (d[0] - d[1])
        lines.append(f'{a[0]} {a[1]} {a[2]} {b[0]} {b[1]} {b[2]} {length:.8f} '
                     f'{length / octile:.8f}')
    out_scen = out_dir / f'{name}.3dmap.3dscen'
    out_scen.write_text('\n'.join(lines) + '\n')
    return out_map, out_scen


def _stats(values):
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return {'median': None, 'p90': None, 'p95': None, 'max': None}
    return {'median': float(np.median(v)), 'p90': float(np.percentile(v, 90)),
            'p95': float(np.percentile(v, 95)), 'max': float(v.max())}


def _progress(done, total, width=30):
    filled = int(width * done / max(total, 1))
    sys.stderr.write(f'\r[{"#" * filled}{"." * (width - filled)}] {done}/{total}')
    sys.stderr.flush()
    if done == total:
        sys.stderr.write('\n')


# a plan's steps as the report splits its time: the geodesic build's three, then the rest
STAGES = {'route': 'build: the race for the shortest grid route',
          'corridor': "build: the corridor's searches", 'rows': 'build: the Allowed rows',
          'after': 'after the build: colony, exact optimum, shortcut'}


def _stages(phases, plan_s) -> dict:
    """Return a plan's time [s] by :data:`STAGES` (empty where its graph was kept, not built)."""
    got = {k: phases[f'build.{k}'] for k in STAGES if f'build.{k}' in phases}
    return {**got, 'after': plan_s - phases['build']} if len(got) == 3 else {}


def _query_row(planner, cfg, sc, peer_obj=None, ref_obj=None) -> dict:
    """Plan one scenario (and the peer's, the reference's when given); return its row."""
    t = time.perf_counter()
    r = planner.solve(Problem(sc.start, sc.goal), cfg, report=False)
    plan_s = time.perf_counter() - t
    planner.report(r, cfg)                  # the path's clearance: measured after the timing
    free = bool(r.ok and planner.collision.segments_free(r.path[:-1], r.path[1:]).all())
    row = {'line': sc.line, 'start': list(sc.start), 'goal': list(sc.goal),
           'published': sc.optimal_length, 'heuristic_ratio': sc.heuristic_ratio,
           'status': r.status.value, 'collision_free': free,
           'length': r.length if r.ok else None, 'optimum': r.optimum,
           'gap_percent': r.gap_percent, 'graph_gap_percent': r.graph_gap_percent,
           'plan_s': plan_s, 'layering': r.layering,
           'region_points': r.region_points, 'allowed_edges': r.allowed_edges,
           'build_s': r.phase_times_s.get('build'),
           'stages_s': _stages(r.phase_times_s, plan_s),
           'min_clearance': r.min_clearance if r.ok else None,
           'share_within_clearance': r.share_within_clearance if r.ok else None,
           'error': r.error}
    row['ratio'] = (r.length / sc.optimal_length if r.ok and sc.optimal_length > 0
                    else None)
    if peer_obj is not None:
        t = time.perf_counter()
        grid_path, short = peer_obj.plan(sc.start, sc.goal)
        row['peer_s'] = time.perf_counter() - t
        row['peer_grid_length'] = path_length(grid_path) if len(grid_path) else None
        row['peer_length'] = path_length(short) if len(short) else None
        row['time_ratio'] = plan_s / row['peer_s']
        row['length_ratio'] = (r.length / row['peer_length']
                               if r.ok and row['peer_length'] else None)
    if ref_obj is not None:
        t = time.perf_counter()
        _, short = ref_obj.any_angle(sc.start, sc.goal)
        row['any_angle_s'] = time.perf_counter() - t
        row['any_angle_length'] = path_length(short) if len(short) else None
        row['any_angle_free'] = bool(len(short) and ref_obj.collision.segments_free(
            short[:-1], short[1:]).all())
    return row


def run(map_path, scen_path=None, n=100, seed=0, peer=True, config=None, progress=True,
        any_angle=False, finer=0):
    """Plan a sample of the map's scenarios; return the report as a dict."""
    map_path = Path(map_path)
    scen_path = Path(scen_path) if scen_path else map_path.with_name(map_path.name + '.3dscen')
    cfg = config or PlannerConfig()
    warm_up()                                       # once per process, not the first query's
    t0 = time.perf_counter()
    spec = load_3dmap(map_path)
    planner = Planner(spec, cfg)
    warm_for(planner)                               # (a large map's loops, with its load)
    load_s = time.perf_counter() - t0
    chosen = sample_scenarios(load_3dscen(scen_path), n, seed)
    peer_obj = ref_obj = None
    if peer:
        t = time.perf_counter()
        peer_obj = AStarShortcut(spec)
        peer_obj.plan(chosen[0].start, chosen[0].goal)        # compiled before the timing
        peer_load_s = time.perf_counter() - t
    if any_angle:                           # arrays of its own: the peer's pages as without it
        ref_obj = AStarShortcut(spec)
        ref_obj.any_angle(chosen[0].start, chosen[0].goal)
    rows = []
    for i, sc in enumerate(chosen):
        row = _query_row(planner, cfg, sc, peer_obj, ref_obj)
        rows.append(row)
        if progress:
            _progress(i + 1, len(chosen))
    peak_rss_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    for i, row in enumerate(rows if finer else ()):     # after the timing: its arrays are big
        got = finer_reference(spec, row['start'], row['goal'], finer)
        row['finer'] = None if got is None else {k: path_length(v) if len(v) else None
                                                 for k, v in zip(('coarse', 'fine'), got)}
        if progress:
            _progress(i + 1, len(rows))
    found = [r for r in rows if r['length'] is not None and r['collision_free']]
    gaps = [r['graph_gap_percent'] for r in found if r['graph_gap_percent'] is not None]
    report = {
        'map': map_path.name, 'scenarios': len(rows), 'seed': seed,
        'dims': [int(round(b)) + 1 for b in spec.bounds_max],
        'voxels': int(sum(len(o.centers) for o in spec.obstacles)),
        'found': len(found), 'found_share': len(found) / max(len(rows), 1),
        'collision_free_all': all(r['collision_free'] for r in rows if r['length'] is not None),
        'ratio': _stats(r['ratio'] for r in found),
        'gap_percent': _stats(gaps),
        'min_clearance': _stats(r['min_clearance'] for r in found),
        'share_within_clearance': _stats(r['share_within_clearance'] for r in found),
        'within_2_percent_share': (sum(g <= 2.0 for g in gaps) / len(gaps)) if gaps else 0.0,
        'load_s': load_s, 'plan_s': _stats(r['plan_s'] for r in rows),
        'statuses': {k: sum(r['status'] == k for r in rows) for k in
                     sorted({r['status'] for r in rows})},
        'peak_rss_mib': peak_rss_mib,              # (the finer reference's not included)
        'layerings': sorted({r['layering'] for r in found}),
        'rows': rows,
    }
    if any_angle:
        both = [r for r in rows if r['any_angle_length'] and r.get('peer_length')]
        mine = [r for r in rows if r['any_angle_length'] and r['length'] is not None]
        report['any_angle'] = {
            'name': "compiled Theta* + the planner's shortcut",
            'plan_s': _stats(r['any_angle_s'] for r in rows),
            'collision_free_all': all(r['any_angle_free'] for r in rows
                                      if r['any_angle_length']),
            'length_to_peer': _stats(r['any_angle_length'] / r['peer_length'] for r in both),
            'aco_to_it': _stats(r['length'] / r['any_angle_length'] for r in mine),
            'aco_shorter_share': (sum(r['length'] < r['any_angle_length'] - 1e-9 for r in mine)
                                  / max(len(mine), 1)),
            'time_ratio': _stats(r['plan_s'] / r['any_angle_s'] for r in rows
                                 if r['any_angle_length']),
        }
    if finer:
        both = [r for r in rows if r['finer'] and r['finer']['fine'] and r['finer']['coarse']]
        peers = [r for r in both if r.get('peer_length')]
        report['finer'] = {
            'factor': finer, 'queries': len(both),
            'skipped': sum(r['finer'] is None for r in rows),
            'fine_to_coarse': _stats(r['finer']['fine'] / r['finer']['coarse'] for r in both),
            'coarse_to_peer': _stats(r['finer']['coarse'] / r['peer_length'] for r in peers),
            'fine_to_peer': _stats(r['finer']['fine'] / r['peer_length'] for r in peers),
        }
    if peer:
        with_len = [r for r in rows if r['length_ratio'] is not None]
        report['peer'] = {
            'name': 'compiled grid A* + line-of-sight shortcut',
            'load_s': peer_load_s,
            'plan_s': _stats(r['peer_s'] for r in rows),
            'grid_equals_published': sum(
                r['peer_grid_length'] is not None
                and abs(r['peer_grid_length'] - r['published']) <= 1e-6 * max(1, r['published'])
                for r in rows),
            'time_ratio': _stats(r['time_ratio'] for r in rows),
            # each step's time / the peer's whole query, per query (the steps sum to the
            # plan's time less the snapping and the build's own bookkeeping)
            'stage_ratio': {k: _stats(r['stages_s'][k] / r['peer_s'] for r in rows
                                      if r['stages_s']) for k in STAGES},
            'length_ratio': _stats(r['length_ratio'] for r in with_len),
            'shorter_share': (sum(r['length_ratio'] < 1 - 1e-9 for r in with_len)
                              / max(len(with_len), 1)),
        }
    return report


def render(report) -> str:
    """Return the Markdown summary of a report."""
    def f(v, spec='.3f'):
        return '-' if v is None else format(v, spec)

    def row(name, stats, spec='.3f'):
        return (f"| {name} | {f(stats['median'], spec)} | {f(stats['p90'], spec)} | "
                f"{f(stats['p95'], spec)} | {f(stats['max'], spec)} |")
    lines = [f"# MovingAI {report['map']}: {report['scenarios']} scenarios (seed "
             f"{report['seed']}), whole map {report['dims']} with {report['voxels']} voxels",
             '', '| figure | median | 90th percentile | 95th percentile | max |',
             '|---|---|---|---|---|',
             row('length / published optimum', report['ratio']),
             row("ACO gap to its graph's exact optimum (before the shortcut) [%]",
                 report['gap_percent'], '.2f'),
             row('plan time per query [s]', report['plan_s']),
             row("least clearance from the obstacles' surfaces [m]", report['min_clearance']),
             row('share of the length within robot_radius + clearance',
                 report['share_within_clearance'])]
    if 'peer' in report:
        pe = report['peer']
        lines += [row(f"peer ({pe['name']}) per query [s]", pe['plan_s']),
                  row('plan time, ACO / peer (per query)', pe['time_ratio'], '.1f')]
        lines += [row(f'- {what} / peer', pe['stage_ratio'][k], '.2f')
                  for k, what in STAGES.items() if k in pe.get('stage_ratio', {})]
        lines.append(row('length, ACO / peer (per query)', pe['length_ratio'], '.4f'))
    if 'any_angle' in report:
        an = report['any_angle']
        lines += [row(f"any-angle reference ({an['name']}) per query [s]", an['plan_s']),
                  row('length, reference / peer (per query)', an['length_to_peer'], '.4f'),
                  row('length, ACO / reference (per query)', an['aco_to_it'], '.4f'),
                  row('plan time, ACO / reference (per query)', an['time_ratio'], '.2f')]
    if 'finer' in report:
        fi = report['finer']
        lines += [row(f"reference on a crop, x{fi['factor']} finer / at the map's resolution "
                      f"({fi['queries']} queries)", fi['fine_to_coarse'], '.4f'),
                  row("reference on the crop at the map's resolution / peer",
                      fi['coarse_to_peer'], '.4f'),
                  row(f"reference on the crop x{fi['factor']} finer / peer", fi['fine_to_peer'],
                      '.4f')]
    lines += ['', f"- a path for {report['found']} of {report['scenarios']} scenarios "
                  f"({100 * report['found_share']:.1f} %), every one collision-free: "
                  f"{report['collision_free_all']}; layerings used: "
                  f"{', '.join(report['layerings'])}",
              f"- the ACO within 2 % of its graph's exact optimum on "
              f"{100 * report['within_2_percent_share']:.1f} % of them",
              f"- load (read the map, build the collision world): {report['load_s']:.3f} s"]
    if 'peer' in report:
        pe = report['peer']
        lines.append(f"- peer: set up in {pe['load_s']:.2f} s; its grid path has the published "
                     f"length on {pe['grid_equals_published']} of {report['scenarios']} "
                     f"queries; the ACO's path is shorter than the peer's on "
                     f"{100 * pe['shorter_share']:.1f} % of them")
    if 'any_angle' in report:
        an = report['any_angle']
        lines.append('- any-angle reference: every path collision-free: '
                     f"{an['collision_free_all']}; the ACO's path is shorter than it on "
                     f"{100 * an['aco_shorter_share']:.1f} % of the queries")
    return '\n'.join(lines) + '\n'


def plot(report, path):
    """Draw length / published optimum and plan time against the published length."""
    from .plotting import pyplot
    plt = pyplot()
    rows = [r for r in report['rows'] if r['ratio'] is not None]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    a.scatter([r['published'] for r in rows], [r['ratio'] for r in rows], s=12,
              label='aco_planner')
    if 'peer' in report:
        a.scatter([r['published'] for r in report['rows'] if r['peer_length']],
                  [r['peer_length'] / r['published'] for r in report['rows']
                   if r['peer_length']], s=12, marker='x', label='A* + shortcut')
    if 'any_angle' in report:
        a.scatter([r['published'] for r in report['rows'] if r['any_angle_length']],
                  [r['any_angle_length'] / r['published'] for r in report['rows']
                   if r['any_angle_length']], s=10, marker='+', label='Theta* + shortcut')
    if 'peer' in report or 'any_angle' in report:
        a.legend()
    a.axhline(1.0, color='k', lw=0.8)
    a.set_xlabel('published optimal length [m]')
    a.set_ylabel('length / published optimum')
    a.set_title(report['map'])
    b.scatter([r['published'] for r in rows], [r['plan_s'] for r in rows], s=12,
              label='aco_planner')
    if 'peer' in report:
        b.scatter([r['published'] for r in report['rows']],
                  [r['peer_s'] for r in report['rows']], s=12, marker='x',
                  label='A* + shortcut')
    b.set_yscale('log')
    b.set_xlabel('published optimal length [m]')
    b.set_ylabel('time per query [s]')
    b.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def param_option(text):
    """Return (name, value) of a ``NAME=VALUE`` option; the value is read as YAML."""
    import yaml
    name, sep, value = text.partition('=')
    if not sep:
        raise ValueError(f'--param takes NAME=VALUE, got {text!r}')
    return name.strip(), yaml.safe_load(value)


def main(argv=None) -> int:
    """Entry point of ``python -m aco_planner movingai``."""
    parser = argparse.ArgumentParser(prog='aco_planner movingai', description=__doc__.split(
        '\n\n')[0].strip())
    parser.add_argument('map', help='a MovingAI .3dmap file')
    parser.add_argument('--scen', help='its .3dscen file (default: MAP.3dscen beside it)')
    parser.add_argument('--n', type=int, default=100, help='scenarios to plan (default 100)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the sample (default 0)')
    parser.add_argument('--out', default='docs/movingai', help='output directory')
    parser.add_argument('--no-peer', action='store_true', help='skip the A* + shortcut peer')
    parser.add_argument('--any-angle', action='store_true',
                        help='also plan every query with the any-angle reference (a compiled '
                             "Theta* + the planner's own shortcut): how short paths get when "
                             'the route is chosen by Euclidean length')
    parser.add_argument('--finer', type=int, default=0, metavar='F',
                        help='after the timed queries, the any-angle reference on a crop '
                             "around each query at the map's resolution and F (odd) times "
                             'finer: what bending between grid points gains (seconds a query)')
    parser.add_argument('--json', action='store_true', help='print the report as JSON')
    parser.add_argument('--tile', nargs=3, type=int, metavar=('NX', 'NY', 'NZ'),
                        help='first write MAP tiled NX x NY x NZ times (with scenarios whose '
                             'optima come from the A* peer) into --out, then run on it')
    parser.add_argument('--pairs', type=int, default=300,
                        help='--tile: random start-goal pairs to draw (default 300)')
    parser.add_argument('--param', action='append', default=[], metavar='NAME=VALUE',
                        help='a planner parameter other than its default (repeatable), e.g. '
                             '--param geodesic_slack=0.1')
    args = parser.parse_args(argv)
    try:
        cfg = PlannerConfig(**dict(param_option(p) for p in args.param))
    except (TypeError, ValueError) as exc:
        parser.error(str(exc))
    if args.tile:
        args.map, args.scen = tile_map(args.map, args.tile, args.out, args.pairs, args.seed)
    report = run(args.map, args.scen, n=args.n, seed=args.seed, peer=not args.no_peer,
                 config=cfg, any_angle=args.any_angle, finer=args.finer)
    report['params'] = dict(param_option(p) for p in args.param)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(args.map).stem
    (out / f'{stem}.json').write_text(json.dumps(report, indent=1))
    (out / f'{stem}.md').write_text(render(report))
    plot(report, out / f'{stem}.png')
    print(json.dumps({k: v for k, v in report.items() if k != 'rows'}) if args.json
          else render(report), end='' if not args.json else '\n')
    return 0 if report['found'] == report['scenarios'] else 1
