"""The pre-screens of the collision world, each against the brute-force answer it stands for."""

from aco_planner.core.collision.prescreens import (Bins, BoxCountTable, BoxShape, RangeMax2D,
                                                   SphereShape)
import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def test_bins_find_exactly_the_boxes_that_meet_a_query(rng):
    lo = rng.uniform(0, 50, (300, 3))
    hi = lo + rng.uniform(0.1, 4, (300, 3))
    bins = Bins(lo, hi, cell=1.0)
    for _ in range(200):
        qlo = rng.uniform(-5, 55, 3)
        qhi = qlo + rng.uniform(0, 8, 3)
        brute = np.flatnonzero(np.all((lo <= qhi) & (hi >= qlo), axis=1))
        assert np.array_equal(bins.overlapping(qlo, qhi), brute)


def test_range_max_equals_the_maximum_of_the_slice(rng):
    a = rng.normal(size=(13, 9))
    table = RangeMax2D(a)
    i0, j0 = rng.integers(0, 13, 400), rng.integers(0, 9, 400)
    i1 = np.minimum(i0 + rng.integers(0, 13, 400), 12)
    j1 = np.minimum(j0 + rng.integers(0, 9, 400), 8)
    got = table.query(i0, i1, j0, j1)
    want = [a[p:q + 1, r:s + 1].max() for p, q, r, s in zip(i0, i1, j0, j1)]
    assert np.array_equal(got, want)


def test_box_count_table_never_misses_a_box(rng):
    """No overlap claimed where a box is: the safe direction of a conservative screen."""
    boxes = [(b, b + rng.uniform(0.2, 2, 3)) for b in rng.uniform(0, 20, (40, 3))]
    table = BoxCountTable(boxes, [0, 0, 0], [22, 22, 22], cell=0.5)
    qlo = rng.uniform(-1, 22, (2000, 3))
    qhi = qlo + rng.uniform(0, 3, (2000, 3))
    got = np.asarray(table.any_overlap(qlo, qhi), dtype=bool)
    meets = np.zeros(len(qlo), dtype=bool)
    for blo, bhi in boxes:
        meets |= np.all((qlo <= bhi) & (qhi >= blo), axis=1)
    assert not np.any(meets & ~got)
    assert np.any(~got)                          # and it does prove some queries free


def _int64_table(boxes, n, lo, cell):
    """Return the summed-volume table in int64, with no wrap: the reference."""
    occ = np.zeros(n, dtype=np.int64)
    for blo, bhi in boxes:
        a = np.clip(np.floor((np.asarray(blo) - lo) / cell).astype(int), 0, n - 1)
        b = np.clip(np.floor((np.asarray(bhi) - lo) / cell).astype(int), 0, n - 1)
        occ[a[0]:b[0] + 1, a[1]:b[1] + 1, a[2]:b[2] + 1] += 1
    sat = np.zeros(n + 1, dtype=np.int64)
    sat[1:, 1:, 1:] = occ.cumsum(0).cumsum(1).cumsum(2)
    return sat


def test_box_count_table_in_uint32_answers_as_int64_even_when_its_sums_wrap(rng):
    """The table's uint32 sums wrap modulo 2^32 on large maps; the answers do not change."""
    from aco_planner.core.collision.prescreens import _sat_any
    boxes = [(b, b + rng.uniform(0.2, 4, 3)) for b in rng.uniform(0, 20, (60, 3))]
    table = BoxCountTable(boxes, [0, 0, 0], [22, 22, 22], cell=0.5)
    ref = _int64_table(boxes, table.n, table.lo, table.cell)
    assert np.array_equal(table.sat, ref.astype(np.uint32))
    qlo = rng.uniform(-1, 22, (3000, 3))
    qhi = qlo + rng.uniform(0, 6, (3000, 3))
    n = table.n.astype(np.int64)
    want = ref_any = _sat_any(ref, table.lo, table.cell, n, qlo, qhi, table.max_count)
    assert np.array_equal(table.any_overlap(qlo, qhi), want)
    # a table whose every entry wraps: a term a(i) + b(j) + c(k) cancels in the inclusion-
    # exclusion of a box's count, so the wrapped table must answer as the reference
    i, j, k = np.indices(ref.shape)
    wrapped = ((ref + (2 ** 31 - 7) * (i + 3 * j + 5 * k)) % 2 ** 32).astype(np.uint32)
    assert wrapped.max() > 2 ** 31 and np.any(wrapped < ref % 2 ** 32)
    assert np.array_equal(_sat_any(wrapped, table.lo, table.cell, n, qlo, qhi,
                                   table.max_count), ref_any)
    assert np.any(ref_any) and np.any(~ref_any)


def test_box_count_table_refuses_to_prove_free_a_box_whose_count_could_wrap():
    from aco_planner.core.collision.prescreens import _sat_any
    table = BoxCountTable([([5, 5, 5], [6, 6, 6])], [0, 0, 0], [22, 22, 22], cell=1.0)
    q = np.array([[12.0, 12.0, 12.0]]), np.array([[20.0, 20.0, 20.0]])
    n = table.n.astype(np.int64)
    assert not _sat_any(table.sat, table.lo, 1.0, n, *q, 1)[0]
    # 9^3 cells with up to 2^32 / 9^3 boxes a cell: the count could reach 2^32
    assert _sat_any(table.sat, table.lo, 1.0, n, *q, 2 ** 32 // 9 ** 3 + 1)[0]


def _segment_box_distance(p0, p1, half, samples=4001):
    t = np.linspace(0, 1, samples)[:, None]
    q = np.abs(p0 + t * (p1 - p0))
    return np.linalg.norm(np.maximum(q - half, 0.0), axis=1).min()


def test_box_shape_verdicts_are_never_wrong(rng):
    """A capsule the box screen calls free is free, one it calls a hit meets the box."""
    half = np.array([1.0, 2.0, 0.5])
    shape = BoxShape(np.zeros(3), np.eye(3), half, half, cylinder=False)
    p0 = rng.uniform(-4, 4, (600, 3))
    p1 = p0 + rng.uniform(-3, 3, (600, 3))
    r = 0.3
    verdict = shape.classify(p0, p1, r)
    for a, b, v in zip(p0, p1, verdict):
        gap = _segment_box_distance(a, b, half)
        if v == -1:
            assert gap > r - 1e-3
        elif v == 1:
            assert gap <= r + 1e-3
    assert (verdict == -1).any() and (verdict == 1).any()


def test_sphere_shape_is_the_segment_distance(rng):
    shape = SphereShape(np.array([1.0, 1.0, 1.0]), 0.8)
    p0 = rng.uniform(-2, 4, (500, 3))
    p1 = p0 + rng.uniform(-2, 2, (500, 3))
    p1[:20] = p0[:20]                                   # points (segments of length 0)
    verdict = shape.classify(p0, p1, 0.2)
    t = np.linspace(0, 1, 4001)[:, None]
    for a, b, v in zip(p0, p1, verdict):
        gap = np.linalg.norm(a + t * (b - a) - shape.c, axis=1).min()
        if abs(gap - 1.0) > 1e-3:
            assert (v == 1) == (gap <= 1.0)
