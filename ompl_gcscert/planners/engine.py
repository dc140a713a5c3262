"""The certified interface-sampling planner (Algorithm 1 of the paper), free of OMPL.

One :class:`CertifiedEngine` per (library, scene, parameters). Interface samples, their validity,
the roadmap nodes, certified edges, repairs and blacklisted edges persist across queries (they do
not depend on the query), so later queries skip certificates already proven.

A query (:meth:`CertifiedEngine.solve`) runs rounds: sample the alive interfaces (budget
``m0 · 2^r``), search the roadmap (A*, nodes joined when they share a region), certify the one
candidate with the clearance certificate, repair dirty segments by in-region via points or
blacklist the edge and search again, let only certified costs prune interfaces (the informed
ellipse), and finally polish the best path on its corridor (SOCP) and certify the polish again.
"""

from __future__ import annotations

import heapq
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..certify.certificate import SegmentCertificate, certify_segment
from ..geometry.convex import corridor_polish, informed_bound
from ..regions.library import RegionLibrary
from .params import PlannerParams, SolveReport, SolveStatus

log = logging.getLogger("ompl_gcscert")

START, GOAL = -1, -2  # node ids of the query's endpoints
_DENSE_REGION = 512  # regions with at most this many round nodes cache their distance matrix
_UNSET = object()
_BATCH_CHAINS = 20_000  # interface samples drawn per batch (bounds the direction arrays' memory)


@dataclass
class _Edge:
    """What is known about a roadmap edge: certified (with its via points) or blacklisted."""

    certified: bool
    via: tuple[np.ndarray, ...] = ()
    cost: float = math.inf


@dataclass
class _QueryStats:
    queries0: int = 0
    repairs: int = 0
    blacklisted: int = 0
    searches: int = 0
    cached_hits: int = 0
    anytime: list[tuple[float, float]] = field(default_factory=list)


class CertifiedEngine:
    """Roadmap, caches and the per-query algorithm of the certified planner."""

    def __init__(self, library: RegionLibrary, scene: Any, params: PlannerParams | None = None) -> None:
        if library.dim != scene.dim:
            raise ValueError(f"library has dimension {library.dim}, scene {scene.name!r} has {scene.dim}")
        want = library.meta.get("scene_hash")
        if want is not None and want != scene.geometry_hash:
            raise ValueError(
                f"library was built for scene {library.meta.get('scene')!r} (geometry hash {str(want)[:12]}…), "
                f"not for {scene.name!r} ({scene.geometry_hash[:12]}…)"
            )
        self.library = library
        self.scene = scene
        self.params = params or PlannerParams()
        self.L = self.params.L or scene.lipschitz
        n_if = len(library.interfaces)
        # node table: interface samples, appended as budgets grow (ids are stable)
        self._X: list[np.ndarray] = []
        self._regions: list[tuple[int, ...]] = []
        self._node_of: dict[bytes, int] = {}
        # accepted samples per interface: (draw index, node id); a round of budget M uses draws < M
        self._samples: list[list[tuple[int, int]]] = [[] for _ in range(n_if)]
        self._drawn = np.zeros(n_if, dtype=np.int64)  # samples validated per interface
        self._pool: list[np.ndarray] = [np.zeros((0, scene.dim)) for _ in range(n_if)]  # drawn ahead
        self._rng = [np.random.default_rng([self.params.seed, k]) for k in range(n_if)]
        self._edges: dict[tuple[int, int], _Edge] = {}
        self._if_box = self._interface_boxes()
        self._ell: dict[int, float] = {}
        self._ell_query: tuple[bytes, bytes] | None = None
        self._ptc: Callable[[], bool] | None = None
        # round-one roadmaps do not depend on the query: (budget, node ids) -> members, distances
        self._core: dict[tuple[int, int, bytes], tuple[dict, dict]] = {}  # the newest key only
        self._merges = 0  # node region lists changed by duplicate crossings (invalidates _core)
        self._nodes_cache: dict[int, tuple] = {}  # round_nodes with every interface alive, by budget

    # -- sampling -------------------------------------------------------------------------------

    def _interface_boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """Outer boxes of the interfaces: intersections of the two regions' boxes (cheap, sound)."""
        lib = self.library
        boxes = lib.region_boxes()
        lo = np.array([np.maximum(boxes[0][F.u], boxes[0][F.v]) for F in lib.interfaces]).reshape(-1, lib.dim)
        hi = np.array([np.minimum(boxes[1][F.u], boxes[1][F.v]) for F in lib.interfaces]).reshape(-1, lib.dim)
        return lo, hi

    def _draw(self, k: int, n: int) -> np.ndarray:
        """``n`` more samples on interface ``k`` by the configured sampler."""
        F = self.library.interfaces[k]
        mode, p = self.params.sampler, self.params
        rng = self._rng[k]
        if mode == "center":
            if len(self._pool[k]) == 0:
                first = np.array(F.center, dtype=float)[None]
                rest = F.polytope.sample("area", n - 1, rng) if n > 1 else np.zeros((0, self.scene.dim))
                return np.vstack([first, rest])
            return F.polytope.sample("area", n, rng)
        return F.polytope.sample(mode, n, rng, lam=p.lam)

    def ensure_samples(self, alive: np.ndarray, budget: int, ptc: Callable[[], bool] | None = None) -> bool:
        """Validate the first ``budget`` samples of every alive interface; keep the oracle's clean ones.

        Each round draws only what it adds (pruned interfaces cost nothing more). Returns False
        when ``ptc`` fired before every alive interface had its budget.
        """
        scene = self.scene
        lo, hi = scene.bounds
        todo = np.flatnonzero(alive & (self._drawn < budget))  # what this budget adds
        if not len(todo):
            return True
        self._fill_overlap_pools(todo, budget, ptc)
        for n, k in enumerate(todo):
            if ptc is not None and n % 16 == 0 and ptc():
                return False
            k = int(k)
            pool = self._pool[k]
            if len(pool) < budget:
                new = np.clip(self._draw(k, budget - len(pool)), lo, hi)
                self._pool[k] = pool = new if len(pool) == 0 else np.vstack([pool, new])
            first = int(self._drawn[k])
            Q = pool[first:budget]
            self._drawn[k] = budget
            ok = scene.is_valid_batch(Q, check=False)
            F = self.library.interfaces[k]
            for q, idx in zip(Q[ok], first + np.flatnonzero(ok)):
                key = np.round(q, 12).tobytes()
                nid = self._node_of.get(key)
                if nid is None:
                    nid = len(self._X)
                    self._node_of[key] = nid
                    self._X.append(q)
                    self._regions.append((F.u, F.v))
                else:  # a duplicate crossing: it belongs to every region that produced it
                    self._regions[nid] = tuple(sorted(set(self._regions[nid]) | {F.u, F.v}))
                    self._merges += 1
                self._samples[k].append((int(idx), nid))
        return True

    def _fill_overlap_pools(self, ks: np.ndarray, budget: int, ptc: Callable[[], bool] | None) -> None:
        """Draw the missing pool samples of the full-dimensional overlaps among ``ks`` at once.

        Per-polytope sampling costs an affine-hull LP and a Python hit-and-run loop per
        interface (~8 ms each: a minute per round on the 7432 interfaces of the 14-D library).
        An overlap ``P_u ∩ P_v`` of dimension d needs neither: its chains start at its Chebyshev
        centre and take ``params.mixing`` isotropic hit-and-run steps whose chords come from the
        two regions' rows, batched region by region over every chain. Chain ``j`` of interface
        ``k`` draws from its own stream ``(seed, k, j)``, so samples do not depend on which other
        interfaces are alive or on earlier queries. Only ``sampler`` ``center`` and ``area`` use
        it; the first sample of ``center`` stays the centre.
        """
        mode = self.params.sampler
        if mode not in ("center", "area"):
            return
        lib, d = self.library, self.scene.dim
        todo: list[tuple[int, int]] = []  # (interface, pool position)
        for k in ks:
            k = int(k)
            F = lib.interfaces[k]
            have = len(self._pool[k])
            if have >= budget or F.kind != "overlap" or F.dim != d or not F.radius > 0:
                continue
            start = have
            if mode == "center" and have == 0:
                self._pool[k] = np.array(F.center, dtype=float)[None]
                start = 1
            todo.extend((k, j) for j in range(start, budget))
        lo, hi = self.scene.bounds
        for c0 in range(0, len(todo), _BATCH_CHAINS):
            if ptc is not None and ptc():
                return
            part = todo[c0 : c0 + _BATCH_CHAINS]
            X = self._overlap_chains(part, ptc)
            if X is None:  # the time ran out mid-batch: its samples are dropped, not half-kept
                return
            X = np.clip(X, lo, hi)
            by_k: dict[int, list[int]] = {}  # positions arrive in order per interface
            for c, (k, _j) in enumerate(part):
                by_k.setdefault(k, []).append(c)
            for k, rows in by_k.items():
                pool = self._pool[k]
                self._pool[k] = X[rows] if len(pool) == 0 else np.vstack([pool, X[rows]])

    def _overlap_chains(self, part: list[tuple[int, int]], ptc: Callable[[], bool] | None = None) -> np.ndarray | None:
        """One hit-and-run sample per (interface, position) of ``part`` (see _fill_overlap_pools);
        ``None`` when ``ptc`` fires first (asked every 1024 chains and every 64 region groups)."""
        lib, p, d = self.library, self.params, self.scene.dim
        N, mix = len(part), p.mixing
        X = np.empty((N, d))
        Z = np.empty((mix, N, d))
        R = np.empty((mix, N))
        side = ({}, {})  # region -> chain indices, for the interface's u and v
        for c, (k, j) in enumerate(part):
            if ptc is not None and c % 1024 == 0 and ptc():
                return None
            F = lib.interfaces[k]
            X[c] = F.center
            g = np.random.default_rng([p.seed, 15485863, k, j])
            Z[:, c] = g.standard_normal((mix, d))
            R[:, c] = g.random(mix)
            side[0].setdefault(F.u, []).append(c)
            side[1].setdefault(F.v, []).append(c)
        groups = []
        for sd in side:
            for r, ix in sd.items():
                P, ix = lib.regions[r], np.array(ix)
                S = np.maximum(P.b - X[ix] @ P.A.T, 0.0).astype(np.float32)  # slacks, kept
                groups.append((P.A.T.astype(np.float32), ix, S))
        # slacks and rates in float32 (a chord is exact to ~1e-7 of its length, as in the region
        # generator's hit-and-run); positions in float64
        t_hi, t_lo = np.empty(N, dtype=np.float32), np.empty(N, dtype=np.float32)
        rates = [None] * len(groups)
        Z = Z.astype(np.float32)
        for s in range(mix):
            U = Z[s]
            t_hi.fill(np.inf)
            t_lo.fill(-np.inf)
            for g_i, (AT, ix, S) in enumerate(groups):
                if ptc is not None and g_i % 64 == 0 and ptc():
                    return None
                G = rates[g_i] = U[ix] @ AT
                with np.errstate(divide="ignore", invalid="ignore"):
                    ratio = S / G
                t_hi[ix] = np.minimum(t_hi[ix], np.where(G > 1e-14, ratio, np.inf).min(axis=1))
                t_lo[ix] = np.maximum(t_lo[ix], np.where(G < -1e-14, ratio, -np.inf).max(axis=1))
            ok = np.isfinite(t_hi) & np.isfinite(t_lo) & (t_hi >= t_lo)
            t = np.where(ok, t_lo + (t_hi - t_lo) * R[s].astype(np.float32), np.float32(0.0))
            X += t[:, None].astype(np.float64) * U
            for (AT, ix, S), G in zip(groups, rates):
                S -= t[ix, None] * G
                np.maximum(S, 0.0, out=S)
        return X

    def prepare(self) -> None:
        """Setup-time work: round-one samples of every interface, their validity checks, and round
        one's roadmap core (region members and distance matrices), which no query changes."""
        everyone = np.ones(len(self.library.interfaces), dtype=bool)
        m0 = self.params.m0
        self.ensure_samples(everyone, m0)
        none = np.zeros(self.scene.dim)
        ids, X, regions = self.round_nodes(everyone, m0, none, none)
        key = (m0, self._merges, ids.tobytes())  # as solve's round one builds it
        if key not in self._core:
            members = _members(regions)
            dist = {r: self._region_distances(X, v) for r, v in members.items() if len(v) <= _DENSE_REGION}
            self._core = {key: (members, dist)}

    # -- certificates --------------------------------------------------------------------------

    def _certify(self, a: np.ndarray, b: np.ndarray):
        p = self.params
        if p.prescreen > 0:
            hit = self._prescreen(a, b, p.prescreen)
            if hit is not None:
                t, q = hit
                return SegmentCertificate(False, 0, math.nan, t, q, math.nan, float(np.linalg.norm(b - a)),
                                          p.certificate, "collision", 0.0, math.nan)
        return certify_segment(self.scene, a, b, L=self.L, phi_min=p.phi_min, mode=p.certificate,
                               lookahead=p.lookahead, check=False)

    def _prescreen(self, a: np.ndarray, b: np.ndarray, step: float) -> tuple[float, np.ndarray] | None:
        """First colliding point of boolean checks along ``a → b`` (bisection order), or None."""
        n = min(64, int(np.linalg.norm(b - a) / step))
        if n < 2:
            return None
        for t in _bisection_order(n):
            q = a + t * (b - a)
            if not self.scene.is_valid(q, check=False):
                return t, q
        return None

    def _repair(self, a: np.ndarray, b: np.ndarray, region: int, fail_q: np.ndarray, rng: np.random.Generator):
        """Via point z in ``region`` near the failure with both halves certified, or None."""
        p = self.params
        P = self.library.regions[region]
        center = np.asarray(P.chebyshev()[0] if P.chebyshev()[0] is not None else fail_q)
        lo, hi = self.scene.bounds
        radius = max(p.repair_radius * float(np.linalg.norm(b - a)), 1e-3)
        per_round = [p.repair_trials // p.repair_rounds + (1 if r < p.repair_trials % p.repair_rounds else 0) for r in range(p.repair_rounds)]
        for r, trials in enumerate(per_round):
            rad = radius * 2**r
            for _ in range(trials):
                u = rng.normal(size=self.scene.dim)
                z = fail_q + rad * u / np.linalg.norm(u)
                z = _pull_inside(P.A, P.b, center, z)
                z = np.clip(z, lo, hi)
                if not self.scene.is_valid(z, check=False):
                    continue
                if self._certify(a, z).certified and self._certify(z, b).certified:
                    return z
        return None

    def _verify_edge(self, i: int, j: int, a: np.ndarray, b: np.ndarray, region: int, stats: _QueryStats):
        """Certified waypoints strictly between a and b ([] if straight), or None (blacklisted)."""
        key = (min(i, j), max(i, j))
        cacheable = i >= 0 and j >= 0
        known = self._edges.get(key) if cacheable else None
        if known is not None:
            stats.cached_hits += 1
            if not known.certified:
                return None
            via = list(known.via)
            return via if i < j else via[::-1]
        cert = self._certify(a, b)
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
            self._edges[key] = _Edge(via is not None, stored, cost)
        return via

    # -- search ---------------------------------------------------------------------------------

    def _round_graph(self, X: np.ndarray, regions: list[tuple[Any, ...]], ids: np.ndarray | None = None,
                     core_key: tuple[int, int, bytes] | None = None) -> tuple[dict, dict, dict]:
        """The round's roadmap: sorted member nodes per region, a lazy cache of each region's
        member-to-member distances (the searches of one round share both), and node id -> local
        index. With ``core_key`` the interface nodes' part (everything but the query's start, local
        node 0, and goal, the last) is kept across queries under that key."""
        local = {} if ids is None else {int(n): t for t, n in enumerate(ids)}
        if core_key is None:
            return _members(regions), {}, local
        hit = self._core.get(core_key)
        if hit is None:  # only the newest core is kept: older keys never come back
            hit = (_members(regions[1:-1]), {})
            self._core = {core_key: hit}
        core_members, core_dist = hit
        n = len(regions)
        members = {r: v + 1 for r, v in core_members.items()}
        empty = np.zeros(0, dtype=np.int64)
        for r in regions[0]:
            members[r] = np.concatenate([[0], members.get(r, empty)]).astype(np.int64)
        for r in regions[-1]:
            members[r] = np.concatenate([members.get(r, empty), [n - 1]]).astype(np.int64)
        ends = set(regions[0]) | set(regions[-1])
        return members, _SharedDistances(core_dist, ends), local

    @staticmethod
    def _region_distances(X: np.ndarray, cand: np.ndarray) -> np.ndarray:
        Xc = X[cand]
        sq = np.einsum("ij,ij->i", Xc, Xc)
        D2 = sq[:, None] + sq[None, :] - 2.0 * (Xc @ Xc.T)
        D = np.sqrt(np.maximum(D2, 0.0))
        # the Gram form loses digits for near points: recompute rows exactly where it matters
        near = D < 1e-6 * (1.0 + np.sqrt(sq.max()))
        if near.any():
            i, j = np.nonzero(near)
            D[i, j] = np.linalg.norm(Xc[i] - Xc[j], axis=1)
        return D

    def _search(self, nodes: np.ndarray, X: np.ndarray, regions: list[tuple[int, ...]], q_g_idx: int,
                blocked: set[tuple[int, int]], ids: np.ndarray, cost_cap: float, graph: tuple[dict, dict, dict] | None = None):
        """A* from local node 0 to ``q_g_idx``; nodes sharing a region are joined (Euclidean cost).

        ``graph`` is :meth:`_round_graph` of ``(X, regions)`` (built here when not given).
        Returns the local node path and the region of each edge, or None.
        """
        members, dist, local = graph if graph is not None else self._round_graph(X, regions, ids)
        goal = X[q_g_idx]
        h = np.linalg.norm(X - goal, axis=1)
        N = len(X)
        g = np.full(N, math.inf)
        parent = np.full(N, -1, dtype=np.int64)
        via_region: list[Any] = [None] * N
        closed = np.zeros(N, dtype=bool)
        g[0] = 0.0
        heap = [(h[0], 0)]
        # edges with a known non-straight cost: blacklisted (inf) or repaired (length with via points)
        special: dict[int, list[tuple[int, float]]] = {}
        for (a, b), cst in [*((k, math.inf) for k in blocked), *((k, e.cost) for k, e in self._edges.items() if e.certified and e.via)]:
            la, lb_ = local.get(a), local.get(b)
            if la is not None and lb_ is not None:
                special.setdefault(la, []).append((lb_, cst))
                special.setdefault(lb_, []).append((la, cst))
        while heap:
            f, i = heapq.heappop(heap)
            if closed[i]:
                continue
            if f > cost_cap:
                return None
            closed[i] = True
            if i == q_g_idx:
                break
            for r in regions[i]:
                cand = members[r]
                D = dist.get(r, _UNSET)
                if D is _UNSET:
                    D = dist[r] = self._region_distances(X, cand) if len(cand) <= _DENSE_REGION else None
                d = D[int(np.searchsorted(cand, i))].copy() if D is not None else np.linalg.norm(X[cand] - X[i], axis=1)
                for j, cst in special.get(i, ()):
                    pos = int(np.searchsorted(cand, j))
                    if pos < len(cand) and cand[pos] == j:
                        d[pos] = cst
                new = g[i] + d
                better = (new < g[cand]) & ~closed[cand]
                if not better.any():
                    continue
                for c, nc in zip(cand[better].tolist(), new[better].tolist()):
                    g[c] = nc
                    parent[c] = i
                    via_region[c] = r
                    heapq.heappush(heap, (nc + h[c], c))
        if not closed[q_g_idx]:
            return None
        path, regs = [q_g_idx], []
        while path[-1] != 0:
            regs.append(via_region[path[-1]])
            path.append(int(parent[path[-1]]))
        return path[::-1], regs[::-1]

    # -- one query ------------------------------------------------------------------------------

    def solve(
        self,
        q_start: np.ndarray,
        q_goal: np.ndarray,
        *,
        ptc: Callable[[], bool] | None = None,
        lower_bound: float | None = None,
    ) -> SolveReport:
        """Plan ``q_start → q_goal`` (rad / m); never returns an uncertified path."""
        t0 = time.perf_counter()
        ptc = ptc or (lambda: False)
        self._ptc = ptc
        scene, lib, p = self.scene, self.library, self.params
        stats = _QueryStats(queries0=scene.counters.clearance_queries)
        qs = scene.check_configuration(q_start)
        qg = scene.check_configuration(q_goal)
        lb = float(np.linalg.norm(qg - qs)) if lower_bound is None else float(lower_bound)

        def report(status: SolveStatus, reason: str, path=None, cost=math.inf, raw=math.inf, pol=math.inf, t_first=math.inf, rounds=0, seq=()):
            gamma = cost / lb - 1.0 if path is not None and lb > 0 else (0.0 if path is not None else math.inf)
            rep = SolveReport(
                status, path, cost, raw, pol, lb, gamma, t_first, time.perf_counter() - t0,
                scene.counters.clearance_queries - stats.queries0, stats.repairs,
                sum(1 for e in self._edges.values() if not e.certified), rounds, stats.searches,
                stats.cached_hits, reason, list(stats.anytime), tuple(seq),
            )
            log.info("CertifiedGCS: %s (%s) cost %.4f in %.3f s", status.value, reason, cost, rep.solve_time)
            return rep

        if not scene.is_valid(qs, check=False):
            return report(SolveStatus.INVALID_START, "start configuration is in collision or out of bounds")
        if not scene.is_valid(qg, check=False):
            return report(SolveStatus.INVALID_GOAL, "goal configuration is in collision or out of bounds")
        log.info("CertifiedGCS: query |q_g - q_s| = %.4f on %d regions, %d interfaces", lb, len(lib.regions), len(lib.interfaces))

        if p.shortcut and self._certify(qs, qg).certified:  # nothing beats the straight segment
            now = time.perf_counter() - t0
            stats.anytime.append((now, lb))
            return report(SolveStatus.CERTIFIED, "certified (straight segment)", np.vstack([qs, qg]), lb, lb, lb, now, 0)
        reg_s = tuple(int(r) for r in lib.regions_containing(qs))
        reg_g = tuple(int(r) for r in lib.regions_containing(qg))
        if np.array_equal(qs, qg):
            return report(SolveStatus.CERTIFIED, "start equals goal", np.vstack([qs, qg]), 0.0, 0.0, t_first=0.0)

        alive = np.ones(len(lib.interfaces), dtype=bool)
        blocked_query: set[tuple[int, int]] = set()  # failed edges touching this query's endpoints
        corridors: dict[tuple, tuple[float, np.ndarray, list]] = {}  # certified paths by region sequence
        best_cost, best_path, best_seq, t_first = math.inf, None, (), math.inf
        polished_keys: set[tuple] = set()  # corridors already polished in this query
        pol_cost = math.inf
        rounds_run = 0
        reason = "no path through the region graph"
        for rnd in range(p.rounds):
            if ptc():
                reason = "time limit"
                break
            rounds_run = rnd + 1
            budget = p.m0 * 2**rnd
            if not self.ensure_samples(alive, budget, ptc):
                reason = "time limit"
                break
            # roadmap of this round: endpoints + accepted samples of alive interfaces inside the ellipse
            ids, X_nodes, regions = self.round_nodes(alive, budget, qs, qg, best_cost)
            links = self._endpoint_links(qs, reg_s, X_nodes, regions, START, ids, stats)
            linkg = self._endpoint_links(qg, reg_g, X_nodes, regions, GOAL, ids, stats)
            if links is None or linkg is None:
                which = "start" if links is None else "goal"
                reason = f"{which} lies outside every region and no certified segment reaches the roadmap"
                if not (reg_s and reg_g):
                    break
            all_ids = np.concatenate([[START], ids, [GOAL]])
            X = np.vstack([qs, X_nodes, qg])
            regs = [reg_s or ("s",), *regions, reg_g or ("g",)]
            regs = self._attach_links(regs, links, linkg, len(all_ids))
            blocked = {k for k, e in self._edges.items() if not e.certified} | blocked_query
            certified_path = None
            shared = alive.all() and not math.isfinite(best_cost) and links == [] and linkg == []
            graph = self._round_graph(X, regs, all_ids, (budget, self._merges, ids.tobytes()) if shared else None)
            while not ptc():
                stats.searches += 1
                found = self._search(np.arange(len(X)), X, regs, len(X) - 1, blocked, all_ids, best_cost, graph)
                if found is None:
                    break
                nodes, edge_regions = found
                W, ok, seq = [X[nodes[0]]], True, []
                for e, (a_loc, b_loc) in enumerate(zip(nodes[:-1], nodes[1:])):
                    i, j = int(all_ids[a_loc]), int(all_ids[b_loc])
                    region = edge_regions[e]
                    via = [] if self._is_link(region) else self._verify_edge(i, j, X[a_loc], X[b_loc], region, stats)
                    if via is None:
                        blocked.add((min(i, j), max(i, j)))
                        if i < 0 or j < 0:
                            blocked_query.add((min(i, j), max(i, j)))
                        ok = False
                        break
                    W.extend(via)
                    W.append(X[b_loc])
                    seq.append(region)
                if ok:
                    certified_path = (np.array(W), seq)
                    break
            if certified_path is not None:
                W, seq = certified_path
                cost = _length(W)
                key = tuple(_dedupe([r for r in seq if isinstance(r, int)]))
                if key not in corridors or cost < corridors[key][0]:
                    corridors[key] = (cost, W, seq)
                if cost < best_cost - 1e-12:
                    first = best_path is None
                    best_cost, best_path, best_seq = cost, W, seq
                    now = time.perf_counter() - t0
                    t_first = min(t_first, now)
                    stats.anytime.append((now, cost))
                    if first and p.polish and not p.stop_at_first and not ptc():
                        # polish the first incumbent at once: later rounds can use the whole time
                        # budget, and a time-limited run should still return a polished answer
                        polished = self._polish(W, seq, stats)
                        polished_keys.add(key)
                        if polished is not None:
                            pol_cost = min(pol_cost, polished[1])  # as for the polishes at the end
                            if polished[1] < best_cost - 1e-12:
                                best_path, best_cost = polished
                                stats.anytime.append((time.perf_counter() - t0, best_cost))
                if p.stop_at_first:
                    break
            if best_path is None:
                if ptc():
                    reason = "time limit"
                    break
                if not certified_path and len(blocked) == 0 and rnd == 0 and not self._connected(reg_s, reg_g):
                    reason = "start and goal lie in different components of the region graph"
                    break
                continue
            if p.informed != "off":
                alive &= self._informed_alive(qs, qg, best_cost)

        if best_path is None:
            status = SolveStatus.TIMEOUT if reason == "time limit" else SolveStatus.REFUSED
            if reason == "no path through the region graph":
                drawn = int(self._drawn.sum())
                accepted = sum(len(v) for v in self._samples)
                if stats.blacklisted:
                    reason = f"every roadmap path failed certification ({stats.blacklisted} edges blacklisted)"
                elif drawn > accepted:
                    reason = (
                        "no roadmap path: no collision-free crossing joins start and goal "
                        f"({drawn - accepted} of {drawn} interface samples rejected by the oracle)"
                    )
            return report(status, reason, rounds=rounds_run)

        raw_cost = min((c for c, _, _ in corridors.values()), default=best_cost)
        final, final_seq = best_path, best_seq
        if p.polish:
            # every corridor a round certified, cheapest first: the best sampled path can lie in a
            # corridor whose optimum is worse than another corridor's
            for key_c, (c_raw, W_c, seq_c) in sorted(corridors.items(), key=lambda kv: kv[1][0])[: p.polish_corridors]:
                if ptc():
                    break
                if key_c in polished_keys:
                    continue
                polished = self._polish(W_c, seq_c, stats)
                if polished is None:
                    continue
                W2, c2 = polished
                pol_cost = min(pol_cost, c2)
                if c2 < best_cost - 1e-12:
                    final, final_seq, best_cost = W2, seq_c, c2
                    stats.anytime.append((time.perf_counter() - t0, c2))
        if p.shortcut and not ptc():
            short = self._shortcut(final, ptc)
            c3 = _length(short)
            if c3 < best_cost - 1e-12:
                final, best_cost = short, c3
                stats.anytime.append((time.perf_counter() - t0, c3))
        region_seq = [r for r in final_seq if isinstance(r, int)]
        return report(SolveStatus.CERTIFIED, "certified", final, best_cost, raw_cost, pol_cost, t_first, rounds_run, _dedupe(region_seq))

    def round_nodes(self, alive: np.ndarray, budget: int, qs: np.ndarray, qg: np.ndarray, cap: float = math.inf):
        """Roadmap nodes of a round: accepted samples among the first ``budget`` draws of the alive
        interfaces, inside the informed ellipse ``|x − q_s| + |x − q_g| ≤ cap``.

        Returns node ids (stable across queries), their configurations (n, dim) and region tuples.
        Call :meth:`ensure_samples` for the budget first.
        """
        everyone = alive.all()
        hit = self._nodes_cache.get(budget) if everyone else None
        if hit is not None and hit[0] != self._merges:  # merged duplicates since: stale
            hit = None
        if hit is None:
            ids = np.array(sorted({n for k in np.flatnonzero(alive) for i, n in self._samples[k] if i < budget}), dtype=np.int64)
            X = np.array([self._X[n] for n in ids]).reshape(-1, self.scene.dim)
            if everyone:  # round one's entry (every query starts there) and the newest other
                first = self.params.m0
                self._nodes_cache = {b: v for b, v in self._nodes_cache.items() if b == first}
                self._nodes_cache[budget] = (self._merges, ids, X, [self._regions[n] for n in ids])
        else:
            _, ids, X, regs = hit
            if not math.isfinite(cap):
                return ids, X, list(regs)
        if math.isfinite(cap) and len(ids):
            keep = np.linalg.norm(X - qs, axis=1) + np.linalg.norm(X - qg, axis=1) <= cap + 1e-12
            ids, X = ids[keep], X[keep]
        return ids, X, [self._regions[n] for n in ids]

    def informed_alive(self, qs: np.ndarray, qg: np.ndarray, c: float) -> np.ndarray:
        """Interfaces that may carry a path cheaper than ``c`` (rad / m): ℓ(F) ≤ c, lossless."""
        return self._informed_alive(np.asarray(qs, float), np.asarray(qg, float), float(c))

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
            if self._certify(q, X_nodes[n]).certified:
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

    def _informed_alive(self, qs: np.ndarray, qg: np.ndarray, c: float) -> np.ndarray:
        """Interfaces that may lie on a path cheaper than ``c``: ℓ(F) ≤ c (lossless)."""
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

    # -- shortcut -----------------------------------------------------------------------------

    def _shortcut(self, W: np.ndarray, ptc: Callable[[], bool], max_certificates: int = 60) -> np.ndarray:
        """Greedy certified shortcuts: from each kept waypoint, the farthest one reachable by a
        certified straight segment (regions do not matter: the certificate is the proof)."""
        W = np.asarray(W)
        out, i, spent = [W[0]], 0, 0
        while i < len(W) - 1:
            j = len(W) - 1
            while j > i + 1 and spent < max_certificates and not ptc():
                spent += 1
                if self._certify(W[i], W[j]).certified:
                    break
                j -= 1
            else:  # no certified shortcut from W[i] (or out of budget): keep the next waypoint
                j = i + 1
            out.append(W[j])
            i = j
        return np.array(out)

    # -- polish -------------------------------------------------------------------------------

    def _polish(self, W: np.ndarray, seq: list, stats: _QueryStats):
        """Corridor SOCP on the region sequence of ``W``, then certify (with repair) again."""
        corridor = _dedupe([r for r in seq if isinstance(r, int)])
        if not corridor:
            return None
        # endpoints connected by links (outside every region) keep their link segments
        head = 1 if seq and isinstance(seq[0], str) else 0
        tail = 1 if seq and isinstance(seq[-1], str) else 0
        a, b = W[head], W[len(W) - 1 - tail]
        regions = [self.library.regions[r] for r in corridor]
        res = corridor_polish(regions, a, b)
        if res.status != "optimal":
            return None
        P = res.waypoints
        out = [W[0]] if head else []
        out.append(P[0])
        for s in range(len(P) - 1):
            x, y = P[s], P[s + 1]
            cert = self._certify(x, y)
            if not cert.certified:
                if cert.failure_q is None:
                    return None
                rng = np.random.default_rng([self.params.seed, 104729, s])
                z = self._repair(x, y, corridor[s], np.asarray(cert.failure_q), rng)
                if z is None:
                    return None
                stats.repairs += 1
                out.append(z)
            out.append(y)
        if tail:
            out.append(W[-1])
        out = np.array(out)
        return out, _length(out)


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


def _members(regions: list[tuple[Any, ...]]) -> dict[Any, np.ndarray]:
    """Sorted local node indices per region, from each node's region tuple."""
    by_region: dict[Any, list[int]] = {}
    for n, regs in enumerate(regions):
        for r in regs:
            by_region.setdefault(r, []).append(n)
    return {r: np.array(v, dtype=np.int64) for r, v in by_region.items()}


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
    """Depth at which ``k / n`` appears in a binary subdivision of [0, 1] (approximate for odd n)."""
    lvl, lo, hi = 0, 0.0, 1.0
    x = k / n
    while True:
        mid = 0.5 * (lo + hi)
        if abs(x - mid) <= 0.5 / n or lvl > 8:
            return lvl
        lo, hi = (lo, mid) if x < mid else (mid, hi)
        lvl += 1


class _SharedDistances(dict):
    """A round's region distance matrices: regions without the query's endpoints read and write
    the cross-query cache ``core`` (their member sets are the same in every query)."""

    def __init__(self, core: dict, ends: set) -> None:
        super().__init__()
        self._core, self._ends = core, ends

    def get(self, r: Any, default: Any = None) -> Any:
        if r not in self._ends and r in self._core:
            return self._core[r]
        return super().get(r, default)

    def __setitem__(self, r: Any, D: Any) -> None:
        if r not in self._ends:
            self._core[r] = D
        super().__setitem__(r, D)

