"""
``python -m aco_planner turns``: the minimum turn radius against the plain path.

For each world (the bundled worlds' own start and goal; ``--map MAP.3dmap``: ``--n``
scenarios of its ``.3dscen``, spread over its list) and each radius of ``--radii``, plans
each query without and with ``min_turn_radius`` and prints, over the queries: the length
with the radius over the length without (median, max), the share of queries whose every
corner got the full radius, the smallest ``turn_radius_min``, the largest turning angle at a
pose over its mean spacing times the radius (1: the radius exactly; the arcs' chords make
it a little more), whether every dense path is collision-free by the one-by-one FCL
reference, and the rounding's time (median, 95th percentile, max).  The turning angle is
also given over the shorter of a pose's two spacings.  A measurement, not a test.
"""

import argparse
import math
from pathlib import Path
import statistics

import numpy as np

from ..core.params import PlannerConfig
from ..core.planner import Planner
from ..core.world.files import load_world
from ..core.world.mapfiles import load_3dmap, load_3dscen
from ..core.world.spec import bundled_world_path

WORLDS = ('paper_terrain', 'mixed', 'wall_hole', 'one_box')


def _queries(args):
    """Yield (name, spec, [(start, goal), ...]) for each world asked for."""
    if args.map:
        spec = load_3dmap(Path(args.map))
        scen = load_3dscen(Path(args.map).with_name(Path(args.map).name + '.3dscen'))
        picked = [scen[i] for i in np.linspace(0, len(scen) - 1, args.n).astype(int)]
        yield Path(args.map).stem, spec, [(np.asarray(s.start, float) * spec.resolution,
                                           np.asarray(s.goal, float) * spec.resolution)
                                          for s in picked]
        return
    for name in args.worlds:
        spec = load_world(bundled_world_path(name))
        yield name, spec, [(np.asarray(spec.start), np.asarray(spec.goal))]


def turn_ratio(path, radius):
    """
    Return the largest turning angle at a pose over its spacing / ``radius``.

    Two figures: with the mean of the pose's two spacings (the discrete curvature) and with
    the shorter of them.
    """
    d = np.diff(path, axis=0)
    length = np.linalg.norm(d, axis=1)
    if len(length) < 2:
        return 0.0, 0.0
    cos = np.einsum('ij,ij->i', d[:-1], d[1:]) / (length[:-1] * length[1:])
    angle = np.arccos(np.clip(cos, -1.0, 1.0)) * radius
    return (float(np.max(angle / (0.5 * (length[:-1] + length[1:])))),
            float(np.max(angle / np.minimum(length[:-1], length[1:]))))


def _measure(planner, queries, radius):
    rows = []
    for start, goal in queries:
        plain = planner.plan(start, goal)
        turned = planner.plan(start, goal, PlannerConfig(min_turn_radius=radius))
        if not (plain.ok and turned.ok):
            continue
        path = turned.dense_path
        rows.append({
            'ratio': turned.length / plain.length, 'rmin': turned.turn_radius_min,
            'turn': turn_ratio(path, radius)[0], 'turn_min': turn_ratio(path, radius)[1],
            'free': bool(planner.collision.segments_free_reference(path[:-1], path[1:]).all()),
            'ms': 1e3 * turned.phase_times_s.get('turns', 0.0)})
    return rows


def main(argv=None) -> int:
    """Print the table; return 0 when every rounded path is collision-free."""
    parser = argparse.ArgumentParser(prog='python -m aco_planner turns', description=__doc__)
    parser.add_argument('--radii', type=float, nargs='+', default=[1.0, 2.0, 4.0])
    parser.add_argument('--worlds', nargs='+', default=list(WORLDS))
    parser.add_argument('--map', default=None, help='a MovingAI .3dmap (its .3dscen beside it)')
    parser.add_argument('--n', type=int, default=20, help='scenarios of --map (default 20)')
    args = parser.parse_args(argv)
    print(f"{'world':<14} {'R [m]':>5} {'n':>3} {'len ratio med/max':>18} {'full R':>6} "
          f"{'min R':>6} {'turn max':>8} {'(short s)':>9} {'free':>5} {'ms med/p95/max':>17}")
    all_free = True
    for name, spec, queries in _queries(args):
        planner = Planner(spec, precompute=False)
        planner.plan(*queries[0])                        # compiles, fills the caches
        planner.plan(*queries[0], PlannerConfig(min_turn_radius=args.radii[0]))
        for radius in args.radii:
            rows = _measure(planner, queries, radius)
            if not rows:
                print(f'{name:<14} {radius:5g}   0 (no plan)')
                continue
            ratios = [r['ratio'] for r in rows]
            ms = sorted(r['ms'] for r in rows)
            full = sum(r['rmin'] >= radius - 1e-9 for r in rows) / len(rows)
            free = all(r['free'] for r in rows)
            all_free &= free
            rmin = min(r['rmin'] for r in rows)
            print(f'{name:<14} {radius:5g} {len(rows):3d} {statistics.median(ratios):8.3f} / '
                  f'{max(ratios):6.3f} {100 * full:5.0f}% '
                  f"{rmin if math.isfinite(rmin) else float('inf'):6.2f} "
                  f"{max(r['turn'] for r in rows):8.3f} {max(r['turn_min'] for r in rows):9.3f} "
                  f'{str(free):>5} '
                  f'{statistics.median(ms):5.1f}/{ms[int(round(0.95 * (len(ms) - 1)))]:5.1f}/'
                  f'{ms[-1]:5.1f}')
    return 0 if all_free else 1
