"""
``python -m aco_planner reproduce``: the paper's Table 2 and Figures 9-10 on this implementation.

Protocol of the paper's section 5: the paper world (``config/worlds/paper_terrain.yaml``, the
stand-in for its Figure 1), start (0, 10, 0), goal (20, 8, 0), 20 ants, up to 100 iterations,
the improved and the conventional ACO, here over ``--seeds`` seeds, once with the
paper-faithful settings (``--preset paper``) and once with aco_planner's defaults.

Writes into ``--out``: ``table.md`` (shaped like Table 2: best path length and the iteration
at which it was first found, per experiment and averaged, the standard deviation over the
seeds, the exact layered optimum, and the paper's figures beside ours), ``results.json``,
``paths_<preset>.png`` (the terrain with each variant's best path: Figures 9 and 10) and
``convergence_<preset>.png`` (best-so-far length against iteration, median and spread over
the seeds, both variants).  ``--sweep`` also varies the settings the paper leaves open
(window, q_max, tau0, fuzzy breakpoints) around the paper preset and writes ``sweep.md``.
"""

import argparse
import json
from pathlib import Path
import statistics
import sys
import time

import numpy as np

from ..core.params import PlannerConfig
from ..core.planner import Planner
from ..core.world.files import load_world
from ..core.world.spec import bundled_world_path

PAPER = {  # Table 2 of the paper: experiments 1-3 and the average
    'improved': {'length': [35.032, 34.871, 34.904], 'length_avg': 34.936,
                 'iterations': [43, 46, 50], 'iterations_avg': 47},
    'conventional': {'length': [44.381, 45.082, 45.128], 'length_avg': 44.864,
                     'iterations': [90, 88, 85], 'iterations_avg': 88},
}
VARIANTS = ('improved', 'conventional')

SWEEP = (
    ('paper preset', {}),
    ('max_lateral_step 1', {'max_lateral_step': 1}),
    ('max_lateral_step 2', {'max_lateral_step': 2}),
    ('max_lateral_step 3', {'max_lateral_step': 3}),
    ('q_max 1', {'q_max': 1.0, 'q_fixed': 0.5}),
    ('q_max 100', {'q_max': 100.0, 'q_fixed': 50.0}),
    ('tau0 0.1', {'tau0': 0.1}),
    ('tau0 10', {'tau0': 10.0}),
    ('fuzzy_d_points (0, 0.1, 0.3)', {'fuzzy_d_points': (0.0, 0.1, 0.3)}),
    ('fuzzy_d_points (0, 0.02, 0.1)', {'fuzzy_d_points': (0.0, 0.02, 0.1)}),
    ('fuzzy_nc_points (0, 0.2, 0.5)', {'fuzzy_nc_points': (0.0, 0.2, 0.5)}),
    ('max_lateral_step 2, d (0, 0.02, 0.1)', {'max_lateral_step': 2,
                                              'fuzzy_d_points': (0.0, 0.02, 0.1)}),
    ('max_lateral_step 2, prune, tau floor', {'max_lateral_step': 2, 'prune_dead_ends': True,
                                              'tau_min_ratio': 0.02}),
    ('distance_factor max', {'distance_factor': 'max'}),
    ('distance_factor max, max_lateral_step 2', {'distance_factor': 'max',
                                                 'max_lateral_step': 2}),
    ('distance_factor max, max_lateral_step 2, prune, tau floor', {
        'distance_factor': 'max', 'max_lateral_step': 2, 'prune_dead_ends': True,
        'tau_min_ratio': 0.02}),
)


def _progress(i, n, label):
    width = 30
    done = int(width * i / max(n, 1))
    sys.stderr.write(f'\r[{"#" * done}{"." * (width - done)}] {i}/{n} {label:<40}')
    sys.stderr.flush()
    if i == n:
        sys.stderr.write('\n')


def run_variants(planner, cfg, seeds, progress=None):
    """Plan ``seeds`` times per variant; return {variant: {lengths, iterations, ...}}."""
    out = {}
    for variant in VARIANTS:
        runs = []
        for s in range(seeds):
            runs.append(planner.plan(config=cfg.replace(variant=variant, seed=s)))
            if progress:
                progress(f'{variant} seed {s}')
        ok = [r for r in runs if r.ok]
        best = min(ok, key=lambda r: r.length) if ok else None
        out[variant] = {
            'lengths': [r.length if r.ok else None for r in runs],
            'iterations': [r.best_iteration for r in runs],
            'iterations_run': [r.iterations for r in runs],
            'dead_ants': [r.dead_ants for r in runs],
            'times_s': [r.planning_time_s for r in runs],
            'histories': [r.history_best for r in runs],
            'best_path': best.path.tolist() if best is not None else [],
            'optimum': runs[0].optimum,
        }
    return out


def factor_spread(planner, cfg):
    """
    How much D and 1/d vary within the Allowed sets of the paper's plan.

    Returns the medians, over the Allowed sets with two or more candidates, of max(D)/min(D)
    (the paper's D and the 'max' variant) and of max(1/d)/min(1/d).
    """
    from ..core.method.colony import line_distance
    from ..core.method.colony_loops import distance_factor_rows
    from ..core.layering.planes import LayeredGraph
    spec = planner.spec
    s, g = planner.grid.nearest_index(spec.start), planner.grid.nearest_index(spec.goal)
    graph = LayeredGraph.build(planner.grid, planner.allowed(0, cfg.max_lateral_step), s, g)
    rows = graph.colony_graph()
    pl = line_distance(graph.points, spec.start, spec.goal).reshape(-1)
    counts = np.diff(rows.indptr)
    starts = rows.indptr[:-1][counts > 0]               # the non-empty rows tile the edges
    several = counts[counts > 0] > 1                    # the Allowed sets of two or more
    out = {}
    for name, vals in (('D_sum', distance_factor_rows(rows, pl, 'sum')),
                       ('D_max', distance_factor_rows(rows, pl, 'max')),
                       ('inverse_distance', 1.0 / rows.dist)):
        hi = np.maximum.reduceat(vals, starts)[several]
        lo = np.minimum.reduceat(vals, starts)[several]
        ratio = hi / np.maximum(lo, 1e-12)
        out[name] = float(np.median(np.minimum(ratio, 1e12)))
    return out


def _stats(values):
    vals = [v for v in values if v is not None]
    if not vals:
        return None, None
    return statistics.mean(vals), (statistics.pstdev(vals) if len(vals) > 1 else 0.0)


def table_markdown(preset, data, optimum, seeds, spread=None):
    """Return a Markdown table shaped like the paper's Table 2."""
    head = ['algorithm', 'comparison'] + [f'Exp. {i + 1}' for i in range(seeds)] + \
        ['Average', 'Std. dev.', 'Paper (average)']
    note = ''
    if spread:
        note = (f' Within an Allowed set (median): max D / min D = {spread["D_sum"]:.4f}, '
                f'max (1/d) / min (1/d) = {spread["inverse_distance"]:.2f}.')
    lines = [f'**{preset} preset**, {seeds} seeds, 20 ants, up to 100 iterations; exact '
             f'layered optimum {optimum:.3f} m, straight line 20.100 m.{note}', '',
             '| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for variant in VARIANTS:
        d = data[variant]
        mean_l, sd_l = _stats(d['lengths'])
        mean_i, sd_i = _stats(d['iterations'])
        lens = ['-' if v is None else f'{v:.3f}' for v in d['lengths']]
        its = [str(v) for v in d['iterations']]
        lines.append(f'| {variant} ACO | Best path length | ' + ' | '.join(lens) +
                     f' | {mean_l:.3f} | {sd_l:.3f} | {PAPER[variant]["length_avg"]:.3f} |')
        lines.append('| | iterations | ' + ' | '.join(its) +
                     f' | {mean_i:.1f} | {sd_i:.1f} | {PAPER[variant]["iterations_avg"]} |')
    return '\n'.join(lines) + '\n'


def plot_paths(planner, data, preset, filename):
    """Terrain with each variant's best path: the paper's Figures 9 and 10."""
    from .plotting import pyplot, draw_path, draw_world
    plt = pyplot()
    fig = plt.figure(figsize=(12, 5.2))
    for k, (variant, fig_no) in enumerate((('conventional', 9), ('improved', 10))):
        ax = fig.add_subplot(1, 2, k + 1, projection='3d')
        draw_world(ax, planner)
        path = np.array(data[variant]['best_path']).reshape(-1, 3)
        best = min((v for v in data[variant]['lengths'] if v is not None), default=float('nan'))
        draw_path(ax, path, label=f'best of {len(data[variant]["lengths"])}: {best:.2f} m')
        ax.set_zlim(0, 12)
        ax.set_title(f'Fig. {fig_no}: the {variant} ACO ({preset} preset)')
        ax.legend(loc='upper left')
    fig.tight_layout()
    fig.savefig(filename, dpi=100)
    plt.close(fig)


def draw_variant_convergence(ax, data, optimum, title, iterations=100):
    """
    Draw each variant's best-so-far length per iteration: median and 10-90 % band over seeds.

    ``data`` is :func:`run_variants`' answer; a run that stopped early keeps its best to the
    last iteration.
    """
    for variant, colour in (('improved', 'tab:red'), ('conventional', 'tab:blue')):
        rows = []
        for h in data[variant]['histories']:
            h = np.array(h, dtype=float)
            rows.append(np.concatenate([h, np.full(iterations - len(h), h[-1] if len(h)
                                                   else np.nan)]))
        arr = np.array(rows)
        arr[~np.isfinite(arr)] = np.nan
        it = np.arange(1, iterations + 1)
        med = np.nanmedian(arr, axis=0)
        lo, hi = np.nanpercentile(arr, 10, axis=0), np.nanpercentile(arr, 90, axis=0)
        ax.plot(it, med, color=colour, label=f'{variant}: median of {len(rows)} seeds')
        ax.fill_between(it, lo, hi, color=colour, alpha=0.2, label=f'{variant}: 10-90 %')
    ax.axhline(optimum, color='k', ls='--', lw=1, label=f'layered optimum {optimum:.2f} m')
    ax.set_xlabel('iteration (NC)')
    ax.set_ylabel('best-so-far path length [m]')
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def plot_convergence(data, optimum, preset, filename, iterations=100):
    """Best-so-far length against iteration: median and 10-90 % band over the seeds."""
    from .plotting import pyplot
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    draw_variant_convergence(ax, data, optimum, f'Convergence, {preset} preset', iterations)
    fig.tight_layout()
    fig.savefig(filename, dpi=100)
    plt.close(fig)


def sweep(spec, seeds, planners, progress=None):
    """Vary the settings the paper leaves open around the paper preset."""
    rows = []
    for label, change in SWEEP:
        cfg = PlannerConfig.preset('paper', **change)
        key = cfg.max_lateral_step
        if key not in planners:
            planners[key] = Planner(spec, cfg)
        data = run_variants(planners[key], cfg, seeds)
        row = {'setting': label, 'change': {k: list(v) if isinstance(v, tuple) else v
                                            for k, v in change.items()}}
        for v in VARIANTS:
            lens = [x for x in data[v]['lengths'] if x is not None]
            row[v] = {'median_length': statistics.median(lens) if lens else None,
                      'median_iteration': statistics.median(data[v]['iterations'])}
        rows.append(row)
        if progress:
            progress(label)
    return rows


def sweep_markdown(rows, seeds, optimum):
    """Return the sweep as a Markdown table."""
    lines = [f'Paper preset with one setting changed, {seeds} seeds each; median best length '
             f'[m] and median iteration of the best (layered optimum {optimum:.3f} m; the '
             'paper: improved 34.936 m at 47, conventional 44.864 m at 88).', '',
             '| setting | improved length | improved iteration | conventional length | '
             'conventional iteration | improved shorter by |', '|---|---|---|---|---|---|']
    for r in rows:
        i, c = r['improved'], r['conventional']
        diff = (f'{100 * (c["median_length"] - i["median_length"]) / c["median_length"]:.1f} %'
                if i['median_length'] and c['median_length'] else '-')

        def f(x):
            return 'no path' if x is None else f'{x:.3f}'
        lines.append(f'| {r["setting"]} | {f(i["median_length"])} | '
                     f'{i["median_iteration"]:.0f} | {f(c["median_length"])} | '
                     f'{c["median_iteration"]:.0f} | {diff} |')
    return '\n'.join(lines) + '\n'


def main(argv=None) -> int:
    """Run the reproduction; returns 0."""
    parser = argparse.ArgumentParser(prog='python -m aco_planner reproduce', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seeds', type=int, default=10, help='experiments per variant')
    parser.add_argument('--out', default='out/reproduce', help='output directory')
    parser.add_argument('--world', default=None, help='world file (default: paper_terrain)')
    parser.add_argument('--sweep', action='store_true',
                        help='also sweep the settings the paper leaves open (sweep.md)')
    parser.add_argument('--sweep-seeds', type=int, default=5)
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    spec = load_world(args.world or bundled_world_path())
    total = 2 * 2 * args.seeds + (len(SWEEP) if args.sweep else 0)
    step = [0]

    def progress(label):
        step[0] += 1
        _progress(step[0], total, label)

    results = {'world': spec.source, 'seeds': args.seeds, 'paper': PAPER, 'presets': {}}
    planners = {}
    tables = []
    t0 = time.perf_counter()
    for preset in ('paper', 'default'):
        # both presets on the paper's planes: the reproduction is about its layered search
        cfg = PlannerConfig.preset(preset, ants=20, iterations=100, layering='planes')
        planner = planners.get(cfg.max_lateral_step) or Planner(spec, cfg)
        planners[cfg.max_lateral_step] = planner
        data = run_variants(planner, cfg, args.seeds, progress)
        optimum = data['improved']['optimum']
        spread = factor_spread(planner, cfg)
        results['presets'][preset] = {'config': cfg.to_dict(), 'optimum': optimum,
                                      'factor_spread': spread, 'variants': data}
        tables.append(table_markdown(preset, data, optimum, args.seeds, spread))
        plot_paths(planner, data, preset, out / f'paths_{preset}.png')
        plot_convergence(data, optimum, preset, out / f'convergence_{preset}.png')
    (out / 'table.md').write_text('\n'.join(tables))
    if args.sweep:
        rows = sweep(spec, args.sweep_seeds, planners, progress)
        results['sweep'] = rows
        (out / 'sweep.md').write_text(sweep_markdown(rows, args.sweep_seeds, optimum))
    (out / 'results.json').write_text(json.dumps(results, indent=1))
    print(''.join(t + '\n' for t in tables), end='')
    if args.sweep:
        print((out / 'sweep.md').read_text())
    print(f'wrote {out}/table.md, results.json, paths_*.png, convergence_*.png'
          f'{", sweep.md" if args.sweep else ""} in {time.perf_counter() - t0:.0f} s')
    return 0
