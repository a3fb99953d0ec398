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
from ..method.colony_loops import _dag_cost_to_go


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

    @property
    def steps(self) -> int:
        """Return the number of plane-to-plane steps T."""
        return self.mask.shape[0]

    @property
    def edge_count(self) -> int:
        """Return the number of Allowed edges of the plan."""
        return int(self.mask.sum())

    @classmethod
    def build(cls, grid: Grid, allowed: AxisAllowed, start_idx, goal_idx) -> 'LayeredGraph':
        """
        Build the graph from the start's plane to the goal's along ``allowed.axis``.

        ``start_idx`` and ``goal_idx`` are grid indices (i, j, k) on different planes.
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
        return cls(mask=mask, nbr=nbr, dist=allowed.dist, points=points,
                   grid_flat=grid_flat, start_node=start_node, goal_node=goal_node,
                   lateral_shape=(grid.shape[b], nc), window=allowed.window)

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
        Return the shortest length [m] from every node to the goal, and the move that starts it.

        The dynamic programme of both layerings (``colony_loops._dag_cost_to_go``) over the
        rows of :meth:`colony_graph`, the layers from the goal's back to the start's.

        Returns
        -------
        ctg : ndarray (T + 1, Nl)
            Shortest length [m] from each node to the goal (inf when the goal is unreachable).
        choice : ndarray (T, Nl) of int
            The candidate index k of the shortest continuation (0 where there is none).

        """
        steps, nl, _ = self.mask.shape
        rows, k = self._rows()
        ctg = np.full(rows.node_count, np.inf)
        edge = np.full(rows.node_count, -1, dtype=np.int64)
        _dag_cost_to_go(rows.order, rows.indptr, rows.indices, rows.dist, rows.goal,
                        np.ones(rows.node_count, dtype=np.bool_), ctg, edge)
        choice = np.where(edge >= 0, k[np.maximum(edge, 0)], 0)[:steps * nl]
        return ctg.reshape(steps + 1, nl), choice.reshape(steps, nl)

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
        return self._rows()[0]

    def _rows(self):
        """Return (the ColonyGraph of ``mask``, the candidate index k of every edge)."""
        steps, nl, _ = self.mask.shape
        count = (steps + 1) * nl
        indptr = np.zeros(count + 1, dtype=np.int64)
        np.cumsum(self.mask.sum(axis=2, dtype=np.int64).reshape(-1), out=indptr[1:steps * nl + 1])
        indptr[steps * nl + 1:] = indptr[steps * nl]            # the goal's layer: no moves
        indices, dist, k = _mask_rows(self.mask, self.nbr, self.dist, indptr)
        nb, nc = self.lateral_shape
        nodes = np.arange(count)
        coords = np.empty((count, 3), dtype=np.int64)
        coords[:, 0], lateral = np.divmod(nodes, nl)
        coords[:, 1], coords[:, 2] = np.divmod(lateral, nc)
        rows = ColonyGraph(indptr=indptr, indices=indices, dist=dist,
                           start=self.start_node, goal=steps * nl + self.goal_node,
                           coords=coords, cell_node=(nodes + 1).reshape(steps + 1, nb, nc),
                           order=nodes[::-1].copy(), walk_cap=steps + 1,
                           shape=(steps + 1, nl), layer_width=nl)
        return rows, k


@njit(cache=True)
def _mask_rows(mask, nbr, dist, indptr):
    """Return the rows' targets (32-bit), lengths and candidate indices of ``mask``."""
    steps, nl, kk = mask.shape
    n_edges = indptr[steps * nl]
    indices = np.empty(n_edges, dtype=np.int32)
    lengths = np.empty(n_edges)
    cand = np.empty(n_edges, dtype=np.int64)
    e = 0
    for t in range(steps):
        for n in range(nl):
            for k in range(kk):
                if mask[t, n, k]:
                    indices[e] = (t + 1) * nl + nbr[n, k]
                    lengths[e] = dist[n, k]
                    cand[e] = k
                    e += 1
    return indices, lengths, cand
