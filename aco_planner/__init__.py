"""
aco_planner: 3D path planning with the fuzzy ant colony optimisation of the paper.

The core (this package minus ``node``) imports no rclpy and no message types.
"""

from .params import PlannerConfig
from .planner import Planner
from .result import PlanResult, PlanStatus
from .world import load_world, parse_world, WorldError, WorldSpec

__all__ = ['Planner', 'PlannerConfig', 'PlanResult', 'PlanStatus', 'WorldError', 'WorldSpec',
           'load_world', 'parse_world']
__version__ = '0.1.0'
