"""
``python -m aco_planner perf``: loading and planning times, and lengths over seeds.

Prints, for one world and one configuration: the median time to load the world (FCL objects,
free-point mask and the Allowed sets a later plan reuses), the median time of a plan on the
loaded world split into its phases, and, per variant, the length over ``--seeds`` seeds
beside the exact layered optimum.  A measurement, not a test: nothing here passes or fails.
"""

import json
import statistics
import time

from ..core.planner import Planner


def _median(values):
    return statistics.median(values) if values else float('nan')


def run_perf(args, cfg, spec) -> int:
    """Measure and print; returns the exit code 0."""
    loads = []
    planner = None
    for _ in range(max(args.repeats, 1) + 1):
        t0 = time.perf_counter()
        planner = Planner(spec, cfg)
        loads.append(time.perf_counter() - t0)
    loads = loads[1:]                  # the first load also pays imports and first calls
    phases, totals = {}, []
    Planner(spec, cfg).plan(config=cfg)          # warm-up: imports, compiled loops
    first = planner.plan(config=cfg)             # a loaded world's first plan: builds its graph
    for r in range(max(args.repeats, 1)):
        res = planner.plan(config=cfg.replace(seed=cfg.seed + r))
        totals.append(res.planning_time_s)
        for k, v in res.phase_times_s.items():
            phases.setdefault(k, []).append(v)
    collision = _collision_throughput(planner)
    variants = {}
    for variant in ('improved', 'conventional', 'exact'):
        lengths, iters, times, gaps = [], [], [], []
        for s in range(args.seeds if variant != 'exact' else 1):
            res = planner.plan(config=cfg.replace(variant=variant, seed=s))
            if res.ok:
                lengths.append(res.length)
                gaps.append(res.gap_percent)
            iters.append(res.best_iteration)
            times.append(res.planning_time_s)
            optimum = res.optimum
        variants[variant] = {
            'best_length': min(lengths) if lengths else None,
            'median_length': _median(lengths) if lengths else None,
            'median_gap_percent': _median(gaps) if gaps else None,
            'max_gap_percent': max(gaps) if gaps else None,
            'median_best_iteration': _median(iters),
            'median_time_ms': 1e3 * _median(times),
            'solved': len(lengths),
            'runs': len(times),
            'optimum': optimum,
        }
    out = {
        'world': spec.source,
        'grid_points': planner.grid.size,
        'grid_shape': list(planner.grid.shape),
        'ants': cfg.ants,
        'iterations': cfg.iterations,
        'load_ms_median': 1e3 * _median(loads),
        'plan_ms_median': 1e3 * _median(totals),
        'first_plan_ms': 1e3 * first.planning_time_s,
        'first_plan_phase_ms': {k: 1e3 * v for k, v in first.phase_times_s.items()},
        'layering': first.layering,
        'phase_ms_median': {k: 1e3 * _median(v) for k, v in phases.items()},
        'variants': variants,
        'collision': collision,
        'config': cfg.to_dict(),
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"world {out['world']}: grid {out['grid_shape']} = {out['grid_points']} points, "
          f'{cfg.ants} ants, up to {cfg.iterations} iterations, '
          f'max_lateral_step {cfg.max_lateral_step}')
    print(f"load (median of {len(loads)}): {out['load_ms_median']:.1f} ms")
    ph = ', '.join(f'{k} {v:.1f} ms' for k, v in out['first_plan_phase_ms'].items())
    print(f"first plan on the loaded world ({out['layering']}): {out['first_plan_ms']:.1f} ms "
          f'({ph})')
    ph = ', '.join(f'{k} {v:.1f} ms' for k, v in out['phase_ms_median'].items())
    print(f"plan, {cfg.variant} (median of {len(totals)}): {out['plan_ms_median']:.1f} ms "
          f'({ph})')
    print(f"{'variant':<13}{'best':>9}{'median':>9}{'gap med':>9}{'gap max':>9}"
          f"{'best it':>9}{'time ms':>9}  solved")
    for name, v in variants.items():
        def f(x, spec='9.3f'):
            return format(x, spec) if x is not None else format('-', '>9')
        print(f"{name:<13}{f(v['best_length'])}{f(v['median_length'])}"
              f"{f(v['median_gap_percent'], '8.2f')}%{f(v['max_gap_percent'], '8.2f')}%"
              f"{v['median_best_iteration']:>9.1f}{v['median_time_ms']:>9.1f}"
              f"  {v['solved']}/{v['runs']}")
    print(f"exact optimum of the graph: {variants['exact']['optimum']:.3f} m")
    c = collision
    print(f"collision, {c['segments']} random segments: batch {c['batch_us']:.2f} us/segment, "
          f"one-by-one fcl.collide {c['reference_us']:.1f} us/segment "
          f"({c['reference_us'] / c['batch_us']:.0f}x), answers equal: {c['equal']}")
    return 0


def _collision_throughput(planner, n=2000):
    """Time batch segment checks against one fcl.collide call per (segment, object)."""
    import numpy as np
    spec = planner.spec
    rng = np.random.default_rng(0)
    lo, hi = np.asarray(spec.bounds_min), np.asarray(spec.bounds_max)
    p0 = rng.uniform(lo, hi, (n, 3))
    step = 2.0 * spec.resolution
    p1 = np.clip(p0 + rng.uniform(-step, step, (n, 3)), lo, hi)
    t0 = time.perf_counter()
    batch = planner.collision.segments_free(p0, p1)
    t1 = time.perf_counter()
    ref = planner.collision.segments_free_reference(p0, p1)
    t2 = time.perf_counter()
    return {'segments': n, 'batch_us': 1e6 * (t1 - t0) / n, 'reference_us': 1e6 * (t2 - t1) / n,
            'equal': bool(np.array_equal(batch, ref)), 'objects': len(planner.collision.objects)}


ABLATION_STEPS = (
    ('paper preset (whole-plane Allowed sets)', {}),
    ('+ max_lateral_step 2', {'max_lateral_step': 2}),
    ('+ prune_dead_ends', {'prune_dead_ends': True}),
    ('+ stall_iterations 15', {'stall_iterations': 15}),
    ('+ tau_min_ratio 0.02', {'tau_min_ratio': 0.02}),
    ('+ local_search', {'local_search': True}),
    ('+ shortcut (= default)', {'shortcut': True}),
    ('  default + elitist_weight 5', {'elitist_weight': 5.0}),
    ('  default + rho 0.3', {'rho': 0.3, 'elitist_weight': 0.0}),
    ('  default + distance_factor max', {'rho': 0.7, 'distance_factor': 'max'}),
    ('  default + local_search_radius 1', {'distance_factor': 'sum', 'local_search_radius': 1,
                                           'local_search_rounds': 4}),
)


def run_ablation(args, cfg, spec) -> int:
    """
    Print the effect of each departure from the paper, switched on one after another.

    Starts from the ``paper`` preset (with the command line's other options) and applies the
    steps of ``ABLATION_STEPS`` cumulatively; the rows after the defaults each change one
    setting of the defaults.  For each: the improved and conventional variants over
    ``--seeds`` seeds, median gap to the layered optimum, median best iteration and time.
    """
    from ..core.params import PlannerConfig
    base = PlannerConfig.preset('paper', seed=0, ants=cfg.ants, iterations=cfg.iterations)
    rows = []
    planners = {}
    current = base
    for label, change in ABLATION_STEPS:
        current = current.replace(**change)
        key = current.max_lateral_step
        if key not in planners:
            planners[key] = Planner(spec, current)
        row = {'step': label, 'config': current.to_dict()}
        for variant in ('improved', 'conventional'):
            gaps, iters, times, dead = [], [], [], []
            for s in range(args.seeds):
                res = planners[key].plan(config=current.replace(variant=variant, seed=s))
                gaps.append(res.gap_percent if res.ok else float('nan'))
                iters.append(res.best_iteration)
                times.append(res.planning_time_s)
                dead.append(res.dead_ants)
            row[variant] = {'median_gap_percent': _median(gaps), 'max_gap_percent': max(gaps),
                            'median_best_iteration': _median(iters),
                            'median_time_ms': 1e3 * _median(times),
                            'median_dead_ants': _median(dead)}
        rows.append(row)
    if args.json:
        print(json.dumps({'world': spec.source, 'seeds': args.seeds, 'rows': rows}, indent=2))
        return 0
    print(f'world {spec.source}: {args.seeds} seeds, {base.ants} ants, up to '
          f'{base.iterations} iterations; gap = median (max) % above the layered optimum')
    print(f"{'settings':<42}{'improved gap':>16}{'it':>5}{'ms':>7}{'dead':>6}"
          f"{'conventional gap':>19}{'it':>5}{'ms':>7}")
    for row in rows:
        i, c = row['improved'], row['conventional']
        print(f"{row['step']:<42}"
              f"{i['median_gap_percent']:>7.2f} ({i['max_gap_percent']:>6.2f})"
              f"{i['median_best_iteration']:>5.0f}"
              f"{i['median_time_ms']:>7.1f}{i['median_dead_ants']:>6.0f}"
              f"{c['median_gap_percent']:>10.2f} ({c['max_gap_percent']:>6.2f})"
              f"{c['median_best_iteration']:>5.0f}{c['median_time_ms']:>7.1f}")
    return 0
