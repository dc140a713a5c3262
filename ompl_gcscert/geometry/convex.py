"""The conic programs of the planner, each a small function over Clarabel.

Every program here is assembled directly as sparse triplets (no modelling layer) in Clarabel's
form ``min ½ zᵀPz + qᵀz  s.t.  A z + s = b,  s ∈ K``, and works on plain arrays: a polytope is
any object with ``.A`` and ``.b`` attributes (e.g. :class:`ompl_gcscert.geometry.polytope.HPolytope`) or a
tuple ``(A, b)``, meaning ``{x : A x <= b}``.  Configurations are in the planner's configuration
units (radians / metres), costs are Euclidean lengths in the same units, times are seconds.

Programs
--------
- :func:`corridor_polish` — shortest polyline through a region corridor, one free waypoint per
  interface (the paper's corridor polish).
- :func:`region_path_restriction` — the GCS* convex restriction of a region path (Chia et al.
  2024), with the admissible shortcut-to-goal heuristic for open paths.
- :func:`informed_bound` / :func:`informed_bound_batch` — ℓ(F) of the paper's Eq. (ell).
- :func:`max_volume_inscribed_ellipsoid` — the MVIE of a polytope, for the IRIS-ZO grower.

The path programs (the first three) are one SOCP family, built by :func:`path_program`: a chain of
knots, each either fixed or free in an intersection of polytopes, with the sum of the Euclidean
lengths of consecutive knot differences as cost (epigraph variables in second-order cones).

This module imports neither OMPL nor pinocchio.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import clarabel
import numpy as np
import scipy.sparse as sp

from .programs import (
    Knot,
    PolytopeLike,
    chain_knots,
    clean_rows,
    fixed_knots_ok,
    informed_data,
    informed_program,
    path_program,
    point,
    polytope_rows,
    read_knots,
    stacked_csc,
)
from .clarabel import (
    DUAL_INFEASIBLE_OR_ALMOST,
    PRIMAL_INFEASIBLE_OR_ALMOST,
    ConvexStatus,
    SettingsLike,
    as_settings,
    convex_status,
)

__all__ = [
    "ConvexResult",
    "ConvexStatus",
    "PolytopeLike",
    "chebyshev_ball",
    "corridor_polish",
    "informed_bound",
    "informed_bound_batch",
    "max_volume_inscribed_ellipsoid",
    "region_path_restriction",
]

_LOG = logging.getLogger("ompl_gcscert")

_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class ConvexResult:
    """Result of a path program.

    Attributes
    ----------
    status
        ``"optimal"`` (Clarabel Solved / AlmostSolved), ``"infeasible"`` (PrimalInfeasible, or a
        fixed endpoint outside its region by more than :data:`~ompl_gcscert.geometry.programs.MEMBERSHIP_TOL`), else ``"failed"``.
    cost
        Length of the returned polyline (configuration units); ``inf`` unless optimal.
    waypoints
        ``(n, d)`` polyline including both endpoints; ``(0, d)`` unless optimal.
    solve_time
        Wall-clock seconds for the whole call: assembly, Clarabel setup and solve.
    iterations
        Interior-point iterations (0 when no solve was needed).
    """

    status: ConvexStatus
    cost: float
    waypoints: np.ndarray
    solve_time: float
    iterations: int


# ---------------------------------------------------------------------------------------------
# The path SOCP family (shared by corridor_polish, region_path_restriction, informed_bound)
# ---------------------------------------------------------------------------------------------


def _solve_path(knots: Sequence[Knot], d: int, settings: SettingsLike, t0: float) -> ConvexResult:
    """Solve a path program and package the polyline as a :class:`ConvexResult`."""
    empty = np.zeros((0, d))
    if not fixed_knots_ok(knots):
        return ConvexResult(ConvexStatus.INFEASIBLE, math.inf, empty, time.perf_counter() - t0, 0)
    if all(k.fixed is not None for k in knots):
        pts = np.array([k.fixed for k in knots])
        cost = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        return ConvexResult(ConvexStatus.OPTIMAL, cost, pts, time.perf_counter() - t0, 0)
    prog = path_program(knots, d)
    sol = clarabel.DefaultSolver(prog.P, prog.q, prog.A, prog.b, prog.cones,
                                 as_settings(settings)).solve()
    status = convex_status(sol.status)
    if status is not ConvexStatus.OPTIMAL:
        _LOG.debug("path program (%d knots, d=%d): Clarabel %s", len(knots), d, sol.status)
        return ConvexResult(status, math.inf, empty, time.perf_counter() - t0, int(sol.iterations))
    pts = read_knots(prog, np.asarray(sol.x))
    cost = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return ConvexResult(status, cost, pts, time.perf_counter() - t0, int(sol.iterations))


def corridor_polish(
    regions: Sequence[PolytopeLike],
    q_start: Any,
    q_goal: Any,
    *,
    settings: SettingsLike = None,
) -> ConvexResult:
    """Shortest polyline (length in configuration units) through a corridor X_1..X_k.

    One free waypoint ``x_i ∈ X_i ∩ X_{i+1}`` per interface, ``x_0 = q_start ∈ X_1`` and
    ``x_k = q_goal ∈ X_k``; minimises ``Σ ||x_i − x_{i−1}||₂``, so segment ``i`` lies in ``X_i``
    by convexity.  ``k = 1`` gives the straight segment without a solve.  ``waypoints`` has shape
    ``(k + 1, d)``.  A start or goal outside its region (by more than :data:`~ompl_gcscert.geometry.programs.MEMBERSHIP_TOL`)
    yields status ``"infeasible"``.
    """
    t0 = time.perf_counter()
    knots, d = chain_knots(regions, q_start, q_goal, goal_in_last=True)
    return _solve_path(knots, d, settings, t0)


def region_path_restriction(
    regions: Sequence[PolytopeLike],
    q_start: Any,
    q_goal: Any,
    *,
    goal_in_last: bool = True,
    settings: SettingsLike = None,
) -> ConvexResult:
    """The GCS* convex restriction of a region path (Chia et al. 2024); cost in config units.

    Region ``i`` carries knots ``x_{i,0}, x_{i,1} ∈ X_i`` with ``x_{i,1} = x_{i+1,0}`` (stored once,
    so the shared knot lives in ``X_i ∩ X_{i+1}``), ``x_{1,0} = q_start`` and segment costs
    ``||x_{i,1} − x_{i,0}||``.  With ``goal_in_last`` the last knot is ``q_goal`` (identical to
    :func:`corridor_polish`, waypoints ``(k + 1, d)``); otherwise ``x_{k,1} ∈ X_k`` is free and an
    unconstrained shortcut ``||q_goal − x_{k,1}||`` is added — the admissible ``f = g + h`` of a
    GCS* path ending short of the goal (waypoints ``(k + 2, d)``, the last one ``q_goal``).
    """
    t0 = time.perf_counter()
    knots, d = chain_knots(regions, q_start, q_goal, goal_in_last=goal_in_last)
    return _solve_path(knots, d, settings, t0)


# ---------------------------------------------------------------------------------------------
# Informed bound ℓ(F)
# ---------------------------------------------------------------------------------------------


def _bound_from_solution(sol: Any, qs: np.ndarray, qg: np.ndarray) -> float:
    """ℓ(F) from a Clarabel solution: +inf if infeasible, a certified-side value otherwise.

    For an optimal solve the value is Clarabel's dual objective (a lower bound up to the dual
    residual), clipped to ``[||q_s − q_g||, primal objective]``; for a failed solve it is the
    trivial lower bound ``||q_s − q_g||``, so pruning with it stays lossless.
    """
    status = convex_status(sol.status)
    floor = float(np.linalg.norm(qg - qs))
    if status is ConvexStatus.INFEASIBLE:
        return math.inf
    if status is ConvexStatus.FAILED:
        _LOG.warning("informed_bound: Clarabel %s; using ||q_s - q_g||", sol.status)
        return floor
    return min(max(floor, float(sol.obj_val_dual)), max(floor, float(sol.obj_val)))


def informed_bound(
    poly: PolytopeLike, q_start: Any, q_goal: Any, *, settings: SettingsLike = None
) -> float:
    """ℓ(F) = min_{x ∈ F} ||x − q_s|| + ||x − q_g|| (configuration units); +inf for empty F.

    A small SOCP (one free point, two second-order cones): ~1.9 ms per call for an interface of
    100 rows in 14-D, of which ~0.7 ms is assembly and Clarabel setup (amortised by
    :func:`informed_bound_batch`) and ~1.2 ms the ~11 interior-point iterations.  See
    :func:`_bound_from_solution` for how the value is read (a lower bound, lossless for pruning).
    """
    A, b = polytope_rows(poly)
    d = A.shape[1]
    qs, qg = point(q_start, d, "q_start"), point(q_goal, d, "q_goal")
    clean = clean_rows(A, b)
    if clean is None:
        return math.inf
    Am, rhs, q, cones = informed_program(*clean, qs, qg)
    sol = clarabel.DefaultSolver(sp.csc_matrix((d + 2, d + 2)), q, Am, rhs, cones,
                                 as_settings(settings)).solve()
    return _bound_from_solution(sol, qs, qg)


def informed_bound_batch(
    polys: Sequence[PolytopeLike], q_start: Any, q_goal: Any, *, settings: SettingsLike = None
) -> np.ndarray:
    """ℓ(F) for every polytope (configuration units, shape ``(len(polys),)``; +inf where empty).

    Polytopes with the same number of (kept) rows share one Clarabel solver: the first is set up,
    the others overwrite its ``A`` values and ``b`` in place (same sparsity pattern, presolve
    off), which skips allocation, equilibration and the symbolic factorisation.  Interior-point
    iterations are not warm-started, so only setup is saved: ~1.5 ms per polytope instead of
    ~1.9 ms (100 rows, 14-D).  Values equal those of :func:`informed_bound` up to solver tolerance
    (the reused equilibration scaling changes the iterates slightly).
    """
    out = np.full(len(polys), math.inf)
    if len(polys) == 0:
        return out
    raw = [polytope_rows(p) for p in polys]
    d = raw[0][0].shape[1]
    if any(A.shape[1] != d for A, _ in raw):
        raise ValueError("polytopes have different dimensions")
    qs, qg = point(q_start, d, "q_start"), point(q_goal, d, "q_goal")
    groups: dict[int, list[tuple[int, np.ndarray, np.ndarray]]] = {}
    for i, (A, b) in enumerate(raw):
        clean = clean_rows(A, b)
        if clean is not None:
            groups.setdefault(clean[0].shape[0], []).append((i, *clean))
    st = as_settings(settings, presolve_enable=False, input_sparse_dropzeros=False)
    P = sp.csc_matrix((d + 2, d + 2))
    for members in groups.values():
        solver = None
        for i, A, b in members:
            if solver is None:
                Am, rhs, q, cones = informed_program(A, b, qs, qg)
                solver = clarabel.DefaultSolver(P, q, Am, rhs, cones, st)
                if not solver.is_data_update_allowed():  # the caller's settings forbid it
                    out[i] = _bound_from_solution(solver.solve(), qs, qg)
                    solver = None
                    continue
            else:
                data, rhs = informed_data(A, b, qs, qg)
                solver.update(A=data, b=rhs)
            out[i] = _bound_from_solution(solver.solve(), qs, qg)
    return out


# ---------------------------------------------------------------------------------------------
# Maximum-volume inscribed ellipsoid
# ---------------------------------------------------------------------------------------------


def _tril_index(d: int) -> np.ndarray:
    """``idx[i, j]`` = variable number of entry ``(i, j)``, ``i >= j``, of a lower-triangular
    matrix stored row by row; ``-1`` above the diagonal."""
    idx = -np.ones((d, d), dtype=int)
    r, c = np.tril_indices(d)
    idx[r, c] = np.arange(r.size)
    return idx


def _mvie_socp(A: np.ndarray, b: np.ndarray, st: clarabel.DefaultSettings):
    """MVIE as ``{L u + c}``, ``L`` lower triangular: max Σ log L_ii, ``||Lᵀa_i|| + a_iᵀc <= b_i``.

    Every nondegenerate ellipsoid is ``{L u + c : ||u|| <= 1}`` for exactly one lower-triangular
    ``L`` with positive diagonal (Cholesky of ``C Cᵀ``), ``log det C = Σ log L_ii``, and the support
    function ``sup_u aᵀ L u = ||Lᵀ a||`` is convex in ``L``: an exact SOCP + exponential-cone
    model without a PSD cone.  Variables ``[vec L (d(d+1)/2), c (d), w (d)]``, ``w_r <= log L_rr``.
    """
    m, d = A.shape
    idx = _tril_index(d)
    nL = d * (d + 1) // 2
    oc, ow = nL, nL + d
    n = ow + d
    rows, cols, vals = [], [], []
    # Second-order cones: s = (b_i − a_iᵀc, Lᵀ a_i); (Lᵀ a)_r = Σ_{j >= r} L_jr a_j.
    base = np.arange(m) * (d + 1)
    rows.append(np.repeat(base, d))
    cols.append(np.tile(oc + np.arange(d), m))
    vals.append(A.reshape(-1))
    jj, rr = np.tril_indices(d)  # entry (j, r) with j >= r
    rows.append((base[:, None] + 1 + rr[None, :]).reshape(-1))
    cols.append(np.tile(idx[jj, rr], m))
    vals.append(-A[:, jj].reshape(-1))
    rhs = np.zeros(m * (d + 1))
    rhs[base] = b
    # Exponential cones (w_r, 1, L_rr): 1·exp(w_r / 1) <= L_rr.
    e0 = m * (d + 1) + 3 * np.arange(d)
    rows += [e0, e0 + 2]
    cols += [ow + np.arange(d), idx[np.arange(d), np.arange(d)]]
    vals += [-np.ones(d), -np.ones(d)]
    rhs = np.concatenate([rhs, np.tile([0.0, 1.0, 0.0], d)])
    Am = stacked_csc(rows, cols, vals, (rhs.size, n))
    q = np.zeros(n)
    q[ow:] = -1.0
    cones = [clarabel.SecondOrderConeT(d + 1)] * m + [clarabel.ExponentialConeT()] * d
    sol = clarabel.DefaultSolver(sp.csc_matrix((n, n)), q, Am, rhs, cones, st).solve()
    x = np.asarray(sol.x)
    L = np.zeros((d, d))
    L[np.tril_indices(d)] = x[:nL]
    # C = (L Lᵀ)^{1/2}, the symmetric PSD generator of the same ellipsoid.
    w, V = np.linalg.eigh(L @ L.T)
    C = (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T
    return sol, C, x[oc:ow]


def _mvie_psd(A: np.ndarray, b: np.ndarray, st: clarabel.DefaultSettings):
    """MVIE by the standard log-det reformulation with a PSD cone (reference formulation).

    max Σ w_r  s.t.  [[C, Z], [Zᵀ, Diag Z]] ⪰ 0 (Z lower triangular), ``w_r <= log Z_rr``,
    ``||C a_i|| + a_iᵀ c <= b_i``.  Clarabel's ``PSDTriangleConeT(n)`` vectorises the upper
    triangle column by column, off-diagonal entries scaled by √2 (checked against Clarabel 0.11).
    Variables ``[C upper (d(d+1)/2), Z lower (d(d+1)/2), c (d), w (d)]``.
    """
    m, d = A.shape
    nT = d * (d + 1) // 2
    cidx = _tril_index(d).T  # C stored by its upper triangle: cidx[i, j] for i <= j
    cfull = np.where(cidx >= 0, cidx, cidx.T)  # symmetric lookup
    zidx = nT + _tril_index(d)
    oc, ow = 2 * nT, 2 * nT + d
    n = ow + d
    rows, cols, vals, rhs = [], [], [], []
    # SOC: s = (b_i − a_iᵀc, C a_i); (C a)_r = Σ_j C_rj a_j.
    base = np.arange(m) * (d + 1)
    rows.append(np.repeat(base, d))
    cols.append(np.tile(oc + np.arange(d), m))
    vals.append(A.reshape(-1))
    rr, jj = np.indices((d, d)).reshape(2, -1)
    rows.append((base[:, None] + 1 + rr[None, :]).reshape(-1))
    cols.append(np.tile(cfull[rr, jj], m))
    vals.append(-A[:, jj].reshape(-1))
    soc_rhs = np.zeros(m * (d + 1))
    soc_rhs[base] = b
    rhs.append(soc_rhs)
    # PSD cone on M (2d × 2d), upper triangle column-major, s = svec(M) = −A z.
    r0 = m * (d + 1)
    N = 2 * d
    k = 0
    for j in range(N):
        for i in range(j + 1):
            var = -1
            if j < d:
                var = cidx[i, j]
            elif i < d:
                if i >= j - d:  # M[i, j] = Z[i, j − d], Z lower triangular
                    var = zidx[i, j - d]
            elif i == j:  # M[i, i] = Z[i − d, i − d]
                var = zidx[i - d, i - d]
            if var >= 0:
                rows.append(np.array([r0 + k]))
                cols.append(np.array([var]))
                vals.append(np.array([-(1.0 if i == j else _SQRT2)]))
            k += 1
    rhs.append(np.zeros(k))
    # Exponential cones (w_r, 1, Z_rr).
    e0 = r0 + k + 3 * np.arange(d)
    rows += [e0, e0 + 2]
    cols += [ow + np.arange(d), zidx[np.arange(d), np.arange(d)]]
    vals += [-np.ones(d), -np.ones(d)]
    rhs.append(np.tile([0.0, 1.0, 0.0], d))
    rhs = np.concatenate(rhs)
    Am = stacked_csc(rows, cols, vals, (rhs.size, n))
    q = np.zeros(n)
    q[ow:] = -1.0
    cones = ([clarabel.SecondOrderConeT(d + 1)] * m + [clarabel.PSDTriangleConeT(N)]
             + [clarabel.ExponentialConeT()] * d)
    sol = clarabel.DefaultSolver(sp.csc_matrix((n, n)), q, Am, rhs, cones, st).solve()
    x = np.asarray(sol.x)
    C = x[cfull]
    w, V = np.linalg.eigh(0.5 * (C + C.T))
    C = (V * np.clip(w, 0.0, None)) @ V.T
    return sol, C, x[oc:ow]


def chebyshev_ball(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray | None, float]:
    """Centre and radius of the largest ball in ``{A x <= b}`` (unit rows), by an LP.

    Radius ``-inf`` (centre None) when the polytope is empty, ``+inf`` when balls of any radius
    fit; ``nan`` when Clarabel fails.
    """
    m, d = A.shape
    Am = sp.csc_matrix(np.hstack([A, np.ones((m, 1))]))
    q = np.zeros(d + 1)
    q[-1] = -1.0
    sol = clarabel.DefaultSolver(sp.csc_matrix((d + 1, d + 1)), q, Am, b,
                                 [clarabel.NonnegativeConeT(m)], as_settings(None)).solve()
    if sol.status in PRIMAL_INFEASIBLE_OR_ALMOST:
        return None, -math.inf
    if sol.status in DUAL_INFEASIBLE_OR_ALMOST:
        return None, math.inf
    if convex_status(sol.status) is not ConvexStatus.OPTIMAL:
        return None, math.nan
    x = np.asarray(sol.x)
    return x[:d], float(x[-1])


def _is_bounded(A: np.ndarray) -> bool | None:
    """Whether ``{A x <= b}`` (nonempty) is bounded: its recession cone ``{y : A y <= 0}`` is 0.

    True iff ``rank A = d`` and some ``λ > 0`` has ``Aᵀλ = 0`` (Stiemke's lemma); by scaling,
    ``λ >= 1``.  One LP in ``m`` variables; None when Clarabel fails on it.
    """
    m, d = A.shape
    if np.linalg.matrix_rank(A) < d:
        return False
    Am = sp.vstack([sp.csc_matrix(A.T), -sp.identity(m, format="csc")]).tocsc()
    rhs = np.concatenate([np.zeros(d), -np.ones(m)])
    sol = clarabel.DefaultSolver(sp.csc_matrix((m, m)), np.ones(m), Am, rhs,
                                 [clarabel.ZeroConeT(d), clarabel.NonnegativeConeT(m)],
                                 as_settings(None)).solve()
    status = convex_status(sol.status)
    return None if status is ConvexStatus.FAILED else status is ConvexStatus.OPTIMAL


#: A polytope whose largest inscribed ball has a radius at or below this (configuration units)
#: counts as having no interior.
MIN_INTERIOR_RADIUS = 1e-8


def max_volume_inscribed_ellipsoid(
    A: np.ndarray,
    b: np.ndarray,
    *,
    settings: SettingsLike = None,
    method: Literal["socp", "psd"] = "socp",
) -> tuple[np.ndarray, np.ndarray]:
    """Maximum-volume ellipsoid ``{C u + c : ||u|| <= 1}`` inside ``{x : A x <= b}`` (config units).

    Returns ``(C, c)``: ``C`` symmetric positive definite ``(d, d)`` (semi-axes = its eigenvalues),
    ``c`` the centre ``(d,)``.  Two LPs first (Chebyshev ball, boundedness) give clear errors and
    a well-scaled problem: the MVIE is solved for the polytope translated to the Chebyshev centre
    and divided by the Chebyshev radius.  ``method="socp"`` (default) is the exact Cholesky-factor
    model of :func:`_mvie_socp` (~0.13 s for d = 14, m = 150); ``"psd"`` the textbook PSD-cone
    model of :func:`_mvie_psd` (same optimum, ~5x slower; kept as a cross-check).

    Raises
    ------
    ValueError
        If the polytope is empty, has no interior (Chebyshev radius <= MIN_INTERIOR_RADIUS), or
        is unbounded.
    RuntimeError
        If Clarabel fails on a polytope that has an interior and is bounded.
    """
    A, b = polytope_rows((A, b))
    d = A.shape[1]
    if method not in ("socp", "psd"):
        raise ValueError(f"unknown method {method!r}")
    clean = clean_rows(A, b)
    if clean is None:
        raise ValueError("polytope is empty (a row reads 0 <= b with b < 0)")
    An, bn = clean
    if An.shape[0] <= d:
        raise ValueError(
            f"polytope with {An.shape[0]} rows in {d}-D is empty or unbounded (needs >= d + 1)"
        )
    x0, r = chebyshev_ball(An, bn)
    if math.isnan(r):
        raise RuntimeError("MVIE: Clarabel failed on the Chebyshev-ball LP")
    if r == -math.inf or r < -MIN_INTERIOR_RADIUS:
        raise ValueError("polytope is empty")
    bounded = False if r == math.inf else _is_bounded(An)
    if bounded is None:
        raise RuntimeError("MVIE: Clarabel failed on the boundedness LP")
    if not bounded:
        raise ValueError("polytope is unbounded (the inscribed volume has no maximum)")
    if r <= MIN_INTERIOR_RADIUS:
        raise ValueError(f"polytope has no interior (Chebyshev radius {r:.3g})")
    # y = (x − x0) / r: A y <= (b − A x0) / r, every row at distance >= 1 from the origin.
    by = (bn - An @ x0) / r
    st = as_settings(settings)
    sol, Cy, cy = (_mvie_socp if method == "socp" else _mvie_psd)(An, by, st)
    if convex_status(sol.status) is not ConvexStatus.OPTIMAL or not np.all(np.isfinite(Cy)):
        raise RuntimeError(
            f"MVIE: Clarabel ended with {sol.status} after {sol.iterations} iterations"
        )
    return r * Cy, x0 + r * cy
