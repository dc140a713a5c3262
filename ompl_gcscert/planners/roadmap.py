"""The certified planner's roadmap over interface samples, free of OMPL.

One :class:`InterfaceRoadmap` per (library, scene, parameters) holds what does not depend on the
query and persists across queries:

* the interface samples: per interface a pool drawn ahead by the configured sampler (each
  interface, and each batched hit-and-run chain, from its own random stream), of which the first
  ``budget`` are checked by the oracle when a round asks for that budget;
* the node table: every accepted sample is a node with a stable id (:attr:`nodes`) and the
  regions it belongs to (:attr:`node_regions`; a crossing drawn on several interfaces belongs to
  all their regions);
* the edge table: what is known about a roadmap edge (:attr:`edges`: certified with its via
  points, or blacklisted), written by the engine's certificates;
* round one's roadmap core (region members and distance matrices of the interface nodes), shared
  by every query.

Per round it gives the round's nodes (:meth:`round_nodes`), the round's graph
(:meth:`round_graph`: nodes sharing a region are joined, Euclidean costs) and an A* search over it
(:meth:`search`).  The query itself (certificates, repair, polish, informed pruning) is
:class:`~ompl_gcscert.planners.engine.CertifiedEngine`'s.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..regions.library import RegionLibrary
from .params import PlannerParams

__all__ = ["GOAL", "START", "EdgeRecord", "InterfaceRoadmap"]

START, GOAL = -1, -2  # node ids of the query's endpoints
_DENSE_REGION = 512  # regions with at most this many round nodes cache their distance matrix
_UNSET = object()
_BATCH_CHAINS = 20_000  # interface samples drawn per batch (bounds the direction arrays' memory)


@dataclass
class EdgeRecord:
    """What is known about a roadmap edge: certified (with its via points) or blacklisted.

    Attributes
    ----------
    certified : bool
        True when the edge (through ``via``) is certified, False when it is blacklisted.
    via : tuple of np.ndarray
        Via points strictly between the lower and the higher node id, in that direction.
    cost : float
        Length of the certified polyline (rad / m); ``inf`` for a blacklisted edge.
    """

    certified: bool
    via: tuple[np.ndarray, ...] = ()
    cost: float = math.inf


class InterfaceRoadmap:
    """Interface samples, the node table, the edge table and the round graphs of one library.

    Parameters
    ----------
    library : RegionLibrary
        The regions and their interfaces.
    scene : Scene
        The collision oracle that accepts or rejects samples.
    params : PlannerParams
        ``sampler``, ``lam``, ``mixing``, ``m0`` and ``seed`` are used here.

    Attributes
    ----------
    nodes : list of np.ndarray
        Configurations of the accepted samples by node id (ids are stable across queries).
    node_regions : list of tuple of int
        The regions each node belongs to, by node id.
    edges : dict
        ``(lower id, higher id) -> EdgeRecord`` for every edge certified or blacklisted so far.
    """

    def __init__(self, library: RegionLibrary, scene: Any, params: PlannerParams) -> None:
        self.library = library
        self.scene = scene
        self.params = params
        n_if = len(library.interfaces)
        # node table: interface samples, appended as budgets grow (ids are stable)
        self.nodes: list[np.ndarray] = []
        self.node_regions: list[tuple[int, ...]] = []
        self._node_of: dict[bytes, int] = {}
        # accepted samples per interface: (draw index, node id); a round of budget M uses draws < M
        self._samples: list[list[tuple[int, int]]] = [[] for _ in range(n_if)]
        self._drawn = np.zeros(n_if, dtype=np.int64)  # samples validated per interface
        self._pool: list[np.ndarray] = [
            np.zeros((0, scene.dim)) for _ in range(n_if)
        ]  # drawn ahead
        self._rng: dict[int, np.random.Generator] = {}  # interface -> its stream, made on first use
        self.edges: dict[tuple[int, int], EdgeRecord] = {}
        # round-one roadmaps do not depend on the query: (budget, node ids) -> members, distances
        self._core: dict[tuple[int, int, bytes], tuple[dict, dict]] = {}  # the newest key only
        self._merges = 0  # node region lists changed by duplicate crossings (invalidates _core)
        self._nodes_cache: dict[
            int, tuple
        ] = {}  # round_nodes with every interface alive, by budget
        self._mark: _Checkpoint | None = None  # what prepare() left, for restart()
        self._dirty = False  # samples drawn since prepare() or the last restart()

    # -- what the engine and the tests read -----------------------------------------------------

    @property
    def merges(self) -> int:
        """How often a duplicate crossing changed a node's region list (part of the core key)."""
        return self._merges

    @property
    def core(self) -> dict[tuple[int, int, bytes], tuple[dict, dict]]:
        """Round one's cached roadmap core: at most one entry, ``(budget, merges, node ids as
        bytes) -> (members per region, distance matrices per region)`` (see :meth:`round_graph`)."""
        return self._core

    def interface_samples(self, k: int) -> np.ndarray:
        """The samples drawn on interface ``k`` so far, in draw order, before the oracle's check
        (the first ``budget`` of them are the ones a round of that budget has checked)."""
        return self._pool[k]

    @property
    def samples_checked(self) -> int:
        """Interface samples the oracle has checked, over every interface."""
        return int(self._drawn.sum())

    @property
    def samples_accepted(self) -> int:
        """Interface samples the oracle accepted (roadmap nodes, with duplicates counted)."""
        return sum(len(v) for v in self._samples)

    # -- sampling -------------------------------------------------------------------------------

    def _draw(self, k: int, n: int) -> np.ndarray:
        """``n`` more samples on interface ``k`` by the configured sampler."""
        F = self.library.interfaces[k]
        mode, p = self.params.sampler, self.params
        rng = self._rng.get(k)
        if rng is None:
            rng = self._rng[k] = np.random.default_rng([p.seed, k])
        if mode == "center":
            if len(self._pool[k]) == 0:
                first = np.array(F.center, dtype=float)[None]
                rest = (
                    F.polytope.sample("area", n - 1, rng)
                    if n > 1
                    else np.zeros((0, self.scene.dim))
                )
                return np.vstack([first, rest])
            return F.polytope.sample("area", n, rng)
        return F.polytope.sample(mode, n, rng, lam=p.lam)

    def ensure_samples(
        self, alive: np.ndarray, budget: int, ptc: Callable[[], bool] | None = None
    ) -> bool:
        """Validate the first ``budget`` samples of every alive interface; keep the clean ones.

        Each round draws only what it adds (pruned interfaces cost nothing more). Returns False
        when ``ptc`` fired before every alive interface had its budget.
        """
        scene = self.scene
        lo, hi = scene.bounds
        todo = np.flatnonzero(alive & (self._drawn < budget))  # what this budget adds
        if not len(todo):
            return True
        self._dirty = True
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
                    nid = len(self.nodes)
                    self._node_of[key] = nid
                    self.nodes.append(q)
                    self.node_regions.append((F.u, F.v))
                else:  # a duplicate crossing: it belongs to every region that produced it
                    self.node_regions[nid] = tuple(sorted(set(self.node_regions[nid]) | {F.u, F.v}))
                    self._merges += 1
                self._samples[k].append((int(idx), nid))
        return True

    def _fill_overlap_pools(
        self, ks: np.ndarray, budget: int, ptc: Callable[[], bool] | None
    ) -> None:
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
            X = self.overlap_chains(part, ptc)
            if X is None:  # the time ran out mid-batch: its samples are dropped, not half-kept
                return
            X = np.clip(X, lo, hi)
            by_k: dict[int, list[int]] = {}  # positions arrive in order per interface
            for c, (k, _j) in enumerate(part):
                by_k.setdefault(k, []).append(c)
            for k, rows in by_k.items():
                pool = self._pool[k]
                self._pool[k] = X[rows] if len(pool) == 0 else np.vstack([pool, X[rows]])

    def overlap_chains(
        self, part: list[tuple[int, int]], ptc: Callable[[], bool] | None = None
    ) -> np.ndarray | None:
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
        key = (m0, self._merges, ids.tobytes())  # as the engine's round one builds it
        if key not in self._core:
            members = _members(regions)
            dist = {
                r: self._region_distances(X, v)
                for r, v in members.items()
                if len(v) <= _DENSE_REGION
            }
            self._core = {key: (members, dist)}
        self._mark = _Checkpoint(
            seed=self.params.seed,
            nodes=len(self.nodes),
            node_regions=list(self.node_regions),
            samples=[len(v) for v in self._samples],
            drawn=self._drawn.copy(),
            pool=[len(v) for v in self._pool],
            merges=self._merges,
            core=dict(self._core),
            nodes_cache=dict(self._nodes_cache),
            # round one drew from the streams only if it depends on the seed (else they are fresh)
            streams={k: g.bit_generator.state for k, g in self._rng.items()}
            if self.round_one_seeded
            else {},
        )
        self._dirty = False

    @property
    def round_one_seeded(self) -> bool:
        """Whether round one's samples depend on the seed: all samplers but ``center`` with
        ``m0 = 1`` (round one is then the interfaces' Chebyshev centres)."""
        return not (self.params.sampler == "center" and self.params.m0 == 1)

    def restart(self, seed: int | None = None) -> None:
        """Go back to what :meth:`prepare` left: forget later rounds' samples and nodes and every
        edge verdict (certified or blacklisted); keep round one and its core. With ``seed``, the
        samples drawn from now on come from that seed's streams.

        Raises ``ValueError`` for a new seed when round one depends on it
        (:attr:`round_one_seeded`): a roadmap of that seed must be prepared anew.
        """
        m = self._mark
        if seed is not None:
            seed = int(seed)
            if m is not None and self.round_one_seeded and seed != m.seed:
                raise ValueError("round one's samples depend on the seed: prepare a new roadmap")
            self.params = dataclasses.replace(self.params, seed=seed)
        # the streams: as round one left them for its seed, fresh ones for another
        self._rng = {}
        if m is not None and self.params.seed == m.seed:
            for k, state in m.streams.items():
                g = self._rng[k] = np.random.Generator(np.random.PCG64())
                g.bit_generator.state = state
        if m is None or (not self._dirty and not self.edges):  # nothing drawn or judged since
            return
        self.edges = {}
        self._dirty = False
        del self.nodes[m.nodes :]
        self.node_regions = list(m.node_regions)
        self._node_of = {key: n for key, n in self._node_of.items() if n < m.nodes}
        for k, n in enumerate(m.samples):
            del self._samples[k][n:]
        for k, n in enumerate(m.pool):
            if len(self._pool[k]) > n:
                self._pool[k] = self._pool[k][:n]
        self._drawn = m.drawn.copy()
        self._merges = m.merges
        self._core = dict(m.core)
        self._nodes_cache = dict(m.nodes_cache)

    # -- rounds ---------------------------------------------------------------------------------

    def round_nodes(
        self, alive: np.ndarray, budget: int, qs: np.ndarray, qg: np.ndarray, cap: float = math.inf
    ):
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
            ids = np.array(
                sorted(
                    {n for k in np.flatnonzero(alive) for i, n in self._samples[k] if i < budget}
                ),
                dtype=np.int64,
            )
            X = np.array([self.nodes[n] for n in ids]).reshape(-1, self.scene.dim)
            if everyone:  # round one's entry (every query starts there) and the newest other
                first = self.params.m0
                self._nodes_cache = {b: v for b, v in self._nodes_cache.items() if b == first}
                self._nodes_cache[budget] = (
                    self._merges,
                    ids,
                    X,
                    [self.node_regions[n] for n in ids],
                )
        else:
            _, ids, X, regs = hit
            if not math.isfinite(cap):
                return ids, X, list(regs)
        if math.isfinite(cap) and len(ids):
            keep = np.linalg.norm(X - qs, axis=1) + np.linalg.norm(X - qg, axis=1) <= cap + 1e-12
            ids, X = ids[keep], X[keep]
        return ids, X, [self.node_regions[n] for n in ids]

    # -- round graphs and search -----------------------------------------------------------------

    def round_graph(
        self,
        X: np.ndarray,
        regions: list[tuple[Any, ...]],
        ids: np.ndarray | None = None,
        core_key: tuple[int, int, bytes] | None = None,
    ) -> tuple[dict, dict, dict]:
        """The round's roadmap: sorted member nodes per region, a lazy cache of each region's
        member-to-member distances (the searches of one round share both), and node id -> local
        index. With ``core_key`` the interface nodes' part (everything but the query's start, local
        node 0, and goal, the last) is kept across queries under that key."""
        local = _LocalIndex(np.zeros(0, dtype=np.int64) if ids is None else ids)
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

    def search(
        self,
        X: np.ndarray,
        regions: list[tuple[int, ...]],
        q_g_idx: int,
        blocked: set[tuple[int, int]],
        ids: np.ndarray,
        cost_cap: float,
        graph: tuple[dict, dict, dict] | None = None,
        weight: float = 1.0,
    ):
        """A* from local node 0 to ``q_g_idx``; nodes sharing a region are joined (Euclidean cost).

        ``graph`` is :meth:`round_graph` of ``(X, regions)`` (built here when not given).
        ``weight > 1`` (only without a ``cost_cap``, which needs exact f-values) runs weighted
        A*: the path found costs at most ``weight`` times the shortest, for fewer expansions.
        Returns the local node path and the region of each edge, or None.
        """
        members, dist, local = graph if graph is not None else self.round_graph(X, regions, ids)
        goal = X[q_g_idx]
        h = np.linalg.norm(X - goal, axis=1)
        if weight != 1.0 and not math.isfinite(cost_cap):
            h = weight * h
        N = len(X)
        g = np.full(N, math.inf)
        parent = np.full(N, -1, dtype=np.int64)
        # which of the parent's regions the best way in went through (its index in regions[parent])
        via_slot = np.zeros(N, dtype=np.int64)
        closed = np.zeros(N, dtype=bool)
        # f = g + h of the open nodes (inf: unreached or closed). The next node is its argmin:
        # the first smallest, which is the order a heap of (f, node) pops; one scan per expansion
        # instead of a push per improved node (thousands per expansion in a dense region)
        f_open = np.full(N, math.inf)
        g[0] = 0.0
        f_open[0] = h[0]
        # edges with a known non-straight cost: blacklisted (inf) or repaired (length with vias)
        special: dict[int, list[tuple[int, float]]] = {}
        for (a, b), cst in [
            *((k, math.inf) for k in blocked),
            *((k, e.cost) for k, e in self.edges.items() if e.certified and e.via),
        ]:
            la, lb_ = local.get(a), local.get(b)
            if la is not None and lb_ is not None:
                special.setdefault(la, []).append((lb_, cst))
                special.setdefault(lb_, []).append((la, cst))
        while True:
            i = int(np.argmin(f_open))
            f = f_open[i]
            if f == math.inf:
                break
            if f > cost_cap:
                return None
            closed[i] = True
            f_open[i] = math.inf
            if i == q_g_idx:
                break
            for slot, r in enumerate(regions[i]):
                cand = members[r]
                D = dist.get(r, _UNSET)
                if D is _UNSET:
                    D = dist[r] = (
                        self._region_distances(X, cand) if len(cand) <= _DENSE_REGION else None
                    )
                d = (
                    D[int(np.searchsorted(cand, i))]
                    if D is not None
                    else np.linalg.norm(X[cand] - X[i], axis=1)
                )
                new = g[i] + d  # a new array: the special costs below leave D as it is
                for j, cst in special.get(i, ()):
                    pos = int(np.searchsorted(cand, j))
                    if pos < len(cand) and cand[pos] == j:
                        new[pos] = g[i] + cst
                better = (new < g[cand]) & ~closed[cand]
                if not better.any():
                    continue
                c, nc = cand[better], new[better]
                g[c] = nc
                parent[c] = i
                via_slot[c] = slot
                f_open[c] = nc + h[c]
        if not closed[q_g_idx]:
            return None
        path, regs = [q_g_idx], []
        while path[-1] != 0:
            p = int(parent[path[-1]])
            regs.append(regions[p][int(via_slot[path[-1]])])
            path.append(p)
        return path[::-1], regs[::-1]


@dataclass(frozen=True)
class _Checkpoint:
    """What :meth:`InterfaceRoadmap.prepare` left (sizes and copies), for ``restart``."""

    seed: int
    nodes: int
    node_regions: list
    samples: list
    drawn: np.ndarray
    pool: list
    merges: int
    core: dict
    nodes_cache: dict
    streams: dict  # interface -> bit generator state of its stream


def _members(regions: list[tuple[Any, ...]]) -> dict[Any, np.ndarray]:
    """Sorted local node indices per region, from each node's region tuple."""
    by_region: dict[Any, list[int]] = {}
    for n, regs in enumerate(regions):
        for r in regs:
            by_region.setdefault(r, []).append(n)
    return {r: np.array(v, dtype=np.int64) for r, v in by_region.items()}


class _LocalIndex:
    """Node id -> local index of a round's nodes (``get`` as a dict's), by binary search: the
    searches look up only the few special edges, and a dict of every node cost ~3 ms a query."""

    def __init__(self, ids: np.ndarray) -> None:
        ids = np.asarray(ids, dtype=np.int64)
        self._order = np.argsort(ids, kind="stable")
        self._sorted = ids[self._order]

    def get(self, n: int, default: Any = None) -> Any:
        pos = int(np.searchsorted(self._sorted, n, side="right")) - 1  # the last, as a dict keeps
        if pos >= 0 and self._sorted[pos] == n:
            return int(self._order[pos])
        return default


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
