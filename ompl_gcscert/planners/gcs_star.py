"""GCS*: forward heuristic search over region paths (Chia et al. 2024, "GCS*: Forward Heuristic
Search on Implicit Graphs of Convex Sets"), the paper's reference planner.

A search node is a path of regions ``(X_1, .., X_k)`` starting at a region that holds ``q_s``.
Its priority ``f`` is the optimum of one convex restriction (:mod:`.restriction`): two knots per
region, consecutive knots equal, segment costs ``|x_{i,1} − x_{i,0}|``, plus a straight shortcut
from the last knot to ``q_g`` (admissible: every completion passes the last knot and then costs at
least the straight line).  A path whose last region holds ``q_g`` has a successor "target" whose
``f`` is its exact restriction cost with the goal fixed; popping a target node ends the search.

Domination (ReachesCheaper, sampled): every region ``v`` caches ``K`` sample points (uniform,
hit-and-run, drawn once).  A candidate path ending at ``v`` is pruned when, at *every* sample
``x``, some path already stored for ``v`` reaches ``x`` no more expensively than the candidate
(cost-to-come to ``x`` = the restriction with the end fixed at ``x``).  Stored paths' costs at the
samples are cached, so each candidate costs one SOCP per sample plus whatever stored costs are
still unknown (domination is checked before ``f``: a pruned candidate costs no ``f``-SOCP).
GCS* projects samples onto the points the path can reach first; for region paths
every point of the last region is reachable, so the projection is the identity and is skipped.
Paths to the target are never pruned, paths do not revisit a region (no cycles), ties pop in
insertion order.

With ``domination="none"`` no path is pruned: the search is A* over all simple region paths and
returns the exact optimum of the modeled problem (exponential in the worst case: small libraries).

This module imports neither OMPL nor pinocchio.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from ..geometry.clarabel import CLARABEL_TOL
from ..geometry.convex import ConvexStatus
from .reference_types import (
    ReferenceResult,
    ReferenceStatus,
    endpoints_outside,
    no_solution,
    query_regions,
)
from .restriction import RestrictionSolver

__all__ = ["GCSStarParams", "RegionSamples", "gcs_star"]

_LOG = logging.getLogger("ompl_gcscert")


@dataclass(frozen=True)
class GCSStarParams:
    """Settings of :func:`gcs_star`; defaults are the paper's benchmark configuration.

    Attributes
    ----------
    timeout
        Seconds for the whole query (the OMPL planner also stops when its ptc fires).
    samples_per_vertex
        ``K``, sample points cached per region for the ReachesCheaper check (paper: 1).
    domination
        ``"reaches_cheaper"`` (sampled, GCS*'s default) or ``"none"`` (exact A* over simple
        region paths).
    sample_mode
        How the samples are drawn (:meth:`~ompl_gcscert.geometry.polytope.HPolytope.sample` mode):
        ``"area"`` uniform by hit-and-run, or ``"center"`` the Chebyshev centre (K = 1).
    seed
        Seed of the sample points (region ``u`` draws from ``default_rng((seed, u))``); ``None``
        (default): 0 here, and the OMPL planner ``GCSStar`` draws one from OMPL's RNG per run.
    tol
        Clarabel gap/feasibility tolerance of every restriction.
    active_set
        Solve restrictions over the rows that matter, adding violated ones (same optimum; see
        :mod:`.restriction`); False: all rows every time.
    max_expansions
        Stop with ``timeout`` status after this many expansions (0: no limit).
    """

    timeout: float = 60.0
    samples_per_vertex: int = 1
    domination: Literal["reaches_cheaper", "none"] = "reaches_cheaper"
    sample_mode: Literal["area", "center"] = "area"
    seed: int | None = None
    tol: float = CLARABEL_TOL
    active_set: bool = True
    max_expansions: int = 0

    #: OMPL range suggestions of the non-boolean fields (the OMPL parameters of ``GCSStar``).
    RANGES: ClassVar[dict[str, str]] = {
        "timeout": "0.1:1.:3600.",
        "samples_per_vertex": "1:1:64",
        "domination": "reaches_cheaper,none",
        "sample_mode": "area,center",
        "seed": "1:1:2147483647",
        "tol": "0.0000000001:0.0000001:0.001",
        "max_expansions": "0:1:1000000",
    }

    def __post_init__(self) -> None:
        if not self.timeout > 0.0:
            raise ValueError(f"timeout must be positive, got {self.timeout}")
        if self.samples_per_vertex < 1:
            raise ValueError(
                f"samples_per_vertex must be at least 1, got {self.samples_per_vertex}"
            )
        if self.domination not in ("reaches_cheaper", "none"):
            raise ValueError(f"unknown domination {self.domination!r}")
        if self.sample_mode not in ("area", "center"):
            raise ValueError(f"unknown sample_mode {self.sample_mode!r}")
        if self.sample_mode == "center" and self.samples_per_vertex != 1:
            raise ValueError("sample_mode 'center' gives one sample per region")
        if not self.tol > 0.0:
            raise ValueError(f"tol must be positive, got {self.tol}")
        if self.max_expansions < 0:
            raise ValueError("max_expansions must be >= 0")


class RegionSamples:
    """Lazily drawn, cached domination samples per region (reusable across queries)."""

    def __init__(self, regions: Any, k: int, mode: str, seed: int | None) -> None:
        self._regions = regions
        self.k, self.mode, self.seed = int(k), mode, int(seed or 0)  # None: 0
        self._cache: dict[int, np.ndarray] = {}

    def matches(self, k: int, mode: str, seed: int | None) -> bool:
        """Whether this cache was drawn with these settings."""
        return (self.k, self.mode, self.seed) == (int(k), mode, int(seed or 0))

    def __call__(self, u: int) -> np.ndarray:
        """``(K, d)`` samples of region ``u``."""
        X = self._cache.get(u)
        if X is None:
            rng = np.random.default_rng((self.seed, u))
            X = np.asarray(self._regions[u].sample(self.mode, self.k, rng), dtype=float)
            self._cache[u] = X
        return X


def gcs_star(
    library: Any,
    q_s: Any,
    q_g: Any,
    params: GCSStarParams | None = None,
    *,
    should_stop: Callable[[], bool] | None = None,
    solver: RestrictionSolver | None = None,
    samples: RegionSamples | None = None,
) -> ReferenceResult:
    """Solve one query with GCS* (module docstring).

    Parameters
    ----------
    library
        A :class:`~ompl_gcscert.regions.library.RegionLibrary`; its regions are trusted as they are.
    q_s, q_g
        Start and goal configurations ``(d,)``.
    params
        :class:`GCSStarParams`; the defaults when None.
    should_stop
        Polled before every SOCP (an OMPL termination condition fits); True ends the query with
        status ``timeout``.
    solver, samples
        A :class:`RestrictionSolver` and :class:`RegionSamples` over ``library.regions`` to reuse
        across queries (counters are reset; samples are kept).

    Returns
    -------
    ReferenceResult
        On success the optimum of the final region sequence's restriction and its cost.
    """
    params = params or GCSStarParams()
    t0 = time.perf_counter()
    deadline = t0 + params.timeout
    qs, qg, start, goal = query_regions(library, q_s, q_g)
    d = qs.shape[0]
    outside = endpoints_outside(start, goal, d, t0)
    if outside is not None:
        return outside
    if solver is None:
        solver = RestrictionSolver(library.regions, tol=params.tol, active_set=params.active_set)
    if samples is None or not samples.matches(
        params.samples_per_vertex, params.sample_mode, params.seed
    ):
        samples = RegionSamples(
            library.regions, params.samples_per_vertex, params.sample_mode, params.seed
        )
    solver.reset_counters()
    neighbors = [sorted(library.neighbors(u)) for u in range(len(library.regions))]
    goal_set = {int(u) for u in goal}
    dominate = params.domination == "reaches_cheaper"

    # Stored (not dominated) paths per region, and their cached costs at the region's samples.
    stored: dict[int, list[tuple[int, ...]]] = {}
    reach: dict[tuple[int, ...], np.ndarray] = {}
    tie = itertools.count()
    queue: list[tuple[float, int, tuple[int, ...], bool, Any]] = []
    expansions = pruned = 0

    def stop() -> bool:
        return time.perf_counter() >= deadline or bool(should_stop is not None and should_stop())

    def cost_to(path: tuple[int, ...], j: int) -> float:
        """Cost-to-come of ``path`` to sample ``j`` of its last region (cached per path)."""
        c = reach.get(path)
        if c is None:
            c = reach[path] = np.full(params.samples_per_vertex, np.nan)
        if np.isnan(c[j]):
            r = solver.restriction(path, qs, samples(path[-1])[j], end_in_last=True)
            c[j] = r.cost if r.status is ConvexStatus.OPTIMAL else math.inf
        return float(c[j])

    def dominated(path: tuple[int, ...]) -> bool:
        others = stored.get(path[-1])
        if not others:
            return False
        for j in range(params.samples_per_vertex):
            mine = cost_to(path, j)
            if not any(cost_to(p, j) <= mine for p in others):
                return False  # reaches sample j cheaper than every stored path
        return True

    def explore(path: tuple[int, ...], to_target: bool) -> None:
        # Domination does not depend on f, so it is checked first: a pruned candidate then costs
        # no f-SOCP.  (GCS* computes f first; the queue and the stored sets are the same.)
        nonlocal pruned
        if not to_target and dominate and dominated(path):
            pruned += 1
            return
        r = solver.restriction(path, qs, qg, end_in_last=to_target)
        if r.status is not ConvexStatus.OPTIMAL:
            _LOG.debug("GCS*: restriction of %s is %s", path, r.status)
            return
        if not to_target:
            stored.setdefault(path[-1], []).append(path)
        heapq.heappush(queue, (r.cost, next(tie), path, to_target, r))

    def counters() -> dict[str, Any]:
        return {
            "socps": solver.socps,
            "solver_time": solver.solver_time,
            "expansions": expansions,
            "pruned": pruned,
        }

    for u in start:
        if stop():
            break
        explore((int(u),), False)
    while queue:
        if stop() or (params.max_expansions and expansions >= params.max_expansions):
            return no_solution(
                ReferenceStatus.TIMEOUT,
                f"budget ran out after {expansions} expansions",
                d,
                t0,
                time.perf_counter(),
                **counters(),
            )
        f, _, path, to_target, r = heapq.heappop(queue)
        if to_target:
            now = time.perf_counter()
            _LOG.debug(
                "GCS*: cost %.6g over %d regions, %d expansions, %d SOCPs, %.3f s",
                f,
                len(path),
                expansions,
                solver.socps,
                now - t0,
            )
            return ReferenceResult(
                status=ReferenceStatus.SOLVED,
                reason=f"optimal among {expansions} expansions ({pruned} candidates dominated)",
                waypoints=r.waypoints,
                cost=r.cost,
                region_sequence=path,
                lower_bound=math.nan,
                socps=solver.socps,
                solve_time=now - t0,
                solver_time=solver.solver_time,
                expansions=expansions,
                pruned=pruned,
            )
        expansions += 1
        last = path[-1]
        if last in goal_set:
            if stop():
                continue
            explore(path, True)
        seen = set(path)
        for v in neighbors[last]:
            if v in seen:
                continue
            if stop():
                break
            explore(path + (v,), False)
    if stop():
        return no_solution(
            ReferenceStatus.TIMEOUT,
            f"budget ran out after {expansions} expansions",
            d,
            t0,
            time.perf_counter(),
            **counters(),
        )
    return no_solution(
        ReferenceStatus.UNREACHABLE,
        "no region path joins the start's regions to the goal's",
        d,
        t0,
        time.perf_counter(),
        **counters(),
    )
