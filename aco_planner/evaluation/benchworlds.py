"""
World families of the benchmark, generated from fixed seeds (no files needed).

Each function returns a :class:`~aco_planner.core.world.spec.WorldSpec` with a start and a goal;
obstacles are kept clear of both.  ``city`` also makes the scaling series.
"""

import numpy as np

from ..core.world.files import load_world
from ..core.world.spec import bundled_world_path, parse_world


def _clear(c, r, ends, margin=2.0):
    return all(np.linalg.norm(np.subtract(c[:len(e)], e[:len(c)])) > r + margin for e in ends)


def paper():
    """Return the paper world (config/worlds/paper_terrain.yaml)."""
    return load_world(bundled_world_path())


def forest(seed=1, n=45):
    """Return 40 x 40 x 10 m with vertical cylinders (trunks) from the ground to the top."""
    rng = np.random.default_rng(seed)
    start, goal = [0.0, 20.0, 5.0], [40.0, 20.0, 5.0]
    obs = []
    while len(obs) < n:
        c = rng.uniform(3, 37, 2)
        r = float(rng.uniform(0.6, 1.5))
        if _clear(c, r, [start[:2], goal[:2]]):
            obs.append({'type': 'cylinder', 'center': [float(c[0]), float(c[1]), 5.0],
                        'radius': r, 'height': 10.0})
    return parse_world({'bounds': {'min': [0, 0, 0], 'max': [40, 40, 10]}, 'resolution': 1.0,
                        'robot_radius': 0.2, 'start': start, 'goal': goal, 'obstacles': obs},
                       source=f'forest(seed={seed})')


def city(nx=41, ny=41, nz=21, seed=2):
    """
    Return a city of box buildings on a block lattice, ``nx x ny x nz`` grid points at 1 m.

    Buildings (footprints 3-6 m, heights 30-90 % of the volume) stand on 8 m blocks; the
    start and goal lie at 1 m height in opposite corners, so a path crosses the city.
    """
    rng = np.random.default_rng(seed)
    sx, sy, sz = nx - 1, ny - 1, nz - 1
    start, goal = [0.0, 2.0, 1.0], [float(sx), float(sy - 2), 1.0]
    obs = []
    for bx in np.arange(4.0, sx - 3, 8.0):
        for by in np.arange(4.0, sy - 3, 8.0):
            w, d = rng.uniform(3, 6, 2)
            h = float(rng.uniform(0.3, 0.9) * sz)
            c = [float(bx + rng.uniform(-1, 1)), float(by + rng.uniform(-1, 1)), h / 2]
            if _clear(c[:2], max(w, d) / 2, [start[:2], goal[:2]]):
                obs.append({'type': 'box', 'center': c, 'size': [float(w), float(d), h],
                            'rpy': [0.0, 0.0, float(rng.uniform(-0.3, 0.3))]})
    return parse_world({'bounds': {'min': [0, 0, 0], 'max': [sx, sy, sz]}, 'resolution': 1.0,
                        'robot_radius': 0.3, 'start': start, 'goal': goal, 'obstacles': obs},
                       source=f'city({nx}x{ny}x{nz}, seed={seed})')


def spheres_wall(seed=3, n=25):
    """Return 30 m cube: floating spheres, and a wall at x = 15 with one 4 m square hole."""
    rng = np.random.default_rng(seed)
    start, goal = [0.0, 8.0, 8.0], [30.0, 8.0, 8.0]
    hole = (22.0, 20.0)                                   # (y, z) centre, 4 m square
    obs = [
        {'type': 'box', 'center': [15, (hole[0] - 2) / 2, 15], 'size': [1, hole[0] - 2, 30]},
        {'type': 'box', 'center': [15, (hole[0] + 2 + 30) / 2, 15],
         'size': [1, 30 - hole[0] - 2, 30]},
        {'type': 'box', 'center': [15, hole[0], (hole[1] - 2) / 2], 'size': [1, 4, hole[1] - 2]},
        {'type': 'box', 'center': [15, hole[0], (hole[1] + 2 + 30) / 2],
         'size': [1, 4, 30 - hole[1] - 2]},
    ]
    while len(obs) < 4 + n:
        c = rng.uniform(2, 28, 3)
        r = float(rng.uniform(1.0, 2.5))
        if abs(c[0] - 15) > r + 1 and _clear(c, r, [start, goal]):
            obs.append({'type': 'sphere', 'center': [float(v) for v in c], 'radius': r})
    return parse_world({'bounds': {'min': [0, 0, 0], 'max': [30, 30, 30]}, 'resolution': 1.0,
                        'robot_radius': 0.3, 'start': start, 'goal': goal, 'obstacles': obs},
                       source=f'spheres_wall(seed={seed})')


SCALING = ((21, 21, 21), (41, 41, 21), (81, 81, 41), (101, 101, 51))


def suite(quick=False):
    """Return [(name, WorldSpec, is_scaling)] of the benchmark (quick: the small ones)."""
    worlds = [('paper', paper(), False)]
    if not quick:
        worlds += [('forest', forest(), False), ('spheres_wall', spheres_wall(), False)]
    sizes = SCALING[:1] if quick else SCALING
    for s in sizes:
        worlds.append((f'city {s[0]}x{s[1]}x{s[2]}', city(*s), True))
    return worlds


def by_name(name):
    """Return the benchmark world called ``name`` (forest, spheres_wall, cityN), or None."""
    sizes = {f'city{s[0]}': s for s in SCALING}
    if name in sizes:
        return city(*sizes[name])
    return {'forest': forest, 'spheres_wall': spheres_wall}.get(name, lambda: None)()
