"""
A grid move's voxel cells, tested against the occupancy bitmap.

:meth:`~aco_planner.core.collision.voxelgrid.VoxelGrid.stencils` lists the cells each grid
move touches relative to its start's cell; :func:`stencil_hits` tests one move from one grid point
against the bitmap, and :func:`move_masks`, :func:`cube_mask` and :func:`mask_hits` test many
moves of one point at once: each move's cells as bits of the cube of cells around the point,
the cube's occupied cells read once.
"""

import numpy as np

from .voxelgrid import SAT_FROM_CELLS
from ..blocks import box_empty, occ_at, occ_dims
from ..compiled import njit

MASK_REACH = 2       # move_masks: the widest neighbourhood (cells each way) read as one mask


@njit(cache=True)
def stencil_hits(i, j, k, move, ptr, cells, boxes, base, m, sat, occ):
    """Whether grid move ``move`` from grid index (i, j, k) touches an occupied cell."""
    nx, ny, nz = occ_dims(occ)
    ci, cj, ck = base[0] + m * i, base[1] + m * j, base[2] + m * k
    if ptr[move + 1] - ptr[move] > SAT_FROM_CELLS:
        # no occupied cell in the move's box (summed-volume table, or the bricks' on a
        # brick occupancy): free, without the cells; worth its eight scattered reads only
        # for a move of many cells
        a0 = min(max(ci + boxes[move, 0], 0), nx)
        a1 = min(max(cj + boxes[move, 1], 0), ny)
        a2 = min(max(ck + boxes[move, 2], 0), nz)
        b0 = min(max(ci + boxes[move, 3] + 1, 0), nx)
        b1 = min(max(cj + boxes[move, 4] + 1, 0), ny)
        b2 = min(max(ck + boxes[move, 5] + 1, 0), nz)
        if b0 <= a0 or b1 <= a1 or b2 <= a2:
            return False
        if box_empty(occ, sat, a0, a1, a2, b0, b1, b2):
            return False
    for t in range(ptr[move], ptr[move + 1]):
        a, b, c = ci + cells[t, 0], cj + cells[t, 1], ck + cells[t, 2]
        if 0 <= a < nx and 0 <= b < ny and 0 <= c < nz and occ_at(occ, a, b, c):
            return True
    return False


def move_masks(ptr, cells, rows):
    """
    Return ``(reach, masks)``: each move's cells as bits of a cube of cells around its start.

    ``rows`` lists ``(move, shift)``: the cells of stencil move ``move`` (``cells`` between
    ``ptr``), moved by ``shift`` cells.  ``reach`` is the half side R of the smallest cube
    [-R, R]^3 that holds them all; bit ``((a + R) * S + b + R) * S + c + R`` (S = 2R + 1) of
    ``masks[row]`` (int64 words) stands for the cell (a, b, c).  A move touches an occupied
    cell iff its mask meets the occupancy mask of the same cube (:func:`cube_mask`), which
    reads each cell once for all the moves of a point.  ``reach`` is -1 (and ``masks``
    empty) when the cube would be wider than ``MASK_REACH`` cells each way.
    """
    rel = [np.asarray(cells[ptr[mv]:ptr[mv + 1]], dtype=np.int64) + np.asarray(sh, np.int64)
           for mv, sh in rows]
    reach = max((int(np.abs(r).max()) for r in rel if len(r)), default=0)
    if reach > MASK_REACH:
        return -1, np.zeros((0, 1), dtype=np.int64)
    side = 2 * reach + 1
    words = (side ** 3 + 63) // 64
    masks = np.zeros((len(rows), words), dtype=np.uint64)
    for row, r in enumerate(rel):
        for a, b, c in r:
            bit = int(((a + reach) * side + b + reach) * side + c + reach)
            masks[row, bit >> 6] |= np.uint64(1) << np.uint64(bit & 63)
    return reach, masks.view(np.int64)


@njit(cache=True)
def cube_mask(ci, cj, ck, reach, occ, out):
    """Write the occupied cells of the cube [-reach, reach]^3 around (ci, cj, ck) as bits."""
    nx, ny, nz = occ_dims(occ)
    out[:] = 0
    bit = 0
    for a in range(ci - reach, ci + reach + 1):
        for b in range(cj - reach, cj + reach + 1):
            for c in range(ck - reach, ck + reach + 1):
                if 0 <= a < nx and 0 <= b < ny and 0 <= c < nz and occ_at(occ, a, b, c):
                    out[bit >> 6] |= np.int64(1) << (bit & 63)
                bit += 1


@njit(cache=True)
def mask_hits(cube, masks, row):
    """Whether the move of ``masks[row]`` meets an occupied cell of ``cube``."""
    for w in range(cube.shape[0]):
        if cube[w] & masks[row, w]:
            return True
    return False
