"""``CertifiedGCS``: the certified interface-sampling planner as an OMPL planner.

Implements Algorithm 1 of *Sampling-based Certified Planning with Graphs of Convex Sets* (Xie &
Alanwar): interface sampling, lazy continuous certification with in-region repair, informed
pruning by certified costs only, and a corridor polish that is certified again. Every path it
adds to the problem definition is proven collision-free along its whole length; when it finds
none it adds nothing and logs why.

It is an anytime planner in OMPL's sense: every improved certified path is added to the problem
definition as soon as it is found (so ``exactSolnPlannerTerminationCondition``, a cost threshold
or a time limit stop it with the best certified path so far in place), it optimises path length
(a ``PathLengthOptimizationObjective`` is set when the problem has none) and stops once a path
satisfies the objective's cost threshold. It refuses any other objective (``ABORT``, with the
reason logged and in :attr:`last_result`): it cannot optimise it and never silently optimises
something else.
"""

from __future__ import annotations

import dataclasses
import logging
import time
import traceback
from typing import Any

import numpy as np

from ..certify.validators import CoalValidityChecker
from ..ompl import ob, og
from .base import PlannerBase, VertexTag
from .engine import CertifiedEngine
from .ompl_io import PlannerDataWriter, path_from_waypoints, read_state, space_bounds, waypoints
from .params import PlannerParams, SolveReport, SolveStatus

log = logging.getLogger("ompl_gcscert")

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
        self._objective: Any = None
        self._satisfied = False
        self._added: list[np.ndarray] = []
        self._simplifier_si: Any = None  # the certified SpaceInformation of the OMPL simplifier
        self._fallback: CertifiedEngine | None = None  # on library.before_refinement, lazily

    # -- lifecycle ------------------------------------------------------------------------------

    def prepare(self) -> None:
        """Draw round one's interface samples and check them (kept across queries and runs); for
        a refined library whose graph has more components than the one before refinement, the
        same for that one (``refined_fallback``)."""
        if self.engine is None:
            t = time.perf_counter()
            self.engine = self._engine(self.library)
            self.setup_time = time.perf_counter() - t
        before = self._before_refinement()
        if (
            self._fallback is None
            and before is not None
            and self.library.components.max() > before.components.max()
        ):
            # the cuts split the graph: queries may need the old regions, prepared here as the
            # refined ones are (not inside a timed solve)
            t = time.perf_counter()
            self._fallback_engine()
            self.setup_time += time.perf_counter() - t

    def _engine(self, library: Any) -> CertifiedEngine:
        """A prepared engine on ``library`` with this run's settings."""
        improvers = [("ompl_simplifier", self.ompl_simplify)] if self.run_config.ompl_simplifier else []
        engine = CertifiedEngine(library, self.scene, self.run_config, improvers)
        engine.prepare()
        return engine

    def _before_refinement(self) -> Any:
        """The library a refined one was refined from, when ``refined_fallback`` may use it."""
        return self.library.before_refinement if self.config.refined_fallback else None

    def _fallback_engine(self) -> CertifiedEngine:
        """The engine on the library before refinement, used with this scene (built once)."""
        if self._fallback is None:
            self._fallback = self._engine(self.library.before_refinement.used_with(self.scene))
        return self._fallback

    def reseed(self, seed: int) -> None:
        """Reseed the engines' random streams for a new run; drop an engine (prepared again in
        this solve) when its round one depends on the seed and the seed differs."""
        engine = _reseeded(self.engine, seed)
        if engine is not self.engine:
            self._simplifier_si = None  # it holds the dropped engine's certificate
        self.engine = engine
        self._fallback = _reseeded(self._fallback, seed)

    def config_changed(self, old: PlannerParams, changed: set[str]) -> None:
        """Settings other than the seed changed: the engine (and the simplifier's certified
        space, which holds the engine's certificate) is built anew."""
        self.engine = None
        self._fallback = None
        self._simplifier_si = None

    def getSpecs(self) -> Any:
        """OMPL's planner specs with ``optimizingPaths`` (path length) set.

        The bindings copy ``specs_`` out and bind no setter, so this is what Python callers see;
        OMPL's C++ code reads the defaults it was constructed with.
        """
        specs = ob.Planner.getSpecs(self)
        specs.optimizingPaths = True
        specs.approximateSolutions = False
        return specs

    # -- the objective --------------------------------------------------------------------------

    def solve(self, ptc: Any) -> Any:
        """Solve the problem definition's query for path length (see the module docstring)."""
        self._added, self._satisfied = [], False
        try:
            refusal = self._take_objective()
        except Exception:  # noqa: BLE001 - OMPL only catches std::runtime_error
            log.error("%s crashed:\n%s", self.NAME, traceback.format_exc())
            return ob.PlannerStatus(ob.PlannerStatus.CRASH)
        if refusal is not None:
            log.error("%s: %s", self.NAME, refusal)
            self.last_result = SolveReport.without_path(SolveStatus.INVALID_INPUT, refusal)
            self.results.append(self.last_result)
            return ob.PlannerStatus(ob.PlannerStatus.ABORT)
        return super().solve(ptc)

    def _take_objective(self) -> str | None:
        """Use the problem's objective, or set path length when it has none; the refusal reason
        for an objective that is not path length, else None."""
        pdef = self.getProblemDefinition()
        if pdef is None:
            return None
        if not pdef.hasOptimizationObjective():
            log.info("%s: no optimization objective given: optimizing path length", self.NAME)
            self._objective = ob.PathLengthOptimizationObjective(self.getSpaceInformation())
            pdef.setOptimizationObjective(self._objective)
            return None
        obj = pdef.getOptimizationObjective()
        if not is_path_length(obj):
            return (
                f"refusing the optimization objective {obj.getDescription()!r} "
                f"({type(obj).__name__}): CertifiedGCS optimizes path length only "
                "(PathLengthOptimizationObjective)"
            )
        self._objective = obj
        return None

    def clear(self) -> None:
        """Forget every query's work (later rounds' samples, certified-edge cache, results): the
        engine goes back to what ``setup`` prepared (:meth:`CertifiedEngine.restart`)."""
        super().clear()
        for engine in (self.engine, self._fallback):
            if engine is not None:
                engine.restart()

    # -- one query ------------------------------------------------------------------------------

    def solve_query(self, q_start: np.ndarray, q_goal: np.ndarray, should_stop: Any) -> SolveReport:
        """One certified query (:meth:`CertifiedEngine.solve`); never an uncertified path. Every
        new incumbent goes into the problem definition at once; a path that satisfies the
        objective's cost threshold ends the solve."""

        def stop() -> bool:
            return self._satisfied or bool(should_stop())

        t0 = time.perf_counter()
        report = self.engine.solve(q_start, q_goal, ptc=stop, on_incumbent=self._add_incumbent)
        if report.status is not SolveStatus.REFUSED or self._before_refinement() is None or stop():
            return report
        return self._solve_before_refinement(q_start, q_goal, stop, report, t0)

    def _solve_before_refinement(
        self, q_start: np.ndarray, q_goal: np.ndarray, stop: Any, refused: SolveReport, t0: float
    ) -> SolveReport:
        """The query the refined library refused (``refused``, begun at ``t0``), planned in the
        time left on the library it was refined from, certified against the scene as always;
        one report for both attempts (times from ``t0``, clearance queries of both)."""
        log.info(
            "%s: the refined library refuses the query (%s): planning on the regions before "
            "refinement",
            self.NAME,
            refused.reason,
        )
        back = self._fallback_engine().solve(
            q_start, q_goal, ptc=stop, on_incumbent=self._add_incumbent
        )
        elapsed = time.perf_counter() - t0
        offset = elapsed - back.solve_time  # when the second attempt began
        first_q = back.clearance_queries_to_first
        return dataclasses.replace(
            back,
            reason=back.reason
            if back.certified
            else f"{refused.reason}; on the regions before refinement: {back.reason}",
            time_to_first=back.time_to_first + offset,
            solve_time=elapsed,
            clearance_queries=refused.clearance_queries + back.clearance_queries,
            clearance_queries_to_first=first_q + refused.clearance_queries if first_q >= 0 else -1,
            anytime=[(t + offset, c) for t, c in back.anytime],
            before_refinement=True,
        )

    def _add_incumbent(self, path: np.ndarray, cost: float) -> None:
        """Add a new certified incumbent to the problem definition (an optimized solution)."""
        pdef = self.getProblemDefinition()
        if pdef is None:
            return
        sol = ob.PlannerSolution(path_from_waypoints(self._si, path))
        sol.setPlannerName(self.getName())
        obj = self._objective
        if obj is not None:
            satisfied = bool(obj.isSatisfied(ob.Cost(float(cost))))
            sol.setOptimized(obj, ob.Cost(float(cost)), satisfied)
            self._satisfied = self._satisfied or satisfied
        pdef.addSolutionPath(sol)
        self._added.append(path)

    def solution_added(self, path: np.ndarray) -> bool:
        """Whether ``path`` went into the problem definition when it was found."""
        return any(path is a for a in self._added)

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

    # -- OMPL's simplifier through the certificate ------------------------------------------------

    def ompl_simplify(self, W: np.ndarray, ptc: Any) -> np.ndarray:
        """OMPL's ``PathSimplifier`` moves on the certified path ``W`` (vertex reduction, partial
        shortcuts, collapsing close vertices, one B-spline step; repeated while they gain), on a
        ``SpaceInformation`` whose motion validator is this planner's certificate (its prescreen
        and settings, :meth:`CertifiedEngine.certify`): every move is certified by construction.
        ``ptc`` is asked between moves."""
        si = self._certified_si()
        dim = int(si.getStateDimension())
        path = path_from_waypoints(si, W)
        simplifier = og.PathSimplifier(si)
        for _ in range(5):
            before = path.length()
            for move in (
                simplifier.reduceVertices,
                simplifier.partialShortcutPath,
                simplifier.collapseCloseVertices,
                lambda p: simplifier.smoothBSpline(p, 1),
            ):
                if ptc():
                    return waypoints(path, dim)
                move(path)
            if not path.length() < before * (1 - 1e-4):
                break
        return waypoints(path, dim)

    def _certified_si(self) -> Any:
        """A ``SpaceInformation`` on this planner's bounds whose motion validator is the engine's
        certificate (built once per setup)."""
        if self._simplifier_si is None:
            lo, hi = space_bounds(self._si)
            space = ob.RealVectorStateSpace(len(lo))
            bounds = ob.RealVectorBounds(len(lo))
            for i in range(len(lo)):
                bounds.setLow(i, float(lo[i]))
                bounds.setHigh(i, float(hi[i]))
            space.setBounds(bounds)
            space.setup()
            si = ob.SpaceInformation(space)
            checker = CoalValidityChecker(si, self.scene, padding=self.config.padding)
            validator = _EngineCertificate(si, self.engine)
            si.setStateValidityChecker(checker)
            si.setMotionValidator(validator)
            si.setup()
            self._simplifier_si = si
            self._simplifier_objects = (space, checker, validator)  # keep them alive
        return self._simplifier_si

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


def is_path_length(objective: Any) -> bool:
    """Whether an OMPL objective is path length: a ``PathLengthOptimizationObjective`` whose
    costs a Python subclass has not redefined."""
    base = ob.PathLengthOptimizationObjective
    if not isinstance(objective, base):
        return False
    cls = type(objective)
    return all(
        getattr(cls, name) is getattr(base, name)
        for name in ("motionCost", "stateCost", "combineCosts", "identityCost", "isCostBetterThan")
    )


def _reseeded(engine: CertifiedEngine | None, seed: int) -> CertifiedEngine | None:
    """``engine`` with its random streams following ``seed`` from now on, or None when its round
    one depends on the seed and the seed differs (prepared again)."""
    if engine is not None and engine.params.seed != seed:
        if engine.roadmap.round_one_seeded:
            return None
        engine.restart(seed)
    return engine


class _EngineCertificate(ob.MotionValidator):
    """A motion validator that is the planner's certificate: the engine's prescreen (which only
    rejects), then the certificate with the planner's settings, so OMPL's simplifier spends what
    the planner would and accepts only certified motions."""

    def __init__(self, si: Any, engine: CertifiedEngine) -> None:
        super().__init__(si)
        self._space = si.getStateSpace()
        self._dim = int(si.getStateDimension())
        self.engine = engine
        self.valid_motions = 0
        self.invalid_motions = 0

    def checkMotion(self, s1: Any, s2: Any, lastValid: Any = None) -> bool:
        """True when the engine certifies the motion ``s1 → s2``."""
        cert = self.engine.certify(read_state(s1, self._dim), read_state(s2, self._dim))
        if cert.certified:
            self.valid_motions += 1
            return True
        self.invalid_motions += 1
        if lastValid is not None:
            lastValid.second = float(cert.last_valid_t)
            if lastValid.first is not None:
                self._space.interpolate(s1, s2, lastValid.second, lastValid.first)
        return False


__all__ = [
    "CertifiedGCS",
    "PlannerParams",
    "SolveReport",
    "SolveStatus",
    "is_path_length",
    "path_from_waypoints",
    "read_state",
]
