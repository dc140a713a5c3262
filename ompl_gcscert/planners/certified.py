"""``CertifiedGCS``: the certified interface-sampling planner as an OMPL planner.

Implements Algorithm 1 of *Sampling-based Certified Planning with Graphs of Convex Sets* (Xie &
Alanwar): interface sampling, lazy continuous certification with in-region repair, informed
pruning by certified costs only, and a corridor polish that is certified again. Every path it
adds to the problem definition is proven collision-free along its whole length; when it finds
none it adds nothing and logs why.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..ompl import ob
from .base import PlannerBase
from .engine import CertifiedEngine
from .ompl_io import path_from_waypoints, read_state
from .params import PlannerParams, SolveReport, SolveStatus

#: OMPL status of a query that delivers no certified path.
_STATUS = {
    SolveStatus.INVALID_START: "INVALID_START",
    SolveStatus.INVALID_GOAL: "INVALID_GOAL",
    SolveStatus.TIMEOUT: "TIMEOUT",
    SolveStatus.REFUSED: "ABORT",
    SolveStatus.INVALID_INPUT: "ABORT",
}


class CertifiedGCS(PlannerBase):
    """Certified planning on a region library: certified paths or explicit refusals.

    :attr:`last_result` is the last solve's :class:`SolveReport` (the best of its goal
    configurations), :attr:`results` every query's.

    Parameters
    ----------
    si : ob.SpaceInformation
        A real-vector space of the scene's dimension.
    library : RegionLibrary
        Convex regions of the scene's C-space (checked against the scene at ``setup``).
    scene : Scene
        The collision oracle used for every certificate.
    params : PlannerParams, optional
        Settings (defaults: the paper's benchmark configuration).
    """

    NAME = "CertifiedGCS"
    PARAMS = PlannerParams
    last_result: SolveReport | None
    results: list[SolveReport]

    def __init__(
        self, si: Any, library: Any, scene: Any, params: PlannerParams | None = None
    ) -> None:
        super().__init__(si, library, scene, params)
        self.engine: CertifiedEngine | None = None
        self.setup_time = 0.0  # seconds spent in setup(): round-one samples and their checks

    # -- lifecycle ------------------------------------------------------------------------------

    def prepare(self) -> None:
        """Draw round one's interface samples and check them (kept across queries)."""
        if self.engine is None:
            t = time.perf_counter()
            self.engine = CertifiedEngine(self.library, self.scene, self.params)
            self.engine.prepare()
            self.setup_time = time.perf_counter() - t

    def clear(self) -> None:
        """Drop everything: samples, roadmap, certified-edge cache, results."""
        super().clear()
        self.engine = None

    # -- one query ------------------------------------------------------------------------------

    def solve_query(self, q_start: np.ndarray, q_goal: np.ndarray, should_stop: Any) -> SolveReport:
        """One certified query (:meth:`CertifiedEngine.solve`); never an uncertified path."""
        return self.engine.solve(q_start, q_goal, ptc=should_stop)

    def outcome(self, result: SolveReport) -> tuple[str, np.ndarray | None]:
        """``EXACT_SOLUTION`` and the certified path, or why there is none."""
        if result.certified:
            return "EXACT_SOLUTION", result.path
        return _STATUS[result.status], None

    def summary(self, result: SolveReport) -> str:
        """Outcome, cost, clearance queries and repairs of a query."""
        return (
            f"{result.status.value} ({result.reason}), cost {result.cost:.6g}, "
            f"{result.clearance_queries} clearance queries, {result.repairs} repairs, "
            f"{result.solve_time:.3f} s"
        )

    # -- reporting ------------------------------------------------------------------------------

    def planner_properties(self) -> dict[str, str]:
        """``setup time REAL``: seconds of the last ``setup`` (round-one samples, their checks);
        ``stale regions dropped INTEGER``: regions a stale library lost up front."""
        dropped = len(self.engine.dropped_regions) if self.engine is not None else 0
        return {"setup time REAL": repr(float(self.setup_time)), "stale regions dropped INTEGER": str(dropped)}

    def getPlannerData(self, data: Any) -> None:
        """Write parameters and solve facts into ``data.properties``; export the roadmap nodes
        (the first 5000 interface samples)."""
        super().getPlannerData(data)
        eng = self.engine
        if eng is None:
            return
        space = self.getSpaceInformation().getStateSpace()
        st = ob.State(space)
        for x in eng.roadmap.nodes[:5000]:
            for i, v in enumerate(x):
                st[i] = float(v)
            data.addVertex(ob.PlannerDataVertex(st()))

    @property
    def anytime(self) -> list[tuple[float, float]]:
        """(seconds since the solve began, best certified cost) pairs of the last solve."""
        return [] if self.last_result is None else list(self.last_result.anytime)


__all__ = [
    "CertifiedGCS",
    "PlannerParams",
    "SolveReport",
    "SolveStatus",
    "path_from_waypoints",
    "read_state",
]
