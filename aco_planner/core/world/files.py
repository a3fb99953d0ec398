"""
Reading world files of every kind: world YAML, MovingAI ``.3dmap``, OctoMap ``.bt``/``.ot``.

:func:`load_world` chooses the reader by the file's suffix.  It sits above both
:mod:`aco_planner.core.world.spec` (the YAML schema and the world types) and
:mod:`aco_planner.core.world.mapfiles` (the map formats), so neither imports the other back.

Every file is opened through :func:`read_regular` (or checked by :func:`check_regular` where a
library opens it by name): regular files only, of at most ``max_bytes``; a device, a FIFO, a
socket or a directory is refused by its kind, without a byte read and without blocking.  No
error message quotes the file: it names the file, the kind of problem and, for YAML, the
line and column (docs/reliability.md).
"""

from pathlib import Path

import yaml

from .mapfiles import load_3dmap, load_octomap
from .reading import check_regular, MAX_FILE_BYTES, read_regular
from .spec import MAP_SUFFIXES, parse_world, with_overrides, WorldError, WorldSpec

__all__ = ['check_regular', 'load_world', 'MAX_FILE_BYTES', 'read_regular']


def _yaml_error(path, exc) -> WorldError:
    """Return the WorldError of a YAML error: where it is, never what the file holds."""
    mark = getattr(exc, 'problem_mark', None) or getattr(exc, 'context_mark', None)
    if mark is not None:
        return WorldError(f'{path}: not valid YAML: a syntax error at line {mark.line + 1}, '
                          f'column {mark.column + 1}')
    return WorldError(f'{path}: not valid YAML ({type(exc).__name__})')


def load_world(path, *, unknown_is_occupied: bool = False, max_bytes: int = MAX_FILE_BYTES,
               **overrides) -> WorldSpec:
    """
    Read and validate a world file: world YAML (safe loader only), a ``.3dmap``, an OctoMap.

    ``overrides`` (``resolution``, ``robot_radius``, ``bounds_min``, ``bounds_max``) replace
    the file's values (:func:`with_overrides`); ``unknown_is_occupied`` applies to OctoMap
    files (``.bt``, ``.ot``), whose unknown space is free otherwise.  ``max_bytes`` caps the
    file's size (the node's ``max_world_file_mb``); only regular files are read.

    Raises
    ------
    WorldError
        When the file cannot be read, is not a regular file, is too big, is not YAML, or has
        a malformed field; the message names the file and the field or line, never the
        file's contents.

    """
    path = Path(path)
    if path.suffix.lower() in ('.bt', '.ot'):
        spec = load_octomap(path, unknown_is_occupied=unknown_is_occupied, max_bytes=max_bytes)
        return with_overrides(spec, **overrides)
    if path.suffix.lower() in MAP_SUFFIXES:
        return with_overrides(load_3dmap(path, max_bytes=max_bytes), **overrides)
    data = read_regular(path, max_bytes)
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError:
        raise WorldError(f'{path}: not a world file (not UTF-8 text)') from None
    del data
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise _yaml_error(path, exc) from None
    except RecursionError:
        raise WorldError(f'{path}: not a world file (nested too deeply)') from None
    return with_overrides(parse_world(doc, source=str(path)), **overrides)
