"""
Terrain: a path called free lies above the world file's function, between lattice points too.

The check here is written apart from the planner's terrain code: it evaluates the sum of
Gaussian peaks with its floor, as docs/cli.md defines it, at points every centimetre along
each segment.
"""

import math

from aco_planner import Planner, PlannerConfig
from aco_planner.core.collision.checker import CollisionWorld
from aco_planner.core.collision.terrain import (TERRAIN_CONTACT_EPS, TERRAIN_RAISE_TARGET,
                                                TerrainField)
from aco_planner.core.world.files import load_world
from aco_planner.core.world.spec import parse_world
import numpy as np
import pytest

TOL = 1e-6            # [m] the contact tolerance of the world format (ground points free)


def terrain_height(peaks, floor, x, y):
    """h(x, y) of a world file's terrain entry: the peaks' sum, 0 where it is under floor."""
    h = np.zeros(np.shape(x))
    for p in peaks:
        (cx, cy), a, s = p['center'], p['height'], p['sigma']
        h = h + a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * s * s))
    return np.where(h < floor, 0.0, h)


def lowest_clearance(path, peaks, floor, step=0.01):
    """Return the least z - h(x, y) over points every ``step`` metres along the path [m]."""
    worst = math.inf
    path = np.asarray(path, float)
    for a, b in zip(path[:-1], path[1:]):
        n = max(2, int(math.ceil(np.linalg.norm(b - a) / step)) + 1)
        q = a + (b - a) * np.linspace(0.0, 1.0, n)[:, None]
        low = q[:, 2] - terrain_height(peaks, floor, q[:, 0], q[:, 1])
        worst = min(worst, float(np.min(low)))
    return worst


def world(peaks, floor=0.5, size=(20.0, 20.0, 12.0), resolution=1.0, start=None, goal=None):
    data = {'bounds': {'min': [0, 0, 0], 'max': list(size)}, 'resolution': resolution,
            'obstacles': [{'type': 'terrain', 'floor': floor, 'peaks': peaks}]}
    if start is not None:
        data.update(start=start, goal=goal)
    return data


def paper_terrain(world_path):
    import yaml
    data = yaml.safe_load(open(world_path('paper_terrain')))
    (entry,) = data['obstacles']
    return entry['peaks'], entry['floor']


# steep narrow peaks between lattice points, and a ridge that the straight line grazes
STEEP = [{'center': [6.5, 10.4], 'height': 6.0, 'sigma': 0.6},
         {'center': [10.5, 9.6], 'height': 8.0, 'sigma': 0.45},
         {'center': [14.4, 10.5], 'height': 5.0, 'sigma': 0.7}]
RIDGE = [{'center': [10.0, y], 'height': 4.0, 'sigma': 1.3} for y in np.arange(0.0, 21.0, 1.5)]


@pytest.mark.parametrize('layering', ['planes', 'geodesic'])
@pytest.mark.parametrize('variant', ['improved', 'conventional', 'exact'])
@pytest.mark.parametrize('shortcut', [True, False])
def test_paper_world_paths_stay_above_its_function(world_path, layering, variant, shortcut):
    peaks, floor = paper_terrain(world_path)
    planner = Planner(load_world(world_path('paper_terrain')))
    for seed in range(3 if variant != 'exact' else 1):
        res = planner.plan(config=PlannerConfig(seed=seed, variant=variant, layering=layering,
                                                shortcut=shortcut))
        assert res.ok, res.error
        assert lowest_clearance(res.path, peaks, floor) >= -TOL


@pytest.mark.parametrize('peaks, start, goal', [
    (STEEP, [0.0, 10.0, 0.0], [20.0, 10.0, 0.0]),
    (RIDGE, [0.0, 9.0, 0.0], [20.0, 11.0, 0.0]),
    (RIDGE, [0.0, 9.0, 4.2], [20.0, 11.0, 4.2]),     # straight over the ridge, just above it
])
@pytest.mark.parametrize('layering', ['planes', 'geodesic'])
def test_made_terrains_paths_stay_above_their_function(peaks, start, goal, layering):
    spec = parse_world(world(peaks, start=start, goal=goal))
    planner = Planner(spec)
    for variant in ('improved', 'exact'):
        res = planner.plan(config=PlannerConfig(seed=1, variant=variant, layering=layering))
        assert res.ok, res.error
        assert lowest_clearance(res.path, peaks, 0.5) >= -TOL


@pytest.mark.parametrize('peaks', [STEEP, RIDGE, [{'center': [3.3, 4.1], 'height': 9.0,
                                                   'sigma': 0.3}]])
@pytest.mark.parametrize('spacing', [1.0, 0.5])
def test_raised_mesh_lies_above_the_terrain(peaks, spacing):
    """The proven bound: the mesh is on or above h at every point, not only at vertices."""
    spec = parse_world(world(peaks))
    (terrain,) = spec.obstacles
    field = TerrainField(terrain, (0.0, 0.0), (20.0, 20.0), spacing)
    rng = np.random.default_rng(7)
    x, y = rng.uniform(0, 20, 200_000), rng.uniform(0, 20, 200_000)
    gap = field.height_at(x, y) - terrain_height(peaks, 0.5, x, y)
    assert gap.min() >= -TERRAIN_CONTACT_EPS - 1e-12
    # and on vertices of flat ground it is the ground: ground points stay free
    assert field.heights.min() == pytest.approx(-TERRAIN_CONTACT_EPS)


@pytest.mark.parametrize('peaks', [STEEP, RIDGE])
def test_segment_test_agrees_with_dense_sampling(peaks):
    """Free means no sample below h; a sample clearly below means not free."""
    spec = parse_world(world(peaks))
    collision = CollisionWorld(spec)
    rng = np.random.default_rng(3)
    # segments from points near the surface (a third on it), many of them grazing it
    centres = np.array([p['center'] for p in peaks], float)
    p0 = np.zeros((3000, 3))
    p0[:, :2] = centres[rng.integers(len(centres), size=3000)] + rng.normal(0, 1.5, (3000, 2))
    p0[:, 2] = terrain_height(peaks, 0.5, p0[:, 0], p0[:, 1])
    p0[1000:, 2] += np.abs(rng.normal(0, 0.4, 2000))
    p1 = np.clip(p0 + rng.normal(0, 2.0, p0.shape), (0, 0, 0), (20, 20, 12))
    free = collision.segments_free(p0, p1)
    lows = np.array([lowest_clearance([a, b], peaks, 0.5, step=0.002) for a, b in zip(p0, p1)])
    assert np.all(lows[free] >= -TOL)
    assert not np.any(free[lows < -1e-3])
    assert 0.2 < free.mean() < 0.8                    # both answers are exercised


def test_ground_points_and_segments_up_the_slope_are_free(world_path):
    collision = CollisionWorld(load_world(world_path('paper_terrain')))
    peaks, floor = paper_terrain(world_path)
    # lattice points on the ground, and points between them on the ground
    pts = np.array([[0.0, 10.0, 0.0], [20.0, 8.0, 0.0], [5.0, 10.0, 0.0], [3.3, 7.6, 0.0]])
    pts[:, 2] = terrain_height(peaks, floor, pts[:, 0], pts[:, 1])
    assert collision.points_free(pts).all()
    # a segment from the ground point straight up is free; one into the hill is not
    up = pts + [0.0, 0.0, 1.0]
    assert collision.segments_free(pts, up).all()
    assert not collision.segments_free([pts[2] + [0.0, 0.0, 0.5]],
                                       [pts[2] + [3.0, 0.0, -5.0]])[0]


def test_a_chord_over_a_hilltop_between_lattice_points_is_blocked():
    """The case a mesh through the lattice vertices lets through: a chord under the crest."""
    peaks = [{'center': [5.5, 5.5], 'height': 3.0, 'sigma': 0.8}]
    spec = parse_world(world(peaks, size=(11.0, 11.0, 6.0)))
    collision = CollisionWorld(spec)
    crest = terrain_height(peaks, 0.5, np.array([5.5]), np.array([5.5]))[0]
    # a level segment 5 cm under the crest, whose ends lie above the lattice's vertices
    z = crest - 0.05
    assert not collision.segments_free([[4.0, 5.5, z]], [[7.0, 5.5, z]])[0]
    assert collision.segments_free([[4.0, 5.5, crest + 0.01]], [[7.0, 5.5, crest + 0.01]])[0]


def test_a_radius_keeps_the_raise_small(world_path):
    spec = load_world(world_path('paper_terrain'))
    coarse = CollisionWorld(spec).terrains[0]
    fine = CollisionWorld(spec, robot_radius=0.3).terrains[0]
    assert coarse.max_raise > TERRAIN_RAISE_TARGET
    assert fine.max_raise <= TERRAIN_RAISE_TARGET and fine.spacing < coarse.spacing
    # a sphere of the radius resting just above the function's crest is free
    peaks, floor = paper_terrain(world_path)
    top = terrain_height(peaks, floor, np.array([10.0]), np.array([7.0]))[0]
    assert CollisionWorld(spec, robot_radius=0.3).point_free([10.0, 7.0, top + 0.36])
    assert not CollisionWorld(spec, robot_radius=0.3).point_free([10.0, 7.0, top + 0.29])
