"""
``python -m aco_planner scale``: large, mostly empty outdoor maps, planned corner to corner.

Writes ``.3dmap`` files of an open area with pillars of 2 x 2 cells (1 m cells, random
heights up to 0.9 of the map's, a fixed seed, ``--seed`` another; ``ground1500`` on a ground
plane; ``pillars4000`` and ``pillars12000`` with pillars 20 to 250 and 20 to 360 cells
high, planned to a goal off the diagonal: ``GOALS``), then plans
each from corner to corner with ``python -m aco_planner plan`` in a process of its own
under an address-space limit
(``ulimit -v``, ``--limit-gb``), and reports per map: the exit code and the plan's status,
the wall time of the whole command (load, build, plan), its planning time, the peak resident
memory (the process's ``ru_maxrss``), the length against the straight line, and whether the
path is collision-free by the exact voxel test (in this process, on the map's bricks).  A map
the planner refuses must be refused by the world budget's one line (exit 2), never a
traceback.

``--package DIR`` runs another checkout's planner in the child (its ``PYTHONPATH``), so that
the same command measures before and after a change; ``--param NAME=VALUE`` plans with a
parameter other than its default (``geodesic_tube=0``: the whole corridor); ``--peer`` also
plans each map with the sparse compiled A* + shortcut
(:mod:`aco_planner.evaluation.sparse_peer`) in a child of its own, and reports the ratios.
``--dense-against-blocks MAP.3dmap`` instead plans scenarios of a MovingAI map both ways in
one process (the same paths, the time ratio): what the sizes below which a world stays dense
are chosen by; ``--stages MAP`` the resident memory after each step of one plan in this
process.
"""

import argparse
import json
import os
from pathlib import Path
import resource
import subprocess
import sys
import time

import numpy as np

# name -> (X, Y, Z, pillars, a ground plane at z = 0[, the pillars' least and largest
# height in cells: default 1 to 0.91 Z])
MAPS = {
    'open1500': (1500, 1500, 150, 800, False),
    'ground1500': (1500, 1500, 150, 800, True),
    'open4000': (4000, 4000, 300, 800, False),
    'pillars4000': (4000, 4000, 300, 800, False, 20, 250),
    'pillars12000': (12000, 12000, 400, 2000, False, 20, 360),
    'open40000': (40000, 40000, 2000, 8, False),
}


# the goal where it is not the far corner (2, 2, 1) -> (X - 3, Y - 3, 1): a route off the
# diagonal, along which the 26-connected shortest routes are many (a wide corridor)
GOALS = {'pillars4000': (3900, 3800, 5), 'pillars12000': (11700, 11400, 5)}


# an OcTree's keys are 16 bits: at 1 m cells it holds coordinates below 32,768 m (a leaf
# beyond is dropped), so a wider map has no OctoMap of its own
OCTOMAP_MAX_CELLS = 32_767


def pillar_cells(dims, pillars, seed=0, ground=False, heights=None) -> np.ndarray:
    """
    Return the occupied cells (N, 3) of pillars of 2 x 2 cells standing on z = 0.

    ``heights``: the least and the largest height in cells (default 1 to 0.91 of the map's).
    """
    x_n, y_n, z_n = dims
    rng = np.random.default_rng(seed)
    xs = rng.integers(4, x_n - 6, pillars)
    ys = rng.integers(4, y_n - 6, pillars)
    lo, hi = heights if heights else (1, max(int(0.91 * z_n), 2) - 1)
    hs = rng.integers(lo, hi + 1, pillars)
    parts = [np.stack([np.full(h, x + dx), np.full(h, y + dy), np.arange(h)], axis=1)
             for x, y, h in zip(xs, ys, hs) for dx in (0, 1) for dy in (0, 1)]
    if ground:
        xy = np.indices((x_n, y_n)).reshape(2, -1).T
        parts.append(np.concatenate([xy, np.zeros((len(xy), 1), xy.dtype)], axis=1))
    return np.unique(np.concatenate(parts), axis=0)


def write_map(path: Path, dims, cells):
    """Write a ``.3dmap`` of the dimensions and cells."""
    with open(path, 'w', encoding='ascii') as f:
        f.write('voxel {} {} {}\n'.format(*dims))
        np.savetxt(f, cells, fmt='%d')


def write_octomap(path: Path, cells):
    """Write the cells (unit cubes centred at cell + 1/2) as an OctoMap ``.bt``."""
    import octomap
    tree = octomap.OcTree(1.0)
    for c in np.asarray(cells, dtype=float) + 0.5:
        tree.updateNode(c, True, lazy_eval=True)
    tree.updateInnerOccupancy()
    tree.writeBinary(str(path).encode())


def run_plan(world: Path, start, goal, limit_gb: float, package=None, timeout=1800.0,
             extra=()) -> dict:
    """Plan in a child process under ``limit_gb`` of address space; return its figures."""
    cmd = [sys.executable, '-m', 'aco_planner', 'plan', '--world', str(Path(world).resolve()),
           '--json', '--start', *map(str, start), '--goal', *map(str, goal), *extra]
    env = dict(os.environ)
    if package:
        env['PYTHONPATH'] = str(package)
    limit = int(limit_gb * 2 ** 30)

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    t0 = time.perf_counter()
    # (in the package's folder: ``-m`` imports from the working directory first)
    child = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                             preexec_fn=cap, text=True, cwd=package or None)
    try:
        out, err = child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        child.kill()
        out, err = child.communicate()
    wall = time.perf_counter() - t0
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)   # (the largest child so far)
    figures = {'exit': child.returncode, 'wall_s': wall, 'peak_rss_mib': usage.ru_maxrss / 1024,
               'stderr_tail': err.strip().splitlines()[-1] if err.strip() else ''}
    try:
        figures['plan'] = json.loads(out)
    except ValueError:
        figures['plan'] = None
    return figures


def _peak_of_one(world, start, goal, limit_gb, package, extra=()):
    """Run :func:`run_plan` in a fresh grandchild so that ``ru_maxrss`` is this plan's own."""
    code = ('import json, sys; from aco_planner.evaluation.scale import run_plan; '
            'print(json.dumps(run_plan(*json.loads(sys.argv[1]))))')
    arg = json.dumps([str(world), list(start), list(goal), limit_gb, package, 1800.0,
                      list(extra)])
    env = dict(os.environ)
    env['PYTHONPATH'] = str(Path(__file__).resolve().parents[2])
    got = subprocess.run([sys.executable, '-c', code, arg], capture_output=True, text=True,
                         env=env, check=True)
    return json.loads(got.stdout)


def run_peer(world: Path, start, goal, limit_gb: float, timeout=1800.0) -> dict:
    """Plan with the sparse A* + shortcut peer in a child under ``limit_gb``; its figures."""
    code = ('import json, sys; from aco_planner.evaluation.sparse_peer import peer_figures; '
            'print(json.dumps(peer_figures(*json.loads(sys.argv[1]))))')
    arg = json.dumps([str(Path(world).resolve()), list(map(float, start)),
                      list(map(float, goal))])
    env = dict(os.environ)
    env['PYTHONPATH'] = str(Path(__file__).resolve().parents[2])
    limit = int(limit_gb * 2 ** 30)

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    got = subprocess.run([sys.executable, '-c', code, arg], capture_output=True, text=True,
                         env=env, preexec_fn=cap, timeout=timeout)
    if got.returncode != 0:
        tail = got.stderr.strip().splitlines()[-1:] or ['']
        return {'peer_error': f'exit {got.returncode}: {tail[0][:300]}'}
    return {'peer_' + k if not k.startswith('peer_') else k: v
            for k, v in json.loads(got.stdout).items()}


def collision_free(world: Path, path) -> bool:
    """Return whether every segment of ``path`` is free in the map (exact voxel test)."""
    from ..core.collision.checker import CollisionWorld
    from ..core.world.files import load_world
    spec = load_world(world)
    pts = np.asarray(path, dtype=float)
    return bool(len(pts) >= 2 and CollisionWorld(spec).segments_free(pts[:-1], pts[1:]).all())


def dense_against_blocks(map_path, n=40, seed=0) -> dict:
    """
    Plan ``n`` scenarios of a MovingAI map on dense arrays and on bricks and pages, in turn.

    The same plans (checked: equal paths) and the time ratio per query, blocks / dense: what
    the thresholds below which a world stays dense are chosen by.
    """
    from .movingai import sample_scenarios
    from ..core import blocks
    from ..core.params import PlannerConfig
    from ..core.planner import Planner
    from ..core.warmup import warm_blocks, warm_up
    from ..core.world.mapfiles import load_3dmap, load_3dscen
    warm_up()
    spec = load_3dmap(map_path)
    queries = sample_scenarios(load_3dscen(str(map_path) + '.3dscen'), n, seed)
    dense = Planner(spec, PlannerConfig())
    warm_blocks()
    with blocks.forced():
        paged = Planner(spec, PlannerConfig())
    ratios, same = [], 0
    for q in queries:
        t0 = time.perf_counter()
        a = dense.plan(q.start, q.goal)
        t1 = time.perf_counter()
        with blocks.forced():
            b = paged.plan(q.start, q.goal)
        t2 = time.perf_counter()
        ratios.append((t2 - t1) / max(t1 - t0, 1e-9))
        same += int(a.status == b.status and np.array_equal(a.path, b.path))
    r = np.asarray(ratios)
    return {'map': str(map_path), 'queries': len(queries), 'same_paths': same,
            'ratio_median': float(np.median(r)), 'ratio_p95': float(np.percentile(r, 95)),
            'ratio_max': float(r.max())}


def _resident_mib() -> float:
    """Return this process's resident memory now [MiB] (``VmRSS``)."""
    with open('/proc/self/status', encoding='ascii') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024
    return float('nan')


def stages(world) -> list:
    """
    Return ``(step, resident MiB, seconds)`` of each step of one corner-to-corner plan.

    The imports (and the compiled loops' cache), the loops' versions for bricks and pages,
    reading the map, the planner (the collision world, the page table), the plan; then the
    bytes of the occupancy and of the page table [MiB], and the pages the plan's searches
    hold (seconds None).
    """
    from ..core import planner as planner_module
    from ..core.params import PlannerConfig
    from ..core.warmup import warm_blocks
    from ..core.world.files import load_world
    out = [('imports', _resident_mib(), None)]

    def step(name, run):
        t0 = time.perf_counter()
        got = run()
        out.append((name, _resident_mib(), time.perf_counter() - t0))
        return got

    # (what the first large map's planner loads)
    step("the loops' versions for bricks and pages", warm_blocks)
    spec = step('map read', lambda: load_world(world))
    planner = step('planner made', lambda: planner_module.Planner(spec, PlannerConfig()))
    hi = [int(round(v)) for v in spec.bounds_max]
    step('planned', lambda: planner.plan((2, 2, 1), (hi[0] - 2, hi[1] - 2, 1)))
    grids = planner.collision.voxel_grids
    out.append(('(the occupancy', sum(g.nbytes for g in grids) / 2 ** 20, None))
    memory = planner._graphs.memory
    if memory is not None and memory.paged:
        out.append(('the page table', memory.free[0].nbytes / 2 ** 20, None))
        out.append(('pages written', memory.pages_used(), None))
    return out


def main(argv=None) -> int:
    """Entry point of ``python -m aco_planner scale``."""
    parser = argparse.ArgumentParser(prog='aco_planner scale',
                                     description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('--maps', nargs='+', choices=sorted(MAPS), default=sorted(MAPS),
                        help='the maps to plan on (default: all)')
    parser.add_argument('--out', default='out/scale', help='where the maps are written')
    parser.add_argument('--limit-gb', type=float, default=16.0,
                        help='address-space limit of the planning process (ulimit -v) [GiB]')
    parser.add_argument('--package', default=None, metavar='DIR',
                        help="another checkout's root: its planner runs in the child")
    parser.add_argument('--octomap', action='store_true',
                        help='also write each map as an OctoMap .bt and plan on that (maps '
                             'of at most 32,767 cells a side: an OcTree holds no more)')
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    parser.add_argument('--dense-against-blocks', metavar='MAP.3dmap', default=None,
                        help='instead: plan scenarios of a MovingAI map on dense arrays and on '
                             'bricks and pages, and print the time ratio')
    parser.add_argument('--n', type=int, default=40, help='--dense-against-blocks: scenarios')
    parser.add_argument('--stages', metavar='MAP', default=None,
                        help='instead: the resident memory after each step of one plan on a '
                             'map, in this process')
    parser.add_argument('--seed', type=int, default=0, help="the pillars' seed (default 0)")
    parser.add_argument('--peer', action='store_true',
                        help='also plan each map with the sparse compiled A* + shortcut '
                             '(evaluation/sparse_peer.py), in a child of its own: the time and '
                             'length ratios')
    parser.add_argument('--param', action='append', default=[], metavar='NAME=VALUE',
                        help='a planner parameter other than its default (repeatable), e.g. '
                             '--param geodesic_tube=0')
    args = parser.parse_args(argv)
    args.flags = []
    for item in args.param:
        name, sep, value = item.partition('=')
        if not sep:
            parser.error(f'--param {item!r}: expected NAME=VALUE')
        args.flags += ['--' + name.replace('_', '-'), value]
    if args.stages:
        print('; '.join(
            (f'{k} {v:,})' if k == 'pages written' else f'{k} {v:,.1f} MiB')
            + ('' if t is None else f' ({t:.2f} s)') for k, v, t in stages(args.stages)))
        return 0
    if args.dense_against_blocks:
        got = dense_against_blocks(args.dense_against_blocks, args.n)
        print(json.dumps(got) if args.json else
              f"{got['map']}: {got['queries']} scenarios, the same path on "
              f"{got['same_paths']}; plan time on bricks and pages / on dense arrays: median "
              f"{got['ratio_median']:.2f}, 95th percentile {got['ratio_p95']:.2f}, max "
              f"{got['ratio_max']:.2f}")
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = {}
    for name in args.maps:
        x_n, y_n, z_n, pillars, ground, *heights = MAPS[name]
        world = out / f'{name}.3dmap'
        cells = pillar_cells((x_n, y_n, z_n), pillars, seed=args.seed, ground=ground,
                             heights=heights)
        world = out / f'{name}-{args.seed}.3dmap' if args.seed else world
        if not world.is_file():
            write_map(world, (x_n, y_n, z_n), cells)
        start, goal = (2, 2, 1), GOALS.get(name, (x_n - 3, y_n - 3, 1))
        runs = [(name, world, start, goal, tuple(args.flags))]
        if args.octomap and max(x_n, y_n, z_n) <= OCTOMAP_MAX_CELLS:
            bt = out / f'{name}.bt'
            if not bt.is_file():
                write_octomap(bt, cells)
            # an OctoMap's cells are centred at k + 1/2: the same map, shifted by half a
            # cell, and the tree's bounds are its leaves' box, so the map's are given
            half = tuple(v + 0.5 for v in start), tuple(v + 0.5 for v in goal)
            runs.append((name + '.bt', bt, *half, (
                '--bounds-min', '0.5', '0.5', '0.5', '--bounds-max', str(x_n - 0.5),
                str(y_n - 0.5), str(z_n - 0.5))))
        for label, path, start, goal, extra in runs:
            got = _peak_of_one(path, start, goal, args.limit_gb, args.package, extra)
            plan = got.pop('plan')
            row = dict(got, cells=int(x_n) * y_n * z_n, occupied=len(cells))
            if plan is not None:
                row.update(status=plan['status'], planning_s=plan['planning_time_s'],
                           length=plan['length'],
                           straight=float(np.linalg.norm(np.subtract(goal, start))))
                row['collision_free'] = (collision_free(path, plan['path'])
                                         if plan['path'] else None)
            if args.peer and not label.endswith('.bt'):
                row.update(run_peer(path, start, goal, args.limit_gb))
                if 'peer_s' in row and plan is not None and row['peer_found']:
                    row['time_ratio'] = plan['planning_time_s'] / row['peer_s']
                    row['length_ratio'] = plan['length'] / row['peer_length']
            rows[label] = row
            if not args.json:
                print(_line(label, MAPS[name], row, args.limit_gb), flush=True)
    if args.json:
        print(json.dumps(rows, indent=1))
    return 0


def _line(name, size, row, limit_gb) -> str:
    dims = ' x '.join(map(str, size[:3]))
    head = (f'{name}: {dims} cells ({row["occupied"]:,} occupied), ulimit -v {limit_gb:g} GiB: '
            f'exit {row["exit"]}, {row["wall_s"]:.1f} s in all, peak resident '
            f'{row["peak_rss_mib"]:,.0f} MiB')
    if 'time_ratio' in row:
        head += (f'; peer (sparse A* + shortcut) {1000 * row["peer_s"]:.0f} ms, '
                 f'{row["peer_length"]:.1f} m, peak {row["peer_peak_rss_mib"]:,.0f} MiB: '
                 f'planning / peer {row["time_ratio"]:.1f}, length / peer '
                 f'{row["length_ratio"]:.4f}')
    elif 'peer_error' in row:
        head += f'; peer {row["peer_error"]}'
    if row.get('collision_free') is not None:
        return (head + f'; {row["status"]}, planning {1000 * row["planning_s"]:.0f} ms, '
                f'length {row["length"]:.1f} m (straight line {row["straight"]:.1f} m), '
                f'collision-free: {row["collision_free"]}')
    if 'status' in row:
        return head + f'; {row["status"]}, no path'
    return head + f'; {row["stderr_tail"][:400]}'


if __name__ == '__main__':
    sys.exit(main())
