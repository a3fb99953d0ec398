"""
World description: the YAML file that the CLI, the node and the tests all read.

A world file holds the planning volume and the obstacles in it::

    frame_id: map
    bounds: {min: [0, 0, 0], max: [20, 20, 20]}   # [m]
    resolution: 1.0                              # grid spacing [m]
    robot_radius: 0.0                            # [m]
    start: [0, 10, 0]                            # optional [m]
    goal: [20, 8, 0]                             # optional [m]
    obstacles:
      - {type: box, center: [x, y, z], size: [sx, sy, sz], rpy: [r, p, y]}
      - {type: sphere, center: [x, y, z], radius: r}
      - {type: cylinder, center: [x, y, z], radius: r, height: h, rpy: [r, p, y]}
      - {type: terrain, floor: 0.5, peaks: [{center: [x, y], height: h, sigma: s}]}
      - {type: voxels, size: e, centers: [[x, y, z], ...]}

Terrain is the sum of Gaussian peaks, h(x, y) = sum height * exp(-((x-cx)^2 + (y-cy)^2) /
(2 sigma^2)), with heights below ``floor`` taken as 0; everything below the surface is solid
and a point is free when z >= h(x, y), so the ground itself is walkable.

Every error is a :class:`WorldError` whose message names the file and the field.
"""

from dataclasses import dataclass, field, replace
import math
from pathlib import Path
import re
from typing import Optional, Tuple, Union

import numpy as np

from .obstacles import Box, Cylinder, Peak, Sphere, Terrain, Vec3, Voxels

# (the obstacles live in obstacles.py; their names stay importable from here)
__all__ = ['Box', 'bundled_world_path', 'Cylinder', 'Obstacle', 'parse_world', 'Peak', 'Sphere',
           'Terrain', 'Vec3', 'Voxels', 'with_overrides', 'world_file_path', 'WorldError',
           'WorldSpec']


class WorldError(ValueError):
    """A world description that cannot be used; the message names the source and field."""


Obstacle = Union[Box, Sphere, Cylinder, Terrain, Voxels]


@dataclass(frozen=True)
class WorldSpec:
    """A validated world: planning volume, robot radius, optional start/goal, obstacles."""

    bounds_min: Vec3
    bounds_max: Vec3
    resolution: float
    robot_radius: float = 0.0
    frame_id: str = 'map'
    start: Optional[Vec3] = None
    goal: Optional[Vec3] = None
    obstacles: Tuple[Obstacle, ...] = field(default_factory=tuple)
    source: str = '<world>'

    def contains(self, point) -> bool:
        """Return True when ``point`` [m] (3 numbers) lies inside the bounds (inclusive)."""
        p = point.tolist() if isinstance(point, np.ndarray) else [float(v) for v in point]
        if len(p) != 3:
            return False
        (x, y, z), lo, hi = p, self.bounds_min, self.bounds_max
        return (lo[0] - 1e-9 <= x <= hi[0] + 1e-9 and lo[1] - 1e-9 <= y <= hi[1] + 1e-9
                and lo[2] - 1e-9 <= z <= hi[2] + 1e-9)


_TOP_KEYS = {'frame_id', 'bounds', 'resolution', 'robot_radius', 'start', 'goal', 'obstacles'}
_OBSTACLE_KEYS = {
    'box': ({'type', 'center', 'size'}, {'rpy'}),
    'sphere': ({'type', 'center', 'radius'}, set()),
    'cylinder': ({'type', 'center', 'radius', 'height'}, {'rpy'}),
    'terrain': ({'type', 'peaks'}, {'floor'}),
    'voxels': ({'type', 'size', 'centers'}, set()),
}


_IDENTIFIER = re.compile(r'[A-Za-z_][A-Za-z0-9_]{0,63}')


def _kind_of(value) -> str:
    """Name a value by its YAML kind only (a message never quotes the file)."""
    kinds = {dict: 'a mapping', list: 'a list', str: 'a string', bool: 'a boolean',
             type(None): 'nothing', int: 'a number', float: 'a number'}
    return kinds.get(type(value), 'another value')


def _unknown_keys(keys) -> str:
    """Name unknown keys that are plain identifiers, count the others (never quote them)."""
    plain = sorted(k for k in keys if isinstance(k, str) and _IDENTIFIER.fullmatch(k))
    others = len(keys) - len(plain)
    parts = [f'unknown key(s) {plain}'] if plain else []
    if others:
        parts.append(f'{others} unknown key(s) that are not plain identifiers (not shown)')
    return '; '.join(parts)


class _Reader:
    """Typed field access that raises WorldError naming the source and the field."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, why: str):
        raise WorldError(f'{self.source}: field {where!r}: {why}')

    def number(self, value, where, *, positive=False, non_negative=False):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(where, f'expected a number, got {_kind_of(value)}')
        value = float(value)
        if not math.isfinite(value):
            self.fail(where, 'must be finite')
        if positive and value <= 0.0:
            self.fail(where, 'must be > 0')
        if non_negative and value < 0.0:
            self.fail(where, 'must be >= 0')
        return value

    def vector(self, value, where, n, **kw):
        if not isinstance(value, (list, tuple)) or len(value) != n:
            self.fail(where, f'expected a list of {n} numbers, got {_kind_of(value)}')
        return tuple(self.number(v, f'{where}[{i}]', **kw) for i, v in enumerate(value))

    def mapping(self, value, where, required, optional):
        if not isinstance(value, dict):
            self.fail(where, f'expected a mapping, got {type(value).__name__}')
        keys = set(value)
        unknown = keys - required - optional
        if unknown:
            self.fail(where, f'{_unknown_keys(unknown)}; allowed: {sorted(required | optional)}')
        missing = sorted(required - keys)
        if missing:
            self.fail(where, f'missing key(s) {missing}')
        return value


def parse_world(data, source: str = '<world>') -> WorldSpec:
    """
    Validate a world given as a mapping (e.g. parsed YAML) and return a WorldSpec.

    Parameters
    ----------
    data : dict
        The world description (see the module docstring).
    source : str
        The name used in error messages, normally the file path.

    Raises
    ------
    WorldError
        With the source and the field when anything is malformed.

    Examples
    --------
    >>> w = parse_world({'bounds': {'min': [0, 0, 0], 'max': [4, 4, 4]}, 'resolution': 1})
    >>> w.bounds_max, w.resolution
    ((4.0, 4.0, 4.0), 1.0)

    """
    rd = _Reader(source)
    if data is None:
        rd.fail('<root>', 'the file is empty')
    rd.mapping(data, '<root>', {'bounds', 'resolution'}, _TOP_KEYS - {'bounds', 'resolution'})
    bounds = rd.mapping(data['bounds'], 'bounds', {'min', 'max'}, set())
    bmin = rd.vector(bounds['min'], 'bounds.min', 3)
    bmax = rd.vector(bounds['max'], 'bounds.max', 3)
    for a in range(3):
        if bmax[a] <= bmin[a]:
            rd.fail(f'bounds.max[{a}]', f'must be > bounds.min[{a}]')
    resolution = rd.number(data['resolution'], 'resolution', positive=True)
    radius = rd.number(data.get('robot_radius', 0.0), 'robot_radius', non_negative=True)
    _check_radius(rd, radius, bmin, bmax)
    frame_id = data.get('frame_id', 'map')
    if not isinstance(frame_id, str) or not frame_id:
        rd.fail('frame_id', f'expected a non-empty string, got {_kind_of(frame_id)}')
    ends = {}
    for key in ('start', 'goal'):
        if data.get(key) is not None:
            p = rd.vector(data[key], key, 3)
            if not all(bmin[a] - 1e-9 <= p[a] <= bmax[a] + 1e-9 for a in range(3)):
                rd.fail(key, 'lies outside the bounds')
            ends[key] = p
    raw_obstacles = data.get('obstacles') or []
    if not isinstance(raw_obstacles, list):
        rd.fail('obstacles', f'expected a list, got {type(raw_obstacles).__name__}')
    obstacles = tuple(_parse_obstacle(rd, o, f'obstacles[{i}]')
                      for i, o in enumerate(raw_obstacles))
    return WorldSpec(bounds_min=bmin, bounds_max=bmax, resolution=resolution,
                     robot_radius=radius, frame_id=frame_id, start=ends.get('start'),
                     goal=ends.get('goal'), obstacles=obstacles, source=source)


def _check_radius(rd: _Reader, radius, bmin, bmax):
    """Refuse a robot wider than the diagonal of the bounds: it fits nowhere in them."""
    diagonal = math.dist(bmin, bmax)
    if radius > diagonal:
        rd.fail('robot_radius', f'must be <= the diagonal of the bounds ({diagonal:.6g} m)')


def _parse_obstacle(rd: _Reader, o, where: str) -> Obstacle:
    if not isinstance(o, dict):
        rd.fail(where, f'expected a mapping, got {type(o).__name__}')
    kind = o.get('type')
    if not isinstance(kind, str) or kind not in _OBSTACLE_KEYS:
        rd.fail(f'{where}.type', f'expected one of {sorted(_OBSTACLE_KEYS)}')
    required, optional = _OBSTACLE_KEYS[kind]
    rd.mapping(o, where, required, optional)
    if kind == 'box':
        return Box(center=rd.vector(o['center'], f'{where}.center', 3),
                   size=rd.vector(o['size'], f'{where}.size', 3, positive=True),
                   rpy=rd.vector(o.get('rpy', [0, 0, 0]), f'{where}.rpy', 3))
    if kind == 'sphere':
        return Sphere(center=rd.vector(o['center'], f'{where}.center', 3),
                      radius=rd.number(o['radius'], f'{where}.radius', positive=True))
    if kind == 'cylinder':
        return Cylinder(center=rd.vector(o['center'], f'{where}.center', 3),
                        radius=rd.number(o['radius'], f'{where}.radius', positive=True),
                        height=rd.number(o['height'], f'{where}.height', positive=True),
                        rpy=rd.vector(o.get('rpy', [0, 0, 0]), f'{where}.rpy', 3))
    if kind == 'terrain':
        peaks_raw = o['peaks']
        if not isinstance(peaks_raw, list):
            rd.fail(f'{where}.peaks', f'expected a list, got {type(peaks_raw).__name__}')
        peaks = []
        for i, p in enumerate(peaks_raw):
            pw = f'{where}.peaks[{i}]'
            rd.mapping(p, pw, {'center', 'height', 'sigma'}, set())
            peak = Peak(center=rd.vector(p['center'], f'{pw}.center', 2),
                        height=rd.number(p['height'], f'{pw}.height', non_negative=True),
                        sigma=rd.number(p['sigma'], f'{pw}.sigma', positive=True))
            # the collision world bounds the terrain by its curvature height / sigma^2
            if peak.sigma ** 2 == 0.0 or not math.isfinite(peak.height / peak.sigma ** 2):
                rd.fail(f'{pw}.sigma', 'too small for the height: the curvature '
                        'height / sigma^2 is not a finite number')
            peaks.append(peak)
        if not math.isfinite(sum(p.height for p in peaks)):
            rd.fail(f'{where}.peaks', 'the sum of the peak heights is not a finite number')
        floor = rd.number(o.get('floor', 0.5), f'{where}.floor', non_negative=True)
        return Terrain(peaks=tuple(peaks), floor=floor)
    size = rd.number(o['size'], f'{where}.size', positive=True)
    centers = o['centers']
    if not isinstance(centers, list):
        rd.fail(f'{where}.centers', f'expected a list of [x, y, z], got {type(centers).__name__}')
    pts = np.array([rd.vector(c, f'{where}.centers[{i}]', 3) for i, c in enumerate(centers)],
                   dtype=float).reshape(-1, 3)
    return Voxels(centers=pts, size=size)


MAP_SUFFIXES = ('.3dmap', '.bt', '.ot')        # voxel map files read by core.world.mapfiles
WORLD_SUFFIXES = ('.yaml', '.yml') + MAP_SUFFIXES


def world_file_path(name: str) -> Path:
    """Return the path of ``world_file``: a bundled world's name, or a file's path."""
    if '/' in name or Path(name).suffix.lower() in WORLD_SUFFIXES:
        return Path(name)
    return bundled_world_path(name)


def with_overrides(spec: WorldSpec, *, resolution=None, robot_radius=None, bounds_min=None,
                   bounds_max=None) -> WorldSpec:
    """
    Return ``spec`` with the planning resolution, robot radius or bounds replaced.

    The command line's ``--resolution``, ``--robot-radius``, ``--bounds-min`` and
    ``--bounds-max`` (and the node's parameters for map files) override the file's values;
    the result is validated like a world file, errors naming the source and the field.
    """
    rd = _Reader(spec.source)
    changes = {}
    if resolution is not None:
        changes['resolution'] = rd.number(resolution, 'resolution', positive=True)
    if robot_radius is not None:
        changes['robot_radius'] = rd.number(robot_radius, 'robot_radius', non_negative=True)
    if bounds_min is not None:
        changes['bounds_min'] = rd.vector(list(bounds_min), 'bounds.min', 3)
    if bounds_max is not None:
        changes['bounds_max'] = rd.vector(list(bounds_max), 'bounds.max', 3)
    if not changes:
        return spec
    out = replace(spec, **changes)
    for a in range(3):
        if out.bounds_max[a] <= out.bounds_min[a]:
            rd.fail(f'bounds.max[{a}]', f'must be > bounds.min[{a}]')
    _check_radius(rd, out.robot_radius, out.bounds_min, out.bounds_max)
    for key in ('start', 'goal'):
        p = getattr(out, key)
        if p is not None and not out.contains(p):
            out = replace(out, **{key: None})       # the file's own start/goal fell outside
    return out


def bundled_world_path(name: str = 'paper_terrain') -> Path:
    """Return the path of a world shipped in ``config/worlds`` (source tree or install)."""
    here = Path(__file__).resolve().parent
    candidates = [here.parents[2] / 'config' / 'worlds' / f'{name}.yaml']  # the source tree
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory('aco_planner'))
                          / 'config' / 'worlds' / f'{name}.yaml')
    except Exception:  # noqa: BLE001 - ament index absent or package not installed
        pass
    for c in candidates:
        if c.is_file():
            return c
    looked = [str(c) for c in candidates]
    raise WorldError(f'bundled world {name!r} not found (looked in {looked})')
