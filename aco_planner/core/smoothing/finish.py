"""
What follows a plan's graph path: the shortcut, the turn radius, the dense path.

:func:`finish_path` runs the smoothing section's steps in order on a path between the
request's ends: the line-of-sight shortcut (``shortcut``), the corners rounded to
``min_turn_radius`` (:mod:`aco_planner.core.smoothing.turns`), then the dense path at
``path_spacing`` (:mod:`aco_planner.core.smoothing.dense`), which is what the node sends.
"""

from dataclasses import dataclass, field
import math
import time

import numpy as np

from .dense import densify
from .shortcut import exact_check, shorten
from .turns import round_corners


@dataclass
class Finished:
    """The path (corners, or with a turn radius its arcs sampled), its dense path, and more."""

    path: np.ndarray
    dense: np.ndarray
    spacing: float                       # [m] the dense path's, 0: corners only
    turn_radius_min: float = math.nan    # [m] with min_turn_radius: the smallest achieved
    phases: dict = field(default_factory=dict)


def spacing_of(settings, resolution: float) -> float:
    """Return the dense path's spacing [m]: ``path_spacing``, or ``resolution`` for -1."""
    return resolution if settings.path_spacing < 0 else float(settings.path_spacing)


def finish_path(path, collision, resolution: float, cfg, deadline=np.inf, objective=None,
                distances=None) -> Finished:
    """
    Return ``path`` shortened, rounded and made dense by ``cfg.smoothing`` (a PlannerConfig).

    ``deadline`` (``time.perf_counter()``) bounds the shortcut and the rounding;
    ``objective`` gives the shortcut's costs; with its terms on, ``distances(points)`` [m]
    and the preferred ``clearance`` give the rounding's (module
    :mod:`~aco_planner.core.smoothing.turns`, step 3).  The rounded path stays within the
    world's bounds.
    """
    settings = cfg.smoothing
    phases = {}
    spacing = spacing_of(settings, resolution)
    if settings.shortcut:
        t1 = time.perf_counter()
        path = shorten(path, collision, resolution, deadline, objective)
        phases['shortcut'] = time.perf_counter() - t1
    radius_min = math.nan
    if settings.min_turn_radius > 0.0:
        t1 = time.perf_counter()
        weighted = objective is not None and objective.weighted
        rounded = round_corners(
            path, settings.min_turn_radius, spacing or resolution, exact_check(collision),
            distances if weighted else None,
            collision.radius + cfg.objective.clearance if weighted else 0.0, deadline,
            (collision.spec.bounds_min, collision.spec.bounds_max))
        path, radius_min = rounded.path, rounded.radius_min
        phases['turns'] = time.perf_counter() - t1
    return Finished(path, densify(path, spacing), spacing, radius_min, phases)
