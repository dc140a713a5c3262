"""How two regions meet: the classification of their intersection and the cheap bounds around it.

An intersection is a volume **overlap** (dimension d), a shared **face** (d − 1), a lower-
dimensional **contact** (rejected: the paper's traversability rule, Eq. 3) or **empty**.
:func:`classify_intersection` decides it with one interior-point Chebyshev LP where the answer is
clear, and with exact simplex LPs and the affine hull otherwise; :func:`outer_box` bounds a region
by one block-diagonal LP. Both run as jobs over processes (:func:`classify_pair`, :func:`outer_box`).
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass, field

import numpy as np

from ..geometry.polytope import HPolytope

log = logging.getLogger("ompl_gcscert")

__all__ = [
    "ACTIVE_ROWS",
    "BOX_CAP",
    "BOX_SLACK",
    "CLEARLY_EMPTY",
    "OVERLAP_RADIUS",
    "Contact",
    "Interface",
    "chebyshev_ipm",
    "chebyshev_rows",
    "classify_intersection",
    "classify_pair",
    "outer_box",
]

#: An intersection whose inscribed radius exceeds this (rad / m) is a volume overlap.
OVERLAP_RADIUS = 1e-6
#: An intersection whose interior-point Chebyshev radius is below minus this (rad / m) is empty;
#: it is far beyond the solver's tolerance, so the exact LP is not asked.
CLEARLY_EMPTY = 1e-4
#: Bounding boxes closer than this (rad / m) are tested for intersection.
BOX_SLACK = 1e-7


@dataclass(frozen=True, eq=False)
class Interface:
    """The intersection of regions ``u < v``: a volume overlap (dim d) or a shared face (d − 1).

    ``center`` and ``radius`` are the relative Chebyshev centre and in-hull radius (rad / m).
    """

    u: int
    v: int
    polytope: HPolytope = field(repr=False)
    dim: int
    kind: str  # "overlap" | "face"
    center: np.ndarray = field(repr=False)
    radius: float

    @property
    def regions(self) -> tuple[int, int]:
        """The two regions ``(u, v)``."""
        return (self.u, self.v)


@dataclass(frozen=True)
class Contact:
    """A rejected lower-dimensional contact between two regions (dim ≤ d − 2)."""

    u: int
    v: int
    dim: int


@functools.cache
def _lp_settings():
    """The Chebyshev LPs' Clarabel settings (:func:`~ompl_gcscert.geometry.clarabel.clarabel_settings`,
    its defaults), made once per process."""
    from ..geometry.clarabel import clarabel_settings

    return clarabel_settings()


def chebyshev_ipm(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray | None, float]:
    """Chebyshev centre and signed radius of ``{A x <= b}`` (unit rows) by one clarabel LP.

    An interior-point method ends in the middle of the optimal face, so ties (a box that is longer
    than wide) resolve to a central point. ``(None, nan)`` when the solver fails.
    """
    import clarabel

    from ..geometry.clarabel import CscView

    m, d = A.shape
    # variables (x, r): maximize r  s.t.  A x + r <= b,  r <= cap; G = [[A, 1], [0, 1]] built
    # column by column (the nonzeros of A, then the ones column), as scipy's stacking would
    cols, rows = np.nonzero(A.T)
    counts = np.bincount(cols, minlength=d)
    indptr = np.concatenate([[0], np.cumsum(counts), [counts.sum() + m + 1]])
    indices = np.concatenate([rows, np.arange(m + 1)])
    data = np.concatenate([A[rows, cols], np.ones(m + 1)])
    G = CscView(data, indices, indptr, (m + 1, d + 1))
    P = CscView(np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(d + 2, dtype=np.int64), (d + 1, d + 1))
    h = np.concatenate([b, [1e3]])
    c = np.zeros(d + 1)
    c[-1] = -1.0
    sol = clarabel.DefaultSolver(P, c, G, h, [clarabel.NonnegativeConeT(m + 1)], _lp_settings()).solve()
    if str(sol.status) not in ("Solved", "AlmostSolved"):
        return None, float("nan")
    x = np.asarray(sol.x)
    return x[:d], float(x[d])


#: Rows of the first LP of :func:`chebyshev_rows`, and rows added per round.
ACTIVE_ROWS = 60


def chebyshev_rows(
    A: np.ndarray, b: np.ndarray, near: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray | None, float]:
    """:func:`chebyshev_ipm` of ``{A x <= b}`` (unit rows) inside the outer box ``[lo, hi]``, by
    constraint generation: the LP of the box and the ``ACTIVE_ROWS`` rows tightest at ``near``
    (a point near the answer: an old interface's centre), then again with the rows its ball
    crosses, until it crosses none. The radius is the full LP's (fewer rows only enlarge it,
    and a ball inside every row is feasible for all of them); on a tie the centre may be
    another point of the optimal face. A radius below ``-CLEARLY_EMPTY`` is returned as soon as
    one round finds it (the full set is emptier still). ``(None, nan)`` when a solve fails.
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    d = A.shape[1]
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return chebyshev_ipm(A, b)
    box_A = np.vstack([np.eye(d), -np.eye(d)])
    box_b = np.concatenate([hi, -lo])
    rows = np.argsort(b - A @ np.asarray(near, dtype=float))[:ACTIVE_ROWS]
    taken = np.zeros(len(b), dtype=bool)  # the rows of the last LP (as a mask: no set ops)
    taken[rows] = True
    while True:
        x, r = chebyshev_ipm(np.vstack([A[rows], box_A]), np.concatenate([b[rows], box_b]))
        if x is None or r < -CLEARLY_EMPTY:
            return x, r
        over = A @ x + r - b
        out = np.flatnonzero((over > 1e-9) & ~taken)
        if not out.size:
            return x, r
        taken[out[np.argsort(-over[out])][:ACTIVE_ROWS]] = True
        rows = np.flatnonzero(taken)  # sorted, as the union of the two


def classify_intersection(
    P: HPolytope, d: int, hint: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
) -> tuple[str, int, np.ndarray | None, float]:
    """('overlap'|'face'|'contact'|'empty', intrinsic dim, centre, radius) of an intersection.

    ``hint = (near, lo, hi)``: a point near the Chebyshev centre and an outer box of ``P``; the
    first LP is then :func:`chebyshev_rows` (the same radius, a few small LPs instead of one
    large one)."""
    if hint is not None:
        center, radius = chebyshev_rows(P.A, P.b, *hint)
        if center is None:
            center, radius = chebyshev_ipm(P.A, P.b)
    else:
        center, radius = chebyshev_ipm(P.A, P.b)
    if center is not None and radius > 10 * OVERLAP_RADIUS:
        return "overlap", d, center, radius  # clearly a volume: one LP decides it
    if center is not None and radius < -CLEARLY_EMPTY:
        return "empty", -1, None, -np.inf  # clearly empty: the simplex LP would agree
    if P.is_empty():
        return "empty", -1, None, -np.inf
    center, radius = P.chebyshev()
    if center is None:
        return "empty", -1, None, -np.inf
    if radius > OVERLAP_RADIUS:
        return "overlap", d, np.array(center), float(radius)
    hull = P.affine_hull()
    if hull.is_empty:
        return "empty", -1, None, -np.inf
    if hull.dim == d - 1:
        c, r = P.relative_chebyshev()
        return "face", d - 1, np.array(c), float(r)
    if hull.dim == d:  # full-dimensional but thinner than OVERLAP_RADIUS: still a volume
        return "overlap", d, np.array(center), float(radius)
    return "contact", hull.dim, None, 0.0


def classify_pair(args: tuple) -> tuple:
    """:func:`classify_intersection` of ``{Au x <= bu} ∩ {Av x <= bv}`` in ``d`` dimensions (a job:
    ``(Au, bu, Av, bv, d)``, the rows of two HPolytopes, or with a sixth element, the ``hint`` of
    classify_intersection)."""
    Au, bu, Av, bv, d = args[:5]
    hint = args[5] if len(args) > 5 else None
    P = HPolytope.from_unit_rows(np.vstack([Au, Av]), np.concatenate([bu, bv]))
    try:
        return classify_intersection(P, d, hint)
    except RuntimeError as exc:  # an LP the solvers could not settle: no interface, said so
        log.warning("interface classification failed (%s); the pair is left out", exc)
        return "failed", -1, None, float("nan")


#: Coordinates beyond this magnitude (rad / m) count as unbounded in bounding boxes.
BOX_CAP = 1e6


def outer_box(args: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Outer bounding box of ``{A x <= b}``: all 2d LPs as one block-diagonal LP (clarabel).

    The copies of x are independent, so minimizing the sum of ``x_j`` (low copies) minus ``x_j``
    (high copies) minimizes each; one interior-point solve replaces 2d simplex calls. The result
    is padded by the solver tolerance so that the box stays an outer bound.
    """
    import clarabel
    import scipy.sparse as sp

    A, b = args
    m, d = A.shape
    Ab = np.vstack([A, np.eye(d), -np.eye(d)])
    bb = np.concatenate([b, np.full(2 * d, BOX_CAP)])
    n = 2 * d
    big = sp.block_diag([sp.csc_matrix(Ab)] * n, format="csc")
    c = np.zeros(n * d)
    for j in range(d):
        c[j * d + j] = 1.0  # copy j: minimize x_j
        c[(d + j) * d + j] = -1.0  # copy d + j: maximize x_j
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.direct_solve_method = "qdldl"
    solver = clarabel.DefaultSolver(sp.csc_matrix((n * d, n * d)), c, big, np.tile(bb, n), [clarabel.NonnegativeConeT(n * len(bb))], settings)
    sol = solver.solve()
    if str(sol.status) not in ("Solved", "AlmostSolved"):
        if str(sol.status) == "PrimalInfeasible":
            return np.full(d, np.inf), np.full(d, -np.inf)
        lo_, hi_ = HPolytope(A, b).bounding_box()  # fall back to the simplex LPs
        return np.array(lo_), np.array(hi_)
    x = np.asarray(sol.x).reshape(n, d)
    pad = 1e-6 * (1.0 + np.abs(x).max())
    lo = np.array([x[j, j] for j in range(d)]) - pad
    hi = np.array([x[d + j, j] for j in range(d)]) + pad
    lo[lo <= -BOX_CAP * 0.999] = -np.inf
    hi[hi >= BOX_CAP * 0.999] = np.inf
    return lo, hi
