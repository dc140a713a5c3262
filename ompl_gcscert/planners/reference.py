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

import logging
import math
import traceback
from dataclasses import asdict
from typing import Any

import numpy as np

from ..ompl import ob
from .drake_gcs import DRAKE_MISSING, DrakeGCSParams, drake_available, drake_gcs
from .gcs_relaxation import GCSRelaxationParams, gcs_relaxation
from .gcs_star import GCSStarParams, RegionSamples, gcs_star
from .ompl_io import goal_states, path_from_waypoints, read_state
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

_LOG = logging.getLogger("ompl_gcscert")


def _real(x: float) -> str:
    return (
        repr(float(x))
        if math.isfinite(x)
        else ("nan" if math.isnan(x) else ("inf" if x > 0 else "-inf"))
    )


def param_properties(params: Any) -> dict[str, str]:
    """``"param <name> <TYPE>" -> str`` for a parameter dataclass (benchmark log columns)."""
    out = {}
    for k, v in asdict(params).items():
        if isinstance(v, bool):
            out[f"param {k} BOOLEAN"] = str(int(v))
        elif isinstance(v, int):
            out[f"param {k} INTEGER"] = str(v)
        elif isinstance(v, float):
            out[f"param {k} REAL"] = _real(v)
        else:
            out[f"param {k} STRING"] = str(v)
    return out


def result_properties(r: ReferenceResult) -> dict[str, str]:
    """Per-run facts of a :class:`ReferenceResult` as ``"name TYPE" -> str``."""
    seq = " ".join(str(u) for u in r.region_sequence)
    out = {
        "outcome STRING": r.status.value,
        "reason STRING": r.reason.replace(";", ",")[:200],
        "claimed cost REAL": _real(r.cost),
        "lower bound REAL": _real(r.lower_bound),
        "relaxation lower bound REAL": _real(
            r.relaxation.cost if r.relaxation is not None else math.nan
        ),
        "socps solved INTEGER": str(r.socps),
        "solver time REAL": _real(r.solver_time),
        "python time REAL": _real(r.python_time),
        "query time REAL": _real(r.solve_time),
        "region sequence length INTEGER": str(len(r.region_sequence)),
        "region sequence STRING": seq if len(seq) <= 1000 else seq[:996] + " ...",
        "expansions INTEGER": str(r.expansions),
        "dominated INTEGER": str(r.pruned),
    }
    x = r.relaxation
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
                "relaxation solve time REAL": _real(x.solve_time),
                "relaxation build time REAL": _real(x.build_time),
                "rounded paths INTEGER": str(x.rounded_paths),
                "rounding trials INTEGER": str(x.rounding_trials),
            }
        )
    k = r.drake
    if k is not None:
        out.update(
            {
                "drake mode STRING": k.mode,
                "drake regions INTEGER": str(k.regions),
                "drake edges INTEGER": str(k.edges),
                "drake corridor length INTEGER": str(len(k.corridor)),
                "drake solution result STRING": k.solution_result,
                "drake build time REAL": _real(k.build_time),
                "drake solve time REAL": _real(k.solve_time),
                "drake time limit REAL": _real(k.time_limit),
            }
        )
    return out


_STATUS = {
    ReferenceStatus.START_OUTSIDE: "INVALID_START",
    ReferenceStatus.GOAL_OUTSIDE: "INVALID_GOAL",
    ReferenceStatus.UNREACHABLE: "INFEASIBLE",
    ReferenceStatus.TIMEOUT: "TIMEOUT",
    ReferenceStatus.SOLVER_FAILED: "ABORT",
}


class _ReferencePlanner(ob.Planner):
    """Shared OMPL plumbing of the reference planners (validation, solve, facts)."""

    NAME = ""
    PARAMS: type = object

    def __init__(self, si: Any, library: Any, scene: Any = None, params: Any = None) -> None:
        super().__init__(si, self.NAME)
        self._si = si
        self.library = library
        self.scene = scene
        self.params = params if params is not None else self.PARAMS()
        if not isinstance(self.params, self.PARAMS):
            raise TypeError(
                f"{self.NAME} takes {self.PARAMS.__name__}, got {type(self.params).__name__}"
            )
        self.last_result: ReferenceResult | None = None
        self.results: list[ReferenceResult] = []
        self._solver: RestrictionSolver | None = None
        self._ready = False

    # -- lifecycle ------------------------------------------------------------------------------

    def _check_inputs(self) -> None:
        """Raise ``ValueError`` when space, library and scene disagree."""
        lib = self.library
        dim = int(self._si.getStateDimension())
        ldim = int(getattr(lib, "dim", -1))
        if ldim != dim:
            raise ValueError(
                f"{self.NAME}: the library has dimension {ldim}, the state space {dim}"
            )
        if self.scene is not None:
            if int(self.scene.dim) != dim:
                raise ValueError(
                    f"{self.NAME}: the scene {self.scene.name!r} has dimension "
                    f"{self.scene.dim}, the state space {dim}"
                )
            want = (getattr(lib, "meta", None) or {}).get("scene_hash")
            if want is not None and want != self.scene.geometry_hash:
                raise ValueError(
                    f"{self.NAME}: the library was built for scene "
                    f"{lib.meta.get('scene')!r} (geometry hash {str(want)[:12]}…), not for "
                    f"{self.scene.name!r} ({self.scene.geometry_hash[:12]}…); load the library "
                    "that belongs to this scene"
                )

    def setup(self) -> None:
        """Validate library against space and scene; prepare the restriction solver.

        Raises ``ValueError`` for a library of another dimension or scene.
        """
        ob.Planner.setup(self)
        self._check_inputs()
        self._prepare()
        self._ready = True

    def _prepare(self) -> None:
        """Build what the queries reuse (here: the restriction solver)."""
        if self._solver is None:
            self._solver = RestrictionSolver(
                self.library.regions, tol=self.params.tol, active_set=self.params.active_set
            )

    def clear(self) -> None:
        """Forget the last results (the solver's prepared region data is kept)."""
        ob.Planner.clear(self)
        self.last_result = None
        self.results = []

    # -- solve ----------------------------------------------------------------------------------

    def _query(self, q_s: np.ndarray, q_g: np.ndarray, should_stop: Any) -> ReferenceResult:
        raise NotImplementedError

    def solve(self, ptc: Any) -> Any:
        """Solve the problem definition's query; every exception becomes ``CRASH``."""
        try:
            return self._solve(ptc)
        except Exception:  # noqa: BLE001 - OMPL only catches std::runtime_error
            _LOG.error("%s crashed:\n%s", self.NAME, traceback.format_exc())
            return ob.PlannerStatus(ob.PlannerStatus.CRASH)

    def _solve(self, ptc: Any) -> Any:
        self.checkValidity()
        if not self._ready:
            self.setup()
        dim = int(self._si.getStateDimension())
        pdef = self.getProblemDefinition()
        s0 = self.getPlannerInputStates().nextStart()
        if s0 is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        qs = read_state(s0, dim)
        goals = goal_states(pdef.getGoal(), dim)
        if not goals:
            _LOG.error("%s needs a GoalState or GoalStates goal", self.NAME)
            return ob.PlannerStatus(ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE)
        _LOG.info(
            "%s: solving on %d regions (%d goal configurations)",
            self.NAME,
            len(self.library.regions),
            len(goals),
        )

        def stop() -> bool:
            return bool(ptc())

        best: ReferenceResult | None = None
        for qg in goals:
            if best is not None and stop():
                break
            r = self._query(qs, qg, stop)
            self.results.append(r)
            if best is None or (r.solved and (not best.solved or r.cost < best.cost)):
                best = r
        self.last_result = best
        _LOG.info(
            "%s: %s, claimed cost %.6g, %d SOCPs, %.3f s (%.3f s in Clarabel)",
            self.NAME,
            best.status.value,
            best.cost,
            best.socps,
            best.solve_time,
            best.solver_time,
        )
        if not best.solved:
            _LOG.warning("%s: no solution (%s)", self.NAME, best.reason)
            return ob.PlannerStatus(getattr(ob.PlannerStatus, _STATUS[best.status]))
        pdef.addSolutionPath(path_from_waypoints(self._si, best.waypoints), False, 0.0, self.getName())
        return ob.PlannerStatus(True, False)

    # -- reporting ------------------------------------------------------------------------------

    def run_properties(self) -> dict[str, str]:
        """Parameters and the last solve's facts as ``"name TYPE" -> str`` (benchmark columns)."""
        out = param_properties(self.params)
        if self.last_result is not None:
            out.update(result_properties(self.last_result))
        return out

    def getPlannerData(self, data: Any) -> None:
        """Write parameters and the last solve's facts into ``data.properties``.

        No graph is exported: the planners keep none beyond the returned path.
        """
        ob.Planner.getPlannerData(self, data)
        for k, v in self.run_properties().items():
            data.properties[k] = v


class GCSStar(_ReferencePlanner):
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

    def _query(self, q_s: np.ndarray, q_g: np.ndarray, should_stop: Any) -> ReferenceResult:
        p = self.params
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
            solver=self._solver,
            samples=self._samples,
        )


class GCSRelaxation(_ReferencePlanner):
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

    def _query(self, q_s: np.ndarray, q_g: np.ndarray, should_stop: Any) -> ReferenceResult:
        return gcs_relaxation(
            self.library, q_s, q_g, self.params, should_stop=should_stop, solver=self._solver
        )


class DrakeGCS(_ReferencePlanner):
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

    def __init__(
        self, si: Any, library: Any, scene: Any = None, params: DrakeGCSParams | None = None
    ) -> None:
        super().__init__(si, library, scene, params)
        if self.params.mode == "full":  # its own planner in benchmark logs and Planner Arena
            self.setName(f"{self.NAME}-full")

    def _prepare(self) -> None:
        """Check that pydrake is importable (the queries build their programs themselves)."""
        if not drake_available():
            raise RuntimeError(f"{self.NAME}: {DRAKE_MISSING}")

    def run_properties(self) -> dict[str, str]:
        """As for the other references, plus ``drake mode STRING`` even before a solve."""
        out = super().run_properties()
        out.setdefault("drake mode STRING", self.params.mode)
        return out

    def _query(self, q_s: np.ndarray, q_g: np.ndarray, should_stop: Any) -> ReferenceResult:
        return drake_gcs(self.library, q_s, q_g, self.params, should_stop=should_stop)
