"""Drake's ``GcsTrajectoryOptimization`` on a region library: what a GCS user runs today.

The library's regions go to Drake as ``HPolyhedron(A_i, b_i)`` with our interface graph as the
edges (both directions, so Drake computes no pairwise intersections); the start and the goal are
order-0 ``Point`` regions joined to the regions that contain them.  The cost is the path length
of order-1 Bézier segments (one straight segment per region, both control points in it), and
``SolvePath`` runs Drake's default pipeline with Clarabel: preprocessing, the convex relaxation,
randomised rounding to ``max_rounded_paths`` region paths and their convex restrictions.  The
answer is the polyline of the trajectory's control points; nothing is collision-checked (the
regions are trusted, which is the point of comparing it).

Modes
    ``"corridor"`` hands Drake only the regions of a Dijkstra corridor: the cheapest chain of
    regions from a start region to a goal region when the path runs ``q_s`` → interface centres
    → ``q_g`` (edges weighted by the distance between consecutive points), with every interface
    among those regions.  ``"full"`` hands it the whole library: on 60–80-region 7-DOF
    libraries that solve takes minutes and gigabytes (measured > 4 min and 11 GB for 82
    regions), hence the time limit and, in the benchmark's job process, a memory cap.

Time
    Drake's solve cannot be interrupted from Python: ``should_stop`` and the time limit are
    checked before it, and the time left is Clarabel's ``time_limit`` for each of Drake's solves
    (preprocessing LPs, relaxation, restrictions).  A query whose answer arrives after the limit
    is reported as a timeout.

pydrake is imported lazily (the ``[drake]`` extra: ``drake==1.51.1``); :func:`drake_available`
says whether it is there.  This module imports neither OMPL nor pinocchio.
"""

from __future__ import annotations

import heapq
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .reference_types import (
    DrakeStats,
    ReferenceResult,
    ReferenceStatus,
    endpoints_outside,
    no_solution,
    query_regions,
)

__all__ = ["DRAKE_MISSING", "DrakeGCSParams", "dijkstra_corridor", "drake_available", "drake_gcs"]

_LOG = logging.getLogger("ompl_gcscert")

#: What to say when pydrake is missing.
DRAKE_MISSING = (
    "Drake's GcsTrajectoryOptimization needs pydrake: pip install 'ompl_gcscert[drake]' "
    "(drake==1.51.1)"
)
MODES = ("corridor", "full")


def drake_available() -> bool:
    """Whether pydrake (with ``GcsTrajectoryOptimization``) can be imported."""
    try:
        from pydrake.planning import GcsTrajectoryOptimization  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class DrakeGCSParams:
    """Settings of :func:`drake_gcs`; defaults are Drake's ``SolvePath`` defaults, one thread.

    Attributes
    ----------
    mode
        ``"corridor"`` (only the Dijkstra corridor's regions) or ``"full"`` (the library).
    time_limit
        Seconds for the whole query; what is left after building is Clarabel's time limit.
    max_rounded_paths
        Distinct rounded region paths whose restrictions Drake solves (Drake: 5).
    order
        Bézier order of the segments (1: straight segments, the piecewise-linear GCS).
    max_rounding_trials
        Randomised rounding trials at most (Drake: 100).
    flow_tolerance
        Edges with flow at or below this are ignored by rounding (Drake: 1e-5).
    rounding_seed
        Seed of Drake's rounding (Drake: 0); ``None`` (default): 0 here, and the OMPL planner
        ``DrakeGCS`` draws one from OMPL's RNG per run.
    preprocessing
        Drake's preprocessing (one LP per edge removes edges on no start–goal path).
    h_min, h_max
        Bounds on the time spent per region (s), Drake's defaults; with a path-length cost they
        do not change the path.
    threads
        Drake's ``parallelism`` for preprocessing and rounding (its default is every core).
    memory_limit_gb
        Address-space cap (GiB, ``RLIMIT_AS``) the benchmark's job process sets before a
        full-graph run, so that a solve that outgrows it is one failed run, not a dead machine;
        0: no cap.  :func:`drake_gcs` itself never sets it.
    endpoint_tol
        Drake's first and last control points equal ``q_s`` and ``q_g`` up to the solver's
        tolerance; within this distance they are replaced by them exactly.
    """

    mode: str = "corridor"
    time_limit: float = 60.0
    max_rounded_paths: int = 5
    order: int = 1
    max_rounding_trials: int = 100
    flow_tolerance: float = 1e-5
    rounding_seed: int | None = None
    preprocessing: bool = True
    h_min: float = 1e-6
    h_max: float = 20.0
    threads: int = 1
    memory_limit_gb: float = 8.0
    endpoint_tol: float = 1e-6

    #: OMPL range suggestions of the non-boolean fields (the OMPL parameters of ``DrakeGCS``).
    RANGES: ClassVar[dict[str, str]] = {
        "mode": ",".join(MODES),
        "time_limit": "0.1:1.:3600.",
        "max_rounded_paths": "1:1:100",
        "order": "1:1:10",
        "max_rounding_trials": "1:1:10000",
        "flow_tolerance": "0.:0.00001:0.1",
        "rounding_seed": "1:1:2147483647",
        "h_min": "0.:0.000001:1.",
        "h_max": "0.001:1.:1000.",
        "threads": "1:1:64",
        "memory_limit_gb": "0.:1.:1024.",
        "endpoint_tol": "0.:0.000001:0.001",
    }

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if not self.time_limit > 0.0:
            raise ValueError(f"time_limit must be positive, got {self.time_limit}")
        if self.max_rounded_paths < 1 or self.max_rounding_trials < 1:
            raise ValueError("max_rounded_paths and max_rounding_trials must be at least 1")
        if self.order < 1:
            raise ValueError(f"order must be at least 1, got {self.order}")
        if not (0.0 <= self.flow_tolerance < 1.0):
            raise ValueError(f"flow_tolerance must lie in [0, 1), got {self.flow_tolerance}")
        if not (0.0 <= self.h_min < self.h_max):
            raise ValueError(f"need 0 <= h_min < h_max, got {self.h_min}, {self.h_max}")
        if self.threads < 1:
            raise ValueError(f"threads must be at least 1, got {self.threads}")
        if self.memory_limit_gb < 0.0:
            raise ValueError(f"memory_limit_gb must be >= 0, got {self.memory_limit_gb}")
        if not self.endpoint_tol >= 0.0:
            raise ValueError(f"endpoint_tol must be >= 0, got {self.endpoint_tol}")


# ---------------------------------------------------------------------------------------------
# The corridor
# ---------------------------------------------------------------------------------------------


def dijkstra_corridor(
    library: Any, q_s: np.ndarray, q_g: np.ndarray, start: np.ndarray, goal: np.ndarray
) -> tuple[tuple[int, ...], float] | None:
    """The regions of the cheapest ``q_s`` → interface centres → ``q_g`` chain, and its length.

    A state is a point (``q_s`` or an interface centre) and the region the chain is in; from it
    the chain crosses any other interface of that region into the region on the far side (cost:
    the distance between the points), and ends from a goal region with the distance to ``q_g``.
    Returns the regions in visiting order (each once) and the chain's length, or None when no
    chain joins a start region to a goal region.
    """
    F = library.interfaces
    centres = [np.asarray(f.center, dtype=float) for f in F]
    adj = [library.interface_indices_of(u) for u in range(len(library.regions))]
    goal_set = {int(r) for r in goal}
    START, END = -1, (-2, -2)
    dist: dict[tuple[int, int], float] = {}
    parent: dict[tuple[int, int], tuple[int, int] | None] = {}
    heap: list[tuple[float, int, tuple[int, int]]] = []
    for r in start:
        key = (START, int(r))
        dist[key], parent[key] = 0.0, None
        heap.append((0.0, len(heap), key))
    heapq.heapify(heap)
    tick = len(heap)
    done: set[tuple[int, int]] = set()
    while heap:
        c, _, key = heapq.heappop(heap)
        if key in done:
            continue
        done.add(key)
        if key == END:
            break
        k, w = key
        p = q_s if k == START else centres[k]
        steps = [(END, float(np.linalg.norm(q_g - p)))] if w in goal_set else []
        steps += [
            ((j, F[j].v if F[j].u == w else F[j].u), float(np.linalg.norm(centres[j] - p)))
            for j in adj[w]
            if j != k
        ]
        for nkey, step in steps:
            if nkey not in done and c + step < dist.get(nkey, math.inf):
                dist[nkey], parent[nkey] = c + step, key
                heapq.heappush(heap, (c + step, tick, nkey))
                tick += 1
    if END not in done:
        return None
    chain: list[int] = []
    node = parent[END]
    while node is not None:
        chain.append(node[1])
        node = parent[node]
    return tuple(dict.fromkeys(reversed(chain))), dist[END]


# ---------------------------------------------------------------------------------------------
# The query
# ---------------------------------------------------------------------------------------------


def _polyline(traj: Any, q_s: np.ndarray, q_g: np.ndarray, endpoint_tol: float) -> np.ndarray:
    """The control points of ``traj``'s segments, consecutive repeats merged, endpoints snapped."""
    pts = [
        np.asarray(traj.segment(i).control_points(), dtype=float).T
        for i in range(traj.get_number_of_segments())
    ]
    P = np.vstack(pts) if pts else np.zeros((0, q_s.shape[0]))
    if len(P) == 0:
        return P
    keep = np.concatenate([[True], np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-9])
    P = P[keep]
    if len(P) == 1:
        P = np.vstack([P, P])
    for i, q in ((0, q_s), (-1, q_g)):
        if np.linalg.norm(P[i] - q) <= endpoint_tol:
            P[i] = q
    return P


def drake_gcs(
    library: Any,
    q_s: Any,
    q_g: Any,
    params: DrakeGCSParams | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> ReferenceResult:
    """Solve one query with Drake's ``GcsTrajectoryOptimization`` (module docstring).

    Parameters
    ----------
    library
        A :class:`~ompl_gcscert.regions.library.RegionLibrary`; its regions and interface graph are
        handed to Drake as they are (nothing is collision-checked).
    q_s, q_g
        Start and goal configurations ``(d,)``.
    params
        :class:`DrakeGCSParams`; the defaults (corridor mode, 60 s) when None.
    should_stop
        Polled before building and before Drake's solve (which cannot be interrupted); True
        ends the query with status ``timeout``.

    Returns
    -------
    ReferenceResult
        The polyline of the trajectory's control points, its length as the claimed cost, the
        library indices of the regions it passes; ``drake`` holds the run's facts.  Drake
        throwing gives ``solver_failed``, running out of time ``timeout``.

    Raises ``RuntimeError`` when pydrake is not installed.
    """
    params = params or DrakeGCSParams()
    t0 = time.perf_counter()
    qs, qg, start, goal = query_regions(library, q_s, q_g)
    d = qs.shape[0]
    outside = endpoints_outside(start, goal, d, t0)
    if outside is not None:
        return outside
    try:
        from pydrake.common import Parallelism
        from pydrake.geometry.optimization import GraphOfConvexSetsOptions, HPolyhedron, Point
        from pydrake.planning import GcsTrajectoryOptimization
        from pydrake.solvers import ClarabelSolver, SolverOptions
    except ImportError as exc:
        raise RuntimeError(f"{DRAKE_MISSING} ({exc})") from None

    facts = {
        "mode": params.mode,
        "regions": 0,
        "edges": 0,
        "corridor": (),
        "solution_result": "not run",
        "build_time": 0.0,
        "solve_time": 0.0,
        "time_limit": params.time_limit,
    }

    def fail(status: ReferenceStatus, reason: str) -> ReferenceResult:
        return no_solution(
            status,
            reason,
            d,
            t0,
            time.perf_counter(),
            solver_time=facts["solve_time"],
            drake=DrakeStats(**facts),
        )

    def stopped() -> bool:
        return bool(should_stop is not None and should_stop())

    labels = library.components
    if not np.intersect1d(labels[start], labels[goal]).size:
        return fail(ReferenceStatus.UNREACHABLE, "no region path joins the start's regions to the goal's")
    if stopped():
        return fail(ReferenceStatus.TIMEOUT, "stopped before Drake was called")

    if params.mode == "corridor":
        found = dijkstra_corridor(library, qs, qg, start, goal)
        if found is None:
            return fail(ReferenceStatus.UNREACHABLE, "no region path joins the start's regions to the goal's")
        keep = list(found[0])
        facts["corridor"] = tuple(keep)
    else:
        keep = list(range(len(library.regions)))
    local = {u: i for i, u in enumerate(keep)}
    edges = [
        e
        for f in library.interfaces
        if f.u in local and f.v in local
        for e in ((local[f.u], local[f.v]), (local[f.v], local[f.u]))
    ]
    s_edges = [(0, local[int(r)]) for r in start if int(r) in local]
    t_edges = [(local[int(r)], 0) for r in goal if int(r) in local]
    facts.update(regions=len(keep), edges=len(edges))

    tb = time.perf_counter()
    try:
        gcs = GcsTrajectoryOptimization(d)
        regions = gcs.AddRegions(
            [HPolyhedron(library.regions[u].A, library.regions[u].b) for u in keep],
            edges_between_regions=edges,
            order=params.order,
            h_min=params.h_min,
            h_max=params.h_max,
            name="regions",
        )
        source = gcs.AddRegions([Point(qs)], order=0, name="source")
        target = gcs.AddRegions([Point(qg)], order=0, name="target")
        gcs.AddEdges(source, regions, edges_between_regions=s_edges)
        gcs.AddEdges(regions, target, edges_between_regions=t_edges)
        gcs.AddPathLengthCost()
    except MemoryError:
        facts["build_time"] = time.perf_counter() - tb
        return fail(ReferenceStatus.SOLVER_FAILED, "Drake ran out of memory building the program")
    except Exception as exc:  # noqa: BLE001 - whatever Drake throws is a failed query
        facts["build_time"] = time.perf_counter() - tb
        return fail(ReferenceStatus.SOLVER_FAILED, f"Drake threw building the program: {exc}")
    facts["build_time"] = time.perf_counter() - tb
    remaining = params.time_limit - (time.perf_counter() - t0)
    if remaining <= 0.0 or stopped():
        return fail(ReferenceStatus.TIMEOUT, "time ran out before Drake's solve")

    options = GraphOfConvexSetsOptions()
    clarabel = ClarabelSolver()  # kept alive for the solve
    options.solver = clarabel
    options.convex_relaxation = True
    options.preprocessing = params.preprocessing
    options.max_rounded_paths = params.max_rounded_paths
    options.max_rounding_trials = params.max_rounding_trials
    options.flow_tolerance = params.flow_tolerance
    options.rounding_seed = params.rounding_seed or 0
    options.parallelism = Parallelism(params.threads)
    solver_options = SolverOptions()
    solver_options.SetOption(ClarabelSolver.id(), "time_limit", float(remaining))
    options.solver_options = solver_options
    _LOG.info(
        "DrakeGCS (%s): %d regions, %d edges, Clarabel time limit %.1f s",
        params.mode,
        len(keep),
        len(edges),
        remaining,
    )
    ts = time.perf_counter()
    try:
        traj, result = gcs.SolvePath(source, target, options)
    except MemoryError:
        facts.update(solve_time=time.perf_counter() - ts, solution_result="exception")
        return fail(ReferenceStatus.SOLVER_FAILED, "Drake ran out of memory in SolvePath")
    except Exception as exc:  # noqa: BLE001
        facts.update(solve_time=time.perf_counter() - ts, solution_result="exception")
        return fail(ReferenceStatus.SOLVER_FAILED, f"Drake's SolvePath threw: {exc}")
    facts["solve_time"] = time.perf_counter() - ts
    name = str(result.get_solution_result()).rsplit(".", 1)[-1]
    facts["solution_result"] = name
    elapsed = time.perf_counter() - t0
    if not result.is_success():
        if name == "kIterationLimit" or elapsed >= params.time_limit:
            return fail(
                ReferenceStatus.TIMEOUT,
                f"Drake's SolvePath ended with {name} after {elapsed:.1f} s "
                f"(limit {params.time_limit:g} s)",
            )
        return fail(ReferenceStatus.SOLVER_FAILED, f"Drake's SolvePath ended with {name}")
    if elapsed > params.time_limit:
        return fail(
            ReferenceStatus.TIMEOUT,
            f"Drake answered after {elapsed:.1f} s, beyond the {params.time_limit:g} s limit",
        )
    try:
        W = _polyline(traj, qs, qg, params.endpoint_tol)
        vid = {v.id(): keep[i] for i, v in enumerate(regions.Vertices())}
        path = gcs.graph_of_convex_sets().GetSolutionPath(
            source.Vertices()[0], target.Vertices()[0], result
        )
        seq = tuple(vid[e.v().id()] for e in path if e.v().id() in vid)
    except Exception as exc:  # noqa: BLE001
        return fail(ReferenceStatus.SOLVER_FAILED, f"reading Drake's trajectory failed: {exc}")
    if len(W) < 2:
        return fail(ReferenceStatus.SOLVER_FAILED, "Drake returned an empty trajectory")
    now = time.perf_counter()
    where = f"corridor of {len(keep)} regions" if params.mode == "corridor" else "full library"
    return ReferenceResult(
        status=ReferenceStatus.SOLVED,
        reason=f"Drake SolvePath on the {where} ({len(edges)} edges)",
        waypoints=W,
        cost=float(np.linalg.norm(np.diff(W, axis=0), axis=1).sum()),
        region_sequence=seq,
        lower_bound=math.nan,
        socps=0,
        solve_time=now - t0,
        solver_time=facts["solve_time"],
        drake=DrakeStats(**facts),
    )
