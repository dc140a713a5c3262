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

from .base import PlannerBase, VertexTag
from .engine import CertifiedEngine
from .ompl_io import PlannerDataWriter, path_from_waypoints, read_state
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
    configurations), :attr:`results` every query's. Every field of :class:`PlannerParams` is an
    OMPL parameter (``planner.params().setParam("rounds", "2")``); :attr:`config` holds them.

    Runs and seeds: ``setup`` prepares the engine (round one's interface samples, their checks and
    round one's roadmap core). ``clear()`` (which ``ot.Benchmark`` calls before every run) rewinds
    it to that state instead of dropping it, and a new run's seed (drawn from OMPL's RNG unless
    ``seed`` is pinned) only reseeds the random streams, so neither adds set-up time to the
    timed solve; except when round one itself depends on the seed (a sampler other than
    ``center``, or ``m0 > 1``), where a new seed prepares the engine again inside the solve.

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
        """Draw round one's interface samples and check them (kept across queries and runs)."""
        if self.engine is None:
            t = time.perf_counter()
            self.engine = CertifiedEngine(self.library, self.scene, self.run_config)
            self.engine.prepare()
            self.setup_time = time.perf_counter() - t

    def reseed(self, seed: int) -> None:
        """Reseed the engine's random streams for a new run; drop the engine (prepared again in
        this solve) when its round one depends on the seed and the seed differs."""
        eng = self.engine
        if eng is None or eng.params.seed == seed:
            return
        if eng.roadmap.round_one_seeded:
            self.engine = None
        else:
            eng.restart(seed)

    def config_changed(self, old: PlannerParams, changed: set[str]) -> None:
        """Settings other than the seed changed: the engine is built anew."""
        self.engine = None

    def clear(self) -> None:
        """Forget every query's work (later rounds' samples, certified-edge cache, results): the
        engine goes back to what ``setup`` prepared (:meth:`CertifiedEngine.restart`)."""
        super().clear()
        if self.engine is not None:
            self.engine.restart()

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

    def export_graph(self, writer: PlannerDataWriter) -> None:
        """The roadmap: one ``VertexTag.NODE`` vertex per node (accepted interface sample, in node
        id order), and every certified edge in both directions, weighted by its certified length;
        a repaired edge runs through its via points (``VertexTag.VIA`` vertices). Blacklisted
        edges are left out (``blacklisted edges INTEGER`` counts them)."""
        eng = self.engine
        if eng is None:
            return
        roadmap = eng.roadmap
        ids = [writer.vertex(x, int(VertexTag.NODE)) for x in roadmap.nodes]
        for (a, b), rec in roadmap.edges.items():
            if not rec.certified:
                continue
            chain = [ids[a], *(writer.vertex(z, int(VertexTag.VIA)) for z in rec.via), ids[b]]
            pts = [roadmap.nodes[a], *rec.via, roadmap.nodes[b]]
            for k in range(len(chain) - 1):
                w = float(np.linalg.norm(np.asarray(pts[k + 1]) - np.asarray(pts[k])))
                writer.edge(chain[k], chain[k + 1], w)
                writer.edge(chain[k + 1], chain[k], w)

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
