"""H-polytopes ``{x : A x <= b}`` in configuration space: the geometry layer.

Everything here is in configuration-space units (rad for revolute joints, m for prismatic ones).
Rows of ``A`` are normalized to unit Euclidean norm on construction, so ``b_i - a_i^T x`` is the
distance (in those units) from ``x`` to the hyperplane of row ``i``; every tolerance below is
therefore a distance.

This module is a low layer: it imports numpy and scipy only (LPs go to HiGHS through
``scipy.optimize.linprog(method="highs")``) and nothing else from ``ompl_gcscert``.

Tolerances
----------
``DEFAULT_TOL = 1e-9``
    Membership slack (``contains``), emptiness margin (``is_empty``), the maximal slack of an
    implicit equality (``affine_hull``), the redundancy margin (``reduce``).
``ZERO_ROW_NORM = 1e-12``
    Rows with a smaller norm are zero rows: ``0 <= b_i`` is dropped when ``b_i >= -DEFAULT_TOL``
    and kept otherwise, which makes the polytope empty.
``LP_FEAS_TOL = 1e-10``
    Primal and dual feasibility tolerance handed to HiGHS (its smallest allowed value).
``RANK_TOL = 1e-10``
    Singular-value threshold for the rank of the implicit-equality rows; a direction along which
    every equality row changes by less than this per unit length lies in the affine hull.
``RADIUS_CAP = 1e6``
    Upper bound on the inscribed radius in the Chebyshev LP; reaching it reports ``inf``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog

__all__ = [
    "DEFAULT_TOL",
    "LP_FEAS_TOL",
    "RADIUS_CAP",
    "RANK_TOL",
    "SAMPLE_MODES",
    "ZERO_ROW_NORM",
    "AffineHull",
    "HPolytope",
    "SampleMode",
    "StackedPolytopes",
    "stack_polytopes",
]

DEFAULT_TOL = 1e-9
ZERO_ROW_NORM = 1e-12
LP_FEAS_TOL = 1e-10
RANK_TOL = 1e-10
RADIUS_CAP = 1e6

SampleMode = Literal["center", "area", "contour", "contour_in"]
SAMPLE_MODES: tuple[str, ...] = ("center", "area", "contour", "contour_in")

_DUAL_MIN = 1e-9  # LP multipliers below this are treated as zero
_LP_NOISE = 1e-11  # allowance for HiGHS round-off in dual bounds (distance units)
_DIR_EPS = 1e-14  # |a^T u| below this: the ray is parallel to the row
_BATCH_ELEMS = 4_000_000  # memberships_batch works in chunks of this many matrix entries

_HIGHS_OPTIONS = {
    "primal_feasibility_tolerance": LP_FEAS_TOL,
    "dual_feasibility_tolerance": LP_FEAS_TOL,
}

FloatArray = NDArray[np.float64]


# ----------------------------------------------------------------------------------------------
# LP helpers (all rows are unit rows)
# ----------------------------------------------------------------------------------------------


def _linprog(c: FloatArray, A_ub: FloatArray, b_ub: FloatArray, bounds: list) -> object:
    """Solve ``min c^T z s.t. A_ub z <= b_ub`` with HiGHS at this module's tolerances.

    HiGHS's default (dual simplex) occasionally stops with status 4 (numerical difficulties)
    on thin 14-D intersections; the interior-point method with crossover, then the plain
    simplex, are tried on the same LP before giving up.
    """
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs", options=_HIGHS_OPTIONS)
    if res.status != 4:
        return res
    for method in ("highs-ipm", "highs-ds"):
        alt = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method=method, options=_HIGHS_OPTIONS)
        if alt.status in (0, 2):
            return alt
    return res


def _max_min_slack(
    A: FloatArray, b: FloatArray, free: NDArray[np.bool_], levels: FloatArray, cap: float
) -> tuple[FloatArray, float, FloatArray] | None:
    """Maximize ``tau`` s.t. free rows have slack >= tau and fixed rows slack >= their level.

    Returns ``(x, tau, lam)`` with ``lam >= 0`` the LP multipliers of all rows (for free rows
    they sum to one when ``tau < cap``), or ``None`` if the LP is infeasible.
    """
    d = A.shape[1]
    A_ub = np.hstack([A, free.astype(np.float64)[:, None]])
    b_ub = np.where(free, b, b - levels)
    c = np.zeros(d + 1)
    c[-1] = -1.0
    res = _linprog(c, A_ub, b_ub, [(None, None)] * d + [(None, cap)])
    if res.status == 2:
        return None
    if res.status != 0:
        raise RuntimeError(f"HiGHS failed on a slack LP (status {res.status}): {res.message}")
    lam = np.maximum(-np.asarray(res.ineqlin.marginals, dtype=np.float64), 0.0)
    return np.asarray(res.x[:d], dtype=np.float64), float(res.x[d]), lam


def _lex_chebyshev(
    A: FloatArray, b: FloatArray, stage1: tuple[FloatArray, float, FloatArray]
) -> FloatArray:
    """Lexicographic Chebyshev centre: the max-min slack point, refined until it is unique.

    Stage 1 is the Chebyshev LP (given). Rows whose multiplier is positive cannot gain slack
    without another one losing it; they are fixed at that slack level and the remaining rows'
    minimum slack is maximized again, until the fixed rows determine the point (rank ``d``).
    For a box this returns the box centre, for a generic polytope the Chebyshev centre.
    """
    m, d = A.shape
    x, tau, lam = stage1
    free = np.ones(m, dtype=bool)
    levels = np.zeros(m)
    for _ in range(m):
        mark = free & (lam > _DUAL_MIN)
        if not mark.any():
            cand = np.where(free, lam, -1.0)
            mark = np.zeros(m, dtype=bool)
            mark[int(np.argmax(cand))] = True
        levels[mark] = tau
        free &= ~mark
        if not free.any() or np.linalg.matrix_rank(A[~free], tol=1e-9) >= d:
            break
        nxt = _max_min_slack(A, b, free, levels, RADIUS_CAP)
        if nxt is None or nxt[1] < tau - 1e-9 or nxt[1] >= RADIUS_CAP:
            break  # numerical trouble or an unbounded direction: keep the last good point
        x, tau, lam = nxt
    return x


def _dedupe_rows(A: FloatArray, b: FloatArray) -> NDArray[np.intp]:
    """Indices (ascending) of rows to keep after merging rows with equal normals (min ``b`` wins).

    Normals are compared after rounding to 1e-10, so the merged rows agree to that precision.
    """
    if A.shape[0] == 0:
        return np.arange(0)
    key = np.round(A, 10) + 0.0  # + 0.0 folds -0.0 into 0.0
    _, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    order = np.lexsort((np.arange(len(b)), b, inv))  # by group, then smallest b, then index
    first = np.ones(len(order), dtype=bool)
    first[1:] = inv[order[1:]] != inv[order[:-1]]
    return np.sort(order[first])


def _as_float_array(x: ArrayLike, name: str) -> FloatArray:
    """Convert to a float64 array, raising ValueError with the argument's name on failure."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real numeric array: {exc}") from None
    return arr


def _check_points(X: ArrayLike, d: int) -> FloatArray:
    """Validate a point ``(d,)`` or a batch ``(n, d)`` of points in configuration units."""
    X = np.asarray(X, dtype=np.float64)
    if X.ndim not in (1, 2) or X.shape[-1] != d:
        raise ValueError(f"points must have shape ({d},) or (n, {d}); got {X.shape}")
    return X


# ----------------------------------------------------------------------------------------------
# Affine hull
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class AffineHull:
    """Affine hull ``{point + basis @ y}`` of a polytope; configuration units (rad / m).

    Attributes
    ----------
    point : (d,) array or None
        A point of the polytope on the hull (in its relative interior up to ``tol``); ``None``
        if the polytope is empty.
    basis : (d, k) array
        Orthonormal columns spanning the hull directions (``(d, 0)`` for a point or empty set).
    equality_rows : (e,) int array
        Indices of the rows of ``A x <= b`` that hold with equality on the whole polytope.
    dim : int
        Hull dimension ``k``; ``-1`` for the empty set.
    """

    point: FloatArray | None
    basis: FloatArray
    equality_rows: NDArray[np.intp]
    dim: int

    def __post_init__(self) -> None:
        for arr in (self.point, self.basis, self.equality_rows):
            if arr is not None:
                arr.setflags(write=False)

    @property
    def is_empty(self) -> bool:
        """Whether the polytope (and hence the hull) is empty."""
        return self.dim < 0

    @property
    def ambient_dim(self) -> int:
        """Dimension ``d`` of the configuration space."""
        return int(self.basis.shape[0])

    def to_local(self, X: ArrayLike) -> FloatArray:
        """Hull coordinates ``basis^T (x - point)`` of points ``(d,)`` or ``(n, d)``."""
        if self.point is None:
            raise ValueError("the empty set has no hull coordinates")
        X = _check_points(X, self.ambient_dim)
        return (X - self.point) @ self.basis

    def to_ambient(self, Y: ArrayLike) -> FloatArray:
        """Configurations ``point + basis @ y`` of hull coordinates ``(k,)`` or ``(n, k)``."""
        if self.point is None:
            raise ValueError("the empty set has no hull coordinates")
        Y = np.asarray(Y, dtype=np.float64)
        if Y.ndim not in (1, 2) or Y.shape[-1] != self.dim:
            raise ValueError(f"hull coordinates must have last dimension {self.dim}; got {Y.shape}")
        return self.point + Y @ self.basis.T


@dataclass(frozen=True, eq=False)
class _HullFrame:
    """Private: the polytope in hull coordinates, centred at its relative Chebyshev centre."""

    hull: AffineHull
    center: FloatArray  # (d,) relative Chebyshev centre, on the hull
    basis: FloatArray  # (d, k)
    G: FloatArray  # (m', k) unit rows of the non-equality constraints in hull coordinates
    h: FloatArray  # (m',) their slacks at the centre (>= radius)
    radius: float  # relative Chebyshev radius (inside the hull)


# ----------------------------------------------------------------------------------------------
# HPolytope
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False, repr=False)
class HPolytope:
    """Polytope ``{x in R^d : A x <= b}`` in configuration units (rad / m).

    On construction rows are normalized to unit norm (so slacks are distances), zero rows are
    dropped (or kept, if ``b_i < -DEFAULT_TOL``, making the set empty), and both arrays are
    copied and made read-only. LP results (Chebyshev centre, affine hull, bounding box) are
    cached on the instance.

    Parameters
    ----------
    A : (m, d) array_like
        Constraint normals; ``m = 0`` is allowed (the whole space).
    b : (m,) array_like
        Offsets, in configuration units after normalization.
    """

    A: FloatArray
    b: FloatArray
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    _trivially_empty: bool = field(default=False, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        A = _as_float_array(self.A, "A")
        b = _as_float_array(self.b, "b")
        if A.ndim != 2:
            raise ValueError(f"A must be a 2-D array (m, d); got shape {A.shape}")
        if b.ndim != 1:
            raise ValueError(f"b must be a 1-D array (m,); got shape {b.shape}")
        if A.shape[0] != b.shape[0]:
            raise ValueError(f"A has {A.shape[0]} rows but b has {b.shape[0]} entries")
        if A.shape[1] < 1:
            raise ValueError("the ambient dimension d must be at least 1")
        if not np.all(np.isfinite(A)):
            raise ValueError("A contains NaN or infinite entries")
        if not np.all(np.isfinite(b)):
            raise ValueError("b contains NaN or infinite entries")
        norms = np.linalg.norm(A, axis=1)
        zero = norms <= ZERO_ROW_NORM
        keep = ~zero | (b < -DEFAULT_TOL)  # a zero row 0 <= b_i is either trivial or infeasible
        # rows already unit to a few ulps are left alone, so normalization is idempotent
        scale = np.where(zero | (np.abs(norms - 1.0) <= 2.0**-50), 1.0, norms)
        A = np.where(zero[:, None], 0.0, A / scale[:, None])[keep]
        b = (b / scale)[keep]
        A = np.ascontiguousarray(A)
        b = np.ascontiguousarray(b)
        A.setflags(write=False)
        b.setflags(write=False)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "_trivially_empty", bool(np.any(zero[keep])))

    # -- construction ---------------------------------------------------------------------------

    @classmethod
    def from_unit_rows(cls, A: np.ndarray, b: np.ndarray) -> HPolytope:
        """An HPolytope of rows that are an HPolytope's already (or several stacked), without
        checking or normalizing them again: it equals ``HPolytope(A, b)`` array for array (the
        normalization leaves unit rows alone) at a fraction of the cost (~0.15 ms for 500 rows
        in 14-D; the interface graph stacks two regions per pair). Other rows: use the
        constructor."""
        A = np.ascontiguousarray(A, dtype=float)
        b = np.ascontiguousarray(b, dtype=float)
        if A.ndim != 2 or b.ndim != 1 or A.shape[0] != b.shape[0]:
            raise ValueError(f"rows of shapes {A.shape} and {b.shape} do not make a polytope")
        A.setflags(write=False)
        b.setflags(write=False)
        out = cls.__new__(cls)
        object.__setattr__(out, "A", A)
        object.__setattr__(out, "b", b)
        object.__setattr__(out, "_cache", {})
        # the constructor keeps a zero row (exactly zero) only when it makes the set empty
        object.__setattr__(out, "_trivially_empty", bool(A.shape[0]) and not A.any(axis=1).all())
        return out

    @classmethod
    def from_box(cls, lo: ArrayLike, hi: ArrayLike) -> HPolytope:
        """Axis-aligned box ``lo <= x <= hi`` (configuration units), as ``2 d`` rows."""
        lo = _as_float_array(lo, "lo")
        hi = _as_float_array(hi, "hi")
        if lo.ndim != 1 or lo.shape != hi.shape:
            raise ValueError(f"lo and hi must be 1-D of equal length; got {lo.shape}, {hi.shape}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ValueError("box bounds must be finite")
        if np.any(lo > hi):
            raise ValueError("box bounds must satisfy lo <= hi")
        eye = np.eye(lo.shape[0])
        return cls(np.vstack([eye, -eye]), np.concatenate([hi, -lo]))

    @classmethod
    def from_vertices(cls, V: ArrayLike) -> HPolytope:
        """Convex hull of points ``V (n, d)`` via qhull; the hull must be full-dimensional."""
        V = _as_float_array(V, "V")
        if V.ndim != 2 or V.shape[0] < 1:
            raise ValueError(f"V must be a 2-D array (n, d) with n >= 1; got shape {V.shape}")
        if not np.all(np.isfinite(V)):
            raise ValueError("V contains NaN or infinite entries")
        if V.shape[1] == 1:
            return cls.from_box(V.min(axis=0), V.max(axis=0))
        from scipy.spatial import ConvexHull, QhullError

        try:
            eq = ConvexHull(V).equations
        except (QhullError, ValueError) as exc:
            raise ValueError(f"the vertices do not span a full-dimensional hull: {exc}") from None
        A, b = eq[:, :-1], -eq[:, -1]
        keep = _dedupe_rows(A / np.linalg.norm(A, axis=1)[:, None], b)
        return cls(A[keep], b[keep])

    # -- basic properties -----------------------------------------------------------------------

    @property
    def dim(self) -> int:
        """Ambient dimension ``d``."""
        return int(self.A.shape[1])

    @property
    def num_rows(self) -> int:
        """Number of rows ``m`` of ``A x <= b``."""
        return int(self.A.shape[0])

    def __repr__(self) -> str:
        return f"HPolytope(dim={self.dim}, num_rows={self.num_rows})"

    def __reduce__(self) -> tuple:
        # pickle only (A, b): caches are rebuilt, normalization is idempotent
        return (HPolytope, (np.array(self.A), np.array(self.b)))

    # -- membership -----------------------------------------------------------------------------

    def violation(self, X: ArrayLike) -> float | FloatArray:
        """Largest constraint violation ``max_i (a_i^T x - b_i)`` (distance units).

        ``X`` of shape ``(d,)`` gives a float, ``(n, d)`` an ``(n,)`` array; negative values are
        the distance to the nearest facet hyperplane from inside; ``-inf`` if there are no rows.
        """
        X = _check_points(X, self.dim)
        if self.num_rows == 0:
            return -np.inf if X.ndim == 1 else np.full(X.shape[0], -np.inf)
        if X.ndim == 1:
            return float(np.max(self.A @ X - self.b))
        return np.max(X @ self.A.T - self.b, axis=1)

    def contains(self, X: ArrayLike, tol: float = DEFAULT_TOL) -> bool | NDArray[np.bool_]:
        """Whether ``A x <= b + tol`` (``tol`` in configuration units); batched like violation."""
        v = self.violation(X)
        if isinstance(v, float):
            return bool(v <= tol)
        return v <= tol

    # -- LP-based queries -----------------------------------------------------------------------

    def _stage1(self) -> tuple[FloatArray, float, FloatArray] | None:
        """Cached Chebyshev LP ``max r s.t. A x + r <= b`` with ``r`` free (``r < 0``: empty)."""
        if "stage1" not in self._cache:
            if self._trivially_empty:
                out = None
            elif self.num_rows == 0:
                out = (np.zeros(self.dim), np.inf, np.zeros(0))
            else:
                m = self.num_rows
                out = _max_min_slack(
                    self.A, self.b, np.ones(m, dtype=bool), np.zeros(m), RADIUS_CAP
                )
            self._cache["stage1"] = out
        return self._cache["stage1"]

    def _raw_radius(self) -> float:
        """Signed Chebyshev radius: ``-min_x max_i (a_i x - b_i)`` when negative; ``-inf`` if
        the LP is infeasible (an infeasible zero row)."""
        st = self._stage1()
        return -np.inf if st is None else st[1]

    def chebyshev(self) -> tuple[FloatArray | None, float]:
        """Centre and radius (configuration units) of the largest inscribed ball.

        Ties between centres (e.g. a non-cubic box) are broken lexicographically (max-min slack
        of the remaining rows), so a box gives its centre. Returns ``(None, -inf)`` if the set
        is empty (signed radius below ``-DEFAULT_TOL``), radius ``0.0`` for a lower-dimensional
        set, and ``inf`` when the inscribed radius reaches ``RADIUS_CAP``. The centre array is
        read-only.
        """
        if "cheb" not in self._cache:
            st = self._stage1()
            if st is None or st[1] < -DEFAULT_TOL:
                out: tuple[FloatArray | None, float] = (None, -np.inf)
            elif st[1] >= RADIUS_CAP * (1 - 1e-12):
                out = (st[0].copy(), np.inf)
            else:
                x = _lex_chebyshev(self.A, self.b, st)
                out = (x, max(st[1], 0.0) + 0.0)
            if out[0] is not None:
                out[0].setflags(write=False)
            self._cache["cheb"] = out
        return self._cache["cheb"]

    def is_empty(self, tol: float = DEFAULT_TOL) -> bool:
        """Whether no point satisfies ``A x <= b + tol`` (``tol`` in configuration units)."""
        return bool(self._raw_radius() < -tol)

    def intersect(self, other: HPolytope) -> HPolytope:
        """Intersection with another polytope of the same ambient dimension (rows stacked)."""
        if not isinstance(other, HPolytope):
            raise TypeError(f"can only intersect with an HPolytope, not {type(other).__name__}")
        if other.dim != self.dim:
            raise ValueError(f"dimension mismatch: {self.dim} vs {other.dim}")
        return HPolytope.from_unit_rows(np.vstack([self.A, other.A]), np.concatenate([self.b, other.b]))

    def erode(self, delta: float) -> HPolytope:
        """Points whose distance to every facet hyperplane is at least ``delta`` (conf. units).

        Since rows are unit rows this is ``{x : A x <= b - delta}``, the set of centres of balls
        of radius ``delta`` inside the polytope. A negative ``delta`` dilates the rows.
        """
        delta = float(delta)
        if not np.isfinite(delta):
            raise ValueError("delta must be finite")
        nonzero = np.any(self.A != 0.0, axis=1)
        return HPolytope(self.A, self.b - np.where(nonzero, delta, 0.0))

    def bounding_box(self) -> tuple[FloatArray, FloatArray]:
        """Tightest axis-aligned box ``(lo, hi)`` (conf. units) by ``2 d`` LPs, cached.

        Unbounded coordinates give ``-inf`` / ``inf``; the empty set gives ``lo = inf``,
        ``hi = -inf``. The arrays are read-only.
        """
        if "bbox" not in self._cache:
            d = self.dim
            lo, hi = np.full(d, -np.inf), np.full(d, np.inf)
            if self.is_empty():
                lo, hi = np.full(d, np.inf), np.full(d, -np.inf)
            elif self.num_rows > 0:
                b_eff = self.b + max(0.0, -self._raw_radius())
                bounds = [(None, None)] * d
                for j in range(d):
                    for sign, out in ((1.0, lo), (-1.0, hi)):
                        c = np.zeros(d)
                        c[j] = sign
                        res = _linprog(c, self.A, b_eff, bounds)
                        if res.status == 0:
                            out[j] = res.x[j]
                        elif res.status != 3:
                            raise RuntimeError(f"HiGHS failed on a bounding-box LP: {res.message}")
            lo.setflags(write=False)
            hi.setflags(write=False)
            self._cache["bbox"] = (lo, hi)
        return self._cache["bbox"]

    # -- affine hull ----------------------------------------------------------------------------

    def affine_hull(self, tol: float = DEFAULT_TOL) -> AffineHull:
        """Affine hull, from the implicit equalities (rows with slack <= ``tol`` on the whole set).

        Method: the Chebyshev LP; if the radius exceeds ``tol`` there are none. Otherwise repeat
        ``max tau s.t. slack_i >= tau`` over the rows not yet marked: a positive multiplier
        ``lam_i`` proves ``slack_i <= tau / lam_i`` everywhere on the set, so rows with
        ``tau / lam_i <= tol`` are marked; rows the duals leave undecided are checked one LP each.
        Stops when the unmarked rows get a common slack above ``tol``. Sets that are empty
        within ``tol`` return ``dim = -1``; sets that are infeasible by less than ``tol`` are
        treated as touching (their rows are shifted by the deficit). Cached per ``tol``.
        """
        key = ("hull", float(tol))
        if key not in self._cache:
            self._cache[key] = self._compute_affine_hull(float(tol))
        return self._cache[key]

    def _compute_affine_hull(self, tol: float) -> AffineHull:
        d, m = self.dim, self.num_rows
        st = self._stage1()
        if st is None or st[1] < -tol:
            return AffineHull(None, np.zeros((d, 0)), np.zeros(0, dtype=np.intp), -1)
        x, tau, lam = st
        if tau > tol or m == 0:
            return AffineHull(x.copy(), np.eye(d), np.zeros(0, dtype=np.intp), d)
        deficit = max(0.0, -tau)
        b_eff = self.b + deficit
        tau += deficit
        eq = np.zeros(m, dtype=bool)
        for _ in range(m + 1):
            free = ~eq
            if not free.any() or tau > tol:
                break
            mark = free & (lam > _DUAL_MIN) & (max(tau, 0.0) + _LP_NOISE <= tol * lam)
            if not mark.any():
                slack = b_eff - self.A @ x
                for i in np.flatnonzero(free & (slack <= tol)):
                    res = _linprog(self.A[i], self.A, b_eff, [(None, None)] * d)
                    if res.status == 0 and b_eff[i] - res.fun <= tol:
                        mark[i] = True
                if not mark.any():
                    break  # thin but not lower-dimensional at this tolerance
            eq |= mark
            if eq.all():
                break
            nxt = _max_min_slack(self.A, b_eff, ~eq, np.zeros(m), 1.0)
            if nxt is None:
                raise RuntimeError("HiGHS reported an infeasible slack LP on a non-empty set")
            x, tau, lam = nxt
        eq_rows = np.flatnonzero(eq)
        if eq_rows.size == 0:
            return AffineHull(x.copy(), np.eye(d), eq_rows, d)
        A_E, b_E = self.A[eq_rows], self.b[eq_rows]
        U, s, Vt = np.linalg.svd(A_E, full_matrices=True)
        rank = int(np.sum(s > RANK_TOL))
        # least-squares projection of x onto {A_E x = b_E}
        r = A_E @ x - b_E
        x0 = x - Vt[:rank].T @ ((U[:, :rank].T @ r) / s[:rank])
        basis = np.ascontiguousarray(Vt[rank:].T)
        return AffineHull(x0, basis, eq_rows, d - rank)

    @property
    def intrinsic_dim(self) -> int:
        """Dimension of the affine hull at ``DEFAULT_TOL``; ``-1`` if empty."""
        return self.affine_hull().dim

    def _frame(self) -> _HullFrame:
        """Cached hull-coordinate description centred at the relative Chebyshev centre."""
        if "frame" in self._cache:
            return self._cache["frame"]
        hull = self.affine_hull()
        if hull.is_empty:
            raise ValueError("the polytope is empty")
        d, k = self.dim, hull.dim
        if k == d:
            center, radius = self.chebyshev()
            G = self.A
            h = self.b - self.A @ center
            frame = _HullFrame(hull, np.array(center), np.eye(d), G, h, float(radius))
        else:
            B = hull.basis
            noneq = np.ones(self.num_rows, dtype=bool)
            noneq[hull.equality_rows] = False
            G = self.A[noneq] @ B
            h = self.b[noneq] - self.A[noneq] @ hull.point
            g = np.linalg.norm(G, axis=1)
            keep = g > ZERO_ROW_NORM
            G, h = G[keep] / g[keep, None], h[keep] / g[keep]
            if k == 0 or G.shape[0] == 0:
                y = np.zeros(k)
                radius = 0.0 if k == 0 else np.inf
            else:
                st = _max_min_slack(G, h, np.ones(len(h), dtype=bool), np.zeros(len(h)), RADIUS_CAP)
                if st is None:
                    raise RuntimeError("HiGHS found the relative interior infeasible")
                radius = np.inf if st[1] >= RADIUS_CAP * (1 - 1e-12) else max(st[1], 0.0) + 0.0
                y = st[0] if not np.isfinite(radius) else _lex_chebyshev(G, h, st)
            center = hull.point + B @ y
            frame = _HullFrame(hull, center, B, G, h - G @ y, float(radius))
        self._cache["frame"] = frame
        return frame

    def relative_chebyshev(self) -> tuple[FloatArray | None, float]:
        """Centre and radius of the largest ball inside the polytope *within its affine hull*.

        For a full-dimensional set this equals :meth:`chebyshev`; for a shared face it is the
        face's own Chebyshev centre and in-face radius (configuration units). ``(None, -inf)``
        if empty; a point has radius ``0``.
        """
        if self.affine_hull().is_empty:
            return None, -np.inf
        fr = self._frame()
        c = fr.center.copy()
        c.setflags(write=False)
        return c, fr.radius

    # -- redundancy -----------------------------------------------------------------------------

    def reduce(self, tol: float = DEFAULT_TOL) -> HPolytope:
        """Equivalent polytope without redundant rows (row order preserved).

        Row ``i`` is redundant if ``max a_i^T x`` over the other kept rows is ``<= b_i + tol``.
        Cheap prefilters first: rows with equal normals keep the smallest ``b``; rays shot from
        the Chebyshev centre certify the rows they exit through as needed. The rest get one LP
        each, against the rows kept so far, so both halves of an implicit equality survive and
        the affine hull is unchanged. Empty polytopes are returned unchanged.
        """
        if self.is_empty(tol) or self.num_rows == 0:
            return self
        A, b, d = self.A, self.b, self.dim
        keep = np.zeros(self.num_rows, dtype=bool)
        keep[_dedupe_rows(A, b)] = True
        needed = np.zeros(self.num_rows, dtype=bool)
        center, radius = self.chebyshev()
        if center is not None and radius > 10.0 * tol:
            idx = np.flatnonzero(keep)
            rng = np.random.default_rng(0)  # fixed: reduce() is deterministic
            U = rng.standard_normal((max(8 * len(idx), 64), d))
            U = np.vstack([A[idx], U / np.linalg.norm(U, axis=1, keepdims=True)])
            AU = A[idx] @ U.T  # (m', K)
            slack = (b[idx] - A[idx] @ center)[:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(AU > _DIR_EPS, slack / AU, np.inf)
            if t.shape[0] >= 2:
                two = np.partition(t, 1, axis=0)
                t1, t2 = two[0], two[1]
            else:
                t1, t2 = t[0], np.full(t.shape[1], np.inf)
            first = np.argmin(t, axis=0)
            hit = np.isfinite(t1)
            with np.errstate(invalid="ignore"):
                margin = (t2 - t1) * AU[first, np.arange(t.shape[1])]
            sure = hit & (margin > tol)
            needed[idx[first[sure]]] = True
        b_eff = b + max(0.0, -self._raw_radius())
        bounds = [(None, None)] * d
        for i in np.flatnonzero(keep & ~needed):
            others = keep.copy()
            others[i] = False
            A_ub = np.vstack([A[others], A[i]])
            b_ub = np.concatenate([b_eff[others], [b_eff[i] + 1.0]])
            res = _linprog(-A[i], A_ub, b_ub, bounds)
            if res.status != 0:
                raise RuntimeError(f"HiGHS failed on a redundancy LP: {res.message}")
            if -res.fun <= b[i] + tol:
                keep[i] = False
        return HPolytope(A[keep], b[keep])

    # -- sampling -------------------------------------------------------------------------------

    def sample(
        self,
        mode: SampleMode,
        n: int,
        rng: np.random.Generator,
        *,
        lam: float = 0.1,
        mixing: int = 50,
    ) -> FloatArray:
        """Configurations (rad / m) sampled in hull coordinates; shape ``(n, d)``.

        Modes
        -----
        ``"center"``
            The relative Chebyshev centre (centre of the largest ball within the affine hull);
            exactly one row ``(1, d)`` whatever ``n`` is.
        ``"area"``
            Uniform in the relative interior by hit-and-run: ``n`` independent chains start at
            the relative centre and take ``mixing`` steps each (vectorized across chains).
            Directions are shaped by the Dikin ellipsoid at the analytic centre, so elongated
            sets mix as fast as round ones; the uniform law stays stationary.
        ``"contour"``
            On the relative boundary: the ray from the centre through an ``"area"`` sample is
            followed to the boundary. Uniform within each facet, facets weighted by area times
            their distance to the centre.
        ``"contour_in"``
            Contour points pulled toward the centre, ``x = p + lam (c - p)``, ``0 < lam <= 1``:
            strictly inside the relative interior, on the facet proper.

        Points satisfy the implicit equalities to rounding (they are built on the hull). A
        single-point set returns that point for every mode. ``rng`` drives every random choice.
        Raises ValueError on an empty set, or on an unbounded one for the random modes.
        """
        if mode not in SAMPLE_MODES:
            raise ValueError(f"unknown sample mode {mode!r}; expected one of {SAMPLE_MODES}")
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a non-negative integer; got {n!r}")
        if isinstance(mixing, bool) or not isinstance(mixing, (int, np.integer)) or mixing < 1:
            raise ValueError(f"mixing must be a positive integer; got {mixing!r}")
        lam = float(lam)
        if mode == "contour_in" and not (0.0 < lam <= 1.0):
            raise ValueError(f"lam must lie in (0, 1]; got {lam}")
        fr = self._frame()
        if mode == "center":
            return fr.center[None, :].copy()
        k = fr.basis.shape[1]
        if k == 0:
            return np.tile(fr.center, (int(n), 1))
        if "rounding" not in self._cache:
            self._cache["rounding"] = _rounding(fr.G, fr.h)
        Y = _hit_and_run(fr.G, fr.h, self._cache["rounding"], int(n), int(mixing), rng)
        if mode != "area":
            Y = _shoot_to_boundary(fr.G, fr.h, Y, rng)
            if mode == "contour_in":
                Y = (1.0 - lam) * Y
        return fr.center + Y @ fr.basis.T


def _rounding(G: FloatArray, h: FloatArray, iters: int = 50) -> FloatArray:
    """Direction shaping ``L`` for hit-and-run: ``L L^T`` is the inverse barrier Hessian at the
    analytic centre of ``{y : G y <= h}`` (``h > 0``), i.e. the Dikin ellipsoid's shape.

    Hit-and-run keeps the uniform distribution stationary for any direction law (the chord
    through ``x`` and ``y`` is the same line), so this only speeds up mixing in elongated sets.
    Falls back to isotropic directions when the set is degenerate or unbounded.
    """
    k = G.shape[1]
    if k == 0 or G.shape[0] == 0 or not np.all(h > 0):
        return np.eye(k)
    y = np.zeros(k)
    for _ in range(iters):  # damped Newton on -sum(log(h - G y)), self-concordant: stays inside
        s = h - G @ y
        g = G.T @ (1.0 / s)
        H = (G / s[:, None] ** 2).T @ G
        try:
            step = -np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            return np.eye(k)
        dec = float(np.sqrt(max(-g @ step, 0.0)))
        y = y + step / (1.0 + dec)
        if dec < 1e-8:
            break
    s = h - G @ y
    if not np.all(s > 0):
        return np.eye(k)
    w, V = np.linalg.eigh((G / s[:, None] ** 2).T @ G)
    if not np.all(np.isfinite(w)) or w.max() <= 0:
        return np.eye(k)
    w = np.maximum(w, w.max() * 1e-12)
    return V / np.sqrt(w)


def _chord(S: FloatArray, GU: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Chord ``[t_lo, t_hi]`` of lines ``y + t u`` given slacks ``S`` and rates ``GU`` (n, m)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = S / GU
    t_hi = np.where(GU > _DIR_EPS, ratio, np.inf).min(axis=1)
    t_lo = np.where(GU < -_DIR_EPS, ratio, -np.inf).max(axis=1)
    if not (np.all(np.isfinite(t_hi)) and np.all(np.isfinite(t_lo))):
        raise ValueError("the polytope is unbounded; cannot sample it uniformly")
    return t_lo, t_hi


def _hit_and_run(
    G: FloatArray,
    h: FloatArray,
    L: FloatArray,
    n: int,
    mixing: int,
    rng: np.random.Generator,
) -> FloatArray:
    """``n`` hit-and-run chains in ``{y : G y <= h}`` (unit rows, ``h > 0``) started at 0,
    directions ``L z / |L z|``."""
    k = G.shape[1]
    Y = np.zeros((n, k))
    if G.shape[0] == 0:
        raise ValueError("the polytope is unbounded; cannot sample it uniformly")
    for _ in range(mixing):
        U = rng.standard_normal((n, k)) @ L.T
        U /= np.linalg.norm(U, axis=1, keepdims=True)
        S = np.maximum(h - Y @ G.T, 0.0)
        t_lo, t_hi = _chord(S, U @ G.T)
        Y += rng.uniform(t_lo, t_hi)[:, None] * U
    return Y


def _shoot_to_boundary(
    G: FloatArray, h: FloatArray, Y: FloatArray, rng: np.random.Generator
) -> FloatArray:
    """Boundary points hit by rays from the centre (0) through the rows of ``Y``."""
    D = Y.copy()
    norms = np.linalg.norm(D, axis=1)
    bad = norms < 1e-12
    if np.any(bad):
        D[bad] = rng.standard_normal((int(bad.sum()), D.shape[1]))
        norms = np.linalg.norm(D, axis=1)
    D /= norms[:, None]
    GD = D @ G.T
    if G.shape[0] == 0:
        raise ValueError("the polytope is unbounded; it has no relative boundary point here")
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(GD > _DIR_EPS, np.maximum(h, 0.0)[None, :] / GD, np.inf).min(axis=1)
    if not np.all(np.isfinite(t)):
        raise ValueError("the polytope is unbounded; a boundary ray does not end")
    return t[:, None] * D


# ----------------------------------------------------------------------------------------------
# Many polytopes at once
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False, repr=False)
class StackedPolytopes:
    """Rows of several polytopes stacked for one-matmul membership (configuration units).

    Attributes
    ----------
    A_all : (M, d) array
        All unit rows, region after region. A region without rows contributes one placeholder
        row ``0 x <= 1`` so that every region owns at least one row.
    b_all : (M,) array
    offsets : (R,) int array
        Index of the first row of each region in ``A_all`` (strictly increasing, starts at 0).
    """

    A_all: FloatArray
    b_all: FloatArray
    offsets: NDArray[np.intp]

    def __post_init__(self) -> None:
        A = np.ascontiguousarray(_as_float_array(self.A_all, "A_all"))
        b = np.ascontiguousarray(_as_float_array(self.b_all, "b_all"))
        off = np.ascontiguousarray(np.asarray(self.offsets, dtype=np.intp))
        if A.ndim != 2 or b.ndim != 1 or A.shape[0] != b.shape[0]:
            raise ValueError(f"A_all (M, d) and b_all (M,) mismatch: {A.shape}, {b.shape}")
        if off.ndim != 1 or off.size == 0 or off[0] != 0 or np.any(np.diff(off) <= 0):
            raise ValueError("offsets must be strictly increasing and start at 0")
        if off[-1] >= A.shape[0]:
            raise ValueError("every region needs at least one row")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
            raise ValueError("A_all and b_all must be finite")
        for arr in (A, b, off):
            arr.setflags(write=False)
        object.__setattr__(self, "A_all", A)
        object.__setattr__(self, "b_all", b)
        object.__setattr__(self, "offsets", off)
        ends = np.append(off[1:], A.shape[0])
        ends.setflags(write=False)
        object.__setattr__(self, "_ends", ends)  # one past each region's last row

    @property
    def n_regions(self) -> int:
        """Number of regions ``R``."""
        return int(self.offsets.shape[0])

    @property
    def dim(self) -> int:
        """Ambient dimension ``d``."""
        return int(self.A_all.shape[1])

    def __reduce__(self) -> tuple:
        return (
            StackedPolytopes,
            (np.array(self.A_all), np.array(self.b_all), np.array(self.offsets)),
        )

    def __repr__(self) -> str:
        return (
            f"StackedPolytopes(n_regions={self.n_regions}, dim={self.dim}, rows={len(self.b_all)})"
        )

    def violations(self, x: ArrayLike) -> FloatArray:
        """Per-region max violation ``max_i (a_i^T x - b_i)`` of one point ``(d,)``; ``(R,)``."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.A_all.shape[1],):
            raise ValueError(f"x must have shape ({self.A_all.shape[1]},); got {x.shape}")
        v = self.A_all @ x
        v -= self.b_all
        return np.maximum.reduceat(v, self.offsets)

    def memberships(self, x: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
        """Which regions contain the point ``x (d,)`` up to ``tol``; ``(R,)`` bool, one matmul."""
        return self.violations(x) <= tol

    def memberships_among(
        self, x: ArrayLike, regions: ArrayLike, tol: float = DEFAULT_TOL
    ) -> NDArray[np.bool_]:
        """:meth:`memberships` of ``x (d,)`` checked on the rows of ``regions`` only (indices);
        ``(R,)`` bool, False for every other region (a prefilter, e.g. bounding boxes, chose
        ``regions``)."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.A_all.shape[1],):
            raise ValueError(f"x must have shape ({self.A_all.shape[1]},); got {x.shape}")
        out = np.zeros(self.n_regions, dtype=bool)
        A, b, off, ends = self.A_all, self.b_all, self.offsets, self._ends
        for r in np.asarray(regions, dtype=np.intp).tolist():
            s, e = off[r], ends[r]
            out[r] = float(np.max(A[s:e] @ x - b[s:e])) <= tol
        return out

    def memberships_batch(self, X: ArrayLike, tol: float = DEFAULT_TOL) -> NDArray[np.bool_]:
        """Region memberships of points ``X (n, d)``; ``(n, R)`` bool, chunked over points."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.A_all.shape[1]:
            raise ValueError(f"X must have shape (n, {self.A_all.shape[1]}); got {X.shape}")
        out = np.empty((X.shape[0], self.n_regions), dtype=bool)
        step = max(1, _BATCH_ELEMS // max(1, self.A_all.shape[0]))
        for s in range(0, X.shape[0], step):
            V = X[s : s + step] @ self.A_all.T
            V -= self.b_all
            out[s : s + step] = np.maximum.reduceat(V, self.offsets, axis=1) <= tol
        return out


def stack_polytopes(polys: list[HPolytope] | tuple[HPolytope, ...]) -> StackedPolytopes:
    """Stack the rows of polytopes of one ambient dimension into a :class:`StackedPolytopes`."""
    polys = list(polys)
    if not polys:
        raise ValueError("need at least one polytope")
    if not all(isinstance(p, HPolytope) for p in polys):
        raise TypeError("stack_polytopes expects HPolytope instances")
    d = polys[0].dim
    if any(p.dim != d for p in polys):
        raise ValueError("all polytopes must share the ambient dimension")
    As, bs, counts = [], [], []
    for p in polys:
        if p.num_rows == 0:
            As.append(np.zeros((1, d)))
            bs.append(np.ones(1))
        else:
            As.append(p.A)
            bs.append(p.b)
        counts.append(As[-1].shape[0])
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)
    return StackedPolytopes(np.vstack(As), np.concatenate(bs), offsets)
