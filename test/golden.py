"""
The golden set: fixed plans whose paths, lengths, iterations and statuses a change must keep.

``python test/golden.py --write`` records them into ``test/data/golden.json``;
``test/core/test_golden.py`` plans them again and compares.  The cases: the paper world with the
improved, conventional and exact variants (3 seeds) and the paper preset (2 seeds), a city
world, and 20 scenarios each of the shared MovingAI maps Simple and Complex (spread over their
published lengths), on both layerings where the planner picks (``auto``).
"""

import json
from pathlib import Path
import sys

import numpy as np
from paths import MOVINGAI, ROOT

GOLDEN = ROOT / 'test' / 'data' / 'golden.json'


def cases():
    """Yield (name, WorldSpec factory, [(start, goal, PlannerConfig kwargs)])."""
    from aco_planner.core.world.mapfiles import load_3dmap, load_3dscen
    from aco_planner.core.world.files import load_world
    from aco_planner.evaluation.benchworlds import city
    from aco_planner.evaluation.movingai import sample_scenarios

    def paper():
        return load_world(ROOT / 'config' / 'worlds' / 'paper_terrain.yaml')
    runs = []
    for variant in ('improved', 'conventional', 'exact'):
        for layering in ('planes', 'geodesic'):
            for seed in range(3 if variant != 'exact' else 1):
                runs.append((None, None, {'variant': variant, 'seed': seed,
                                          'layering': layering}))
    for variant in ('improved', 'conventional'):
        for seed in range(2):
            runs.append((None, None, {'preset': 'paper', 'variant': variant, 'seed': seed,
                                      'ants': 20, 'iterations': 100, 'layering': 'planes'}))
    yield 'paper', paper, runs
    yield 'city', lambda: city(41, 41, 21), [
        (None, None, {'variant': v, 'seed': s, 'layering': lay})
        for v in ('improved', 'conventional') for s in range(2)
        for lay in ('planes', 'geodesic')]
    for name in ('Simple', 'Complex'):
        path = MOVINGAI / f'{name}.3dmap'
        scen = sample_scenarios(load_3dscen(str(path) + '.3dscen'), 20, seed=0)
        yield name, (lambda p=path: load_3dmap(p)), [
            (s.start, s.goal, {'seed': 1}) for s in scen]


def plan_all():
    """Return {case name: [one record a plan]}."""
    from aco_planner.core.params import PlannerConfig
    from aco_planner.core.planner import Planner
    out = {}
    for name, make, runs in cases():
        spec = make()
        planner = Planner(spec)
        rows = []
        for start, goal, kw in runs:
            kw = dict(kw)
            preset = kw.pop('preset', 'default')
            # no time limit: the same plans on a loaded machine
            cfg = PlannerConfig.preset(preset, max_planning_time=600.0, **kw)
            s = spec.start if start is None else start
            g = spec.goal if goal is None else goal
            res = planner.plan(s, g, cfg)
            rows.append({'start': list(map(float, s)), 'goal': list(map(float, g)),
                         'config': {'preset': preset, **kw}, 'status': res.status.value,
                         'length': res.length if res.ok else None,
                         'graph_length': res.graph_length, 'optimum': res.optimum,
                         'iterations': res.iterations, 'best_iteration': res.best_iteration,
                         'layering': res.layering,
                         'path': np.asarray(res.path, float).round(9).tolist()})
        out[name] = rows
    return out


if __name__ == '__main__':
    data = plan_all()
    if '--write' in sys.argv[1:]:
        GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        GOLDEN.write_text(json.dumps(data, indent=0))
        print(f'wrote {GOLDEN}: {sum(len(v) for v in data.values())} plans')
    else:
        out = sys.argv[1] if len(sys.argv) > 1 else '-'
        text = json.dumps(data, indent=0)
        print(text) if out == '-' else Path(out).write_text(text)
