"""
Compile the planner's loops before the first plan that a user waits for.

:func:`warm_up` plans on small worlds (voxels and a box, radius 0 and 0.3, both variants)
and tests a segment against a terrain's own function, so that numba compiles, or loads from
its cache on disk, every compiled loop a plan runs.  (The loops' versions for a large map's
bricks and paged arrays are compiled when the first such map is loaded, by the planner.)
The node calls it at startup, the benchmarks before they time anything, the tests once
before they start.  :func:`warm_for` does the same for the loops' versions of a large map's
bricks and paged arrays, once a process, when the first planner on such a map is made: the
caller that makes it (the node's world builder, ``plan``, the benchmarks) calls it, beside
the planner, which knows nothing of warming up.
"""

import threading
import time

import numpy as np

from . import blocks
from .collision.checker import CollisionWorld
from .collision.clearance import penalty_field
from .collision.terrain import TerrainField
from .layering.tube import build_tube
from .objective import LENGTHS
from .params import PlannerConfig
from .planner import Planner
from .search.kernels import backtrack
from .search.state import SearchMemory
from .solvers import SOLVERS
from .world.spec import Box, Peak, Terrain, Voxels, WorldSpec

_WARM = False                                       # warm_up() has run in this process
_BLOCKS_WARM = threading.Event()      # the loops' versions for bricks and pages are compiled


def warm_up() -> float:
    """
    Compile the planner's compiled loops (numba) now; return the seconds it took.

    The first call of each loop compiles it (seconds in a fresh environment, a fraction of a
    second once numba's cache on disk holds it).  The node calls this at startup, so that
    its first plan is not charged for it; the tests call it once before they start.
    """
    global _WARM
    if _WARM:
        return 0.0                                  # compiled once per process
    t0 = time.perf_counter()
    cells = np.array([[2.0, y, z] for y in range(5) for z in range(3) if (y, z) != (4, 1)])
    for radius in (0.0, 0.3):
        for obstacles in ((Voxels(cells, 1.0),), (Box(center=(2.0, 2.0, 1.0),
                                                      size=(1.0, 3.0, 1.0)),)):
            spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(5.0, 5.0, 2.0),
                             resolution=1.0, robot_radius=radius, obstacles=obstacles)
            planner = Planner(spec, PlannerConfig(layering='geodesic', iterations=3,
                                                  max_planning_time=600.0))
            for variant in SOLVERS:                       # every registered solver
                planner.plan((0.0, 0.0, 1.0), (5.0, 0.0, 1.0),
                             planner.config.replace(variant=variant))
            planner.plan((0.0, 0.0, 1.0), (5.0, 0.0, 1.0),      # the planes' rows too
                         planner.config.replace(layering='planes'))
            for layering in ('planes', 'geodesic'):             # a preferred clearance's
                planner.plan((0.0, 0.0, 1.0), (5.0, 0.0, 1.0),
                             planner.config.replace(layering=layering, clearance=0.5))
            planner.collision.segments_free([[0.0, 0.0, 1.0]], [[5.0, 5.0, 1.0]])
    build_tube([np.array([[0.0, 0.0, 0.0], [3.0, 2.0, 1.0]])], (5, 5, 2), 1.0)   # the tube's
    terrain = Terrain(peaks=(Peak(center=(2.0, 2.0), height=1.0, sigma=1.0),))
    field = TerrainField(terrain, (0.0, 0.0), (5.0, 5.0), 1.0)   # its compiled segment test
    field.segments_below_surface([[0.0, 2.0, 0.0]], [[5.0, 2.0, 1.0]])
    spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(5.0, 5.0, 2.0), resolution=1.0,
                     obstacles=(terrain,))
    penalty_field(CollisionWorld(spec), Planner(spec, precompute=False).grid, 0.5)
    _WARM = True
    return time.perf_counter() - t0


def warm_for(planner: Planner) -> float:
    """
    Compile what a plan on ``planner``'s world needs beyond :func:`warm_up`; return seconds.

    A large map's (:attr:`Planner.uses_blocks`): :func:`warm_blocks`.  Others: nothing.
    """
    return warm_blocks() if planner.uses_blocks else 0.0


def warm_blocks() -> float:
    """
    Compile, or load from numba's cache, the loops' versions for bricks and paged arrays.

    Once per process, with the first planner on a world that uses them (a large map): a plan
    on a small world built as a large one is (:func:`~aco_planner.core.blocks.forced`), so
    that the first plan on the map is not charged for it, and a process that never loads a
    large map never holds them.  Returns the seconds it took (0 when done already).
    """
    if _BLOCKS_WARM.is_set():
        return 0.0
    _BLOCKS_WARM.set()
    t0 = time.perf_counter()
    cells = np.array([[2.0, y, z] for y in range(5) for z in range(3) if (y, z) != (4, 1)])
    # the graph's node box paged (a long diagonal route's) and dense (a route whose box is
    # small beside the map, as along one face of it), each beside bricks and paged searches
    for boxes in (True, False):
        with blocks.forced(boxes=boxes):
            for radius in (0.0, 0.3):
                spec = WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(5.0, 5.0, 2.0),
                                 resolution=1.0, robot_radius=radius,
                                 obstacles=(Voxels(cells, 1.0),))
                small = Planner(spec, PlannerConfig(layering='geodesic', iterations=3,
                                                    max_planning_time=600.0))
                small.plan((0.0, 0.0, 1.0), (5.0, 0.0, 1.0))
                small.collision.segments_free([[0.0, 0.0, 1.0]], [[5.0, 5.0, 1.0]])
    with blocks.forced():
        # the route of a search on paged arrays (a long route's tube, a time limit's answer)
        memory = SearchMemory(27, shape=(3, 3, 3))
        search = memory.search(0)
        backtrack(search.dist, search.state, memory.bits, 0, 0, np.array([3, 3, 3]), 1.0,
                  LENGTHS)
    return time.perf_counter() - t0
