"""
``python -m aco_planner mutants``: check that the test suite sees the paper's method.

Each mutant changes one rule of the method in a copy of the package (Eq. 2's deposit, Eq. 1's
distance factor, the fuzzy Q, evaporation, the Allowed window, the exact optimum's dynamic
programme, the corridor's slack, the voxel contact rule, the terrain's bound), then runs the
core tests on the copy.  A mutant is *killed* when a test fails.  The unchanged copy runs
first and must pass, so a kill is the mutant's doing.  Every mutant names the exact source
text that it replaces; when the source moves on and the text is gone, the command says so
instead of testing an unchanged copy.

The core tests are the test files that need no ROS and start no process (``CORE_TESTS``).
Each run compiles the numba loops of its copy afresh (about half a minute), so the whole list
takes several minutes: it is a command, not part of the suite.
"""

import argparse
from dataclasses import dataclass
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import time
from typing import Tuple

ROOT = Path(__file__).resolve().parents[2]
CORE_TESTS = ('core/method/test_method.py', 'core/collision/test_voxelgrid.py',
              'core/layering/test_geodesic.py', 'core/test_planner.py',
              'core/method/test_fuzzy.py', 'core/collision/test_collision.py',
              'core/world/test_world.py', 'core/world/test_mapfiles.py', 'core/test_params.py',
              'lint/test_doctests.py', 'core/collision/test_terrain.py')
COPIED = ('aco_planner', 'test', 'config', 'msg_examples', 'setup.cfg')


@dataclass(frozen=True)
class Mutant:
    """One change of the method: ``(file, old text, new text)`` edits, all applied."""

    name: str
    what: str
    edits: Tuple[Tuple[str, str, str], ...]


ACO = 'aco_planner/core/method/colony.py'
GEO = 'aco_planner/core/layering/geodesic.py'
LAY = 'aco_planner/core/layering/planes.py'
SRCH = 'aco_planner/core/search/state.py'
WALK = 'aco_planner/core/method/colony_loops.py'
VOX = 'aco_planner/core/collision/voxelgrid.py'
WSP = 'aco_planner/core/grid/workspace.py'
TER = 'aco_planner/core/collision/terrain.py'

_DAG_BEST = """            if v < best:
                best = v
                pick = e
        ctg[p] = best
        choice[p] = pick"""
_DAG_SECOND = """            if v < best:
                second, pick2 = best, pick
                best = v
                pick = e
            elif v < second:
                second, pick2 = v, e
        if pick2 >= 0:
            best, pick = second, pick2
        ctg[p] = best
        choice[p] = pick"""

MUTANTS = (
    Mutant('eq2-no-deposit', "Eq. 2's deposit Q / Nt times 0",
           ((WALK, 'amount = q[t] / (counts[a] + extra_nodes)',
             'amount = 0.0 * q[t] / (counts[a] + extra_nodes)'),)),
    Mutant('eq1-no-d', 'Eq. 1 without the distance factor: eta = 1 / d',
           ((ACO, 'eta = distance_factor_rows(rows, np.reshape(pl, -1), '
                  'config.distance_factor)',
             'eta = np.ones(rows.edge_count)'),)),
    Mutant('fixed-q', 'the improved ACO deposits the fixed Q, not fuzzy Q',
           ((WALK, 'q = q_values(np.full(live.shape[0], float(it)), lens, *fz)',
             'q = np.full(live.shape[0], q_fixed)'),)),
    Mutant('no-evaporation', 'rho = 0: no evaporation',
           ((WALK, 'tau[i] *= 1.0 - rho                          # Eq. 2: evaporation',
             'tau[i] *= 1.0                                # Eq. 2: evaporation'),)),
    Mutant('window-plus-one-planes', 'the Allowed window widened by one cell (planes)',
           ((WSP, 'offs = np.array([(u, v) for u in range(-window, window + 1)\n'
                  '                         for v in range(-window, window + 1)])',
             'offs = np.array([(u, v) for u in range(-window - 1, window + 2)\n'
             '                         for v in range(-window - 1, window + 2)])'),)),
    Mutant('window-plus-one-geodesic', 'the Allowed window widened by one cell (geodesic)',
           ((GEO, '        decided = decide_collisions(grid, region, collision, window, memory, '
                  'start_idx,\n',
             '        window += 1\n'
             '        decided = decide_collisions(grid, region, collision, window, memory, '
             'start_idx,\n'),)),
    Mutant('dp-second-best-planes', "the exact optimum's programme takes the second best "
           'continuation (planes)',
           ((LAY, 'choice[t] = np.argmin(vals, axis=1)',
             'choice[t] = np.where(np.isfinite(np.sort(vals, axis=1)[:, 1]), '
             'np.argsort(vals, axis=1)[:, 1], np.argmin(vals, axis=1))'),)),
    Mutant('dp-second-best-geodesic', "the exact optimum's programme takes the second best "
           'continuation (geodesic)',
           ((WALK, '        best = np.inf\n        pick = -1\n        for e in range(indptr[p]',
             '        best = np.inf\n        pick = -1\n        second = np.inf\n'
             '        pick2 = -1\n        for e in range(indptr[p]'),
            (WALK, _DAG_BEST, _DAG_SECOND))),
    Mutant('corridor-slack-ignored', 'the corridor keeps every reachable point, whatever '
           'geodesic_slack says',
           ((SRCH, 'return bound + 1e-9 * max(total, 1.0)', 'return float("inf")'),)),
    Mutant('contact-open-radius', 'contact at exactly the robot radius counted as free '
           '(< for <=; the bitmap test and the stencils)',
           ((VOX, '_segment_box_dist2(ax, ay, az, dx, dy, dz, cx, cy, cz, h) <= r2:',
             '_segment_box_dist2(ax, ay, az, dx, dy, dz, cx, cy, cz, h) < r2:'),
            (VOX, 'h) <= r * r', 'h) < r * r'))),
    Mutant('contact-open-cube', 'a zero-radius segment that only touches a cube counted as '
           'free (the slab test on the open cube)',
           ((VOX, 'if t0 > t1:\n                return False',
             'if t0 >= t1:\n                return False'),
            (VOX, 'if a[i] < lo[i] or a[i] > hi[i]:', 'if a[i] <= lo[i] or a[i] >= hi[i]:'))),
    Mutant('terrain-mesh-unraised', "the terrain's mesh through its vertices, not raised by "
           'the interpolation bound (segments above it pass unchecked)',
           ((TER, 'return k * spacing ** 2 / 4.0', 'return 0.0 * k'),)),
    Mutant('terrain-chord-only', "the terrain's segment test without its curvature term "
           '(a piece above its chord counts as above the surface)',
           ((TER, 'c, a, s) * d2\n', 'c, a, s) * 0.0\n'),)),
)


class StaleMutant(RuntimeError):
    """A mutant's source text is no longer in the file it edits."""


def apply(mutant: Mutant, tree: Path):
    """Apply the mutant's edits to the copy ``tree``; raise StaleMutant if text is gone."""
    for rel, old, new in mutant.edits:
        path = tree / rel
        text = path.read_text()
        count = text.count(old)
        if count == 0:
            raise StaleMutant(f'{mutant.name}: {rel} no longer holds {old!r}')
        path.write_text(text.replace(old, new))


def copy_tree(dest: Path):
    """Copy what the core tests need into ``dest``."""
    for name in COPIED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name,
                            ignore=shutil.ignore_patterns('__pycache__', '*.pyc', '*.nbi',
                                                          '*.nbc'))
        elif src.exists():
            shutil.copy2(src, dest / name)


def run_tests(tree: Path, tests=CORE_TESTS, timeout=1200.0):
    """Run the tests on ``tree``; return (exit code, seconds, the failing test or '')."""
    t0 = time.perf_counter()
    cmd = [sys.executable, '-m', 'pytest', '-x', '-q', '-p', 'no:cacheprovider',
           *[f'test/{t}' for t in tests]]
    proc = subprocess.run(cmd, cwd=tree, capture_output=True, text=True, timeout=timeout)
    failed = ''
    for line in proc.stdout.splitlines():
        if line.startswith('FAILED ') or line.startswith('ERROR '):
            failed = line.split(' ', 1)[1].split(' - ')[0]
            break
    return proc.returncode, time.perf_counter() - t0, failed


def run(mutants=MUTANTS, tests=CORE_TESTS, log=print):
    """Run the unchanged copy, then each mutant; return one row a mutant."""
    rows = []
    with tempfile.TemporaryDirectory(prefix='aco_mutants_') as tmp:
        base = Path(tmp) / 'baseline'
        copy_tree(base)
        code, secs, failed = run_tests(base, tests)
        log(f'baseline: exit {code} in {secs:.0f} s {failed}')
        if code != 0:
            raise RuntimeError(f'the unchanged copy fails the core tests ({failed}); '
                               f'mutants mean nothing until it passes')
        for m in mutants:
            tree = Path(tmp) / m.name
            copy_tree(tree)
            apply(m, tree)
            code, secs, failed = run_tests(tree, tests)
            verdict = 'killed' if code == 1 else ('survived' if code == 0 else f'error {code}')
            rows.append({'mutant': m.name, 'what': m.what, 'verdict': verdict,
                         'seconds': round(secs, 1), 'first_failure': failed})
            log(f'{m.name}: {verdict} in {secs:.0f} s {failed}')
            shutil.rmtree(tree, ignore_errors=True)
    return rows


def markdown(rows) -> str:
    """Return the table of docs/tests.md."""
    lines = ['| mutant | change | verdict | first failing test |', '|---|---|---|---|']
    for r in rows:
        lines.append(f"| `{r['mutant']}` | {r['what']} | {r['verdict']} | "
                     f"`{r['first_failure'] or '-'}` |")
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Entry point; exit code 0 when every mutant is killed, 1 otherwise."""
    parser = argparse.ArgumentParser(prog='python -m aco_planner mutants',
                                     description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('--only', nargs='*', metavar='NAME',
                        help='run these mutants only (default: all); --list names them')
    parser.add_argument('--list', action='store_true', help='list the mutants and exit')
    parser.add_argument('--check', action='store_true',
                        help='only check that every mutant still applies to the source')
    args = parser.parse_args(argv)
    if args.list:
        for m in MUTANTS:
            print(f'{m.name}: {m.what}')
        return 0
    chosen = [m for m in MUTANTS if not args.only or m.name in args.only]
    unknown = set(args.only or ()) - {m.name for m in MUTANTS}
    if unknown:
        print(f'error: unknown mutants {sorted(unknown)}; --list names them', file=sys.stderr)
        return 2
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            for m in chosen:
                copy_tree(Path(tmp) / m.name)
                apply(m, Path(tmp) / m.name)
        print(f'{len(chosen)} mutants apply')
        return 0
    rows = run(chosen)
    print(markdown(rows))
    survived = [r['mutant'] for r in rows if r['verdict'] != 'killed']
    print(f'{len(rows) - len(survived)} of {len(rows)} mutants killed'
          + (f'; not killed: {", ".join(survived)}' if survived else ''))
    return 1 if survived else 0
