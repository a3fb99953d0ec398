"""
What a world will take in memory, estimated before anything is allocated.

:func:`estimate` adds up the structures a loaded world builds, from the world's numbers alone
(no array is made): the planes' free-point mask (on a grid the planes can take), the voxel
occupancy (a dense bitmap and its summed-volume table on a lattice box of up to
``blocks.DENSE_MAX_CELLS`` cells, bricks beyond: their tables and the bricks that hold a
cell; or, for voxels off a lattice or past the brick table's cap, one FCL box each and the
box-count table over the bounds), the primitives' box-count table, the geodesic searches'
arrays (on a voxel world they span the whole grid: about ``SEARCH_BYTES_PER_POINT`` a point
of address space, or beyond ``blocks.DENSE_MAX_POINTS`` points a page table and the least
pool :func:`min_pool_bytes`), and the clearance field.  :func:`check` refuses a world that
needs more than ``max_memory_mb`` with a :class:`WorldTooLarge` that names the map's size,
what it would take and the limit, so that a map too big for the machine is an error, never
a ``MemoryError`` traceback or a swapping machine; :func:`search_capacity` gives the paged
arrays' pools what the limit leaves.
"""

from dataclasses import dataclass
import math
import os

import numpy as np

from . import blocks
from .blocks import brick_bytes, brick_keys, bricks_of, page_table_entries, paged_pages
from .collision.voxelgrid import lattice_cells, MAX_BRICKS
from .grid.workspace import Grid
from .schema import param as _p, Section
from .world.obstacles import families

# the geodesic searches' arrays per grid point: the points' and edges' decisions (9 bytes),
# three searches' distances and states (27), the corridor's node of every point (8 of
# address space, written where the corridor lies)
SEARCH_BYTES_PER_POINT = 44
# paged search arrays (a grid of more than blocks.DENSE_MAX_POINTS points): a page table of 4
# bytes a page, and pools of at least this many points per max_grid_points (the pages a plan
# touches: a settled point's neighbours lie on other pages)
PAGED_POOL_PER_GRID_POINT = 4
PAGED_BYTES_PER_POINT = 36      # SearchMemory.BYTES_PER_POINT: the decisions and three searches
FCL_BYTES_PER_BOX = 700                 # an FCL box object with its transform (measured)
MEMORY_SHARE = 0.75                     # max_memory_mb 0: this share of the machine's memory
# the most grid points a world may have: flat indices and their products stay far inside
# int64 (a 40000 x 40000 x 2000 map has 3.2e12)
MAX_POINTS = 2 ** 46
# the moves whose capsule stencils a voxel world keeps (the point, its 26 grid edges)
STENCIL_MOVES = 27


class WorldTooLarge(ValueError):
    """A world whose structures would need more memory than the limit allows."""


@dataclass(frozen=True)
class LimitSettings(Section):
    """What one plan may take: time, memory, grid points."""

    title = 'Limits'

    max_planning_time: float = _p(5.0, 'time limit of one plan [s]; on expiry the best path so '
                                  'far is returned with status TIMEOUT', lo=0.0, lo_open=True,
                                  hi=86400.0)
    max_memory_mb: int = _p(0, 'most memory a world may need [MiB], estimated before it is '
                            'loaded (a bigger one is refused with what it would take); 0: '
                            "three quarters of the machine's memory (or of the process's "
                            'address-space limit)', lo=0, hi=2 ** 24)
    max_grid_points: int = _p(4_000_000, 'most grid points of the region one plan builds; on '
                              'a voxel world, most grid points its searches settle (the '
                              'planes need the whole world grid within it)', lo=1,
                              hi=10 ** 10)


def machine_memory_mb() -> float:
    """Return the machine's physical memory [MiB] (inf when it cannot be read)."""
    try:
        return os.sysconf('SC_PHYS_PAGES') * os.sysconf('SC_PAGE_SIZE') / 2 ** 20
    except (ValueError, OSError, AttributeError):
        return math.inf


def address_space_mb() -> float:
    """Return the process's address-space limit [MiB] (``ulimit -v``; inf when none)."""
    try:
        import resource
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, ValueError, OSError):
        return math.inf
    return math.inf if soft == resource.RLIM_INFINITY else soft / 2 ** 20


def limit_mb(max_memory_mb: float) -> float:
    """
    Return the limit [MiB] of a ``max_memory_mb`` setting.

    0: ``MEMORY_SHARE`` of the machine's memory, and at most that share of the process's
    address-space limit (the searches' arrays reserve address space before they are used).
    """
    if max_memory_mb > 0:
        return float(max_memory_mb)
    return MEMORY_SHARE * min(machine_memory_mb(), address_space_mb())


def estimate(spec, config, robot_radius=None) -> dict:
    """Return the bytes [B] each structure of the loaded world would take, by name."""
    grid = Grid(spec.bounds_min, spec.bounds_max, spec.resolution)         # (no arrays)
    points = grid.size
    radius = float(spec.robot_radius if robot_radius is None else robot_radius)
    out = {}
    if points > MAX_POINTS:
        out['grid points past the flat indices'] = math.inf
        return out
    if points <= config.limits.max_grid_points:
        out['grid'] = points                    # the free-point mask of the planes (bool)
    margin = radius + 2.0 * spec.resolution
    span = np.asarray(spec.bounds_max, float) - np.asarray(spec.bounds_min, float)
    table_cells = math.prod(int(math.ceil((s + 2 * margin) / spec.resolution)) for s in span)
    fam = families(spec.obstacles)
    boxes, lattice, stencils = len(fam.solids), 0, 0     # a solid is one FCL object
    voxel_only = not (fam.solids or fam.surfaces)
    for obs in fam.cells:
        if len(obs.centres()) == 0:
            continue
        try:                                   # (the box VoxelGrid.from_centers builds)
            idx, _, shape = lattice_cells(obs.centers, float(obs.size))
        except ValueError:                     # off one lattice: a box a voxel
            boxes += len(obs.centers)
            continue
        cells = math.prod(int(v) for v in shape)
        stencils = max(stencils, stencil_bytes(radius, spec.resolution, float(obs.size)))
        if cells <= blocks.dense_max_cells():
            lattice += 5 * cells                           # uint8 + int32 summed table
        elif bricks_of(shape) <= MAX_BRICKS:
            used = len(np.unique(brick_keys(idx, shape)))
            lattice += brick_bytes(shape, used)
        else:
            boxes += len(idx)
    if lattice:
        out['voxel bitmaps and their summed tables'] = lattice
        out['move stencils'] = stencils
    if boxes:
        out['FCL boxes and the box-count table'] = (FCL_BYTES_PER_BOX * boxes
                                                    + 4 * table_cells)    # uint32, in place
    searched = points if voxel_only and spec.obstacles else min(points,
                                                                config.limits.max_grid_points)
    if searched > blocks.dense_max_points():
        # the page table: an int32 per brick of the grid (the searches' region is the whole
        # grid on a voxel world), a page's worth of points a brick elsewhere
        table = (page_table_entries(grid.shape) if searched == points
                 else paged_pages(searched))
        out['geodesic searches'] = 4 * table + min_pool_bytes(config)
    else:
        out['geodesic searches'] = SEARCH_BYTES_PER_POINT * searched
    if config.objective.clearance > 0:
        out['clearance field'] = 4 * points
    return out


def stencil_bytes(radius: float, spacing: float, size: float) -> float:
    """
    Return the bytes [B] of the capsule stencils of a voxel world's moves (an upper bound).

    Each of ``STENCIL_MOVES`` moves of a grid of ``spacing`` keeps the lattice cells (edge
    ``size``) that its capsule of ``radius`` touches, 24 bytes a cell, and visits the box
    around it once to find them: a robot radius of many cells costs the cube of it.
    """
    rho = radius / size + 1.0
    span = 2.0 * rho + math.sqrt(3.0) * spacing / size + 1.0
    return 24.0 * STENCIL_MOVES * span ** 3


def min_pool_bytes(config) -> int:
    """Return the least memory [B] the paged search arrays' pools are given."""
    return (PAGED_POOL_PER_GRID_POINT * int(config.limits.max_grid_points)
            * PAGED_BYTES_PER_POINT)


def search_capacity(need: dict, config) -> int:
    """
    Return the points the paged search arrays' pools may hold (their address space).

    What the limit (at most the default one, from the machine) leaves beside the world's
    other structures (:func:`estimate`'s ``need``), and at least :func:`min_pool_bytes`; the
    pages are memory only once written.
    """
    others = sum(v for k, v in need.items() if k != 'geodesic searches')
    # (never more than the machine could hold: a mapping past memory and swap is refused)
    limit = min(limit_mb(config.limits.max_memory_mb), limit_mb(0))
    left = limit * 2 ** 20 - others
    if not math.isfinite(left):
        left = 2 ** 36
    return int(max(left, min_pool_bytes(config)) // PAGED_BYTES_PER_POINT)


def check(spec, config, robot_radius=None) -> dict:
    """Return :func:`estimate`, or raise :class:`WorldTooLarge` past ``max_memory_mb``."""
    need = estimate(spec, config, robot_radius)
    total = sum(need.values()) / 2 ** 20
    limit = limit_mb(config.limits.max_memory_mb)
    grid = Grid(spec.bounds_min, spec.bounds_max, spec.resolution)
    shape = ' x '.join(map(str, grid.shape))
    if grid.size > MAX_POINTS:
        raise WorldTooLarge(
            f'{spec.source}: a world of {shape} grid points at resolution {spec.resolution} m '
            f'has more than the {MAX_POINTS:.3g} grid points the planner addresses; raise the '
            'resolution or shrink the bounds')
    if total > limit:
        parts = ', '.join(f'{k} {v / 2 ** 20:,.0f} MiB' for k, v in need.items())
        raise WorldTooLarge(
            f'{spec.source}: a world of {shape} grid points at resolution {spec.resolution} m '
            f'would need about {total:,.0f} MiB ({parts}), more than max_memory_mb = '
            f'{limit:,.0f} MiB; raise the resolution, shrink the bounds, or raise '
            f'max_memory_mb')
    return need
