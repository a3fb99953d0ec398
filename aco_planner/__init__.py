"""
aco_planner: 3D path planning with the fuzzy ant colony optimisation of the paper.

Three subpackages, imports one way only (evaluation -> ros -> core):

* :mod:`aco_planner.core`: the ROS-free planner (world, collision, workspace, layered, fuzzy,
  aco, planner, params, result); imports no rclpy and no message types;
* :mod:`aco_planner.ros`: the node, the message <-> numpy conversions, client helpers;
* :mod:`aco_planner.evaluation`: reproduce, bench, perf, reliability, fuzz, node_bench, demo
  and the plots.

The command line (:mod:`aco_planner.cli`) sits on top and may call any of them.
"""

from .core.params import PlannerConfig
from .core.planner import Planner
from .core.result import PlanResult, PlanStatus
from .core.world import parse_world, WorldError, WorldSpec
from .core.worldfiles import load_world

__all__ = ['Planner', 'PlannerConfig', 'PlanResult', 'PlanStatus', 'WorldError', 'WorldSpec',
           'load_world', 'parse_world']
__version__ = '0.1.0'
