"""
Block-sparse arrays over a large grid: memory that follows the occupied and the searched space.

Two structures stand in for a dense array where a world's box is too large for one:

* a **paged array** (:func:`paged_array`) of per-point values, written by the grid searches:
  pages of ``PAGE`` points, a brick of 8 x 8 x 8 of a 3-D array, behind a page table; every
  table entry starts at page 0, which stays all zeros, and a page is taken from a pool on its
  first non-zero write.  Its address space is the pool's, sized to the memory limit, and the
  table's (4 bytes a page of the grid: a 4.8 G-point grid's table is 37.5 MB, shared by every
  array of its searches, resident where written).  When the pool is used up
  a write is dropped and the arrays' ``overflow`` flag set (:func:`overflowed`), which the
  searches read as their limit;
* a **brick occupancy** (:func:`brick_occupancy`): cells in bricks of ``BRICK`` ** 3
  behind a brick table (entry 0, the empty brick), with a summed-volume table of the bricks'
  counts that answers "is this box of cells empty?" in eight reads of the coarse table.  It
  costs 4 bytes a brick for the table and 4 for the coarse sum, and ``BRICK`` ** 3 bytes a
  brick that holds an occupied cell.

Compiled loops read and write them through :func:`ld`, :func:`st`, :func:`ld3`, :func:`st3`,
:func:`dims3` (paged arrays) and :func:`occ_at`, :func:`occ_dims`, :func:`box_empty`
(occupancy).  These dispatch on the argument's type when numba compiles a loop: given a numpy
array they are plain indexing, so a loop compiled for a dense world is the code it was before
(the loops take either; numba compiles one version per kind).  Python code reads them with
:func:`gather` and writes them with :func:`scatter`.

Why bricks for both: a search touches a band of points along a route, and occupancy is read
by cell coordinates around a point; a brick holds many points of either in any direction,
where a page of consecutive flat indices along the last axis holds a few points of a route
near the ground, or a piece of the ground plane, in every page.  The searches read their
pages by the coordinates they hold (:func:`ldc`, :func:`stc`), with no division in their
hot loop.  docs/paper.md ("Scale") says more,
docs/scale.md has the measurements.
"""

import contextlib
import threading

from .bricks import (box_empty, BRICK, brick_bytes, BRICK_CELLS, brick_keys, brick_occupancy,
                     BRICK_SHIFT, bricks_of, dense_crop, is_bricks, occ_at, occ_dims,
                     occupied_cells)
from .paged import (CAPACITY, DIMS, dims3, gather, get1, is_paged, ld, ld3, ldc, NEXT,
                    OVERFLOW, overflowed, PAGE, PAGE_SHIFT, page_shifts, page_table_entries,
                    paged_array, paged_pages, pages_used, points_of, scatter, st, st3, stc)

__all__ = ['box_empty', 'BRICK', 'BRICK_CELLS', 'BRICK_SHIFT', 'brick_bytes', 'brick_keys',
           'brick_occupancy', 'bricks_of', 'CAPACITY', 'dense_crop', 'dense_max_box_points',
           'dense_max_cells', 'dense_max_points',
           'DIMS', 'dims3', 'forced', 'gather', 'get1', 'is_bricks', 'is_paged', 'ld', 'ld3',
           'ldc', 'NEXT', 'occ_at', 'occ_dims', 'occupied_cells', 'OVERFLOW', 'overflowed',
           'PAGE', 'PAGE_SHIFT', 'page_shifts', 'page_table_entries', 'paged_array',
           'paged_pages', 'pages_used', 'points_of', 'scatter', 'st', 'st3', 'stc']

# a lattice box of more cells than this keeps its occupancy as bricks: 8 bytes a brick of 4,096
# cells and 4,096 bytes a brick that holds an occupied cell, where a dense bitmap and its
# summed table take 5 bytes a cell; a grid of more points than this keeps its searches' arrays
# paged: below, one lazily mapped array a kind (36 bytes a point of address space) is the
# faster (scale.md)
DENSE_MAX_CELLS = 1 << 27
DENSE_MAX_POINTS = 1 << 27
_FORCED = threading.local()


def dense_max_cells() -> int:
    """Return the most cells a dense occupancy holds (0 inside :func:`forced`)."""
    return 0 if getattr(_FORCED, 'on', False) else DENSE_MAX_CELLS


def dense_max_points() -> int:
    """Return the most points of a grid whose searches' arrays are dense (0 if forced)."""
    return 0 if getattr(_FORCED, 'on', False) else DENSE_MAX_POINTS


def dense_max_box_points() -> int:
    """
    Return the most points of a graph's node box whose ``cell_node`` is dense.

    0 inside :func:`forced`, unless it keeps the boxes dense (``boxes=False``).
    """
    paged = getattr(_FORCED, 'on', False) and getattr(_FORCED, 'boxes', True)
    return 0 if paged else DENSE_MAX_POINTS


@contextlib.contextmanager
def forced(boxes=True):
    """
    Make every world this thread builds inside use bricks and paged arrays, whatever its size.

    For the warm-up (the compiled loops' versions for these kinds) and the tests (the same
    answers from both kinds); other threads are not affected.  ``boxes=False`` keeps a
    graph's node box dense (:func:`dense_max_box_points`), as on a large map whose route's
    box is small.
    """
    kept = getattr(_FORCED, 'on', False), getattr(_FORCED, 'boxes', True)
    _FORCED.on, _FORCED.boxes = True, boxes
    try:
        yield
    finally:
        _FORCED.on, _FORCED.boxes = kept
