"""
How much shorter a path gets off the grid's points: the any-angle reference on a finer grid.

The benchmark's any-angle reference (:meth:`~aco_planner.evaluation.astar_peer.AStarShortcut.
any_angle`: Theta* on the map's grid, shortened by the planner's own shortcut) measures how
short paths get when the route on the grid is chosen by Euclidean length.  A path may also
bend anywhere along a cube's edge, between grid points.  :func:`finer_reference` measures
what that gives, for one query:

1. the map is cropped to the box of start and goal grown by ``pad`` cells (beyond it is
   outside the map, for both grids below);
2. every voxel of the crop is split into F x F x F voxels of edge 1/F, F odd, so that the
   obstacles are the same cubes and every grid point of the map, start and goal among them,
   is a point of the finer grid (resolution 1/F);
3. the reference runs on the crop at the map's resolution and at 1/F.

Both lengths are those of collision-free paths, so the fine one bounds the shortest path's
length from above; the ratio fine / coarse, on the same crop, is what a grid F times finer
gains over the map's.  It is a measurement, not a bound on every planner: Theta* is not
exact at any resolution.  Cost: F^3 times the crop's points (``max_points`` caps it; the
larger queries are skipped), a few seconds per query at F = 3.
"""

import numpy as np

from .astar_peer import AStarShortcut
from ..core.world.obstacles import unit_cells_only
from ..core.world.spec import Voxels, WorldSpec

MAX_POINTS = 40_000_000       # grid points of one fine crop (about 1 GB of the peer's arrays)


def _crop(spec, lo, hi, factor):
    """Return the world of ``spec``'s voxels within cells lo..hi, split ``factor`` times."""
    centers = np.concatenate([o.centers for o in spec.obstacles]) if spec.obstacles else \
        np.zeros((0, 3))
    inside = centers[np.all((centers >= lo - 0.5) & (centers <= hi + 0.5), axis=1)]
    h = (factor - 1) / (2.0 * factor)           # the finer grid's first point, from a cell's
    j = np.arange(factor) / factor - h          # the sub-cells' centres, from the cell's
    sub = np.stack(np.meshgrid(j, j, j, indexing='ij'), axis=-1).reshape(-1, 3)
    fine = (inside[:, None, :] + sub[None]).reshape(-1, 3)
    obstacles = (Voxels(centers=fine, size=1.0 / factor),) if len(fine) else ()
    return WorldSpec(bounds_min=tuple(float(v) for v in lo - h),
                     bounds_max=tuple(float(v) for v in hi + h),
                     resolution=1.0 / factor, obstacles=obstacles,
                     source=f'{spec.source} cropped, x{factor}')


def finer_reference(spec, start, goal, factor=3, pad=10, max_points=MAX_POINTS):
    """
    Return ``(coarse, fine)``: the any-angle reference's paths [m] on the crop, at 1 and 1/F.

    ``spec`` is a world of unit voxels on the integer lattice (a MovingAI map), ``start`` and
    ``goal`` grid points of it.  Each path is an (N, 3) array, empty when no route joins them
    inside the crop; None when the fine crop would have more than ``max_points`` points.
    """
    if (spec.resolution != 1.0 or np.any(np.asarray(spec.bounds_min) % 1.0)
            or not unit_cells_only(spec.obstacles)):
        raise ValueError('the finer reference needs a world of unit voxels on the unit grid '
                         f'(a MovingAI map); {spec.source} is not one')
    if factor < 1 or factor % 2 == 0:
        raise ValueError(f'the factor must be odd and >= 1 (a grid point stays one), got '
                         f'{factor}')
    s, g = np.rint(start).astype(np.int64), np.rint(goal).astype(np.int64)
    top = np.rint(np.asarray(spec.bounds_max, float)).astype(np.int64)
    lo = np.maximum(np.minimum(s, g) - pad, 0)
    hi = np.minimum(np.maximum(s, g) + pad, top)
    if int(np.prod(factor * (hi - lo + 1))) > max_points:
        return None
    return tuple(AStarShortcut(_crop(spec, lo, hi, f)).any_angle(s.astype(float),
                                                                 g.astype(float))[1]
                 for f in (1, factor))
