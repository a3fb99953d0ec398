"""
What a parameter change does to the world in use: nothing, convert again, rebuild, reload.

:func:`world_action` validates a change against the source in use only (a file, a topic, no
world) and returns the change as a function that runs once the node uses the new
configurations, so that a refused change (WorldError, ConversionError) changes nothing.
"""

from typing import Callable

from .node_config import NodeConfig
from ..core.world.spec import world_file_path

# parameters whose change rebuilds the world from its source
WORLD_PARAMS = frozenset({'frame_id', 'world_file', 'bounds_min', 'bounds_max', 'resolution',
                          'robot_radius', 'cell_size', 'cloud_cells', 'map_height',
                          'map_occupied_threshold', 'map_unknown_is_occupied',
                          'max_grid_points', 'octomap_unknown_is_occupied'})
# the parameters that each conversion reads (a change converts the last message again)
CLOUD_PARAMS = frozenset({'cell_size', 'cloud_cells', 'resolution', 'bounds_min',
                          'bounds_max', 'robot_radius'})
MAP_PARAMS = frozenset({'map_height', 'map_occupied_threshold', 'map_unknown_is_occupied'})
SPEC_PARAMS = frozenset({'bounds_min', 'bounds_max', 'resolution', 'robot_radius'})
OCTOMAP_PARAMS = frozenset({'resolution', 'robot_radius', 'octomap_unknown_is_occupied'})


def world_action(w, changed, old: NodeConfig, new: NodeConfig) -> Callable[[], None]:
    """
    Decide what a parameter change does to the world; return it as a function to run.

    Validates against the source in use only, and raises (WorldError, ConversionError)
    to refuse the change.  A change that does not apply to the world in use is a warning
    that names the source whose values win, and changes nothing.  The function runs
    once the node uses the new configurations.
    """
    source = w.source
    if 'frame_id' in changed:
        return _frame_action(w, source, old, new)
    if 'world_file' in changed:
        if source not in ('file', 'none'):
            w.log.info(f'world_file {new.world_file!r} set; the world from {source} '
                       'stays in use until the file is loaded')
        if not new.world_file:
            return _nothing if source != 'file' else (lambda: w.replace_world(None))
        w.check_world_file(new)             # stat only: read and built off the executor
        return lambda: w.load_file_async(new, old.world_file)
    world_params = changed & WORLD_PARAMS - {'max_grid_points'}
    if not world_params or source == 'none':
        return _nothing
    if source == 'file':
        name = str(world_file_path(new.world_file))
        octomap = name.lower().endswith(('.bt', '.ot'))
        if octomap and world_params & OCTOMAP_PARAMS:
            w.check_world_file(new)
            return lambda: w.load_file_async(new)
        w.log.warning(
            f'{", ".join(sorted(world_params))}: the world in use comes from the file '
            f'{name}, whose own values win; the parameter applies to topic worlds'
            + (' and OctoMap files' if not octomap else ''))
        return _nothing
    # a topic world: convert its last message again with the new settings, then rebuild
    msg = w.topic_msgs.get(source)
    if source == 'occupied_cells' and msg is not None and world_params & CLOUD_PARAMS:
        obstacles = w.cloud_obstacles(msg, new)
    elif source == 'map' and msg is not None and world_params & MAP_PARAMS:
        obstacles = w.map_obstacles(msg, new)
    else:
        obstacles = None
    if obstacles is None and not world_params & SPEC_PARAMS:
        return _nothing

    def rebuild():
        if obstacles is not None:
            w.topic_obstacles[source] = obstacles
        w.rebuild_topic_world(source)
    return rebuild


def _frame_action(w, source, old: NodeConfig, new: NodeConfig):
    # topic worlds arrived in the old frame: they are dropped, not reinterpreted
    if source not in ('file', 'none') or w.topic_msgs:
        w.log.warning(f'frame_id {old.frame_id!r} -> {new.frame_id!r}: the world from '
                      f'{source} is in the old frame and is dropped')
    reload = bool(new.world_file) and source in ('file', 'none')
    if reload:
        w.check_world_file(new)

    def new_frame():
        w.clear()
        if reload:
            w.load_file_async(new, old.world_file)
    return new_frame


def _nothing():
    """Leave the world as it is (a parameter change that does not touch it)."""
