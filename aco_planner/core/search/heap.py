"""
The binary heap of the grid searches: keys, distances and points in three flat arrays.

The planner's searches (:func:`~aco_planner.core.search.kernels.search_resume`) and the A*
peers of the benchmarks push and pop through these, so that all of them order points the
same way: the smaller key first, among equal keys the larger distance.
"""

import numpy as np

from ..compiled import njit

# An A*'s key is d + h - TIE d.  Over open ground a grid's shortest routes tie by the million
# (every monotone staircase), and their keys d + h differ by rounding alone, so an exact
# comparison orders them at random and the search settles the whole slab of them; with the
# term the point of the larger distance comes first among keys equal to a relative TIE (a
# rounding error of d is far below it), which walks one route to the target.  A route found
# so is at most a relative TIE longer than the shortest (TIE d <= TIE L).
TIE = 2.0 ** -30


@njit(cache=True, inline='always')
def sift_down(heap_k, heap_d, heap_v, i, size, k, d, v):
    """
    Put (k, d, v) at slot i of the heap's first ``size`` entries and sift it down.

    The smaller key first; among equal keys the larger distance (as the A* peer does).
    """
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and (heap_k[c + 1] < heap_k[c] or (
                heap_k[c + 1] == heap_k[c] and heap_d[c + 1] > heap_d[c])):
            c += 1
        if heap_k[c] < k or (heap_k[c] == k and heap_d[c] > d):
            heap_k[i], heap_d[i], heap_v[i] = heap_k[c], heap_d[c], heap_v[c]
            i = c
        else:
            break
    heap_k[i], heap_d[i], heap_v[i] = k, d, v


@njit(cache=True, inline='always')
def heap_pop(hf, hg, hv, size):
    """
    Drop the first entry of the heap of keys ``hf``, g values and points; return its size.

    The smallest key first; among equal keys the larger g (the tie-break of the searches
    and of both peers).
    """
    size -= 1
    if size > 0:                                  # the last element sifted down from the top
        sift_down(hf, hg, hv, 0, size, hf[size], hg[size], hv[size])
    return size


@njit(cache=True, inline='always')
def heap_push(hf, hg, hv, size, key, g, v):
    """Add (key, g, point) to the heap; return its arrays (doubled when full) and size."""
    if size == hf.shape[0]:
        hf = np.concatenate((hf, np.empty(size)))
        hg = np.concatenate((hg, np.empty(size)))
        hv = np.concatenate((hv, np.empty(size, dtype=np.int64)))
    i = size
    size += 1
    while i > 0:                                  # sift up
        par = (i - 1) // 2
        if hf[par] > key or (hf[par] == key and hg[par] < g):
            hf[i], hg[i], hv[i] = hf[par], hg[par], hv[par]
            i = par
        else:
            break
    hf[i], hg[i], hv[i] = key, g, v
    return hf, hg, hv, size
