"""
Whether a given path is still valid on a world: Nav2's IsPathValid, answered by the core.

:func:`invalid_poses` checks each pose and each segment between two poses against the world
with the robot radius, as the planner checks its own edges: a pose is invalid when it is not
three finite numbers, lies outside the bounds, is in collision, or begins a segment that
collides or leaves the bounds.  All the checks are batched (one call of the world's point
and segment checks each), so that a path of 10,000 poses is answered in milliseconds.
"""

import numpy as np


def invalid_poses(points, spec, collision) -> np.ndarray:
    """
    Return the indices of the invalid poses of ``points`` (N, 3) [m], in increasing order.

    ``spec`` gives the bounds (a WorldSpec), ``collision`` the checks (a CollisionWorld: its
    robot radius included).  An empty path has no invalid pose (the caller decides what an
    empty path means: Nav2's service calls it invalid).

    >>> from aco_planner.core.world.spec import parse_world
    >>> from aco_planner.core.collision.checker import CollisionWorld
    >>> spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [4, 2, 2]}, 'resolution': 1,
    ...                     'obstacles': [{'type': 'box', 'center': [2, 1, 1],
    ...                                    'size': [0.5, 4, 4]}]})
    >>> invalid_poses([[0, 1, 1], [1, 1, 1], [3, 1, 1], [5, 1, 1]], spec,
    ...               CollisionWorld(spec)).tolist()
    [1, 2, 3]
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    bad = ~np.all(np.isfinite(pts), axis=1)
    lo = np.asarray(spec.bounds_min, float) - 1e-9
    hi = np.asarray(spec.bounds_max, float) + 1e-9
    with np.errstate(invalid='ignore'):
        bad |= ~np.all((pts >= lo) & (pts <= hi), axis=1)
    ok = np.flatnonzero(~bad)
    if len(ok):
        bad[ok[~collision.points_free(pts[ok])]] = True
    # a segment is invalid when an end is (it leaves the bounds or ends in collision) or
    # its capsule collides; the pose that begins it is then invalid
    seg_bad = bad[:-1] | bad[1:]
    seg = np.flatnonzero(~seg_bad)
    if len(seg):
        seg_bad[seg[~collision.segments_free(pts[seg], pts[seg + 1])]] = True
    bad[:-1] |= seg_bad
    return np.flatnonzero(bad)
