"""
RViz markers of what the planner sees: the world's obstacles, the path, start and goal.

:func:`world_markers` and :func:`obstacle_markers` build the MarkerArray (a voxel world of
many cells in coarser cubes, :func:`display_cubes`); :class:`MarkerPublisher` keeps the
obstacles' markers of the world in use and publishes ``~/markers``.
"""

from geometry_msgs.msg import Point
import numpy as np
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .conversions import rpy_to_quaternion
from ..core.collision.terrain import TerrainField
from ..core.world.obstacles import families

# a solid's marker shape (core.world.obstacles.MarkerShape) as a Marker type
SHAPES = {'cube': Marker.CUBE, 'sphere': Marker.SPHERE, 'cylinder': Marker.CYLINDER}


class MarkerPublisher:
    """
    Publishes ``~/markers`` of a node; the obstacles' markers are built once per world.

    ``settings()`` returns ``(frame_id, max_marker_cubes)``; ``now()`` a stamp.
    """

    def __init__(self, publisher, settings, now, logger, quiet):
        self.publisher = publisher
        self.settings = settings
        self.now = now
        self.log = logger
        self.quiet = quiet                       # True: failures are not logged (shutdown)
        self._cached = None                      # (WorldSpec, frame, cap, [Marker])

    def publish(self, spec, path=None, start=None, goal=None, shade=None):
        """Publish the world's obstacles, and a path, start and goal if given (``shade``)."""
        try:
            frame, cap = self.settings()
            cached = self._cached
            if cached is None or cached[0] is not spec or cached[1:3] != (frame, cap):
                bmin, bmax = np.asarray(spec.bounds_min), np.asarray(spec.bounds_max)
                fields_ = [TerrainField(o, bmin[:2], bmax[:2], spec.resolution)
                           for o in families(spec.obstacles).surfaces]
                cached = (spec, frame, cap, obstacle_markers(spec, fields_, frame, self.now(),
                                                             cap))
                self._cached = cached
            self.publisher.publish(world_markers(spec, (), frame, self.now(), path=path,
                                                 start=start, goal=goal, obstacles=cached[3],
                                                 shade=shade))
        except Exception as exc:  # noqa: BLE001 - markers are best effort
            if not self.quiet():
                self.log.warning(f'markers not published: {exc}')


def _marker(ns, mid, mtype, frame_id, stamp, rgba):
    m = Marker()
    m.header.frame_id = frame_id
    m.header.stamp = stamp
    m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
    m.pose.orientation.w = 1.0
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    return m


def _set_pose(m, centre, rpy=(0.0, 0.0, 0.0)):
    m.pose.position = Point(x=float(centre[0]), y=float(centre[1]), z=float(centre[2]))
    x, y, z, w = rpy_to_quaternion(*rpy)
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z = x, y, z
    m.pose.orientation.w = w


def world_markers(spec, terrains, frame_id, stamp, path=None, start=None, goal=None,
                  obstacles=None, shade=None):
    """
    Return a MarkerArray of what the planner saw: obstacles, path, start and goal.

    ``terrains`` are the collision world's TerrainField meshes (drawn as triangle lists);
    ``obstacles`` may pass the result of :func:`obstacle_markers` built earlier.  The array
    starts with DELETEALL so that stale markers vanish.  ``shade`` = (the distance of every
    path vertex from the obstacles, the robot radius, robot radius + clearance) colours the
    path by its clearance: red at the robot radius, through yellow, green from the radius
    plus the preferred clearance on (plus one grid step when the clearance is 0).
    """
    out = MarkerArray()
    clear = Marker()
    clear.action = Marker.DELETEALL
    clear.header.frame_id = frame_id
    out.markers.append(clear)
    out.markers.extend(obstacles if obstacles is not None
                       else obstacle_markers(spec, terrains, frame_id, stamp))
    if path is not None and len(path) > 1:
        m = _marker('path', 0, Marker.LINE_STRIP, frame_id, stamp, (0.9, 0.1, 0.2, 1.0))
        m.scale.x = 0.1 * spec.resolution + 0.02
        m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in path]
        if shade is not None:
            m.colors = clearance_colors(*shade, spec.resolution)
        out.markers.append(m)
    for ns, p, rgba in (('start', start, (0.1, 0.8, 0.2, 1.0)), ('goal', goal,
                                                                 (0.1, 0.3, 0.9, 1.0))):
        if p is not None:
            m = _marker(ns, 0, Marker.SPHERE, frame_id, stamp, rgba)
            _set_pose(m, p)
            m.scale.x = m.scale.y = m.scale.z = 0.5 * spec.resolution + 0.1
            out.markers.append(m)
    return out


def clearance_colors(distances, radius: float, preferred: float, step: float):
    """Return a colour a distance: red at ``radius``, yellow half-way, green at ``preferred``."""
    top = preferred if preferred > radius else radius + step
    t = np.clip((np.asarray(distances, float) - radius) / (top - radius), 0.0, 1.0)
    return [ColorRGBA(r=float(min(1.0, 2.0 - 2.0 * v)), g=float(min(1.0, 2.0 * v)), b=0.1,
                      a=1.0) for v in t]


def display_cubes(centers, size: float, max_cubes: int):
    """
    Return (centres, edge) of at most ``max_cubes`` cubes that cover the given cells.

    Cells beyond the cap are shown in blocks of 2^k x 2^k x 2^k cells on the lattice of
    multiples of the block edge, a block drawn where any of its cells is occupied (a view at
    least as big as the obstacles; planning always uses the cells themselves).
    """
    c = np.asarray(centers, dtype=float).reshape(-1, 3)
    edge = float(size)
    while len(c) > max_cubes:
        edge *= 2.0
        k = np.floor(c / edge).astype(np.int64)
        lo = k.min(axis=0)
        dims = tuple(int(v) for v in k.max(axis=0) - lo + 1)
        flat = np.unique(np.ravel_multi_index(tuple((k - lo).T), dims))
        c = (np.stack(np.unravel_index(flat, dims), axis=1) + lo + 0.5) * edge
    return c, edge


def obstacle_markers(spec, terrains, frame_id, stamp, max_cubes: int = 20_000):
    """
    Return the markers of a world's obstacles (namespaces obstacles and terrain).

    A voxel entry of more than ``max_cubes`` cells is drawn in coarser cubes
    (:func:`display_cubes`): building its list of points is Python work per cube.
    """
    out = []
    grey = (0.6, 0.6, 0.65, 0.8)
    fam = families(spec.obstacles)
    for obs in fam.solids:                      # each solid gives its own shape
        shape = obs.marker()
        m = _marker('obstacles', len(out), SHAPES[shape.shape], frame_id, stamp, grey)
        _set_pose(m, shape.center, shape.rpy)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in shape.scale)
        out.append(m)
    for obs in fam.cells:
        m = _marker('obstacles', len(out), Marker.CUBE_LIST, frame_id, stamp, grey)
        centers, edge = display_cubes(obs.centers, obs.size, max_cubes)
        m.scale.x = m.scale.y = m.scale.z = edge
        m.points = [Point(x=x, y=y, z=z) for x, y, z in centers.tolist()]
        out.append(m)
    mid = len(out)
    for field in terrains:
        m = _marker('terrain', mid, Marker.TRIANGLE_LIST, frame_id, stamp, (0.45, 0.6, 0.35, 1))
        m.scale.x = m.scale.y = m.scale.z = 1.0
        m.points = _terrain_triangles(field, spec)
        out.append(m)
        mid += 1
    return out


def _terrain_triangles(field, spec):
    xs = field.origin[0] + field.spacing * np.arange(field.shape[0])
    ys = field.origin[1] + field.spacing * np.arange(field.shape[1])
    ix = np.flatnonzero((xs >= spec.bounds_min[0] - 1e-9) & (xs <= spec.bounds_max[0] + 1e-9))
    iy = np.flatnonzero((ys >= spec.bounds_min[1] - 1e-9) & (ys <= spec.bounds_max[1] + 1e-9))
    h = field.surface
    pts = []
    for i in ix[:-1]:
        for j in iy[:-1]:
            c = {(a, b): Point(x=float(xs[i + a]), y=float(ys[j + b]),
                               z=float(max(h[i + a, j + b], spec.bounds_min[2])))
                 for a in (0, 1) for b in (0, 1)}
            pts += [c[0, 0], c[1, 0], c[1, 1], c[0, 0], c[1, 1], c[0, 1]]
    return pts
