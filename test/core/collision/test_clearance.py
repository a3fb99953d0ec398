"""The preferred clearance: the penalty field, the distances, the costs in every part."""

import math

from aco_planner.core.collision.checker import CollisionWorld
from aco_planner.core.collision.clearance import ClearanceReport, penalty, penalty_field
from aco_planner.core.grid.workspace import Grid
from aco_planner.core.objective import Objective, Term
from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.smoothing.shortcut import shortcut_path
from aco_planner.core.world.spec import Box, Cylinder, parse_world, Sphere, Voxels, WorldSpec
import fcl
import numpy as np
import pytest


def fcl_distance(obj, point):
    """Return the distance from a point to an FCL object (a sphere of 1e-9 m at the point)."""
    ball = fcl.CollisionObject(fcl.Sphere(1e-9), fcl.Transform(np.asarray(point, float)))
    return max(fcl.distance(obj, ball, fcl.DistanceRequest(), fcl.DistanceResult()), 0.0)


def primitives_world(radius=0.2):
    return WorldSpec(bounds_min=(0, 0, 0), bounds_max=(8, 6, 4), resolution=0.5,
                     robot_radius=radius, obstacles=(
                         Box(center=(2.0, 3.0, 2.0), size=(1.0, 2.0, 1.5), rpy=(0.3, 0.2, 0.5)),
                         Sphere(center=(5.0, 2.0, 2.0), radius=0.8),
                         Cylinder(center=(6.5, 4.5, 2.0), radius=0.5, height=2.0,
                                  rpy=(0.4, 0.0, 0.0))))


def test_solid_distances_equal_fcls():
    spec = primitives_world()
    world = CollisionWorld(spec)
    pts = np.random.default_rng(1).uniform([0, 0, 0], [8, 6, 4], (300, 3))
    for obs, obj in zip(spec.obstacles, world.objects):
        got = obs.distance(pts)
        want = [fcl_distance(obj, p) for p in pts]
        np.testing.assert_allclose(got, want, atol=2e-6)


def test_the_penalty_field_is_the_penalty_of_the_exact_distance():
    """At every grid point: pen of the distance to the nearest obstacle (FCL's), r and c."""
    rng = np.random.default_rng(4)
    cells = rng.integers(1, 9, (25, 3)) * 0.5 + 0.25
    off_lattice = Voxels(np.array([[3.3, 1.2, 2.7], [4.0, 1.0, 2.0]]), 0.7)
    for spec in (primitives_world(),
                 WorldSpec(bounds_min=(0, 0, 0), bounds_max=(5, 5, 5), resolution=0.5,
                           robot_radius=0.1, obstacles=(Voxels(cells, 0.5),)),
                 WorldSpec(bounds_min=(0, 0, 0), bounds_max=(5, 5, 5), resolution=0.5,
                           robot_radius=0.1, obstacles=(Voxels(cells, 0.5), off_lattice))):
        world = CollisionWorld(spec)
        grid = Grid(spec.bounds_min, spec.bounds_max, spec.resolution)
        pen = penalty_field(world, grid, 0.7)
        pts = grid.all_points().reshape(-1, 3)
        objs = world.objects
        d = np.array([min(fcl_distance(o, p) for o in objs) for p in pts])
        np.testing.assert_allclose(pen.reshape(-1), penalty(d, spec.robot_radius, 0.7),
                                   atol=1e-5)
        assert pen.max() == pytest.approx(1.0) and (pen == 0).any()


def random_cubes(seed, count):
    """Return (report, points, their exact distances by brute force) of random unit cubes."""
    rng = np.random.default_rng(seed)
    cells = np.unique(rng.integers(0, 30, (count, 3)), axis=0) + 0.5
    spec = WorldSpec(bounds_min=(0, 0, 0), bounds_max=(30, 30, 30), resolution=1.0,
                     obstacles=(Voxels(cells, 1.0),))
    report = ClearanceReport(CollisionWorld(spec), Grid((0, 0, 0), (30, 30, 30), 1.0))
    pts = rng.uniform(0, 30, (500, 3))
    gap = np.maximum(np.abs(pts[:, None, :] - cells[None]) - 0.5, 0.0)
    return report, pts, np.sqrt((gap ** 2).sum(axis=2)).min(axis=1), spec


def test_voxel_distances_are_exact_among_many_cubes():
    report, pts, want, _ = random_cubes(2, 3000)
    np.testing.assert_allclose(report.distances(pts), want, atol=1e-12)


@pytest.mark.parametrize('density', [3000, 30])
def test_voxel_distances_up_to_a_bound_are_exact_there_and_bounds_elsewhere(density):
    # distances(upto): exact at every point within upto of a cube and at the closest point,
    # elsewhere a lower bound above upto; the path's figures are those of exact distances
    report, pts, want, spec = random_cubes(3, density)
    for upto in (0.0, 0.3, 1.5, 100.0):
        got = report.distances(pts, upto=upto)
        exact = (want <= upto) | (want == want.min())
        np.testing.assert_allclose(got[exact], want[exact], atol=1e-12)
        assert (got[~exact] > upto).all() and (got[~exact] <= want[~exact] + 1e-12).all()
        assert got.min() == pytest.approx(want.min(), abs=1e-12)
    path = np.random.default_rng(4).uniform(0, 30, (6, 3))
    dense = ClearanceReport(CollisionWorld(spec), Grid((0, 0, 0), (30, 30, 30), 1.0))
    dense.distances = lambda p, upto=None: ClearanceReport.distances(dense, p)   # exact
    for c in (0.0, 0.4, 2.0):
        assert report.path(path, 0.1, c) == pytest.approx(dense.path(path, 0.1, c), abs=1e-12)


class FieldTerm(Term):
    """A term of a given field and weight."""

    def __init__(self, f, weight):
        self.f, self.weight = f, weight

    key = ('field',)

    def field(self, grid):
        return self.f


def test_segment_costs_integrate_the_penalty():
    grid = Grid((0, 0, 0), (4, 4, 4), 1.0)
    pen = np.zeros(grid.shape, dtype=np.float32)
    pen[2, :, :] = 1.0                              # a plane of full penalty at x = 2
    objective = Objective(grid, [FieldTerm(pen, 2.0)])
    c = objective.segment_costs([[0, 1, 1], [0, 1, 1]], [[4, 1, 1], [0, 3, 1]])
    # along x the trilinear penalty is a hat of width 2 cells and height 1 (mean 0.25)
    assert c[0] == pytest.approx(4.0 * (1.0 + 2.0 * 0.25), rel=1e-9)
    assert c[1] == pytest.approx(2.0)               # away from it: its length


def corridor_world():
    """Return a corridor along x between two walls, with a fin on one wall half-way."""
    return parse_world({'bounds': {'min': [0, 0, 0], 'max': [12, 6, 3]}, 'resolution': 0.25,
                        'obstacles': [{'type': 'box', 'center': [6, 1.5, 1.5],
                                       'size': [12, 1, 3]},
                                      {'type': 'box', 'center': [6, 4.5, 1.5],
                                       'size': [12, 1, 3]},
                                      {'type': 'box', 'center': [6, 2.5, 1.5],
                                       'size': [1, 0.25, 3]}]})


@pytest.mark.parametrize('layering', ['planes', 'geodesic'])
def test_a_preferred_clearance_keeps_the_path_away_and_costs_some_length(layering):
    spec = corridor_world()
    pl = Planner(spec)
    a, b = [0.5, 2.1, 1.5], [11.5, 2.1, 1.5]         # both ends near the lower wall
    plain = pl.plan(a, b, PlannerConfig(layering=layering))
    kept = pl.plan(a, b, PlannerConfig(layering=layering, clearance=0.75,
                                       clearance_weight=4.0))
    assert plain.ok and kept.ok, (plain.error, kept.error)
    for r in (plain, kept):
        assert pl.collision.segments_free_reference(r.path[:-1], r.path[1:]).all()
    d_plain, share_plain = pl.clearance.report.path(plain.path, 0.0, 0.75)
    d_kept, share_kept = pl.clearance.report.path(kept.path, 0.0, 0.75)
    assert kept.min_clearance == pytest.approx(d_kept)
    assert kept.share_within_clearance == pytest.approx(share_kept)
    assert share_kept < 0.5 * share_plain
    assert plain.length < kept.length < 1.2 * plain.length
    assert math.isnan(plain.cost) and kept.cost > kept.length     # a cost only with clearance
    # the same cost measured on the plain path is higher: the planner traded length for it
    objective = pl.objective(PlannerConfig(clearance=0.75, clearance_weight=4.0))
    assert objective.path_cost(plain.path) > kept.cost


def test_clearance_zero_or_weight_zero_plans_as_today():
    spec = corridor_world()
    pl = Planner(spec)
    a, b = [0.5, 2.1, 1.5], [11.5, 2.1, 1.5]
    base = pl.plan(a, b, PlannerConfig(seed=3))
    for cfg in (PlannerConfig(seed=3, clearance=0.0, clearance_weight=5.0),
                PlannerConfig(seed=3, clearance=1.0, clearance_weight=0.0)):
        r = pl.plan(a, b, cfg)
        np.testing.assert_array_equal(r.path, base.path)
        assert r.optimum == base.optimum and r.iterations == base.iterations


def test_a_clearance_the_map_has_no_room_for_gives_a_path_and_says_so():
    spec = corridor_world()
    pl = Planner(spec)
    r = pl.plan([0.5, 2.5, 1.5], [11.5, 2.5, 1.5], PlannerConfig(clearance=10.0))
    assert r.ok and r.share_within_clearance == pytest.approx(1.0)
    assert r.min_clearance < 1.0


def test_the_planes_edges_cost_their_penalty():
    spec = corridor_world()
    pl = Planner(spec, PlannerConfig(layering='planes', variant='exact', shortcut=False))
    r = pl.plan([0.5, 2.1, 1.5], [11.5, 2.1, 1.5], pl.config.replace(clearance=0.75,
                                                                     clearance_weight=2.0))
    assert r.ok
    pen = pl.clearance.penalty(0.75).reshape(-1)
    idx = np.rint((r.path[1:-1] - pl.grid.origin) / pl.grid.resolution).astype(int)
    flat = np.ravel_multi_index(tuple(idx.T), pl.grid.shape)
    steps = np.linalg.norm(np.diff(r.path[1:-1], axis=0), axis=1)
    in_graph = float((steps * (1 + (pen[flat[:-1]] + pen[flat[1:]]))).sum())
    joins = pl.objective(pl.config.replace(clearance=0.75, clearance_weight=2.0)) \
        .segment_costs(r.path[[0, -2]], r.path[[1, -1]]).sum()
    assert r.optimum == pytest.approx(in_graph + joins, rel=1e-9)


def test_the_shortcut_under_a_cost_never_raises_it():
    rng = np.random.default_rng(5)
    spec = corridor_world()
    pl = Planner(spec)
    cost = pl.objective(PlannerConfig(clearance=0.75, clearance_weight=2.0)).segment_costs
    for _ in range(5):
        r = pl.plan([0.5, rng.uniform(2.1, 3.9), 1.5], [11.5, rng.uniform(2.1, 3.9), 1.5],
                    PlannerConfig(clearance=0.75, clearance_weight=2.0, shortcut=False))
        before = cost(r.path[:-1], r.path[1:]).sum()
        short = shortcut_path(r.path, pl.collision.segments_free, 1e-3, cost=cost)
        assert cost(short[:-1], short[1:]).sum() <= before + 1e-9
        assert pl.collision.segments_free_reference(short[:-1], short[1:]).all()


@pytest.mark.parametrize('field, value', [('clearance', -0.1), ('clearance', float('nan')),
                                          ('clearance_weight', -1.0),
                                          ('clearance_weight', float('inf'))])
def test_a_bad_clearance_is_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        PlannerConfig(**{field: value})


def test_a_wide_clearance_takes_the_distances_and_gives_the_same_field(monkeypatch):
    """Past the raster's budget the field comes from every point's distance: the same one."""
    from aco_planner.core.collision import clearance
    rng = np.random.default_rng(8)
    cells = rng.integers(1, 9, (40, 3)) * 0.5 + 0.25
    spec = WorldSpec(bounds_min=(0, 0, 0), bounds_max=(5, 5, 5), resolution=0.5,
                     robot_radius=0.1, obstacles=(Voxels(cells, 0.5), primitives_world(
                         ).obstacles[1]))
    world = CollisionWorld(spec)
    grid = Grid(spec.bounds_min, spec.bounds_max, spec.resolution)
    raster = penalty_field(world, grid, 1.5)
    calls = []
    real = clearance._penalty_by_distances
    monkeypatch.setattr(clearance, 'DISTANCE_QUERY_COST', 0.0)
    monkeypatch.setattr(clearance, '_penalty_by_distances',
                        lambda *a: calls.append(1) or real(*a))
    by_distance = clearance.penalty_field(world, grid, 1.5)
    assert calls == [1]
    np.testing.assert_allclose(by_distance, raster, atol=1e-6)
