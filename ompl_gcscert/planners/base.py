"""The one OMPL planner base of the package: what ``CertifiedGCS`` and the references share.

:class:`PlannerBase` is an ``ob.Planner`` that plans on a region library.  It writes once what
every planner of the package does the same way:

* the parameter dataclass type check (``PARAMS``) at construction;
* the input checks at ``setup`` (:func:`~ompl_gcscert.planners.checks.check_planner_inputs`: the
  state space's, the scene's and the library's dimensions, and the library's geometry hash
  against the scene's);
* the crash wrapper: ``solve`` turns every Python exception into ``PlannerStatus.CRASH`` after
  logging it (OMPL's Benchmark only catches ``std::runtime_error``);
* reading the start and the goal (``GoalState`` or ``GoalStates``; any other goal type is
  ``UNRECOGNIZED_GOAL_TYPE``), one query per goal configuration, the best solved one kept;
* one log line when a solve starts and one when it ends;
* the results: :attr:`last_result` (the last solve's result object) and :attr:`results` (every
  query's, in order), their facts in :meth:`run_properties` and in ``getPlannerData``'s
  ``data.properties`` (the benchmark log's columns).

A subclass sets ``NAME`` and ``PARAMS`` and implements what differs:
:meth:`prepare` (what survives across queries), :meth:`solve_query` (one query),
:meth:`outcome` (the OMPL status and path of a result) and, optionally, :meth:`summary`,
:meth:`planner_properties` and :attr:`anytime`.  Result objects provide ``cost`` (float),
``reason`` (str), ``status`` (an enum) and ``as_properties()``.
"""

from __future__ import annotations

import logging
import traceback
from typing import Any

import numpy as np

from ..ompl import ob
from .checks import check_planner_inputs
from .ompl_io import goal_states, path_from_waypoints, read_state, space_bounds
from .properties import param_properties

__all__ = ["PlannerBase"]

log = logging.getLogger("ompl_gcscert")


class PlannerBase(ob.Planner):
    """An OMPL planner on a region library (see the module docstring for what it does).

    Parameters
    ----------
    si : ob.SpaceInformation
        A real-vector space of the library's (and the scene's) dimension.
    library : RegionLibrary
        The regions (checked against space and scene at ``setup``).
    scene : Scene, optional
        The collision scene; planners that trust the regions only use it for the checks.
    params : PARAMS, optional
        Settings; ``PARAMS()`` (the planner's defaults) when None.  Raises ``TypeError`` for an
        object of another type.
    """

    #: The planner's name in OMPL (and in benchmark logs and Planner Arena).
    NAME = ""
    #: The parameter dataclass of the planner.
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
        self.last_result: Any = None
        self.results: list[Any] = []
        self._prepared = False

    # -- what subclasses implement --------------------------------------------------------------

    def prepare(self) -> None:
        """Build what the queries reuse (called by ``setup`` after the input checks; must be
        idempotent: it runs again after :meth:`clear`)."""

    def solve_query(self, q_start: np.ndarray, q_goal: np.ndarray, should_stop: Any) -> Any:
        """Answer one query ``q_start → q_goal`` (rad / m); ``should_stop()`` is the ptc."""
        raise NotImplementedError

    def outcome(self, result: Any) -> tuple[str, np.ndarray | None]:
        """The ``ob.PlannerStatus`` name of ``result`` and its path ((n, dim) waypoints), or the
        name of the failure and None when it delivers no path."""
        raise NotImplementedError

    def summary(self, result: Any) -> str:
        """The end-of-solve log line's text for ``result``."""
        return f"{result.status.value}, cost {result.cost:.6g} ({result.reason})"

    def planner_properties(self) -> dict[str, str]:
        """Facts of the planner itself (beyond parameters and the last result) for the log."""
        return {}

    @property
    def anytime(self) -> list[tuple[float, float]]:
        """(seconds since the query began, best cost) pairs of the last solve (none here)."""
        return []

    def solution_added(self, path: np.ndarray) -> bool:
        """Whether ``path`` is already in the problem definition (an anytime planner adds every
        improvement as it finds it); the end of ``solve`` adds the best path otherwise."""
        return False

    # -- lifecycle ------------------------------------------------------------------------------

    def setup(self) -> None:
        """Check space, library and scene against each other; :meth:`prepare` the planner.

        Raises ``ValueError`` for a library of another dimension or scene (one-line message).
        """
        ob.Planner.setup(self)
        self._check_and_prepare()

    def _check_and_prepare(self) -> None:
        check_planner_inputs(self.NAME, self.library, self.scene, int(self._si.getStateDimension()))
        self.prepare()
        self._prepared = True

    def clear(self) -> None:
        """Forget the results; the next solve prepares again (what :meth:`prepare` keeps stays)."""
        ob.Planner.clear(self)
        self.last_result = None
        self.results = []
        self._prepared = False

    def clearQuery(self) -> None:
        """Forget the query and its result; what :meth:`prepare` built is kept."""
        ob.Planner.clearQuery(self)
        self.last_result = None

    # -- solve ----------------------------------------------------------------------------------

    def solve(self, ptc: Any) -> Any:
        """Solve the problem definition's query; every exception becomes ``CRASH``."""
        try:
            return self._solve(ptc)
        except Exception:  # noqa: BLE001 - OMPL only catches std::runtime_error
            log.error("%s crashed:\n%s", self.NAME, traceback.format_exc())
            return ob.PlannerStatus(ob.PlannerStatus.CRASH)

    def _solve(self, ptc: Any) -> Any:
        self.checkValidity()
        if not self._prepared:
            if self.isSetup():  # OMPL's own setup ran (SimpleSetup, Benchmark); clear() since
                self._check_and_prepare()
            else:
                self.setup()
        dim = int(self._si.getStateDimension())
        pdef = self.getProblemDefinition()
        s0 = self.getPlannerInputStates().nextStart()
        if s0 is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        qs = read_state(s0, dim)
        goals = goal_states(pdef.getGoal(), dim)
        if goals is None:
            log.error("%s needs a GoalState or GoalStates goal", self.NAME)
            return ob.PlannerStatus(ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE)
        lo, hi = space_bounds(self._si)
        inside = lambda q: bool(np.all(np.isfinite(q)) and np.all(q >= lo) and np.all(q <= hi))  # noqa: E731
        if not inside(qs):
            log.error("%s: the start lies outside the state space's bounds", self.NAME)
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        goals = [q for q in goals if inside(q)]
        if not goals:
            log.error("%s: every goal configuration lies outside the state space's bounds", self.NAME)
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_GOAL)
        log.info(
            "%s: solving on %d regions (%d goal configurations)",
            self.NAME,
            len(self.library.regions),
            len(goals),
        )

        def stop() -> bool:
            return bool(ptc())

        best, best_path = None, None
        for qg in goals:
            if best is not None and stop():
                break
            r = self.solve_query(qs, qg, stop)
            self.results.append(r)
            path = self.outcome(r)[1]
            if best is None or (path is not None and (best_path is None or r.cost < best.cost)):
                best, best_path = r, path
        self.last_result = best
        status, path = self.outcome(best)
        log.info("%s: %s", self.NAME, self.summary(best))
        if path is None:
            log.warning("%s: no solution (%s)", self.NAME, best.reason)
            return ob.PlannerStatus(getattr(ob.PlannerStatus, status))
        if not self.solution_added(path):
            pdef.addSolutionPath(path_from_waypoints(self._si, path), False, 0.0, self.getName())
        return ob.PlannerStatus(True, False)

    # -- reporting ------------------------------------------------------------------------------

    def run_properties(self) -> dict[str, str]:
        """Parameters, planner facts and the last solve's facts as ``"name TYPE" -> str``."""
        out = param_properties(self.params)
        out.update(self.planner_properties())
        if self.last_result is not None:
            out.update(self.last_result.as_properties())
        return out

    def getPlannerData(self, data: Any) -> None:
        """Write :meth:`run_properties` into ``data.properties`` (Benchmark copies them)."""
        ob.Planner.getPlannerData(self, data)
        for k, v in self.run_properties().items():
            data.properties[k] = v
