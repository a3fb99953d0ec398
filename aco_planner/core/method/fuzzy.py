"""
Fuzzy control of the pheromone amount Q (paper, section 3.2, Table 1).

Mamdani inference with triangular membership functions.  Inputs: NC, the iteration
(universe [0, nc_max], the paper's 0..100) and d, the ant's path length (universe
[d_min, d_max]; the paper's 20..200, generalised as [straight-line distance, 10x it]).
Output: Q over [0, q_max].  Each variable has three sets S, M, B placed by three breakpoints
given as fractions of its universe, ``(f0, f1, f2)``::

    S = tri(P0, P0, P1)   M = tri(P0, P1, P2)   B = tri(P1, P2, P2),   P_i = lo + f_i (hi - lo)

S and B are shoulders (S is 1 below P0, B is 1 above P2), so every input fires a rule; with
the default breakpoints (0, 0.5, 1) P0 and P2 are the universe's ends and the sets are the
plain triangles.

Rules (Table 1)::

              dS   dM   dB
        NCS   QM   QS   QS
        NCM   QM   QS   QS
        NCB   QB   QM   QS

Each of the nine cells is its own rule (``NC is X and d is Y -> Q is Z``); AND is min,
implication min (clipping), aggregation max, defuzzification the centroid of the aggregate,
computed exactly (the aggregate is piecewise linear) in one compiled loop.  (The three
``dB`` rules are not the same as one ``d is B -> Q is S``: under max-min,
max_i min(mu_NCi, mu_dB) = min(max_i mu_NCi, mu_dB), which is below mu_dB wherever no NC
set is fully true.)  The controller is built once and evaluated over all ants of an
iteration in one call.
"""

import functools

import numpy as np

from ..compiled import njit

# Table 1: RULES[nc_set][d_set] -> Q set, with sets indexed S=0, M=1, B=2
RULES = ((1, 0, 0),
         (1, 0, 0),
         (2, 1, 0))


def _check_fractions(name, f):
    f = tuple(float(v) for v in f)
    if len(f) != 3 or not (0.0 <= f[0] <= f[1] <= f[2] <= 1.0) or f[0] == f[2]:
        raise ValueError(f'{name} must be 3 fractions 0 <= f0 <= f1 <= f2 <= 1 with f0 < f2, '
                         f'got {list(f)}')
    return f


class FuzzyQ:
    """
    Mamdani controller Q = F(NC, d) of the paper's Table 1.

    Parameters
    ----------
    nc_max : float
        Upper end of the NC universe (the paper: 100 iterations).
    d_min, d_max : float
        The d universe [m].
    q_max : float
        Upper end of the Q universe.
    nc_points, d_points, q_points : tuple of 3 floats
        Breakpoints (f0, f1, f2) of the S/M/B triangles as fractions of each universe.

    Examples
    --------
    >>> f = FuzzyQ(nc_max=100, d_min=20, d_max=200, q_max=10)
    >>> round(float(f(100, 20)), 3)   # (NCB, dS) -> QB: the centroid of the B triangle
    8.333

    """

    def __init__(self, nc_max=100.0, d_min=20.0, d_max=200.0, q_max=10.0,
                 nc_points=(0.0, 0.5, 1.0), d_points=(0.0, 0.5, 1.0),
                 q_points=(0.0, 0.5, 1.0)):
        if not (nc_max > 0 and d_max > d_min and q_max > 0):
            raise ValueError(f'fuzzy universes need nc_max > 0, d_max > d_min, q_max > 0 '
                             f'(got nc_max={nc_max}, d=[{d_min}, {d_max}], q_max={q_max})')
        self.nc_max, self.d_min, self.d_max, self.q_max = (float(nc_max), float(d_min),
                                                           float(d_max), float(q_max))
        self.nc_points = _check_fractions('fuzzy_nc_points', nc_points)
        self.d_points = _check_fractions('fuzzy_d_points', d_points)
        self.q_points = _check_fractions('fuzzy_q_points', q_points)
        # (a plan makes one controller: its d universe is the plan's own)
        self._fixed, self._slopes, self._fractions = _tables(
            self.q_max, self.nc_points, self.d_points, self.q_points)

    def __call__(self, nc, d):
        """Return Q for arrays (or scalars) of NC and d, broadcast together."""
        nc, d = np.asarray(nc, dtype=float), np.asarray(d, dtype=float)
        if nc.shape != d.shape:          # (one iteration's NC for its ants' d: no broadcast)
            if nc.ndim == 0:
                nc = np.full(d.shape, float(nc))
            elif d.ndim == 0:
                d = np.full(nc.shape, float(d))
            else:
                nc, d = np.broadcast_arrays(nc, d)
        q = q_values(np.ascontiguousarray(nc).reshape(-1), np.ascontiguousarray(d).reshape(-1),
                     *self.kernel_args)
        return q.reshape(nc.shape) if nc.shape else float(q[0])

    @property
    def kernel_args(self) -> tuple:
        """Return the arguments after ``nc`` and ``d`` of :func:`q_values` for this controller."""
        return (self.nc_max, self.d_min, self.d_max, self.q_max, *self._fractions,
                self._fixed, self._slopes, _RULES)


_RULES = np.array(RULES, dtype=np.int64)


@functools.lru_cache(maxsize=16)
def _tables(q_max, nc_points, d_points, q_points):
    """
    Return the arrays of a controller that do not depend on d's universe (kept, read-only).

    The output sets' breakpoints and the x where adjacent sets cross (``fixed``), the slopes
    of the output sets as (x where the value is 0, x where it is 1), and the breakpoint
    fractions of NC, d and Q.
    """
    q0, q1, q2 = (q_max * f for f in q_points)
    fixed = np.array([0.0, q0, q1, q2, 0.5 * (q0 + q1), 0.5 * (q1 + q2), q_max])
    slopes = np.array([(q1, q0), (q0, q1), (q2, q1), (q1, q2)])
    fractions = tuple(np.array(f) for f in (nc_points, d_points, q_points))
    for arr in (fixed, slopes) + fractions:
        arr.flags.writeable = False
    return fixed, slopes, fractions


@njit(cache=True)
def _tri(x, lo, hi, f, out):
    """Write the S, M, B memberships of one value x into ``out``."""
    p0, p1, p2 = lo + f[0] * (hi - lo), lo + f[1] * (hi - lo), lo + f[2] * (hi - lo)
    x = min(max(x, lo), hi)
    out[0] = 1.0 if x <= p0 else min(max((p1 - x) / max(p1 - p0, 1e-300), 0.0), 1.0)
    if x <= p1:
        mv = (x - p0) / max(p1 - p0, 1e-300) if p1 > p0 else 1.0
    else:
        mv = (p2 - x) / max(p2 - p1, 1e-300) if p2 > p1 else 1.0
    out[1] = min(max(mv, 0.0), 1.0)
    out[2] = 1.0 if x >= p2 else min(max((x - p1) / max(p2 - p1, 1e-300), 0.0), 1.0)


@njit(cache=True)
def q_values(nc, d, nc_max, d_min, d_max, q_max, nc_f, d_f, q_f, fixed, slopes, rules):
    """
    Q of every (nc[i], d[i]): the nine rules, then the centroid of the aggregate, exactly.

    AND is min, implication min, aggregation max.  The aggregate is piecewise linear; its
    kinks lie at the output sets' breakpoints (``fixed``), where adjacent sets cross, or
    where a slope (``slopes``: the x where it is 0 and where it is 1) reaches a firing
    strength; sampling it there and integrating each linear piece gives the continuous
    centroid.
    """
    n = nc.shape[0]
    out = np.empty(n)
    mu_nc = np.empty(3)
    mu_d = np.empty(3)
    mu = np.empty(3)
    strength = np.empty(3)
    n_x = fixed.shape[0] + 3 * slopes.shape[0]
    xs = np.empty(n_x)
    ys = np.empty(n_x)
    for t in range(n):
        _tri(nc[t], 0.0, nc_max, nc_f, mu_nc)
        _tri(d[t], d_min, d_max, d_f, mu_d)
        strength[:] = 0.0
        for i in range(3):
            for j in range(3):                   # the nine rules of Table 1
                o = rules[i, j]
                strength[o] = max(strength[o], min(mu_nc[i], mu_d[j]))
        at = 0
        for c in range(fixed.shape[0]):
            xs[at] = fixed[c]
            at += 1
        for c in range(slopes.shape[0]):
            for o in range(3):
                xs[at] = slopes[c, 0] + strength[o] * (slopes[c, 1] - slopes[c, 0])
                at += 1
        for c in range(1, n_x):                  # insertion sort: a score of values
            v = xs[c]
            e = c - 1
            while e >= 0 and xs[e] > v:
                xs[e + 1] = xs[e]
                e -= 1
            xs[e + 1] = v
        for c in range(n_x):
            xs[c] = min(max(xs[c], 0.0), q_max)
            _tri(xs[c], 0.0, q_max, q_f, mu)
            ys[c] = max(min(mu[0], strength[0]), min(mu[1], strength[1]),
                        min(mu[2], strength[2]))
        area = 0.0
        moment = 0.0
        for c in range(n_x - 1):
            dx = xs[c + 1] - xs[c]
            area += 0.5 * dx * (ys[c] + ys[c + 1])
            moment += 0.5 * dx * (xs[c] * (ys[c] + ys[c + 1])
                                  + dx * (ys[c] + 2.0 * ys[c + 1]) / 3.0)
        out[t] = moment / max(area, 2.220446049250313e-16)
    return out
