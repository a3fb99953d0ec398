"""
Start and goal onto the grid: the nearest free grid point that a free segment joins.

A plan's start and goal are any points of the world; its graph is one of grid points.
:func:`snap` picks the grid point a plan starts or ends at, :func:`nearest_free_within` the
free grid point that stands in for a goal in an obstacle (``goal_tolerance``).  Both look at
a small box of grid points around the point (:func:`local_free`), never the whole grid.
:func:`plan_ends` checks a problem's start and goal and snaps them, or says why not
(:class:`EndsRefused`, with the plan's status).
"""

import numpy as np

from ..result import PlanStatus


def local_free(grid, collision, lo, hi, point_free=None):
    """
    Return the grid indices in the box lo..hi (clipped to the grid) and whether each is free.

    ``point_free``: the world grid's free-point mask, when it is known already.
    """
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, np.asarray(grid.shape))
    if np.any(hi <= lo):
        return np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=bool)
    idx = np.indices(hi - lo).reshape(3, -1).T + lo
    if point_free is not None:
        return idx, point_free[tuple(idx.T)]
    return idx, collision.points_free(grid.point(idx))


def snap(grid, collision, point, search_cells: int = 2, point_free=None, free=None):
    """
    Return the nearest free grid index whose join segment from ``point`` [m] is free.

    A free grid point is its own (``free``: whether ``point`` is free, when the caller has
    checked it already).  Otherwise the grid points within ``search_cells`` cells are tried
    in order of distance; None when none qualifies.
    """
    p = np.asarray(point, float)
    near = np.rint((p - grid.origin) / grid.resolution).astype(np.int64)
    if (all(0 <= v < n for v, n in zip(near.tolist(), grid.shape))
            and bool((grid.point(near) == p).all())
            and (collision.point_free(p) if free is None else free)):
        return near                        # a free grid point: its own nearest, at distance 0
    base = np.floor((p - grid.origin) / grid.resolution).astype(int)
    idx, free = local_free(grid, collision, base - search_cells + 1, base + search_cells + 1,
                           point_free)
    idx = idx[free]
    if len(idx) == 0:
        return None
    pts = grid.point(idx)
    order = np.argsort(np.linalg.norm(pts - p, axis=1), kind='stable')
    idx, pts = idx[order], pts[order]
    ok = collision.segments_free(np.broadcast_to(p, pts.shape), pts)
    hit = np.flatnonzero(ok)
    return None if len(hit) == 0 else idx[hit[0]]


def nearest_free_within(grid, collision, point, tolerance, max_points, point_free=None):
    """
    Return the free grid point [m] nearest to ``point`` within ``tolerance`` [m], or None.

    The box looked at holds at most about ``max_points`` grid points.
    """
    p = np.asarray(point, float)
    cells = int(np.ceil(tolerance / grid.resolution)) + 1
    cells = min(cells, int(round(max_points ** (1 / 3) / 2)) + 1)
    lo = np.floor((p - grid.origin) / grid.resolution).astype(int) - cells
    sub, free = local_free(grid, collision, lo, lo + 2 * cells + 2, point_free)
    sub = sub[free]
    if len(sub) == 0:
        return None
    d = np.linalg.norm(grid.point(sub) - p, axis=1)
    j = int(np.argmin(d))
    return None if d[j] > tolerance else grid.point(sub[j])


def plan_ends(spec, grid, collision, problem, max_points: int, point_free=None):
    """
    Return ``(start, goal, start index, goal index)`` of a plan; raise :class:`EndsRefused` else.

    The start and goal [m] checked (3 finite numbers within the bounds, free; an occupied
    goal replaced by the nearest free grid point within the tolerance) and snapped to
    free grid points that a free segment joins.  ``problem``: a
    :class:`~aco_planner.core.problem.Problem`; ``max_points`` bounds the box the goal's
    tolerance looks at; ``point_free`` is the world grid's free-point mask when known.
    """
    start = spec.start if problem.start is None else problem.start
    goal = spec.goal if problem.goal is None else problem.goal
    checked = {}
    for name, p, bad in (('start', start, PlanStatus.INVALID_START),
                         ('goal', goal, PlanStatus.INVALID_GOAL)):
        if p is None:
            raise EndsRefused(bad, f'no {name} given and the world names none')
        try:
            arr = np.asarray(p, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise EndsRefused(bad, f'{name} must be 3 finite numbers, got {p!r}')
        if not spec.contains(arr):
            raise EndsRefused(bad, f'{name} {arr.tolist()} lies outside the bounds '
                              f'{list(spec.bounds_min)}..{list(spec.bounds_max)}')
        checked[name] = arr
    start, goal = checked['start'], checked['goal']
    r = collision.radius
    tol = problem.goal_tolerance
    if not collision.point_free(start):
        raise EndsRefused(PlanStatus.START_OCCUPIED,
                          f'start {start.tolist()} is in an obstacle (robot radius {r} m)')
    if not collision.point_free(goal):
        alt = (nearest_free_within(grid, collision, goal, tol,
                                   max_points, point_free)
               if tol > 0 else None)
        if alt is None:
            raise EndsRefused(PlanStatus.GOAL_OCCUPIED,
                              f'goal {goal.tolist()} is in an obstacle (robot radius {r} m)'
                              + (f' and no free grid point lies within the tolerance {tol} m'
                                 if tol > 0 else ''))
        goal = alt
    s_idx, g_idx = (snap(grid, collision, start, point_free=point_free, free=True),
                    snap(grid, collision, goal, point_free=point_free, free=True))
    for name, idx, p in (('start', s_idx, start), ('goal', g_idx, goal)):
        if idx is None:
            raise EndsRefused(PlanStatus.NO_VALID_PATH,
                              f'no free grid point near the {name} {p.tolist()} can be joined')
    return start, goal, s_idx, g_idx


class EndsRefused(Exception):
    """A start or goal that cannot be planned from or to: ``status`` and the reason."""

    def __init__(self, status: PlanStatus, why: str):
        super().__init__(why)
        self.status = status
