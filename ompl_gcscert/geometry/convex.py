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

The path programs (the first three) are one SOCP family, built by :func:`_path_program`: a chain of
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
from typing import Any, Literal, Protocol, TypeAlias

import clarabel
import numpy as np
import scipy.sparse as sp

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
    "corridor_polish",
    "informed_bound",
    "informed_bound_batch",
    "max_volume_inscribed_ellipsoid",
    "region_path_restriction",
]

_LOG = logging.getLogger("ompl_gcscert")

#: A fixed point (start / goal) counts as inside ``{A x <= b}`` when every row, normalised to a
#: unit normal, is violated by at most this distance (configuration units).
MEMBERSHIP_TOL = 1e-7

_SQRT2 = math.sqrt(2.0)


class _HasAB(Protocol):
    @property
    def A(self) -> np.ndarray: ...  # noqa: D102

    @property
    def b(self) -> np.ndarray: ...  # noqa: D102


PolytopeLike: TypeAlias = "_HasAB | tuple[np.ndarray, np.ndarray]"


@dataclass(frozen=True)
class ConvexResult:
    """Result of a path program.

    Attributes
    ----------
    status
        ``"optimal"`` (Clarabel Solved / AlmostSolved), ``"infeasible"`` (PrimalInfeasible, or a
        fixed endpoint outside its region by more than :data:`MEMBERSHIP_TOL`), else ``"failed"``.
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
# Input handling
# ---------------------------------------------------------------------------------------------


def _stacked_csc(rows: list, cols: list, vals: list, shape: tuple[int, int]) -> sp.csc_matrix:
    """CSC matrix from lists of COO triplet blocks (duplicates summed)."""
    return sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape
    ).tocsc()


def _ab(p: PolytopeLike) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(A, b)`` as float arrays of shapes ``(m, d)`` and ``(m,)`` from a polytope-like."""
    if hasattr(p, "A") and hasattr(p, "b"):
        A, b = p.A, p.b  # type: ignore[union-attr]
    else:
        try:
            A, b = p  # type: ignore[misc]
        except (TypeError, ValueError):
            raise TypeError(
                f"expected an object with .A and .b or a tuple (A, b), got {type(p).__name__}"
            ) from None
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float).reshape(-1)
    if A.ndim != 2 or A.shape[0] != b.shape[0]:
        raise ValueError(f"polytope needs A of shape (m, d) and b of shape (m,), got "
                         f"{A.shape} and {b.shape}")
    if not np.all(np.isfinite(A)) or np.any(np.isnan(b)):
        raise ValueError("polytope data must be finite (b may hold +inf for absent rows)")
    return A, b


def _clean(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Rows normalised to unit normals, absent (b = +inf) and vacuous zero rows dropped.

    Returns ``None`` when a row alone proves the polytope empty (b = -inf, or 0 <= b < 0).
    """
    keep = b < np.inf
    A, b = A[keep], b[keep]
    if np.any(b == -np.inf):
        return None
    norms = np.linalg.norm(A, axis=1)
    zero = norms <= 1e-14 * max(1.0, float(norms.max(initial=0.0)))
    if np.any(b[zero] < 0.0):
        return None
    A, b, norms = A[~zero], b[~zero], norms[~zero]
    return A / norms[:, None], b / norms


def _point(q: Any, d: int | None, name: str) -> np.ndarray:
    """A finite configuration of dimension ``d`` (any dimension when ``d`` is None)."""
    x = np.asarray(q, dtype=float).reshape(-1)
    if d is not None and x.shape[0] != d:
        raise ValueError(f"{name} has dimension {x.shape[0]}, expected {d}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite")
    return x


def _stack(polys: Sequence[tuple[np.ndarray, np.ndarray] | None], d: int):
    """Intersection of cleaned polytopes as one stacked ``(A, b)``; None if any is empty."""
    if any(p is None for p in polys):
        return None
    if not polys:
        return np.zeros((0, d)), np.zeros(0)
    return np.vstack([p[0] for p in polys]), np.concatenate([p[1] for p in polys])


# ---------------------------------------------------------------------------------------------
# The path SOCP family (shared by corridor_polish, region_path_restriction, informed_bound)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Knot:
    """A knot of a path program: ``fixed`` point or free (None), constrained to ``A x <= b``.

    For a fixed knot the constraint is only checked (to :data:`MEMBERSHIP_TOL`); ``A is None``
    marks a provably empty constraint set.
    """

    fixed: np.ndarray | None
    A: np.ndarray | None
    b: np.ndarray | None


@dataclass(frozen=True)
class _Program:
    """Assembled Clarabel data of a path program, plus how to read the knots back."""

    d: int
    knots: tuple[_Knot, ...]
    offsets: tuple[int, ...]  # column offset of each knot's variables, -1 when fixed
    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    cones: list


def _path_program(knots: Sequence[_Knot], d: int, *, dense_pattern: bool = False) -> _Program:
    """Assemble ``min Σ_j ||p_j − p_{j−1}||`` over the free knots, each in its polytope.

    Variables: the free knots (``d`` each) then one epigraph ``t_j`` per segment touching a free
    knot.  Rows: the knots' half-spaces (nonnegative cone), then ``(t_j, p_j − p_{j−1})`` in a
    second-order cone of dimension ``d + 1`` per segment.  With ``dense_pattern`` every entry of
    the half-space blocks is stored (explicit zeros too) so that polytopes of equal shape share
    one sparsity pattern for :meth:`clarabel.DefaultSolver.update`.
    """
    offsets, n_free = [], 0
    for k in knots:
        offsets.append(-1 if k.fixed is not None else n_free * d)
        n_free += k.fixed is None
    nx = n_free * d
    # Segments between two fixed knots are constants: left out (the caller measures the polyline).
    segs = [j for j in range(1, len(knots)) if offsets[j] >= 0 or offsets[j - 1] >= 0]
    n = nx + len(segs)

    rows, cols, vals, rhs = [], [], [], []
    r0 = 0
    for k, off in zip(knots, offsets):
        if off < 0 or k.A.shape[0] == 0:
            continue
        if dense_pattern:
            rr, cc = np.indices(k.A.shape).reshape(2, -1)
        else:
            rr, cc = np.nonzero(k.A)
        rows.append(r0 + rr)
        cols.append(off + cc)
        vals.append(k.A[rr, cc])
        rhs.append(k.b)
        r0 += k.A.shape[0]
    m_lin = r0

    eye = np.arange(d)
    for s, j in enumerate(segs):
        base = m_lin + s * (d + 1)
        rows.append(np.array([base]))
        cols.append(np.array([nx + s]))
        vals.append(np.array([-1.0]))
        # s[1:] = p_j − p_{j−1} = b − A z: free p_j contributes −I, free p_{j−1} contributes +I.
        const = np.zeros(d)
        for knot_idx, sign in ((j, 1.0), (j - 1, -1.0)):
            off = offsets[knot_idx]
            if off >= 0:
                rows.append(base + 1 + eye)
                cols.append(off + eye)
                vals.append(np.full(d, -sign))
            else:
                const += sign * knots[knot_idx].fixed
        rhs.append(np.concatenate([[0.0], const]))
    m = m_lin + len(segs) * (d + 1)

    A = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(m, n)
    ).tocsc()
    q = np.concatenate([np.zeros(nx), np.ones(len(segs))])
    cones = ([clarabel.NonnegativeConeT(m_lin)] if m_lin else []) + [
        clarabel.SecondOrderConeT(d + 1) for _ in segs
    ]
    return _Program(d, tuple(knots), tuple(offsets), sp.csc_matrix((n, n)), q, A,
                    np.concatenate(rhs), cones)


def _fixed_knots_ok(knots: Sequence[_Knot]) -> bool:
    """Whether every constraint set is non-trivially-empty and every fixed knot lies in its own."""
    for k in knots:
        if k.A is None:
            return False
        if k.fixed is not None and k.A.shape[0] and np.max(k.A @ k.fixed - k.b) > MEMBERSHIP_TOL:
            return False
    return True


def _read_knots(prog: _Program, x: np.ndarray) -> np.ndarray:
    """The ``(len(knots), d)`` polyline from a primal solution ``x``."""
    d = prog.d
    return np.array(
        [k.fixed if off < 0 else x[off : off + d] for k, off in zip(prog.knots, prog.offsets)]
    )


def _solve_path(knots: Sequence[_Knot], d: int, settings: SettingsLike, t0: float) -> ConvexResult:
    """Solve a path program and package the polyline as a :class:`ConvexResult`."""
    empty = np.zeros((0, d))
    if not _fixed_knots_ok(knots):
        return ConvexResult(ConvexStatus.INFEASIBLE, math.inf, empty, time.perf_counter() - t0, 0)
    if all(k.fixed is not None for k in knots):
        pts = np.array([k.fixed for k in knots])
        cost = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        return ConvexResult(ConvexStatus.OPTIMAL, cost, pts, time.perf_counter() - t0, 0)
    prog = _path_program(knots, d)
    sol = clarabel.DefaultSolver(prog.P, prog.q, prog.A, prog.b, prog.cones,
                                 as_settings(settings)).solve()
    status = convex_status(sol.status)
    if status is not ConvexStatus.OPTIMAL:
        _LOG.debug("path program (%d knots, d=%d): Clarabel %s", len(knots), d, sol.status)
        return ConvexResult(status, math.inf, empty, time.perf_counter() - t0, int(sol.iterations))
    pts = _read_knots(prog, np.asarray(sol.x))
    cost = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return ConvexResult(status, cost, pts, time.perf_counter() - t0, int(sol.iterations))


def _chain_knots(
    regions: Sequence[PolytopeLike], q_start: Any, q_goal: Any, goal_in_last: bool
) -> tuple[list[_Knot], int]:
    """Knots of the restriction: q_s ∈ X_1, one free knot per interface X_i ∩ X_{i+1}, then
    q_g ∈ X_k (``goal_in_last``) or a free knot in X_k followed by an unconstrained q_g."""
    if len(regions) == 0:
        raise ValueError("need at least one region")
    raw = [_ab(r) for r in regions]
    d = raw[0][0].shape[1]
    if any(A.shape[1] != d for A, _ in raw):
        raise ValueError("regions have different dimensions")
    qs, qg = _point(q_start, d, "q_start"), _point(q_goal, d, "q_goal")
    polys = [_clean(A, b) for A, b in raw]

    def knot(fixed: np.ndarray | None, members: list) -> _Knot:
        ab = _stack(members, d)
        return _Knot(fixed, None, None) if ab is None else _Knot(fixed, ab[0], ab[1])

    k = len(polys)
    knots = [knot(qs, [polys[0]])]
    knots += [knot(None, [polys[i - 1], polys[i]]) for i in range(1, k)]
    if goal_in_last:
        knots.append(knot(qg, [polys[-1]]))
    else:
        knots += [knot(None, [polys[-1]]), knot(qg, [])]
    return knots, d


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
    ``(k + 1, d)``.  A start or goal outside its region (by more than :data:`MEMBERSHIP_TOL`)
    yields status ``"infeasible"``.
    """
    t0 = time.perf_counter()
    knots, d = _chain_knots(regions, q_start, q_goal, goal_in_last=True)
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
    knots, d = _chain_knots(regions, q_start, q_goal, goal_in_last=goal_in_last)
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


def _informed_data(
    A: np.ndarray, b: np.ndarray, qs: np.ndarray, qg: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """CSC values and right-hand side of :func:`_informed_program` (what a data update needs).

    Column ``j < d`` holds rows ``0..m-1`` (``A[:, j]``), ``m+1+j`` (−1, from ``x − q_s``) and
    ``m+d+2+j`` (+1, from ``q_g − x``); the columns of ``t_1``, ``t_2`` hold one −1 each.
    """
    d = A.shape[1]
    data = np.concatenate(
        [np.vstack([A, -np.ones((1, d)), np.ones((1, d))]).T.reshape(-1), [-1.0, -1.0]]
    )
    return data, np.concatenate([b, [0.0], -qs, [0.0], qg])


def _informed_program(
    A: np.ndarray, b: np.ndarray, qs: np.ndarray, qg: np.ndarray
) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray, list]:
    """Clarabel data ``(A, b, q, cones)`` of ℓ(F), written straight in CSC form.

    The same program as ``_path_program([q_s, F, q_g])`` — variables ``[x (d), t_1, t_2]``, rows
    ``A x <= b`` then ``(t_1, x − q_s)`` and ``(t_2, q_g − x)`` in second-order cones — but with a
    dense, shape-only sparsity pattern (so equal-shape polytopes can share a solver) and at less
    than half the generic builder's Python cost (0.17 ms against 0.4 ms for 100 rows in 14-D;
    the values alone, :func:`_informed_data`, take 25 µs).
    """
    m, d = A.shape
    n = d + 2
    data, rhs = _informed_data(A, b, qs, qg)
    j = np.arange(d)
    idx_x = np.hstack(
        [np.tile(np.arange(m), (d, 1)), (m + 1 + j)[:, None], (m + d + 2 + j)[:, None]]
    )
    indices = np.concatenate([idx_x.reshape(-1), [m, m + d + 1]])
    indptr = np.concatenate([np.arange(d + 1) * (m + 2), [d * (m + 2) + 1, d * (m + 2) + 2]])
    Am = sp.csc_matrix((data, indices, indptr), shape=(m + 2 * (d + 1), n))
    q = np.concatenate([np.zeros(d), [1.0, 1.0]])
    cones = ([clarabel.NonnegativeConeT(m)] if m else []) + [clarabel.SecondOrderConeT(d + 1)] * 2
    return Am, rhs, q, cones


def informed_bound(
    poly: PolytopeLike, q_start: Any, q_goal: Any, *, settings: SettingsLike = None
) -> float:
    """ℓ(F) = min_{x ∈ F} ||x − q_s|| + ||x − q_g|| (configuration units); +inf for empty F.

    A small SOCP (one free point, two second-order cones): ~1.9 ms per call for an interface of
    100 rows in 14-D, of which ~0.7 ms is assembly and Clarabel setup (amortised by
    :func:`informed_bound_batch`) and ~1.2 ms the ~11 interior-point iterations.  See
    :func:`_bound_from_solution` for how the value is read (a lower bound, lossless for pruning).
    """
    A, b = _ab(poly)
    d = A.shape[1]
    qs, qg = _point(q_start, d, "q_start"), _point(q_goal, d, "q_goal")
    clean = _clean(A, b)
    if clean is None:
        return math.inf
    Am, rhs, q, cones = _informed_program(*clean, qs, qg)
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
    raw = [_ab(p) for p in polys]
    d = raw[0][0].shape[1]
    if any(A.shape[1] != d for A, _ in raw):
        raise ValueError("polytopes have different dimensions")
    qs, qg = _point(q_start, d, "q_start"), _point(q_goal, d, "q_goal")
    groups: dict[int, list[tuple[int, np.ndarray, np.ndarray]]] = {}
    for i, (A, b) in enumerate(raw):
        clean = _clean(A, b)
        if clean is not None:
            groups.setdefault(clean[0].shape[0], []).append((i, *clean))
    st = as_settings(settings, presolve_enable=False, input_sparse_dropzeros=False)
    P = sp.csc_matrix((d + 2, d + 2))
    for members in groups.values():
        solver = None
        for i, A, b in members:
            if solver is None:
                Am, rhs, q, cones = _informed_program(A, b, qs, qg)
                solver = clarabel.DefaultSolver(P, q, Am, rhs, cones, st)
                if not solver.is_data_update_allowed():  # the caller's settings forbid it
                    out[i] = _bound_from_solution(solver.solve(), qs, qg)
                    solver = None
                    continue
            else:
                data, rhs = _informed_data(A, b, qs, qg)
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
    Am = _stacked_csc(rows, cols, vals, (rhs.size, n))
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
    Am = _stacked_csc(rows, cols, vals, (rhs.size, n))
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


def _chebyshev_ball(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray | None, float]:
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
    A, b = _ab((A, b))
    d = A.shape[1]
    if method not in ("socp", "psd"):
        raise ValueError(f"unknown method {method!r}")
    clean = _clean(A, b)
    if clean is None:
        raise ValueError("polytope is empty (a row reads 0 <= b with b < 0)")
    An, bn = clean
    if An.shape[0] <= d:
        raise ValueError(
            f"polytope with {An.shape[0]} rows in {d}-D is empty or unbounded (needs >= d + 1)"
        )
    x0, r = _chebyshev_ball(An, bn)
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
