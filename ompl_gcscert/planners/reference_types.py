"""Typed results of the reference planners (GCS*, the GCS relaxation, Drake's GCS), free of OMPL.

Both references answer a query ``(q_s, q_g)`` on a :class:`~ompl_gcscert.regions.library.RegionLibrary`
with the optimum of a convex program that *trusts the regions*: they never look at the scene's
collision geometry.  A :class:`ReferenceResult` records what the planner claims (path, cost,
region sequence) and what it cost to get there (SOCPs, solver time, expansions), so that the
benchmark can put the claim in front of an independent judge (``verify_path``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from .properties import format_real

__all__ = ["DrakeStats", "ReferenceResult", "ReferenceStatus", "RelaxationStats", "query_regions"]


class ReferenceStatus(StrEnum):
    """Outcome of a reference query; compares equal to its string value."""

    #: A region path was found; ``waypoints`` is the optimum of its convex restriction.
    SOLVED = "solved"
    #: The start lies in no region of the library (no solution, nothing was solved).
    START_OUTSIDE = "start_outside"
    #: The goal lies in no region of the library.
    GOAL_OUTSIDE = "goal_outside"
    #: No region path joins the start's regions to the goal's (search exhausted / relaxation
    #: infeasible / no edge survives preprocessing).
    UNREACHABLE = "unreachable"
    #: The time budget ran out first.
    TIMEOUT = "timeout"
    #: Clarabel failed on a program that should have been solvable.
    SOLVER_FAILED = "solver_failed"


@dataclass(frozen=True)
class RelaxationStats:
    """Facts about one solve of the GCS convex relaxation (Marcucci et al.).

    Attributes
    ----------
    status
        Clarabel's status string for the relaxation (``"Solved"``, ``"MaxTime"``, ...).
    cost
        Relaxation optimum (configuration units): Clarabel's dual objective, a valid lower bound
        on every region path's restriction cost up to the solver tolerance; ``nan`` if unsolved.
    primal_cost
        Relaxation primal objective (configuration units); ``nan`` if unsolved.
    edges, edges_removed
        Directed region-to-region edges in the program, and those preprocessing removed.
    regions
        Regions left after preprocessing.
    variables, constraints, nonzeros
        Size of the program handed to Clarabel (columns, rows, nonzeros of its ``A``).
    factor_nonzeros
        Nonzeros of Clarabel's LDL factor (its memory footprint is roughly 12 bytes each).
    iterations
        Interior-point iterations.
    build_time, solve_time
        Seconds for assembling the program in Python, and inside Clarabel.
    preprocessing_time
        Seconds for the edge preprocessing.
    rounding_trials, rounded_paths
        Randomised depth-first trials run, and distinct region paths they produced.
    """

    status: str
    cost: float
    primal_cost: float
    edges: int
    edges_removed: int
    regions: int
    variables: int
    constraints: int
    nonzeros: int
    factor_nonzeros: int
    iterations: int
    build_time: float
    solve_time: float
    preprocessing_time: float
    rounding_trials: int = 0
    rounded_paths: int = 0


@dataclass(frozen=True)
class DrakeStats:
    """Facts about one run of Drake's ``GcsTrajectoryOptimization.SolvePath``.

    Attributes
    ----------
    mode
        ``"corridor"`` (the regions of the Dijkstra corridor only) or ``"full"`` (the library).
    regions, edges
        Regions and directed region-to-region edges handed to Drake.
    corridor
        Library indices of the corridor's regions in visiting order (empty in full mode).
    solution_result
        Drake's ``SolutionResult`` name (``"kSolutionFound"``, ``"kIterationLimit"``, ...), or
        ``"exception"`` when Drake threw, ``"not run"`` when it was never called.
    build_time
        Seconds for building the program (``AddRegions``, ``AddEdges``, cost).
    solve_time
        Seconds inside ``SolvePath`` (preprocessing LPs, relaxation, rounding, restrictions).
    time_limit
        Clarabel's time limit for each of those solves (s).
    """

    mode: str
    regions: int
    edges: int
    corridor: tuple[int, ...]
    solution_result: str
    build_time: float
    solve_time: float
    time_limit: float


@dataclass(frozen=True)
class ReferenceResult:
    """What a reference planner returns for one query.

    Attributes
    ----------
    status
        See :class:`ReferenceStatus`.
    reason
        One human-readable sentence (why there is no solution, or what was solved).
    waypoints
        ``(n, d)`` polyline from ``q_s`` to ``q_g`` (configuration units); ``(0, d)`` without a
        solution.  Never collision-checked.
    cost
        The claimed cost: Euclidean length of ``waypoints`` (configuration units); ``inf``
        without a solution.
    region_sequence
        Library region indices the path passes, in order (empty without a solution).
    lower_bound
        A lower bound on the modeled optimum (configuration units): the relaxation optimum for
        GCSRelaxation; ``nan`` for GCS* (its sampled domination gives none) and DrakeGCS (Drake
        does not return the relaxation's optimum).
    socps
        SOCPs handed to Clarabel (relaxation included); 0 for DrakeGCS (Drake does not count
        them).
    solve_time
        Wall-clock seconds for the whole query.
    solver_time
        Seconds inside Clarabel (DrakeGCS: inside ``SolvePath``); ``solve_time - solver_time``
        is the Python overhead.
    expansions
        GCS*: search nodes expanded; GCSRelaxation: 0.
    pruned
        GCS*: candidate paths pruned by domination; GCSRelaxation: 0.
    relaxation
        :class:`RelaxationStats` for GCSRelaxation; None otherwise.
    drake
        :class:`DrakeStats` for DrakeGCS; None otherwise.
    """

    status: ReferenceStatus
    reason: str
    waypoints: np.ndarray = field(repr=False)
    cost: float
    region_sequence: tuple[int, ...]
    lower_bound: float
    socps: int
    solve_time: float
    solver_time: float
    expansions: int = 0
    pruned: int = 0
    relaxation: RelaxationStats | None = None
    drake: DrakeStats | None = None

    @property
    def solved(self) -> bool:
        """Whether a path was returned."""
        return self.status is ReferenceStatus.SOLVED

    @property
    def python_time(self) -> float:
        """Seconds outside Clarabel (assembly, search bookkeeping)."""
        return max(0.0, self.solve_time - self.solver_time)

    def as_properties(self) -> dict[str, str]:
        """Per-run facts as OMPL benchmark properties (``"name TYPE" -> str``)."""
        real = format_real
        seq = " ".join(str(u) for u in self.region_sequence)
        out = {
            "outcome STRING": self.status.value,
            "reason STRING": self.reason.replace(";", ",")[:200],
            "claimed cost REAL": real(self.cost),
            "lower bound REAL": real(self.lower_bound),
            "relaxation lower bound REAL": real(
                self.relaxation.cost if self.relaxation is not None else math.nan
            ),
            "socps solved INTEGER": str(self.socps),
            "solver time REAL": real(self.solver_time),
            "python time REAL": real(self.python_time),
            "query time REAL": real(self.solve_time),
            "region sequence length INTEGER": str(len(self.region_sequence)),
            "region sequence STRING": seq if len(seq) <= 1000 else seq[:996] + " ...",
            "expansions INTEGER": str(self.expansions),
            "dominated INTEGER": str(self.pruned),
        }
        x = self.relaxation
        if x is not None:
            out.update(
                {
                    "relaxation status STRING": x.status,
                    "relaxation edges INTEGER": str(x.edges),
                    "relaxation edges removed INTEGER": str(x.edges_removed),
                    "relaxation variables INTEGER": str(x.variables),
                    "relaxation constraints INTEGER": str(x.constraints),
                    "relaxation nonzeros INTEGER": str(x.nonzeros),
                    "relaxation factor nonzeros INTEGER": str(x.factor_nonzeros),
                    "relaxation iterations INTEGER": str(x.iterations),
                    "relaxation solve time REAL": real(x.solve_time),
                    "relaxation build time REAL": real(x.build_time),
                    "rounded paths INTEGER": str(x.rounded_paths),
                    "rounding trials INTEGER": str(x.rounding_trials),
                }
            )
        k = self.drake
        if k is not None:
            out.update(
                {
                    "drake mode STRING": k.mode,
                    "drake regions INTEGER": str(k.regions),
                    "drake edges INTEGER": str(k.edges),
                    "drake corridor length INTEGER": str(len(k.corridor)),
                    "drake solution result STRING": k.solution_result,
                    "drake build time REAL": real(k.build_time),
                    "drake solve time REAL": real(k.solve_time),
                    "drake time limit REAL": real(k.time_limit),
                }
            )
        return out


def query_regions(library: Any, q_s: Any, q_g: Any) -> tuple[np.ndarray, np.ndarray, Any, Any]:
    """Validated ``(q_s, q_g)`` as float arrays and the regions containing each.

    Raises ``ValueError`` when a configuration has the wrong dimension or is not finite.
    """
    d = int(library.dim)
    out = []
    for name, q in (("start", q_s), ("goal", q_g)):
        x = np.asarray(q, dtype=float).reshape(-1)
        if x.shape[0] != d:
            raise ValueError(f"{name} has dimension {x.shape[0]}, the library {d}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name} must be finite")
        out.append(x)
    return out[0], out[1], library.regions_containing(out[0]), library.regions_containing(out[1])


def no_solution(
    status: ReferenceStatus, reason: str, d: int, t0: float, now: float, **counters: Any
) -> ReferenceResult:
    """A :class:`ReferenceResult` without a path."""
    return ReferenceResult(
        status=status,
        reason=reason,
        waypoints=np.zeros((0, d)),
        cost=math.inf,
        region_sequence=(),
        lower_bound=counters.pop("lower_bound", math.nan),
        socps=counters.pop("socps", 0),
        solve_time=now - t0,
        solver_time=counters.pop("solver_time", 0.0),
        **counters,
    )


def endpoints_outside(start: np.ndarray, goal: np.ndarray, d: int, t0: float) -> ReferenceResult | None:
    """The no-solution result when the start or the goal lies in no region, else None."""
    import time

    if start.size == 0:
        return no_solution(ReferenceStatus.START_OUTSIDE, "the start lies in no region of the library", d, t0, time.perf_counter())
    if goal.size == 0:
        return no_solution(ReferenceStatus.GOAL_OUTSIDE, "the goal lies in no region of the library", d, t0, time.perf_counter())
    return None

