"""The one Clarabel glue of the package: default settings and what a solver status means.

Every conic program of the package (the path programs and ℓ(F) in
:mod:`ompl_gcscert.geometry.convex`, the MVIE of the region generator, the Chebyshev LPs of the
interface graph, the restrictions and the relaxation of the reference planners) is built with :func:`clarabel_settings` (or
:func:`as_settings`, which also takes a caller's mapping) and judged with :func:`convex_status`;
a matrix already in canonical CSC form can go to the solver as a :class:`CscView`.

What the statuses mean here
---------------------------
* ``Solved`` and ``AlmostSolved`` are :attr:`ConvexStatus.OPTIMAL`.  ``AlmostSolved`` meets
  Clarabel's reduced tolerances (gap 5e-5, feasibility 1e-4); the programs keep using it as an
  optimum, as they always have (a corridor polish is certified again; a reference claim is judged).
* Only ``PrimalInfeasible`` is :attr:`ConvexStatus.INFEASIBLE`: infeasibility is a *claim* the
  callers act on (ℓ(F) = +inf prunes an interface; an infeasible relaxation reports "no region
  path joins start and goal"), so it needs Clarabel's full-accuracy certificate.
* ``AlmostPrimalInfeasible`` and every other status (``AlmostDualInfeasible``, ``DualInfeasible``,
  ``MaxIterations``, ``MaxTime``, ``NumericalError``, ``InsufficientProgress``,
  ``CallbackTerminated``, ``Unsolved``) are :attr:`ConvexStatus.FAILED`: nothing was proven, so a
  caller returns no path (never a solved one) and prunes nothing.  Where a near-certificate is
  enough, because the input is being *rejected* anyway (an empty or unbounded polytope handed to
  the MVIE), callers test :data:`PRIMAL_INFEASIBLE_OR_ALMOST` / :data:`DUAL_INFEASIBLE_OR_ALMOST`.

This module imports neither OMPL nor pinocchio.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from enum import StrEnum
from typing import Any, TypeAlias

import clarabel

__all__ = [
    "CLARABEL_TOL",
    "DUAL_INFEASIBLE_OR_ALMOST",
    "PRIMAL_INFEASIBLE_OR_ALMOST",
    "ConvexStatus",
    "CscView",
    "SettingsLike",
    "as_settings",
    "clarabel_settings",
    "convex_status",
]

#: Clarabel's absolute / relative gap and feasibility tolerance used by default: tight enough that
#: restriction and polish costs agree with independent solves to ~1e-8 relative.
CLARABEL_TOL = 1e-8

#: A ready :class:`clarabel.DefaultSettings`, a mapping of setting overrides, or None (defaults).
SettingsLike: TypeAlias = "clarabel.DefaultSettings | Mapping[str, Any] | None"

_S = clarabel.SolverStatus

#: Statuses that report primal infeasibility, at full or at reduced accuracy.
PRIMAL_INFEASIBLE_OR_ALMOST = (_S.PrimalInfeasible, _S.AlmostPrimalInfeasible)

#: Statuses that report dual infeasibility (an unbounded primal), at full or at reduced accuracy.
DUAL_INFEASIBLE_OR_ALMOST = (_S.DualInfeasible, _S.AlmostDualInfeasible)


class ConvexStatus(StrEnum):
    """Outcome of a conic program; compares equal to its string value (``"optimal"`` ...)."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    FAILED = "failed"


class CscView:
    """The fields of a compressed-sparse-column matrix that Clarabel reads (``data``,
    ``indices``, ``indptr``, ``shape``, ``nnz``, ``has_canonical_format``), without scipy's
    constructor: its format checks cost ~0.2 ms per LP, a fifth of a 14-D Chebyshev LP's time.
    The arrays must already be canonical (sorted row indices, no duplicates)."""

    __slots__ = ("data", "has_canonical_format", "indices", "indptr", "nnz", "shape")

    def __init__(self, data: Any, indices: Any, indptr: Any, shape: tuple[int, int]) -> None:
        self.data, self.indices, self.indptr, self.shape = data, indices, indptr, shape
        self.nnz = len(data)
        self.has_canonical_format = True


def clarabel_settings(
    tol: float = CLARABEL_TOL, *, time_limit: float = math.inf, method: str = "qdldl"
) -> clarabel.DefaultSettings:
    """Quiet Clarabel settings: gap and feasibility tolerances ``tol``, a time limit, a solver.

    Parameters
    ----------
    tol : float
        ``tol_gap_abs``, ``tol_gap_rel`` and ``tol_feas``.
    time_limit : float
        Seconds (``inf``: none); a finite limit is raised to at least 1 ms.
    method : str
        ``direct_solve_method``.  The programs here are small: QDLDL, single-threaded, beats the
        multithreaded supernodal factorisation that ``"auto"`` may pick (MVIE d=14, m=150:
        0.13 s against 0.9 s with faer).

    Returns
    -------
    clarabel.DefaultSettings
        A new settings object.
    """
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = tol
    s.tol_gap_rel = tol
    s.tol_feas = tol
    s.direct_solve_method = method
    if math.isfinite(time_limit):
        s.time_limit = max(float(time_limit), 1e-3)
    return s


def as_settings(settings: SettingsLike = None, **overrides: Any) -> clarabel.DefaultSettings:
    """Settings for one solve: a ready object as given, else :func:`clarabel_settings` + changes.

    Parameters
    ----------
    settings : clarabel.DefaultSettings, mapping or None
        A ready :class:`clarabel.DefaultSettings` is used as it is (``overrides`` ignored); a
        mapping of attribute overrides such as ``{"time_limit": 0.05, "max_iter": 100}`` is
        applied after ``overrides``.
    **overrides
        The caller's own defaults (Clarabel attribute names).

    Raises
    ------
    ValueError
        For a name that is not a Clarabel setting.
    """
    if isinstance(settings, clarabel.DefaultSettings):
        return settings
    s = clarabel_settings()
    for key, value in {**overrides, **dict(settings or {})}.items():
        if not hasattr(s, key):
            raise ValueError(f"unknown Clarabel setting {key!r}")
        setattr(s, key, value)
    return s


def convex_status(status: clarabel.SolverStatus) -> ConvexStatus:
    """What a Clarabel status proves (module docstring): optimal, infeasible or nothing.

    ``Solved`` / ``AlmostSolved`` → optimal; ``PrimalInfeasible`` → infeasible; everything else,
    ``AlmostPrimalInfeasible`` included, → failed.
    """
    if status in (_S.Solved, _S.AlmostSolved):
        return ConvexStatus.OPTIMAL
    if status == _S.PrimalInfeasible:
        return ConvexStatus.INFEASIBLE
    return ConvexStatus.FAILED
