"""
One plan's graph on a layering, behind one interface: its exact optimum, its path.

:class:`Planner` builds the graph (the paper's planes, :mod:`aco_planner.core.layering.planes`,
or the geodesic layering, :mod:`aco_planner.core.layering.geodesic`) and wraps it in
:class:`Planes` or :class:`Geodesic`; a :class:`LayeringError` says why a layering has no graph.
"""

import numpy as np

from .geodesic import GeodesicGraph
from .planes import LayeredGraph
from ..result import PlanStatus

AXIS_NAMES = 'xyz'


class LayeringError(Exception):
    """Why a layering has no graph: ``status`` NO_VALID_PATH (proved), TOO_LARGE or TIMEOUT."""

    def __init__(self, status: PlanStatus, message: str, route=None):
        super().__init__(message)
        self.status = status
        self.route = route              # TIMEOUT, TOO_LARGE: the searches' grid route [m]


class Layering:
    """One plan's graph on a layering: its exact optimum and its path; a solver runs on it."""

    name = ''
    sweep_axis = ''
    tube = 0.0                  # the geodesic tube's radius [cells] (0: none)

    def __init__(self, graph, ctg, choice, optimum):
        self.graph, self.ctg, self.choice = graph, ctg, choice
        self.optimum = float(optimum)
        self.edge_count = graph.edge_count
        self.grid_flat = graph.grid_flat

    def exact_nodes(self):
        return self.graph.follow(self.choice)

    def path_points(self, nodes):
        return self.graph.path_points(nodes)

    def prepare(self, cfg):
        """Adjust the graph for a colony's run (nothing by default)."""

    def build_times(self) -> dict:
        """Return the steps [s] of the graph's build, when this plan built it (else none)."""
        return {}


class Planes(Layering):
    """The paper's planes."""

    name = 'planes'

    def __init__(self, graph: LayeredGraph, ctg, choice, axis):
        super().__init__(graph, ctg, choice, ctg[0, graph.start_node])
        self.sweep_axis = AXIS_NAMES[axis]
        self.region_points = int(graph.grid_flat.size)

    def region_bounds(self, grid):
        return [list(map(float, grid.origin)),
                list(map(float, grid.point(np.asarray(grid.shape) - 1)))]

    def prepare(self, cfg):
        if cfg.prune_dead_ends:
            self.graph.mask &= np.isfinite(self.ctg[1:][:, self.graph.nbr])


class Geodesic(Layering):
    """The geodesic layering (no dead ends to prune: every step nears the goal)."""

    name = 'geodesic'

    def __init__(self, graph: GeodesicGraph, ctg, choice):
        super().__init__(graph, ctg, choice, ctg[graph.start_node])
        self.region_points = graph.searched or graph.region.size
        self.tube = graph.tube
        self._times = graph.take_build_times()

    def build_times(self) -> dict:
        return dict(self._times)

    def region_bounds(self, grid):
        lo, hi = self.graph.extent.bounds(grid)
        return [list(map(float, lo)), list(map(float, hi))]
