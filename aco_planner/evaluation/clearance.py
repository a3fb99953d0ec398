"""
``python -m aco_planner clearance``: what a preferred clearance buys, and what it costs.

On a MovingAI map (its scenarios, spread over their lengths as ``movingai`` draws them) or
the synthetic building scan (``--building``: random pairs of free points in its rooms, 0.2 m
grid and robot radius), every query is planned with ``clearance`` 0 and with the preferred
clearance at each ``--weights`` value, and by the peer twice: the compiled grid A* with its
line-of-sight shortcut, and the same-cost peer (the A* on the planner's edge cost, then the
planner's cost-aware shortcut), as a Nav2 Smac user with a cost penalty would run.  Every
path is measured the same way (:class:`~aco_planner.core.collision.clearance.ClearanceReport`:
the exact distance from the obstacles' surfaces along it): its least clearance, the share of
its length closer than robot_radius + clearance, its length and its cost.  Prints a table a
weight (the curve of share against length) and the figures at ``--weight`` (the default
``clearance_weight`` unless given), and draws one query's two paths (``--out``).
"""

import argparse
import json
from pathlib import Path
import time

import numpy as np

from .astar_peer import AStarShortcut, path_length
from .movingai import sample_scenarios
from ..core.params import PlannerConfig
from ..core.planner import Planner
from ..core.problem import Problem
from ..core.warmup import warm_up
from ..core.world.mapfiles import load_3dmap, load_3dscen
from ..core.world.spec import Voxels, WorldSpec


def building_world(seed=0):
    """Return the building scan as a world (0.2 m grid, robot radius 0.2 m), its free cells."""
    from .building import building_cells, CELL, SIZE
    cells, free = building_cells(seed)
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=tuple(float(s) for s in SIZE),
                     resolution=0.2, robot_radius=0.2, obstacles=(Voxels(cells, CELL),))
    return spec, free


def building_queries(planner, free, n, seed):
    """Return ``n`` (start, goal) pairs of free grid points at least 4 m apart."""
    rng = np.random.default_rng(seed)
    pts = planner.grid.all_points().reshape(-1, 3)
    ok = planner.point_free.reshape(-1) & (pts[:, 2] >= 0.6) & (pts[:, 2] <= 1.8)
    pool = pts[ok]
    out = []
    while len(out) < n:
        a, b = pool[rng.integers(len(pool), size=2)]
        if np.linalg.norm(a - b) >= 4.0:
            out.append((a, b))
    return out


def _figures(planner, path, clearance, cost):
    if len(path) < 2:
        return None
    d_min, share = planner.clearance.report.path(path, planner.collision.radius, clearance)
    return {'length': path_length(path), 'cost': float(cost(path[:-1], path[1:]).sum()),
            'min_clearance': d_min, 'share_within': share,
            'free': bool(planner.collision.segments_free(path[:-1], path[1:]).all())}


def run(spec, queries, clearance, weights, weight, config=None, progress=True):
    """Plan every query at clearance 0 and at each weight, and by both peers; return rows."""
    warm_up()
    cfg = config or PlannerConfig()
    planner = Planner(spec, cfg)
    peer = AStarShortcut(spec, robot_radius=spec.robot_radius)
    # the objective of the peer's costs (its field made once, before the timing)
    objective = planner.objective(cfg.replace(clearance=clearance, clearance_weight=weight))
    cost = objective.segment_costs
    peer.plan_cost(queries[0][0], queries[0][1], objective)    # compiled
    for w in weights:
        planner.plan(queries[0][0], queries[0][1],
                     cfg.replace(clearance=clearance, clearance_weight=w))
    rows = []
    for i, (a, b) in enumerate(queries):
        row = {'start': list(map(float, a)), 'goal': list(map(float, b))}
        for name, c, w in [('plain', 0.0, weight)] + [(f'w{w:g}', clearance, w)
                                                      for w in weights]:
            t = time.perf_counter()
            r = planner.solve(Problem(a, b), cfg.replace(clearance=c, clearance_weight=w),
                              report=False)
            plan_s = time.perf_counter() - t
            row[name] = _figures(planner, r.path, clearance, cost) if r.ok else None
            if row[name] is not None:
                row[name].update(plan_s=plan_s, status=r.status.value)
        t = time.perf_counter()
        _, short = peer.plan(a, b)
        row['peer'] = _figures(planner, short, clearance, cost)
        if row['peer'] is not None:
            row['peer']['plan_s'] = time.perf_counter() - t
        t = time.perf_counter()
        _, short = peer.plan_cost(a, b, objective)
        row['peer_cost'] = _figures(planner, short, clearance, cost)
        if row['peer_cost'] is not None:
            row['peer_cost']['plan_s'] = time.perf_counter() - t
        rows.append(row)
        if progress:
            print(f'\r{i + 1}/{len(queries)}', end='', flush=True)
    if progress:
        print()
    return planner, rows


def _med(values):
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(np.median(v)) if v else float('nan')


def _p95(values):
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(np.percentile(v, 95)) if v else float('nan')


def summary(rows, weights, weight):
    """Return the figures of every weight and of the chosen one against clearance 0."""
    both = [r for r in rows if r['plain'] is not None]
    out = {'queries': len(rows), 'weights': {}}
    plain_share = _med([r['plain']['share_within'] for r in both])
    for w in weights:
        key = f'w{w:g}'
        got = [r for r in both if r[key] is not None]
        out['weights'][key] = {
            'answered': len(got), 'free': sum(r[key]['free'] for r in got),
            'share_within_median': _med([r[key]['share_within'] for r in got]),
            'min_clearance_median': _med([r[key]['min_clearance'] for r in got]),
            'length_ratio_median': _med([r[key]['length'] / r['plain']['length'] for r in got]),
            'length_ratio_p95': _p95([r[key]['length'] / r['plain']['length'] for r in got]),
            'time_ratio_median': _med([r[key]['plan_s'] / r['plain']['plan_s'] for r in got]),
            'time_ratio_p95': _p95([r[key]['plan_s'] / r['plain']['plan_s'] for r in got]),
            'cost_ratio_to_peer_median': _med([r[key]['cost'] / r['peer_cost']['cost']
                                               for r in got if r['peer_cost']]),
            'plan_s_median': _med([r[key]['plan_s'] for r in got]),
            'plan_s_p95': _p95([r[key]['plan_s'] for r in got]),
        }
    out['plain'] = {'share_within_median': plain_share,
                    'min_clearance_median': _med([r['plain']['min_clearance'] for r in both]),
                    'plan_s_median': _med([r['plain']['plan_s'] for r in both]),
                    'free': sum(r['plain']['free'] for r in both), 'answered': len(both)}
    for name in ('peer', 'peer_cost'):
        got = [r for r in rows if r[name] is not None]
        out[name] = {'share_within_median': _med([r[name]['share_within'] for r in got]),
                     'length_median': _med([r[name]['length'] for r in got]),
                     'plan_s_median': _med([r[name]['plan_s'] for r in got])}
    out['chosen'] = f'w{weight:g}'
    return out


def render(name, clearance, s) -> str:
    """Return the report as text: one line a weight, then the chosen weight's figures."""
    lines = [f'# {name}: {s["queries"]} queries, clearance {clearance:g} m',
             '',
             '| weight | answered | collision-free | share within (median) | least clearance '
             '(median) [m] | length / clearance 0 (median, p95) | cost / same-cost peer '
             '(median) | plan time / clearance 0 (median, p95) |',
             '|---|---|---|---|---|---|---|---|',
             f"| clearance 0 | {s['plain']['answered']} | {s['plain']['free']} | "
             f"{s['plain']['share_within_median']:.3f} | "
             f"{s['plain']['min_clearance_median']:.3f} | 1 | | 1 |"]
    for key, f in s['weights'].items():
        lines.append(f"| {key[1:]} | {f['answered']} | {f['free']} | "
                     f"{f['share_within_median']:.3f} | {f['min_clearance_median']:.3f} | "
                     f"{f['length_ratio_median']:.3f}, {f['length_ratio_p95']:.3f} | "
                     f"{f['cost_ratio_to_peer_median']:.3f} | "
                     f"{f['time_ratio_median']:.2f}, {f['time_ratio_p95']:.2f} |")
    lines += ['', f"peer (A* + shortcut): share within {s['peer']['share_within_median']:.3f}; "
              f"same-cost peer: share within {s['peer_cost']['share_within_median']:.3f}, "
              f"plan {s['peer_cost']['plan_s_median']:.4f} s median; the planner at clearance "
              f"0: plan {s['plain']['plan_s_median']:.4f} s median"]
    return '\n'.join(lines)


def plot(planner, row, weight_key, clearance, path):
    """Draw one query's paths at clearance 0 and with the clearance, and the cells near them."""
    from .plotting import pyplot
    plt = pyplot()
    a, b = row['start'], row['goal']
    fig = plt.figure(figsize=(11, 5))
    cfg = planner.config
    paths = {}
    for key, c, w in (('clearance 0', 0.0, 1.0),
                      (f'clearance {clearance:g} m', clearance, float(weight_key[1:]))):
        r = planner.plan(a, b, cfg.replace(clearance=c, clearance_weight=w))
        paths[key] = r.path
    near = []
    for vox in planner.collision.voxel_grids:
        centres = vox.origin + vox.size * vox.cells()
        allp = np.vstack(list(paths.values()))
        lo, hi = allp.min(axis=0) - 2.0, allp.max(axis=0) + 2.0
        near.append(centres[np.all((centres >= lo) & (centres <= hi), axis=1)])
    near = np.vstack(near) if near else np.zeros((0, 3))
    for k, (key, p) in enumerate(paths.items()):
        ax = fig.add_subplot(1, 2, k + 1, projection='3d')
        sel = near
        if len(sel) > 6000:
            sel = sel[np.random.default_rng(0).choice(len(sel), 6000, replace=False)]
        ax.scatter(sel[:, 0], sel[:, 1], sel[:, 2], s=2, c='0.6', alpha=0.25,
                   depthshade=False)
        seg = np.diff(p, axis=0)
        n = np.maximum(np.ceil(np.linalg.norm(seg, axis=1) / (0.25 * planner.grid.resolution)),
                       1).astype(int)
        dense = np.vstack([p[i] + np.linspace(0, 1, k, endpoint=False)[:, None] * seg[i]
                           for i, k in enumerate(n)] + [p[-1:]])
        d = planner.clearance.report.distances(dense)
        sc = ax.scatter(dense[:, 0], dense[:, 1], dense[:, 2], c=d, cmap='RdYlGn', s=6,
                        vmin=planner.collision.radius,
                        vmax=planner.collision.radius + clearance, depthshade=False)
        span = np.ptp(np.vstack([sel, dense]) if len(sel) else dense, axis=0).max() / 2
        mid = dense.mean(axis=0)
        ax.set_xlim(mid[0] - span, mid[0] + span)
        ax.set_ylim(mid[1] - span, mid[1] + span)
        ax.set_zlim(mid[2] - span, mid[2] + span)
        _, share = planner.clearance.report.path(p, planner.collision.radius, clearance)
        ax.set_title(f'{key}: {path_length(p):.1f} m, {100 * share:.0f} % within '
                     f'{planner.collision.radius + clearance:g} m')
    fig.colorbar(sc, ax=fig.axes, shrink=0.6, label='distance from obstacles [m]')
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    """Entry point of ``python -m aco_planner clearance``."""
    parser = argparse.ArgumentParser(prog='aco_planner clearance',
                                     description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('map', nargs='?', help='a MovingAI .3dmap (its .3dscen beside it)')
    parser.add_argument('--building', action='store_true', help='the synthetic building scan')
    parser.add_argument('--n', type=int, default=25, help='queries (default 25)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--clearance', type=float, default=None,
                        help='preferred clearance [m] (default: one grid step)')
    parser.add_argument('--weights', type=float, nargs='+', default=[0.25, 0.5, 1.0, 2.0, 4.0])
    parser.add_argument('--weight', type=float, default=None,
                        help='the weight the summary and the picture use (default: '
                             'clearance_weight)')
    parser.add_argument('--out', default=None, help='write NAME.json, NAME.md and NAME.png here')
    args = parser.parse_args(argv)
    if args.building:
        spec, free = building_world(args.seed)
        name = 'building'
    elif args.map:
        spec = load_3dmap(Path(args.map))
        name = Path(args.map).name.split('.')[0]
    else:
        parser.error('give a .3dmap or --building')
    clearance = spec.resolution if args.clearance is None else args.clearance
    weight = PlannerConfig().clearance_weight if args.weight is None else args.weight
    weights = sorted(set(args.weights) | {weight})
    if args.building:
        queries = building_queries(Planner(spec, precompute=False), free, args.n, args.seed)
    else:
        scen = Path(args.map).with_name(Path(args.map).name + '.3dscen')
        queries = [(np.asarray(s.start, float), np.asarray(s.goal, float))
                   for s in sample_scenarios(load_3dscen(scen), args.n, args.seed)]
    planner, rows = run(spec, queries, clearance, weights, weight)
    s = summary(rows, weights, weight)
    text = render(name, clearance, s)
    print(text)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / f'{name}.json').write_text(json.dumps({'summary': s, 'rows': rows}))
        (out / f'{name}.md').write_text(text + '\n')
        key = f'w{weight:g}'
        best = max((r for r in rows if r['plain'] and r[key]),
                   key=lambda r: r['plain']['share_within'] - r[key]['share_within'])
        plot(planner, best, key, clearance, out / f'{name}.png')
    return 0
