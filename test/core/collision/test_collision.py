"""FCL collision world: batch answers equal one-by-one fcl.collide answers."""

from dataclasses import replace

from aco_planner.core.collision.checker import CollisionWorld
from aco_planner.core.world.files import load_world
from aco_planner.core.world.spec import parse_world, Terrain
import numpy as np
import pytest


def random_segments(spec, n, rng, max_len=3.0):
    lo, hi = np.asarray(spec.bounds_min), np.asarray(spec.bounds_max)
    p0 = rng.uniform(lo, hi, (n, 3))
    p1 = np.clip(p0 + rng.uniform(-max_len, max_len, (n, 3)), lo, hi)
    p1[: n // 10] = p0[: n // 10]          # some points (zero-length segments)
    return p0, p1


@pytest.mark.parametrize('name', ['mixed', 'paper_terrain', 'wall_hole'])
@pytest.mark.parametrize('radius', [0.0, 0.3])
def test_batch_equals_one_by_one(world_path, name, radius):
    spec = load_world(world_path(name))
    world = CollisionWorld(spec, robot_radius=radius)
    rng = np.random.default_rng(7)
    p0, p1 = random_segments(spec, 600, rng)
    batch = world.segments_free(p0, p1)
    reference = world.segments_free_reference(p0, p1)
    np.testing.assert_array_equal(batch, reference)
    assert 0.05 < batch.mean() < 0.98          # both answers occur


def test_primitives_by_hand():
    spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [10, 10, 10]}, 'resolution': 1,
                        'obstacles': [
                            {'type': 'box', 'center': [2, 2, 2], 'size': [2, 2, 2],
                             'rpy': [0, 0, np.pi / 4]},
                            {'type': 'sphere', 'center': [7, 7, 7], 'radius': 1},
                            {'type': 'cylinder', 'center': [7, 2, 5], 'radius': 1,
                             'height': 4, 'rpy': [np.pi / 2, 0, 0]}]})
    w = CollisionWorld(spec)
    # the box turned 45 degrees reaches sqrt(2) along x
    assert w.points_free([[3.3, 2, 2], [3.5, 2, 2], [7, 7, 7.9], [7, 7, 8.1]]).tolist() == \
        [False, True, False, True]
    # the cylinder's axis now lies along y: (7, 3.9, 5) inside, (7, 2, 6.2) outside
    assert w.points_free([[7, 3.9, 5], [7, 2, 6.2]]).tolist() == [False, True]
    # a segment through the sphere collides, one beside it does not
    assert w.segments_free([[5, 7, 7], [5, 5, 9]], [[9, 7, 7], [9, 5, 9]]).tolist() == \
        [False, True]
    # the robot radius inflates everything: a sphere of 0.3 at 0.25 from the sphere's surface
    assert not CollisionWorld(spec, robot_radius=0.3).point_free([7, 7, 8.25])


def test_terrain_solid_below_and_ground_walkable(world_path):
    world = CollisionWorld(load_world(world_path('paper_terrain')))
    # on the flat ground (h = 0) a point and a segment along the ground are free
    assert world.point_free([0, 10, 0]) and world.segments_free([[0, 0, 0]], [[1, 0, 0]])[0]
    # at (1, 10) the hill already rises to 0.81 m: the ground point there is solid
    assert not world.point_free([1, 10, 0]) and world.point_free([1, 10, 0.9])
    # deep inside the hill at (10, 7) (h > 7): solid even far from the surface
    assert not world.point_free([10, 7, 1.0])
    # a segment entirely inside the solid collides (a surface mesh alone would miss it)
    assert not world.segments_free([[9.8, 7, 1.0]], [[10.2, 7, 1.5]])[0]
    # above the summit it is free
    assert world.segments_free([[10, 7, 8.5]], [[11, 7, 8.5]])[0]


def test_voxels_are_cubes():
    spec = parse_world({'bounds': {'min': [0, 0, 0], 'max': [4, 4, 4]}, 'resolution': 0.5,
                        'obstacles': [{'type': 'voxels', 'size': 0.5,
                                       'centers': [[2, 2, 2], [2.5, 2, 2]]}]})
    w = CollisionWorld(spec)
    assert w.points_free([[2.2, 2.2, 2.2], [2.7, 2, 2], [2.8, 2, 2]]).tolist() == \
        [False, False, True]


def test_empty_batch_and_negative_radius(world_path):
    spec = load_world(world_path('empty'))
    assert CollisionWorld(spec).segments_free(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0,)
    with pytest.raises(ValueError, match='robot_radius'):
        CollisionWorld(spec, robot_radius=-0.1)


@pytest.mark.parametrize('radius', [0.0, 0.2, 0.7])
def test_batch_equals_one_by_one_near_surfaces(world_path, radius):
    """Segments crowded around every obstacle exercise each exact pre-screen's branches."""
    spec = load_world(world_path('mixed'))
    world = CollisionWorld(spec, robot_radius=radius)
    rng = np.random.default_rng(11)
    centres = [np.asarray(o.center, float) for o in spec.obstacles if hasattr(o, 'center')]
    centres += [np.array([6.0, 7.0, 2.5]), np.array([9.5, 2.5, 1.5]), np.array([10, 5, 4])]
    p0 = np.concatenate([c + rng.normal(0, 1.2, (150, 3)) for c in centres])
    p1 = p0 + rng.normal(0, 0.6, p0.shape)
    lo, hi = np.asarray(spec.bounds_min), np.asarray(spec.bounds_max)
    p0, p1 = np.clip(p0, lo, hi), np.clip(p1, lo, hi)
    np.testing.assert_array_equal(world.segments_free(p0, p1),
                                  world.segments_free_reference(p0, p1))


@pytest.mark.parametrize('radius', [0.0, 0.2, 0.7, 1.6])
def test_points_near_boxes_and_cylinders_equal_fcl(world_path, radius):
    """A sphere's verdict comes from its centre's exact distance to a box or a cylinder."""
    spec = load_world(world_path('mixed'))
    world = CollisionWorld(spec, robot_radius=radius)
    rng = np.random.default_rng(int(radius * 10) + 3)
    centres = [np.asarray(o.center, float) for o in spec.obstacles if hasattr(o, 'center')]
    pts = np.concatenate([c + rng.normal(0, 1.5, (250, 3)) for c in centres])
    pts = np.clip(pts, spec.bounds_min, spec.bounds_max)
    free = world.points_free(pts)
    np.testing.assert_array_equal(free, world.segments_free_reference(pts, pts))
    assert 0.05 < free.mean() < 0.95


def test_a_clear_point_has_every_short_segment_free(world_path):
    mixed = load_world(world_path('mixed'))                # boxes, sphere, cylinder, voxels
    spec = replace(mixed, obstacles=tuple(o for o in mixed.obstacles
                                          if not isinstance(o, Terrain)))
    world = CollisionWorld(spec, robot_radius=0.3)
    rng = np.random.default_rng(5)
    lo, hi = np.asarray(spec.bounds_min), np.asarray(spec.bounds_max)
    pts = rng.uniform(lo, hi, (800, 3))
    reach = 1.2
    clear = world.points_clear(pts, 0.3 + reach)
    wider = CollisionWorld(spec, robot_radius=0.3 + reach)
    np.testing.assert_array_equal(clear, wider.segments_free_reference(pts, pts))
    assert 0.1 < clear.mean() < 0.9
    # segments of length <= reach in every direction from the clear points: all free
    d = rng.normal(size=(len(pts), 3))
    d *= rng.uniform(0.0, reach, (len(pts), 1)) / np.linalg.norm(d, axis=1, keepdims=True)
    c = np.flatnonzero(clear)
    assert world.segments_free_reference(pts[c], pts[c] + d[c]).all()
    # terrain: no point is taken as clear
    terrain = CollisionWorld(load_world(world_path('paper_terrain')))
    assert not terrain.points_clear([[10.0, 10.0, 19.0]], 0.5).any()


def test_the_reference_takes_no_near_miss_for_a_contact():
    # fcl.collide reports a segment of radius 0 that passes 1.003 mm from a unit cube as a
    # contact (a path of the load scenario); the reference asks fcl.distance before it
    # agrees, and still finds the segments that touch or cross the cube
    from aco_planner.core.world.spec import Voxels, WorldSpec
    cube = np.array([[5.0, 3.0, 3.0]])
    world = CollisionWorld(WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(12.0, 12.0, 12.0),
                                     resolution=1.0, obstacles=(Voxels(cube, 1.0),)))
    a = np.array([4.4762191860985086, 3.492859532282254, 3.492859532282254])
    b = np.array([12.0, 6.0, 6.0])
    touching = np.array([[4.0, 2.0, 2.0], [4.5, 3.5, 3.5], [4.0, 3.0, 3.0]])   # through it,
    ends = np.array([[6.0, 4.0, 4.0], [6.5, 3.5, 3.5], [6.0, 3.0, 3.0]])       # along an edge
    p0, p1 = np.vstack([a, touching]), np.vstack([b, ends])
    np.testing.assert_array_equal(world.segments_free_reference(p0, p1),
                                  [True, False, False, False])
    np.testing.assert_array_equal(world.segments_free(p0, p1), [True, False, False, False])
