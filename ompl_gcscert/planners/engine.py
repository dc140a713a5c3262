"""The certified interface-sampling planner's query (Algorithm 1 of the paper), free of OMPL.

One :class:`CertifiedEngine` per (library, scene, parameters). Its
:class:`~ompl_gcscert.planners.roadmap.InterfaceRoadmap` (interface samples and their validity,
the roadmap nodes, certified edges with their repairs, blacklisted edges) persists across queries
(none of it depends on the query), so later queries skip certificates already proven.

A query (:meth:`CertifiedEngine.solve`) runs rounds: sample the alive interfaces (budget
``m0 · 2^r``), search the roadmap (A*, nodes joined when they share a region), certify the one
candidate with the clearance certificate, repair dirty segments by in-region via points or
blacklist the edge and search again, let only certified costs prune interfaces (the informed
ellipse). Every certified path a round finds in a new corridor is post-processed at once
(:meth:`CertifiedEngine.solve`): the corridor polish (SOCP, certified again), certified shortcuts,
the certified local optimiser of :mod:`~ompl_gcscert.planners.shortening` and any improvers the
caller adds. Each step that beats the incumbent replaces it at once (and is reported through
``on_incumbent``), so the answer at any moment is the best certified path found by then and a
time limit never throws finished post-processing away.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..certify.certificate import SegmentCertificate, certify_segment
from ..geometry.convex import corridor_polish, informed_bound
from ..regions.library import RegionLibrary
from ..scene.rates import ConfigurationMemo
from .checks import check_planner_inputs
from .params import PlannerParams, SolveReport, SolveStatus
from .roadmap import GOAL, START, EdgeRecord, InterfaceRoadmap
from .shortening import PathShortener

#: ``on_incumbent(path, cost)``: a new certified incumbent (waypoints (n, dim), length rad / m).
IncumbentCallback = Callable[[np.ndarray, float], None]
#: ``improver(path, ptc) -> path or None``: a certified local optimiser the caller adds (its output
#: is checked again: every segment certified, or a piece of a segment the query certified).
Improver = Callable[[np.ndarray, Callable[[], bool]], "np.ndarray | None"]
#: Floor of the corner cuts' ``t`` (share of the path length) while corridors are processed;
#: the incumbent's refinement after the rounds halves it down to ``FINE_CUT``.
COARSE_CUT, FINE_CUT = 2e-3, 2.5e-4
#: The post-processing steps, in the order they run, as named in ``SolveReport.gains``.
STEPS = ("rounds", "polish", "shortcut", "cut_corners", "improvers", "repolish", "direct")

log = logging.getLogger("ompl_gcscert")

#: Samples per region of the up-front screen of a stale library (``stale_regions="drop"``).
STALE_SCREEN_SAMPLES = 256
#: Segment endpoints whose queries the engine keeps (about 8 KB each on bimanual_shelf).
ENGINE_MEMO = 4096
#: The prescreen's boolean checks per segment at most (:meth:`CertifiedEngine.prescreen`).
# Its rejections come early in bisection order (on bimanual_shelf's first answers, 97 % within
# the first 15 checks), while a free segment spends every check and its certificate follows
# anyway: 63 checks cost ~15 % of the first answer's time for nothing.
PRESCREEN_CHECKS = 15
#: The direct route (:meth:`CertifiedEngine._direct`): via points tried per radius (rad / m)
#: around a failure, and how deep the via points of via points go.
DIRECT_RADII, DIRECT_TRIALS, DIRECT_DEPTH = (0.05, 0.1, 0.2, 0.4, 0.8), 8, 3


@dataclass
class _QueryStats:
    queries0: int = 0
    repairs: int = 0
    blacklisted: int = 0
    searches: int = 0
    cached_hits: int = 0
    anytime: list[tuple[float, float]] = field(default_factory=list)
    queries_to_first: int = -1  # clearance queries until the first certified path


@dataclass
class _Query:
    """One query's endpoints (rad / m), clock, termination condition, counters and incumbents."""

    qs: np.ndarray
    qg: np.ndarray
    lb: float
    t0: float
    ptc: Callable[[], bool]
    stats: _QueryStats
    on_incumbent: IncumbentCallback | None = None
    best_cost: float = math.inf  # the incumbent: the best certified path so far, post-processed
    best_path: np.ndarray | None = None
    best_seq: Any = ()
    raw_best: float = math.inf  # best certified roadmap path (drives the search and the pruning)
    t_first: float = math.inf
    pol_cost: float = math.inf
    # certified paths by region sequence (corridor): (cost, waypoints, edge regions)
    corridors: dict[tuple, tuple[float, np.ndarray, list]] = field(default_factory=dict)
    polished_keys: set[tuple] = field(default_factory=set)  # corridors post-processed
    blocked_query: set[tuple[int, int]] = field(default_factory=set)  # failed endpoint edges
    gains: dict[str, float] = field(default_factory=lambda: dict.fromkeys(STEPS, 0.0))
    refiner: PathShortener | None = None  # the fine corner cuts of the incumbent (_refine)
    refined: np.ndarray | None = None  # the incumbent they refine


class CertifiedEngine:
    """The per-query algorithm of the certified planner, on a roadmap kept across queries.

    Parameters
    ----------
    library : RegionLibrary
        The regions (its dimension and recorded geometry hash must match ``scene``).
    scene : Scene
        The collision oracle of every certificate.
    params : PlannerParams, optional
        Settings (defaults: the paper's benchmark configuration).
    improvers : sequence of (name, callable), optional
        Beyond the paper: certified local optimisers run on every post-processed path after the
        engine's own (``improver(path, ptc) -> path or None``); the engine checks their output
        again (:meth:`accept_improved`). ``CertifiedGCS`` adds OMPL's ``PathSimplifier`` here
        when ``params.ompl_simplifier`` is on.

    Attributes
    ----------
    roadmap : InterfaceRoadmap
        Interface samples, node and edge tables and round graphs (kept across queries).
    L : float
        Lipschitz constant of clearance used by the certificates (m per rad).
    """

    def __init__(
        self,
        library: RegionLibrary,
        scene: Any,
        params: PlannerParams | None = None,
        improvers: list[tuple[str, Improver]] | None = None,
    ) -> None:
        check_planner_inputs("CertifiedGCS", library, scene)
        self.scene = scene
        self.params = params or PlannerParams()
        if self.params.seed is None:  # the OMPL planner draws one per run; alone: 0
            self.params = replace(self.params, seed=0)
        #: Regions of a stale library dropped up front (``stale_regions="drop"``), by index.
        self.dropped_regions: tuple[int, ...] = ()
        if self.params.stale_regions == "drop":
            library = self._drop_invaded(library)
        self.library = library
        self.improvers = list(improvers or [])
        self._recorded: list[tuple[np.ndarray, np.ndarray]] | None = None  # see accept_improved
        self.L = self.params.L or scene.lipschitz
        self.roadmap = InterfaceRoadmap(library, scene, self.params)
        self._if_box = self._interface_boxes()
        self._ell: dict[int, float] = {}
        self._ell_query: tuple[bytes, bytes] | None = None
        self._ptc: Callable[[], bool] | None = None
        #: What the certificates' queries learnt at segment endpoints (roadmap nodes, via
        #: points, waypoints), for the other segments that start or end there.
        self._memo = ConfigurationMemo(ENGINE_MEMO)

    # -- setup ----------------------------------------------------------------------------------

    def _drop_invaded(self, library: RegionLibrary) -> RegionLibrary:
        """A stale library without the regions the scene's change invades (found by
        :func:`~ompl_gcscert.regions.refine.screen_regions` with ``STALE_SCREEN_SAMPLES`` samples
        per region against the change only; the library as it is when it is not stale, when the
        scene it was built for is not an ancestor of this one, or when every region is invaded)."""
        from ..regions.refine import screen_regions

        recorded = library.meta.get("scene_hash")
        if recorded is None or recorded == self.scene.geometry_hash:
            return library
        before = self.scene.ancestor(recorded)
        if before is None:
            log.warning("CertifiedGCS: stale_regions=drop needs the scene the library was built for "
                        "among the ancestors of the scene; keeping every region")
            return library
        screens = screen_regions(library, self.scene, before, samples=STALE_SCREEN_SAMPLES, seed=self.params.seed)
        bad = {i for i, scr in screens.items() if scr.invaded}
        if not bad or len(bad) == len(library.regions):
            return library
        self.dropped_regions = tuple(sorted(bad))
        log.info("CertifiedGCS: %d of %d regions invaded by the change are dropped", len(bad), len(library.regions))
        return library.subset([i for i in range(len(library.regions)) if i not in bad])

    def _interface_boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """Outer boxes of the interfaces: intersections of the two regions' boxes (cheap, sound)."""
        lib = self.library
        boxes = lib.region_boxes()
        lo = np.array([np.maximum(boxes[0][F.u], boxes[0][F.v]) for F in lib.interfaces]).reshape(
            -1, lib.dim
        )
        hi = np.array([np.minimum(boxes[1][F.u], boxes[1][F.v]) for F in lib.interfaces]).reshape(
            -1, lib.dim
        )
        return lo, hi

    def prepare(self) -> None:
        """Setup-time work (:meth:`InterfaceRoadmap.prepare`): round-one samples of every
        interface, their validity checks, and round one's roadmap core, which no query changes.
        :meth:`restart` goes back to it."""
        self.roadmap.prepare()

    def restart(self, seed: int | None = None) -> None:
        """Forget every query's work (:meth:`InterfaceRoadmap.restart`: later rounds' samples, edge
        verdicts; the informed bounds) and keep what :meth:`prepare` built; with ``seed``, the
        random choices from now on (samples, repairs, polish) follow it.

        Raises ``ValueError`` for a new seed when round one's samples depend on it.
        """
        self.roadmap.restart(seed)
        self.params = self.roadmap.params
        self._memo.clear()  # every run pays for its own queries
        self._ell, self._ell_query = {}, None

    def round_nodes(
        self, alive: np.ndarray, budget: int, qs: np.ndarray, qg: np.ndarray, cap: float = math.inf
    ) -> tuple[np.ndarray, np.ndarray, list[tuple[int, ...]]]:
        """The roadmap nodes a round of the query ``qs → qg`` searches: ids, configurations and
        regions (:meth:`InterfaceRoadmap.round_nodes`; ``cap``: the informed ellipse's, rad / m)."""
        return self.roadmap.round_nodes(alive, budget, qs, qg, cap)

    # -- certificates --------------------------------------------------------------------------

    def certify(self, a: np.ndarray, b: np.ndarray, *, screened: bool = False) -> SegmentCertificate:
        """The planner's check of the segment ``a → b`` (rad / m): the prescreen (when
        ``params.prescreen > 0`` and the caller has not run it: ``screened``), which can only
        reject, then the clearance certificate."""
        p = self.params
        if p.prescreen > 0 and not screened:
            hit = self.prescreen(a, b, p.prescreen)
            if hit is not None:
                t, q = hit
                return SegmentCertificate(
                    False,
                    0,
                    math.nan,
                    t,
                    q,
                    math.nan,
                    float(np.linalg.norm(b - a)),
                    p.certificate,
                    "collision",
                    0.0,
                    math.nan,
                )
        cert = certify_segment(
            self.scene,
            a,
            b,
            L=self.L,
            phi_min=p.phi_min,
            mode=p.certificate,
            lookahead=p.lookahead,
            padding=p.padding,
            check=False,
            memo=self._memo,
        )
        if cert.certified and self._recorded is not None:
            self._recorded.append((np.array(a, dtype=float), np.array(b, dtype=float)))
        return cert

    def prescreen(
        self, a: np.ndarray, b: np.ndarray, step: float
    ) -> tuple[float, np.ndarray] | None:
        """First colliding point of boolean checks along ``a → b`` (bisection order), or None.

        At most ``PRESCREEN_CHECKS`` checks spaced ``step`` (rad / m) apart, or more widely on a
        long segment; returns ``(t, q)`` with ``q = a + t (b - a)`` in collision, or None when
        every check passes (which proves nothing)."""
        n = min(PRESCREEN_CHECKS + 1, int(np.linalg.norm(b - a) / step))  # n - 1 inner points
        if n < 2:
            return None
        for t in _bisection_order(n):
            q = a + t * (b - a)
            if not self.scene.is_valid(q, check=False):
                return t, q
        return None

    def _screen(self, a: np.ndarray, b: np.ndarray) -> bool:
        """False when the prescreen finds a collision on ``a → b`` (True: it found none, or it
        is off)."""
        ps = self.params.prescreen
        return ps <= 0 or self.prescreen(a, b, ps) is None

    def _repair(
        self,
        a: np.ndarray,
        b: np.ndarray,
        region: int,
        fail_q: np.ndarray,
        rng: np.random.Generator,
    ):
        """Via point z in ``region`` near the failure with both halves certified, or None."""
        p = self.params
        P = self.library.regions[region]
        # a point of the region to pull trials back toward: the segment's midpoint (both ends lie
        # in the region), which costs no LP, unlike its Chebyshev centre
        center = 0.5 * (np.asarray(a, dtype=float) + np.asarray(b, dtype=float))
        lo, hi = self.scene.bounds
        radius = max(p.repair_radius * float(np.linalg.norm(b - a)), 1e-3)
        per_round = [
            p.repair_trials // p.repair_rounds + (1 if r < p.repair_trials % p.repair_rounds else 0)
            for r in range(p.repair_rounds)
        ]
        for r, trials in enumerate(per_round):
            rad = radius * 2**r
            for _ in range(trials):
                u = rng.normal(size=self.scene.dim)
                z = fail_q + rad * u / np.linalg.norm(u)
                z = _pull_inside(P.A, P.b, center, z)
                z = np.clip(z, lo, hi)
                if not self.scene.is_valid(z, check=False):
                    continue
                if not (self._screen(a, z) and self._screen(z, b)):
                    continue  # both halves' boolean checks before either half's certificate
                if (
                    self.certify(a, z, screened=True).certified
                    and self.certify(z, b, screened=True).certified
                ):
                    return z
        return None

    def _known_edge(self, i: int, j: int) -> EdgeRecord | None:
        """The roadmap's record of edge ``(i, j)`` (None: never checked, or an endpoint edge)."""
        return self.roadmap.edges.get((min(i, j), max(i, j))) if i >= 0 and j >= 0 else None

    def _verify_edge(
        self,
        i: int,
        j: int,
        a: np.ndarray,
        b: np.ndarray,
        region: int,
        stats: _QueryStats,
        screened: bool = False,
    ):
        """Certified waypoints strictly between a and b ([] if straight), or None (blacklisted);
        ``screened``: the prescreen already passed ``a → b``."""
        key = (min(i, j), max(i, j))
        cacheable = i >= 0 and j >= 0
        known = self._known_edge(i, j)
        if known is not None:
            stats.cached_hits += 1
            if not known.certified:
                return None
            via = list(known.via)
            return via if i < j else via[::-1]
        cert = self.certify(a, b, screened=screened)
        via: list[np.ndarray] | None = []
        if not cert.certified:
            rng = np.random.default_rng([self.params.seed, 7919, i & 0xFFFFFFFF, j & 0xFFFFFFFF])
            z = None
            if cert.failure_q is not None and self.params.repair_trials > 0:
                z = self._repair(a, b, region, np.asarray(cert.failure_q), rng)
            if z is None:
                via = None
                stats.blacklisted += 1
            else:
                via = [z]
                stats.repairs += 1
        if cacheable:
            stored = () if via is None else tuple(via if i < j else via[::-1])
            cost = math.inf if via is None else _length([a, *via, b])
            self.roadmap.edges[key] = EdgeRecord(via is not None, stored, cost)
        return via

    # -- one query ------------------------------------------------------------------------------

    def solve(
        self,
        q_start: np.ndarray,
        q_goal: np.ndarray,
        *,
        ptc: Callable[[], bool] | None = None,
        lower_bound: float | None = None,
        on_incumbent: IncumbentCallback | None = None,
    ) -> SolveReport:
        """Plan ``q_start → q_goal`` (rad / m); never returns an uncertified path.

        ``ptc()`` True stops the query: its incumbent (the best certified path so far, with every
        post-processing step finished by then), or ``timeout``. ``on_incumbent(path, cost)`` is
        called with every new incumbent (each certified, each cheaper than the last).
        ``lower_bound`` (rad / m) replaces ``|q_goal − q_start|`` as the bound of ``gamma``.
        """
        t0 = time.perf_counter()
        ptc = ptc or (lambda: False)
        self._ptc = ptc
        scene, lib, p = self.scene, self.library, self.params
        stats = _QueryStats(queries0=scene.counters.clearance_queries)
        qs = scene.check_configuration(q_start)
        qg = scene.check_configuration(q_goal)
        lb = float(np.linalg.norm(qg - qs)) if lower_bound is None else float(lower_bound)
        q = _Query(qs, qg, lb, t0, ptc, stats, on_incumbent)

        if not scene.is_valid(qs, check=False):
            return self._report(
                q, SolveStatus.INVALID_START, "start configuration is in collision or out of bounds"
            )
        if not scene.is_valid(qg, check=False):
            return self._report(
                q, SolveStatus.INVALID_GOAL, "goal configuration is in collision or out of bounds"
            )
        log.info(
            "CertifiedGCS: query |q_g - q_s| = %.4f on %d regions, %d interfaces",
            lb,
            len(lib.regions),
            len(lib.interfaces),
        )

        if p.shortcut and self.certify(qs, qg).certified:  # nothing beats the straight segment
            self._offer(q, np.vstack([qs, qg]), (), "rounds")
            return self._report(
                q,
                SolveStatus.CERTIFIED,
                "certified (straight segment)",
                q.best_path,
                lb,
                lb,
                lb,
                q.t_first,
                0,
            )
        reg_s = tuple(int(r) for r in lib.regions_containing(qs))
        reg_g = tuple(int(r) for r in lib.regions_containing(qg))
        if np.array_equal(qs, qg):
            return self._report(
                q,
                SolveStatus.CERTIFIED,
                "start equals goal",
                np.vstack([qs, qg]),
                0.0,
                0.0,
                t_first=0.0,
            )

        alive = np.ones(len(lib.interfaces), dtype=bool)
        rounds_run = 0
        reason = "no path through the region graph"
        refine = p.shortcut and p.cut_corners and not p.stop_at_first
        for rnd in range(p.rounds):
            if ptc():
                reason = "time limit"
                break
            if refine and rnd > 0:  # refinement passes between the rounds, doubling as they do
                self._refine(q, 2 ** (rnd - 1))
                if ptc():
                    reason = "time limit"
                    break
            rounds_run = rnd + 1
            budget = p.m0 * 2**rnd
            if not self.roadmap.ensure_samples(alive, budget, ptc):
                reason = "time limit"
                break
            # roadmap of this round: endpoints + accepted samples of alive interfaces in the
            # ellipse of the best certified roadmap path (post-processed paths leave the regions:
            # their cost bounds no roadmap path)
            ids, X_nodes, regions = self.roadmap.round_nodes(alive, budget, qs, qg, q.raw_best)
            links = self._endpoint_links(qs, reg_s, X_nodes, regions, START, ids, stats)
            linkg = self._endpoint_links(qg, reg_g, X_nodes, regions, GOAL, ids, stats)
            if links is None or linkg is None:
                which = "start" if links is None else "goal"
                reason = (
                    f"{which} lies outside every region and no certified segment reaches the "
                    "roadmap"
                )
                if not (reg_s and reg_g):
                    break
            all_ids = np.concatenate([[START], ids, [GOAL]])
            X = np.vstack([qs, X_nodes, qg])
            regs = [reg_s or ("s",), *regions, reg_g or ("g",)]
            regs = self._attach_links(regs, links, linkg, len(all_ids))
            edges = self.roadmap.edges
            blocked = {k for k, e in edges.items() if not e.certified} | q.blocked_query
            shared = alive.all() and not math.isfinite(q.raw_best) and links == [] and linkg == []
            graph = self.roadmap.round_graph(
                X, regs, all_ids, (budget, self.roadmap.merges, ids.tobytes()) if shared else None
            )
            certified_path = self._certified_path(q, X, regs, all_ids, blocked, graph)
            if certified_path is not None:
                self._process(q, *certified_path)
                if p.stop_at_first:
                    break
            if rnd == 0 and refine:
                self._direct(q)
            if q.best_path is None:
                if ptc():
                    reason = "time limit"
                    break
                if (
                    not certified_path
                    and len(blocked) == 0
                    and rnd == 0
                    and not self._connected(reg_s, reg_g)
                ):
                    reason = "start and goal lie in different components of the region graph"
                    break
                continue
            if p.informed != "off":
                alive &= self.informed_alive(qs, qg, q.raw_best)

        if refine:
            self._refine(q)
        if q.best_path is None:
            status = SolveStatus.TIMEOUT if reason == "time limit" else SolveStatus.REFUSED
            if reason == "no path through the region graph":
                reason = self._refusal_reason(stats, reason)
            return self._report(q, status, reason, rounds=rounds_run)
        region_seq = [r for r in q.best_seq if isinstance(r, int)]
        return self._report(
            q,
            SolveStatus.CERTIFIED,
            "certified",
            q.best_path,
            q.best_cost,
            q.raw_best,
            q.pol_cost,
            q.t_first,
            rounds_run,
            _dedupe(region_seq),
        )

    def _certified_path(
        self,
        q: _Query,
        X: np.ndarray,
        regs: list,
        all_ids: np.ndarray,
        blocked: set[tuple[int, int]],
        graph: tuple[dict, dict, dict],
    ) -> tuple[np.ndarray, list] | None:
        """Search the round's roadmap and certify the candidate, edge by edge (repairing or
        blacklisting and searching again), until a path is certified or none is left: the
        certified waypoints and the region (or link) of each edge, or None."""
        stats = q.stats
        while not q.ptc():
            stats.searches += 1
            # before the first certified path: weighted A* (a first path sooner); capped: exact
            weight = self.params.first_weight if not math.isfinite(q.raw_best) else 1.0
            found = self.roadmap.search(
                X, regs, len(X) - 1, blocked, all_ids, q.raw_best, graph, weight
            )
            if found is None:
                return None
            nodes, edge_regions = found
            edges = [
                (e, int(all_ids[a_loc]), int(all_ids[b_loc]), a_loc, b_loc)
                for e, (a_loc, b_loc) in enumerate(itertools.pairwise(nodes))
            ]
            # every unchecked edge's boolean prescreen first, and the edges it rejects first: a
            # path that loses one of them to the blacklist spends no certificate on the others
            passed: set[int] = set()
            for e, i, j, a_loc, b_loc in edges:
                if self._is_link(edge_regions[e]) or self._known_edge(i, j) is not None:
                    continue
                if self.params.prescreen > 0 and self._screen(X[a_loc], X[b_loc]):
                    passed.add(e)
            order = sorted(edges, key=lambda t: t[0] in passed)  # stable: path order otherwise
            vias: dict[int, list] = {}
            ok = True
            for e, i, j, a_loc, b_loc in order:
                region = edge_regions[e]
                via = (
                    []
                    if self._is_link(region)
                    else self._verify_edge(
                        i, j, X[a_loc], X[b_loc], region, stats, screened=e in passed
                    )
                )
                if via is None:
                    blocked.add((min(i, j), max(i, j)))
                    if i < 0 or j < 0:
                        q.blocked_query.add((min(i, j), max(i, j)))
                    ok = False
                    break
                vias[e] = via
            if ok:
                W = [X[nodes[0]]]
                for e, _i, _j, _a, b_loc in edges:
                    W.extend(vias[e])
                    W.append(X[b_loc])
                return np.array(W), list(edge_regions)
        return None

    # -- the incumbent and its post-processing ---------------------------------------------------

    def _offer(self, q: _Query, W: np.ndarray, seq: Any, step: str) -> bool:
        """Make the certified path ``W`` the incumbent if it is cheaper (True then): recorded on the
        anytime curve, its gain booked to ``step``, reported through ``on_incumbent``."""
        cost = _length(W)
        if not cost < q.best_cost - 1e-12:
            return False
        if math.isfinite(q.best_cost):
            q.gains[step] += q.best_cost - cost
        q.best_cost, q.best_path, q.best_seq = cost, np.asarray(W, dtype=float), seq
        now = time.perf_counter() - q.t0
        if not math.isfinite(q.t_first):
            q.t_first = now
            q.stats.queries_to_first = self.scene.counters.clearance_queries - q.stats.queries0
        q.stats.anytime.append((now, cost))
        if q.on_incumbent is not None:
            q.on_incumbent(q.best_path, cost)
        return True

    def _process(self, q: _Query, W: np.ndarray, seq: list) -> None:
        """A round's certified roadmap path: the incumbent if cheaper, then, in a corridor not
        post-processed yet (at most ``polish_corridors`` per query), every post-processing step,
        each result offered as the incumbent as soon as it is certified."""
        p, ptc = self.params, q.ptc
        cost = _length(W)
        key = tuple(_dedupe([r for r in seq if isinstance(r, int)]))
        if key not in q.corridors or cost < q.corridors[key][0]:
            q.corridors[key] = (cost, W, seq)
        q.raw_best = min(q.raw_best, cost)
        self._offer(q, W, seq, "rounds")
        if key in q.polished_keys or len(q.polished_keys) >= p.polish_corridors:
            return
        if p.stop_at_first and q.polished_keys:
            return
        q.polished_keys.add(key)
        cur, cur_cost = W, cost
        if p.polish and not ptc():
            polished = self._polish(W, seq, q.stats)
            if polished is not None:
                q.pol_cost = min(q.pol_cost, polished[1])
                if polished[1] < cur_cost - 1e-12:
                    cur, cur_cost = polished
                    self._offer(q, cur, seq, "polish")
        if not p.shortcut:
            return
        self._shorten_and_repolish(q, cur, cur_cost, seq)

    def _shorten_and_repolish(self, q: _Query, W: np.ndarray, cost: float, seq: Any) -> None:
        """:meth:`_post_shorten` on the certified path ``W``, then the polish of the regions the
        result visits (``repolish``) and the same again on that."""
        cur, cur_cost = self._post_shorten(q, W, cost, seq)
        if self.params.repolish and not self.params.stop_at_first and not q.ptc():
            again = self._repolish(q, cur)
            if again is not None and again[1] < cur_cost - 1e-12:
                self._offer(q, again[0], again[2], "repolish")
                self._post_shorten(q, again[0], again[1], again[2])

    def _direct(self, q: _Query) -> None:
        """The direct route: a certified path near the straight segment ``q_s → q_g``, found by
        via points around where it fails (anywhere in the bounds: the certificate is the proof),
        recursively ``DIRECT_DEPTH`` deep, at most ``params.direct_route`` certificates; offered
        and post-processed like a round's path.

        Beyond the paper. The region graph leads to the corridors its regions cover; when the
        straight segment is nearly free, the shortest way around what blocks it may pass where
        no region reaches, and this finds it for a few dozen certificates (its budget is spent
        after the first round, so the first answer does not wait for it)."""
        p = self.params
        if p.direct_route <= 0 or q.ptc():
            return
        budget = p.direct_route
        rng = np.random.default_rng([p.seed, 15485863])
        lo, hi = self.scene.bounds

        def route(a: np.ndarray, b: np.ndarray, depth: int) -> list[np.ndarray] | None:
            nonlocal budget
            if budget <= 0 or q.ptc():
                return None
            budget -= 1
            cert = self.certify(a, b)
            if cert.certified:
                return [b]
            if depth == 0 or cert.failure_q is None:
                return None
            f = np.asarray(cert.failure_q, dtype=float)
            for r in DIRECT_RADII:
                for _ in range(DIRECT_TRIALS):
                    if budget <= 0:
                        return None
                    u = rng.normal(size=self.scene.dim)
                    z = np.clip(f + r * u / np.linalg.norm(u), lo, hi)
                    if not self.scene.is_valid(z, check=False):
                        continue
                    left = route(a, z, depth - 1)
                    right = route(z, b, depth - 1) if left is not None else None
                    if right is not None:
                        return left + right
            return None

        tail = route(q.qs, q.qg, DIRECT_DEPTH)
        if tail is None:
            return
        W = np.vstack([q.qs, *tail])
        self._offer(q, W, (), "direct")
        if not q.ptc():
            self._shorten_and_repolish(q, W, _length(W), ())

    def _post_shorten(
        self, q: _Query, W: np.ndarray, cost: float, seq: Any
    ) -> tuple[np.ndarray, float]:
        """Certified shortcuts, the corner cuts (``cut_corners``) and the caller's improvers on
        ``W``: the shortest certified result and its cost."""
        p, ptc = self.params, q.ptc
        # coarse here (every corridor gets its turn before the rounds go on); the incumbent is
        # refined with finer cuts once the rounds are done (:meth:`_refine`)
        shortener = PathShortener(self._check, first_cut=COARSE_CUT, min_cut=COARSE_CUT, tol=1e-3)
        if ptc():
            return W, cost
        short = shortener.shortcut(W, ptc)
        c = _length(short)
        if c < cost - 1e-12:
            W, cost = short, c
            self._offer(q, W, seq, "shortcut")
        if p.stop_at_first:  # the first path, polished and shortcut: nothing slower
            return W, cost
        if p.cut_corners and not ptc():
            state = {"W": W, "cost": cost}

            def better(path: np.ndarray, length: float) -> None:
                state["W"], state["cost"] = path, length
                self._offer(q, path, seq, "cut_corners")

            shortener.run(W, ptc, better)
            W, cost = state["W"], state["cost"]
        for _name, improve in self.improvers:
            if ptc():
                break
            out = self.accept_improved(W, improve, ptc)
            if out is not None and _length(out) < cost - 1e-12:
                W, cost = out, _length(out)
                self._offer(q, W, seq, "improvers")
        return W, cost

    def _refine(self, q: _Query, passes: int | None = None) -> None:
        """Finer corner cuts on the incumbent, at most ``passes`` passes of them (None: until they
        stop paying), going on where the last call stopped while the incumbent is the one it
        refined. The rounds and the refinement share the time: :meth:`solve` calls it before round
        ``r`` with ``2^(r-1)`` passes (as the rounds double) and without a limit once the rounds
        are done. Counted in passes, not seconds, so the same query always takes the same steps
        whatever the machine's load: an answer at a later time is never worse."""
        if q.ptc() or q.best_path is None:
            return
        if q.refiner is None or q.refined is not q.best_path:
            q.refiner = PathShortener(
                self._check, first_cut=COARSE_CUT / 2, min_cut=FINE_CUT, tol=1e-4
            )
            q.refiner.floor = COARSE_CUT / 2  # the coarse passes and long shortcuts are done
        if q.refiner.converged:
            return
        seq = q.best_seq

        def better(W: np.ndarray, c: float) -> None:
            if self._offer(q, W, seq, "cut_corners"):
                q.refined = q.best_path

        q.refined = q.best_path
        q.refiner.run(q.best_path, q.ptc, better, max_passes=passes)

    def _check(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The segment check of the post-processing: :meth:`certify` (prescreen, certificate)."""
        return self.certify(a, b).certified

    def accept_improved(
        self, W: np.ndarray, improve: Improver, ptc: Callable[[], bool]
    ) -> np.ndarray | None:
        """Run an outside improver on the certified path ``W`` and check what it returns: kept only
        when it joins the same endpoints and every segment is one of ``W``'s, was certified while
        it ran (through :meth:`certify`), or is certified now (a piece of a certified segment is
        certified again: see :mod:`~ompl_gcscert.planners.shortening`). None otherwise."""
        self._recorded = []
        try:
            out = improve(np.asarray(W, dtype=float), ptc)
        finally:
            known, self._recorded = self._recorded, None
        if out is None:
            return None
        out = np.asarray(out, dtype=float)
        if out.ndim != 2 or len(out) < 2 or not np.all(np.isfinite(out)):
            return None
        if not (np.array_equal(out[0], W[0]) and np.array_equal(out[-1], W[-1])):
            return None
        known.extend(zip(np.asarray(W[:-1], dtype=float), np.asarray(W[1:], dtype=float)))
        for a, b in itertools.pairwise(out):
            if not (_covered(a, b, known) or self.certify(a, b).certified):
                return None
        return out

    def _repolish(self, q: _Query, W: np.ndarray) -> tuple[np.ndarray, float, list] | None:
        """The corridor polish of the region sequence the certified path ``W`` visits (sampled
        every 0.05 rad / m along it; None when a stretch lies outside every region or the
        polish does not certify)."""
        seq = self.visited_regions(W)
        if seq is None or not seq:
            return None
        corridor = tuple(seq)
        if corridor in q.polished_keys:
            return None
        q.polished_keys.add(corridor)
        polished = self._polish(W, list(seq), q.stats, keep_raw=False)
        if polished is None:
            return None
        return polished[0], polished[1], list(seq)

    def visited_regions(self, W: np.ndarray, step: float = 0.05) -> list[int] | None:
        """A sequence of regions, consecutive ones intersecting, that contains the polyline ``W``
        sampled every ``step`` (rad / m), each region held as long as possible; None when a
        sample lies outside every region or no such sequence is found greedily."""
        lib = self.library
        pts = []
        for a, b in itertools.pairwise(np.asarray(W, dtype=float)):
            n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
            pts.extend(a + (k / n) * (b - a) for k in range(n))
        pts.append(np.asarray(W[-1], dtype=float))
        member = [{int(r) for r in lib.regions_containing(x)} for x in pts]
        if not member[0] or not all(member):
            return None
        seq: list[int] = []
        i = 0
        while i < len(pts):
            # the region of member[i] (neighbouring the last one) that holds the longest run
            cands = [r for r in member[i] if not seq or r == seq[-1] or r in lib.neighbors(seq[-1])]
            if not cands:
                return None
            runs = {}
            for r in cands:
                j = i
                while j < len(pts) and r in member[j]:
                    j += 1
                runs[r] = j
            r = max(cands, key=lambda c: (runs[c], -c))
            if not seq or seq[-1] != r:
                seq.append(r)
            if runs[r] == i:
                return None
            i = runs[r]
        return seq

    def _refusal_reason(self, stats: _QueryStats, reason: str) -> str:
        """Why no roadmap path was found: blacklisted edges, or samples the oracle rejected."""
        drawn = self.roadmap.samples_checked
        accepted = self.roadmap.samples_accepted
        if stats.blacklisted:
            return (
                f"every roadmap path failed certification ({stats.blacklisted} edges blacklisted)"
            )
        if drawn > accepted:
            return (
                "no roadmap path: no collision-free crossing joins start and goal "
                f"({drawn - accepted} of {drawn} interface samples rejected by the oracle)"
            )
        return reason

    def _report(
        self,
        q: _Query,
        status: SolveStatus,
        reason: str,
        path: np.ndarray | None = None,
        cost: float = math.inf,
        raw: float = math.inf,
        pol: float = math.inf,
        t_first: float = math.inf,
        rounds: int = 0,
        seq: Any = (),
    ) -> SolveReport:
        """The :class:`SolveReport` of query ``q`` (and its log line)."""
        lb, stats = q.lb, q.stats
        if path is not None:
            gamma = cost / lb - 1.0 if lb > 0 else 0.0
        else:
            gamma = math.inf
        rep = SolveReport(
            status,
            path,
            cost,
            raw,
            pol,
            lb,
            gamma,
            t_first,
            time.perf_counter() - q.t0,
            self.scene.counters.clearance_queries - stats.queries0,
            stats.repairs,
            sum(1 for e in self.roadmap.edges.values() if not e.certified),
            rounds,
            stats.searches,
            stats.cached_hits,
            reason,
            list(stats.anytime),
            tuple(seq),
            dict(q.gains),
            stats.queries_to_first,
        )
        log.info(
            "CertifiedGCS: %s (%s) cost %.4f in %.3f s", status.value, reason, cost, rep.solve_time
        )
        return rep

    # -- endpoints outside every region ---------------------------------------------------------

    @staticmethod
    def _is_link(region: Any) -> bool:
        return isinstance(region, str)

    def _endpoint_links(self, q, reg, X_nodes, regions, which, ids, stats):
        """Certified straight links from an endpoint outside every region to its nearest nodes."""
        if reg:
            return []
        if not len(X_nodes):
            return None
        d = np.linalg.norm(X_nodes - q, axis=1)
        links = []
        for n in np.argsort(d)[: self.params.connect_k]:
            if self.certify(q, X_nodes[n]).certified:
                links.append(int(n))
        return links or None

    @staticmethod
    def _attach_links(regs, links, linkg, n_total):
        """Give linked nodes the endpoint's pseudo-region so the search can use the links."""
        regs = list(regs)
        for links_, tag, end in ((links, "s", 0), (linkg, "g", n_total - 1)):
            if links_:
                for n in links_:
                    regs[n + 1] = tuple(regs[n + 1]) + (tag,)
                regs[end] = (tag,)
        return regs

    def _connected(self, reg_s, reg_g) -> bool:
        comp = self.library.components
        return bool(set(comp[list(reg_s)]) & set(comp[list(reg_g)])) if reg_s and reg_g else True

    # -- informed pruning ---------------------------------------------------------------------

    def informed_alive(self, qs: np.ndarray, qg: np.ndarray, c: float) -> np.ndarray:
        """Interfaces that may carry a path cheaper than ``c`` (rad / m): ℓ(F) ≤ c, lossless.

        A boolean mask over the library's interfaces; ``params.informed`` decides the bound
        (``box``: the outer box's, ``exact``: then the SOCP ℓ(F) on the survivors).
        """
        qs, qg, c = np.asarray(qs, float), np.asarray(qg, float), float(c)
        lo, hi = self._if_box
        ds = np.linalg.norm(np.maximum(lo - qs, 0) + np.maximum(qs - hi, 0), axis=1)
        dg = np.linalg.norm(np.maximum(lo - qg, 0) + np.maximum(qg - hi, 0), axis=1)
        alive = ds + dg <= c + 1e-9  # dist to an outer box bounds dist to F from below
        if self.params.informed == "exact":
            key = (qs.tobytes(), qg.tobytes())
            if self._ell_query != key:
                self._ell, self._ell_query = {}, key
            for n, k in enumerate(np.flatnonzero(alive)):
                if k not in self._ell and self._ptc is not None and n % 8 == 0 and self._ptc():
                    break  # out of time: keep the rest alive (lossless)
                if k not in self._ell:
                    self._ell[k] = informed_bound(self.library.interfaces[k].polytope, qs, qg)
                alive[k] = self._ell[k] <= c + 1e-9
        return alive

    # -- polish -------------------------------------------------------------------------------

    def _polish(self, W: np.ndarray, seq: list, stats: _QueryStats, *, keep_raw: bool = True):
        """Corridor SOCP on the region sequence of ``W``, then certify (with repair) again.

        ``seq`` holds the region (or endpoint link) of each edge of ``W``. Where a polished
        segment fails its certificate and its repair, the polish keeps ``W``'s own crossing at
        that segment's polished end (``keep_raw``; beyond the paper): segment by segment, the
        crossings become the raw path's until the segments certify, and a region whose both
        crossings are raw keeps ``W``'s certified piece in it. So the result is certified, never
        None when ``keep_raw`` (in the worst case it is ``W``). Without ``keep_raw`` (``seq`` a
        plain region sequence) a failing segment gives None."""
        corridor = _dedupe([r for r in seq if isinstance(r, int)])
        if not corridor:
            return None
        # endpoints connected by links (outside every region) keep their link segments
        head = 1 if seq and isinstance(seq[0], str) else 0
        tail = 1 if seq and isinstance(seq[-1], str) else 0
        ia, ib = head, len(W) - 1 - tail
        a, b = W[ia], W[ib]
        regions = [self.library.regions[r] for r in corridor]
        res = corridor_polish(regions, a, b)
        if res.status != "optimal":
            return None
        P = res.waypoints
        k = len(corridor)
        # W's crossings: the vertex where the region of its edges changes (one per interface)
        cross = [e + 1 for e in range(len(seq) - 1)
                 if isinstance(seq[e], int) and isinstance(seq[e + 1], int) and seq[e] != seq[e + 1]]
        keep_raw = keep_raw and len(seq) == len(W) - 1 and len(cross) == k - 1
        raw = [False] * (k - 1)  # interface s uses W's crossing instead of the polished one
        idx = lambda s: ia if s < 0 else ib if s >= k - 1 else cross[s]
        end = lambda s: W[idx(s)] if (s < 0 or s >= k - 1 or raw[s]) else P[s + 1]
        pieces: list[list[np.ndarray] | None] = [None] * k
        s = 0
        while s < k:
            left_raw = s == 0 or raw[s - 1]  # the near end is W's vertex (or the start)
            right_raw = s == k - 1 or raw[s]
            # both ends W's vertices: W's own certified piece in region s is the fallback
            own = list(W[idx(s - 1) + 1 : idx(s) + 1]) if keep_raw and left_raw and right_raw else None
            if own is not None and len(own) == 1:
                pieces[s] = own
                s += 1
                continue
            piece = self._certified_piece(end(s - 1), end(s), corridor[s], s, stats)
            piece = piece if piece is not None else own
            if piece is not None:
                pieces[s] = piece
                s += 1
                continue
            if not keep_raw:
                return None
            if not right_raw:
                raw[s] = True  # try W's crossing at the far end
            else:
                raw[s - 1] = True  # and at the near end: region s - 1 again
                s -= 1
        out = list(W[:ia]) + [W[ia]]
        for piece in pieces:
            out.extend(piece)
        out.extend(W[ib + 1 :])
        out = np.array(out)
        return out, _length(out)

    def _certified_piece(
        self, x: np.ndarray, y: np.ndarray, region: int, s: int, stats: _QueryStats
    ) -> list[np.ndarray] | None:
        """``[y]`` when ``x → y`` certifies, ``[z, y]`` with an in-region repair ``z``, or None."""
        cert = self.certify(x, y)
        if cert.certified:
            return [y]
        if cert.failure_q is None:
            return None
        rng = np.random.default_rng([self.params.seed, 104729, s])
        z = self._repair(x, y, region, np.asarray(cert.failure_q), rng)
        if z is None:
            return None
        stats.repairs += 1
        return [z, y]


def _pull_inside(A: np.ndarray, b: np.ndarray, center: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``z`` if inside ``{A x <= b}``, else the point where the segment centre → z leaves it."""
    slack = b - A @ z
    if np.all(slack >= 0):
        return z
    d = z - center
    Ad = A @ d
    room = b - A @ center
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(Ad > 1e-15, room / Ad, np.inf)
    return center + max(0.0, min(1.0, float(t.min())) * (1 - 1e-9)) * d


def _length(W) -> float:
    W = np.asarray(W, dtype=float)
    return float(np.sum(np.linalg.norm(np.diff(W, axis=0), axis=1))) if len(W) > 1 else 0.0


def _covered(a: np.ndarray, b: np.ndarray, segments: list[tuple[np.ndarray, np.ndarray]]) -> bool:
    """Whether ``a → b`` is exactly one of ``segments`` (same endpoints, same direction)."""
    return any(np.array_equal(a, u) and np.array_equal(b, v) for u, v in segments)


def _dedupe(seq: list) -> list:
    out = []
    for r in seq:
        if not out or out[-1] != r:
            out.append(r)
    return out


_BISECTION: dict[int, tuple[float, ...]] = {}


def _bisection_order(n: int) -> tuple[float, ...]:
    """Parameters ``k / n`` for ``k = 1 .. n-1``, coarsest first (1/2, 1/4, 3/4, ...)."""
    got = _BISECTION.get(n)
    if got is None:
        ks = sorted(range(1, n), key=lambda k: (_level(k, n), k))
        got = _BISECTION[n] = tuple(k / n for k in ks)
    return got


def _level(k: int, n: int) -> int:
    """Depth at which ``k / n`` appears in a binary subdivision of [0, 1] (approximate, odd n)."""
    lvl, lo, hi = 0, 0.0, 1.0
    x = k / n
    while True:
        mid = 0.5 * (lo + hi)
        if abs(x - mid) <= 0.5 / n or lvl > 8:
            return lvl
        lo, hi = (lo, mid) if x < mid else (mid, hi)
        lvl += 1
