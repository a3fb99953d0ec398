"""Fuzzy Q controller: equals a scikit-fuzzy ControlSystem built from the same sets and rules."""

import warnings

from aco_planner.core.method.fuzzy import FuzzyQ
import numpy as np
import pytest
import skfuzzy as fuzz
from skfuzzy import control as ctrl


def tri_memberships(x, lo, hi, fractions):
    """Return the S, M, B memberships of x (any shape), shape x.shape + (3,): a reference."""
    p0, p1, p2 = (lo + f * (hi - lo) for f in fractions)
    x = np.clip(np.asarray(x, dtype=float), lo, hi)
    s = np.where(x <= p0, 1.0, np.clip((p1 - x) / max(p1 - p0, 1e-300), 0.0, 1.0))
    m_up = np.where(p1 > p0, (x - p0) / max(p1 - p0, 1e-300), 1.0)
    m_dn = np.where(p2 > p1, (p2 - x) / max(p2 - p1, 1e-300), 1.0)
    m = np.clip(np.where(x <= p1, m_up, m_dn), 0.0, 1.0)
    b = np.where(x >= p2, 1.0, np.clip((x - p1) / max(p2 - p1, 1e-300), 0.0, 1.0))
    return np.stack([s, m, b], axis=-1)


# Table 1 of the paper, one rule per cell: (NC set, d set, Q set)
TABLE_1 = [('S', 'S', 'M'), ('M', 'S', 'M'), ('B', 'S', 'B'),
           ('S', 'M', 'S'), ('M', 'M', 'S'), ('B', 'M', 'M'),
           ('S', 'B', 'S'), ('M', 'B', 'S'), ('B', 'B', 'S')]


def skfuzzy_reference(f: FuzzyQ, merged_db=False):
    """Build the same controller with scikit-fuzzy (or, for contrast, dB merged in one rule)."""
    nc = ctrl.Antecedent(np.linspace(0, f.nc_max, 2001), 'nc')
    d = ctrl.Antecedent(np.linspace(f.d_min, f.d_max, 2001), 'd')
    q = ctrl.Consequent(np.linspace(0, f.q_max, 4001), 'q')
    for var, lo, hi, fr in ((nc, 0, f.nc_max, f.nc_points), (d, f.d_min, f.d_max, f.d_points),
                            (q, 0, f.q_max, f.q_points)):
        p0, p1, p2 = (lo + x * (hi - lo) for x in fr)
        var['S'] = fuzz.trapmf(var.universe, [lo, lo, p0, p1])    # shoulder below P0
        var['M'] = fuzz.trimf(var.universe, [p0, p1, p2])
        var['B'] = fuzz.trapmf(var.universe, [p1, p2, hi, hi])    # shoulder above P2
    rules = [ctrl.Rule(nc[a] & d[b], q[c]) for a, b, c in TABLE_1
             if not (merged_db and b == 'B')]
    if merged_db:
        rules.append(ctrl.Rule(d['B'], q['S']))
    assert len(rules) == (7 if merged_db else 9)
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


@pytest.mark.parametrize('params', [
    {},                                                          # uniform breakpoints
    {'d_points': (0.0, 0.2, 0.6), 'q_points': (0.0, 0.4, 1.0)},  # skewed sets
    {'nc_points': (0.1, 0.3, 0.9), 'q_max': 3.0},
])
def test_matches_scikit_fuzzy(params):
    f = FuzzyQ(nc_max=100, d_min=20.1, d_max=201.0, **{'q_max': 10.0, **params})
    sim = skfuzzy_reference(f)
    ncs, ds = np.meshgrid(np.linspace(0, 100, 11), np.linspace(20.1, 201, 13))
    ours = f(ncs, ds)
    for a, b, mine in zip(ncs.ravel(), ds.ravel(), ours.ravel()):
        sim.input['nc'] = a
        sim.input['d'] = b
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', DeprecationWarning)   # inside scikit-fuzzy
            sim.compute()
        assert mine == pytest.approx(sim.output['q'], rel=1e-3), (a, b)


def test_values_by_hand():
    f = FuzzyQ(nc_max=100, d_min=20, d_max=200, q_max=10)
    # (NCB, dS) fires QB alone: the centroid of tri(5, 10, 10) is 25 / 3
    assert f(100, 20) == pytest.approx(25 / 3)
    # (NCS, dS) fires QM alone: the centroid of tri(0, 5, 10) is 5
    assert f(0, 20) == pytest.approx(5.0)
    # dB with an NC set fully true fires QS alone: the centroid of tri(0, 0, 5) is 5 / 3
    for nc in (0, 50, 100):
        assert f(nc, 200) == pytest.approx(5 / 3)
    # the paper's intent: Q grows with NC for short paths and falls with d late on
    assert f(10, 25) < f(90, 25)
    assert f(90, 25) > f(90, 120)


def test_vectorised_equals_scalar():
    f = FuzzyQ(nc_max=50, d_min=5, d_max=50, q_max=4)
    nc = np.array([0, 10, 25, 49])
    d = np.array([5.0, 9.0, 30.0, 50.0])
    np.testing.assert_allclose(f(nc, d), [f(a, b) for a, b in zip(nc, d)])


def test_memberships_partition_unity():
    x = np.linspace(-1, 11, 97)
    mu = tri_memberships(x, 0, 10, (0, 0.3, 1))
    np.testing.assert_allclose(mu.sum(axis=-1), 1.0)


@pytest.mark.parametrize('bad', [(0.5, 0.2, 1.0), (0, 0, 0), (0, 0.5, 1.5), (0, 1)])
def test_bad_breakpoints_are_refused(bad):
    with pytest.raises(ValueError, match='fuzzy_d_points'):
        FuzzyQ(d_points=bad)


def test_nine_rules_not_one_merged_db_rule():
    """
    Table 1's three dB cells are three rules, not one ``d is B -> Q is S``.

    At NC = 75 (NCM = NCB = 0.5) and d = 192 (dB about 0.91) the three rules fire QS at
    min(0.5, 0.91) = 0.5, one merged rule would fire it at 0.91: Q differs by more than 0.3.
    """
    f = FuzzyQ(nc_max=100, d_min=20, d_max=200, q_max=10)
    sim = skfuzzy_reference(f)
    merged = skfuzzy_reference(f, merged_db=True)
    got = {}
    for name, s in (('nine', sim), ('merged', merged)):
        s.input['nc'] = 75
        s.input['d'] = 192
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', DeprecationWarning)
            s.compute()
        got[name] = s.output['q']
    assert f(75, 192) == pytest.approx(got['nine'], rel=1e-3)
    assert abs(got['nine'] - got['merged']) > 0.3
