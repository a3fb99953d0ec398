"""
Regions of interest: boxes of the world grid that a plan builds its graph in.

A region is a box of inclusive grid indices.  :func:`box_region` is the start-goal box with a
margin; :func:`ellipse_region` is the box around the ellipsoid of every route no longer than a
length, which a region must hold so that no shorter route leaves it.
"""

from dataclasses import dataclass
import functools
import math

import numpy as np

from .workspace import Grid


@dataclass
class Region:
    """A box of the world grid, inclusive grid indices ``lo``..``hi``."""

    lo: np.ndarray
    hi: np.ndarray

    @functools.cached_property
    def shape(self):
        """Return the number of grid points along each axis (a region is not changed)."""
        lo, hi = (np.asarray(v).tolist() for v in (self.lo, self.hi))
        return tuple(int(b) - int(a) + 1 for a, b in zip(lo, hi))

    @functools.cached_property
    def size(self) -> int:
        """Return the number of grid points."""
        return math.prod(self.shape)

    def contains(self, other: 'Region') -> bool:
        """Return whether ``other`` lies inside this box."""
        return bool(np.all(other.lo >= self.lo) and np.all(other.hi <= self.hi))

    def union(self, other: 'Region') -> 'Region':
        """Return the smallest box holding both."""
        return Region(np.minimum(self.lo, other.lo), np.maximum(self.hi, other.hi))

    def bounds(self, grid: Grid):
        """Return the box's corners [m]."""
        return grid.point(self.lo), grid.point(self.hi)


def box_region(grid: Grid, a_idx, b_idx, margin_cells) -> Region:
    """Return the box around grid indices ``a_idx`` and ``b_idx`` plus a margin, clipped."""
    top = np.asarray(grid.shape) - 1
    m = np.asarray(margin_cells, dtype=np.int64)
    lo = np.maximum(np.minimum(a_idx, b_idx) - m, 0)
    hi = np.minimum(np.maximum(a_idx, b_idx) + m, top)
    return Region(lo.astype(np.int64), hi.astype(np.int64))


def ellipse_region(grid: Grid, s_pt, g_pt, length: float, pad_cells: int = 1) -> Region:
    """
    Return the grid box around the ellipsoid {p : |p - s| + |p - g| <= length}.

    Every route from s to g no longer than ``length`` lies in that ellipsoid, so a region
    holding it cannot miss a shorter route than one of ``length``.
    """
    # three coordinates: plain floats (numpy's per-call cost outweighs the arithmetic)
    s = [float(v) for v in s_pt]
    g = [float(v) for v in g_pt]
    focal = 0.5 * math.sqrt(sum((g[i] - s[i]) ** 2 for i in range(3)))
    a = max(0.5 * length, focal)
    b = math.sqrt(max(a * a - focal * focal, 0.0))
    lo, hi = [], []
    for i in range(3):
        u = (g[i] - s[i]) / (2.0 * focal) if focal > 0 else 0.0
        half = math.sqrt(a * a * u * u + b * b * (1.0 - u * u))
        c = 0.5 * (s[i] + g[i])
        o, res, top = float(grid.origin[i]), grid.resolution, grid.shape[i] - 1
        lo.append(min(max(math.floor((c - half - o) / res + 1e-9) - pad_cells, 0), top))
        hi.append(min(max(math.ceil((c + half - o) / res - 1e-9) + pad_cells, 0), top))
    return Region(np.array(lo, dtype=np.int64), np.array(hi, dtype=np.int64))
