"""
``python -m aco_planner movingai MAP.3dmap``: the MovingAI 3D voxel benchmark, whole maps.

Loads the whole map once, plans a sample of its scenarios spread over their lengths (the
scenarios sorted by published optimal length and cut into ``--n`` equal groups, one drawn
from each with ``--seed``), checks every returned path collision-free with the exact voxel
test, and prints, and writes to ``--out`` (``MAP.md``, ``MAP.json``, ``MAP.png``):

* the share of scenarios with a path;
* length / published optimum (median, 95th percentile, max); the published optimum is the
  26-connected grid optimum without corner cutting, so any-angle paths may be shorter;
* the ACO's gap to the exact optimum of its own graph, and the share within 2 %;
* load time and per-query plan time (median, 95th percentile, max), the compiled loops
  loaded before (:func:`~aco_planner.core.planner.warm_up`), as the node does at startup;
* the peer on the same queries: a ``scipy.sparse.csgraph`` Dijkstra over the map's
  26-connected free grid with the benchmark's rule (a move needs every voxel of its bounding
  box free), built once, each query searched with a growing distance limit (1.25, 1.5, 2,
  3, ... times the free-space distance) until it reaches the goal.

The map files are not part of the repository: give their paths (the test suite reads the
two maps of ``../shared/data/movingai`` when they are there).
"""

import argparse
import json
from pathlib import Path
import sys
import time

import numpy as np

from ..core.mapfiles import load_3dmap, load_3dscen
from ..core.params import PlannerConfig
from ..core.planner import Planner, warm_up


def sample_scenarios(scenarios, n, seed):
    """Return ``n`` scenarios spread over the published lengths (one per length group)."""
    order = sorted(range(len(scenarios)), key=lambda i: scenarios[i].optimal_length)
    rng = np.random.default_rng(seed)
    groups = np.array_split(np.array(order), min(n, len(order)))
    return [scenarios[int(rng.choice(g))] for g in groups if len(g)]


class GridDijkstra:
    """The peer: scipy's Dijkstra on the 26-connected free voxel grid of a whole map."""

    def __init__(self, spec):
        from scipy.sparse import csr_matrix
        t0 = time.perf_counter()
        dims = tuple(int(round(b)) + 1 for b in spec.bounds_max)
        free = np.ones(dims, dtype=bool)
        for obs in spec.obstacles:
            c = np.rint(obs.centers).astype(np.int64)
            free[c[:, 0], c[:, 1], c[:, 2]] = False
        strides = np.array([dims[1] * dims[2], dims[2], 1])
        idx = np.arange(free.size, dtype=np.int64).reshape(dims)
        src, dst, wts = [], [], []
        for off in [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                    if (i, j, k) > (0, 0, 0)]:
            base = tuple(slice(max(0, -o), d - max(0, o)) for o, d in zip(off, dims))
            ok = np.ones(tuple(d - abs(o) for o, d in zip(off, dims)), dtype=bool)
            for step in np.ndindex(*(abs(o) + 1 for o in off)):     # the move's bounding box
                sh = [int(np.sign(o)) * s for o, s in zip(off, step)]
                ok &= free[tuple(slice(b.start + x, b.stop + x) for b, x in zip(base, sh))]
            a = idx[base][ok]
            src.append(a.astype(np.int32))
            dst.append((a + int(np.dot(off, strides))).astype(np.int32))
            wts.append(np.full(len(a), np.linalg.norm(off), dtype=np.float32))
        self.dims = dims
        edges = (np.concatenate(src), np.concatenate(dst))
        self.graph = csr_matrix((np.concatenate(wts), edges), shape=(free.size, free.size))
        self.load_time_s = time.perf_counter() - t0

    def length(self, start, goal):
        """Return the shortest grid length [m] from start to goal (inf: none)."""
        from scipy.sparse.csgraph import dijkstra
        s = int(np.ravel_multi_index(tuple(int(v) for v in start), self.dims))
        g = int(np.ravel_multi_index(tuple(int(v) for v in goal), self.dims))
        d = np.sort(np.abs(np.subtract(goal, start)))[::-1]
        octile = np.sqrt(3) * d[2] + np.sqrt(2) * (d[1] - d[2]) + (d[0] - d[1])
        for factor in (1.25, 1.5, 2.0, 3.0, 5.0, 10.0, np.inf):
            dist = dijkstra(self.graph, directed=False, indices=s, limit=factor * octile + 1e-6)
            if np.isfinite(dist[g]):
                return float(dist[g])
        return float('inf')


def _stats(values):
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return {'median': None, 'p95': None, 'max': None}
    return {'median': float(np.median(v)), 'p95': float(np.percentile(v, 95)),
            'max': float(v.max())}


def _progress(done, total, width=30):
    filled = int(width * done / max(total, 1))
    sys.stderr.write(f'\r[{"#" * filled}{"." * (width - filled)}] {done}/{total}')
    sys.stderr.flush()
    if done == total:
        sys.stderr.write('\n')


def run(map_path, scen_path=None, n=100, seed=0, peer=True, config=None, progress=True):
    """Plan a sample of the map's scenarios; return the report as a dict."""
    map_path = Path(map_path)
    scen_path = Path(scen_path) if scen_path else map_path.with_name(map_path.name + '.3dscen')
    cfg = config or PlannerConfig()
    warm_up()                                       # once per process, not the first query's
    t0 = time.perf_counter()
    spec = load_3dmap(map_path)
    planner = Planner(spec, cfg)
    load_s = time.perf_counter() - t0
    chosen = sample_scenarios(load_3dscen(scen_path), n, seed)
    peer_obj = GridDijkstra(spec) if peer else None
    rows = []
    for i, sc in enumerate(chosen):
        t = time.perf_counter()
        r = planner.plan(sc.start, sc.goal, cfg)
        plan_s = time.perf_counter() - t
        free = bool(r.ok and planner.collision.segments_free(r.path[:-1], r.path[1:]).all())
        row = {'line': sc.line, 'start': list(sc.start), 'goal': list(sc.goal),
               'published': sc.optimal_length, 'heuristic_ratio': sc.heuristic_ratio,
               'status': r.status.value, 'collision_free': free,
               'length': r.length if r.ok else None, 'optimum': r.optimum,
               'gap_percent': r.gap_percent, 'plan_s': plan_s, 'layering': r.layering,
               'region_points': r.region_points, 'allowed_edges': r.allowed_edges,
               'build_s': r.phase_times_s.get('build'),
               'error': r.error}
        row['ratio'] = (r.length / sc.optimal_length if r.ok and sc.optimal_length > 0
                        else None)
        if peer_obj is not None:
            t = time.perf_counter()
            row['peer_length'] = peer_obj.length(sc.start, sc.goal)
            row['peer_s'] = time.perf_counter() - t
        rows.append(row)
        if progress:
            _progress(i + 1, len(chosen))
    found = [r for r in rows if r['length'] is not None and r['collision_free']]
    gaps = [r['gap_percent'] for r in found]
    report = {
        'map': map_path.name, 'scenarios': len(rows), 'seed': seed,
        'dims': [int(round(b)) + 1 for b in spec.bounds_max],
        'voxels': int(sum(len(o.centers) for o in spec.obstacles)),
        'found': len(found), 'found_share': len(found) / max(len(rows), 1),
        'collision_free_all': all(r['collision_free'] for r in rows if r['length'] is not None),
        'ratio': _stats(r['ratio'] for r in found),
        'gap_percent': _stats(gaps),
        'within_2_percent_share': (sum(g <= 2.0 for g in gaps) / len(gaps)) if gaps else 0.0,
        'load_s': load_s, 'plan_s': _stats(r['plan_s'] for r in rows),
        'layerings': sorted({r['layering'] for r in found}),
        'rows': rows,
    }
    if peer_obj is not None:
        report['peer'] = {'name': 'scipy.sparse.csgraph Dijkstra, 26-connected grid',
                          'load_s': peer_obj.load_time_s,
                          'plan_s': _stats(r['peer_s'] for r in rows),
                          'ratio': _stats(r['peer_length'] / r['published'] for r in rows
                                          if r['published'] > 0)}
    return report


def render(report) -> str:
    """Return the Markdown summary of a report."""
    def f(v, spec='.3f'):
        return '-' if v is None else format(v, spec)

    def row(name, stats, spec='.3f'):
        return (f"| {name} | {f(stats['median'], spec)} | {f(stats['p95'], spec)} | "
                f"{f(stats['max'], spec)} |")
    lines = [f"# MovingAI {report['map']}: {report['scenarios']} scenarios (seed "
             f"{report['seed']}), whole map {report['dims']} with {report['voxels']} voxels",
             '', '| figure | median | 95th percentile | max |', '|---|---|---|---|',
             row('length / published optimum', report['ratio']),
             row("ACO gap to its graph's exact optimum [%]", report['gap_percent'], '.2f'),
             row('plan time per query [s]', report['plan_s'])]
    if 'peer' in report:
        lines.append(row(f"peer ({report['peer']['name']}) per query [s]",
                         report['peer']['plan_s']))
    lines += ['', f"- a path for {report['found']} of {report['scenarios']} scenarios "
                  f"({100 * report['found_share']:.1f} %), every one collision-free: "
                  f"{report['collision_free_all']}; layerings used: "
                  f"{', '.join(report['layerings'])}",
              f"- the ACO within 2 % of its graph's exact optimum on "
              f"{100 * report['within_2_percent_share']:.1f} % of them",
              f"- load (read the map, build the collision world): {report['load_s']:.3f} s"]
    if 'peer' in report:
        pr = report['peer']['ratio']
        lines.append(f"- peer: graph built in {report['peer']['load_s']:.2f} s; its length / "
                     f"published optimum: median {f(pr['median'], '.4f')}, max "
                     f"{f(pr['max'], '.4f')}")
    return '\n'.join(lines) + '\n'


def plot(report, path):
    """Draw length / published optimum and plan time against the published length."""
    from .plotting import _pyplot
    plt = _pyplot()
    rows = [r for r in report['rows'] if r['ratio'] is not None]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    a.scatter([r['published'] for r in rows], [r['ratio'] for r in rows], s=12)
    a.axhline(1.0, color='k', lw=0.8)
    a.set_xlabel('published optimal length [m]')
    a.set_ylabel('length / published optimum')
    a.set_title(report['map'])
    b.scatter([r['published'] for r in rows], [r['plan_s'] for r in rows], s=12,
              label='aco_planner')
    if 'peer' in report:
        b.scatter([r['published'] for r in report['rows']],
                  [r['peer_s'] for r in report['rows']], s=12, marker='x', label='peer')
    b.set_yscale('log')
    b.set_xlabel('published optimal length [m]')
    b.set_ylabel('time per query [s]')
    b.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    """Entry point of ``python -m aco_planner movingai``."""
    parser = argparse.ArgumentParser(prog='aco_planner movingai', description=__doc__.split(
        '\n\n')[0].strip())
    parser.add_argument('map', help='a MovingAI .3dmap file')
    parser.add_argument('--scen', help='its .3dscen file (default: MAP.3dscen beside it)')
    parser.add_argument('--n', type=int, default=100, help='scenarios to plan (default 100)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the sample (default 0)')
    parser.add_argument('--out', default='docs/movingai', help='output directory')
    parser.add_argument('--no-peer', action='store_true', help='skip the Dijkstra peer')
    parser.add_argument('--json', action='store_true', help='print the report as JSON')
    args = parser.parse_args(argv)
    report = run(args.map, args.scen, n=args.n, seed=args.seed, peer=not args.no_peer)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(args.map).stem
    (out / f'{stem}.json').write_text(json.dumps(report, indent=1))
    (out / f'{stem}.md').write_text(render(report))
    plot(report, out / f'{stem}.png')
    print(json.dumps({k: v for k, v in report.items() if k != 'rows'}) if args.json
          else render(report), end='' if not args.json else '\n')
    return 0 if report['found'] == report['scenarios'] else 1
