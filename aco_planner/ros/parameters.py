"""
The node's parameters: declared from the one schema, coerced, validated apart from applying.

As Nav2's ParameterHandler does, a change is first validated into new configurations
(:meth:`ParameterHandler.validate`), and only a change that is valid as a whole is applied by
the node; a refused change leaves every value as it was.
"""

from dataclasses import dataclass
import threading
from typing import FrozenSet

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from .node_config import NodeConfig
from ..core import budget
from ..core.params import PlannerConfig, PRESETS, schema
from ..core.world.spec import WorldSpec

# the parameters that make the planning volume of topic worlds: a change is checked against
# the world budget before it is taken (nothing is allocated)
# read at startup only: a later change is refused
STARTUP_ONLY = ('preset', 'managed', 'compute_path_to_pose_action',
                'compute_path_through_poses_action', 'odom_topic', 'fast_path_reader')
VOLUME_PARAMS = frozenset({'bounds_min', 'bounds_max', 'resolution', 'robot_radius',
                           'max_memory_mb', 'max_grid_points'})


def descriptor(name, default, description, meta) -> ParameterDescriptor:
    """Return the ROS descriptor of one schema entry (its range or choices as constraints)."""
    d = ParameterDescriptor(name=name, description=description, dynamic_typing=True)
    lo, hi = meta.get('lo'), meta.get('hi')
    if meta.get('choices'):
        d.additional_constraints = f'one of {list(meta["choices"])}'
    elif lo is not None or hi is not None:
        d.additional_constraints = (f'{"(" if meta.get("lo_open") else "["}'
                                    f'{lo if lo is not None else "-inf"}, '
                                    f'{hi if hi is not None else "inf"}'
                                    f'{")" if meta.get("hi_open") else "]"}')
        if (lo is not None and hi is not None and not isinstance(default, (bool, tuple))):
            if isinstance(default, int):
                d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                             to_value=float(hi), step=0.0)]
    return d


def ros_value(default):
    """Return a schema value as ROS carries it (tuples as lists)."""
    return list(default) if isinstance(default, tuple) else default


def coerce(default, value):
    """Map a ROS parameter value onto the schema's type (an int is taken for a double)."""
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, tuple) and isinstance(value, (list, tuple, np.ndarray)):
        return tuple(float(v) if isinstance(v, (int, float)) and not isinstance(v, bool)
                     else v for v in value)
    return value


class ParameterRefused(Exception):
    """A parameter change that is not valid; its message is the reason given to the caller."""


@dataclass(frozen=True)
class ParameterChange:
    """A validated change: the configurations it makes and the names whose value changes."""

    planner_cfg: PlannerConfig
    node_cfg: NodeConfig
    changed: FrozenSet[str]


class ParameterHandler:
    """
    Declares every schema parameter on a node and turns changes into configurations.

    ``names`` maps each parameter to ``(config class, default)``.
    """

    def __init__(self, node):
        self.node = node
        self.names = {}
        self._setting_back = threading.local()     # world_file set back in this thread
        for cls in (PlannerConfig, NodeConfig):
            for name, default, description, meta in schema(cls):
                desc = descriptor(name, default, description, meta)
                try:
                    node.declare_parameter(name, ros_value(default), desc)
                except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
                    # a bad value from the command line or a parameters file: keep the default
                    node.get_logger().error(f'parameter {name}: {exc}; using the default '
                                            f'{ros_value(default)!r}')
                    node.declare_parameter(name, ros_value(default), desc, ignore_override=True)
                self.names[name] = (cls, default)

    def initial_configs(self):
        """
        Return ``(PlannerConfig, NodeConfig)`` of the declared values, the preset applied.

        The preset's values give way to parameters set explicitly; an invalid value is logged
        and replaced by its default, keeping every valid one.
        """
        node = self.node
        values = {name: coerce(default, node.get_parameter(name).value)
                  for name, (_, default) in self.names.items()}
        if values['preset'] in PRESETS:
            explicit = set(getattr(node, '_parameter_overrides', {}) or {})
            preset = {k: v for k, v in PRESETS[values['preset']].items() if k not in explicit}
            values.update(preset)
            node.set_parameters([rclpy.parameter.Parameter(k, value=ros_value(v))
                                 for k, v in preset.items()])
        configs = []
        for cls in (PlannerConfig, NodeConfig):
            own = {name: values[name] for name, *_ in schema(cls)}
            try:
                configs.append(cls(**own))
            except ValueError:
                good = {}
                for name, value in own.items():
                    try:
                        cls(**{**good, name: value})
                        good[name] = value
                    except ValueError as exc:
                        node.get_logger().error(f'parameter {name}: {exc}; using the default '
                                                f'{ros_value(self.names[name][1])!r}')
                        node.set_parameters([rclpy.parameter.Parameter(
                            name, value=ros_value(self.names[name][1]))])
                configs.append(cls(**good))
        return configs

    def set_back_world_file(self, name: str, previous):
        """
        Set ``world_file`` back to ``previous``, its value before ``name`` failed to load.

        Nothing when the change was not one of ``world_file`` or it changed again meanwhile.
        The node's callback sees :meth:`setting_back` and takes the value without loading.
        """
        if previous is None or previous == name or \
                self.node.get_parameter('world_file').value != name:
            return
        self._setting_back.on = True
        try:
            self.node.set_parameters([rclpy.parameter.Parameter('world_file', value=previous)])
        finally:
            self._setting_back.on = False
        self.node.get_logger().warning(f'world_file set back to {previous!r}: {name!r} was '
                                       'not loaded')

    def setting_back(self) -> bool:
        """Return whether this thread is setting ``world_file`` back (no load follows)."""
        return getattr(self._setting_back, 'on', False)

    def validate(self, params, planner_cfg: PlannerConfig,
                 node_cfg: NodeConfig) -> ParameterChange:
        """
        Return the configurations that ``params`` make from the current ones.

        Raises :class:`ParameterRefused` when a value is invalid or the change applies at
        startup only (:data:`STARTUP_ONLY`).  Names outside the schema are ignored.
        """
        changes = {p.name: coerce(self.names[p.name][1], p.value) for p in params
                   if p.name in self.names}
        for name in STARTUP_ONLY:
            if name in changes and changes[name] != getattr(node_cfg, name):
                raise ParameterRefused(f'{name} applies at startup only' + (
                    '; set the planner parameters themselves' if name == 'preset' else ''))
        try:
            pcfg = planner_cfg.replace(**{k: v for k, v in changes.items()
                                          if self.names[k][0] is PlannerConfig})
            ncfg = node_cfg.replace(**{k: v for k, v in changes.items()
                                       if self.names[k][0] is NodeConfig})
        except (ValueError, TypeError) as exc:
            raise ParameterRefused(str(exc)) from None
        changed = frozenset(k for k, v in changes.items()
                            if v != getattr(node_cfg if self.names[k][0] is NodeConfig
                                            else planner_cfg, k))
        if changed & VOLUME_PARAMS:
            check_volume(pcfg, ncfg)
        return ParameterChange(pcfg, ncfg, changed)


def check_volume(pcfg: PlannerConfig, ncfg: NodeConfig):
    """
    Refuse (:class:`ParameterRefused`) a planning volume whose grid the budget cannot hold.

    The empty world of ``bounds_min``..``bounds_max`` at ``resolution`` with ``robot_radius``:
    what it alone needs (:func:`~aco_planner.core.budget.check`), before anything is made.
    """
    spec = WorldSpec(bounds_min=ncfg.bounds_min, bounds_max=ncfg.bounds_max,
                     resolution=ncfg.resolution, robot_radius=ncfg.robot_radius,
                     frame_id=ncfg.frame_id, source='the planning volume')
    try:
        budget.check(spec, pcfg)
    except budget.WorldTooLarge as exc:
        raise ParameterRefused(str(exc)) from None
