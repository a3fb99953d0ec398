"""
Reading world files of every kind: world YAML, MovingAI ``.3dmap``, OctoMap ``.bt``/``.ot``.

:func:`load_world` chooses the reader by the file's suffix.  It sits above both
:mod:`aco_planner.core.world.spec` (the YAML schema and the world types) and
:mod:`aco_planner.core.world.mapfiles` (the map formats), so neither imports the other back.
"""

from pathlib import Path

import yaml

from .mapfiles import load_3dmap, load_octomap
from .spec import MAP_SUFFIXES, parse_world, with_overrides, WorldError, WorldSpec


def load_world(path, *, unknown_is_occupied: bool = False, **overrides) -> WorldSpec:
    """
    Read and validate a world file: world YAML (safe loader only), a ``.3dmap``, an OctoMap.

    ``overrides`` (``resolution``, ``robot_radius``, ``bounds_min``, ``bounds_max``) replace
    the file's values (:func:`with_overrides`); ``unknown_is_occupied`` applies to OctoMap
    files (``.bt``, ``.ot``), whose unknown space is free otherwise.

    Raises
    ------
    WorldError
        When the file cannot be read, is not YAML, or has a malformed field.

    """
    path = Path(path)
    if path.suffix.lower() in ('.bt', '.ot'):
        spec = load_octomap(path, unknown_is_occupied=unknown_is_occupied)
        return with_overrides(spec, **overrides)
    if path.suffix.lower() in MAP_SUFFIXES:
        return with_overrides(load_3dmap(path), **overrides)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise WorldError(f'{path}: cannot read the world file: {exc.strerror or exc}') from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise WorldError(f'{path}: not valid YAML: {exc}') from exc
    return with_overrides(parse_world(data, source=str(path)), **overrides)
