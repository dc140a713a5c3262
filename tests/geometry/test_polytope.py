"""Tests for ompl_gcscert.geometry.polytope against brute force on boxes, simplices and rotated copies."""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy import stats
from scipy.spatial import ConvexHull, HalfspaceIntersection

from ompl_gcscert.geometry.polytope import (
    AffineHull,
    HPolytope,
    StackedPolytopes,
    stack_polytopes,
)

MODES = ("center", "area", "contour", "contour_in")


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------


def rotation(d: int, seed: int) -> np.ndarray:
    """A random orthogonal matrix (deterministic)."""
    q, r = np.linalg.qr(np.random.default_rng(seed).standard_normal((d, d)))
    return q * np.sign(np.diag(r))


def transformed(P: HPolytope, Q: np.ndarray, c: np.ndarray) -> HPolytope:
    """Image of P under x -> Q x + c."""
    return HPolytope(P.A @ Q.T, P.b + P.A @ Q.T @ c)


def unit_box(d: int) -> HPolytope:
    return HPolytope.from_box(np.zeros(d), np.ones(d))


def shifted_box(lo, hi) -> HPolytope:
    return HPolytope.from_box(np.asarray(lo, float), np.asarray(hi, float))


def simplex(d: int) -> HPolytope:
    """Standard simplex {x >= 0, sum x <= 1}."""
    return HPolytope(np.vstack([-np.eye(d), np.ones((1, d))]), np.r_[np.zeros(d), 1.0])


def shared_face(d: int) -> HPolytope:
    """[0,1]^d intersected with [1,2] x [0,1]^(d-1): the face x_0 = 1."""
    return unit_box(d).intersect(
        shifted_box(np.r_[1.0, np.zeros(d - 1)], np.r_[2.0, np.ones(d - 1)])
    )


def random_polytope(d: int, m: int, seed: int) -> HPolytope:
    """Bounded polytope: a box [-1,1]^d cut by m random halfspaces that keep the origin."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((m, d))
    b = rng.uniform(0.3, 1.0, m) * np.linalg.norm(A, axis=1)
    return HPolytope(np.vstack([A, np.eye(d), -np.eye(d)]), np.r_[b, np.ones(2 * d)])


# ---------------------------------------------------------------------------------------------
# construction, validation, membership
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("d", [1, 3, 14])
def test_box_membership_matches_bruteforce(d):
    rng = np.random.default_rng(d)
    lo = rng.uniform(-2, 0, d)
    hi = lo + rng.uniform(0.1, 2, d)
    P = HPolytope.from_box(lo, hi)
    X = rng.uniform(lo, hi, (2000, d))
    out = rng.random((2000, d)) < 0.5 / d  # push about half the points out along some axes
    X = np.where(
        out, np.where(rng.random((2000, d)) < 0.5, lo, hi) + rng.uniform(-0.3, 0.3, (2000, d)), X
    )
    expect = np.all((X >= lo) & (X <= hi), axis=1)
    assert 0 < expect.sum() < len(X)
    np.testing.assert_array_equal(P.contains(X), expect)
    viol = np.maximum(np.max(lo - X, axis=1), np.max(X - hi, axis=1))
    np.testing.assert_allclose(P.violation(X), viol, atol=1e-12)
    for x, e in zip(X[:20], expect[:20]):
        out = P.contains(x)
        assert isinstance(out, bool) and out == e


def test_contains_tolerance_is_a_distance():
    P = HPolytope(np.array([[3.0, 4.0]]), np.array([5.0]))  # x.n <= 1 with n = (0.6, 0.8)
    n = np.array([0.6, 0.8])
    assert P.contains(n * (1 + 5e-10))
    assert not P.contains(n * (1 + 2e-9))
    assert P.contains(n * (1 + 2e-9), tol=1e-8)
    np.testing.assert_allclose(np.linalg.norm(P.A, axis=1), 1.0)


def test_arrays_are_normalized_copies_and_read_only():
    A = np.array([[2.0, 0.0], [0.0, -5.0]])
    b = np.array([2.0, 5.0])
    P = HPolytope(A, b)
    np.testing.assert_allclose(P.A, [[1, 0], [0, -1]])
    np.testing.assert_allclose(P.b, [1, 1])
    A[0, 0] = 100.0
    assert P.A[0, 0] == 1.0
    with pytest.raises(ValueError):
        P.A[0, 0] = 3.0
    with pytest.raises(ValueError):
        P.b[0] = 3.0
    assert (P.dim, P.num_rows) == (2, 2)


def test_zero_rows_dropped_or_make_empty():
    P = HPolytope(np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([1.0, 0.5]))
    assert P.num_rows == 1
    Q = HPolytope(np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([1.0, -0.5]))
    assert Q.is_empty()
    assert not Q.contains(np.zeros(2))
    assert Q.chebyshev() == (None, -np.inf)
    assert Q.intrinsic_dim == -1


@pytest.mark.parametrize(
    "A, b",
    [
        (np.array([[np.nan, 0.0]]), np.array([1.0])),
        (np.array([[1.0, 0.0]]), np.array([np.inf])),
        (np.eye(2), np.ones(3)),
        (np.ones(2), np.ones(2)),
        (np.eye(2), np.ones((2, 1))),
        (np.zeros((2, 0)), np.ones(2)),
        ([["a", "b"]], [1.0]),
    ],
)
def test_bad_input_raises_value_error(A, b):
    with pytest.raises(ValueError):
        HPolytope(A, b)


def test_bad_points_and_boxes_raise():
    P = unit_box(3)
    with pytest.raises(ValueError):
        P.contains(np.zeros(2))
    with pytest.raises(ValueError):
        P.violation(np.zeros((4, 2)))
    with pytest.raises(ValueError):
        HPolytope.from_box([0.0, 1.0], [1.0, 0.0])
    with pytest.raises(ValueError):
        HPolytope.from_box([0.0, 0.0], [1.0])
    with pytest.raises(ValueError):
        HPolytope.from_box([0.0, np.nan], [1.0, 1.0])
    with pytest.raises(ValueError):
        P.intersect(unit_box(2))
    with pytest.raises(ValueError):
        HPolytope.from_vertices(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))  # collinear


def test_intersect_membership():
    P, Q = random_polytope(4, 10, 1), transformed(unit_box(4), rotation(4, 2), np.full(4, -0.5))
    X = np.random.default_rng(0).uniform(-1.2, 1.2, (3000, 4))
    np.testing.assert_array_equal(P.intersect(Q).contains(X), P.contains(X) & Q.contains(X))


def test_from_vertices_cube_matches_box():
    d = 3
    V = np.array(np.meshgrid(*[[0.0, 1.0]] * d)).reshape(d, -1).T
    P = HPolytope.from_vertices(V)
    assert P.num_rows == 2 * d  # qhull's coplanar triangle facets merged
    X = np.random.default_rng(1).uniform(-0.2, 1.2, (2000, d))
    np.testing.assert_array_equal(P.contains(X), unit_box(d).contains(X))


# ---------------------------------------------------------------------------------------------
# Chebyshev, emptiness, bounding box
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("d", [2, 5, 14])
def test_chebyshev_box_is_center_and_half_smallest_side(d):
    rng = np.random.default_rng(10 + d)
    lo = rng.uniform(-1, 1, d)
    hi = lo + rng.uniform(0.2, 3.0, d)
    c, r = HPolytope.from_box(lo, hi).chebyshev()
    np.testing.assert_allclose(c, (lo + hi) / 2, atol=1e-8)
    assert r == pytest.approx(np.min(hi - lo) / 2, abs=1e-9)


@pytest.mark.parametrize("d", [2, 3, 4, 7])
def test_chebyshev_standard_simplex_closed_form(d):
    c, r = simplex(d).chebyshev()
    r_exact = 1.0 / (d + np.sqrt(d))
    assert r == pytest.approx(r_exact, abs=1e-9)
    np.testing.assert_allclose(c, np.full(d, r_exact), atol=1e-8)


def test_chebyshev_rotated_box_and_cache():
    Q, t = rotation(4, 3), np.array([0.1, -2.0, 3.0, 0.5])
    P = transformed(HPolytope.from_box(-np.ones(4), np.array([1.0, 2.0, 3.0, 4.0])), Q, t)
    c, r = P.chebyshev()
    assert r == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(c, Q @ np.array([0.0, 0.5, 1.0, 1.5]) + t, atol=1e-7)
    assert P.chebyshev()[0] is c  # cached
    assert not c.flags.writeable


def test_empty_and_unbounded():
    E = unit_box(3).intersect(shifted_box([2, 0, 0], [3, 1, 1]))
    assert E.is_empty()
    assert E.chebyshev() == (None, -np.inf)
    lo, hi = E.bounding_box()
    assert np.all(lo > hi)
    with pytest.raises(ValueError):
        E.sample("area", 3, np.random.default_rng(0))
    H = HPolytope(np.array([[1.0, 1.0]]), np.array([0.0]))  # half-plane
    assert not H.is_empty()
    assert H.chebyshev()[1] == np.inf
    assert H.intrinsic_dim == 2
    with pytest.raises(ValueError):
        H.sample("area", 3, np.random.default_rng(0))
    slab = HPolytope(np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([1.0, 1.0]))
    assert slab.chebyshev()[1] == pytest.approx(1.0)
    lo, hi = slab.bounding_box()
    np.testing.assert_allclose(lo, [-1.0, -np.inf])
    np.testing.assert_allclose(hi, [1.0, np.inf])


def test_is_empty_tolerance():
    gap = 1e-6
    P = unit_box(2).intersect(shifted_box([1 + gap, 0], [2, 1]))
    assert P.is_empty()
    assert not P.is_empty(tol=1e-5)


def test_bounding_box_rotated_box_and_simplex():
    d = 3
    Q, t = rotation(d, 5), np.array([1.0, 2.0, -1.0])
    V = np.array(np.meshgrid(*[[0.0, 1.0]] * d)).reshape(d, -1).T @ Q.T + t
    lo, hi = transformed(unit_box(d), Q, t).bounding_box()
    np.testing.assert_allclose(lo, V.min(axis=0), atol=1e-8)
    np.testing.assert_allclose(hi, V.max(axis=0), atol=1e-8)
    lo, hi = simplex(4).bounding_box()
    np.testing.assert_allclose(lo, 0.0, atol=1e-9)
    np.testing.assert_allclose(hi, 1.0, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# affine hull
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("d", [2, 3, 7, 14])
@pytest.mark.parametrize("rotated", [False, True])
def test_affine_hull_shared_face(d, rotated):
    Q = rotation(d, d) if rotated else np.eye(d)
    t = np.linspace(-0.5, 0.5, d) if rotated else np.zeros(d)
    F = transformed(unit_box(d), Q, t).intersect(
        transformed(shifted_box(np.r_[1.0, np.zeros(d - 1)], np.r_[2.0, np.ones(d - 1)]), Q, t)
    )
    h = F.affine_hull()
    assert isinstance(h, AffineHull)
    assert h.dim == d - 1 == F.intrinsic_dim
    normal = Q[:, 0]
    B = h.basis
    assert B.shape == (d, d - 1)
    np.testing.assert_allclose(B.T @ B, np.eye(d - 1), atol=1e-12)
    np.testing.assert_allclose(normal @ B, 0.0, atol=1e-12)
    assert normal @ (h.point - t) == pytest.approx(1.0, abs=1e-12)
    assert F.contains(h.point)
    # the equality rows are exactly the two rows with normal +-n
    eq_normals = F.A[h.equality_rows]
    assert len(h.equality_rows) == 2
    np.testing.assert_allclose(np.abs(eq_normals @ normal), 1.0, atol=1e-12)
    np.testing.assert_allclose(h.to_ambient(h.to_local(h.point)), h.point, atol=1e-12)


def test_affine_hull_edge_corner_disjoint_overlap():
    d = 3
    edge = unit_box(d).intersect(shifted_box([1, 1, 0], [2, 2, 1]))
    h = edge.affine_hull()
    assert h.dim == d - 2
    np.testing.assert_allclose(np.abs(h.basis[:, 0]), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(h.point[:2], [1, 1], atol=1e-12)

    corner = unit_box(d).intersect(shifted_box([1, 1, 1], [2, 2, 2]))
    h = corner.affine_hull()
    assert h.dim == 0 and h.basis.shape == (3, 0)
    np.testing.assert_allclose(h.point, [1, 1, 1], atol=1e-12)
    np.testing.assert_allclose(corner.sample("area", 4, np.random.default_rng(0)), np.ones((4, 3)))

    disjoint = unit_box(d).intersect(shifted_box([1.5, 0, 0], [2, 1, 1]))
    h = disjoint.affine_hull()
    assert h.dim == -1 and h.is_empty and h.point is None

    overlap = unit_box(d).intersect(shifted_box([0.5, 0.2, -1], [2, 2, 2]))
    h = overlap.affine_hull()
    assert h.dim == d and len(h.equality_rows) == 0


def test_affine_hull_tolerance_near_touching():
    d = 4
    lo2, hi2 = np.r_[1.0, np.zeros(d - 1)], np.r_[2.0, np.ones(d - 1)]
    for shift in (-1e-12, 1e-12, -3e-10):  # overlap / gap well below tol: still a face
        F = unit_box(d).intersect(shifted_box(lo2 + [shift, 0, 0, 0], hi2))
        assert F.affine_hull().dim == d - 1, shift
        X = F.sample("area", 50, np.random.default_rng(1))
        assert np.all(F.contains(X))
    assert unit_box(d).intersect(shifted_box(lo2 + [1e-6, 0, 0, 0], hi2)).intrinsic_dim == -1
    assert unit_box(d).intersect(shifted_box(lo2 - [1e-6, 0, 0, 0], hi2)).intrinsic_dim == d


def test_affine_hull_duplicate_and_implied_equalities():
    # x0 = 1 implied by x0 <= 1 (twice) and x0 + x1 >= 1 + x1 ... written as a combination
    A = np.array([[1.0, 0.0], [1.0, 0.0], [-1.0, -1.0], [0.0, 1.0], [0.0, -1.0]])
    b = np.array([1.0, 1.0, -1.0, 1.0, 0.0])  # x0<=1, x0<=1, x0+x1>=1, 0<=x1<=1
    P = HPolytope(A, b)  # triangle with vertices (0,1), (1,0), (1,1)
    assert P.intrinsic_dim == 2
    Pf = P.intersect(HPolytope(np.array([[-1.0, 0.0]]), np.array([-1.0])))  # and x0 >= 1
    h = Pf.affine_hull()
    assert h.dim == 1
    np.testing.assert_array_equal(h.equality_rows, [0, 1, 5])
    np.testing.assert_allclose(np.abs(h.basis[:, 0]), [0, 1], atol=1e-12)


# ---------------------------------------------------------------------------------------------
# reduce, erode
# ---------------------------------------------------------------------------------------------


def test_reduce_removes_redundant_rows_from_box():
    d = 4
    rng = np.random.default_rng(7)
    box = unit_box(d)
    A = rng.standard_normal((25, d))
    b = np.sum(np.maximum(A, 0.0), axis=1) + rng.uniform(0.0, 0.5, 25)  # max over box + margin
    weak = np.ones((1, d))  # touches the box only at the corner (1,...,1)
    P = HPolytope(np.vstack([box.A, A, weak, box.A * 3.0]), np.r_[box.b, b, d, box.b * 3.0])
    R = P.reduce()
    assert R.num_rows == 2 * d
    X = rng.uniform(-0.3, 1.3, (4000, d))
    np.testing.assert_array_equal(R.contains(X), P.contains(X))
    np.testing.assert_array_equal(R.contains(X), box.contains(X))


def test_reduce_matches_qhull_facet_count():
    d = 3
    P = random_polytope(d, 40, seed=3)
    R = P.reduce()
    c, _ = P.chebyshev()
    verts = HalfspaceIntersection(np.c_[P.A, -P.b], c).intersections
    eqs = ConvexHull(verts).equations
    n_facets = len(np.unique(np.round(eqs, 6), axis=0))
    assert R.num_rows == n_facets
    X = np.random.default_rng(2).uniform(-1.1, 1.1, (5000, d))
    np.testing.assert_array_equal(R.contains(X), P.contains(X))
    assert R.reduce().num_rows == R.num_rows


def test_reduce_keeps_implicit_equalities():
    d = 4
    F = shared_face(d)
    R = F.reduce()
    assert R.num_rows == 2 + 2 * (d - 1)
    assert R.intrinsic_dim == d - 1
    X = F.sample("area", 200, np.random.default_rng(0))
    assert np.all(R.contains(X))
    assert not np.any(R.contains(X + np.r_[1e-6, np.zeros(d - 1)]))


def test_erode_is_a_true_margin():
    d, delta = 3, 0.05
    rng = np.random.default_rng(11)
    A = rng.standard_normal((12, d)) * rng.uniform(0.1, 10.0, (12, 1))  # unnormalized rows
    b = rng.uniform(0.5, 1.0, 12) * np.linalg.norm(A, axis=1)
    P = HPolytope(A, b)
    X = rng.uniform(-1.5, 1.5, (5000, d))
    dist = np.min((b - X @ A.T) / np.linalg.norm(A, axis=1), axis=1)
    clear = np.abs(dist - delta) > 1e-9
    np.testing.assert_array_equal(P.erode(delta).contains(X)[clear], (dist >= delta)[clear])
    box = unit_box(d).erode(delta)
    x = np.full(d, 0.5)
    x[0] = delta + 1e-6
    assert box.contains(x)
    x[0] = delta - 1e-6
    assert not box.contains(x)
    assert box.chebyshev()[1] == pytest.approx(0.5 - delta)


# ---------------------------------------------------------------------------------------------
# samplers
# ---------------------------------------------------------------------------------------------


def test_area_samples_inside_mean_and_ks_uniform_on_box():
    lo, hi = np.array([0.0, -1.0, 0.5]), np.array([2.0, 1.0, 1.0])
    P = HPolytope.from_box(lo, hi)
    X = P.sample("area", 3000, np.random.default_rng(42))
    assert X.shape == (3000, 3)
    assert np.all(P.contains(X))
    sigma_mean = (hi - lo) / np.sqrt(12 * len(X))
    assert np.all(np.abs(X.mean(axis=0) - (lo + hi) / 2) < 4 * sigma_mean)
    for j in range(3):
        p = stats.kstest(X[:, j], stats.uniform(loc=lo[j], scale=hi[j] - lo[j]).cdf).pvalue
        assert p > 1e-3, (j, p)


def test_area_samples_uniform_on_simplex():
    d = 3
    P = simplex(d)
    X = P.sample("area", 3000, np.random.default_rng(5))
    assert np.all(P.contains(X))
    # marginal of the uniform distribution on the standard simplex: Beta(1, d)
    for j in range(d):
        assert stats.kstest(X[:, j], stats.beta(1, d).cdf).pvalue > 1e-3


def test_area_uniform_on_rotated_elongated_box():
    """Aspect ratio 20 in 8-D, rotated: isotropic hit-and-run with 50 steps fails this."""
    d = 8
    Q, hi = rotation(d, 2), np.r_[20.0, np.ones(d - 1)]
    P = transformed(HPolytope.from_box(np.zeros(d), hi), Q, np.zeros(d))
    X = P.sample("area", 1500, np.random.default_rng(3))
    assert np.all(P.contains(X))
    local = X @ Q
    for j in range(d):
        assert stats.kstest(local[:, j], stats.uniform(loc=0.0, scale=hi[j]).cdf).pvalue > 1e-3


def test_center_mode_returns_one_row():
    P = HPolytope.from_box([0.0, 0.0], [4.0, 1.0])
    for n in (0, 1, 7):
        X = P.sample("center", n, np.random.default_rng(0))
        assert X.shape == (1, 2)
        np.testing.assert_allclose(X[0], [2.0, 0.5], atol=1e-8)


@pytest.mark.parametrize(
    "P", [unit_box(3), simplex(4), random_polytope(5, 20, 9)], ids=["box", "simplex", "random"]
)
def test_contour_on_boundary_and_contour_in_inside(P):
    rng = np.random.default_rng(3)
    X = P.sample("contour", 500, rng)
    assert np.all(np.abs(P.violation(X)) < 1e-7)
    assert np.all(P.contains(X))
    lam = 0.2
    _, r = P.chebyshev()
    Y = P.sample("contour_in", 500, rng, lam=lam)
    assert np.all(P.violation(Y) <= -lam * r + 1e-12)
    assert np.all(P.violation(Y) < -1e-3)


def test_contour_reaches_every_box_facet():
    P = unit_box(3)
    X = P.sample("contour", 600, np.random.default_rng(8))
    tight = np.abs(X @ P.A.T - P.b) < 1e-9
    assert np.all(tight.any(axis=0))


@pytest.mark.parametrize("mode", MODES)
def test_samplers_on_shared_face_stay_on_face(mode):
    d = 5
    Q, t = rotation(d, 21), np.full(d, 0.25)
    F = transformed(unit_box(d), Q, t).intersect(
        transformed(shifted_box(np.r_[1.0, np.zeros(d - 1)], np.r_[2.0, np.ones(d - 1)]), Q, t)
    )
    h = F.affine_hull()
    X = F.sample(mode, 300, np.random.default_rng(4), lam=0.25)
    E = X @ F.A[h.equality_rows].T - F.b[h.equality_rows]
    assert np.abs(E).max() < 1e-9
    assert np.all(F.contains(X))
    noneq = np.setdiff1d(np.arange(F.num_rows), h.equality_rows)
    slack = F.b[noneq] - X @ F.A[noneq].T
    local = (X - t) @ Q  # back in box coordinates: face {1} x [0,1]^(d-1)
    face_center = np.r_[1.0, np.full(d - 1, 0.5)]
    if mode == "center":
        np.testing.assert_allclose(local[0], face_center, atol=1e-8)
        c, r = F.relative_chebyshev()
        np.testing.assert_allclose(c, X[0], atol=1e-12)
        assert r == pytest.approx(0.5, abs=1e-9)
    elif mode == "area":
        assert np.all(slack.min(axis=1) > 0)
        np.testing.assert_allclose(local.mean(axis=0), face_center, atol=0.05)
    elif mode == "contour":
        assert np.all(np.abs(slack.min(axis=1)) < 1e-7)
    else:
        assert np.all(slack.min(axis=1) >= 0.25 * 0.5 - 1e-12)


@pytest.mark.parametrize("mode", MODES)
def test_samplers_seeded_determinism(mode):
    P = random_polytope(4, 12, 17)
    a = P.sample(mode, 20, np.random.default_rng(123))
    b = HPolytope(P.A, P.b).sample(mode, 20, np.random.default_rng(123))  # fresh caches too
    np.testing.assert_array_equal(a, b)
    if mode != "center":
        c = P.sample(mode, 20, np.random.default_rng(124))
        assert not np.allclose(a, c)


def test_sample_bad_arguments():
    P = unit_box(2)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError):
        P.sample("volume", 3, rng)
    with pytest.raises(ValueError):
        P.sample("area", -1, rng)
    with pytest.raises(ValueError):
        P.sample("area", 3, rng, mixing=0)
    with pytest.raises(ValueError):
        P.sample("contour_in", 3, rng, lam=0.0)
    with pytest.raises(TypeError):
        P.sample("area", 3, 0)
    assert P.sample("area", 0, rng).shape == (0, 2)


# ---------------------------------------------------------------------------------------------
# stacked membership
# ---------------------------------------------------------------------------------------------


def test_stack_memberships_match_contains():
    d = 5
    polys = [random_polytope(d, 8, s) for s in range(15)]
    polys += [
        HPolytope(np.zeros((0, d)), np.zeros(0)),
        shared_face(d),
        unit_box(d).intersect(shifted_box(np.full(d, 2.0), np.full(d, 3.0))),
    ]
    S = stack_polytopes(polys)
    assert isinstance(S, StackedPolytopes) and S.n_regions == len(polys) and S.dim == d
    rng = np.random.default_rng(0)
    X = np.vstack([rng.uniform(-1.2, 1.2, (500, d)), shared_face(d).sample("area", 20, rng)])
    expect = np.stack([p.contains(X) for p in polys], axis=1)
    assert expect.any() and not expect.all()
    every, some = np.arange(len(polys)), np.arange(0, len(polys), 3)
    for x, e in zip(X, expect):
        np.testing.assert_array_equal(S.memberships(x), e)
        np.testing.assert_array_equal(S.memberships_among(x, every), e)
        np.testing.assert_array_equal(S.memberships_among(x, some), e & np.isin(every, some))
    np.testing.assert_array_equal(S.memberships_batch(X), expect)
    with pytest.raises(ValueError):
        S.memberships(np.zeros(d + 1))
    with pytest.raises(ValueError):
        stack_polytopes([unit_box(2), unit_box(3)])


def test_stack_membership_is_fast():
    d, rng = 14, np.random.default_rng(1)
    polys = []
    for _ in range(200):
        lo = rng.uniform(-3, 1, d)
        box = HPolytope.from_box(lo, lo + rng.uniform(0.5, 2, d))
        cuts = rng.standard_normal((2, d))
        polys.append(box.intersect(HPolytope(cuts, np.abs(cuts) @ np.full(d, 2.0))))
    S = stack_polytopes(polys)
    x = rng.uniform(-2, 2, d)
    S.memberships(x)
    times = []
    for _ in range(500):
        t0 = time.perf_counter()
        S.memberships(x)
        times.append(time.perf_counter() - t0)
    assert np.median(times) < 250e-6, np.median(times)


def test_pickle_roundtrip_keeps_rows_and_samples():
    import pickle

    P = random_polytope(4, 10, 4)
    P.chebyshev()
    R = pickle.loads(pickle.dumps(P))
    np.testing.assert_array_equal(R.A, P.A)
    np.testing.assert_array_equal(R.b, P.b)
    assert not R.A.flags.writeable
    np.testing.assert_array_equal(
        R.sample("area", 5, np.random.default_rng(0)), P.sample("area", 5, np.random.default_rng(0))
    )
    S = pickle.loads(pickle.dumps(stack_polytopes([P, unit_box(4)])))
    np.testing.assert_array_equal(S.memberships(np.full(4, -0.01)), [True, False])


def test_an_lp_the_default_method_leaves_unsettled_is_retried(monkeypatch):
    """HiGHS status 4 (numerical difficulties) on the default method: another method answers."""
    import ompl_gcscert.geometry.polytope as poly

    calls = []
    real = poly.linprog

    def flaky(*args, method="highs", **kw):
        calls.append(method)
        res = real(*args, method=method, **kw)
        if method == "highs":
            res.status, res.message = 4, "numerical difficulties (injected)"
        return res

    monkeypatch.setattr(poly, "linprog", flaky)
    P = HPolytope.from_box(np.zeros(3), np.ones(3))
    c, r = P.chebyshev()
    assert calls[:2] == ["highs", "highs-ipm"]
    np.testing.assert_allclose(c, 0.5, atol=1e-7)
    assert r == pytest.approx(0.5, abs=1e-7)


def test_rows_of_polytopes_stacked_without_checks_are_the_checked_polytope():
    rng = np.random.default_rng(11)
    parts = []
    for d in (2, 6, 14):
        for m in (d + 1, 40, 300):
            A = rng.normal(size=(m, d)) * rng.uniform(0.1, 10.0, (m, 1))  # rows of any length
            parts.append(HPolytope(A, rng.uniform(0.5, 2.0, m)))
    empty = HPolytope(np.zeros((1, 2)), np.array([-1.0]))  # a zero row that empties the set
    parts.append(empty)
    for P in parts:
        for Q in parts:
            if P.dim != Q.dim:
                continue
            A, b = np.vstack([P.A, Q.A]), np.concatenate([P.b, Q.b])
            ref, got = HPolytope(A, b), HPolytope.from_unit_rows(A, b)
            assert np.array_equal(ref.A, got.A) and np.array_equal(ref.b, got.b)
            assert ref.is_empty() == got.is_empty()
            assert np.array_equal(P.intersect(Q).A, ref.A) and not got.A.flags.writeable
    assert HPolytope.from_unit_rows(empty.A, empty.b).is_empty()
