"""The one result type that every planner of aco_planner returns."""

from dataclasses import dataclass, field
import enum
from typing import Dict, List, Optional

import numpy as np


class PlanStatus(enum.Enum):
    """Outcome of a plan, after OMPL's planner status and Nav2's error codes."""

    EXACT = 'EXACT'                  # a path from start to goal was found
    TIMEOUT = 'TIMEOUT'              # the time limit expired; the path is the best so far
    INVALID_START = 'INVALID_START'  # start outside the bounds or not a finite point
    INVALID_GOAL = 'INVALID_GOAL'    # goal outside the bounds or not a finite point
    START_OCCUPIED = 'START_OCCUPIED'
    GOAL_OCCUPIED = 'GOAL_OCCUPIED'
    NO_VALID_PATH = 'NO_VALID_PATH'  # a search proved that the graph has no path
    TOO_LARGE = 'TOO_LARGE'          # the graph would exceed max_grid_points: not built; the
    #                                  path, if any, the grid route the searches found

    @property
    def has_path(self) -> bool:
        """Return whether a result with this status may carry a path."""
        return self in (PlanStatus.EXACT, PlanStatus.TIMEOUT, PlanStatus.TOO_LARGE)


class Pheromone:
    """
    The pheromone of a plan on the world grid, held as the grid points its graph touched.

    Everywhere else it is ``base``: a number (the initial pheromone) or an array of the
    grid's shape that the plan started from.  ``at(flat)`` reads it at flat grid indices
    (what a warm start needs); ``dense()`` and ``numpy.asarray`` give the whole grid, a new
    array.  A warm start from a :class:`Pheromone` gives one over the union of both plans'
    points on the first one's base, so a chain of warm starts stays one level deep.
    """

    def __init__(self, shape, base, flat, values):
        self.shape = tuple(int(s) for s in shape)
        if not (np.isscalar(base) or isinstance(base, Pheromone)):
            base = np.array(base, dtype=float, copy=True).reshape(self.shape)
        # sorted and merged on first use: a plan makes one, a warm start reads one
        self._given = (base, flat, values)
        self._held = None

    def _settle(self):
        held, given = self._held, self._given
        if held is not None or given is None:       # (None: another thread settled it)
            return self._held
        base, flat, values = given
        flat = np.asarray(flat, dtype=np.int64).reshape(-1)
        values = np.asarray(values, dtype=float).reshape(-1)
        order = np.argsort(flat, kind='stable')
        flat, values = flat[order], values[order]
        last = np.ones(len(flat), dtype=bool)           # a point given twice: its last value
        last[:-1] = flat[1:] != flat[:-1]
        flat, values = flat[last], values[last]
        if isinstance(base, Pheromone):
            union = np.union1d(base.flat, flat)
            merged = base.at(union)
            merged[np.searchsorted(union, flat)] = values
            base, flat, values = base.base, union, merged
        self._held = (base, flat, values)
        self._given = None                   # (a base Pheromone is let go once merged)
        return self._held

    @property
    def base(self):
        """Return the pheromone off the plan's points: a number or an array of the grid's shape."""
        return self._settle()[0]

    @property
    def flat(self) -> np.ndarray:
        """Return the flat grid indices of the plan's points, increasing."""
        return self._settle()[1]

    @property
    def values(self) -> np.ndarray:
        """Return the pheromone at ``flat``."""
        return self._settle()[2]

    def at(self, flat) -> np.ndarray:
        """Return the pheromone at the flat grid indices ``flat`` (a new array, its shape)."""
        shape = np.shape(flat)
        flat = np.asarray(flat, dtype=np.int64).reshape(-1)
        out = (np.full(len(flat), float(self.base)) if np.isscalar(self.base)
               else self.base.reshape(-1)[flat].copy())
        pos = np.minimum(np.searchsorted(self.flat, flat), max(len(self.flat) - 1, 0))
        hit = (self.flat[pos] == flat) if len(self.flat) else np.zeros(len(flat), bool)
        out[hit] = self.values[pos[hit]]
        return out.reshape(shape)

    def dense(self) -> np.ndarray:
        """Return the pheromone of every grid point, an array of the grid's shape."""
        tau = (np.full(self.shape, float(self.base)) if np.isscalar(self.base)
               else self.base.copy())
        tau.reshape(-1)[self.flat] = self.values
        return tau

    def __array__(self, dtype=None, copy=None):
        tau = self.dense()
        return tau if dtype is None else tau.astype(dtype)


@dataclass
class PlanResult:
    """
    A plan: status, path [m], length [m], convergence and timing figures.

    ``history_best[i]`` is the best-so-far length after iteration i + 1 and
    ``history_mean[i]`` the mean length of that iteration's ants that reached the goal.
    ``optimum`` is the shortest path of the same layered graph (start and goal joins included)
    and ``gap_percent`` is ``100 (length - optimum) / optimum``.  With a preferred clearance
    the graph's edges cost more near obstacles: ``optimum`` is then the graph's least cost,
    ``cost`` and ``graph_cost`` the path's (after and before the shortcut), and the gaps
    compare costs.  ``min_clearance`` [m] is the path's least distance from the obstacles'
    surfaces, ``share_within_clearance`` the share of its length closer than robot_radius +
    clearance.
    """

    status: PlanStatus
    variant: str
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))    # the corners [m]
    # the path at path_spacing: its corners kept, its segments cut into equal pieces; what
    # the node sends (empty: the path itself)
    dense_path: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)), repr=False)
    path_spacing: float = 0.0           # [m] the dense path's largest spacing (0: the corners)
    turn_radius_min: float = float('nan')   # [m] with min_turn_radius: the smallest achieved
    length: float = float('nan')
    iterations: int = 0
    best_iteration: int = 0
    history_best: List[float] = field(default_factory=list)
    history_mean: List[float] = field(default_factory=list)
    dead_ants: int = 0
    ants: int = 0
    allowed_edges: int = 0
    optimum: Optional[float] = None
    planning_time_s: float = 0.0
    phase_times_s: Dict[str, float] = field(default_factory=dict)
    seed: int = 0
    error: Optional[str] = None
    sweep_axis: str = ''
    layering: str = ''
    region: Optional[List[List[float]]] = None      # [[x, y, z] min, [x, y, z] max] [m]
    region_points: int = 0
    tube: float = 0.0               # geodesic: the tube's radius [cells] the graph was cut to
    #                                 (0: the whole corridor); ``optimum`` is that graph's
    path_source: str = ''           # 'aco' (the best ant), 'exact' (the graph's optimum),
    #                                 'grid' (a grid search's route: a time limit) or ''
    graph_length: float = float('nan')  # the path in the graph, before the shortcut [m]
    cost: float = float('nan')          # with a clearance: the path's cost (else: its length)
    graph_cost: float = float('nan')    # with a clearance: the graph's path's cost
    min_clearance: float = float('nan')           # [m] from the obstacles' surfaces
    share_within_clearance: float = float('nan')  # of the length, 0-1
    pheromone: Optional['Pheromone'] = field(default=None, repr=False)   # for warm starts

    @property
    def ok(self) -> bool:
        """Return whether the result carries a path."""
        return self.status.has_path and len(self.path) > 0

    @property
    def dense(self) -> np.ndarray:
        """Return the dense path (the path itself when none was made)."""
        return self.dense_path if len(self.dense_path) else self.path

    @property
    def gap_percent(self) -> Optional[float]:
        """Return the gap to the layered optimum in percent (None without both)."""
        return self._gap(self.cost if np.isfinite(self.cost) else self.length)

    @property
    def graph_gap_percent(self) -> Optional[float]:
        """Return the gap of the path in the graph (before the shortcut) to the optimum [%]."""
        return self._gap(self.graph_cost if np.isfinite(self.graph_cost) else self.graph_length)

    def _gap(self, length) -> Optional[float]:
        if self.optimum is None or not self.ok or not np.isfinite(length):
            return None
        if self.optimum <= 0:
            return 0.0
        return 100.0 * (length - self.optimum) / self.optimum

    def to_dict(self) -> dict:
        """Return a JSON-ready dict (the CLI's ``--json`` output)."""
        def num(v):
            return None if v is None or not np.isfinite(v) else float(v)
        return {
            'status': self.status.value,
            'variant': self.variant,
            'path': [[float(c) for c in p] for p in self.path],
            'path_spacing': float(self.path_spacing),
            'dense_path': [[float(c) for c in p] for p in self.dense],
            'turn_radius_min': num(self.turn_radius_min),   # (null: off, or no corner)
            'length': num(self.length),
            'iterations': int(self.iterations),
            'best_iteration': int(self.best_iteration),
            'history': [num(v) for v in self.history_best],
            'history_mean': [num(v) for v in self.history_mean],
            'optimum': num(self.optimum),
            'gap_percent': num(self.gap_percent),
            'graph_length': num(self.graph_length),
            'graph_gap_percent': num(self.graph_gap_percent),
            'cost': num(self.cost if np.isfinite(self.cost) else self.length),
            'min_clearance': num(self.min_clearance),
            'share_within_clearance': num(self.share_within_clearance),
            'dead_ants': int(self.dead_ants),
            'ants': int(self.ants),
            'allowed_edges': int(self.allowed_edges),
            'planning_time_s': float(self.planning_time_s),
            'phase_times_s': {k: float(v) for k, v in self.phase_times_s.items()},
            'sweep_axis': self.sweep_axis,
            'layering': self.layering,
            'region': self.region,
            'region_points': int(self.region_points),
            'tube': float(self.tube),
            'path_source': self.path_source,
            'seed': int(self.seed),
            'error': self.error,
        }
