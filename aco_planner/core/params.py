"""
The one parameter schema of aco_planner: the planner's part.

:class:`PlannerConfig` is a frozen dataclass; each field's metadata (:func:`param`) carries its
description and its valid range (or choices).  The node's own settings,
:class:`~aco_planner.ros.node_config.NodeConfig`, are fields of the same kind, and the node
declares both as ROS parameters; the config file and docs/parameters.md are generated from
them.  The core validates at construction and raises a
``ValueError`` that names the bad parameter and value; the CLI builds its options from the
same fields.

Presets
-------
``default``
    The best settings measured on the paper world (docs/options.md).
``paper``
    The paper-faithful settings: rho = 0.7, whole-plane Allowed sets, no dead-end pruning,
    no pheromone floor, no elitist deposit, no shortcutting, stop on the iteration count only.
"""

from dataclasses import asdict, dataclass, field, fields, replace
import math
from typing import Tuple


def param(default, description, *, lo=None, hi=None, lo_open=False, hi_open=False, choices=None):
    """Return a schema field: its default, description and valid range or choices."""
    return field(default=default, metadata={
        'description': description, 'lo': lo, 'hi': hi, 'lo_open': lo_open,
        'hi_open': hi_open, 'choices': choices})


_p = param


@dataclass(frozen=True)
class PlannerConfig:
    """Planning settings (ACO, fuzzy Q, Allowed sets, stopping) with validation."""

    variant: str = _p('improved', 'planner: improved (fuzzy ACO, Eq. 1 with the distance factor '
                      'and Eq. 2 with fuzzy Q), conventional (no distance factor, fixed Q) or '
                      'exact (shortest path of the layered graph by dynamic programming)',
                      choices=('improved', 'conventional', 'exact'))
    ants: int = _p(20, 'ants per iteration', lo=1, hi=100000)
    iterations: int = _p(100, 'maximum number of iterations (NC)', lo=1, hi=1000000)
    stall_iterations: int = _p(15, 'stop after this many iterations without a shorter best '
                               'path (0: never)', lo=0, hi=1000000)
    stop_at_optimum: bool = _p(True, 'stop once the best path is as short as the exact '
                               'optimum of the same graph, which every plan computes (beyond '
                               'the paper; the paper preset turns it off)')
    max_planning_time: float = _p(5.0, 'time limit of one plan [s]; on expiry the best path so '
                                  'far is returned with status TIMEOUT', lo=0.0, lo_open=True,
                                  hi=86400.0)
    seed: int = _p(0, 'seed of the numpy.random.Generator that draws every random number',
                   lo=0, hi=2 ** 63 - 1)
    rho: float = _p(0.7, 'pheromone evaporation rate of Eq. 2 (the paper: 0.7)', lo=0.0,
                    hi=1.0, lo_open=True, hi_open=True)
    tau0: float = _p(1.0, 'initial pheromone on every point', lo=0.0, lo_open=True, hi=1e6)
    q_max: float = _p(10.0, 'upper end of the fuzzy Q universe [0, q_max]', lo=0.0,
                      lo_open=True, hi=1e6)
    q_fixed: float = _p(5.0, 'the fixed Q of the conventional ACO', lo=0.0,
                        lo_open=True, hi=1e6)
    fuzzy_nc_points: Tuple[float, float, float] = _p(
        (0.0, 0.5, 1.0), 'breakpoints of the NC S/M/B triangles as fractions of [0, iterations]')
    fuzzy_d_points: Tuple[float, float, float] = _p(
        (0.0, 0.5, 1.0), 'breakpoints of the d S/M/B triangles as fractions of '
        '[L, d_max_factor * L], L the straight-line distance')
    fuzzy_q_points: Tuple[float, float, float] = _p(
        (0.0, 0.5, 1.0), 'breakpoints of the Q S/M/B triangles as fractions of [0, q_max]')
    d_max_factor: float = _p(10.0, 'upper end of the d universe as a multiple of the '
                             'straight-line distance (the paper: 200 / 20)', lo=1.0,
                             lo_open=True, hi=1000.0)
    distance_factor: str = _p('sum', "the improved ACO's distance factor: sum, the paper's "
                              'D = 1 - PL / sum(PL), or max, D = 1 - PL / max(PL) (beyond the '
                              'paper: D spans [0, 1] whatever the Allowed set size)',
                              choices=('sum', 'max'))
    max_lateral_step: int = _p(2, 'Allowed-set window: the lateral offset in cells from one '
                               'plane to the next (-1: the whole plane, as the paper reads)',
                               lo=-1, hi=100000)
    sweep_axis: str = _p('auto', 'axis perpendicular to the planes: x (the paper), y, z, or auto '
                         '(the axis along which start and goal differ most)',
                         choices=('auto', 'x', 'y', 'z'))
    layering: str = _p('auto', 'the layers the ants step through: planes (the paper: the planes '
                       'perpendicular to sweep_axis, routes monotone along it), geodesic (every '
                       'step strictly closer to the goal by the geodesic distance over the free '
                       'grid: admits every route) or auto (the planes where they are cheap: '
                       'their Allowed sets built, or the world grid small against the route '
                       'and not all voxels; geodesic when the planes are not tried or hold no '
                       'path)',
                       choices=('auto', 'planes', 'geodesic'))
    geodesic_slack: float = _p(0.02, 'geodesic layering: keep the grid points on routes at most '
                               'this fraction longer than the shortest grid route', lo=0.0,
                               hi=10.0)
    geodesic_extra: float = _p(0.5, 'geodesic layering: keep at most the routes this many '
                               'cells longer than the shortest grid route, whatever '
                               'geodesic_slack allows (0: no limit); the corridor is then as wide '
                               'for a long route as for a short one, so that a plan costs in '
                               'proportion to the route (beyond the paper)', lo=0.0,
                               hi=100000.0)
    region_margin: int = _p(4, 'geodesic layering: grid cells around the start-goal box of the '
                            'first region (doubled while the region holds no route; grown to '
                            'hold every route no longer than the best)', lo=0, hi=100000)
    prune_dead_ends: bool = _p(True, 'drop from the Allowed sets the points from which the goal '
                               'cannot be reached (beyond the paper: no ant dead-ends)')
    tau_min_ratio: float = _p(0.02, 'pheromone floor as a fraction of the largest pheromone, as '
                              'in MAX-MIN ant systems (0: off, as in the paper)', lo=0.0, hi=1.0,
                              hi_open=True)
    elitist_weight: float = _p(0.0, 'extra deposit on the best-so-far path, in units of one '
                               "ant's deposit (0: off, as in the paper)", lo=0.0, hi=1000.0)
    local_search: bool = _p(True, "improve each iteration's best ant to the shortest path within "
                            'local_search_radius cells of it before the deposit (beyond the '
                            'paper)')
    local_search_radius: int = _p(2, 'half-width of the local search corridor [cells], every '
                                  'axis',
                                  lo=1, hi=5)
    local_search_rounds: int = _p(20, 'most corridor rounds per local search (each recentres '
                                  'on the improved path)', lo=1, hi=1000)
    shortcut: bool = _p(True, 'shorten the final path by exact line-of-sight shortcuts with '
                        'the robot radius (the result then leaves the layered graph; the '
                        'paper preset turns it off)')
    clearance: float = _p(0.0, 'preferred distance from every obstacle beyond robot_radius [m]: '
                          'paths keep it where the map has room and go closer, down to '
                          'robot_radius, only where it has not (0: paths as short as the '
                          'graph allows; beyond the paper)', lo=0.0, hi=1000.0)
    clearance_weight: float = _p(2.0, 'how much length a path trades for clearance: a stretch '
                                 'at robot_radius from an obstacle costs 1 + this times its '
                                 'length, falling to 1 at robot_radius + clearance (2: a '
                                 'detour of up to twice the stretch to keep clearance)',
                                 lo=0.0, hi=1000.0)
    max_memory_mb: int = _p(0, 'most memory a world may need [MiB], estimated before it is '
                            'loaded (a bigger one is refused with what it would take); 0: '
                            "three quarters of the machine's memory (or of the process's "
                            'address-space limit)', lo=0, hi=2 ** 24)
    max_grid_points: int = _p(4_000_000, 'most grid points of the region one plan builds; on '
                              'a voxel world, most grid points its searches settle (the '
                              'planes need the whole world grid within it)', lo=1,
                              hi=10 ** 10)

    def __post_init__(self):
        """Validate every field against its type and range or choices."""
        validate_fields(self)

    def replace(self, **changes) -> 'PlannerConfig':
        """Return a copy with some fields changed (validated)."""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """Return the settings as a plain dict (tuples as lists)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def preset(cls, name: str = 'default', **changes) -> 'PlannerConfig':
        """Build the settings of a named preset, ``default`` or ``paper``, with changes."""
        if name not in PRESETS:
            raise ValueError(f'preset must be one of {sorted(PRESETS)}, got {name!r}')
        return cls(**{**PRESETS[name], **changes})


def validate_fields(cfg):
    """Check and normalise every field of a schema dataclass; raise ValueError naming it."""
    for f in fields(cfg):
        value = getattr(cfg, f.name)
        meta = f.metadata
        if isinstance(f.default, tuple):
            try:
                value = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise ValueError(f'{f.name} must be 3 numbers, got {_shown(value)}') from None
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f'{f.name} must be 3 finite numbers, got {list(value)}')
            if f.name.startswith('fuzzy_') and not (
                    0.0 <= value[0] <= value[1] <= value[2] <= 1.0 and value[0] < value[2]):
                raise ValueError(f'{f.name} must be 3 fractions 0 <= f0 <= f1 <= f2 <= 1 '
                                 f'with f0 < f2, got {list(value)}')
            for v in value:
                check_range(f.name, v, meta)
            object.__setattr__(cfg, f.name, value)
        elif isinstance(f.default, bool):
            if not isinstance(value, bool):
                raise ValueError(f'{f.name} must be true or false, got {_shown(value)}')
        elif isinstance(f.default, str):
            if not isinstance(value, str):
                raise ValueError(f'{f.name} must be a string, got {_shown(value)}')
            if meta['choices'] is not None and value not in meta['choices']:
                raise ValueError(f'{f.name} must be one of {list(meta["choices"])}, '
                                 f'got {_shown(value)}')
        elif isinstance(f.default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f'{f.name} must be an integer, got {_shown(value)}')
            check_range(f.name, value, meta)
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'{f.name} must be a number, got {_shown(value)}')
            if not math.isfinite(value):
                raise ValueError(f'{f.name} must be finite, got {_shown(value)}')
            object.__setattr__(cfg, f.name, float(value))
            check_range(f.name, float(value), meta)


def _shown(value, most=60) -> str:
    """Return ``repr(value)``, cut to ``most`` characters (a refused value is echoed short)."""
    text = repr(value)
    return text if len(text) <= most else text[:most - 3] + '...'


def check_range(name, value, meta):
    """Raise ValueError when ``value`` lies outside the range in ``meta``."""
    lo, hi = meta.get('lo'), meta.get('hi')
    if lo is not None and (value <= lo if meta.get('lo_open') else value < lo):
        raise ValueError(f'{name} must be {">" if meta.get("lo_open") else ">="} {lo}, '
                         f'got {_shown(value)}')
    if hi is not None and (value >= hi if meta.get('hi_open') else value > hi):
        raise ValueError(f'{name} must be {"<" if meta.get("hi_open") else "<="} {hi}, '
                         f'got {_shown(value)}')


def schema(cls=PlannerConfig):
    """Yield (name, default, description, metadata) for every parameter of ``cls``."""
    for f in fields(cls):
        yield f.name, f.default, f.metadata['description'], f.metadata


# The defaults are the best settings measured with `python -m aco_planner bench`; `paper`
# switches every departure from the paper off.
PRESETS = {
    'default': {},
    'paper': {'rho': 0.7, 'max_lateral_step': -1, 'prune_dead_ends': False,
              'tau_min_ratio': 0.0, 'elitist_weight': 0.0, 'shortcut': False,
              'local_search': False, 'stop_at_optimum': False,
              'stall_iterations': 0, 'layering': 'planes', 'clearance': 0.0},
}
