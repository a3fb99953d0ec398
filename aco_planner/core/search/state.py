"""
The grid searches' state between compiled calls, and the arrays that plans on a world share.

:class:`Search` holds one search of :func:`~aco_planner.core.search.kernels._search_resume` (its
per-point distances and states, its heap, the points it settled) so that it can pause and go
on; :class:`SearchMemory` keeps a voxel world's per-point arrays (its collision decisions and
the searches' arrays) from one plan to the next.  Every per-point array starts as zeros
(:func:`sparse_zeros`), so that its memory follows the points touched.
"""

import mmap
import threading
from typing import NamedTuple

import numpy as np

from .kernels import (EDGE_WORD, NO_BOUND, NO_MEET, NO_STATE, NO_TUBE, OPEN, rekey_heap,
                      search_resume, SETTLED, UNSEEN)
from .. import blocks
from ..blocks import gather, ld, PAGE, page_table_entries, paged_array, paged_pages, scatter
from ..compiled import njit
from ..objective import Costs


class SearchWorld(NamedTuple):
    """
    A region's collision arrays as the grid searches read them (:func:`search_resume`).

    ``free3`` the points' state (UNDECIDED, FREE, BLOCKED) in the region's shape; ``checked``
    and ``bits`` the grid edges decided and those free (bit d: along ``OFFSETS_26[d]``); on a
    world of one voxel bitmap, ``occ`` the bitmap and ``ptr``, ``cells``, ``boxes``, ``base``,
    ``m``, ``sat`` the moves' stencils (:meth:`VoxelGrid.stencils`), ``reach`` and ``masks``
    the search's kept masks, so that the searches decide what they reach; elsewhere
    placeholders (every point and edge decided before).  ``costs``: the objective on the
    region's points (:class:`~aco_planner.core.objective.Costs`), the edges' costs.
    """

    free3: np.ndarray
    checked: np.ndarray
    bits: np.ndarray
    occ: np.ndarray
    ptr: np.ndarray
    cells: np.ndarray
    boxes: np.ndarray
    base: np.ndarray
    m: int
    sat: np.ndarray
    reach: int
    masks: np.ndarray
    costs: Costs                # the objective on the region's points


def sparse_zeros(n, dtype=np.float64, resident=False) -> np.ndarray:
    """
    Return a zero-filled array of ``n`` elements whose memory follows the pages written.

    An anonymous mapping, zero until written, with transparent huge pages off
    (``MADV_NOHUGEPAGE``): numpy asks the kernel for huge pages on large arrays, and a
    search that touches a thin band of a whole map's per-point arrays then makes 2 MiB
    resident (and zeroes it) for every 4 KiB it writes.  Where the platform has no such
    advice, a plain ``np.zeros`` (equally lazy, with whatever pages the kernel picks).
    ``resident``: every page mapped and zeroed now, in one call (``MAP_POPULATE``), so that
    no later write takes a page fault; a plain ``np.zeros`` where the flag is missing.
    """
    return sparse_arrays(n, (dtype,), resident)[0]


def sparse_arrays(n, dtypes, resident=False) -> list:
    """
    Return one :func:`sparse_zeros` array of ``n`` elements per dtype, in one mapping.

    Each array begins on a page of its own.  Their memory goes back to the system in one
    ``munmap`` when the last of them is dropped, which CPython does without holding the GIL:
    a thread that drops them does not wait for the main thread's compiled loops (which hold
    it) between one array and the next.
    """
    dtypes = [np.dtype(d) for d in dtypes]
    sizes = [int(n) * d.itemsize for d in dtypes]
    offsets = np.concatenate(([0], np.cumsum([-(-z // mmap.PAGESIZE) * mmap.PAGESIZE
                                              for z in sizes]))).astype(int)
    flag = getattr(mmap, 'MAP_POPULATE' if resident else 'MADV_NOHUGEPAGE', None)
    if offsets[-1] == 0 or flag is None:
        return [np.zeros(n, dtype=d) for d in dtypes]
    if resident:
        buf = mmap.mmap(-1, int(offsets[-1]),
                        flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS | flag)
    else:
        buf = mmap.mmap(-1, int(offsets[-1]))
        buf.madvise(flag)
    return [np.frombuffer(buf, dtype=d, count=int(n), offset=int(o))
            for d, o in zip(dtypes, offsets)]


class Search:
    """
    The state of one search over the flat points of a region (zero-filled arrays).

    ``dist[v]`` holds for ``state[v]`` != UNSEEN (final when SETTLED); ``order[:count]`` the
    settled points in the order settled; the heap of keys, distances and points, its
    ``size``.  Memory follows the points reached: the arrays are zeros until written.
    """

    def __init__(self, n, source, arrays=None, none=(NO_BOUND, NO_STATE)):
        # ``arrays``: (dist, state) of n points, zero, to use (a SearchMemory's, dense or
        # paged); reset() clears what the search wrote; ``none``: the (dist, state) that
        # stand for no other search, of the same kind
        self.dist, self.state = arrays if arrays is not None else (
            sparse_zeros(n), sparse_zeros(n, np.uint8))
        self.none = none
        self.source = source
        self._seed()

    def _seed(self):
        scatter(self.state, self.source, OPEN)
        self.heap_k = np.zeros(64)
        self.heap_d = np.zeros(64)
        self.heap_v = np.zeros(64, dtype=np.int64)
        self.heap_v[0] = self.source
        self.size = 1
        self.order = np.zeros(1024, dtype=np.int64)
        self.count = 0

    def restart(self):
        """Forget everything searched (:meth:`reset`) and start again from the source."""
        self.reset()
        self._seed()

    def settled(self) -> np.ndarray:
        """Return the settled points, in the order settled."""
        return self.order[:self.count]

    def reset(self):
        """Zero what the search wrote in ``dist`` and ``state`` (its settled and open points)."""
        for touched in (self.order[:self.count], self.heap_v[:self.size]):
            scatter(self.state, touched, UNSEEN)
            scatter(self.dist, touched, 0.0)

    def at(self, v) -> float:
        """Return the distance written for point ``v``."""
        return float(gather(self.dist, np.array([v]))[0])

    def dists(self, idx) -> np.ndarray:
        """Return the distances written for the points ``idx``."""
        return gather(self.dist, idx)

    def rekey(self, h, bound):
        """
        Make the open points the front of a Dijkstra pruned by ``h`` and ``bound``.

        The keys become the distances, and only the open points w that ``h`` (another
        :class:`Search`) settled with d(w) + h(w) <= ``bound`` keep a finite key: what
        :meth:`resume` with ``towards`` < 0 and that ``h`` would have kept (the others stay
        in the heap, past any bound, so that :meth:`reset` finds them).  The settled points
        keep their exact distances, so the search resumed so settles every point of the
        routes of at most ``bound`` that it had not settled yet (any consistent key order
        from a settled set and its front gives exact distances).
        """
        self.heap_k, self.heap_d, self.heap_v, self.size = rekey_heap(
            self.heap_k, self.heap_d, self.heap_v, self.size, self.dist, self.state, h.dist,
            h.state, bound)

    def resume(self, world, res, pause_at, towards, bound, deadline, limit, h=None,
               budget=-1, race=None, weight=1.0, tube=NO_TUBE) -> int:
        """
        Run :func:`search_resume` on ``world`` (the region's collision arrays) from here.

        ``h``: another :class:`Search` whose settled distances prune this one; ``budget`` >= 0:
        return ``SEARCH_SLICED`` after settling that many more points; ``race``: ``(other,
        meet, side)``, the search from the other end and ``meet`` and ``side`` as
        :func:`search_resume` has them; ``weight`` > 1: a weighted A* (a route soon, not the
        shortest); ``tube``: the ``(coarse, fine, shift, lo)`` of the points it may reach
        (default all: :func:`~aco_planner.core.layering.tube.build_tube`).
        Returns the outcome (``SEARCH_*``).
        """
        h_dist, h_state = self.none if h is None else (h.dist, h.state)
        other, meet, side = (None, NO_MEET, 0) if race is None else race
        o_dist, o_state = self.none if other is None else (other.dist, other.state)
        # the scalars' types fixed, so that one compiled search serves every call
        stops = (int(pause_at), int(towards), float(bound), float(deadline), int(limit),
                 int(budget), float(weight))
        (self.heap_k, self.heap_d, self.heap_v, self.size, self.order, self.count,
         outcome) = search_resume(
            world, float(res), (self.dist, self.state, self.heap_k, self.heap_d, self.heap_v,
                                int(self.size), self.order, int(self.count)),
            stops, (h_dist, h_state), (o_dist, o_state, meet, int(side)),
            (tube[0], tube[1], int(tube[2]), tube[3]))
        return int(outcome)


class SearchMemory:
    """
    Per-point arrays over a whole world grid, kept from one plan to the next on one world.

    ``free``, ``checked`` and ``bits`` hold the collision decisions the searches made (a point
    free, the grid edges decided, those free): they depend on the world alone, so a later
    plan finds the points and edges an earlier one decided.  ``searches`` hands out the
    distance and state arrays of up to three :class:`Search` es, zero again after
    :meth:`release`.  One plan at a time: :meth:`take` returns False while another holds
    it.  ``settled`` counts the points settled since the arrays were made; their memory
    follows the points touched (zero-filled until written), or, ``resident``, is all mapped
    at once (a small world's: no page faults in its plans).  ``setups`` keeps the build's
    stencils and masks per Allowed window (they too depend on the world alone).  On a grid
    of more than ``blocks.DENSE_MAX_POINTS`` points the arrays are ``paged``
    (:mod:`aco_planner.core.blocks`: one page table for all nine, pools of ``capacity``
    points, default all); ``worn`` says when they should be made anew, ``overflowed`` when
    a search found the pools used up.
    """

    SEARCHES = 3
    KINDS = (np.int8, EDGE_WORD, EDGE_WORD) + (np.float64, np.uint8) * SEARCHES
    BYTES_PER_POINT = sum(np.dtype(d).itemsize for d in KINDS)

    def __init__(self, n, resident=False, shape=None, capacity=None):
        self.n = n
        self.paged = n > blocks.dense_max_points()
        self.resident = resident and not self.paged
        resident = self.resident
        if self.paged:
            arrays, self.capacity = self._paged(n, shape, capacity)
        else:
            # one mapping: dropped at once (see :func:`sparse_arrays`)
            arrays = sparse_arrays(n, self.KINDS, resident)
            if shape is not None:
                arrays[0] = arrays[0].reshape(shape)
            self.capacity = n
        self.free, self.checked, self.bits = arrays[:3]
        self._arrays = [(arrays[3 + 2 * i], arrays[4 + 2 * i]) for i in range(self.SEARCHES)]
        self.none = ((NO_BOUND, NO_STATE) if not self.paged else
                     tuple(paged_array(0, d, np.zeros((1, PAGE), d)) for d in
                           (np.float64, np.uint8)))
        self.setups = {}      # per Allowed window: the stencils and masks of the build
        self._lent = []
        self._lock = threading.Lock()
        self.settled = 0

    def _paged(self, n, shape, capacity):
        """
        Return the paged arrays of ``n`` points, with one page table, and their pages.

        ``capacity``: the points their pools may hold (default: all); the pools are one
        lazily mapped mapping, so that only the pages written are memory.
        """
        pages = min(paged_pages(n), paged_pages(n if capacity is None else capacity)) + 1
        pools = [p.reshape(pages, PAGE) for p in sparse_arrays(pages * PAGE, self.KINDS)]
        shape = (n, 1, 1) if shape is None else tuple(int(x) for x in shape)
        # (the table's memory follows the entries the searches write, as the pools' do)
        table = sparse_zeros(page_table_entries(shape), np.int32)
        first = paged_array(n, pools[0].dtype, pools[0], shape, table=table)
        # one page table and meta: a page taken for one kind is taken for all
        out = [first] + [paged_array(n, p.dtype, p, shape, like=first) for p in pools[1:]]
        return out, (pages - 1) * PAGE

    @property
    def overflowed(self) -> bool:
        """Return whether the searches found the paged arrays' pages used up."""
        return self.paged and blocks.overflowed(self.free)

    @property
    def worn(self) -> bool:
        """Whether paged arrays hold half their pages: made anew before the next plan."""
        return self.paged and (self.overflowed or 2 * self.pages_used() * PAGE > self.capacity)

    def pages_used(self) -> int:
        """Return the pages the paged arrays hold (0 when dense)."""
        return blocks.pages_used(self.free) if self.paged else 0

    def take(self) -> bool:
        """Hold the arrays for one plan; False when another plan holds it."""
        return self._lock.acquire(blocking=False)

    def search(self, source) -> Search:
        """Return a new :class:`Search` from ``source`` on the next free arrays."""
        s = Search(self.n, source, self._arrays[len(self._lent)], self.none)
        self._lent.append(s)
        return s

    def release(self):
        """Zero what the searches wrote, count their points, and let the next plan take it."""
        for s in self._lent:
            self.settled += s.count
            s.reset()
        self._lent = []
        self._lock.release()


def corridor_bound(total, slack, extra):
    """
    Return the longest route [m] the corridor of a shortest grid route ``total`` [m] keeps.

    (1 + ``slack``) ``total``, and with ``extra`` [m] > 0 at most ``total`` + ``extra``: on
    the grid, a route that strays d cells to the side of a straight one is about 0.83 d cells
    longer (two diagonal steps for two straight ones), so an extra length bounds the
    corridor's width whatever the route's length, where a slack widens it with the route.
    (A relative tolerance of 1e-9 keeps the routes that ties leave a rounding error over.)
    """
    bound = (1.0 + slack) * total
    if extra > 0.0:
        bound = min(bound, total + extra)
    return bound + 1e-9 * max(total, 1.0)


@njit(cache=True)
def corridor_nodes(settled, phi, phi_s, lead_state, bound):
    """
    Return the points of phi + phi_start <= ``bound`` among ``settled``, sorted.

    ``settled`` are the other search's, and only those the lead settled too have both
    distances (the other search settled some in the race, before the lead's were known).
    """
    out = np.empty(settled.shape[0], dtype=np.int64)
    at = 0
    for p in settled:
        if ld(lead_state, p) == SETTLED and ld(phi, p) + ld(phi_s, p) <= bound:
            out[at] = p
            at += 1
    return np.sort(out[:at])
