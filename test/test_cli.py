"""The command line, run as a user would: ``python -m aco_planner ...`` in a subprocess."""

import json
import subprocess
import sys

import numpy as np
from paths import ROOT
import pytest


def run(*args):
    return subprocess.run([sys.executable, '-m', 'aco_planner', *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_plan_json_on_the_default_world():
    out = run('plan', '--json', '--seed', '3')
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    for key in ('status', 'path', 'length', 'iterations', 'best_iteration', 'history',
                'optimum', 'planning_time_s', 'variant', 'seed', 'error'):
        assert key in d
    assert d['status'] == 'EXACT' and d['seed'] == 3 and d['error'] is None
    assert d['path'][0] == [0.0, 10.0, 0.0] and d['path'][-1] == [20.0, 8.0, 0.0]
    # the optimum it reports is the exact planner's path, from a run of its own
    from aco_planner.core.planner import Planner
    from aco_planner.core.world.files import load_world
    planner = Planner(load_world(ROOT / 'config' / 'worlds' / 'paper_terrain.yaml'))
    exact = planner.plan(config=planner.config.replace(variant='exact', shortcut=False))
    assert d['optimum'] == pytest.approx(exact.length, abs=1e-9)
    # the default shortcut leaves the graph: shorter than its optimum, never longer than
    # the ACO's own path, and at least the straight line
    assert d['length'] <= exact.length + 1e-9
    assert d['length'] >= np.linalg.norm(np.subtract([20, 8, 0], [0, 10, 0])) - 1e-9


def test_options_reach_the_core(world_path):
    out = run('plan', '--json', '--world', str(world_path('one_box')), '--variant',
              'conventional', '--ants', '5', '--iterations', '7', '--stall-iterations', '0',
              '--no-stop-at-optimum',
              '--start', '0', '3', '3', '--goal', '8', '2', '3')
    d = json.loads(out.stdout)
    assert d['variant'] == 'conventional' and d['iterations'] == 7 and d['ants'] == 5
    assert d['path'][-1] == [8.0, 2.0, 3.0]


def test_failure_exit_code_and_error(world_path):
    out = run('plan', '--json', '--world', str(world_path('sealed_goal')))
    assert out.returncode == 1
    d = json.loads(out.stdout)
    assert d['status'] == 'NO_VALID_PATH' and d['path'] == [] and d['error']


def test_bad_world_names_file_and_field(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('bounds: {min: [0, 0, 0], max: [1, 1, 1]}\nresolution: -2\n')
    out = run('plan', '--world', str(bad))
    assert out.returncode == 2
    assert str(bad) in out.stderr and "'resolution'" in out.stderr


def test_bad_parameter_is_refused():
    out = run('plan', '--rho', '1.5')
    assert out.returncode == 2 and 'rho must be < 1' in out.stderr


def test_plot_writes_a_png(tmp_path, world_path):
    png = tmp_path / 'plan.png'
    out = run('plan', '--world', str(world_path('mixed')), '--plot', str(png))
    assert out.returncode == 0, out.stderr
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('preset', ['default', 'paper'])
def test_perf_command_runs(world_path, preset):
    out = run('perf', '--world', str(world_path('one_box')), '--repeats', '1', '--seeds', '2',
              '--preset', preset, '--json')
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    # both on the planes (auto keeps them on this small world): 4 + 4 sqrt(2) m
    assert d['variants']['exact']['optimum'] == pytest.approx(4 + 4 * 2 ** 0.5, abs=1e-4)
    assert set(d['phase_ms_median']) >= {'build', 'aco'}


def test_world_overrides_on_the_command_line(world_path):
    """--resolution, --robot-radius and --bounds-* override a world file's values."""
    base = json.loads(run('plan', '--world', str(world_path('one_box')), '--json').stdout)
    fine = run('plan', '--world', str(world_path('one_box')), '--resolution', '0.5',
               '--robot-radius', '0.3', '--json')
    assert fine.returncode == 0, fine.stderr
    d = json.loads(fine.stdout)
    assert d['status'] == 'EXACT'
    assert d['region_points'] > base['region_points']            # a grid of 0.5 m
    pts = list(d['path'])                                        # 0.3 m clear of the box
    lo, hi = [3, 2, 2], [5, 4, 4]
    for p in pts:
        gap = sum(max(lo[a] - p[a], 0, p[a] - hi[a]) ** 2 for a in range(3)) ** 0.5
        assert gap >= 0.3 - 1e-9, p
    bad = run('plan', '--world', str(world_path('one_box')), '--bounds-min', '0', '0', '0',
              '--bounds-max', '-1', '6', '6')
    assert bad.returncode == 2 and "field 'bounds.max[0]'" in bad.stderr
    assert str(world_path('one_box')) in bad.stderr
