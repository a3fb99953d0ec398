"""
aco_planner: 3D path planning with the fuzzy ant colony optimisation of the paper.

Three subpackages, imports one way only (evaluation -> ros -> core):

* :mod:`aco_planner.core`: the ROS-free planner (worlds and map files, the collision world,
  the grid and its searches, the two layerings and their Allowed sets, the fuzzy Q and the
  one colony, the shortcut, the solvers, the problem, the parameter schema, the plan
  result: docs/layout.md draws them); imports no rclpy and no message types;
* :mod:`aco_planner.ros`: the node, the message <-> numpy conversions, client helpers;
* :mod:`aco_planner.evaluation`: the measuring commands (reproduce, bench, perf, movingai,
  building, terrain, reliability, mutants, node_bench, demo) and the plots.

The command line (:mod:`aco_planner.cli`) sits on top and may call any of them.

The names below are imported on first use (PEP 562), so that importing the package, as the
node's executable does before it handles signals, costs nothing.
"""

import importlib

_EXPORTS = {'Planner': '.core.planner', 'PlannerConfig': '.core.params',
            'PlanResult': '.core.result', 'PlanStatus': '.core.result',
            'Problem': '.core.problem',
            'WorldError': '.core.world.spec', 'WorldSpec': '.core.world.spec',
            'parse_world': '.core.world.spec', 'load_world': '.core.world.files'}
__all__ = sorted(_EXPORTS)
__version__ = '0.2.0'


def __getattr__(name):
    """Import an exported name from its module on first use."""
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')


def __dir__():
    """List the exported names with the module's own."""
    return sorted(set(globals()) | set(__all__))
