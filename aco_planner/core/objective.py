"""
The objective: what a move, a segment and a path cost, in one place.

A move of length L between grid points a and b costs

    c(a, b) = L (1 + (F(a) + F(b)) / 2),          F = sum over terms of w_t f_t >= 0,

F the objective's field on the world grid: each :class:`Term` gives a field f_t >= 0 on every
grid point and its weight w_t.  The one term the planner's settings make is the preferred
clearance's (:class:`ClearanceTerm`: f = pen, the penalty of
:mod:`aco_planner.core.collision.clearance`, w = ``clearance_weight``); with no term every
cost is the length, as in the paper.  A segment p0-p1 off the grid costs its length times 1 +
the mean of F along it (trilinear samples every quarter of a grid step): on a lattice edge the
same as the move within the interpolation.  Since F >= 0, a route's length is a lower bound of
its cost (:meth:`Objective.lower_bound`): the searches' octile heuristic stays consistent.

Every part of a plan reads its costs here: the grid searches and their backtracking
(compiled, through :meth:`Objective.costs`, one bundle per region, and :func:`move_cost`),
the planes' and the geodesic layering's edges (:meth:`Objective.edge_costs`: Eq. 1's d, the
colony's path lengths and the exact optimum are sums of them), the joins of start and goal,
the shortcut (:meth:`Objective.segment_costs`) and the reported ``cost``
(:meth:`Objective.path_cost`).  A new term of this form is one class here; a term that
depends on a move's direction (a climb penalty) changes :func:`move_cost`,
:meth:`Objective.edge_costs` and :func:`_segment_costs`, all in this module.
"""

from dataclasses import dataclass
import math
from typing import NamedTuple, Sequence

import numpy as np

from .compiled import njit
from .schema import param as _p, Section

SEGMENT_STEP_SHARE = 0.25         # segment costs: a sample every quarter of a grid step
NO_FIELD = np.zeros(0, dtype=np.float32)


@dataclass(frozen=True)
class ObjectiveSettings(Section):
    """The objective's own terms: the preferred clearance and its weight."""

    title = 'Objective'

    clearance: float = _p(0.0, 'preferred distance from every obstacle beyond robot_radius [m]: '
                          'paths keep it where the map has room and go closer, down to '
                          'robot_radius, only where it has not (0: paths as short as the '
                          'graph allows; beyond the paper)', lo=0.0, hi=1000.0)
    clearance_weight: float = _p(2.0, 'how much length a path trades for clearance: a stretch '
                                 'at robot_radius from an obstacle costs 1 + this times its '
                                 'length, falling to 1 at robot_radius + clearance (2: a '
                                 'detour of up to twice the stretch to keep clearance)',
                                 lo=0.0, hi=1000.0)


class Costs(NamedTuple):
    """
    The objective as compiled code reads it: ``field`` F / ``weight`` on a region's flat points.

    An empty ``field``: every move costs its length.  (F is kept as the field over its weight,
    so that one term's field is the term's own, bit for bit.)
    """

    field: np.ndarray           # float32, one value a point of the region (empty: none)
    weight: float


LENGTHS = Costs(NO_FIELD, 0.0)


@njit(cache=True, inline='always')
def move_cost(costs, v, w, length):
    """Return the cost of a move of ``length`` [m] between flat points ``v`` and ``w``."""
    field, weight = costs
    if field.shape[0] == 0:
        return length
    return length * (1.0 + weight * 0.5 * (field[v] + field[w]))


class Term:
    """
    One term of the objective: a field f >= 0 on the world grid, and its weight.

    Subclasses give :meth:`field` and a ``key`` (what the field depends on: graphs built with
    one objective are kept under its terms' keys).  ``reach`` [m]: how far beyond the robot
    radius a change of the world changes the field (a kept graph farther from every change
    than that stays valid); infinite, the default, when any change may change it all.
    """

    weight: float = 1.0
    reach: float = math.inf

    @property
    def key(self) -> tuple:
        """Return what identifies this term's field and weight (kept graphs' keys)."""
        raise NotImplementedError

    def field(self, grid) -> np.ndarray:
        """Return f on every point of ``grid`` (float32, the grid's shape, >= 0)."""
        raise NotImplementedError


class ClearanceTerm(Term):
    """The preferred clearance: pen (:mod:`~aco_planner.core.collision.clearance`) times w."""

    def __init__(self, world_clearance, clearance: float, weight: float):
        self.world_clearance = world_clearance
        self.clearance = float(clearance)
        self.weight = float(weight)

    @property
    def reach(self) -> float:
        """Return c: the penalty reads the obstacles within r + c."""
        return self.clearance

    @property
    def key(self) -> tuple:
        """Return ('clearance', c, w)."""
        return ('clearance', self.clearance, self.weight)

    def field(self, grid) -> np.ndarray:
        """Return the penalty field of this clearance (the world's, computed once)."""
        return self.world_clearance.penalty(self.clearance)


class Objective:
    """
    The cost of moves, segments and paths on one world grid (module docstring).

    ``terms``: the :class:`Term` s whose weighted fields sum to F; none: every cost is the
    length.  The field is computed on first use.
    """

    def __init__(self, grid, terms: Sequence[Term] = ()):
        self.grid = grid
        for t in terms:
            if not (math.isfinite(t.weight) and t.weight >= 0):
                raise ValueError(f'a term weight must be finite and >= 0, got {t.weight}')
        self.terms = tuple(t for t in terms if t.weight > 0)     # weight 0: no term
        self._field = None

    @classmethod
    def of(cls, grid, cfg: 'ObjectiveSettings', world_clearance,
           extra: Sequence[Term] = ()) -> 'Objective':
        """Return the objective of the settings ``cfg``: the clearance term when it is on."""
        terms = list(extra)
        if cfg.clearance > 0 and cfg.clearance_weight > 0:
            terms.insert(0, ClearanceTerm(world_clearance, cfg.clearance,
                                          cfg.clearance_weight))
        return cls(grid, terms)

    @property
    def weighted(self) -> bool:
        """Whether any cost differs from the length (a term is on)."""
        return bool(self.terms)

    @property
    def key(self) -> tuple:
        """Return what identifies the costs (the terms' keys; () for lengths)."""
        return tuple(t.key for t in self.terms)

    @property
    def reach(self) -> float:
        """Return the largest reach of the terms [m] (0 without terms)."""
        return max((float(t.reach) for t in self.terms), default=0.0)

    @property
    def weight(self) -> float:
        """Return W, the sum of the terms' weights (F = W times :attr:`field`)."""
        return float(sum(t.weight for t in self.terms))

    @property
    def field(self):
        """Return F / W on the world grid (float32, the grid's shape), None without terms."""
        if self._field is None and self.terms:
            if len(self.terms) == 1:
                f = self.terms[0].field(self.grid)
            else:
                total = self.weight
                f = np.zeros(self.grid.shape, dtype=np.float64)
                for t in self.terms:
                    f += (t.weight / total) * t.field(self.grid)
            f = np.asarray(f, dtype=np.float32)
            if f.shape != tuple(self.grid.shape) or not (np.isfinite(f).all() and
                                                         (f >= 0).all()):
                raise ValueError('an objective term must give a finite field >= 0 of the '
                                 f'grid shape {tuple(self.grid.shape)}')
            self._field = f
        return self._field

    def costs(self, region=None) -> Costs:
        """Return the compiled bundle on the flat points of ``region`` (default the grid)."""
        if not self.terms:
            return LENGTHS
        f = self.field
        if region is not None and region.size != self.grid.size:
            f = np.ascontiguousarray(f[tuple(slice(int(a), int(b) + 1)
                                             for a, b in zip(region.lo, region.hi))])
        return Costs(f.reshape(-1), self.weight)

    def edge_factors(self, src_flat, dst_flat):
        """
        Return cost over length of the moves between world-grid flat points (arrays).

        1 + (F(a) + F(b)) / 2, as :func:`move_cost` has it, vectorised (the
        layerings' edges); None without terms.
        """
        if not self.terms:
            return None
        f = self.field.reshape(-1)
        return 1.0 + (0.5 * self.weight) * (f[src_flat] + f[dst_flat])

    def edge_costs(self, lengths, src_flat, dst_flat) -> np.ndarray:
        """Return the costs of moves of ``lengths`` between world-grid flat points (arrays)."""
        lengths = np.asarray(lengths, dtype=float)
        factors = self.edge_factors(src_flat, dst_flat)
        return lengths if factors is None else lengths * factors

    def segment_costs(self, p0, p1) -> np.ndarray:
        """Return the cost of each segment p0[i]-p1[i] [m] (module docstring)."""
        p0 = np.ascontiguousarray(p0, dtype=float).reshape(-1, 3)
        p1 = np.ascontiguousarray(p1, dtype=float).reshape(-1, 3)
        if not self.terms:
            return np.linalg.norm(p1 - p0, axis=1)
        g = self.grid
        return _segment_costs(p0, p1, self.field, np.asarray(g.origin, float),
                              float(g.resolution), self.weight,
                              SEGMENT_STEP_SHARE * float(g.resolution))

    def path_cost(self, path) -> float:
        """Return the cost of a polyline (its length without terms)."""
        path = np.asarray(path, dtype=float).reshape(-1, 3)
        if len(path) < 2:
            return 0.0
        return float(self.segment_costs(path[:-1], path[1:]).sum())

    def lower_bound(self, a, b) -> float:
        """Return a lower bound of the cost of any route from ``a`` to ``b`` [m]: the distance."""
        return math.dist(a, b)


@njit(cache=True)
def _segment_costs(p0, p1, field, origin, res, weight, step):
    nx, ny, nz = field.shape
    out = np.empty(p0.shape[0])
    for s in range(p0.shape[0]):
        dx, dy, dz = p1[s, 0] - p0[s, 0], p1[s, 1] - p0[s, 1], p1[s, 2] - p0[s, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        pieces = max(int(math.ceil(length / step)), 1)
        total = 0.0
        for q in range(pieces):
            t = (q + 0.5) / pieces
            total += _trilinear(field, nx, ny, nz, (p0[s, 0] + t * dx - origin[0]) / res,
                                (p0[s, 1] + t * dy - origin[1]) / res,
                                (p0[s, 2] + t * dz - origin[2]) / res)
        out[s] = length * (1.0 + weight * total / pieces)
    return out


@njit(cache=True, inline='always')
def _trilinear(f, nx, ny, nz, x, y, z):
    x = min(max(x, 0.0), nx - 1.0)
    y = min(max(y, 0.0), ny - 1.0)
    z = min(max(z, 0.0), nz - 1.0)
    i = min(int(x), max(nx - 2, 0))
    j = min(int(y), max(ny - 2, 0))
    k = min(int(z), max(nz - 2, 0))
    fx, fy, fz = x - i, y - j, z - k
    i1, j1, k1 = min(i + 1, nx - 1), min(j + 1, ny - 1), min(k + 1, nz - 1)
    c00 = f[i, j, k] * (1 - fx) + f[i1, j, k] * fx
    c10 = f[i, j1, k] * (1 - fx) + f[i1, j1, k] * fx
    c01 = f[i, j, k1] * (1 - fx) + f[i1, j, k1] * fx
    c11 = f[i, j1, k1] * (1 - fx) + f[i1, j1, k1] * fx
    return (c00 * (1 - fy) + c10 * fy) * (1 - fz) + (c01 * (1 - fy) + c11 * fy) * fz
