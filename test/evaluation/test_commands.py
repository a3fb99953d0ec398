"""The reproduction and benchmark commands run and write well-formed files (small runs)."""

import json
import subprocess
import sys

from paths import ROOT
import pytest


def run(*args, timeout=300):
    return subprocess.run([sys.executable, '-m', 'aco_planner', *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def test_two_seed_reproduce(tmp_path, world_path):
    out = run('reproduce', '--seeds', '2', '--out', str(tmp_path), '--world',
              str(world_path('one_box')))
    assert out.returncode == 0, out.stderr
    table = (tmp_path / 'table.md').read_text()
    assert table.count('| improved ACO | Best path length |') == 2        # both presets
    assert 'Paper (average)' in table and '34.936' in table and '44.864' in table
    data = json.loads((tmp_path / 'results.json').read_text())
    for preset in ('paper', 'default'):
        p = data['presets'][preset]
        assert p['optimum'] == pytest.approx(9.65685, abs=1e-4)
        for variant in ('improved', 'conventional'):
            v = p['variants'][variant]
            assert len(v['lengths']) == 2 and len(v['iterations']) == 2
            # the paper's graph paths never below the optimum worked out by hand, 4 + 4 sqrt(2);
            # the default shortcut's never below the straight line, 8
            least = 4 + 4 * 2 ** 0.5 if preset == 'paper' else 8.0
            assert all(length >= least - 1e-9 for length in v['lengths'] if length)
    for png in ('paths_paper.png', 'paths_default.png', 'convergence_paper.png',
                'convergence_default.png'):
        assert (tmp_path / png).read_bytes()[:4] == b'\x89PNG', png


def test_quick_bench(tmp_path):
    out = run('bench', '--quick', '--out', str(tmp_path))
    assert out.returncode == 0, out.stderr
    data = json.loads((tmp_path / 'bench.json').read_text())
    planners = {r['planner'] for r in data['runs']}
    assert {'aco_planner', 'exact layered', 'aco_planner + shortcut', 'A*', 'Theta*'} <= planners
    assert any(p.startswith('BIT*') for p in planners)
    for r in data['runs']:
        assert (r['length'] is None) == (not r['collision_free'])  # only checked paths count
    md = (tmp_path / 'bench.md').read_text()
    assert '| paper | 9261 | aco_planner |' in md
    for png in ('scaling.png', 'length_time.png'):
        assert (tmp_path / png).read_bytes()[:4] == b'\x89PNG'


SHARED = ROOT.parent / 'shared' / 'data' / 'movingai'


@pytest.mark.skipif(not (SHARED / 'Simple.3dmap').is_file(),
                    reason=f'{SHARED}/Simple.3dmap is absent: the MovingAI maps come with '
                           'the shared folder beside the checkout, not with the repository')
def test_movingai_command_on_a_whole_map(tmp_path):
    out = run('movingai', str(SHARED / 'Simple.3dmap'), '--n', '4', '--seed', '1', '--out',
              str(tmp_path), '--json', '--any-angle', '--finer', '3')
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary['found'] == summary['scenarios'] == 4
    assert summary['collision_free_all'] and summary['ratio']['max'] <= 1.0 + 1e-9
    # the A* peer's grid paths have the published lengths; its shortcut and the ACO's paths
    # are compared query by query
    assert summary['peer']['grid_equals_published'] == 4
    assert summary['peer']['length_ratio']['median'] is not None
    assert summary['peer']['time_ratio']['median'] > 0
    # the plan's time split into the build's steps and what follows, each / the peer's
    stages = summary['peer']['stage_ratio']
    assert set(stages) == {'route', 'corridor', 'rows', 'after'}
    assert all(stages[k]['median'] > 0 for k in ('route', 'rows', 'after'))
    # the any-angle reference (Theta* + the planner's shortcut) on the same queries
    assert summary['any_angle']['collision_free_all']
    assert summary['any_angle']['length_to_peer']['median'] is not None
    assert summary['any_angle']['aco_to_it']['median'] is not None
    # --finer: the same reference on a crop round each query, 3 times finer, after the timing
    assert summary['finer']['factor'] == 3
    assert summary['finer']['queries'] + summary['finer']['skipped'] == 4
    assert summary['finer']['queries'] >= 1
    assert summary['finer']['fine_to_coarse']['median'] is not None
    data = json.loads((tmp_path / 'Simple.json').read_text())
    assert len(data['rows']) == 4 and all(r['status'] == 'EXACT' for r in data['rows'])
    assert all(0 < sum(r['stages_s'].values()) <= r['plan_s'] for r in data['rows'])
    md = (tmp_path / 'Simple.md').read_text()
    assert '| length / published optimum |' in md
    assert "| - build: the corridor's searches / peer |" in md
    assert (tmp_path / 'Simple.png').read_bytes()[:4] == b'\x89PNG'


def test_scenario_sample_spreads_over_the_lengths():
    from aco_planner.core.world.mapfiles import Scenario
    from aco_planner.evaluation.movingai import sample_scenarios
    scen = [Scenario(line=i, start=(0, 0, 0), goal=(1, 1, 1), optimal_length=float(i),
                     heuristic_ratio=1.0) for i in range(1000)]
    got = sorted(s.optimal_length for s in sample_scenarios(scen, 10, seed=0))
    assert len(got) == 10
    assert all(100 * k <= v < 100 * (k + 1) for k, v in enumerate(got))   # one per tenth
    assert got == sorted(s.optimal_length for s in sample_scenarios(scen, 10, seed=0))


def test_every_mutant_still_applies_to_the_source():
    # `mutants --check`: the text each mutant changes is still in the source, so that a
    # refactor that moves it makes this fail here, not `python -m aco_planner mutants` later
    out = run('mutants', '--check', timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert 'mutants apply' in out.stdout
