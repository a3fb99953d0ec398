"""
Voxel map files as world sources: the MovingAI 3D benchmark's ``.3dmap`` and OctoMap trees.

``MAP.3dmap`` (Brewer and Sturtevant, "Benchmarks for Pathfinding in 3D Voxel Space", SoCS
2018): a header line ``voxel X Y Z`` (the dimensions), then one occupied voxel per line as
three integers ``x y z`` with 0 <= x < X, ...  In world terms voxel (x, y, z) is a unit cube
centred at (x, y, z) m, the bounds are [0, X - 1] x [0, Y - 1] x [0, Z - 1] and the
resolution is 1, so grid points lie on the voxel centres.

The parser is strict, as the movingai crate's ``parse_map`` is: a bad header, a short or
long line, a coordinate that is not an integer or lies outside the dimensions is a
:class:`~aco_planner.core.world.spec.WorldError` naming the file and the line.

``MAP.3dmap.3dscen``: ``version 1``, the map's file name, then one scenario per line,
``sx sy sz gx gy gz optimal_length heuristic_ratio`` (:func:`load_3dscen`).

OctoMap ``.bt`` (binary) and ``.ot`` files are read with ``octomap-python``
(:func:`load_octomap`): the occupied leaves become voxels of the tree's resolution (a pruned
leaf of 2^k cells becomes its 2^k x 2^k x 2^k cells, the same volume, so that all voxels lie
on one lattice); unknown space is free unless ``unknown_is_occupied``.

Clouds of occupied points become cells (:func:`occupied_cells`); :func:`changed_cells` gives
the cells in one of two voxel worlds and not the other (what a world update changed).
"""

from array import array
from dataclasses import dataclass
from pathlib import Path
from typing import List
import warnings

import numpy as np

from .reading import check_regular, MAX_FILE_BYTES, read_regular
from .spec import Voxels, WorldError, WorldSpec


def _read_lines(path: Path, what: str) -> List[str]:
    try:
        return read_regular(path, MAX_FILE_BYTES, f'{what} file').decode('ascii').splitlines()
    except UnicodeDecodeError:
        raise WorldError(f'{path}: not a {what} file (not ASCII text)') from None


_INT_BYTES = b' \t\r\n0123456789+-'                 # what lines of integers hold


def _read_ascii(path: Path, what: str, max_bytes: int = MAX_FILE_BYTES) -> bytes:
    data = read_regular(path, max_bytes, f'{what} file')
    if data and np.frombuffer(data, dtype=np.uint8).max() > 127:
        raise WorldError(f'{path}: not a {what} file (not ASCII text)')
    return data


def _voxel_rows(body: bytes, dims):
    """
    Return the voxel rows (N, 3) of a .3dmap's body, or None when any line is not 3 integers.

    One vectorised parse of the whole body (numpy's text reader, C speed: a few million
    lines in seconds, in about 60 bytes a line at most), accepted only when it read exactly
    three integers for every line that is not blank and every voxel lies inside the
    dimensions.
    """
    b = np.frombuffer(body, dtype=np.uint8)
    blank = (b == 32) | (b == 9) | (b == 13) | (b == 10)
    starts = np.flatnonzero(~blank & np.concatenate(([True], blank[:-1])))   # tokens
    del blank
    line_of = np.searchsorted(np.flatnonzero(b == 10), starts)     # each token's line
    del starts
    per_line = np.bincount(line_of)
    del line_of
    filled = int(np.count_nonzero(per_line))
    if np.any((per_line != 0) & (per_line != 3)):
        return None                     # a line of another count: the slow path names it
    if filled == 0:
        return np.zeros((0, 3), dtype=np.int64)
    if body.translate(None, _INT_BYTES):
        return None         # (anything but digits, signs and whitespace: not plain integers)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')     # (a partial parse warns: the counts decide)
        try:
            values = np.fromstring(body, dtype=np.int64, sep=' ')
        except ValueError:
            return None
    if values.size != 3 * filled:
        return None
    rows = values.reshape(-1, 3)
    if np.any((rows < 0) | (rows >= dims)):
        return None
    return rows


def _ints(path, number, words, count, what):
    if len(words) != count:
        raise WorldError(f'{path}:{number}: expected {count} integers ({what}), '
                         f'got {len(words)} field(s)')
    try:
        return [int(w) for w in words]
    except ValueError:
        raise WorldError(f'{path}:{number}: expected {count} integers ({what}), '
                         'got a field that is not an integer') from None


def load_3dmap(path, *, robot_radius: float = 0.0, frame_id: str = 'map',
               max_bytes: int = MAX_FILE_BYTES) -> WorldSpec:
    r"""
    Read a MovingAI ``.3dmap`` into a world of unit voxels.

    Examples
    --------
    >>> import tempfile, os
    >>> f = os.path.join(tempfile.mkdtemp(), 'tiny.3dmap')
    >>> _ = open(f, 'w').write('voxel 3 2 2\n1 0 0\n1 1 1\n')
    >>> w = load_3dmap(f)
    >>> w.bounds_max, w.obstacles[0].centers.tolist()
    ((2.0, 1.0, 1.0), [[1.0, 0.0, 0.0], [1.0, 1.0, 1.0]])

    """
    path = Path(path)
    data = _read_ascii(path, '.3dmap', max_bytes)
    first, _, body_bytes = data.partition(b'\n')
    first = first.decode('ascii')
    if not data.strip():
        raise WorldError(f'{path}:1: empty file, expected the header "voxel X Y Z"')
    head = first.split()
    if not head or head[0] != 'voxel':
        raise WorldError(f'{path}:1: expected the header "voxel X Y Z"')
    dims = np.array(_ints(path, 1, head[1:], 3, 'the dimensions X Y Z'))
    if np.any(dims < 1):
        raise WorldError(f'{path}:1: the dimensions must be >= 1')
    rows = _voxel_rows(body_bytes, dims)
    if rows is None:   # the slow path names the line of what the fast one could not read
        lines = body_bytes.decode('ascii').splitlines()
        body = [(n, line.split()) for n, line in enumerate(lines, start=2)]
        body = [(n, w) for n, w in body if w]
        rows = np.empty((len(body), 3), dtype=np.int64)
        for i, (n, w) in enumerate(body):
            rows[i] = _ints(path, n, w, 3, 'a voxel x y z')
            if np.any((rows[i] < 0) | (rows[i] >= dims)):
                raise WorldError(f'{path}:{n}: the voxel lies outside the dimensions of '
                                 'line 1') from None
    obstacles = (Voxels(centers=rows.astype(float), size=1.0),) if len(rows) else ()
    return WorldSpec(bounds_min=(0.0, 0.0, 0.0),
                     bounds_max=tuple(float(d - 1) for d in dims), resolution=1.0,
                     robot_radius=float(robot_radius), frame_id=frame_id,
                     obstacles=obstacles, source=str(path))


@dataclass(frozen=True)
class Scenario:
    """One MovingAI scenario: start and goal voxels, published optimal length [m]."""

    line: int
    start: tuple
    goal: tuple
    optimal_length: float
    heuristic_ratio: float


def load_3dscen(path) -> List[Scenario]:
    """Read a MovingAI ``.3dscen`` scenario file; errors name the file and the line."""
    path = Path(path)
    lines = _read_lines(path, '.3dscen')
    if not lines or lines[0].split() != ['version', '1']:
        raise WorldError(f'{path}:1: expected "version 1"')
    if len(lines) < 2 or not lines[1].strip():
        raise WorldError(f'{path}:2: expected the map file name')
    out = []
    for n, line in enumerate(lines[2:], start=3):
        w = line.split()
        if not w:
            continue
        if len(w) != 8:
            raise WorldError(f'{path}:{n}: expected 8 fields (sx sy sz gx gy gz length ratio), '
                             f'got {len(w)}')
        ints = _ints(path, n, w[:6], 6, 'start and goal voxels')
        try:
            length, ratio = float(w[6]), float(w[7])
        except ValueError:
            raise WorldError(f'{path}:{n}: the optimal length and the ratio must be '
                             'numbers') from None
        if not (np.isfinite(length) and length >= 0):
            raise WorldError(f'{path}:{n}: the optimal length must be a number >= 0')
        out.append(Scenario(line=n, start=tuple(float(v) for v in ints[:3]),
                            goal=tuple(float(v) for v in ints[3:]), optimal_length=length,
                            heuristic_ratio=ratio))
    return out


def save_3dmap(spec: WorldSpec, path) -> None:
    """Write a world of unit voxels at integer centres, bounds from 0, as a ``.3dmap``."""
    if any(b != 0.0 for b in spec.bounds_min) or spec.resolution != 1.0:
        raise ValueError('a .3dmap world has bounds from 0 and resolution 1')
    cells = [o for o in spec.obstacles if isinstance(o, Voxels)]
    if len(cells) != len(spec.obstacles) or any(o.size != 1.0 for o in cells):
        raise ValueError('a .3dmap world holds unit voxels only')
    dims = [int(round(b)) + 1 for b in spec.bounds_max]
    centers = (np.vstack([o.centers for o in cells]) if cells else np.zeros((0, 3)))
    with open(path, 'w', encoding='ascii') as f:
        f.write('voxel {} {} {}\n'.format(*dims))
        for c in np.rint(centers).astype(np.int64):
            f.write(f'{c[0]} {c[1]} {c[2]}\n')


def load_octomap(path, *, unknown_is_occupied: bool = False, frame_id: str = 'map',
                 max_cells: int = 200_000_000, max_bytes=None) -> WorldSpec:
    """
    Read an OctoMap ``.bt`` or ``.ot`` file into a world of voxels of the tree's resolution.

    The bounds are the tree's metric bounding box and the resolution the tree's; the caller
    overrides them (:func:`~aco_planner.core.world.spec.with_overrides`), as the command line's
    ``--resolution`` / ``--robot-radius`` / ``--bounds-*`` and the node's parameters do.  A
    truncated or foreign file is a WorldError naming the file.
    """
    path = Path(path)
    try:
        import octomap
    except ImportError as exc:                   # pragma: no cover - pinned in requirements
        raise WorldError(f'{path}: reading OctoMap files needs octomap-python') from exc
    check_regular(path, MAX_FILE_BYTES if max_bytes is None else max_bytes, 'OctoMap file')
    name = str(path).encode()
    if path.suffix.lower() == '.bt':
        tree = octomap.OcTree(0.1)
        if not tree.readBinary(name):
            raise WorldError(f'{path}: not a complete OctoMap binary tree (.bt): truncated or '
                             f'another format')
    else:
        try:
            tree = octomap.OcTree.read(name)
        except (OSError, ValueError, TypeError) as exc:
            raise WorldError(f'{path}: not an OctoMap tree (.ot): {type(exc).__name__}') from None
    e = float(tree.getResolution())
    if tree.size() == 0:
        raise WorldError(f'{path}: the OctoMap tree is empty')
    lo = np.asarray(tree.getMetricMin(), dtype=float)
    hi = np.asarray(tree.getMetricMax(), dtype=float)
    # the leaves into flat arrays (33 bytes a leaf: a tree of millions of leaves, no list of
    # objects)
    coords, sizes, occupied_leaf = array('d'), array('d'), array('b')
    for leaf in tree.begin_leafs():
        occupied = tree.isNodeOccupied(leaf)
        if occupied or unknown_is_occupied:           # (free leaves: only to mark unknown)
            coords.extend(leaf.getCoordinate().tolist())
            sizes.append(leaf.getSize())
            occupied_leaf.append(occupied)
    coords = np.frombuffer(coords, dtype=float).reshape(-1, 3)
    sizes = np.frombuffer(sizes, dtype=float)
    occupied_leaf = np.frombuffer(occupied_leaf, dtype=np.int8).astype(bool)
    occ_c, occ_s = coords[occupied_leaf], sizes[occupied_leaf]
    free_c, free_s = coords[~occupied_leaf], sizes[~occupied_leaf]
    occupied = leaf_cells(occ_c, occ_s, lo, e)            # grid indices of the cells
    if unknown_is_occupied:
        # every cell of the bounding box that the tree does not know as free is occupied
        n = np.maximum(np.round((hi - lo) / e).astype(np.int64), 1)
        if int(np.prod(n)) > max_cells:
            raise WorldError(f'{path}: {int(np.prod(n))} cells in the bounding box, more than '
                             f'{max_cells}, to mark unknown space occupied')
        known_free = np.zeros(tuple(n), dtype=bool)
        f = leaf_cells(free_c, free_s, lo, e)
        f = f[np.all((f >= 0) & (f < n), axis=1)]
        known_free[tuple(f.T)] = True
        occupied = np.argwhere(~known_free)
    occupied = lo + e * (occupied + 0.5)                   # cell centres, on the lattice
    obstacles = (Voxels(centers=occupied, size=e),) if len(occupied) else ()
    return WorldSpec(bounds_min=tuple(float(v) for v in lo),
                     bounds_max=tuple(float(v) for v in hi), resolution=e,
                     robot_radius=0.0, frame_id=frame_id, obstacles=obstacles,
                     source=str(path))


def leaf_cells(centres, sizes, lo, e):
    """
    Return the cell indices (N, 3) that cubes of the given centres and edges cover.

    The cells have edge ``e`` and lie at ``lo + (i + 1/2) e``; each cube's edge is a whole
    multiple m of ``e`` (an OctoMap leaf: m = 2^k) and it covers its m^3 cells.

    >>> leaf_cells([[1.0, 1.0, 1.0]], [2.0], [0.0, 0.0, 0.0], 1.0).tolist()[:3]
    [[0, 0, 0], [0, 0, 1], [0, 1, 0]]
    """
    c = np.asarray(centres, dtype=float).reshape(-1, 3)
    if len(c) == 0:
        return np.zeros((0, 3), dtype=np.int64)
    k = np.maximum(np.round(np.asarray(sizes, dtype=float) / e).astype(np.int64), 1)
    k = np.broadcast_to(k, (len(c),))
    out = []
    for m in np.unique(k):
        sel = c[k == m]
        first = np.round((sel - lo) / e - 0.5 * m).astype(np.int64)   # the leaf's lowest cell
        offs = np.indices((m, m, m)).reshape(3, -1).T
        out.append((first[:, None, :] + offs[None, :, :]).reshape(-1, 3))
    return np.concatenate(out)


CELL_LAYOUTS = ('auto', 'uniform', 'octree')       # the node's cloud_cells


def occupied_cells(points, cell: float, layout: str = 'auto', max_cells: int = 10_000_000):
    """
    Read occupied-cell centres [m] as cells of edge ``cell`` [m]; return (centres, pruned).

    ``uniform``: each point is one cell.  ``octree``: the points are the centres of an
    OctoMap's occupied leaves, as octomap_server publishes them
    (``octomap_point_cloud_centers``): the tree's lattice is anchored at the frame's origin,
    so a leaf of the finest level is centred at (i + 1/2) ``cell`` and a pruned leaf of
    2^k x 2^k x 2^k cells (k >= 1) at (m + 1/2) 2^k ``cell``, an integer multiple
    n = 2^(k-1) (2m + 1) of the cell along each axis; such a leaf becomes all its cells, the
    volume it stands for (read as one cell, the rest of its block would be free).  ``auto``:
    ``octree`` when every point is such a centre and pruned leaves are among the leaves of
    the finest level, else ``uniform`` (a cloud of points on integer multiples of the cell
    only, as voxel maps with centres at integer coordinates give, stays uniform).
    ``pruned`` is the number of pruned leaves expanded.  A point that is no leaf centre under
    ``octree``, or more than ``max_cells`` cells, is a ValueError.

    >>> pts = [[0.5, 0.5, 0.5], [3.0, 3.0, 3.0]]       # a cell, and a pruned leaf of 8 cells
    >>> cells, pruned = occupied_cells(pts, 1.0)
    >>> len(cells), pruned
    (9, 1)
    """
    if layout not in CELL_LAYOUTS:
        raise ValueError(f'layout must be one of {CELL_LAYOUTS}, got {layout!r}')
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if layout == 'uniform' or len(pts) == 0:
        return pts, 0
    q = pts / cell
    half = np.all(np.abs(q - np.floor(q) - 0.5) < 0.01, axis=1)
    if half.all():                                   # leaves of the finest level only
        return pts, 0
    n = np.round(q)
    # an OctoMap has 2^16 cells along each axis, centred on the origin: beyond, no leaf
    whole = np.all((np.abs(q - n) < 0.01) & (np.abs(q) < 2.0 ** 20), axis=1)
    n[~whole] = 0
    # a pruned leaf: along each axis n = 2^(k-1) (2m + 1), the same k on the three axes
    ni = np.abs(n.astype(np.int64))
    low = ni & -ni                                   # 2^(k-1); 0 where n is 0
    coarse = whole & np.all(low > 0, axis=1) & (low[:, 0] == low[:, 1]) & (low[:, 0] == low[:, 2])
    bad = ~(half | coarse)
    if layout == 'auto' and (bad.any() or not half.any() or not coarse.any()):
        return pts, 0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f'{int(bad.sum())} of {len(pts)} points are not centres of OctoMap '
                         f'leaves of cell {cell} m (the first: {pts[i].tolist()})')
    side = 2 * low[coarse, 0]
    total = int(half.sum()) + int(np.sum(side.astype(np.int64) ** 3))
    if total > max_cells:
        raise ValueError(f'the pruned leaves expand to {total} cells, more than {max_cells}')
    leaves = np.concatenate([pts[half], pts[coarse]])
    sizes = np.concatenate([np.ones(int(half.sum())), side]) * cell
    return (leaf_cells(leaves, sizes, np.zeros(3), cell) + 0.5) * cell, int(coarse.sum())


def save_octomap(centers, size: float, path, free=None) -> None:
    """Write occupied (and optionally free) cell centres [m] as an OctoMap ``.bt`` file."""
    import octomap
    tree = octomap.OcTree(float(size))
    if free is not None and len(free):
        tree.updateNodes(np.asarray(free, dtype=float).reshape(-1, 3), False)
    tree.updateNodes(np.asarray(centers, dtype=float).reshape(-1, 3), True)
    tree.updateInnerOccupancy()
    if not tree.writeBinary(str(path).encode()):
        raise OSError(f'{path}: the OctoMap file was not written')


def changed_cells(before, after):
    """Return the centres of the cells in one of two voxel worlds but not both, or None."""
    if not before or not after or len(before) != 1 or len(after) != 1:
        return None
    a, b = before[0], after[0]
    if not (isinstance(a, Voxels) and isinstance(b, Voxels)):
        return None                                # boxes (a grid's runs): no cell lattice
    if a.size != b.size or not len(a.centers) or not len(b.centers):
        return None
    size = a.size
    # the lattice of the first world (centres at phase + k size: an OctoMap's are half-offset)
    phase = a.centers[0] - size * np.round(a.centers[0] / size)
    ka, kb = lattice_keys(a.centers, phase, size), lattice_keys(b.centers, phase, size)
    if ka is None or kb is None:
        return None
    # each cell as one integer (its index in the box of both worlds): a sort, not a row compare
    lo = np.minimum(ka.min(axis=0), kb.min(axis=0))
    dims = np.maximum(ka.max(axis=0), kb.max(axis=0)) - lo + 1
    if float(np.prod(dims.astype(float))) >= 2.0 ** 62:
        return None
    ia = np.ravel_multi_index(tuple((ka - lo).T), tuple(dims))
    ib = np.ravel_multi_index(tuple((kb - lo).T), tuple(dims))
    total = int(np.prod(dims))
    if total <= 64 * (len(ia) + len(ib)) + 1_000_000:      # a bitmap of the box: no sort
        marks = np.zeros(total, dtype=np.uint8)
        marks[ia] = 1
        marks[ib] |= 2
        diff = np.flatnonzero((marks == 1) | (marks == 2))
    else:
        diff = np.setxor1d(ia, ib)
    k = np.stack(np.unravel_index(diff, tuple(dims)), axis=1) + lo
    return k * size + phase


def lattice_keys(centers, phase, size):
    """Return the lattice indices of cell centres at phase + k size, or None if off it."""
    q = (np.asarray(centers, dtype=float) - phase) / size
    k = np.rint(q)
    if np.max(np.abs(q - k)) > 1e-3:
        return None
    return k.astype(np.int64)
