"""
Collision world: every FCL call of aco_planner lives in this module.

Obstacles become FCL objects in a broadphase manager (``DynamicAABBTreeCollisionManager``):
boxes, spheres and cylinders as FCL primitives, voxels as boxes, and a terrain as the exact
union of convex vertical prisms, one under each triangle of its height mesh, so that points
below the surface are solid (an FCL triangle mesh alone only reports surface crossings).

The robot is a sphere of ``robot_radius`` at a point and a capsule of that radius swept along
a segment.  Batch queries (:meth:`CollisionWorld.segments_free`) give the same answers as
one-by-one ``fcl.collide`` calls (:meth:`CollisionWorld.segments_free_reference`) but first
apply pre-screens that are exact (:mod:`aco_planner.core.collision.prescreens`).  Voxels on
a lattice are decided without FCL, by the occupancy bitmap of
:mod:`aco_planner.core.collision.voxelgrid`; FCL stays their reference.  For the other obstacles:

* an occupancy count of the obstacles' axis-aligned boxes (a summed-volume table): a capsule
  whose bounding box meets no obstacle's bounding box is free;
* for a terrain, capsules higher than the highest mesh vertex under their (x, y) box are
  free (a 2D range-maximum table), and an analytic test of the segment against the
  piecewise-linear height mesh decides the rest: both are linear on each triangle, so the
  segment is below the surface somewhere iff it is below at a triangle-edge crossing or an
  endpoint.  With a zero radius that is the answer; with a radius, segments below the surface
  collide and only those above it go to FCL.

The terrain surface is lowered by ``TERRAIN_CONTACT_EPS``
(:mod:`aco_planner.core.collision.terrain`) so that a point lying on the ground (z = h) is free,
as the world format requires, while FCL counts touching as contact.
"""

import math
import threading

import fcl
import numpy as np

from .prescreens import Bins, BoxCountTable, BoxShape, SphereShape
from .terrain import spacing_for_radius, terrain_prisms, TerrainField
from .voxelgrid import LATTICE_TOL, VoxelGrid
from ..world.mapfiles import leaf_cells
from ..world.obstacles import families
from ..world.spec import WorldSpec

REFERENCE_CONTACT = 1e-5    # [m] segments_free_reference: fcl.distance of a real contact


def _segment_rotations(d):
    """
    Quaternions (w, x, y, z) turning the z axis onto each unit direction of ``d`` (N, 3).

    A capsule is symmetric, so directions are flipped to dz >= 0, which avoids the singular
    case d = -z.
    """
    d = np.where((d[:, 2:3] < 0.0), -d, d)
    q = np.stack([1.0 + d[:, 2], -d[:, 1], d[:, 0], np.zeros(len(d))], axis=1)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


class CollisionWorld:
    """
    FCL collision world of a :class:`~aco_planner.core.world.spec.WorldSpec` with a robot radius.

    Parameters
    ----------
    spec : WorldSpec
        The validated world.
    robot_radius : float, optional
        Overrides ``spec.robot_radius`` [m].
    terrain_spacing : float, optional
        Lattice spacing of terrain height meshes [m]; defaults to ``spec.resolution``.

    Examples
    --------
    >>> from aco_planner.core.world.spec import parse_world
    >>> w = CollisionWorld(parse_world({'bounds': {'min': [0, 0, 0], 'max': [4, 4, 4]},
    ...     'resolution': 1, 'obstacles': [{'type': 'box', 'center': [2, 2, 2],
    ...     'size': [1, 1, 1]}]}))
    >>> w.points_free([[2, 2, 2], [0, 0, 0]]).tolist()
    [False, True]

    """

    def __init__(self, spec: WorldSpec, robot_radius=None, terrain_spacing=None):
        self.spec = spec
        self.radius = float(spec.robot_radius if robot_radius is None else robot_radius)
        if self.radius < 0 or not math.isfinite(self.radius):
            raise ValueError(f'robot_radius must be finite and >= 0, got {self.radius}')
        spacing = float(terrain_spacing or spec.resolution)
        self._spacing = spacing
        self._clear_worlds = {}    # clearance -> a world of these obstacles with that radius
        self._clear_lock = threading.Lock()
        self._request = fcl.CollisionRequest()
        bmin = np.asarray(spec.bounds_min, float)
        bmax = np.asarray(spec.bounds_max, float)
        margin = self.radius + 2.0 * spacing
        self.terrains = []
        terrain_objects, prim_objects, prim_boxes = [], [], []
        voxel_objects, voxel_boxes = [], []
        self._shapes = []          # (FCL object, aabb lo, aabb hi, analytic classifier or None)
        self.voxel_grids = []      # VoxelGrid of every voxel obstacle on a lattice
        self._lazy_voxels = []     # their obstacles, as FCL boxes only when the reference asks
        fam = families(spec.obstacles)
        cells = list(fam.cells)
        merged = _one_lattice(cells) if len(cells) > 1 else None
        if merged is not None:
            # voxels of several sizes (the depths of an OctoMap) on the lattice of the
            # smallest: one bitmap of its cells, the same volume
            self.voxel_grids.append(merged)
            self._lazy_voxels.extend(cells)
            cells = []
        for obs in fam.surfaces:
            lo_xy, hi_xy = bmin[:2] - margin, bmax[:2] + margin
            # a radius is checked against the raised mesh alone: a finer lattice keeps
            # its raise small (with radius 0 the terrain's own test decides)
            s = (spacing_for_radius(obs, lo_xy, hi_xy, spacing) if self.radius > 0.0
                 else spacing)
            field = TerrainField(obs, lo_xy, hi_xy, s)
            self.terrains.append(field)
            terrain_objects.extend(terrain_prisms(field, z_low=min(bmin[2], 0.0) - margin,
                                                  z_cut=bmin[2] - self.radius - 1e-9))
        for obs in cells:
            try:       # on a lattice: the exact bitmap test, FCL boxes only for the reference
                self.voxel_grids.append(VoxelGrid.from_centers(obs.centers, obs.size))
                self._lazy_voxels.append(obs)
                continue
            except ValueError:
                pass
            for obj, lo, hi in _cell_objects(obs):
                voxel_objects.append(obj)
                voxel_boxes.append((lo, hi))
        for obs in fam.solids:
            obj, lo, hi, shape = _solid_object(obs)
            prim_objects.append(obj)
            prim_boxes.append((lo, hi))
            self._shapes.append((obj, lo, hi, shape))      # (shape None: FCL alone)
        # every FCL object of the world (voxels on a lattice: see `objects`)
        self._objects = terrain_objects + prim_objects + voxel_objects
        self._terrain_objects = terrain_objects
        self._terrain_manager = _manager(terrain_objects)
        self._voxel_manager = _manager(voxel_objects)
        lo_t, hi_t = bmin - margin, bmax + margin
        self._prim_table = (BoxCountTable(prim_boxes, lo_t, hi_t, spec.resolution)
                            if prim_boxes else None)
        self._voxel_table = (BoxCountTable(voxel_boxes, lo_t, hi_t, spec.resolution)
                             if voxel_boxes else None)
        self._capsules = {}

    @property
    def lattice_voxels(self) -> tuple:
        """Return the world's Voxels entries that ``voxel_grids`` hold as bitmaps."""
        return tuple(self._lazy_voxels)

    @property
    def objects(self):
        """Return every FCL object of the world (voxel boxes built on first use)."""
        if self._lazy_voxels:
            for obs in self._lazy_voxels:
                self._objects.extend(obj for obj, *_ in _cell_objects(obs))
            self._lazy_voxels = []
        return self._objects

    # ------------------------------------------------------------------ queries
    def points_free(self, points) -> np.ndarray:
        """Return, for each point (N, 3) [m], whether a sphere of the robot radius is free."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        return self.segments_free(p, p)

    def points_clear(self, points, clearance: float) -> np.ndarray:
        """
        Return, for each point (N, 3) [m], whether the ball of radius ``clearance`` is free.

        A capsule of the robot radius along a segment from such a point, no longer than
        ``clearance`` minus the radius, lies inside the ball and is free: an exact pre-screen
        for many segments at once (the searches of the geodesic layering).  Worlds with
        terrain answer False everywhere (the height mesh is built for the robot radius).
        """
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if self.terrains:
            return np.zeros(len(p), dtype=bool)
        key = round(float(clearance), 12)
        with self._clear_lock:
            world = self._clear_worlds.get(key)
            if world is None:
                world = CollisionWorld(self.spec, robot_radius=key, terrain_spacing=self._spacing)
                self._clear_worlds = {key: world}          # one kept: the last clearance asked
        return world.points_free(p)

    def point_free(self, point) -> bool:
        """Return whether a sphere of the robot radius at ``point`` [m] is free."""
        vox = self.sole_voxel_grid()
        if vox is not None and len(point) == 3:      # (segments_free's answer, one point)
            return vox.point_free(point[0], point[1], point[2], self.radius)
        return bool(self.points_free([point])[0])

    def segments_free(self, p0, p1) -> np.ndarray:
        """
        Return, for each segment p0[i]-p1[i] (N, 3) [m], whether its capsule is free.

        Equals :meth:`segments_free_reference` (one ``fcl.collide`` per object) up to
        contacts of zero measure; exact pre-screens skip most FCL calls.
        """
        p0 = np.asarray(p0, dtype=float).reshape(-1, 3)
        p1 = np.asarray(p1, dtype=float).reshape(-1, 3)
        vox = self.sole_voxel_grid()
        if vox is not None:                 # (what the loops below come to on such a world)
            return vox.segments_free(p0, p1, self.radius)
        free = np.ones(len(p0), dtype=bool)
        if len(p0) == 0:
            return free
        r = self.radius
        for field in self.terrains:
            zlow = np.minimum(p0[:, 2], p1[:, 2]) - r
            cand = np.flatnonzero(free & (zlow <= field.max_height))
            if len(cand):
                # exact pre-screen: above the highest vertex under the capsule's (x, y) box
                lo = np.minimum(p0[cand, :2], p1[cand, :2]) - r
                hi = np.maximum(p0[cand, :2], p1[cand, :2]) + r
                cand = cand[zlow[cand] <= field.max_height_over(lo, hi)]
            if len(cand) == 0:
                continue
            below = field.segments_below(p0[cand], p1[cand])
            if r == 0.0:
                # below the raised mesh: the terrain's own function decides
                sub = cand[below]
                below[below] = field.segments_below_surface(p0[sub], p1[sub])
            free[cand[below]] = False
            if r > 0.0:
                # the capsule contains its axis: an axis below the surface collides for sure;
                # the rest lie above the surface but may come within r of it
                rest = cand[~below]
                free[rest] = ~self._fcl_hits(p0[rest], p1[rest], self._terrain_manager)
        lo = np.minimum(p0, p1) - r
        hi = np.maximum(p0, p1) + r
        if self._prim_table is not None:
            near = np.flatnonzero(free & self._prim_table.any_overlap(lo, hi))
            bins = Bins(lo[near], hi[near], self.spec.resolution) if len(near) else None
            for obj, olo, ohi, shape in self._shapes:
                if bins is None:
                    break
                cand = near[bins.overlapping(olo, ohi)]
                cand = cand[free[cand]]
                if len(cand) == 0:
                    continue
                if shape is None:
                    unsure = cand
                else:
                    verdict = shape.classify(p0[cand], p1[cand], r)
                    free[cand[verdict > 0]] = False
                    unsure = cand[verdict == 0]
                for n, capsule in zip(unsure, self._swept_objects(p0, p1, unsure)):
                    if fcl.collide(capsule, obj, self._request, fcl.CollisionResult()):
                        free[n] = False
        for grid in self.voxel_grids:
            cand = np.flatnonzero(free)
            if len(cand):
                free[cand] = grid.segments_free(p0[cand], p1[cand], r)
        if self._voxel_table is not None:
            cand = np.flatnonzero(free & self._voxel_table.any_overlap(lo, hi))
            if len(cand):
                free[cand] = ~self._fcl_hits(p0[cand], p1[cand], self._voxel_manager)
        return free

    def sole_voxel_grid(self):
        """Return the VoxelGrid when it is the world's only obstacle, else None."""
        if (len(self.voxel_grids) == 1 and not self.terrains and self._prim_table is None
                and self._voxel_table is None):
            return self.voxel_grids[0]
        return None

    def pairs_free(self, points, src, dst, clear=None, chunk=4_000_000) -> np.ndarray:
        """
        Return whether each segment points[src[i]]-points[dst[i]] [m] is free.

        The same answers as :meth:`segments_free` on the gathered endpoints, gathered
        ``chunk`` segments at a time; a world of voxels on lattices only is decided without
        gathering them.  ``clear`` (one flag a point, e.g. :meth:`points_clear` at
        :meth:`step_clearance`): a segment from or to a clear point is free without a test.
        """
        src = np.asarray(src, dtype=np.int64)
        dst = np.asarray(dst, dtype=np.int64)
        out = np.ones(len(src), dtype=bool)
        todo = (np.arange(len(src)) if clear is None
                else np.flatnonzero(~(clear[src] | clear[dst])))
        if self.terrains or self._prim_table is not None or self._voxel_table is not None:
            for s in range(0, len(todo), chunk):
                part = todo[s:s + chunk]
                out[part] = self.segments_free(points[src[part]], points[dst[part]])
            return out
        if clear is None:                      # (no gather, no copy: the rows as they are)
            for grid in self.voxel_grids:
                grid.pairs_free(points, src, dst, self.radius, out=out)
            return out
        sub = np.ones(len(todo), dtype=bool)
        for grid in self.voxel_grids:
            grid.pairs_free(points, src[todo], dst[todo], self.radius, out=sub)
        out[todo] = sub
        return out

    def step_clearance(self, cells: float, resolution: float) -> float:
        """Return the clearance [m] of a point whose moves of ``cells`` grid steps are free."""
        reach = self.radius + cells * resolution
        return reach * (1.0 + 1e-9) + 1e-12

    def segments_free_reference(self, p0, p1) -> np.ndarray:
        """
        Answer :meth:`segments_free` by one ``fcl.collide`` per (segment, object) pair.

        A contact that ``fcl.collide`` reports is kept only when ``fcl.distance`` puts the
        two within ``REFERENCE_CONTACT`` [m]: collide's test of a capsule of radius 0 against
        a box reports contact up to about a millimetre away (a segment 1.003 mm from a cube
        was a collision to it, its distance exactly 1.003 mm).  With radius 0 a segment that
        meets a terrain's prisms (its raised mesh) is decided by the terrain's own function
        (:meth:`TerrainField.segments_below_surface`), with no pre-screen.
        """
        p0 = np.asarray(p0, dtype=float).reshape(-1, 3)
        p1 = np.asarray(p1, dtype=float).reshape(-1, 3)
        out = np.ones(len(p0), dtype=bool)
        touches_terrain = np.zeros(len(p0), dtype=bool)
        terrain = {id(o) for o in self._terrain_objects}
        for n, obj in enumerate(self._swept_objects(p0, p1, np.arange(len(p0)))):
            for o in self.objects:
                if (fcl.collide(obj, o, self._request, fcl.CollisionResult())
                        and fcl.distance(obj, o, fcl.DistanceRequest(),
                                         fcl.DistanceResult()) <= REFERENCE_CONTACT):
                    if self.radius == 0.0 and id(o) in terrain:
                        touches_terrain[n] = True
                        continue
                    out[n] = False
                    break
        sub = np.flatnonzero(out & touches_terrain)
        for field in self.terrains:
            out[sub] &= ~field.segments_below_surface(p0[sub], p1[sub])
        return out

    # ------------------------------------------------------------------ internals
    def _swept_objects(self, p0, p1, idx):
        """Yield one FCL object per segment p0[idx]-p1[idx] (:func:`_swept_objects`)."""
        return _swept_objects(self.radius, self._capsules, p0, p1, idx)

    def _fcl_hits(self, p0, p1, manager):
        hits = np.zeros(len(p0), dtype=bool)
        if manager is None or len(p0) == 0:
            return hits
        for n, obj in enumerate(self._swept_objects(p0, p1, np.arange(len(p0)))):
            data = fcl.CollisionData(self._request, fcl.CollisionResult())
            manager.collide(obj, data, fcl.defaultCollisionCallback)
            hits[n] = data.result.is_collision
        return hits


def _swept_objects(radius, capsules, p0, p1, idx):
    """Yield one FCL object per segment p0[idx]-p1[idx], reusing ``capsules`` geometries."""
    d = p1[idx] - p0[idx]
    length = np.linalg.norm(d, axis=1)
    unit = d / np.where(length > 0, length, 1.0)[:, None]
    unit[length == 0] = (0.0, 0.0, 1.0)
    quats = _segment_rotations(unit)
    centres = 0.5 * (p0[idx] + p1[idx])
    for n in range(len(idx)):
        key = round(float(length[n]), 9)
        obj = capsules.get(key)
        if obj is None:
            geom = fcl.Capsule(radius, key) if key > 0 else fcl.Sphere(radius)
            obj = fcl.CollisionObject(geom, fcl.Transform())
            if len(capsules) < 4096:
                capsules[key] = obj
        obj.setTransform(fcl.Transform(quats[n], centres[n]))
        yield obj


MAX_MERGED_CELLS = 20_000_000   # voxels of several sizes merged into one bitmap up to this


def _one_lattice(voxels):
    """
    Return one VoxelGrid of the cells that ``voxels`` cover, or None.

    The cells have the smallest size s.  None when a size is no integer multiple of s, the
    cubes do not lie on the lattice of s, or they expand to more than MAX_MERGED_CELLS cells.
    """
    s = min(v.size for v in voxels)
    c = [np.asarray(v.centers, dtype=float).reshape(-1, 3) for v in voxels]
    if not any(len(x) for x in c):
        return None
    lo = next(x for x in c if len(x))[0] - 0.5 * s   # a corner of one cell of the lattice
    total = 0
    for v, x in zip(voxels, c):
        m = int(round(v.size / s))
        if m < 1 or abs(v.size - m * s) > 1e-9 * v.size:
            return None
        low = (x - lo) / s - 0.5 * m                 # each cube's lowest cell, on the lattice
        if len(x) and np.max(np.abs(low - np.round(low))) > LATTICE_TOL:
            return None
        total += len(x) * m ** 3
    if total > MAX_MERGED_CELLS:
        return None
    sizes = np.concatenate([np.full(len(x), v.size) for v, x in zip(voxels, c)])
    cells = lo + (leaf_cells(np.concatenate(c), sizes, lo, s) + 0.5) * s
    try:
        return VoxelGrid.from_centers(cells, s)
    except ValueError:                               # a bitmap too large: each on its own
        return None


def _manager(objects):
    if not objects:
        return None
    m = fcl.DynamicAABBTreeCollisionManager()
    m.registerObjects(list(objects))
    m.setup()
    return m


def _solid_object(obs):
    """Return (FCL object, aabb_min, aabb_max, classifier or None) of a solid obstacle."""
    geom, rot, centre = obs.fcl_geometry()
    lo, hi = obs.bounds()
    pre = obs.prescreen()
    shape = None
    if pre is not None and pre.kind == 'sphere':
        shape = SphereShape(pre.center, pre.radius)
    elif pre is not None and pre.kind == 'box':
        shape = BoxShape(pre.center, pre.rotation, pre.half, pre.inner, cylinder=pre.cylinder)
    return fcl.CollisionObject(geom, fcl.Transform(rot, centre)), lo, hi, shape


def _cell_objects(obs):
    """Yield (FCL object, aabb_min, aabb_max) of every cell of a cells obstacle (FCL boxes)."""
    half = 0.5 * obs.size
    geom = fcl.Box(obs.size, obs.size, obs.size)
    for c in obs.centres():
        yield fcl.CollisionObject(geom, fcl.Transform(c)), c - half, c + half
