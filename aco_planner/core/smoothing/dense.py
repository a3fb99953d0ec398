"""
Dense paths: a polyline's corners kept, each segment cut into equal pieces.

Nav2's controllers (pruning, lookahead, the path handler) expect poses about a costmap cell
apart; a plan after the shortcut has only its corners.  :func:`densify` gives the poses the
node publishes and answers (``path_spacing``).
"""

import numpy as np

# a dense path has at most this many points: a longer path gets a wider spacing (a 10^6-pose
# nav_msgs/Path is about 100 MB)
MAX_DENSE_POINTS = 1_000_000


def densify(path, spacing: float, max_points: int = MAX_DENSE_POINTS) -> np.ndarray:
    """
    Return ``path`` (N, 3) with each segment cut into equal pieces no longer than ``spacing``.

    Every vertex of ``path`` is kept exactly; ``spacing`` <= 0 returns a copy of the path.
    Where the path would have more than ``max_points`` points the spacing grows to its
    length over ``max_points``.

    >>> densify([[0, 0, 0], [1, 0, 0], [1, 0.5, 0]], 0.4).round(3).tolist()[1:5]
    [[0.333, 0.0, 0.0], [0.667, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.25, 0.0]]
    """
    pts = np.asarray(path, dtype=float).reshape(-1, 3)
    if spacing <= 0.0 or len(pts) < 2:
        return pts.copy()
    seg = pts[1:] - pts[:-1]
    lengths = np.sqrt(np.einsum('ij,ij->i', seg, seg))
    spacing = max(float(spacing), float(lengths.sum()) / max(int(max_points) - 1, 1))
    pieces = np.maximum(np.ceil(lengths / spacing - 1e-9), 1).astype(np.int64)
    owner = np.repeat(np.arange(len(seg)), pieces)
    step = np.arange(int(pieces.sum())) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    out = pts[owner] + seg[owner] * (step / pieces[owner])[:, None]
    return np.vstack([out, pts[-1:]])
