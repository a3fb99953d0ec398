"""The colony's settings: the ACO of section 4, fuzzy Q (Table 1) and when a run stops."""

from dataclasses import dataclass
from typing import Tuple

from ..schema import param as _p, Section


@dataclass(frozen=True)
class ColonySettings(Section):
    """Ants, iterations, Eq. 1 and Eq. 2, fuzzy Q, local search, stopping."""

    title = 'Colony'

    ants: int = _p(20, 'ants per iteration', lo=1, hi=100000)
    iterations: int = _p(100, 'maximum number of iterations (NC)', lo=1, hi=1000000)
    stall_iterations: int = _p(15, 'stop after this many iterations without a shorter best '
                               'path (0: never)', lo=0, hi=1000000)
    stop_at_optimum: bool = _p(True, 'stop once the best path is as short as the exact '
                               'optimum of the same graph, which every plan computes (beyond '
                               'the paper; the paper preset turns it off)')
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
