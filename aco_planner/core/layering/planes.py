"""
The layered graph of one plan, and its exact shortest path by dynamic programming.

Layer t (t = 0..T) is the plane Pi_{p_s + t s} between the start's plane p_s and the goal's
p_g (s = +1 or -1).  Layer 0 holds only the start, layer T only the goal ("the last plane
admits only the goal").  Edge (t, n, k) joins node n of layer t to node ``nbr[n, k]`` of
layer t + 1 when it lies in Allowed(P) (a free segment within the lateral window).
"""

from dataclasses import dataclass

import numpy as np

from ..compiled import njit
from ..grid.workspace import AxisAllowed, Grid, lateral_axes
from ..method.colony import ColonyGraph


@dataclass
class LayeredGraph:
    """
    Allowed sets of one plan, as arrays.

    Attributes
    ----------
    mask : ndarray (T, Nl, K) of bool
        Allowed edges.
    nbr : ndarray (Nl, K) of int
        Candidate node on the next layer (clamped to 0 where off the plane; see ``mask``).
    dist : ndarray (Nl, K)
        d(P_i, P_next) [m].
    points : ndarray (T + 1, Nl, 3)
        Position [m] of every node.
    grid_flat : ndarray (T + 1, Nl) of int
        Flat grid index of every node (pheromone lives on grid points).
    start_node, goal_node : int
        Lateral node of the start (layer 0) and the goal (layer T).
    lateral_shape : (int, int)
        Grid points of a plane along its two axes (nb, nc).
    window : int
        ``max_lateral_step`` of the Allowed sets (-1: whole plane, candidate k is node k).
    scale : ndarray (T, Nl, K) or None
        Under an objective with terms, every edge's cost over its length
        (:meth:`~aco_planner.core.objective.Objective.edge_factors`): its cost is ``dist``
        times it.

    """

    mask: np.ndarray
    nbr: np.ndarray
    dist: np.ndarray
    points: np.ndarray
    grid_flat: np.ndarray
    start_node: int
    goal_node: int
    lateral_shape: tuple = (0, 0)
    window: int = -1
    scale: np.ndarray = None      # (T, Nl, K): each edge's cost over its length (None: 1)

    @property
    def steps(self) -> int:
        """Return the number of plane-to-plane steps T."""
        return self.mask.shape[0]

    @property
    def edge_count(self) -> int:
        """Return the number of Allowed edges of the plan."""
        return int(self.mask.sum())

    @classmethod
    def build(cls, grid: Grid, allowed: AxisAllowed, start_idx, goal_idx,
              objective=None) -> 'LayeredGraph':
        """
        Build the graph from the start's plane to the goal's along ``allowed.axis``.

        ``start_idx`` and ``goal_idx`` are grid indices (i, j, k) on different planes;
        ``objective`` (an :class:`~aco_planner.core.objective.Objective`; default:
        lengths) makes the edges' lengths costs.
        """
        a = allowed.axis
        b, c = lateral_axes(a)
        nc = grid.shape[c]
        ps, pg = int(start_idx[a]), int(goal_idx[a])
        if ps == pg:
            raise ValueError('start and goal lie on the same plane')
        step = 1 if pg > ps else -1
        planes = np.arange(ps, pg + step, step)
        steps = len(planes) - 1
        if step > 0:
            mask = allowed.forward[planes[:-1]].copy()
        else:
            mask = np.stack([allowed.backward(p - 1) for p in planes[:-1]])
        start_node = int(start_idx[b]) * nc + int(start_idx[c])
        goal_node = int(goal_idx[b]) * nc + int(goal_idx[c])
        nbr = np.where(allowed.nbr >= 0, allowed.nbr, 0)
        only_start = np.zeros(mask.shape[1], dtype=bool)
        only_start[start_node] = True
        mask[0] &= only_start[:, None]
        mask[steps - 1] &= (nbr == goal_node)
        nl = mask.shape[1]
        ib, ic = np.divmod(np.arange(nl), nc)
        idx = np.zeros((steps + 1, nl, 3), dtype=np.int64)
        idx[..., a] = planes[:, None]
        idx[..., b] = ib[None, :]
        idx[..., c] = ic[None, :]
        points = grid.point(idx)
        grid_flat = np.ravel_multi_index(tuple(np.moveaxis(idx, -1, 0)), grid.shape)
        scale = None
        if objective is not None and objective.weighted:
            scale = objective.edge_factors(grid_flat[:-1, :, None], grid_flat[1:][:, nbr])
        return cls(mask=mask, nbr=nbr, dist=allowed.dist, points=points,
                   grid_flat=grid_flat, start_node=start_node, goal_node=goal_node,
                   lateral_shape=(grid.shape[b], nc), window=allowed.window, scale=scale)

    def candidate_index(self, frm, to):
        """Return k such that ``nbr[frm, k] == to`` (arrays), or -1 when not a candidate."""
        frm = np.asarray(frm)
        to = np.asarray(to)
        if self.window < 0:
            return to.copy()
        nc = self.lateral_shape[1]
        w = self.window
        db = to // nc - frm // nc
        dc = to % nc - frm % nc
        ok = (np.abs(db) <= w) & (np.abs(dc) <= w)
        return np.where(ok, (db + w) * (2 * w + 1) + (dc + w), -1)

    def cost_to_go(self):
        """
        Backward dynamic programming over the layers, a layer at a time (vectorised).

        The planes' own programme on the dense (T, Nl, K) arrays: on a city of 100 planes and
        8 million Allowed edges it takes a third of the time that building the colony's rows
        for the shared one (``colony_loops._dag_cost_to_go``) would.

        Returns
        -------
        ctg : ndarray (T + 1, Nl)
            Shortest length [m] from each node to the goal (inf when the goal is unreachable).
        choice : ndarray (T, Nl) of int
            The candidate index k of the shortest continuation.

        """
        steps, nl, _ = self.mask.shape
        ctg = np.full((steps + 1, nl), np.inf)
        ctg[steps, self.goal_node] = 0.0
        choice = np.zeros((steps, nl), dtype=np.int64)
        for t in range(steps - 1, -1, -1):
            d = self.dist if self.scale is None else self.dist * self.scale[t]
            vals = np.where(self.mask[t], d + ctg[t + 1][self.nbr], np.inf)
            choice[t] = np.argmin(vals, axis=1)
            ctg[t] = np.take_along_axis(vals, choice[t][:, None], axis=1)[:, 0]
        return ctg, choice

    def follow(self, choice) -> np.ndarray:
        """Return the node of each layer along the choices from the start, shape (T + 1,)."""
        nodes = np.empty(self.steps + 1, dtype=np.int64)
        nodes[0] = n = self.start_node
        for t in range(self.steps):
            n = self.nbr[n, choice[t][n]]
            nodes[t + 1] = n
        return nodes

    def path_points(self, nodes) -> np.ndarray:
        """Return the positions [m] of a node sequence, one node per layer."""
        return self.points[np.arange(len(nodes)), nodes]

    def colony_graph(self) -> ColonyGraph:
        """
        Return the Allowed sets as the colony walks them: node t Nl + n is node n of layer t.

        The rows hold the edges of ``mask`` as it is now (after the dead ends' pruning); the
        lattice of the local search's corridor is (layer, lateral b, lateral c), and the
        layers in reverse are a topological order.  Every walk has T + 1 points.
        """
        steps, nl, _ = self.mask.shape
        count = (steps + 1) * nl
        indptr, indices, dist = _mask_rows(self.mask, self.nbr, self.dist)
        if self.scale is not None:
            dist = dist * self.scale[self.mask]      # (the rows hold mask's edges in C order)
        nb, nc = self.lateral_shape
        nodes = np.arange(count)
        coords = np.empty((count, 3), dtype=np.int64)
        coords[:, 0], lateral = np.divmod(nodes, nl)
        coords[:, 1], coords[:, 2] = np.divmod(lateral, nc)
        return ColonyGraph(indptr=indptr, indices=indices, dist=dist,
                           start=self.start_node, goal=steps * nl + self.goal_node,
                           coords=coords, cell_node=(nodes + 1).reshape(steps + 1, nb, nc),
                           order=nodes[::-1].copy(), walk_cap=steps + 1,
                           shape=(steps + 1, nl), layer_width=nl)


@njit(cache=True)
def _mask_rows(mask, nbr, dist):
    """Return the rows (indptr, 32-bit targets, lengths) of ``mask``: two compiled passes."""
    steps, nl, kk = mask.shape
    indptr = np.zeros((steps + 1) * nl + 1, dtype=np.int64)
    for t in range(steps):
        for n in range(nl):
            c = 0
            for k in range(kk):
                c += mask[t, n, k]
            indptr[t * nl + n + 1] = indptr[t * nl + n] + c
    for p in range(steps * nl + 1, indptr.shape[0]):
        indptr[p] = indptr[steps * nl]                   # the goal's layer: no moves
    indices = np.empty(indptr[-1], dtype=np.int32)
    lengths = np.empty(indptr[-1])
    for t in range(steps):
        for n in range(nl):
            e = indptr[t * nl + n]
            if e == indptr[t * nl + n + 1]:
                continue
            base = (t + 1) * nl
            for k in range(kk):
                if mask[t, n, k]:
                    indices[e] = base + nbr[n, k]
                    lengths[e] = dist[n, k]
                    e += 1
    return indptr, indices, lengths
