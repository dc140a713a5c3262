"""The one OMPL planner base of the package: what ``CertifiedGCS`` and the references share.

:class:`PlannerBase` is an ``ob.Planner`` that plans on a region library.  It writes once what
every planner of the package does the same way:

* the parameter dataclass type check (``PARAMS``) at construction, and the OMPL parameters
  derived from it: every field of ``PARAMS`` is a parameter of the planner's own ``ParamSet``
  (:class:`PlannerParam`; ``planner.params().setParam("rounds", "2")``, ``getParams``,
  ``getParamNames``, the Benchmark log's "common properties" and Planner Arena's
  ``plannerConfigs``) with the range suggestion of ``PARAMS.RANGES``; text is read by the one
  parser (:mod:`ompl_gcscert.options`). The settings themselves are :attr:`config` (a frozen
  ``PARAMS``): ``setParam`` replaces it, and what depends on it is prepared again;
* the seed of each run (:attr:`run_seed`): the pinned ``PARAMS`` seed field (``SEED_FIELD``), or,
  when it is ``None`` (the default), a draw from OMPL's RNG (``ou.RNG``) at the first solve after
  construction or ``clear()``, so ``ou.RNG.setSeed`` makes benchmarks reproducible and
  ``runCount > 1`` measures the variance; :attr:`run_config` is :attr:`config` with it;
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
  ``data.properties`` (the benchmark log's columns);
* ``getPlannerData``: the planner's graph (:meth:`export_graph`) and the delivered path as
  vertices with fresh states (tags :class:`VertexTag`), the data decoupled from the planner.

A subclass sets ``NAME`` and ``PARAMS`` and implements what differs:
:meth:`prepare` (what survives across queries), :meth:`solve_query` (one query),
:meth:`outcome` (the OMPL status and path of a result) and, optionally, :meth:`reseed`,
:meth:`config_changed`, :meth:`summary`, :meth:`planner_properties`, :meth:`export_graph` and
:attr:`anytime`.  Result objects provide ``cost`` (float),
``reason`` (str), ``status`` (an enum) and ``as_properties()``.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import traceback
import weakref
from typing import Any

import numpy as np

from ..ompl import ob, ou, param_set
from ..options import field_kinds, settings_from_strings
from .checks import check_planner_inputs
from .ompl_io import PlannerDataWriter, goal_states, path_from_waypoints, read_state, space_bounds
from .properties import library_properties, param_properties, param_text

__all__ = ["PlannerBase", "PlannerParam", "VertexTag", "ompl_params"]

log = logging.getLogger("ompl_gcscert")

#: Largest seed drawn from OMPL's RNG (seeds are 1 .. this).
MAX_SEED = 2**31 - 1


class VertexTag(enum.IntEnum):
    """Tags of the vertices our planners write into ``ob.PlannerData``."""

    NODE = 1  #: a roadmap node (CertifiedGCS: an accepted interface sample)
    VIA = 2  #: a via point of a repaired, certified roadmap edge
    SOLUTION = 3  #: a waypoint of the delivered path (start and goal vertices marked)


def ompl_params(cls: type) -> list[tuple[str, type, bool, str]]:
    """``(name, base type, optional, range suggestion)`` of every field of parameter dataclass
    ``cls``: the OMPL parameters of its planner.

    Ranges follow OMPL's convention (``GenericParam::setRangeSuggestion``): ``"0,1"`` for
    booleans, ``"a,b,c"`` for a choice, ``"first:step:last"`` for numbers; they come from
    ``cls.RANGES`` (booleans need none). Raises ``ValueError`` for a field without one.
    """
    ranges = getattr(cls, "RANGES", {})
    out = []
    for name, (kind, optional) in field_kinds(cls).items():
        rng = "0,1" if kind is bool else ranges.get(name)
        if rng is None:
            raise ValueError(f"{cls.__name__}.RANGES has no range for {name!r}")
        out.append((name, kind, optional, rng))
    return out


class PlannerParam(ob.GenericParam):
    """One field of a planner's :attr:`~PlannerBase.config` as an OMPL parameter.

    ``setValue(text)`` reads ``text`` with the package's one parser, replaces the planner's config
    by a copy with the new value (the dataclass checks it) and returns False, with OMPL's
    warning, for text that does not read or a value the dataclass refuses. ``getValue()`` is the
    field's text (:func:`~ompl_gcscert.planners.properties.param_text`: ``auto`` for None).
    The planner is held weakly (the C++ ``ParamSet`` keeps this object alive).
    """

    def __init__(self, planner: PlannerBase, name: str, range_suggestion: str) -> None:
        super().__init__(name)
        self._planner = weakref.ref(planner)
        self.setRangeSuggestion(range_suggestion)

    def setValue(self, value: str) -> bool:
        planner, name = self._planner(), self.getName()
        if planner is None:
            return False
        cls = type(planner.config)
        try:
            new = settings_from_strings(cls, {name: value}, "parameter")
            planner.config = dataclasses.replace(planner.config, **new)
        except (ValueError, TypeError) as exc:
            why = str(exc).removeprefix(f"parameter {name}: ")
            log.warning("Invalid value format specified for parameter '%s': %s", name, why)
            return False
        log.debug("The value of parameter '%s' is now: '%s'", name, self.getValue())
        return True

    def getValue(self) -> str:
        planner = self._planner()
        return "" if planner is None else param_text(getattr(planner.config, self.getName()))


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
        Settings, kept as :attr:`config`; ``PARAMS()`` (the planner's defaults) when None.
        Raises ``TypeError`` for an object of another type.

    Attributes
    ----------
    config : PARAMS
        The settings (frozen). Assigning another ``PARAMS`` (or ``params().setParam``) changes
        them; the next solve prepares again what depends on them. (Not ``params``: that is
        OMPL's ``params()``, the ``ParamSet``; nor ``settings``: OMPL's ``settings()`` text.)
    run_seed : int or None
        The seed of the current run (None until the first solve or setup after ``clear()``).
    """

    #: The planner's name in OMPL (and in benchmark logs and Planner Arena).
    NAME = ""
    #: The parameter dataclass of the planner.
    PARAMS: type = object
    #: The field of ``PARAMS`` that seeds a run (None: OMPL's RNG draws one per run).
    SEED_FIELD = "seed"

    def __init__(self, si: Any, library: Any, scene: Any = None, params: Any = None) -> None:
        super().__init__(si, self.NAME)
        self._si = si
        self.library = library
        self.scene = scene
        config = params if params is not None else self.PARAMS()
        if not isinstance(config, self.PARAMS):
            raise TypeError(
                f"{self.NAME} takes {self.PARAMS.__name__}, got {type(config).__name__}"
            )
        self._config = config
        self.last_result: Any = None
        self.results: list[Any] = []
        self._prepared = False
        self.run_seed: int | None = None
        self._run_started = False
        self._rng: Any = None  # ou.RNG, made at the first draw (after the user's ou.RNG.setSeed)
        self._ompl_params = self._declare_params()

    def _declare_params(self) -> list[PlannerParam]:
        """Add one :class:`PlannerParam` per field of ``PARAMS`` to the planner's ParamSet."""
        try:
            own = param_set(self)
        except RuntimeError as exc:
            log.warning("%s: parameters not declared to OMPL: %s", self.NAME, exc)
            return []
        out = []
        for name, _kind, _optional, rng in ompl_params(self.PARAMS):
            p = PlannerParam(self, name, rng)
            own.add(p)
            out.append(p)
        return out

    # -- settings and seeds ---------------------------------------------------------------------

    @property
    def config(self) -> Any:
        """The planner's settings (a frozen ``PARAMS``)."""
        return self._config

    @config.setter
    def config(self, value: Any) -> None:
        if not isinstance(value, self.PARAMS):
            raise TypeError(f"{self.NAME} takes {self.PARAMS.__name__}, got {type(value).__name__}")
        old, self._config = self._config, value
        changed = {
            f.name
            for f in dataclasses.fields(value)
            if getattr(old, f.name) != getattr(value, f.name)
        }
        if not changed:
            return
        if self.SEED_FIELD in changed:
            self.run_seed = None  # the next solve fixes the new one
        if changed - {self.SEED_FIELD}:
            self._prepared = False
            self.config_changed(old, changed)

    @property
    def run_config(self) -> Any:
        """:attr:`config` with the seed of the current run (what a query runs with)."""
        if self.run_seed is None or not hasattr(self._config, self.SEED_FIELD):
            return self._config
        return dataclasses.replace(self._config, **{self.SEED_FIELD: self.run_seed})

    def _start_run(self) -> None:
        """Fix the run's seed (pinned, or drawn from OMPL's RNG) unless fixed; :meth:`reseed`."""
        if self.run_seed is not None:
            return
        pinned = getattr(self._config, self.SEED_FIELD, 0)
        if pinned is None:
            if self._rng is None:
                self._rng = ou.RNG()
            pinned = self._rng.uniformInt(1, MAX_SEED)
        self.run_seed = int(pinned)
        self.reseed(self.run_seed)

    # -- what subclasses implement --------------------------------------------------------------

    def prepare(self) -> None:
        """Build what the queries reuse (called by ``setup`` after the input checks, with
        :attr:`run_seed` fixed; must be idempotent: it runs again after :meth:`clear`)."""

    def reseed(self, seed: int) -> None:
        """A new run with ``seed`` begins: make the random streams of what :meth:`prepare` built
        follow it (cheaply where the prepared part does not depend on the seed)."""

    def config_changed(self, old: Any, changed: set[str]) -> None:
        """:attr:`config` changed from ``old`` in the fields ``changed`` (not only the seed):
        forget what depends on them (:meth:`prepare` runs again before the next solve)."""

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

    def export_graph(self, writer: PlannerDataWriter) -> None:
        """Write the planner's graph (beyond the delivered path) into ``getPlannerData``'s data
        (none here)."""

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
        self._start_run()
        self.prepare()
        self._prepared = True

    def clear(self) -> None:
        """Forget the results; the next solve prepares again (what :meth:`prepare` keeps stays)
        and, if a solve ran since the seed was fixed, starts a new run with a new seed."""
        ob.Planner.clear(self)
        self.last_result = None
        self.results = []
        self._prepared = False
        if self._run_started:
            self.run_seed = None
            self._run_started = False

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
        self._start_run()
        self._run_started = True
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
        """Parameters, the run's seed, the library's provenance, planner facts and the last
        solve's facts as ``"name TYPE" -> str``."""
        out = param_properties(self._config)
        if self.run_seed is not None:
            out["seed INTEGER"] = str(self.run_seed)
        out.update(library_properties(self.library, self.scene))
        out.update(self.planner_properties())
        if self.last_result is not None:
            out.update(self.last_result.as_properties())
        return out

    def getPlannerData(self, data: Any) -> None:
        """Write :meth:`run_properties` into ``data.properties`` (Benchmark copies them), the
        planner's graph (:meth:`export_graph`) and the delivered path: its waypoints are
        ``VertexTag.SOLUTION`` vertices joined start to goal (weights: segment lengths), the
        first marked as start, the last as goal. The states are the data's own (decoupled)."""
        ob.Planner.getPlannerData(self, data)
        for k, v in self.run_properties().items():
            data.properties[k] = v
        writer = PlannerDataWriter(data, self._si)
        try:
            self.export_graph(writer)
            if self.last_result is not None:
                path = self.outcome(self.last_result)[1]
                if path is not None:
                    writer.path(path, int(VertexTag.SOLUTION))
        finally:
            writer.close()
