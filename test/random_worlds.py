"""Random voxel worlds the tests share."""

from aco_planner.core.world.spec import Voxels, WorldSpec
import numpy as np


def random_voxels(seed, radius, n=14):
    """Return unit voxels at random on a lattice a fraction off the grid (no exact contact)."""
    rng = np.random.default_rng(seed)
    cells = np.unique(rng.integers(1, n - 1, (n * n * n // 6, 3)), axis=0)
    cells = cells[~np.all(np.isin(cells, [1, n - 2]), axis=1)]     # keep the two corners clear
    return WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(float(n - 1),) * 3, resolution=1.0,
                     robot_radius=radius,
                     obstacles=(Voxels(cells.astype(float) + [0.137, 0.071, 0.043], 1.0),))
