"""
The obstacles of a world, each answering for itself.

An obstacle belongs to one of three families, by the engine that holds it:

``solid``
    A shape of its own (:class:`Box`, :class:`Sphere`, :class:`Cylinder`): it gives its
    bounds, its FCL geometry and pose, the description of its analytic pre-screen (or
    None), its exact distance from points, its marker; the collision world holds it as one
    FCL object.  A new shape (an ellipsoid, a mesh) is one more :class:`Solid` subclass
    here, and every part of the planner takes it.
``cells``
    Occupied cubes (:class:`Voxels`): the exact bitmap engine when they lie on a lattice,
    one FCL box a cell otherwise.
``surface``
    A height field below which all is solid (:class:`Terrain`): the raised-mesh engine.

Every part that reads obstacles (the collision world, the clearance's field and report, the
memory budget, the markers) takes them by family from :func:`families`, so that none asks an
obstacle what kind it is.
"""

from dataclasses import dataclass
import math
from typing import NamedTuple, Tuple

import fcl
import numpy as np

Vec3 = Tuple[float, float, float]


def rpy_to_matrix(rpy):
    """Return the rotation matrix of roll, pitch, yaw [rad] (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


class MarkerShape(NamedTuple):
    """A solid's marker, free of ROS: ``shape`` cube, sphere or cylinder; its pose; scale [m]."""

    shape: str
    center: Vec3
    rpy: Vec3
    scale: Vec3


class Prescreen(NamedTuple):
    """
    A solid's analytic pre-screen: ``kind`` 'sphere' or 'box' (an oriented box, or a cylinder).

    ``center`` and ``rotation``; ``half`` the box's half edges (a cylinder's bounding box);
    ``inner`` the half edges of a box inside the shape (its own for a box); ``cylinder``
    whether the shape is the cylinder in that box; ``radius`` a sphere's.
    """

    kind: str
    center: np.ndarray
    rotation: np.ndarray = np.eye(3)
    half: np.ndarray = np.zeros(3)
    inner: np.ndarray = np.zeros(3)
    cylinder: bool = False
    radius: float = 0.0


class Solid:
    """A solid obstacle (module docstring): what every solid answers."""

    family = 'solid'

    def bounds(self):
        """Return the axis-aligned box (lo, hi) [m] that holds the solid."""
        raise NotImplementedError

    def fcl_geometry(self):
        """Return ``(geometry, rotation, centre)``: the FCL geometry and its pose."""
        raise NotImplementedError

    def prescreen(self):
        """Return the :class:`Prescreen` of the solid, or None (FCL decides alone)."""
        return None

    def distance(self, pts) -> np.ndarray:
        """Return the exact distance [m] from points (N, 3) to the solid (0 inside)."""
        raise NotImplementedError

    def marker(self) -> MarkerShape:
        """Return the solid's marker."""
        raise NotImplementedError


class _Oriented(Solid):
    """A solid of a centre, a rotation and local half extents (a box, a cylinder)."""

    def _half(self) -> np.ndarray:
        raise NotImplementedError

    def bounds(self):
        """Return the box of the rotated half extents around the centre."""
        c = np.asarray(self.center, float)
        ext = np.abs(rpy_to_matrix(self.rpy)) @ self._half()
        return c - ext, c + ext

    def _local(self, pts):
        pts = np.asarray(pts, dtype=float).reshape(-1, 3)
        return np.abs((pts - np.asarray(self.center, float)) @ rpy_to_matrix(self.rpy))


@dataclass(frozen=True)
class Box(_Oriented):
    """An oriented box: centre [m], edge lengths [m], roll-pitch-yaw [rad]."""

    center: Vec3
    size: Vec3
    rpy: Vec3 = (0.0, 0.0, 0.0)

    def _half(self):
        return 0.5 * np.asarray(self.size, float)

    def fcl_geometry(self):
        """Return an FCL box and its pose."""
        return (fcl.Box(*self.size), rpy_to_matrix(self.rpy), np.asarray(self.center, float))

    def prescreen(self):
        """Return the box itself."""
        half = self._half()
        return Prescreen('box', np.asarray(self.center, float), rpy_to_matrix(self.rpy), half,
                         half)

    def distance(self, pts):
        """Return the distance from the box's faces (0 inside)."""
        return np.linalg.norm(np.maximum(self._local(pts) - self._half(), 0.0), axis=1)

    def marker(self):
        """Return a cube of the box's edges."""
        return MarkerShape('cube', self.center, self.rpy, tuple(float(v) for v in self.size))


@dataclass(frozen=True)
class Sphere(Solid):
    """A sphere: centre [m] and radius [m]."""

    center: Vec3
    radius: float

    def bounds(self):
        """Return the sphere's cube."""
        c = np.asarray(self.center, float)
        return c - self.radius, c + self.radius

    def fcl_geometry(self):
        """Return an FCL sphere and its pose."""
        return fcl.Sphere(self.radius), np.eye(3), np.asarray(self.center, float)

    def prescreen(self):
        """Return the sphere itself."""
        return Prescreen('sphere', np.asarray(self.center, float), radius=float(self.radius))

    def distance(self, pts):
        """Return the distance from the sphere's surface (0 inside)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 3)
        return np.maximum(np.linalg.norm(pts - np.asarray(self.center, float), axis=1)
                          - self.radius, 0.0)

    def marker(self):
        """Return a sphere of the diameter."""
        d = 2.0 * float(self.radius)
        return MarkerShape('sphere', self.center, (0.0, 0.0, 0.0), (d, d, d))


@dataclass(frozen=True)
class Cylinder(_Oriented):
    """A cylinder along its local z axis: centre [m], radius [m], height [m], rpy [rad]."""

    center: Vec3
    radius: float
    height: float
    rpy: Vec3 = (0.0, 0.0, 0.0)

    def _half(self):
        return np.array([self.radius, self.radius, 0.5 * self.height])

    def fcl_geometry(self):
        """Return an FCL cylinder and its pose."""
        return (fcl.Cylinder(self.radius, self.height), rpy_to_matrix(self.rpy),
                np.asarray(self.center, float))

    def prescreen(self):
        """Return the cylinder in its box, the box inscribed in it inside."""
        inner = np.array([self.radius / math.sqrt(2.0)] * 2 + [0.5 * self.height])
        return Prescreen('box', np.asarray(self.center, float), rpy_to_matrix(self.rpy),
                         self._half(), inner, cylinder=True)

    def distance(self, pts):
        """Return the distance from the cylinder's surface (0 inside)."""
        local = self._local(pts)
        radial = np.maximum(np.hypot(local[:, 0], local[:, 1]) - self.radius, 0.0)
        axial = np.maximum(local[:, 2] - 0.5 * self.height, 0.0)
        return np.hypot(radial, axial)

    def marker(self):
        """Return a cylinder of the diameter and height."""
        d = 2.0 * float(self.radius)
        return MarkerShape('cylinder', self.center, self.rpy, (d, d, float(self.height)))


@dataclass(frozen=True)
class Peak:
    """One Gaussian peak of a terrain: centre (x, y) [m], height [m], sigma [m]."""

    center: Tuple[float, float]
    height: float
    sigma: float


@dataclass(frozen=True)
class Terrain:
    """A Gaussian-peak terrain; heights below ``floor`` [m] are taken as 0 (a surface)."""

    peaks: Tuple[Peak, ...]
    floor: float = 0.5
    family = 'surface'

    def height(self, x, y):
        """Return h(x, y) [m] for scalars or arrays (the floor applied)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        h = np.zeros(np.broadcast(x, y).shape)
        for p in self.peaks:
            r2 = (x - p.center[0]) ** 2 + (y - p.center[1]) ** 2
            h = h + p.height * np.exp(-r2 / (2.0 * p.sigma ** 2))
        return np.where(h < self.floor, 0.0, h)

    def samples(self, lo_xy, hi_xy, spacing: float) -> np.ndarray:
        """Return points (N, 3) of the surface on a lattice of ``spacing`` [m] over lo..hi."""
        nx = int(math.ceil((hi_xy[0] - lo_xy[0]) / spacing - 1e-9)) + 1
        ny = int(math.ceil((hi_xy[1] - lo_xy[1]) / spacing - 1e-9)) + 1
        xs = lo_xy[0] + spacing * np.arange(nx)
        ys = lo_xy[1] + spacing * np.arange(ny)
        x, y = np.meshgrid(xs, ys, indexing='ij')
        return np.stack([x.ravel(), y.ravel(), self.height(x, y).ravel()], axis=1)


@dataclass(frozen=True)
class Voxels:
    """Occupied cubic cells: their centres [m] (an (N, 3) array) and edge length [m]."""

    centers: np.ndarray
    size: float
    family = 'cells'

    def __eq__(self, other):
        """Compare by value (the centres are an array)."""
        return (isinstance(other, Voxels) and self.size == other.size
                and np.array_equal(self.centers, other.centers))

    def __hash__(self):
        """Hash by edge length and cell count."""
        return hash((self.size, len(self.centers)))

    def centres(self) -> np.ndarray:
        """Return the centre of every cell [m], an (N, 3) float array."""
        return np.asarray(self.centers, float).reshape(-1, 3)


class Families(NamedTuple):
    """A world's obstacles by family, each in the order of the world."""

    solids: tuple
    cells: tuple
    surfaces: tuple


def families(obstacles) -> Families:
    """Group obstacles by family (module docstring), each in the order given."""
    got = {'solid': [], 'cells': [], 'surface': []}
    for obs in obstacles:
        got[obs.family].append(obs)
    return Families(tuple(got['solid']), tuple(got['cells']), tuple(got['surface']))


def unit_cells_only(obstacles) -> bool:
    """Whether every obstacle is unit cubes centred on integer points (a MovingAI map's)."""
    fam = families(obstacles)
    return not (fam.solids or fam.surfaces) and all(
        o.size == 1.0 and not np.any(np.asarray(o.centers) % 1.0) for o in fam.cells)
