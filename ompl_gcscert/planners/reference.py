"""The reference GCS planners as OMPL planners: ``GCSStar``, ``GCSRelaxation``, ``DrakeGCS``.

They are what the certified planner is compared against, implemented faithfully: each returns
the optimum of its convex program over the library's regions and the cost it claims for it, and
neither ever checks a collision (that is the point: the regions are trusted).

* :class:`GCSStar` — GCS* forward heuristic search (Chia et al. 2024), the paper's reference;
  :func:`~ompl_gcscert.planners.gcs_star.gcs_star` does the work.
* :class:`GCSRelaxation` — the GCS convex relaxation with randomised rounding (Marcucci et al.
  2024), what Drake's ``GcsTrajectoryOptimization`` users run;
  :func:`~ompl_gcscert.planners.gcs_relaxation.gcs_relaxation` does the work.
* :class:`DrakeGCS` — Drake's own ``GcsTrajectoryOptimization`` (optional: needs pydrake), on
  the Dijkstra corridor or the full library; :func:`~ompl_gcscert.planners.drake_gcs.drake_gcs`
  does the work.

Usage::

    ss = og.SimpleSetup(space)                 # any real-vector space of the library's dimension
    ss.setPlanner(GCSStar(ss.getSpaceInformation(), library, scene))
    ss.setStartAndGoalStates(start, goal)
    ss.solve(60.0)                             # the ptc is polled before every SOCP

Per-run facts (claimed cost, SOCPs, solver time, lower bound, region sequence, ...) and the
parameters reach ``ot.Benchmark`` logs through :meth:`getPlannerData` (``data.properties``).
The pure functions, their parameters and result types import no OMPL and are re-exported here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import PlannerBase
from .drake_gcs import DRAKE_MISSING, DrakeGCSParams, drake_available, drake_gcs
from .gcs_relaxation import GCSRelaxationParams, gcs_relaxation
from .gcs_star import GCSStarParams, RegionSamples, gcs_star
from .reference_types import DrakeStats, ReferenceResult, ReferenceStatus, RelaxationStats
from .restriction import RestrictionSolver

__all__ = [
    "DrakeGCS",
    "DrakeGCSParams",
    "DrakeStats",
    "GCSRelaxation",
    "GCSRelaxationParams",
    "GCSStar",
    "GCSStarParams",
    "ReferenceResult",
    "ReferenceStatus",
    "RelaxationStats",
    "drake_available",
    "drake_gcs",
    "gcs_relaxation",
    "gcs_star",
]

#: OMPL status of a reference result without a path.
_STATUS = {
    ReferenceStatus.START_OUTSIDE: "INVALID_START",
    ReferenceStatus.GOAL_OUTSIDE: "INVALID_GOAL",
    ReferenceStatus.UNREACHABLE: "INFEASIBLE",
    ReferenceStatus.TIMEOUT: "TIMEOUT",
    ReferenceStatus.SOLVER_FAILED: "ABORT",
}


class ReferencePlanner(PlannerBase):
    """What the reference planners share beyond :class:`PlannerBase`: their result type
    (:class:`ReferenceResult`), its OMPL statuses, and a restriction solver kept across queries.

    ``getPlannerData`` exports the delivered path only: the planners keep no graph beyond it.
    """

    last_result: ReferenceResult | None
    results: list[ReferenceResult]

    def __init__(self, si: Any, library: Any, scene: Any = None, params: Any = None) -> None:
        super().__init__(si, library, scene, params)
        self.solver: RestrictionSolver | None = None

    def prepare(self) -> None:
        """Build what the queries reuse: the restriction solver (its prepared region rows)."""
        if self.solver is None:
            self.solver = RestrictionSolver(
                self.library.regions, tol=self.config.tol, active_set=self.config.active_set
            )

    def config_changed(self, old: Any, changed: set[str]) -> None:
        """The restriction solver is built anew when its tolerance or row strategy changed."""
        if changed & {"tol", "active_set"}:
            self.solver = None

    def outcome(self, result: ReferenceResult) -> tuple[str, np.ndarray | None]:
        """``EXACT_SOLUTION`` and the claimed path, or why there is none."""
        if result.solved:
            return "EXACT_SOLUTION", result.waypoints
        return _STATUS[result.status], None

    def summary(self, result: ReferenceResult) -> str:
        """Outcome, claimed cost, SOCPs and times of a query."""
        return (
            f"{result.status.value}, claimed cost {result.cost:.6g}, {result.socps} SOCPs, "
            f"{result.solve_time:.3f} s ({result.solver_time:.3f} s in Clarabel)"
        )


class GCSStar(ReferencePlanner):
    """GCS* (Chia et al. 2024, "GCS*: Forward Heuristic Search on Implicit Graphs of Convex Sets").

    A* over region paths with one convex restriction per node and sampled ReachesCheaper
    domination; see :mod:`ompl_gcscert.planners.gcs_star`.  The returned path is the optimum of
    the restriction on the final region sequence; it is never collision-checked.

    Parameters
    ----------
    si : ob.SpaceInformation
        A real-vector space of the library's dimension.
    library : RegionLibrary
        The regions, trusted as they are (checked against space and scene at ``setup``).
    scene : Scene, optional
        Only used to check that the library belongs to it (dimension, geometry hash).
    params : GCSStarParams, optional
        Defaults: the paper's benchmark configuration (60 s, one sample per region,
        ReachesCheaper, no cycles).
    """

    NAME = "GCSStar"
    PARAMS = GCSStarParams

    def __init__(
        self, si: Any, library: Any, scene: Any = None, params: GCSStarParams | None = None
    ) -> None:
        super().__init__(si, library, scene, params)
        self._samples: RegionSamples | None = None

    def solve_query(self, q_s: np.ndarray, q_g: np.ndarray, should_stop: Any) -> ReferenceResult:
        """One GCS* search (:func:`gcs_star`); the region samples are kept across queries."""
        p = self.run_config
        if self._samples is None or not self._samples.matches(
            p.samples_per_vertex, p.sample_mode, p.seed
        ):
            self._samples = RegionSamples(
                self.library.regions, p.samples_per_vertex, p.sample_mode, p.seed
            )
        return gcs_star(
            self.library,
            q_s,
            q_g,
            p,
            should_stop=should_stop,
            solver=self.solver,
            samples=self._samples,
        )


class GCSRelaxation(ReferencePlanner):
    """GCS convex relaxation + randomised rounding (Marcucci et al. 2024; Drake's default).

    One SOCP over the whole library (perspective variables per directed edge), then up to
    ``max_rounded_paths`` region paths drawn from its flows and the best of their restrictions;
    see :mod:`ompl_gcscert.planners.gcs_relaxation`.  The relaxation optimum is recorded as a
    valid lower bound (``lower bound REAL``).  Never collision-checked.

    Parameters
    ----------
    si, library, scene
        As for :class:`GCSStar`.
    params : GCSRelaxationParams, optional
        Defaults: Drake's (5 rounded paths, 100 trials, flow tolerance 1e-5, preprocessing).
    """

    NAME = "GCSRelaxation"
    PARAMS = GCSRelaxationParams

    def solve_query(self, q_s: np.ndarray, q_g: np.ndarray, should_stop: Any) -> ReferenceResult:
        """One relaxation and its rounding (:func:`gcs_relaxation`)."""
        return gcs_relaxation(
            self.library, q_s, q_g, self.run_config, should_stop=should_stop, solver=self.solver
        )


class DrakeGCS(ReferencePlanner):
    """Drake's ``GcsTrajectoryOptimization`` (relaxation + rounding, Clarabel): what GCS users run.

    The library's regions and interface graph go to Drake as they are, on the Dijkstra corridor
    between the start's and the goal's regions (``mode="corridor"``, the default) or on the
    whole library (``mode="full"``: minutes and gigabytes on 7-DOF libraries); see
    :mod:`ompl_gcscert.planners.drake_gcs`.  Drake's solve cannot be interrupted: the ptc is
    polled before it, and ``params.time_limit`` caps Clarabel.  Never collision-checked.  Needs
    pydrake (the ``[drake]`` extra); ``setup`` raises ``RuntimeError`` without it.

    Parameters
    ----------
    si, library, scene
        As for :class:`GCSStar`.
    params : DrakeGCSParams, optional
        Defaults: corridor mode, 60 s, Drake's rounding defaults (5 rounded paths), order 1.
    """

    NAME = "DrakeGCS"
    PARAMS = DrakeGCSParams
    SEED_FIELD = "rounding_seed"

    def __init__(
        self, si: Any, library: Any, scene: Any = None, params: DrakeGCSParams | None = None
    ) -> None:
        super().__init__(si, library, scene, params)
        self._name_by_mode()

    def _name_by_mode(self) -> None:
        """``DrakeGCS-full`` in full mode: its own planner in benchmark logs and Planner Arena."""
        self.setName(f"{self.NAME}-full" if self.config.mode == "full" else self.NAME)

    def config_changed(self, old: Any, changed: set[str]) -> None:
        """A new ``mode`` renames the planner."""
        super().config_changed(old, changed)
        if "mode" in changed:
            self._name_by_mode()

    def prepare(self) -> None:
        """Check that pydrake is importable (the queries build their programs themselves)."""
        if not drake_available():
            raise RuntimeError(f"{self.NAME}: {DRAKE_MISSING}")

    def planner_properties(self) -> dict[str, str]:
        """``drake mode STRING``, even before a solve."""
        return {"drake mode STRING": self.config.mode}

    def solve_query(self, q_s: np.ndarray, q_g: np.ndarray, should_stop: Any) -> ReferenceResult:
        """One ``GcsTrajectoryOptimization.SolvePath`` (:func:`drake_gcs`)."""
        return drake_gcs(self.library, q_s, q_g, self.run_config, should_stop=should_stop)
