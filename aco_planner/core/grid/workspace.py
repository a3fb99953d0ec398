"""
Gridded workspace, planes and Allowed sets (paper, section 2).

The bounds are sampled at ``resolution`` into grid points P(i, j, k).  Planes Pi_i are the
grid slices perpendicular to a sweep axis (x in the paper).  A path visits one point on each
plane from the start's plane to the goal's.  Allowed(i, j, k) is the set of points on the
next plane whose segment from P(i, j, k) is collision-free, restricted to a lateral window of
``max_lateral_step`` cells (``-1``: the whole plane, as the paper reads).

Lateral points of a plane are numbered ``n = ib * n_c + ic`` over the two other axes (b, c),
in increasing axis order.  Candidate k of node n is ``nbr[n, k]`` (-1 when off the plane).
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

AXES = {'x': 0, 'y': 1, 'z': 2}


class Grid:
    """
    Grid points over the bounds at a given spacing.

    Examples
    --------
    >>> g = Grid((0, 0, 0), (2, 1, 1), 0.5)
    >>> g.shape, g.point((4, 2, 0)).tolist()
    ((5, 3, 3), [2.0, 1.0, 0.0])

    """

    def __init__(self, bounds_min, bounds_max, resolution, max_points: Optional[int] = None):
        self.origin = np.asarray(bounds_min, dtype=float)
        self.resolution = float(resolution)
        span = np.asarray(bounds_max, dtype=float) - self.origin
        shape = np.floor(span / self.resolution + 1e-9).astype(int) + 1
        self.shape = tuple(int(s) for s in shape)
        self.size = math.prod(self.shape)          # (Python ints: no int64 wrap)
        if max_points is not None and self.size > max_points:
            raise ValueError(f'the grid has {self.size} points {self.shape}, more than '
                             f'max_grid_points = {max_points}; raise the resolution')

    def point(self, index) -> np.ndarray:
        """Return the position [m] of grid index (i, j, k) (or an (N, 3) array of them)."""
        return self.origin + self.resolution * np.asarray(index, dtype=float)

    def nearest_index(self, p) -> np.ndarray:
        """Return the grid index nearest to ``p`` [m], clipped to the grid."""
        idx = np.rint((np.asarray(p, dtype=float) - self.origin) / self.resolution)
        return np.clip(idx, 0, np.asarray(self.shape) - 1).astype(int)

    def all_points(self) -> np.ndarray:
        """Return every grid point as an array of shape (nx, ny, nz, 3) [m]."""
        ii = np.indices(self.shape).transpose(1, 2, 3, 0)
        return self.point(ii)


def lateral_axes(axis: int):
    """Return the two axes perpendicular to the sweep axis, in increasing order."""
    return tuple(a for a in range(3) if a != axis)


@dataclass
class AxisAllowed:
    """
    Allowed sets between every pair of consecutive planes along one sweep axis.

    Attributes
    ----------
    axis : int
        Sweep axis (0, 1, 2).
    window : int
        ``max_lateral_step`` in cells, -1 for the whole plane.
    nbr : ndarray (Nl, K) of int
        Candidate k of lateral node n on the next plane, -1 when off the plane.
    dist : ndarray (Nl, K)
        d(P_i, P_next) [m] of each candidate.
    forward : ndarray (n_planes - 1, Nl, K) of bool
        ``forward[p, n, k]``: node n on plane p to ``nbr[n, k]`` on plane p + 1 is free.
    opposite : ndarray (K,) of int or None
        Index of the opposite offset (window mode); None in whole-plane mode.

    """

    axis: int
    window: int
    nbr: np.ndarray
    dist: np.ndarray
    forward: np.ndarray
    opposite: Optional[np.ndarray]

    def backward(self, p: int) -> np.ndarray:
        """Return the free mask from plane p + 1 down to plane p, shape (Nl, K)."""
        fwd = self.forward[p]
        if self.opposite is None:          # whole plane: candidate k is node k
            return fwd.T.copy()
        valid = self.nbr >= 0
        out = np.zeros_like(fwd)
        src = np.where(valid, self.nbr, 0)
        out[valid] = fwd[src, self.opposite[None, :].repeat(len(fwd), 0)][valid]
        return out


def build_axis_allowed(grid: Grid, point_free: np.ndarray, segments_free, axis: int,
                       window: int, chunk: int = 1_000_000) -> AxisAllowed:
    """
    Compute the Allowed sets along ``axis`` for every pair of consecutive planes.

    Parameters
    ----------
    grid : Grid
        The workspace grid.
    point_free : ndarray of bool, shape ``grid.shape``
        Whether each grid point is free.
    segments_free : callable
        ``segments_free(p0, p1) -> bool array``, normally ``CollisionWorld.segments_free``.
    axis : int
        Sweep axis.
    window : int
        Lateral window ``max_lateral_step`` in cells; -1 for the whole plane.
    chunk : int
        About how many segments to check at once (bounds the memory on big grids).

    """
    b, c = lateral_axes(axis)
    nb, nc = grid.shape[b], grid.shape[c]
    nl = nb * nc
    ib, ic = np.divmod(np.arange(nl), nc)
    if window < 0 or (window >= nb - 1 and window >= nc - 1 and nl <= 4096):
        # whole plane: candidate k is lateral node k
        window = -1
        nbr = np.broadcast_to(np.arange(nl), (nl, nl)).copy()
        db = ib[None, :] - ib[:, None]
        dc = ic[None, :] - ic[:, None]
        opposite = None
    else:
        offs = np.array([(u, v) for u in range(-window, window + 1)
                         for v in range(-window, window + 1)])
        tb = ib[:, None] + offs[None, :, 0]
        tc = ic[:, None] + offs[None, :, 1]
        ok = (tb >= 0) & (tb < nb) & (tc >= 0) & (tc < nc)
        nbr = np.where(ok, tb * nc + tc, -1)
        db = np.broadcast_to(offs[:, 0], nbr.shape)
        dc = np.broadcast_to(offs[:, 1], nbr.shape)
        lookup = {tuple(o): k for k, o in enumerate(offs)}
        opposite = np.array([lookup[(-u, -v)] for u, v in offs])
    res = grid.resolution
    dist = res * np.sqrt(1.0 + db.astype(float) ** 2 + dc.astype(float) ** 2)
    free_planes = np.moveaxis(point_free, axis, 0).reshape(grid.shape[axis], nl)
    n_pairs = grid.shape[axis] - 1
    forward = np.zeros((max(n_pairs, 0), nl, nbr.shape[1]), dtype=bool)
    valid = nbr >= 0
    safe = np.where(valid, nbr, 0)
    # plane pairs in chunks of about `chunk` segments, so memory stays bounded on big grids
    per_pair = max(int(valid.sum()), 1)
    step = max(1, chunk // per_pair)
    for first in range(0, n_pairs, step):
        pairs, nodes, ks = [], [], []
        for p in range(first, min(first + step, n_pairs)):
            both = valid & free_planes[p][:, None] & free_planes[p + 1][safe]
            n_idx, k_idx = np.nonzero(both)
            pairs.append(np.full(len(n_idx), p))
            nodes.append(n_idx)
            ks.append(k_idx)
        pp = np.concatenate(pairs)
        if len(pp) == 0:
            continue
        nn = np.concatenate(nodes)
        kk = np.concatenate(ks)
        tt = safe[nn, kk]
        p0 = np.empty((len(pp), 3))
        p1 = np.empty((len(pp), 3))
        org, res_ = grid.origin, grid.resolution
        p0[:, axis] = org[axis] + res_ * pp
        p1[:, axis] = p0[:, axis] + res_
        p0[:, b], p0[:, c] = org[b] + res_ * ib[nn], org[c] + res_ * ic[nn]
        p1[:, b], p1[:, c] = org[b] + res_ * ib[tt], org[c] + res_ * ic[tt]
        ok = segments_free(p0, p1)
        forward[pp[ok], nn[ok], kk[ok]] = True
    return AxisAllowed(axis=axis, window=window, nbr=nbr, dist=dist, forward=forward,
                       opposite=opposite)
