"""
The golden set: the same plans as recorded, to the last bit (``test/golden.py`` writes them).

A change of the method that moves a plan must say why and record the set again
(``python test/golden.py --write``); a change that should not move any must leave it as is.
"""

import json

from golden import GOLDEN, MOVINGAI, plan_all
import numpy as np
import pytest


@pytest.mark.skipif(not (MOVINGAI / 'Complex.3dmap').exists(),
                    reason='the shared MovingAI maps are not on this machine')
def test_the_golden_plans_are_planned_again():
    want = json.loads(GOLDEN.read_text())
    got = plan_all()
    assert sorted(got) == sorted(want)
    for name in want:
        assert len(got[name]) == len(want[name]), name
        for g, w in zip(got[name], want[name]):
            where = f"{name} {w['config']} {w['start']} -> {w['goal']}"
            for key in ('status', 'iterations', 'best_iteration', 'layering', 'config'):
                assert g[key] == w[key], (where, key)
            for key in ('length', 'graph_length', 'optimum'):
                assert g[key] == w[key], (where, key, g[key], w[key])
            np.testing.assert_array_equal(np.asarray(g['path']), np.asarray(w['path']),
                                          err_msg=where)
