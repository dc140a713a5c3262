"""Convex restrictions of region sequences, assembled straight into Clarabel's CSC form.

Both reference planners solve many small second-order cone programs of one family: given a
sequence of regions ``X_1 .. X_k`` (a path in the interface graph), the shortest polyline from
``q_s ∈ X_1`` whose ``i``-th segment lies in ``X_i``.  As in GCS* (Chia et al. 2024), region ``i``
carries two knots ``x_{i,0}, x_{i,1} ∈ X_i`` with ``x_{i,1} = x_{i+1,0}``; storing the shared knot
once, it is a free point of ``X_i ∩ X_{i+1}``.  The end of the polyline is either

* fixed in ``X_k`` (``end_in_last=True``): the goal, or a domination sample point; or
* a free knot of ``X_k`` followed by an unconstrained straight shortcut to ``end`` (the goal):
  GCS*'s admissible ``f = g + h`` of a region path that has not reached the goal yet.

:class:`RestrictionSolver` is :func:`ompl_gcscert.geometry.convex.region_path_restriction` specialised for
the search loops: the regions' unit rows and nonzero patterns are prepared once per library, one
Clarabel settings object is reused, and the solver's own time is accounted apart from assembly, so
that benchmarks can split Python overhead from solver time.  Lengths are in configuration units.

Active rows (``active_set=True``, the default).  Of a region's many half-spaces only a few touch
an optimal polyline.  Each region keeps the set of its rows that have ever been violated; a
restriction is first solved with those rows only, and the rows the solution violates (by more
than :data:`ACTIVE_TOL`; at most :data:`ADD_ROWS` per knot and region, the most violated) join
the set before the solve is repeated.  A solution that satisfies
every row of the smaller program is optimal for the full one (its feasible set is a superset),
so the answer is the same convex optimum, at a fraction of the rows once the sets have warmed up.
Every solve counts in :attr:`RestrictionSolver.socps`.

This module imports neither OMPL nor pinocchio.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp

from ..geometry.clarabel import CLARABEL_TOL, ConvexStatus, clarabel_settings, convex_status

__all__ = ["Restriction", "RestrictionSolver"]

#: A row left out of an active-set solve that the solution violates by more than this distance
#: (configuration units; rows are unit normals) joins the program.
ACTIVE_TOL = 1e-7

#: Active-set rounds before a restriction falls back to all rows.
MAX_ACTIVE_ROUNDS = 20

#: At most this many of the most violated rows per knot and region join per round.
ADD_ROWS = 5


@dataclass(frozen=True)
class Restriction:
    """One solved restriction.

    Attributes
    ----------
    status
        ``optimal``, ``infeasible`` or ``failed`` (Clarabel's verdict).
    cost
        Length of ``waypoints`` as a polyline (configuration units); ``inf`` unless optimal.
    waypoints
        ``(n, d)``: ``q_s``, the free knots, then ``end``; ``(0, d)`` unless optimal.
    iterations
        Interior-point iterations (0 when no solve was needed).
    """

    status: ConvexStatus
    cost: float
    waypoints: np.ndarray
    iterations: int


class RestrictionSolver:
    """Restriction SOCPs over the regions of one library, with their counters.

    Parameters
    ----------
    regions
        Polytopes ``{x : A x <= b}`` (objects with ``.A``, ``.b``, e.g. ``HPolytope``), all of one
        dimension; rows are normalised to unit normals here.
    tol
        Clarabel gap and feasibility tolerance.
    active_set
        Solve with each region's rows that were ever violated, adding violated rows until none
        is (module docstring); False solves every restriction with all rows.

    Attributes
    ----------
    socps : int
        SOCPs handed to Clarabel (restrictions needing no solve are not counted).
    solver_time : float
        Seconds inside Clarabel (setup and solve) over all SOCPs.
    assembly_time : float
        Seconds spent building the programs in Python.
    iterations : int
        Interior-point iterations over all SOCPs.
    restrictions : int
        Restrictions asked for (``socps - restrictions`` are active-set repeats, plus the
        restrictions that needed no solve).
    """

    def __init__(
        self, regions: Sequence[Any], *, tol: float = CLARABEL_TOL, active_set: bool = True
    ) -> None:
        if len(regions) == 0:
            raise ValueError("need at least one region")
        self.d = int(np.asarray(regions[0].A).shape[1])
        self._A: list[np.ndarray] = []
        self._b: list[np.ndarray] = []
        self._nz: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        for i, P in enumerate(regions):
            A = np.asarray(P.A, dtype=float)
            b = np.asarray(P.b, dtype=float)
            if A.ndim != 2 or A.shape[1] != self.d:
                raise ValueError(f"region {i} has dimension {A.shape[-1]}, region 0 has {self.d}")
            norms = np.linalg.norm(A, axis=1)
            keep = norms > 1e-12
            A, b, norms = A[keep] / norms[keep, None], b[keep] / norms[keep], norms[keep]
            r, c = np.nonzero(A)
            self._A.append(A)
            self._b.append(b)
            self._nz.append((r, c, A[r, c]))
        self._region_nz = np.array([len(v) + len(b) for (_, _, v), b in zip(self._nz, self._b)], dtype=np.int64)
        self._settings = clarabel_settings(tol)
        self.active_set = bool(active_set)
        # rows of each region that have been violated by some solution (grows, kept for good)
        self._hot: list[np.ndarray] = [np.zeros(len(b), dtype=bool) for b in self._b]
        self.reset_counters()

    def reset_counters(self) -> None:
        """Zero :attr:`socps`, :attr:`solver_time`, :attr:`assembly_time`, :attr:`iterations`."""
        self.socps = 0
        self.solver_time = 0.0
        self.assembly_time = 0.0
        self.iterations = 0
        self.restrictions = 0

    @property
    def num_regions(self) -> int:
        """Number of regions."""
        return len(self._A)

    @property
    def region_nonzeros(self) -> np.ndarray:
        """Per region, the nonzeros of its unit rows plus its row count (int64, one per region)."""
        return self._region_nz

    @property
    def active_rows(self) -> list[np.ndarray]:
        """Per region, a boolean mask of its unit rows in the active set: the rows some solution
        has violated so far (they grow and are kept; see the module docstring).  Read-only view."""
        out = []
        for h in self._hot:
            v = h.view()
            v.flags.writeable = False
            out.append(v)
        return out

    def rows(self, u: int) -> tuple[np.ndarray, np.ndarray]:
        """Unit rows ``(A, b)`` of region ``u``."""
        return self._A[u], self._b[u]

    def restriction(
        self, seq: Sequence[int], q_s: np.ndarray, end: np.ndarray, *, end_in_last: bool = True
    ) -> Restriction:
        """Shortest polyline from ``q_s`` through regions ``seq`` to ``end`` (see module doc).

        ``q_s`` must lie in ``X_{seq[0]}`` and, with ``end_in_last``, ``end`` in ``X_{seq[-1]}``
        (the callers pick regions by membership; violations surface as ``infeasible``).
        """
        k = len(seq)
        if k == 0:
            raise ValueError("need at least one region")
        self.restrictions += 1
        n = k - 1 if end_in_last else k  # free knots
        if n == 0:
            t0 = time.perf_counter()
            pts = np.vstack([q_s, end])
            self.assembly_time += time.perf_counter() - t0
            return Restriction(ConvexStatus.OPTIMAL, float(np.linalg.norm(end - q_s)), pts, 0)
        # free knot j lies in X_{seq[j]} ∩ X_{seq[j+1]} (the last one in X_{seq[j]} only)
        members = [(seq[j], seq[j + 1]) if j + 1 < k else (seq[j],) for j in range(n)]
        if not self.active_set:
            return self._solve(members, q_s, end, None)
        for _ in range(MAX_ACTIVE_ROUNDS):
            t0 = time.perf_counter()
            rows = [[np.flatnonzero(self._hot[u]) for u in m] for m in members]
            self.assembly_time += time.perf_counter() - t0
            r = self._solve(members, q_s, end, rows)
            if r.status is ConvexStatus.INFEASIBLE:
                return r  # a relaxation of the full program is infeasible: so is the full one
            if r.status is not ConvexStatus.OPTIMAL:
                break
            t0 = time.perf_counter()
            violated = False
            for j, m in enumerate(members):
                p = r.waypoints[j + 1]
                for u in m:
                    viol = self._A[u] @ p - self._b[u]
                    bad = np.flatnonzero(viol > ACTIVE_TOL)
                    if bad.size:
                        if bad.size > ADD_ROWS:
                            bad = bad[np.argsort(viol[bad])[-ADD_ROWS:]]
                        self._hot[u][bad] = True
                        violated = True
            self.assembly_time += time.perf_counter() - t0
            if not violated:
                return r
        return self._solve(members, q_s, end, None)

    def _solve(
        self,
        members: list[tuple[int, ...]],
        q_s: np.ndarray,
        end: np.ndarray,
        rows: list[list[np.ndarray]] | None,
    ) -> Restriction:
        """One SOCP: free knot ``j`` in the regions ``members[j]`` (only ``rows`` if given)."""
        t0 = time.perf_counter()
        d = self.d
        n = len(members)
        nx = n * d
        n_seg = n + 1
        R_, C_, V_, rhs = [], [], [], []
        r0 = 0
        for j, m in enumerate(members):
            for i, u in enumerate(m):
                if rows is None:
                    r, c, v = self._nz[u]
                    bu = self._b[u]
                else:
                    idx = rows[j][i]
                    if idx.size == 0:
                        continue
                    Au = self._A[u][idx]
                    r, c = np.nonzero(Au)
                    v = Au[r, c]
                    bu = self._b[u][idx]
                R_.append(r + r0)
                C_.append(c + j * d)
                V_.append(v)
                rhs.append(bu)
                r0 += bu.shape[0]
        m_lin = r0
        # Second-order cones (t_s, p_{s+1} - p_s), s = 0..n, with p_0 = q_s and p_{n+1} = end.
        # Clarabel's rows read s = b - A x: t_s has -1; free p_{s+1} has -I, free p_s has +I.
        eye = np.arange(d)
        base = m_lin + np.arange(n_seg) * (d + 1)
        R_.append(base)
        C_.append(nx + np.arange(n_seg))
        V_.append(np.full(n_seg, -1.0))
        seg = np.arange(n)  # segment s ends at free knot s (knot index s, 0-based)
        R_.append((base[seg, None] + 1 + eye).ravel())
        C_.append((seg[:, None] * d + eye).ravel())
        V_.append(np.full(n * d, -1.0))
        seg = np.arange(1, n_seg)  # segment s starts at free knot s - 1
        R_.append((base[seg, None] + 1 + eye).ravel())
        C_.append(((seg[:, None] - 1) * d + eye).ravel())
        V_.append(np.full(n * d, 1.0))
        soc_rhs = np.zeros(n_seg * (d + 1))
        soc_rhs[1 : d + 1] = -q_s
        soc_rhs[n * (d + 1) + 1 :] += end
        rhs.append(soc_rhs)
        m = m_lin + n_seg * (d + 1)
        nvar = nx + n_seg
        A = sp.csc_matrix(
            (np.concatenate(V_), (np.concatenate(R_), np.concatenate(C_))), shape=(m, nvar)
        )
        b = np.concatenate(rhs)
        q = np.zeros(nvar)
        q[nx:] = 1.0
        cones = [clarabel.SecondOrderConeT(d + 1)] * n_seg
        if m_lin:
            cones.insert(0, clarabel.NonnegativeConeT(m_lin))
        P = sp.csc_matrix((nvar, nvar))
        t1 = time.perf_counter()
        sol = clarabel.DefaultSolver(P, q, A, b, cones, self._settings).solve()
        t2 = time.perf_counter()
        self.socps += 1
        self.solver_time += t2 - t1
        self.iterations += int(sol.iterations)
        status = convex_status(sol.status)
        if status is not ConvexStatus.OPTIMAL:
            self.assembly_time += (t1 - t0) + (time.perf_counter() - t2)
            return Restriction(status, math.inf, np.zeros((0, d)), int(sol.iterations))
        x = np.asarray(sol.x)
        pts = np.empty((n + 2, d))
        pts[0] = q_s
        pts[1 : n + 1] = x[:nx].reshape(n, d)
        pts[n + 1] = end
        cost = float(np.sqrt(((pts[1:] - pts[:-1]) ** 2).sum(axis=1)).sum())
        self.assembly_time += (t1 - t0) + (time.perf_counter() - t2)
        return Restriction(status, cost, pts, int(sol.iterations))
