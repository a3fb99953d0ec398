"""
The node's part of the one parameter schema, and the files generated from the whole schema.

:class:`NodeConfig` holds the settings of the ROS 2 node (world inputs, the planning volume of
topic worlds, the timer, the queue, the caps on messages), fields of the same kind as the
planner's :class:`~aco_planner.core.params.PlannerConfig`.  :func:`params_yaml` writes
``config/aco_planner.yaml`` and :func:`params_markdown` ``docs/parameters.md`` from both
(``python -m aco_planner params``).
"""

from dataclasses import dataclass
import math
from typing import Tuple

from ..core.params import PlannerConfig
from ..core.schema import param, schema, Section, validate_fields

_p = param


@dataclass(frozen=True)
class NodeConfig(Section):
    """Settings of the ROS 2 node: world inputs, planning volume, timer, queue, caps."""

    preset: str = _p('default', 'planner preset applied at startup under the parameters given '
                     'explicitly: default (the best measured settings) or paper (the '
                     'paper-faithful ones)', choices=('default', 'paper'))
    managed: bool = _p(False, 'a managed (lifecycle) node: it waits for configure and '
                       'activate, as Nav2 servers do, and plans only while active; false: it '
                       'configures and activates itself at startup; read at startup')
    frame_id: str = _p('map', 'frame of every input and output; messages in other frames are '
                       'refused')
    world_file: str = _p('paper_terrain', 'world YAML, MovingAI .3dmap or OctoMap .bt/.ot '
                         'file (an OctoMap takes resolution and robot_radius from these '
                         'parameters); a bare name (no "/", no suffix) is a bundled world of '
                         'config/worlds; empty: no world until a world topic delivers one')
    bounds_min: Tuple[float, float, float] = _p(
        (0.0, 0.0, 0.0), 'lower corner of the planning volume for topic worlds [m]; each '
        'coordinate within +-1e7, and the grid it makes at resolution within max_memory_mb',
        lo=-1e7, hi=1e7)
    bounds_max: Tuple[float, float, float] = _p(
        (20.0, 20.0, 20.0), 'upper corner of the planning volume for topic worlds [m]; each '
        'coordinate within +-1e7, and the grid it makes at resolution within max_memory_mb',
        lo=-1e7, hi=1e7)
    resolution: float = _p(1.0, 'grid spacing of topic worlds and OctoMap files [m]; the '
                           'grid it makes over the bounds must fit max_memory_mb', lo=0.0,
                           lo_open=True, hi=1e4)
    robot_radius: float = _p(0.0, 'robot radius for topic worlds and OctoMap files [m]; at most '
                             'the diagonal of the planning volume (topic worlds) or of the '
                             "file's bounds", lo=0.0, hi=1e4)
    cell_size: float = _p(0.0, 'edge of the cells of occupied_cells [m] (0: resolution)', lo=0.0,
                          hi=1e4)
    cloud_cells: str = _p('auto', 'how occupied_cells points are read: uniform (each one cell of '
                          'cell_size), octree (the centres of OctoMap leaves as octomap_server '
                          'publishes them: a pruned leaf fills its 2^k x 2^k x 2^k cells), auto '
                          '(octree when every point is such a centre and pruned leaves are '
                          'among them)', choices=('auto', 'uniform', 'octree'))
    map_height: float = _p(2.0, 'height to which the 2D map is extruded [m]', lo=0.0,
                           lo_open=True, hi=1e4)
    map_occupied_threshold: int = _p(65, 'OccupancyGrid values >= this are occupied', lo=0,
                                     hi=100)
    map_unknown_is_occupied: bool = _p(False, 'treat unknown (-1) map cells as occupied')
    octomap_unknown_is_occupied: bool = _p(False, 'world_file an OctoMap (.bt, .ot): treat its '
                                           'unknown space as occupied (default: free)')
    world_topics_volatile: bool = _p(False, 'subscribe to the world topics volatile instead of '
                                     'the map convention (reliable, transient_local, depth 1); '
                                     'read at startup')
    start_source: str = _p('topic', 'start of timer replanning: the start_pose topic or the '
                           'start parameter', choices=('topic', 'parameter'))
    start: Tuple[float, float, float] = _p((0.0, 10.0, 0.0), 'start [m] when start_source is '
                                           'parameter', lo=-1e7, hi=1e7)
    replan_period: float = _p(1.0, 'timer replanning period [s] (0: no timer)', lo=0.0,
                              hi=86400.0)
    planner_id: str = _p('GridBased', 'the planner id the Nav2 actions answer to with the '
                         "configured variant (a goal's empty planner_id too); a variant's "
                         'name (improved, conventional, exact) plans that variant for the '
                         'goal; another id: INVALID_PLANNER.  GridBased is the id of '
                         "Nav2's default planner, which a stock behaviour tree asks for")
    compute_path_to_pose_action: str = _p(
        '~/compute_path_to_pose', 'name of the nav2_msgs ComputePathToPose action server '
        "(compute_path_to_pose: the name Nav2's behaviour trees call); read at startup")
    compute_path_through_poses_action: str = _p(
        '~/compute_path_through_poses', 'name of the nav2_msgs ComputePathThroughPoses action '
        'server (compute_path_through_poses: the name Nav2 uses); read at startup')
    robot_base_frame: str = _p('base_link', "the robot's frame: a Nav2 goal with use_start "
                               'false starts at its pose in frame_id, from TF where tf2_ros is '
                               'installed, else from the newest start_pose or odom_topic '
                               'message')
    odom_topic: str = _p('odom', 'nav_msgs/Odometry topic whose last pose (in frame_id) is the '
                         "robot's current pose for use_start false when TF has none (empty: "
                         'none); read at startup')
    max_queue: int = _p(4, 'GetPlan requests that may wait while a plan runs; more are refused '
                        '(waiting requests hold no executor thread)', lo=0, hi=64)
    max_points_per_cloud: int = _p(1_000_000, 'refuse occupied_cells clouds with more points '
                                   '(or more cells once pruned leaves are expanded), and '
                                   'obstacle MarkerArrays whose voxel cube lists (one edge, not '
                                   'rotated) hold more cubes', lo=1,
                                   hi=10 ** 8)
    max_markers_per_array: int = _p(100_000, 'refuse obstacle MarkerArrays with more markers '
                                    '(the points of sphere lists and of other cube lists '
                                    'counted)', lo=1, hi=10 ** 7)
    publish_markers: bool = _p(True, 'publish ~/markers (obstacles, path, start and goal)')
    max_marker_cubes: int = _p(20_000, '~/markers: a voxel world of more cells is drawn in '
                               'cubes of 2^k cells, each shown where any of its cells is '
                               'occupied (planning always uses the cells)', lo=1,
                               hi=10 ** 7)
    max_map_cells: int = _p(16_000_000, 'refuse OccupancyGrid maps of more cells (width x '
                            'height; 16 M: a 4000 x 4000 map) or whose occupied runs along the '
                            'rows (each one box of the collision world) are more than '
                            'max_markers_per_array', lo=1, hi=10 ** 9)
    max_world_file_mb: int = _p(512, 'refuse world files bigger than this [MiB] (regular files '
                                'only: no devices, FIFOs, sockets or directories); read and '
                                'built off the executor', lo=1, hi=65536)
    max_poses: int = _p(1000, 'refuse ComputePathThroughPoses goals with more goals than this '
                        '(UNKNOWN, with the reason); all legs share one max_planning_time',
                        lo=1, hi=100000)
    fast_path_reader: bool = _p(True, '~/is_path_valid reads each request straight from the '
                                'C message into numpy where its layout checks out (false: '
                                "rclpy's conversion, six Python objects a pose); read at "
                                'startup')

    def __post_init__(self):
        """Validate every field, and the bounds as a box."""
        validate_fields(self)
        if not self.frame_id.strip():
            raise ValueError("frame_id must name a frame, got ''")
        for a in range(3):
            if not self.bounds_max[a] > self.bounds_min[a]:
                raise ValueError(f'bounds_max[{a}] must be > bounds_min[{a}] '
                                 f'({self.bounds_min[a]}), got {self.bounds_max[a]}')
        diagonal = math.dist(self.bounds_min, self.bounds_max)
        if self.robot_radius > diagonal:
            raise ValueError(f'robot_radius must be <= {diagonal:.6g}, the diagonal of the '
                             f'planning volume bounds_min..bounds_max, got {self.robot_radius}')


def params_yaml(node_name='aco_planner') -> str:
    """Return the ROS parameters file of every parameter at its default, with descriptions."""
    import json
    lines = [f'# Every parameter of the {node_name} node at its default (generated from',
             '# the schema (aco_planner/core/params.py, aco_planner/ros/node_config.py);',
             '# test/ros/test_node_params.py checks that they agree).',
             f'{node_name}:', '  ros__parameters:']
    for cls in (PlannerConfig, NodeConfig):
        for name, default, description, _ in schema(cls):
            value = list(default) if isinstance(default, tuple) else default
            text = json.dumps(value) if not isinstance(value, str) else repr(value)
            lines.append(f'    # {description}')
            lines.append(f'    {name}: {text}')
    return '\n'.join(lines) + '\n'


def _range_text(meta) -> str:
    if meta.get('choices'):
        return ' \\| '.join(f'`{c}`' for c in meta['choices'])
    lo, hi = meta.get('lo'), meta.get('hi')
    parts = []
    if lo is not None:
        parts.append(f'{">" if meta.get("lo_open") else ">="} {lo}')
    if hi is not None:
        parts.append(f'{"<" if meta.get("hi_open") else "<="} {hi}')
    return ', '.join(parts)


def params_markdown() -> str:
    """Return docs/parameters.md: every parameter of the schema with default and range."""
    import json
    out = ['# Parameters', '',
           'Generated from the schema (`aco_planner/core/params.py`,',
           '`aco_planner/ros/node_config.py`) by',
           '`python -m aco_planner params --markdown > docs/parameters.md`;',
           '`test/ros/test_node_params.py` checks that this page, `config/aco_planner.yaml`',
           'and the schema agree. The node declares each as a ROS parameter with this',
           'description and range; the CLI has one option per planner parameter',
           '(`--max-lateral-step`, ...).', '']
    parts = [('## Planner (`PlannerConfig`: the node, the CLI, Python)', None)]
    parts += [(f'### {cls.title} (`{cls.__name__}`, `cfg.{name}`)', cls)
              for name, cls in PlannerConfig.SECTIONS]
    parts += [('## Node (`NodeConfig`: the ROS 2 node only)', NodeConfig)]
    for title, cls in parts:
        out += [title, '']
        if cls is None:
            out += ['Each section belongs to the room of the core that reads it; the names '
                    'are flat.', '']
            continue
        out += ['| name | default | range | description |', '| --- | --- | --- | --- |']
        for name, default, description, meta in schema(cls):
            value = list(default) if isinstance(default, tuple) else default
            text = json.dumps(value)
            desc = description.replace('|', '\\|')
            out.append(f'| `{name}` | `{text}` | {_range_text(meta)} | {desc} |')
        out.append('')
    return '\n'.join(out)
