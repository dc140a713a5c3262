"""``CertifiedGCS``: the certified interface-sampling planner as an OMPL planner.

Implements Algorithm 1 of *Sampling-based Certified Planning with Graphs of Convex Sets* (Xie &
Alanwar): interface sampling, lazy continuous certification with in-region repair, informed
pruning by certified costs only, and a corridor polish that is certified again. Every path it
adds to the problem definition is proven collision-free along its whole length; when it finds
none it adds nothing and logs why.
"""

from __future__ import annotations

import logging
import time
import traceback
from typing import Any

from ..ompl import ob
from .engine import CertifiedEngine
from .ompl_io import goal_states, path_from_waypoints, read_state
from .params import PlannerParams, SolveReport, SolveStatus

log = logging.getLogger("ompl_gcscert")


class CertifiedGCS(ob.Planner):
    """Certified planning on a region library: certified paths or explicit refusals.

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

    def __init__(self, si: Any, library: Any, scene: Any, params: PlannerParams | None = None) -> None:
        super().__init__(si, self.NAME)
        self._si = si
        self.library = library
        self.scene = scene
        self.params = params or PlannerParams()
        self.engine: CertifiedEngine | None = None
        self.last_report: SolveReport | None = None
        self.reports: list[SolveReport] = []
        self.setup_time = 0.0  # seconds spent in setup(): round-one samples and their checks

    # -- lifecycle ------------------------------------------------------------------------------

    def _check_inputs(self) -> None:
        dim = self._si.getStateDimension()
        if dim != self.scene.dim:
            raise ValueError(f"space has dimension {dim}, scene {self.scene.name!r} has {self.scene.dim}")
        if self.library.dim != self.scene.dim:
            raise ValueError(f"library has dimension {self.library.dim}, scene {self.scene.name!r} has {self.scene.dim}")

    def setup(self) -> None:
        """Validate the inputs and draw round one's interface samples (kept across queries).

        Raises ``ValueError`` for a library of another scene or dimension.
        """
        ob.Planner.setup(self)
        self._check_inputs()
        if self.engine is None:
            t = time.perf_counter()
            self.engine = CertifiedEngine(self.library, self.scene, self.params)
            self.engine.prepare()
            self.setup_time = time.perf_counter() - t

    def clear(self) -> None:
        """Drop everything: samples, roadmap, certified-edge cache, reports."""
        ob.Planner.clear(self)
        self.engine = None
        self.last_report = None
        self.reports = []

    def clearQuery(self) -> None:  # noqa: N802 - OMPL's name
        """Forget the query but keep samples, roadmap and certified edges for the next one."""
        ob.Planner.clearQuery(self)
        self.last_report = None

    # -- solve ----------------------------------------------------------------------------------

    def solve(self, ptc: Any) -> Any:
        """Plan from the problem's start to its goal; never adds an uncertified path."""
        try:
            return self._solve(ptc)
        except Exception:  # noqa: BLE001 - OMPL only catches std::runtime_error
            log.error("CertifiedGCS crashed:\n%s", traceback.format_exc())
            return ob.PlannerStatus(ob.PlannerStatus.CRASH)

    def _solve(self, ptc: Any) -> Any:
        self.checkValidity()
        if self.engine is None:
            self.setup()
        pdef = self.getProblemDefinition()
        dim = self.scene.dim
        pis = self.getPlannerInputStates()
        s0 = pis.nextStart()
        if s0 is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        qs = read_state(s0, dim)
        goals = goal_states(pdef.getGoal(), dim)
        if goals is None:
            log.error("CertifiedGCS needs a GoalState or GoalStates goal")
            return ob.PlannerStatus(ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE)
        stop = lambda: bool(ptc())  # noqa: E731
        best: SolveReport | None = None
        for qg in goals:
            rep = self.engine.solve(qs, qg, ptc=stop)
            self.reports.append(rep)
            if best is None or (rep.certified and (not best.certified or rep.cost < best.cost)):
                best = rep
        self.last_report = best
        if best.status is SolveStatus.INVALID_START:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        if best.status is SolveStatus.INVALID_GOAL:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_GOAL)
        if not best.certified:
            log.warning("CertifiedGCS: no certified path (%s)", best.reason)
            if best.status is SolveStatus.TIMEOUT:
                return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
            return ob.PlannerStatus(ob.PlannerStatus.ABORT)
        path = path_from_waypoints(self._si, best.path)
        pdef.addSolutionPath(path, False, 0.0, self.getName())
        return ob.PlannerStatus(True, False)

    # -- reporting ------------------------------------------------------------------------------

    def run_properties(self) -> dict[str, str]:
        """Parameters and the last solve's facts as ``"name TYPE" -> str`` (benchmark columns)."""
        out = dict(self.params.as_properties())
        out["setup time REAL"] = repr(float(self.setup_time))
        if self.last_report is not None:
            out.update(self.last_report.as_properties())
        return out

    def getPlannerData(self, data: Any) -> None:  # noqa: N802 - OMPL's name
        """Export the roadmap nodes and write parameters and solve facts into ``data.properties``."""
        ob.Planner.getPlannerData(self, data)
        for k, v in self.run_properties().items():
            data.properties[k] = v
        eng = self.engine
        if eng is None:
            return
        space = self._si.getStateSpace()
        st = ob.State(space)
        for x in eng.roadmap.nodes[:5000]:
            for i, v in enumerate(x):
                st[i] = float(v)
            data.addVertex(ob.PlannerDataVertex(st()))

    @property
    def anytime(self) -> list[tuple[float, float]]:
        """(seconds since the solve began, best certified cost) pairs of the last solve."""
        return [] if self.last_report is None else list(self.last_report.anytime)


__all__ = ["CertifiedGCS", "PlannerParams", "SolveReport", "SolveStatus", "path_from_waypoints", "read_state"]

