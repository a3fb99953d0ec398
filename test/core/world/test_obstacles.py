"""Obstacles answer for themselves: a new solid kind is one class, and every part takes it."""

from dataclasses import dataclass

from aco_planner.core import budget
from aco_planner.core.collision.checker import CollisionWorld
from aco_planner.core.collision.clearance import penalty
from aco_planner.core.params import PlannerConfig
from aco_planner.core.planner import Planner
from aco_planner.core.world.obstacles import (Box, families, MarkerShape, Solid, Terrain,
                                              unit_cells_only, Voxels)
from aco_planner.core.world.spec import Peak, WorldSpec
import fcl
import numpy as np
import pytest


@dataclass(frozen=True)
class Capsule(Solid):
    """A kind the planner has never seen: a vertical capsule (segment and radius)."""

    center: tuple
    radius: float
    length: float                 # of the axis segment, along z

    def _ends(self):
        c = np.asarray(self.center, float)
        h = np.array([0.0, 0.0, 0.5 * self.length])
        return c - h, c + h

    def bounds(self):
        a, b = self._ends()
        return a - self.radius, b + self.radius

    def fcl_geometry(self):
        return fcl.Capsule(self.radius, self.length), np.eye(3), np.asarray(self.center, float)

    def distance(self, pts):
        a, b = self._ends()
        pts = np.asarray(pts, float).reshape(-1, 3)
        t = np.clip((pts[:, 2] - a[2]) / (b[2] - a[2]), 0.0, 1.0)
        axis = a + t[:, None] * (b - a)
        return np.maximum(np.linalg.norm(pts - axis, axis=1) - self.radius, 0.0)

    def marker(self):
        d = 2.0 * self.radius
        return MarkerShape('cylinder', self.center, (0.0, 0.0, 0.0),
                           (d, d, self.length + d))


def capsule_world():
    return WorldSpec(bounds_min=(0.0, 0.0, 0.0), bounds_max=(10.0, 6.0, 6.0), resolution=0.5,
                     obstacles=(Capsule((5.0, 3.0, 3.0), 1.5, 6.0),))


def test_a_new_solid_kind_is_checked_planned_around_and_budgeted():
    spec = capsule_world()
    world = CollisionWorld(spec)
    inside = np.array([[5.0, 3.0, 3.0], [5.0, 4.4, 0.5]])
    outside = np.array([[5.0, 4.6, 3.0], [1.0, 1.0, 1.0]])
    assert not world.points_free(inside).any() and world.points_free(outside).all()
    a, b = np.array([[1.0, 3.0, 3.0]]), np.array([[9.0, 3.0, 3.0]])
    assert not world.segments_free(a, b)[0]
    pl = Planner(spec, PlannerConfig(seed=2))
    r = pl.plan(a[0], b[0])
    assert r.ok, r.error
    assert world.segments_free_reference(r.path[:-1], r.path[1:]).all()
    assert r.length > 8.0
    # the clearance's field is the penalty of the kind's own distance
    pen = pl.clearance.penalty(1.0)
    pts = pl.grid.all_points().reshape(-1, 3)
    want = penalty(spec.obstacles[0].distance(pts), 0.0, 1.0).reshape(pl.grid.shape)
    np.testing.assert_allclose(pen, want, atol=1e-6)
    assert r.min_clearance == pytest.approx(
        float(spec.obstacles[0].distance(r.path).min()), abs=0.05)
    # one FCL object in the memory budget
    assert budget.estimate(spec, PlannerConfig())['FCL boxes and the box-count table'] > 0


def test_families_keep_the_worlds_order_and_every_kind_has_one():
    t = Terrain(peaks=(Peak((1.0, 1.0), 2.0, 1.0),))
    v = Voxels(centers=np.array([[1.0, 2.0, 3.0]]), size=1.0)
    b1, b2 = Box((1, 1, 1), (1, 1, 1)), Box((2, 2, 2), (1, 1, 1))
    fam = families([b1, v, t, b2])
    assert fam.solids == (b1, b2) and fam.cells == (v,) and fam.surfaces == (t,)
    assert unit_cells_only([v]) and not unit_cells_only([v, b1])
    assert not unit_cells_only([Voxels(centers=np.array([[0.25, 0.5, 0.5]]), size=1.0)])
