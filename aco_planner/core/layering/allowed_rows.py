"""
The Allowed rows of the geodesic layering: which window moves of a corridor point are edges.

Allowed(P) holds the grid points Q of the corridor within the window of P (``window`` cells
along every axis) with phi(Q) < phi(P) and a collision-free segment P-Q.
:func:`window_rows_voxels` builds every row in one compiled pass, deciding each move from
the voxel cells it touches; :func:`window_pairs` lists the candidate pairs for a world
whose segments are checked in batches (:mod:`aco_planner.core.layering.geodesic` builds the graph).
"""

import functools

import numpy as np

from .. import blocks
from ..blocks import dims3, ld3, ldc, PAGE, page_shifts, paged_array, st3
from ..collision.cell_masks import cube_mask, move_masks, stencil_hits
from ..compiled import monotonic, njit
from ..search.kernels import cube_empty, flat_box, HALF_26, kept_masks
from ..search.state import sparse_zeros


@functools.lru_cache(maxsize=8)
def window_offsets(window: int) -> np.ndarray:
    """Return the cube of offsets within ``window`` cells along every axis, without 0 (kept)."""
    r = np.arange(-window, window + 1)
    offs = np.stack(np.meshgrid(r, r, r, indexing='ij'), -1).reshape(-1, 3)
    offs = offs[np.any(offs != 0, axis=1)]
    offs.flags.writeable = False                 # one array for every caller
    return offs


@functools.lru_cache(maxsize=8)
def offset_lengths(window: int) -> np.ndarray:
    """Return the length [cells] of every offset of :func:`window_offsets` (kept)."""
    out = np.linalg.norm(window_offsets(window), axis=1)
    out.flags.writeable = False
    return out


@functools.lru_cache(maxsize=8)
def as26_index(window: int) -> np.ndarray:
    """Return the grid-edge bit of every window offset (-1: not a grid edge), once a window."""
    return np.array([_index26(o) for o in window_offsets(window)], dtype=np.int64)


def node_box(nodes, shape, s_loc, g_loc):
    """
    Return the box of flat points ``nodes`` of ``shape``: the rows' grid.

    ``(coords, lo, box_shape, cell_node, start_node, goal_node)``: each node's grid index
    relative to ``lo``, the box's smallest index and shape, 1 + the node at every point of
    the box (0: none), and the nodes at local grid indices ``s_loc`` and ``g_loc`` (-1: none).
    ``cell_node`` is zero-filled (:func:`~aco_planner.core.search.state.sparse_zeros`): its
    memory follows the nodes, not the box (a long diagonal route's box is mostly empty); on a
    box of more than ``blocks.dense_max_box_points()`` points it is a paged array of that shape
    (:mod:`aco_planner.core.blocks`), a page for each brick that holds a node, so that its
    address space follows the nodes too.  Read it with ``ld3`` (or ``ldc`` on
    :func:`flat_view`).
    """
    shape = np.asarray(shape, dtype=np.int64)
    lo, hi = shape.copy(), np.zeros(3, dtype=np.int64)
    flat_box(nodes, shape, lo, hi)
    box_shape = hi - lo + 1
    coords = _box_coords(nodes, shape, lo)
    size = int(np.prod(box_shape))
    if size > blocks.dense_max_box_points():
        pages = len(np.unique(blocks.brick_keys(coords, box_shape, page_shifts(box_shape))))
        pool = sparse_zeros((pages + 1) * PAGE, np.int64).reshape(pages + 1, PAGE)
        cell_node = paged_array(size, np.int64, pool, tuple(int(x) for x in box_shape))
    else:
        cell_node = sparse_zeros(size, np.int64).reshape(tuple(box_shape))
    ends = _fill_box(coords, cell_node, np.asarray(s_loc) - lo, np.asarray(g_loc) - lo)
    return coords, lo, box_shape, cell_node, ends[0], ends[1]


def flat_view(cell_node):
    """Return ``cell_node`` (of :func:`node_box`) as the kernels read it by flat index."""
    return cell_node if blocks.is_paged(cell_node) else cell_node.reshape(-1)


@njit(cache=True)
def _box_coords(nodes, shape, lo):
    """Return each node's grid index in the box whose smallest index is ``lo``."""
    ny, nz = shape[1], shape[2]
    coords = np.empty((nodes.shape[0], 3), dtype=np.int64)
    for t in range(nodes.shape[0]):
        v = nodes[t]
        coords[t, 0] = v // (ny * nz) - lo[0]
        coords[t, 1] = (v // nz) % ny - lo[1]
        coords[t, 2] = v % nz - lo[2]
    return coords


@njit(cache=True)
def _fill_box(coords, cell_node, s_loc, g_loc):
    """Write ``cell_node`` of the nodes at ``coords``; return the nodes at the two ends."""
    nx, ny, nz = dims3(cell_node)
    for t in range(coords.shape[0]):
        st3(cell_node, coords[t, 0], coords[t, 1], coords[t, 2], t + 1)
    ends = np.full(2, -1, dtype=np.int64)
    for e in range(2):
        p = s_loc if e == 0 else g_loc
        if 0 <= p[0] < nx and 0 <= p[1] < ny and 0 <= p[2] < nz:
            ends[e] = ld3(cell_node, p[0], p[1], p[2]) - 1
    return ends


def kept_window_masks(ptr, cells, n_offs):
    """Return the masks of the window moves (stencil moves 27 + o) for the rows, kept."""
    return kept_masks('window', ptr, cells, n_offs, lambda: move_masks(
        ptr, cells, [(27 + o, (0, 0, 0)) for o in range(n_offs)]))


def _index26(off):
    """Return the bit of offset ``off`` in the grid-edge bits (-1: not a grid edge)."""
    if np.max(np.abs(off)) != 1:
        return -1
    for d, h in enumerate(HALF_26):
        if np.array_equal(off, h):
            return d
        if np.array_equal(off, -h):
            return d + 13
    return -1                                         # pragma: no cover


@njit(cache=True)
def _window_target(p, i, j, k, o, offs, local3, phi):
    """
    Return the corridor node at window offset o from node p at (i, j, k) if phi drops.

    ``local3`` holds 1 + the node of every region grid point, 0 outside the corridor.
    """
    nx, ny, nz = local3.shape
    a, b, c = i + offs[o, 0], j + offs[o, 1], k + offs[o, 2]
    if a < 0 or a >= nx or b < 0 or b >= ny or c < 0 or c >= nz:
        return -1
    q = local3[a, b, c] - 1
    if q < 0 or not phi[q] < phi[p] - 1e-12:
        return -1
    return q


@njit(cache=True)
def window_rows_voxels(coords, local3, local, phi, offs, as26, bits, vox, deadline,
                       grow_s_per_edge):
    """
    Allowed(P) of every node as compressed rows, each move checked by its voxel cells.

    ``coords`` index ``local3`` (1 + the node of every point of a box, 0 elsewhere; ``local``
    the same by flat index: :func:`flat_view`) and ``bits[p]`` is node p's grid edge bits;
    ``vox`` the voxel world's ``(occ, ptr, cells, boxes, base, m, sat, reach, masks)``
    (``base`` the cell of the box's first point).

    The same edges as :func:`window_pairs` followed by the collision check, in one pass
    (window move o is stencil move 27 + o; with ``reach`` >= 0, row o of ``masks`` against
    one occupancy mask of the cube around the node's cell): returns (indptr, indices,
    offset index, finished), indices and offsets as int32 (fewer than 2^31 nodes);
    unfinished (and no rows) when the clock passed ``deadline`` (looked at every 64 nodes),
    or before the rows' arrays grow when that would end past it (``grow_s_per_edge`` [s] for
    each edge so far).  A node at least a window from the region's faces reads its targets
    at fixed flat distances, without bounds checks.
    """
    occ, ptr, cells, boxes, base, m, sat, reach, masks = vox
    nx, ny, nz = dims3(local3)
    n_nodes = coords.shape[0]
    n_offs = offs.shape[0]
    delta = np.empty(n_offs, dtype=np.int64)
    span = 0
    for o in range(n_offs):
        delta[o] = (offs[o, 0] * ny + offs[o, 1]) * nz + offs[o, 2]
        span = max(span, abs(offs[o, 0]), abs(offs[o, 1]), abs(offs[o, 2]))
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    cap = max(16, 8 * n_nodes)
    # 32-bit rows (nodes and offsets are far fewer than 2^31): half the memory of the rows
    # while they grow, when a long plan's build holds the most
    indices = np.empty(cap, dtype=np.int32)
    offidx = np.empty(cap, dtype=np.int32)
    words = masks.shape[1]
    cube = np.zeros(max(words, 1), dtype=np.int64)
    at = 0
    for p in range(n_nodes):
        if (p & 63) == 63 and deadline < np.inf and monotonic() > deadline:
            return indptr, indices[:0].copy(), offidx[:0].copy(), False
        i, j, k = coords[p, 0], coords[p, 1], coords[p, 2]
        flat = (i * ny + j) * nz + k
        inner = (span <= i < nx - span and span <= j < ny - span and span <= k < nz - span)
        below = phi[p] - 1e-12
        bp = bits[p]
        have_cube = False
        empty = False
        for o in range(n_offs):
            a, b, c = i + offs[o, 0], j + offs[o, 1], k + offs[o, 2]
            if inner:
                q = ldc(local, flat + delta[o], a, b, c) - 1
            else:
                if a < 0 or a >= nx or b < 0 or b >= ny or c < 0 or c >= nz:
                    continue
                q = ld3(local3, a, b, c) - 1
            if q < 0 or not phi[q] < below:
                continue
            if as26[o] >= 0:
                if not (bp >> as26[o]) & 1:
                    continue
            elif reach >= 0:
                if not have_cube:
                    ci, cj, ck = base[0] + m * i, base[1] + m * j, base[2] + m * k
                    empty = cube_empty(occ, sat, ci, cj, ck, reach)
                    if not empty:
                        cube_mask(ci, cj, ck, reach, occ, cube)
                    have_cube = True
                hit = False
                for w in range(0 if empty else words):   # (empty: no occupied cell near)
                    if cube[w] & masks[o, w]:
                        hit = True
                        break
                if hit:
                    continue
            elif stencil_hits(i, j, k, 27 + o, ptr, cells, boxes, base, m, sat, occ):
                continue
            if at == indices.shape[0]:
                # (a copy of every row so far, and as many new pages)
                if deadline < np.inf and monotonic() + grow_s_per_edge * at > deadline:
                    return indptr, indices[:0].copy(), offidx[:0].copy(), False
                indices = np.concatenate((indices, np.empty(at, dtype=np.int32)))
                offidx = np.concatenate((offidx, np.empty(at, dtype=np.int32)))
            indices[at] = q
            offidx[at] = o
            at += 1
        indptr[p + 1] = at
    return indptr, indices[:at], offidx[:at], True       # (views: no copy of a big graph)


@njit(cache=True)
def window_pairs(coords, local3, phi, offs, as26, bits, strides):
    """
    Return the candidate edges P -> P + off of the window with phi strictly decreasing.

    Grid edges (``as26 >= 0``) are decided by ``bits`` already: (known_src, known_dst,
    known_off); the others still need a collision check: (todo_src, todo_dst, todo_off).
    Node indices, not flat; ``*_off`` the index of the offset in ``offs``.
    """
    nx, ny, nz = local3.shape
    n_known = 0
    n_todo = 0
    for pass_ in range(2):
        if pass_ == 1:
            known_src = np.empty(n_known, dtype=np.int64)
            known_dst = np.empty(n_known, dtype=np.int64)
            known_off = np.empty(n_known, dtype=np.int64)
            todo_src = np.empty(n_todo, dtype=np.int64)
            todo_dst = np.empty(n_todo, dtype=np.int64)
            todo_off = np.empty(n_todo, dtype=np.int64)
        ak = 0
        at = 0
        for p in range(coords.shape[0]):
            i, j, k = coords[p, 0], coords[p, 1], coords[p, 2]
            flat = i * strides[0] + j * strides[1] + k * strides[2]
            for o in range(offs.shape[0]):
                q = _window_target(p, i, j, k, o, offs, local3, phi)
                if q < 0:
                    continue
                if as26[o] >= 0:
                    if (bits[flat] >> as26[o]) & 1:
                        if pass_ == 1:
                            known_src[ak] = p
                            known_dst[ak] = q
                            known_off[ak] = o
                        ak += 1
                else:
                    if pass_ == 1:
                        todo_src[at] = p
                        todo_dst[at] = q
                        todo_off[at] = o
                    at += 1
        n_known = ak
        n_todo = at
    return known_src, known_dst, known_off, todo_src, todo_dst, todo_off
