"""The GCS convex relaxation with randomised rounding (Marcucci et al. 2024, as Drake runs it).

This is what users of Drake's ``GcsTrajectoryOptimization`` run by default (path-length cost,
convex relaxation, preprocessing, rounding), written lean so that a full ~80-region 7-DOF library
fits in seconds instead of Drake's minutes and gigabytes:

Graph
    Vertices: the library's regions plus a source ``s = {q_s}`` and a target ``t = {q_g}``.
    Directed edges: both orientations of every interface, ``s → X`` for each region holding
    ``q_s``, ``X → t`` for each region holding ``q_g``.
Program (the piecewise-linear GCS: one point per region)
    Each region ``X_v`` has one point ``x_v``; edge ``(u, v)`` costs ``|x_v − x_u|`` and requires
    ``x_v ∈ X_u`` too, so the segment ``[x_u, x_v]`` lies in ``X_u``.  Its perspective carries
    ``φ_e ∈ [0, 1]`` and ``y_e ≈ φ_e x_u``, ``z_e ≈ φ_e x_v``, ``ℓ_e ≥ |z_e − y_e|`` with
    ``A_u y_e ≤ φ_e b_u``, ``A_v z_e ≤ φ_e b_v``, ``A_u z_e ≤ φ_e b_u``.  Source edges fix
    ``z = φ q_s`` (no cost), target edges fix ``z = φ q_g``.  Flow conservation
    ``Σ_in φ = Σ_out φ ≤ 1`` (degree), ``Σ_out(s) φ = 1``; spatial conservation
    ``Σ_in z = Σ_out y`` per region; two-cycle cuts ``φ_uv + φ_vu ≤ Σ_in(v) φ``.  Minimise
    ``Σ ℓ_e``.  Its optimum is a lower bound on every region path's restriction cost.  Each
    region's flow ``f_v = Σ_in φ = Σ_out φ`` is a variable of its own so that every cut touches
    three variables: the rows per region (flow, spatial conservation) are what becomes dense in
    Clarabel's LDL factor, so they are kept to ``d + 3``.
Preprocessing
    An edge can carry an integral solution only if it lies on a simple ``s``–``t`` path, i.e.
    (undirected) in the biconnected block that holds the virtual edge ``{s, t}``.  One linear-time
    depth-first search finds that block; every other edge is removed.  Drake's preprocessing asks
    the same question with one LP per edge (a relaxation of it, so it removes no more).
Rounding
    Randomised depth-first search from ``s`` over edges with ``φ > flow_tolerance``, each step
    choosing an out-edge with probability proportional to ``φ``, never revisiting a vertex,
    backtracking at dead ends; until ``max_rounded_paths`` distinct paths or
    ``max_rounding_trials`` trials.  Each path's convex restriction is solved; the cheapest wins.

The matrices are written directly as sparse triplets for Clarabel (Zero, NonNegative and
second-order cones only).  This module imports neither OMPL nor pinocchio.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import clarabel
import numpy as np
import scipy.sparse as sp

from ..geometry.clarabel import CLARABEL_TOL, ConvexStatus, clarabel_settings, convex_status
from .reference_types import (
    ReferenceResult,
    ReferenceStatus,
    RelaxationStats,
    endpoints_outside,
    no_solution,
    query_regions,
)
from .restriction import RestrictionSolver

__all__ = [
    "GCSRelaxationParams",
    "RelaxationProgram",
    "build_relaxation",
    "gcs_relaxation",
    "st_block",
]

_LOG = logging.getLogger("ompl_gcscert")


@dataclass(frozen=True)
class GCSRelaxationParams:
    """Settings of :func:`gcs_relaxation`; defaults are Drake's ``GcsTrajectoryOptimization``.

    Attributes
    ----------
    max_rounded_paths
        Distinct rounded region paths whose restrictions are solved (Drake: 5).
    max_rounding_trials
        Randomised depth-first trials at most (Drake: 100).
    flow_tolerance
        Edges with ``φ`` at or below this are ignored by rounding (Drake: 1e-5).
    preprocessing
        Remove edges that lie on no simple start–goal path before building the relaxation.
    two_cycle_cuts
        Add ``φ_uv + φ_vu ≤ Σ_in(v) φ`` for every pair of opposite edges (Marcucci et al.).
    spatial_two_cycle_cuts
        Also add their spatial form ``(x̄_v − z_uv − y_vu, f_v − φ_uv − φ_vu) ∈ cone(X_v)``
        (``x̄_v = Σ_in z``): tighter bounds, but ``m_v`` more rows per directed edge and a
        larger dense block in the factor (off by default, as in Drake).
    timeout
        Seconds for the whole query (relaxation, rounding and restrictions); the relaxation gets
        what is left as Clarabel's time limit.
    seed
        Seed of the rounding's random choices; ``None`` (default): 0 here, and the OMPL planner
        ``GCSRelaxation`` draws one from OMPL's RNG per run.
    tol
        Clarabel gap/feasibility tolerance of the relaxation and of the restrictions.
    active_set
        Solve the rounded paths' restrictions over the rows that matter (same optimum; see
        :mod:`.restriction`).  The relaxation itself always has every row.
    direct_solve_method
        Clarabel's KKT solver for the relaxation (``"qdldl"`` single-threaded, ``"faer"``
        multithreaded supernodal, or ``"auto"``).
    max_nonzeros
        Refuse (status ``solver_failed``, said why) a relaxation whose constraint matrix would
        hold more nonzeros than this, estimated from the kept edges before anything is built:
        memory, not time, is what runs out first (the 62-region 7-D panda library has 2.4 M and
        peaks at ~0.5 GB; the 252-region 14-D bimanual library would have ~136 M). 0 = no cap.
    """

    max_rounded_paths: int = 5
    max_rounding_trials: int = 100
    flow_tolerance: float = 1e-5
    preprocessing: bool = True
    two_cycle_cuts: bool = True
    spatial_two_cycle_cuts: bool = False
    timeout: float = 60.0
    seed: int | None = None
    tol: float = CLARABEL_TOL
    active_set: bool = True
    direct_solve_method: str = "qdldl"
    max_nonzeros: int = 20_000_000

    #: OMPL range suggestions of the non-boolean fields (the OMPL parameters of ``GCSRelaxation``).
    RANGES: ClassVar[dict[str, str]] = {
        "max_rounded_paths": "1:1:100",
        "max_rounding_trials": "1:1:10000",
        "flow_tolerance": "0.:0.00001:0.1",
        "timeout": "0.1:1.:3600.",
        "seed": "1:1:2147483647",
        "tol": "0.0000000001:0.0000001:0.001",
        "direct_solve_method": "qdldl,faer,auto",
        "max_nonzeros": "0:1000000:1000000000",
    }

    def __post_init__(self) -> None:
        if self.max_rounded_paths < 1 or self.max_rounding_trials < 1:
            raise ValueError("max_rounded_paths and max_rounding_trials must be at least 1")
        if not (0.0 <= self.flow_tolerance < 1.0):
            raise ValueError(f"flow_tolerance must lie in [0, 1), got {self.flow_tolerance}")
        if not self.timeout > 0.0:
            raise ValueError(f"timeout must be positive, got {self.timeout}")
        if not self.tol > 0.0:
            raise ValueError(f"tol must be positive, got {self.tol}")
        if self.direct_solve_method not in ("qdldl", "faer", "auto"):
            raise ValueError(f"unknown direct_solve_method {self.direct_solve_method!r}")


# ---------------------------------------------------------------------------------------------
# Preprocessing: the biconnected block of the virtual edge {s, t}
# ---------------------------------------------------------------------------------------------


def st_block(n_vertices: int, edges: Sequence[tuple[int, int]], s: int, t: int) -> set[int]:
    """Indices of the undirected ``edges`` lying on some simple ``s``–``t`` path.

    Adds the virtual edge ``{s, t}`` and returns the other edges of its biconnected block (two
    edges share a block iff some simple cycle holds both; a cycle through ``{s, t}`` and ``e``
    minus ``{s, t}`` is a simple ``s``–``t`` path through ``e``, and conversely).  Iterative
    Tarjan, ``O(V + E)``.
    """
    m = len(edges)
    virtual = m
    adj: list[list[tuple[int, int]]] = [[] for _ in range(n_vertices)]
    for k, (u, v) in enumerate(edges):
        adj[u].append((v, k))
        adj[v].append((u, k))
    adj[s].insert(0, (t, virtual))
    adj[t].insert(0, (s, virtual))
    disc = [-1] * n_vertices
    low = [0] * n_vertices
    disc[s] = low[s] = 0
    clock = 1
    stack: list[list[int]] = [[s, -1, 0]]  # vertex, parent edge, next adjacency index
    estack: list[int] = []
    while stack:
        frame = stack[-1]
        v, pe, it = frame
        if it < len(adj[v]):
            frame[2] = it + 1
            w, k = adj[v][it]
            if k == pe:
                continue
            if disc[w] < 0:
                estack.append(k)
                disc[w] = low[w] = clock
                clock += 1
                stack.append([w, k, 0])
            elif disc[w] < disc[v]:  # back edge to an ancestor
                estack.append(k)
                low[v] = min(low[v], disc[w])
            continue
        stack.pop()
        if not stack:
            break
        u = stack[-1][0]
        low[u] = min(low[u], low[v])
        if low[v] >= disc[u]:  # u separates the subtree of v: pop its block
            block = []
            while True:
                k = estack.pop()
                block.append(k)
                if k == pe:
                    break
            if virtual in block:
                return {k for k in block if k != virtual}
    return set()


# ---------------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RelaxationProgram:
    """Clarabel data of the relaxation and how to read flows back.

    ``edges`` are the directed region edges ``(u, v)`` (library indices); ``start`` / ``goal``
    the regions joined to ``s`` / ``t``.  Column layout: region edge ``i`` owns
    ``[φ, y (d), z (d), ℓ]`` at ``i (2d + 2)``; source edge ``j`` one ``φ`` after them; target
    edge ``j`` ``[φ, y (d), ℓ]`` after those; then one flow ``f_v`` per region in ``regions``,
    and with the spatial two-cycle cuts one aggregate point ``w_v`` (``d``) per region.
    """

    d: int
    edges: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    regions: np.ndarray
    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    cones: list

    @property
    def phi_columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Columns of ``φ`` for region, source and target edges."""
        d, E = self.d, len(self.edges)
        off_s = E * (2 * d + 2)
        off_t = off_s + len(self.start)
        return (
            np.arange(E) * (2 * d + 2),
            off_s + np.arange(len(self.start)),
            off_t + np.arange(len(self.goal)) * (d + 2),
        )


def build_relaxation(
    rows: Callable[[int], tuple[np.ndarray, np.ndarray]],
    edges: np.ndarray,
    start: np.ndarray,
    goal: np.ndarray,
    q_s: np.ndarray,
    q_g: np.ndarray,
    *,
    two_cycle_cuts: bool = True,
    spatial_two_cycle_cuts: bool = False,
) -> RelaxationProgram:
    """Assemble the relaxation (module docstring) over directed region ``edges`` ``(E, 2)``.

    ``rows(u)`` gives region ``u``'s unit rows ``(A, b)``.  Every edge's reverse must be present
    (the interface graph is symmetric).  Vertices are the regions named in ``edges``, ``start``
    and ``goal``.
    """
    d = q_s.shape[0]
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    start = np.asarray(start, dtype=np.int64)
    goal = np.asarray(goal, dtype=np.int64)
    E, Es, Et = len(edges), len(start), len(goal)
    regions = np.unique(np.concatenate([edges.ravel(), start, goal]))
    local = {int(r): i for i, r in enumerate(regions)}
    R = len(regions)
    w = 2 * d + 2
    off_s = E * w
    off_t = off_s + Es
    off_f = off_t + Et * (d + 2)
    n = off_f + R + (R * d if spatial_two_cycle_cuts else 0)
    col_phi = np.arange(E) * w
    col_y = col_phi + 1
    col_z = col_phi + 1 + d
    col_l = col_phi + 2 * d + 1
    s_phi = off_s + np.arange(Es)
    t_phi = off_t + np.arange(Et) * (d + 2)
    t_y = t_phi + 1
    t_l = t_phi + d + 1
    col_f = off_f + np.arange(R)  # flow through each region, f_v = Σ_in φ = Σ_out φ
    eye = np.arange(d)
    tail = np.array([local[int(u)] for u in edges[:, 0]], dtype=np.int64)
    head = np.array([local[int(v)] for v in edges[:, 1]], dtype=np.int64)
    s_head = np.array([local[int(v)] for v in start], dtype=np.int64)
    t_tail = np.array([local[int(u)] for u in goal], dtype=np.int64)

    R_, C_, V_ = [], [], []  # triplets, row numbers global

    def put(r: np.ndarray, c: np.ndarray, v: np.ndarray | float) -> None:
        R_.append(np.asarray(r, dtype=np.int64).ravel())
        C_.append(np.asarray(c, dtype=np.int64).ravel())
        V_.append(np.broadcast_to(np.asarray(v, dtype=float), np.shape(r)).ravel())

    # --- zero cone: source flow, in/out flow through each region, spatial conservation ------
    # The flow variables f_v keep every flow row short: the two-cycle cuts below then touch three
    # variables each instead of a whole in-star, which keeps Clarabel's LDL factor sparse.
    put(np.zeros(Es), s_phi, 1.0)
    r_in = 1 + np.arange(R)
    put(r_in[head], col_phi, 1.0)
    put(r_in[s_head], s_phi, 1.0)
    put(r_in, col_f, -1.0)
    r_out = 1 + R + np.arange(R)
    put(r_out[tail], col_phi, 1.0)
    put(r_out[t_tail], t_phi, 1.0)
    put(r_out, col_f, -1.0)
    # Spatial conservation Σ_in z = Σ_out y, d rows per region.  With the spatial two-cycle cuts
    # the aggregate point w_v = Σ_in z = Σ_out y becomes a variable (the cuts then stay short);
    # otherwise it is left out: every row per region joins the dense region-level block of the
    # LDL factor, whose cost grows with the cube of their number.
    r_sp = 1 + 2 * R + np.arange(R)[:, None] * d + eye  # (R, d)
    put(r_sp[head], col_z[:, None] + eye, 1.0)
    put(r_sp[s_head], np.repeat(s_phi[:, None], d, axis=1), np.tile(q_s, (Es, 1)))
    if spatial_two_cycle_cuts:
        col_w = off_f + R + np.arange(R)[:, None] * d + eye  # (R, d)
        put(r_sp, col_w, -1.0)  # Σ_in z − w_v = 0
        r_sp = r_sp + R * d  # Σ_out y − w_v = 0
        put(r_sp[tail], col_y[:, None] + eye, 1.0)
        put(r_sp[t_tail], t_y[:, None] + eye, 1.0)
        put(r_sp, col_w, -1.0)
        m_zero = 1 + 2 * R + 2 * R * d
    else:
        put(r_sp[tail], col_y[:, None] + eye, -1.0)
        put(r_sp[t_tail], t_y[:, None] + eye, -1.0)
        m_zero = 1 + 2 * R + R * d
    b_parts = [np.concatenate([[1.0], np.zeros(m_zero - 1)])]

    # --- nonnegative cone -------------------------------------------------------------------
    r0 = m_zero
    all_phi = np.concatenate([col_phi, s_phi, t_phi])
    put(r0 + np.arange(all_phi.size), all_phi, -1.0)  # φ >= 0
    r0 += all_phi.size
    b_parts.append(np.zeros(all_phi.size))
    put(r0 + np.arange(R), col_f, 1.0)  # degree: f_v <= 1
    r0 += R
    b_parts.append(np.ones(R))
    key = {(int(u), int(v)): i for i, (u, v) in enumerate(edges)}
    rev = np.array([key[(int(v), int(u))] for u, v in edges], dtype=np.int64).reshape(-1)
    if two_cycle_cuts and E:
        # φ_uv + φ_vu <= f_v for each edge (u, v).
        rr = r0 + np.arange(E)
        put(rr, col_phi, 1.0)
        put(rr, col_phi[rev], 1.0)
        put(rr, col_f[head], -1.0)
        r0 += E
        b_parts.append(np.zeros(E))
    # perspective polytope rows
    nz_cache: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}

    def nz(u: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if u not in nz_cache:
            A, b = rows(u)
            r, c = np.nonzero(A)
            nz_cache[u] = (r, c, A[r, c], np.asarray(b, dtype=float))
        return nz_cache[u]

    def persp(r0: int, u: int, cols_x: int, col_phi_: int) -> int:
        r, c, v, b = nz(u)
        put(r0 + r, cols_x + c, v)
        put(r0 + np.arange(b.size), np.full(b.size, col_phi_), -b)
        return r0 + b.size

    for i, (u, v) in enumerate(edges):
        u, v = int(u), int(v)
        r0 = persp(r0, u, int(col_y[i]), int(col_phi[i]))
        r0 = persp(r0, u, int(col_z[i]), int(col_phi[i]))
        r0 = persp(r0, v, int(col_z[i]), int(col_phi[i]))
    for j, u in enumerate(goal):
        r0 = persp(r0, int(u), int(t_y[j]), int(t_phi[j]))
    if spatial_two_cycle_cuts and E:
        # (w_v − z_uv − y_vu, f_v − φ_uv − φ_vu) in the cone of X_v, for each edge (u, v).
        for i in range(E):
            v, j = int(edges[i, 1]), int(rev[i])
            r, c, val, bv = nz(v)
            hv = int(head[i])
            for cols_x, sign in ((col_w[hv], 1.0), (col_z[i] + eye, -1.0), (col_y[j] + eye, -1.0)):
                put(r0 + r, cols_x[c], sign * val)
            rr = r0 + np.arange(bv.size)
            put(rr, np.full(bv.size, col_f[hv]), -bv)
            put(rr, np.full(bv.size, col_phi[i]), bv)
            put(rr, np.full(bv.size, col_phi[j]), bv)
            r0 += bv.size
    m_nonneg = r0 - m_zero
    b_parts.append(np.zeros(r0 - sum(p.size for p in b_parts)))

    # --- second-order cones: (ℓ, z − y) and (ℓ, φ q_g − y) -----------------------------------
    base = r0 + np.arange(E) * (d + 1)
    put(base, col_l, -1.0)
    put(base[:, None] + 1 + eye, col_z[:, None] + eye, -1.0)
    put(base[:, None] + 1 + eye, col_y[:, None] + eye, 1.0)
    r0 += E * (d + 1)
    base = r0 + np.arange(Et) * (d + 1)
    put(base, t_l, -1.0)
    put(base[:, None] + 1 + eye, np.repeat(t_phi[:, None], d, axis=1), np.tile(-q_g, (Et, 1)))
    put(base[:, None] + 1 + eye, t_y[:, None] + eye, 1.0)
    r0 += Et * (d + 1)
    b_parts.append(np.zeros((E + Et) * (d + 1)))

    A = sp.csc_matrix((np.concatenate(V_), (np.concatenate(R_), np.concatenate(C_))), shape=(r0, n))
    A.sum_duplicates()
    A.eliminate_zeros()
    q = np.zeros(n)
    q[col_l] = 1.0
    q[t_l] = 1.0
    cones = [clarabel.ZeroConeT(m_zero), clarabel.NonnegativeConeT(m_nonneg)]
    cones += [clarabel.SecondOrderConeT(d + 1)] * (E + Et)
    return RelaxationProgram(
        d, edges, start, goal, regions, sp.csc_matrix((n, n)), q, A, np.concatenate(b_parts), cones
    )


# ---------------------------------------------------------------------------------------------
# Rounding
# ---------------------------------------------------------------------------------------------


def _round(
    prog: RelaxationProgram,
    phi: np.ndarray,
    params: GCSRelaxationParams,
    rng: np.random.Generator,
) -> tuple[list[tuple[int, ...]], int]:
    """Distinct region paths by randomised depth-first search on the flows (module doc)."""
    c_r, c_s, c_t = prog.phi_columns
    tol = params.flow_tolerance
    SRC, TGT = -1, -2
    out: dict[int, list[tuple[int, float]]] = {}
    for (u, v), f in zip(prog.edges, phi[c_r]):
        if f > tol:
            out.setdefault(int(u), []).append((int(v), float(f)))
    for v, f in zip(prog.start, phi[c_s]):
        if f > tol:
            out.setdefault(SRC, []).append((int(v), float(f)))
    for u, f in zip(prog.goal, phi[c_t]):
        if f > tol:
            out.setdefault(int(u), []).append((TGT, float(f)))
    paths: list[tuple[int, ...]] = []
    trials = 0
    while len(paths) < params.max_rounded_paths and trials < params.max_rounding_trials:
        trials += 1
        visited = {SRC}
        path = [SRC]
        while path and path[-1] != TGT:
            cand = [(v, f) for v, f in out.get(path[-1], ()) if v not in visited]
            if not cand:
                path.pop()
                continue
            p = np.array([f for _, f in cand])
            v = cand[int(rng.choice(len(cand), p=p / p.sum()))][0]
            visited.add(v)
            path.append(v)
        if path:
            seq = tuple(path[1:-1])
            if seq not in paths:
                paths.append(seq)
    return paths, trials


# ---------------------------------------------------------------------------------------------
# The query
# ---------------------------------------------------------------------------------------------


def _graph(library: Any, start: np.ndarray, goal: np.ndarray, preprocessing: bool):
    """Directed region edges, start and goal regions kept, and how many edges were removed."""
    und = [(int(F.u), int(F.v)) for F in library.interfaces]
    start = np.asarray(start, dtype=np.int64)
    goal = np.asarray(goal, dtype=np.int64)
    kept_und = und
    if preprocessing:
        N = len(library.regions)
        S, T = N, N + 1
        n_u, n_s = len(und), len(start)
        aux = und + [(S, int(r)) for r in start] + [(int(r), T) for r in goal]
        keep = st_block(N + 2, aux, S, T)
        kept_und = [und[k] for k in sorted(keep) if k < n_u]
        start = np.array([r for j, r in enumerate(start) if n_u + j in keep], dtype=np.int64)
        goal = np.array([r for j, r in enumerate(goal) if n_u + n_s + j in keep], dtype=np.int64)
    edges = np.array([e for u, v in kept_und for e in ((u, v), (v, u))], dtype=np.int64)
    return edges.reshape(-1, 2), start, goal, 2 * (len(und) - len(kept_und))


def gcs_relaxation(
    library: Any,
    q_s: Any,
    q_g: Any,
    params: GCSRelaxationParams | None = None,
    *,
    should_stop: Callable[[], bool] | None = None,
    solver: RestrictionSolver | None = None,
) -> ReferenceResult:
    """Solve one query by the GCS convex relaxation and rounding (module docstring).

    Parameters
    ----------
    library
        A :class:`~ompl_gcscert.regions.library.RegionLibrary` (regions and interfaces are used as they
        are; nothing is collision-checked).
    q_s, q_g
        Start and goal configurations ``(d,)``.
    params
        :class:`GCSRelaxationParams`; the defaults when None.
    should_stop
        Polled between steps and at every interior-point iteration of the relaxation (an OMPL
        termination condition fits); True ends the query with status ``timeout``.
    solver
        A :class:`RestrictionSolver` over ``library.regions`` to reuse (its counters are reset).

    Returns
    -------
    ReferenceResult
        ``lower_bound`` is the relaxation optimum; ``relaxation`` holds its facts.
    """
    params = params or GCSRelaxationParams()
    t0 = time.perf_counter()
    deadline = t0 + params.timeout
    qs, qg, start, goal = query_regions(library, q_s, q_g)
    d = qs.shape[0]

    def stop() -> bool:
        return time.perf_counter() >= deadline or bool(should_stop is not None and should_stop())

    outside = endpoints_outside(start, goal, d, t0)
    if outside is not None:
        return outside
    if solver is None:
        solver = RestrictionSolver(library.regions, tol=params.tol, active_set=params.active_set)
    solver.reset_counters()

    tp = time.perf_counter()
    edges, start_k, goal_k, removed = _graph(library, start, goal, params.preprocessing)
    t_pre = time.perf_counter() - tp
    if start_k.size == 0 or goal_k.size == 0:
        return no_solution(
            ReferenceStatus.UNREACHABLE,
            "no region path joins the start's regions to the goal's",
            d,
            t0,
            time.perf_counter(),
        )

    if params.max_nonzeros > 0:
        nz = solver.region_nonzeros
        est = int(np.sum(2 * nz[edges[:, 0]] + nz[edges[:, 1]])) if len(edges) else 0
        if est > params.max_nonzeros:
            return no_solution(
                ReferenceStatus.SOLVER_FAILED,
                f"the relaxation would hold ~{est / 1e6:.0f} M nonzeros over {len(edges)} directed "
                f"edges (max_nonzeros {params.max_nonzeros / 1e6:.0f} M): too large to build here",
                d,
                t0,
                time.perf_counter(),
            )

    tb = time.perf_counter()
    prog = build_relaxation(
        solver.rows,
        edges,
        start_k,
        goal_k,
        qs,
        qg,
        two_cycle_cuts=params.two_cycle_cuts,
        spatial_two_cycle_cuts=params.spatial_two_cycle_cuts,
    )
    t_build = time.perf_counter() - tb
    remaining = deadline - time.perf_counter()
    if remaining <= 0 or (should_stop is not None and should_stop()):
        return no_solution(
            ReferenceStatus.TIMEOUT,
            "time ran out before the relaxation",
            d,
            t0,
            time.perf_counter(),
        )
    settings = clarabel_settings(
        params.tol, time_limit=remaining, method=params.direct_solve_method
    )
    ts = time.perf_counter()
    relax = clarabel.DefaultSolver(prog.P, prog.q, prog.A, prog.b, prog.cones, settings)
    if should_stop is not None:
        relax.set_termination_callback(lambda _info: bool(should_stop()))
    sol = relax.solve()
    t_solve = time.perf_counter() - ts
    info = relax.get_info()
    status = convex_status(sol.status)
    lb = float(min(sol.obj_val, sol.obj_val_dual)) if status is ConvexStatus.OPTIMAL else math.nan
    stats = {
        "status": str(sol.status),
        "cost": lb,
        "primal_cost": float(sol.obj_val) if status is ConvexStatus.OPTIMAL else math.nan,
        "edges": len(edges),
        "edges_removed": removed,
        "regions": len(prog.regions),
        "variables": prog.A.shape[1],
        "constraints": prog.A.shape[0],
        "nonzeros": prog.A.nnz,
        "factor_nonzeros": int(info.linsolver.nnzL),
        "iterations": int(sol.iterations),
        "build_time": t_build,
        "solve_time": t_solve,
        "preprocessing_time": t_pre,
    }
    _LOG.debug(
        "GCS relaxation: %s, %d edges (%d removed), %d x %d, nnz %d, %.2f s, cost %.6g",
        sol.status,
        len(edges),
        removed,
        prog.A.shape[0],
        prog.A.shape[1],
        prog.A.nnz,
        t_solve,
        lb,
    )

    def counters(**extra: Any) -> dict[str, Any]:
        return {
            "socps": solver.socps + 1,
            "solver_time": solver.solver_time + t_solve,
            "lower_bound": lb,
            **extra,
        }

    if status is not ConvexStatus.OPTIMAL:
        if str(sol.status) in ("MaxTime", "CallbackTerminated"):
            return no_solution(
                ReferenceStatus.TIMEOUT,
                f"the relaxation stopped ({sol.status})",
                d,
                t0,
                time.perf_counter(),
                **counters(relaxation=RelaxationStats(**stats)),
            )
        if status is ConvexStatus.INFEASIBLE:
            return no_solution(
                ReferenceStatus.UNREACHABLE,
                "the relaxation is infeasible: no region path joins start and goal",
                d,
                t0,
                time.perf_counter(),
                **counters(relaxation=RelaxationStats(**stats)),
            )
        return no_solution(
            ReferenceStatus.SOLVER_FAILED,
            f"Clarabel ended the relaxation with {sol.status}",
            d,
            t0,
            time.perf_counter(),
            **counters(relaxation=RelaxationStats(**stats)),
        )

    paths, trials = _round(prog, np.asarray(sol.x), params, np.random.default_rng(params.seed or 0))
    stats.update(rounding_trials=trials, rounded_paths=len(paths))
    rstats = RelaxationStats(**stats)
    best = None
    for seq in paths:
        if stop():
            break
        r = solver.restriction(seq, qs, qg, end_in_last=True)
        if r.status is ConvexStatus.OPTIMAL and (best is None or r.cost < best[1].cost):
            best = (seq, r)
    now = time.perf_counter()
    if best is None:
        if stop():
            return no_solution(
                ReferenceStatus.TIMEOUT,
                "time ran out while rounding",
                d,
                t0,
                now,
                **counters(relaxation=rstats),
            )
        return no_solution(
            ReferenceStatus.SOLVER_FAILED,
            f"rounding gave {len(paths)} paths in {trials} trials and none solved",
            d,
            t0,
            now,
            **counters(relaxation=rstats),
        )
    seq, r = best
    return ReferenceResult(
        status=ReferenceStatus.SOLVED,
        reason=f"best of {len(paths)} rounded paths ({trials} trials)",
        waypoints=r.waypoints,
        cost=r.cost,
        region_sequence=tuple(int(u) for u in seq),
        lower_bound=lb,
        socps=solver.socps + 1,
        solve_time=now - t0,
        solver_time=solver.solver_time + t_solve,
        relaxation=rstats,
    )
