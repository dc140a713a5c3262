"""How the conic programs of :mod:`ompl_gcscert.geometry.convex` are assembled (no solving here).

Polytope inputs (``.A``/``.b`` objects or ``(A, b)`` tuples) are read and cleaned; a *path
program* is a chain of :class:`Knot` s, each fixed or free in an intersection of polytopes, with
the sum of the Euclidean lengths between consecutive knots as cost, written directly as sparse
triplets in Clarabel's form ``min ½ zᵀPz + qᵀz  s.t.  A z + s = b,  s ∈ K``
(:func:`path_program`); :func:`informed_program` writes the one-free-point case of ℓ(F) straight
in CSC form. ``convex.py`` solves them and reads the answers; tests compare the two builders.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypeAlias

import clarabel
import numpy as np
import scipy.sparse as sp

__all__ = [
    "MEMBERSHIP_TOL",
    "Knot",
    "PathProgram",
    "PolytopeLike",
    "chain_knots",
    "clean_rows",
    "fixed_knots_ok",
    "informed_data",
    "informed_program",
    "path_program",
    "point",
    "polytope_rows",
    "read_knots",
    "stack_rows",
    "stacked_csc",
]

#: A fixed point (start / goal) counts as inside ``{A x <= b}`` when every row, normalised to a
#: unit normal, is violated by at most this distance (configuration units).
MEMBERSHIP_TOL = 1e-7


class _HasAB(Protocol):
    @property
    def A(self) -> np.ndarray: ...  # noqa: D102

    @property
    def b(self) -> np.ndarray: ...  # noqa: D102


PolytopeLike: TypeAlias = "_HasAB | tuple[np.ndarray, np.ndarray]"


def stacked_csc(rows: list, cols: list, vals: list, shape: tuple[int, int]) -> sp.csc_matrix:
    """CSC matrix from lists of COO triplet blocks (duplicates summed)."""
    return sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape
    ).tocsc()


def polytope_rows(p: PolytopeLike) -> tuple[np.ndarray, np.ndarray]:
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


def clean_rows(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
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


def point(q: Any, d: int | None, name: str) -> np.ndarray:
    """A finite configuration of dimension ``d`` (any dimension when ``d`` is None)."""
    x = np.asarray(q, dtype=float).reshape(-1)
    if d is not None and x.shape[0] != d:
        raise ValueError(f"{name} has dimension {x.shape[0]}, expected {d}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite")
    return x


def stack_rows(polys: Sequence[tuple[np.ndarray, np.ndarray] | None], d: int):
    """Intersection of cleaned polytopes as one stacked ``(A, b)``; None if any is empty."""
    if any(p is None for p in polys):
        return None
    if not polys:
        return np.zeros((0, d)), np.zeros(0)
    return np.vstack([p[0] for p in polys]), np.concatenate([p[1] for p in polys])



@dataclass(frozen=True)
class Knot:
    """A knot of a path program: ``fixed`` point or free (None), constrained to ``A x <= b``.

    For a fixed knot the constraint is only checked (to :data:`MEMBERSHIP_TOL`); ``A is None``
    marks a provably empty constraint set.
    """

    fixed: np.ndarray | None
    A: np.ndarray | None
    b: np.ndarray | None


@dataclass(frozen=True)
class PathProgram:
    """Assembled Clarabel data of a path program, plus how to read the knots back."""

    d: int
    knots: tuple[Knot, ...]
    offsets: tuple[int, ...]  # column offset of each knot's variables, -1 when fixed
    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    cones: list


def path_program(knots: Sequence[Knot], d: int, *, dense_pattern: bool = False) -> PathProgram:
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
    return PathProgram(d, tuple(knots), tuple(offsets), sp.csc_matrix((n, n)), q, A,
                    np.concatenate(rhs), cones)


def fixed_knots_ok(knots: Sequence[Knot]) -> bool:
    """Whether every constraint set is non-trivially-empty and every fixed knot lies in its own."""
    for k in knots:
        if k.A is None:
            return False
        if k.fixed is not None and k.A.shape[0] and np.max(k.A @ k.fixed - k.b) > MEMBERSHIP_TOL:
            return False
    return True


def read_knots(prog: PathProgram, x: np.ndarray) -> np.ndarray:
    """The ``(len(knots), d)`` polyline from a primal solution ``x``."""
    d = prog.d
    return np.array(
        [k.fixed if off < 0 else x[off : off + d] for k, off in zip(prog.knots, prog.offsets)]
    )



def chain_knots(
    regions: Sequence[PolytopeLike], q_start: Any, q_goal: Any, goal_in_last: bool
) -> tuple[list[Knot], int]:
    """Knots of the restriction: q_s ∈ X_1, one free knot per interface X_i ∩ X_{i+1}, then
    q_g ∈ X_k (``goal_in_last``) or a free knot in X_k followed by an unconstrained q_g."""
    if len(regions) == 0:
        raise ValueError("need at least one region")
    raw = [polytope_rows(r) for r in regions]
    d = raw[0][0].shape[1]
    if any(A.shape[1] != d for A, _ in raw):
        raise ValueError("regions have different dimensions")
    qs, qg = point(q_start, d, "q_start"), point(q_goal, d, "q_goal")
    polys = [clean_rows(A, b) for A, b in raw]

    def knot(fixed: np.ndarray | None, members: list) -> Knot:
        ab = stack_rows(members, d)
        return Knot(fixed, None, None) if ab is None else Knot(fixed, ab[0], ab[1])

    k = len(polys)
    knots = [knot(qs, [polys[0]])]
    knots += [knot(None, [polys[i - 1], polys[i]]) for i in range(1, k)]
    if goal_in_last:
        knots.append(knot(qg, [polys[-1]]))
    else:
        knots += [knot(None, [polys[-1]]), knot(qg, [])]
    return knots, d



def informed_data(
    A: np.ndarray, b: np.ndarray, qs: np.ndarray, qg: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """CSC values and right-hand side of :func:`informed_program` (what a data update needs).

    Column ``j < d`` holds rows ``0..m-1`` (``A[:, j]``), ``m+1+j`` (−1, from ``x − q_s``) and
    ``m+d+2+j`` (+1, from ``q_g − x``); the columns of ``t_1``, ``t_2`` hold one −1 each.
    """
    d = A.shape[1]
    data = np.concatenate(
        [np.vstack([A, -np.ones((1, d)), np.ones((1, d))]).T.reshape(-1), [-1.0, -1.0]]
    )
    return data, np.concatenate([b, [0.0], -qs, [0.0], qg])


def informed_program(
    A: np.ndarray, b: np.ndarray, qs: np.ndarray, qg: np.ndarray
) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray, list]:
    """Clarabel data ``(A, b, q, cones)`` of ℓ(F), written straight in CSC form.

    The same program as ``path_program([q_s, F, q_g])`` — variables ``[x (d), t_1, t_2]``, rows
    ``A x <= b`` then ``(t_1, x − q_s)`` and ``(t_2, q_g − x)`` in second-order cones — but with a
    dense, shape-only sparsity pattern (so equal-shape polytopes can share a solver) and at less
    than half the generic builder's Python cost (0.17 ms against 0.4 ms for 100 rows in 14-D;
    the values alone, :func:`informed_data`, take 25 µs).
    """
    m, d = A.shape
    n = d + 2
    data, rhs = informed_data(A, b, qs, qg)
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
