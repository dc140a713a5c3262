"""Tests of the conic programs in ompl_gcscert.geometry.convex (hand-checked optima, brute force, SLSQP)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.optimize import minimize

from ompl_gcscert.geometry import convex as cv
from ompl_gcscert.geometry import programs


def box(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """The axis box [lo, hi] as (A, b)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    d = lo.size
    return np.vstack([np.eye(d), -np.eye(d)]), np.concatenate([hi, -lo])


def random_polytope(rng, center, m, radius):
    """m random half-spaces at distances radius·[0.5, 1.5) from center (bounded for m >> d)."""
    d = center.size
    A = rng.normal(size=(m, d))
    A /= np.linalg.norm(A, axis=1)[:, None]
    return A, A @ center + radius * (0.5 + rng.random(m))


def inside(poly, x, tol):
    A, b = poly
    return bool(np.all(A @ x <= b + tol))


def path_length(pts):
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


@dataclass(frozen=True)
class _Poly:
    A: np.ndarray
    b: np.ndarray


# ---------------------------------------------------------------------------------------------
# corridor_polish
# ---------------------------------------------------------------------------------------------

L_X1 = box([0, 0], [3, 1])
L_X2 = box([2, 0], [3, 3])
L_QS, L_QG = np.array([0.5, 0.5]), np.array([2.5, 2.5])


def test_polish_L_corridor_passes_the_corner():
    # The straight line q_s→q_g meets x = 2 at y = 2, above the interface [2,3]×[0,1]: the
    # optimum bends at the inner corner (2, 1); cost = |(1.5, 0.5)| + |(0.5, 1.5)| = √10.
    res = cv.corridor_polish([L_X1, L_X2], L_QS, L_QG)
    assert res.status == "optimal"
    assert res.waypoints.shape == (3, 2)
    np.testing.assert_allclose(res.waypoints[0], L_QS)
    np.testing.assert_allclose(res.waypoints[-1], L_QG)
    np.testing.assert_allclose(res.waypoints[1], [2.0, 1.0], atol=1e-6)
    assert res.cost == pytest.approx(math.sqrt(10.0), abs=1e-7)
    assert res.iterations > 0 and res.solve_time > 0.0


def test_polish_L_corridor_against_dense_grid():
    g = np.linspace(0.0, 1.0, 1001)
    X, Y = np.meshgrid(2.0 + g, g)  # the interface [2, 3] × [0, 1], step 1e-3
    cost = np.hypot(X - L_QS[0], Y - L_QS[1]) + np.hypot(X - L_QG[0], Y - L_QG[1])
    res = cv.corridor_polish([L_X1, L_X2], L_QS, L_QG)
    assert res.cost <= cost.min() + 1e-9  # never worse than any grid point
    assert res.cost >= cost.min() - 2 * 1e-3 * 2.0  # grid min within (step·Lipschitz) of it


def _box_corridor(rng, d, k):
    """k random boxes, consecutive ones overlapping; start in the first, goal in the last."""
    lo, hi = [], []
    c = np.zeros(d)
    h = 0.5 + rng.random(d)
    for _ in range(k):
        lo.append(c - h)
        hi.append(c + h)
        h_next = 0.5 + rng.random(d)
        step = rng.uniform(-0.8, 0.8, d) * (h + h_next)  # |step| < h + h_next: boxes overlap
        step[0] = rng.uniform(0.3, 0.8) * (h[0] + h_next[0])  # and the corridor moves on
        c = c + step
        h = h_next
    lo, hi = np.array(lo), np.array(hi)
    qs = rng.uniform(lo[0], hi[0])
    qg = rng.uniform(lo[-1], hi[-1])
    return [box(lo[i], hi[i]) for i in range(k)], lo, hi, qs, qg


def _slsqp_corridor(lo, hi, qs, qg, x0):
    """Local optimum of the same corridor problem by SLSQP (interfaces are boxes: bounds)."""
    k, d = lo.shape
    ilo = np.maximum(lo[:-1], lo[1:])
    ihi = np.minimum(hi[:-1], hi[1:])

    def f(z):
        pts = np.vstack([qs, z.reshape(k - 1, d), qg])
        diff = np.diff(pts, axis=0)
        nrm = np.sqrt((diff**2).sum(axis=1) + 1e-16)
        g = np.zeros_like(pts)
        u = diff / nrm[:, None]
        g[1:] += u
        g[:-1] -= u
        return nrm.sum(), g[1:-1].reshape(-1)

    bounds = list(zip(ilo.reshape(-1), ihi.reshape(-1)))
    r = minimize(f, x0, jac=True, method="SLSQP", bounds=bounds,
                 options={"maxiter": 500, "ftol": 1e-12})
    z = np.clip(r.x, ilo.reshape(-1), ihi.reshape(-1))
    return path_length(np.vstack([qs, z.reshape(k - 1, d), qg]))


@pytest.mark.parametrize("d,k,seed", [(3, 4, 0), (3, 6, 1), (7, 5, 2), (7, 8, 3)])
def test_polish_random_box_corridors_vs_slsqp(d, k, seed):
    rng = np.random.default_rng(seed)
    regions, lo, hi, qs, qg = _box_corridor(rng, d, k)
    res = cv.corridor_polish(regions, qs, qg)
    assert res.status == "optimal"
    assert res.cost == pytest.approx(path_length(res.waypoints), abs=1e-12)
    ilo, ihi = np.maximum(lo[:-1], lo[1:]), np.minimum(hi[:-1], hi[1:])
    starts = [0.5 * (ilo + ihi)] + [rng.uniform(ilo, ihi) for _ in range(4)]
    best = min(_slsqp_corridor(lo, hi, qs, qg, s.reshape(-1)) for s in starts)
    assert res.cost <= best + 1e-6
    assert res.cost >= best - 1e-3  # and SLSQP (convex problem) reaches it too


@pytest.mark.parametrize("d,seed", [(2, 4), (7, 5), (14, 6)])
def test_polish_waypoints_lie_in_both_neighbours(d, seed):
    rng = np.random.default_rng(seed)
    # each region holds the ball of radius 0.3 about its centre; centres 0.1·√d <= 0.38 apart
    centers = [np.full(d, 0.1 * i) for i in range(6)]
    regions = [random_polytope(rng, c, 8 * d, 0.6) for c in centers]
    res = cv.corridor_polish(regions, centers[0], centers[-1])
    assert res.status == "optimal"
    assert inside(regions[0], res.waypoints[0], 1e-7)
    for i in range(1, len(regions)):
        x = res.waypoints[i]
        assert inside(regions[i - 1], x, 1e-7) and inside(regions[i], x, 1e-7)
    assert res.cost >= np.linalg.norm(centers[-1] - centers[0]) - 1e-9


def test_polish_single_region_is_the_straight_segment():
    res = cv.corridor_polish([box([0, 0, 0], [1, 1, 1])], [0.1, 0.2, 0.3], [0.9, 0.8, 0.7])
    assert res.status == "optimal" and res.iterations == 0
    np.testing.assert_allclose(res.waypoints, [[0.1, 0.2, 0.3], [0.9, 0.8, 0.7]])
    assert res.cost == pytest.approx(math.sqrt(0.64 + 0.36 + 0.16))


def test_polish_disjoint_regions_are_infeasible():
    res = cv.corridor_polish([box([0, 0], [1, 1]), box([2, 0], [3, 1])], [0.5, 0.5], [2.5, 0.5])
    assert res.status == "infeasible"
    assert res.cost == math.inf and res.waypoints.shape == (0, 2)
    # an empty interface in the middle of a longer corridor, too
    res = cv.corridor_polish(
        [box([0, 0], [1, 1]), box([0.5, 0], [2, 1]), box([2.5, 0], [3, 1]), box([2.8, 0], [4, 1])],
        [0.5, 0.5], [3.5, 0.5],
    )
    assert res.status == "infeasible"


def test_polish_endpoint_outside_its_region_is_infeasible():
    res = cv.corridor_polish([L_X1, L_X2], [-0.1, 0.5], L_QG)
    assert res.status == "infeasible" and res.iterations == 0


def test_polish_accepts_objects_with_A_b_and_tuples():
    as_objects = cv.corridor_polish([_Poly(*L_X1), _Poly(*L_X2)], L_QS, L_QG)
    as_tuples = cv.corridor_polish([L_X1, L_X2], L_QS, L_QG)
    assert as_objects.cost == pytest.approx(as_tuples.cost, abs=1e-12)
    with pytest.raises(TypeError):
        cv.corridor_polish([object()], L_QS, L_QG)
    with pytest.raises(ValueError):
        cv.corridor_polish([L_X1], [0.0, 0.0, 0.0], L_QG)


def test_polish_timing_8_regions_14d(capsys):
    rng = np.random.default_rng(7)
    d = 14
    centers = [np.full(d, 0.3 * i) for i in range(8)]
    regions = [random_polytope(rng, c, 100, 1.5) for c in centers]
    res = cv.corridor_polish(regions, centers[0], centers[-1])
    assert res.status == "optimal"
    with capsys.disabled():
        print(f"\n[timing] corridor_polish 8 regions x 100 rows, d=14: "
              f"{res.solve_time * 1e3:.1f} ms, {res.iterations} iterations")


# ---------------------------------------------------------------------------------------------
# region_path_restriction
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("d,k,seed", [(3, 4, 10), (7, 6, 11)])
def test_restriction_goal_in_last_equals_polish_and_bounds_the_open_path(d, k, seed):
    rng = np.random.default_rng(seed)
    regions, lo, hi, qs, qg = _box_corridor(rng, d, k)
    closed = cv.region_path_restriction(regions, qs, qg, goal_in_last=True)
    polish = cv.corridor_polish(regions, qs, qg)
    assert closed.status == "optimal"
    assert closed.cost == pytest.approx(polish.cost, abs=1e-9)
    np.testing.assert_allclose(closed.waypoints, polish.waypoints, atol=1e-6)
    # Admissibility: the path over the first j regions plus a shortcut never exceeds the cost
    # of the full path (j = k: goal in X_k, equal up to tolerance).
    for j in range(1, k + 1):
        open_ = cv.region_path_restriction(regions[:j], qs, qg, goal_in_last=False)
        assert open_.status == "optimal"
        assert open_.waypoints.shape == (j + 2, d)
        np.testing.assert_allclose(open_.waypoints[-1], qg)
        assert open_.cost <= closed.cost + 1e-7
        assert open_.cost >= np.linalg.norm(qg - qs) - 1e-9
        for i in range(1, j + 1):  # knots: in X_i and, except the last, in X_{i+1}
            x = open_.waypoints[i]
            assert inside(regions[i - 1], x, 1e-7)
            if i < j:
                assert inside(regions[i], x, 1e-7)
    assert open_.cost == pytest.approx(closed.cost, abs=1e-7)


def test_restriction_open_path_hand_computed():
    # X_1 = [0,1]², X_2 = [1,2]×[0,0.2]; q_s = (0.5, 0.9), goal (4, 0.9) outside X_2.  The shared
    # knot lies on {1}×[0,0.2], best at (1, 0.2); from there the shortcut goes straight to the
    # goal, so the last knot collapses onto it: cost |(0.5, 0.7)| + |(3, 0.7)|.
    X1, X2 = box([0, 0], [1, 1]), box([1, 0], [2, 0.2])
    qs, qg = np.array([0.5, 0.9]), np.array([4.0, 0.9])
    res = cv.region_path_restriction([X1, X2], qs, qg, goal_in_last=False)
    assert res.status == "optimal"
    assert res.cost == pytest.approx(math.hypot(0.5, 0.7) + math.hypot(3.0, 0.7), abs=1e-7)
    np.testing.assert_allclose(res.waypoints[1:3], [[1.0, 0.2], [1.0, 0.2]], atol=1e-6)
    assert cv.region_path_restriction([X1, X2], qs, qg, goal_in_last=True).status == "infeasible"
    # goal in X_2: the closed path bends at (1, 0.2) again, the shortcut has length 0
    qg2 = np.array([1.8, 0.1])
    closed = cv.region_path_restriction([X1, X2], qs, qg2, goal_in_last=True)
    open_ = cv.region_path_restriction([X1, X2], qs, qg2, goal_in_last=False)
    expected = math.hypot(0.5, 0.7) + math.hypot(0.8, 0.1)
    assert closed.cost == pytest.approx(expected, abs=1e-7)
    assert open_.cost == pytest.approx(expected, abs=1e-7)


# ---------------------------------------------------------------------------------------------
# informed_bound
# ---------------------------------------------------------------------------------------------


def test_informed_bound_far_box_vs_grid():
    F = box([3.0, 1.0], [4.0, 2.5])
    qs, qg = np.array([0.0, 0.0]), np.array([1.0, -0.5])
    g = np.linspace(0.0, 1.0, 801)
    X, Y = np.meshgrid(3.0 + g, 1.0 + 1.5 * g)
    grid = np.hypot(X - qs[0], Y - qs[1]) + np.hypot(X - qg[0], Y - qg[1])
    val = cv.informed_bound(F, qs, qg)
    assert val <= grid.min() + 1e-9
    assert val >= grid.min() - 2 * 2.0 * 1.5 / 800
    # the closest corner (3, 1) is the minimiser: |(3, 1)| + |(2, 1.5)|
    assert val == pytest.approx(math.hypot(3, 1) + math.hypot(2, 1.5), abs=1e-7)


def test_informed_bound_box_containing_segment_is_the_distance():
    F = box([-1, -1, -1], [2, 2, 2])
    qs, qg = np.array([0.0, 0.5, 0.2]), np.array([1.5, 1.0, -0.5])
    assert cv.informed_bound(F, qs, qg) == pytest.approx(np.linalg.norm(qg - qs), abs=1e-7)


def test_informed_bound_empty_is_inf():
    A, b = box([0, 0], [1, 1])
    empty = (np.vstack([A, [[1.0, 1.0]]]), np.concatenate([b, [-0.5]]))
    assert cv.informed_bound(empty, [0, 0], [1, 1]) == math.inf
    zero_row = (np.zeros((1, 2)), np.array([-1.0]))
    assert cv.informed_bound(zero_row, [0, 0], [1, 1]) == math.inf


def test_informed_bound_failed_solve_falls_back_to_distance():
    F = box([3.0, 1.0], [4.0, 2.5])
    val = cv.informed_bound(F, [0.0, 0.0], [1.0, 0.0], settings={"max_iter": 1})
    assert val == pytest.approx(1.0)  # the trivial, still valid, lower bound


def test_clarabel_status_map_claims_only_what_clarabel_proved():
    """One map for every program: optimal (incl. AlmostSolved), infeasible only when proven."""
    import clarabel

    from ompl_gcscert.geometry.clarabel import ConvexStatus, convex_status

    S = clarabel.SolverStatus
    assert convex_status(S.Solved) is convex_status(S.AlmostSolved) is ConvexStatus.OPTIMAL
    assert convex_status(S.PrimalInfeasible) is ConvexStatus.INFEASIBLE
    others = [v for k, v in vars(S).items() if not k.startswith("_") and k not in
              ("Solved", "AlmostSolved", "PrimalInfeasible")]
    assert len(others) >= 8 and S.AlmostPrimalInfeasible in others
    assert {convex_status(v) for v in others} == {ConvexStatus.FAILED}
    assert cv.ConvexStatus is ConvexStatus  # convex re-exports the glue's enum


def test_almost_infeasible_prunes_nothing_and_returns_no_path(monkeypatch):
    """A reduced-accuracy infeasibility verdict is not a proof: ℓ(F) falls back to the distance
    (pruning stays lossless) and a path program returns no path, though the solver's x is fine."""
    import clarabel

    real = clarabel.DefaultSolver

    class AlmostInfeasible:
        def __init__(self, *args):
            self.inner = real(*args)

        def solve(self):
            sol = self.inner.solve()
            assert str(sol.status) == "Solved"
            return type("Sol", (), {"status": clarabel.SolverStatus.AlmostPrimalInfeasible,
                                    "x": sol.x, "obj_val": sol.obj_val,
                                    "obj_val_dual": sol.obj_val_dual,
                                    "iterations": sol.iterations})()

    F = box([3.0, 1.0], [4.0, 2.5])
    honest = cv.informed_bound(F, [0.0, 0.0], [1.0, 0.0])
    polish = cv.corridor_polish([box([0, 0], [2, 1]), box([1, 0], [3, 3])], [0.5, 0.5], [2.5, 2.5])
    assert honest > 1.0 + 1e-3 and polish.status == "optimal"
    monkeypatch.setattr(clarabel, "DefaultSolver", AlmostInfeasible)
    assert cv.informed_bound(F, [0.0, 0.0], [1.0, 0.0]) == pytest.approx(1.0)
    bad = cv.corridor_polish([box([0, 0], [2, 1]), box([1, 0], [3, 3])], [0.5, 0.5], [2.5, 2.5])
    assert bad.status is cv.ConvexStatus.FAILED and bad.waypoints.shape == (0, 2)
    assert bad.cost == math.inf


def test_informed_bound_batch_matches_single_calls(capsys):
    rng = np.random.default_rng(8)
    d = 14
    qs, qg = np.zeros(d), np.full(d, 0.5)
    polys = [random_polytope(rng, rng.normal(size=d), 100, 0.6) for _ in range(30)]
    polys += [random_polytope(rng, rng.normal(size=d), 60, 0.6) for _ in range(10)]
    polys.insert(5, (np.zeros((1, d)), np.array([-1.0])))  # empty
    A0, b0 = box(np.full(d, 2.0), np.full(d, 3.0))
    polys.insert(9, (np.vstack([A0, -A0[:1]]), np.concatenate([b0, [-3.5]])))  # empty, 29 rows
    t0 = time.perf_counter()
    single = np.array([cv.informed_bound(p, qs, qg) for p in polys])
    t1 = time.perf_counter()
    batch = cv.informed_bound_batch(polys, qs, qg)
    t2 = time.perf_counter()
    assert batch.shape == (len(polys),)
    assert single[5] == math.inf and single[9] == math.inf
    np.testing.assert_array_equal(np.isinf(batch), np.isinf(single))
    fin = np.isfinite(single)
    np.testing.assert_allclose(batch[fin], single[fin], rtol=1e-6)
    assert np.all(single[fin] >= np.linalg.norm(qg - qs) - 1e-9)
    with capsys.disabled():
        print(f"\n[timing] informed_bound d=14, ~100 rows: {(t1 - t0) / len(polys) * 1e3:.2f} ms"
              f"/call single, {(t2 - t1) / len(polys) * 1e3:.2f} ms/poly batched")


def test_informed_program_matches_generic_builder():
    rng = np.random.default_rng(9)
    d = 5
    A, b = random_polytope(rng, np.zeros(d), 20, 1.0)
    qs, qg = rng.normal(size=d), rng.normal(size=d)
    Am, rhs, q, _ = programs.informed_program(A, b, qs, qg)
    none = (np.zeros((0, d)), np.zeros(0))
    prog = programs.path_program([programs.Knot(qs, *none), programs.Knot(None, A, b), programs.Knot(qg, *none)], d)
    assert abs(Am - prog.A).max() == 0.0
    np.testing.assert_array_equal(rhs, prog.b)
    np.testing.assert_array_equal(q, prog.q)


# ---------------------------------------------------------------------------------------------
# max_volume_inscribed_ellipsoid
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["socp", "psd"])
def test_mvie_of_a_box_is_the_axis_ellipsoid(method):
    a = np.array([0.5, 1.0, 2.0, 3.0])
    shift = np.array([1.0, -2.0, 0.0, 5.0])
    C, c = cv.max_volume_inscribed_ellipsoid(*box(shift - a, shift + a), method=method)
    np.testing.assert_allclose(C, np.diag(a), atol=1e-6)
    np.testing.assert_allclose(c, shift, atol=1e-6)


@pytest.mark.parametrize("d", [2, 4, 6])
def test_mvie_of_the_standard_simplex(d):
    # The MVIE of a simplex is the affine image of a regular simplex's in-ball: for
    # {x >= 0, Σx <= 1} it is centred at the centroid with det C = (d(d+1))^(-d/2) (d+1)^(-1/2)
    # (d = 2: the Steiner inellipse, area π/(3√3) × 1/2).
    A = np.vstack([-np.eye(d), np.ones((1, d))])
    b = np.concatenate([np.zeros(d), [1.0]])
    C, c = cv.max_volume_inscribed_ellipsoid(A, b)
    expected = -0.5 * d * math.log(d * (d + 1)) - 0.5 * math.log(d + 1)
    assert np.linalg.slogdet(C)[1] == pytest.approx(expected, abs=1e-7)
    # log det is flat to second order at its maximiser: a 1e-8 gap leaves the centre ~1e-6 off
    np.testing.assert_allclose(c, np.full(d, 1.0 / (d + 1)), atol=2e-5)
    tight = {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11}
    C, c = cv.max_volume_inscribed_ellipsoid(A, b, settings=tight)
    np.testing.assert_allclose(c, np.full(d, 1.0 / (d + 1)), atol=1e-6)


def _fit_scale(A, b, C, c):
    """Largest s <= 1 with {s C u + c} inside {A x <= b} (0 if c is outside)."""
    slack = b - A @ c
    if np.any(slack < 0):
        return 0.0
    return min(1.0, float(np.min(slack / np.linalg.norm(A @ C, axis=1))))


@pytest.mark.parametrize("d,m,seed", [(3, 20, 12), (6, 40, 13)])
def test_mvie_random_polytope_inside_and_locally_maximal(d, m, seed):
    rng = np.random.default_rng(seed)
    A, b = random_polytope(rng, rng.normal(size=d), m, 1.0)
    C, c = cv.max_volume_inscribed_ellipsoid(A, b)
    np.testing.assert_allclose(C, C.T, atol=1e-12)
    assert np.linalg.eigvalsh(C).min() > 0
    # sampled boundary points inside
    u = rng.normal(size=(2000, d))
    u /= np.linalg.norm(u, axis=1)[:, None]
    assert np.all((c + u @ C.T) @ A.T <= b + 1e-7)
    logdet = np.linalg.slogdet(C)[1]
    # at least the Chebyshev ball
    x0, r = cv.chebyshev_ball(A / np.linalg.norm(A, axis=1)[:, None],
                               b / np.linalg.norm(A, axis=1))
    assert logdet >= d * math.log(r) - 1e-7
    # and no perturbed candidate, shrunk to fit, is larger
    for _ in range(200):
        S = rng.normal(size=(d, d))
        C2 = C + 0.05 * (S + S.T) * np.abs(C).max()
        c2 = c + 0.05 * rng.normal(size=d) * np.abs(C).max()
        s = _fit_scale(A, b, C2, c2)
        if s > 0 and np.linalg.eigvalsh(C2).min() > 0:
            assert np.linalg.slogdet(s * C2)[1] <= logdet + 1e-6
    # the two formulations agree
    C_psd, c_psd = cv.max_volume_inscribed_ellipsoid(A, b, method="psd")
    np.testing.assert_allclose(C_psd, C, atol=1e-5)
    np.testing.assert_allclose(c_psd, c, atol=1e-5)


def test_mvie_rejects_empty_flat_and_unbounded():
    A, b = box([0, 0], [1, 1])
    with pytest.raises(ValueError, match="empty"):
        cv.max_volume_inscribed_ellipsoid(np.vstack([A, [[1.0, 1.0]]]), np.append(b, -0.5))
    with pytest.raises(ValueError, match="empty"):
        cv.max_volume_inscribed_ellipsoid(np.zeros((1, 2)), np.array([-1.0]))
    with pytest.raises(ValueError, match="no interior"):
        cv.max_volume_inscribed_ellipsoid(*box([0, 0], [0, 1]))
    with pytest.raises(ValueError, match="unbounded"):
        cv.max_volume_inscribed_ellipsoid(A[:3], b[:3])  # one face missing
    with pytest.raises(ValueError, match="unbounded"):  # a slab, enough rows
        cv.max_volume_inscribed_ellipsoid(np.array([[1.0, 0], [-1, 0], [2, 0], [-2, 0]]),
                                          np.ones(4))
    with pytest.raises(ValueError, match="unbounded"):  # a cone-like wedge, 4 rows
        cv.max_volume_inscribed_ellipsoid(np.array([[1.0, 0], [-1, 0], [0, 1], [1, 1]]),
                                          np.ones(4))


def test_mvie_thin_box_keeps_its_aspect():
    C, c = cv.max_volume_inscribed_ellipsoid(*box([-1e-4, -100], [1e-4, 100]))
    np.testing.assert_allclose(np.diag(C), [1e-4, 100], rtol=1e-5)


def test_mvie_timing_d14_m150(capsys):
    rng = np.random.default_rng(14)
    A, b = random_polytope(rng, np.zeros(14), 150, 1.0)
    t0 = time.perf_counter()
    C, c = cv.max_volume_inscribed_ellipsoid(A, b)
    t1 = time.perf_counter()
    u = rng.normal(size=(500, 14))
    u /= np.linalg.norm(u, axis=1)[:, None]
    assert np.all((c + u @ C.T) @ A.T <= b + 1e-7)
    with capsys.disabled():
        print(f"\n[timing] MVIE d=14, m=150 (socp): {(t1 - t0) * 1e3:.0f} ms")
