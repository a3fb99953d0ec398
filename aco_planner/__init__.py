"""
aco_planner: 3D path planning with the fuzzy ant colony optimisation of the paper.

The core (world, collision, workspace, layered, fuzzy, aco, planner, params, result and the
CLI's plan/perf/reproduce/bench) imports no rclpy and no message types; conversions is the
one module that touches both messages and numpy; node, ros_client, demo, node_bench, fuzz
and reliability are the ROS side.
"""

from .params import PlannerConfig
from .planner import Planner
from .result import PlanResult, PlanStatus
from .world import load_world, parse_world, WorldError, WorldSpec

__all__ = ['Planner', 'PlannerConfig', 'PlanResult', 'PlanStatus', 'WorldError', 'WorldSpec',
           'load_world', 'parse_world']
__version__ = '0.1.0'
