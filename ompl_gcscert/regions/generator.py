"""An IRIS-ZO-style region generator on a scene's collision oracle, and its Executor fan-out.

The grower follows Drake's ``IrisZo`` (Werner et al., *Faster Algorithms for Growing
Collision-Free Convex Polytopes in Robot Configuration Space*, 2024): alternate a
*separating-planes* step (sample the polytope, bisect towards the collisions found, add planes
tangent to the current ellipsoid) with an *ellipsoid* step (the maximum-volume inscribed
ellipsoid of the polytope). A round accepts the polytope when a batch of uniform samples is
clean enough for the probabilistic contract "colliding fraction ≤ ε with confidence 1 − δ";
when the round cap is reached first, the region is kept and marked *unfinished*: that is the
shipped behaviour whose residual the paper measures.

Where this implementation deviates from Drake, and why, is listed in ``docs/generator.md``. In short:
the seed is kept strictly inside every plane by construction (Drake's containment-point rule with
a strict margin); the volume stop is the plain relative change (no absolute threshold, no
``1e-6`` regulariser, both of which depend on units and dimension); the bisection is lazy
(only the candidates that can still become one of the ≤ 10 planes of a round are bisected,
which places exactly the planes the eager version places); a failing test stops checking
once it has both failed and collected ``num_particles`` collisions (again the same planes).

Units: configurations in rad (revolute) or m (prismatic); every length parameter below is in
those units; times in seconds.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..geometry.polytope import HPolytope
from ..options import parse_assignments, settings_from_strings

log = logging.getLogger("ompl_gcscert")

__all__ = [
    "FastChecker",
    "GeneratorParams",
    "GrownRegion",
    "Growth",
    "RegionCheckpoint",
    "RegionStatus",
    "StopReason",
    "grow_from",
    "grow_library",
    "grow_region",
    "limit_worker_threads",
    "scene_from_token",
    "scene_token",
    "test_samples",
]


# ----------------------------------------------------------------------------------------------
# parameters


@dataclass(frozen=True)
class GeneratorParams:
    """Settings of the IRIS-ZO-style grower. Defaults are Drake's ``IrisZoOptions`` defaults,
    except two sampling budgets chosen for speed (``mixing_steps``, ``failed_round_particles``;
    Drake's values are 50 and ``num_particles``; see ``docs/generator.md`` for the measured effect).

    Attributes
    ----------
    num_particles : int
        At most this many colliding samples per round are bisected and considered for planes
        (Drake ``num_particles``, 1000).
    tau : float
        Decision threshold of the unadaptive test, in (0, 1) (Drake ``tau``, 0.5). A round passes
        when at most ``(1 - tau) * epsilon * N`` of its ``N`` samples collide.
    delta : float
        Admissible probability that an accepted region's colliding fraction exceeds ``epsilon``
        (Drake ``delta``, 0.05), spread over outer iterations and rounds.
    epsilon : float
        Admissible colliding fraction of a region's volume (Drake ``epsilon``, 0.01).
    max_iterations : int
        Outer iterations (ellipsoid steps) at most (Drake ``max_iterations``, 3).
    max_iterations_separating_planes : int
        Rounds of the separating-planes step per outer iteration at most (Drake, 20).
    max_separating_planes_per_iteration : int
        Planes added per round at most (Drake, 10).
    bisection_steps : int
        Halvings between the ellipsoid centre and a colliding sample (Drake ``bisection_steps``,
        10).
    configuration_space_margin : float
        Distance (rad / m) each plane keeps from the collision it excludes (Drake, 0.01).
    mixing_steps : int
        Hit-and-run steps between consecutive samples of one chain (Drake: 50; here 20, since
        the chains continue across rounds and are past burn-in).
    relative_termination_threshold : float
        Stop when the ellipsoid volume grows by at most this fraction between outer iterations
        (Drake, 1e-3); negative disables.
    termination_threshold : float
        Stop when the ellipsoid volume (rad^d) grows by at most this much; Drake's default is
        0.02, which in 7 or 14 dimensions stops every region after one outer iteration, so it is
        disabled (negative) here.
    remove_all_collisions_possible : bool
        Also place planes against the few collisions of a passing round (Drake, true).
    initial_radius : float
        Radius (rad / m) of the starting ball E at the seed.
    sampling_chains : int
        Parallel hit-and-run chains (Drake runs one chain per thread with
        ``sample_particles_in_parallel``); samples of one chain are ``mixing_steps`` apart, and
        chains continue from round to round (a chain cut off by new planes restarts at a random
        surviving one).
    check_threads : int
        Threads of pinocchio's broadphase pool for batched checks (no effect on results).
    failed_round_particles : int
        A round whose test has already failed stops drawing samples once it holds this many
        colliding particles for its planes (capped by ``num_particles``). Drake draws all N
        samples and keeps up to ``num_particles`` (set this to ``num_particles`` for that); 300
        keeps the plane choice close while drawing a fraction of the samples.
    """

    num_particles: int = 1000
    tau: float = 0.5
    delta: float = 0.05
    epsilon: float = 0.01
    max_iterations: int = 3
    max_iterations_separating_planes: int = 20
    max_separating_planes_per_iteration: int = 10
    bisection_steps: int = 10
    configuration_space_margin: float = 0.01
    mixing_steps: int = 20
    relative_termination_threshold: float = 1e-3
    termination_threshold: float = -1.0
    remove_all_collisions_possible: bool = True
    initial_radius: float = 0.01
    sampling_chains: int = 256
    check_threads: int = 1
    failed_round_particles: int = 300

    def __post_init__(self) -> None:
        ints = {
            "num_particles": 1,
            "max_iterations": 1,
            "max_iterations_separating_planes": 1,
            "max_separating_planes_per_iteration": 1,
            "bisection_steps": 1,
            "mixing_steps": 1,
            "sampling_chains": 1,
            "check_threads": 1,
            "failed_round_particles": 1,
        }
        for name, low in ints.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
        for name in ("tau", "delta", "epsilon"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 < float(v) < 1.0):
                raise ValueError(f"{name} must lie in (0, 1), got {v!r}")
        for name in ("configuration_space_margin", "initial_radius"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0 (rad / m), got {v!r}")
        for name in ("relative_termination_threshold", "termination_threshold"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"{name} must be a finite number, got {v!r}")
        if not isinstance(self.remove_all_collisions_possible, bool):
            raise TypeError("remove_all_collisions_possible must be true or false")

    def replace(self, **changes: Any) -> GeneratorParams:
        """A copy with some fields changed (validated)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise ValueError(
                f"unknown generator parameter(s) {sorted(unknown)}; known: {self.names()}"
            )
        return dataclasses.replace(self, **changes)

    @classmethod
    def names(cls) -> list[str]:
        """Field names."""
        return [f.name for f in dataclasses.fields(cls)]

    def with_strings(self, items: Sequence[str]) -> GeneratorParams:
        """A copy with ``key=value`` strings applied (the command line's ``--params``)."""
        pairs = parse_assignments(items, "generator parameter")
        changes = settings_from_strings(type(self), pairs, "generator parameter")
        return self.replace(**changes)

    def test_delta(self, iteration: int, round_: int) -> float:
        """δ_k of round ``round_`` (1-based) in outer iteration ``iteration`` (0-based)."""
        if self.max_iterations == 1:
            d_i = self.delta
        else:
            d_i = self.delta * 6.0 / (math.pi**2 * (iteration + 1) ** 2)
        return d_i * 6.0 / (math.pi**2 * round_**2)


def test_samples(epsilon: float, delta: float, tau: float) -> int:
    """N = ⌈2 ln(1/δ) / (τ² ε)⌉: samples of the unadaptive test (Werner et al., Definition 1)."""
    return math.ceil(2.0 * math.log(1.0 / delta) / (tau * tau * epsilon))


test_samples.__test__ = False  # not a pytest test


class RegionStatus(str, enum.Enum):
    """Whether the final polytope's round passed the probabilistic test."""

    ACCEPTED = "accepted"
    UNFINISHED = "unfinished"


class StopReason(str, enum.Enum):
    """Why the outer loop ended."""

    VOLUME = "volume"  # small relative (or absolute) volume change of the ellipsoid
    ITERATIONS = "iterations"  # the outer iteration cap
    CENTER_IN_COLLISION = "center_in_collision"  # the new ellipsoid centre collides
    MVIE_FAILED = "mvie_failed"  # the ellipsoid program failed (kept the last polytope)


@dataclass(frozen=True, eq=False)
class GrownRegion:
    """One grown region and how it was grown.

    Attributes
    ----------
    polytope : HPolytope
        The region ``{q : A q <= b}`` (rad / m); contains ``seed``.
    seed : (d,) array
        The seed configuration.
    status : RegionStatus
        ``ACCEPTED`` if the round that finished the final polytope passed its test,
        ``UNFINISHED`` if it hit ``max_iterations_separating_planes`` first.
    iterations : int
        Outer iterations run.
    rounds : int
        Separating-planes rounds run, over all outer iterations.
    samples : int
        Hit-and-run samples drawn.
    planes : int
        Planes of the final polytope (rows beyond the joint-limit box).
    checks : int
        Collision checks (test samples, bisection, ellipsoid centres).
    time : float
        Wall time (s).
    check_time : float
        Part of ``time`` spent in the collision oracle (s).
    sample_time : float
        Part of ``time`` spent in hit-and-run sampling (s).
    ellipsoid_time : float
        Part of ``time`` spent in the maximum-volume ellipsoid programs (s).
    stop : StopReason
        Why the outer loop ended.
    tests : tuple of bool
        Whether each outer iteration's separating-planes step ended with a passing test.
    last_fraction : float
        Colliding fraction of the last test's samples.
    name : str
        The seed's name ("" if none).
    """

    polytope: HPolytope = field(repr=False)
    seed: np.ndarray = field(repr=False)
    status: RegionStatus
    iterations: int
    rounds: int
    samples: int
    planes: int
    checks: int
    time: float
    check_time: float
    sample_time: float
    ellipsoid_time: float
    stop: StopReason
    tests: tuple[bool, ...]
    last_fraction: float
    name: str = ""

    @property
    def accepted(self) -> bool:
        """Whether the region passed its final test."""
        return self.status is RegionStatus.ACCEPTED

    def to_meta(self) -> dict[str, Any]:
        """JSON-friendly record (the library's per-region metadata)."""
        return {
            "seed": [float(x) for x in self.seed],
            "name": self.name,
            "status": self.status.value,
            "iterations": self.iterations,
            "rounds": self.rounds,
            "samples": self.samples,
            "planes": self.planes,
            "checks": self.checks,
            "time": round(self.time, 4),
            "check_time": round(self.check_time, 4),
            "sample_time": round(self.sample_time, 4),
            "ellipsoid_time": round(self.ellipsoid_time, 4),
            "stop": self.stop.value,
            "tests": list(self.tests),
            "last_fraction": self.last_fraction,
        }


# ----------------------------------------------------------------------------------------------
# the oracle, batched


def limit_worker_threads() -> None:
    """Once per worker process: the package's BLAS thread setting (libraries loaded since import)."""
    if getattr(limit_worker_threads, "done", False):
        return
    limit_worker_threads.done = True  # type: ignore[attr-defined]
    from ..threads import apply_default

    apply_default()


#: Excursions beyond the joint bounds (rad / m) that the batched checker clips instead of rejecting.
BOUNDS_TOL = 1e-6


class FastChecker:
    """Boolean collision checks of configuration batches through pinocchio's broadphase pool.

    Same geometry, pairs and broadphase as :meth:`Scene.is_valid_batch` (and the same answers),
    without a Python loop per configuration. Configurations more than ``BOUNDS_TOL`` outside the
    joint bounds count as invalid, as in the scene; smaller excursions (the float32 round-off of
    a hit-and-run step, ≲ 1e-7) are clipped onto the bounds. Counts checks and oracle time, and adds to ``scene.counters.valid_checks``.
    """

    def __init__(self, scene: Any, threads: int = 1) -> None:
        import pinocchio as pin

        self.scene = scene
        self.threads = int(threads)
        self._pin = pin
        self._pool = pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(
            scene.model, scene.geom_model, self.threads
        )
        self.lo, self.hi = (np.asarray(x, dtype=float) for x in scene.bounds)
        self.checks = 0
        self.time = 0.0

    def free(self, Q: np.ndarray) -> np.ndarray:
        """Collision-free flags of the rows of ``Q`` (n, dim)."""
        t0 = time.perf_counter()
        Q = np.asarray(Q, dtype=float)
        if Q.ndim == 1:
            Q = Q[None, :]
        n = Q.shape[0]
        out = np.zeros(n, dtype=bool)
        if n:
            idx, hit = batched_collisions(self._pin, self.threads, self._pool, Q, self.lo, self.hi)
            out[idx] = ~hit
            self.checks += n
            self.scene.counters.valid_checks += n
        self.time += time.perf_counter() - t0
        return out


def batched_collisions(
    pin: Any, threads: int, pool: Any, Q: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The rows of ``Q`` (n, dim) inside the bounds (to ``BOUNDS_TOL``; the others are invalid)
    and which of them collide, checked by pinocchio's parallel broadphase ``pool``."""
    idx = np.flatnonzero(np.all((Q >= lo - BOUNDS_TOL) & (Q <= hi + BOUNDS_TOL), axis=1))
    if not idx.size:
        return idx, np.zeros(0, dtype=bool)
    QT = np.asfortranarray(np.clip(Q[idx], lo, hi).T)
    hit = np.asarray(pin.computeCollisionsInParallel(threads, pool, QT, True, False), dtype=bool)
    return idx, hit


_LOCAL = threading.local()  # checkers are per thread: pinocchio pools are not shared safely


def _checker_for(scene: Any, threads: int) -> FastChecker:
    cache = getattr(_LOCAL, "checkers", None)
    if cache is None:
        cache = _LOCAL.checkers = {}
    hit = cache.get(id(scene))
    if hit is None or hit.scene is not scene or hit.threads != threads:
        hit = cache[id(scene)] = FastChecker(scene, threads)
    return hit


# ----------------------------------------------------------------------------------------------
# hit-and-run in {x : G x <= h}


class _HitAndRun:
    """``K`` hit-and-run chains with isotropic directions in ``{x : G x <= h}`` (unit rows).

    Each :meth:`emit` advances every chain by ``mixing`` steps and returns the ``K`` current
    points. Positions are float64; directions, row rates and slacks are float32 (the chord of a
    step is exact to ~1e-7 of its length; slacks are recomputed in float64 at every emission and
    clamped positive, so points stay inside up to that round-off). The directions of up to 10
    steps are drawn at once and mapped to row rates by one matrix product.
    """

    _BLOCK = 10

    def __init__(
        self,
        G: np.ndarray,
        h: np.ndarray,
        Y0: np.ndarray,
        mixing: int,
        rng: np.random.Generator,
    ) -> None:
        self.h = np.asarray(h, dtype=float)
        self.GT = np.ascontiguousarray(np.asarray(G, dtype=float).T)
        self.GT32 = self.GT.astype(np.float32)
        self.Y = np.array(Y0, dtype=float)
        self.K, self.mixing, self.rng = len(self.Y), int(mixing), rng
        m = self.GT.shape[1]
        self._W = np.empty((self.K, m), dtype=np.float32)
        self._hi = np.empty(self.K, dtype=np.float32)
        self._lo = np.empty(self.K, dtype=np.float32)
        self.time = 0.0

    def emit(self) -> np.ndarray:
        t0 = time.perf_counter()
        rng, K, Y, W, hi, lo = self.rng, self.K, self.Y, self._W, self._hi, self._lo
        d, m = self.GT.shape
        S = (self.h - Y @ self.GT).astype(np.float32)
        tiny = np.float32(1e-30)
        low = np.empty(S.shape, dtype=bool)
        np.less(S, tiny, out=low)
        np.copyto(S, tiny, where=low)  # = np.maximum(S, tiny), which is ~4x slower in float32
        left = self.mixing
        while left > 0:
            nb = min(self._BLOCK, left)
            Z = rng.standard_normal((nb * K, d), dtype=np.float32)
            GU = (Z @ self.GT32).reshape(nb, K, m)
            Z = Z.reshape(nb, K, d)
            R = rng.random((nb, K), dtype=np.float32)
            for s in range(nb):
                g = GU[s]
                np.divide(g, S, out=W)  # sign of g (S > 0): t_hi = 1 / max, t_lo = 1 / min
                W.max(axis=1, out=hi)
                W.min(axis=1, out=lo)
                np.reciprocal(hi, out=hi)
                np.reciprocal(lo, out=lo)
                t = lo + (hi - lo) * R[s]
                Y += t[:, None] * Z[s]
                g *= t[:, None]
                S -= g
                np.less(S, tiny, out=low)
                np.copyto(S, tiny, where=low)
            left -= nb
        self.time += time.perf_counter() - t0
        return Y.copy()


# ----------------------------------------------------------------------------------------------
# one region


class RegionGrower:
    """State of one region's growth: the machinery of :func:`grow_region` and of the library
    refinement (public for it and for tests that check its steps: :meth:`plane`,
    :meth:`bisect_and_place`, :meth:`separating_planes`).

    ``checker`` replaces the scene's batched oracle (anything with ``free(Q)``, ``checks`` and
    ``time`` like :class:`FastChecker`): the refinement counts only the collisions a change of
    the scene added. ``seed`` is the point every plane keeps strictly inside. ``normal``, when
    given, proposes the direction of the plane against a collision ``q``:
    ``normal(q, c, ATA) -> (dim,) array or None`` (None or zero: the generator's own, the
    ellipsoid's gradient ``ATA (q − c)``); the margin and the seed's slack are kept as for the
    generator's own direction.
    """

    def __init__(
        self,
        scene: Any,
        seed: np.ndarray,
        params: GeneratorParams,
        rng: np.random.Generator,
        *,
        checker: Any = None,
        normal: Any = None,
    ) -> None:
        self.scene, self.seed, self.p, self.rng = scene, seed, params, rng
        self.normal = normal
        self.checker = checker if checker is not None else _checker_for(scene, params.check_threads)
        lo, hi = (np.asarray(x, dtype=float) for x in scene.bounds)
        self.box = HPolytope.from_box(lo, hi)
        self.samples = 0
        self.sample_time = 0.0
        self.chains: np.ndarray | None = None  # hit-and-run chain positions, kept between rounds
        # (polytope, samples, free flags): uniform samples of a start polytope and the checker's
        # answers, drawn already (the refinement's screen); see separating_planes
        self.known: tuple[HPolytope, np.ndarray, np.ndarray] | None = None
        self.checks0 = self.checker.checks
        self.time0 = self.checker.time

    # -- the plane against one collision ---------------------------------------------------------

    def plane(self, q: np.ndarray, c: np.ndarray, ATA: np.ndarray) -> tuple[np.ndarray, float]:
        """Plane ``a x <= b`` excluding ``q``: tangent to E at q's level set, margin m.

        If that plane would leave the seed within ``2 m`` of it (or beyond it), the margin
        shrinks to half the seed's gap, and if the seed lies on q's side the normal becomes
        ``q - seed`` (Drake's containment-point face): the seed keeps slack ≥ min(m, gap / 2).
        """
        g = None if self.normal is None else self.normal(q, c, ATA)
        if g is None or not np.any(g):
            g = ATA @ (q - c)
        a = g / np.linalg.norm(g)
        gap = float(a @ (q - self.seed))
        if gap <= 0.0:
            a = q - self.seed
            gap = float(np.linalg.norm(a))
            a = a / gap
        return a, float(a @ q) - min(self.p.configuration_space_margin, 0.5 * gap)

    # -- the separating-planes step ------------------------------------------------------------

    def bisect_and_place(
        self, Pc: np.ndarray, c: np.ndarray, ATA: np.ndarray
    ) -> tuple[list[np.ndarray], list[float]]:
        """Planes against the colliding particles ``Pc``, exactly as the eager procedure places them.

        Eager (Drake): bisect every particle ``bisection_steps`` times between c (free) and p,
        sort the near-boundary collisions q by ellipsoid distance, and walk the list adding a
        plane for each q no earlier plane of this round excludes, ≤ max planes. Lazy (here): q
        is ``c + t (p - c)`` with t in an interval that halves per step; its distance is
        ``t² e_p``. A particle is bisected further only while its lower bound can still undercut
        the smallest upper bound, and dropped once every possible q in its interval is excluded.
        """
        p = self.p
        S = p.bisection_steps
        unit = 2.0**-S
        D = Pc - c
        e = np.einsum("ij,jk,ik->i", D, ATA, D)
        n = len(Pc)
        lo = np.zeros(n)
        hi = np.ones(n)
        steps = np.zeros(n, dtype=np.int64)
        gone = np.zeros(n, dtype=bool)  # popped (used or redundant)
        As: list[np.ndarray] = []
        bs: list[float] = []
        while len(As) < p.max_separating_planes_per_iteration and not gone.all():
            done = steps == S
            lb = np.where(done, hi, lo + unit) ** 2 * e
            ub = hi**2 * e
            lb[gone] = np.inf
            ub[gone] = np.inf
            j = int(np.argmin(lb))
            if done[j]:
                gone[j] = True
                q = c + hi[j] * D[j]
                if As and np.any(np.array(As) @ q - np.array(bs) >= 0.0):
                    continue  # excluded by a plane of this round: redundant
                a, b = self.plane(q, c, ATA)
                As.append(a)
                bs.append(b)
                # drop undone particles whose every possible q is already excluded by this plane
                live = ~gone & ~done
                if live.any():
                    ends_lo = (c + (lo[live] + unit)[:, None] * D[live]) @ a - b
                    ends_hi = (c + hi[live][:, None] * D[live]) @ a - b
                    idx = np.flatnonzero(live)[(ends_lo >= 0.0) & (ends_hi >= 0.0)]
                    gone[idx] = True
                continue
            bound = ub.min()
            cand = np.flatnonzero(~gone & ~done & (lb <= bound))
            mid = 0.5 * (lo[cand] + hi[cand])
            free = self.checker.free(c + mid[:, None] * D[cand])
            lo[cand] = np.where(free, mid, lo[cand])
            hi[cand] = np.where(free, hi[cand], mid)
            steps[cand] += 1
        return As, bs

    def _chain_starts(self, P: HPolytope) -> np.ndarray:
        """Where the round's chains start: where they stopped, if still inside ``P`` (the last
        round's polytope contains this one, so they are already mixed); a chain cut off by the
        new planes restarts at a random surviving chain; the first round starts at P's centre."""
        K = self.p.sampling_chains
        Y = self.chains
        if Y is not None:
            inside = np.flatnonzero(P.violation(Y) <= 1e-6)
            if inside.size:
                out = Y.copy()
                cut = np.setdiff1d(np.arange(K), inside)
                if cut.size:
                    out[cut] = Y[inside[self.rng.integers(0, inside.size, cut.size)]]
                return out
        x0, r = P.chebyshev()
        if x0 is None or not np.isfinite(r):
            x0 = self.seed
        return np.tile(np.asarray(x0, dtype=float), (K, 1))

    def draw(self, P: HPolytope, n: int) -> np.ndarray:
        """``n`` samples in ``P`` (rad / m) from the rounds' hit-and-run chains (``sampling_chains``
        chains, ``mixing_steps`` apart; they continue from where the last draw or round left
        them when still inside ``P``, else start at P's Chebyshev centre)."""
        har = _HitAndRun(P.A, P.b, self._chain_starts(P), self.p.mixing_steps, self.rng)
        out = []
        while sum(len(x) for x in out) < n:
            out.append(har.emit())
        self.samples += n
        self.sample_time += har.time
        self.chains = har.Y
        return np.vstack(out)[:n] if out else np.zeros((0, P.dim))

    def separating_planes(
        self, iteration: int, c: np.ndarray, ATA: np.ndarray, start: HPolytope | None = None
    ) -> tuple[HPolytope, bool, int, float]:
        """One outer iteration's rounds; returns (P, passed, rounds, last colliding fraction).

        The rounds cut ``start`` (default: the joint-limit box, as the generator's every outer
        iteration does; the refinement warm-starts from a region's old polytope). A round
        without any collision returns ``start`` itself, unchanged. When ``known`` holds samples of
        ``start`` itself (uniform there, from the same sampler, with this checker's answers) and
        at least as many as the first round draws, that round takes them instead of drawing and
        checking again (its chains continue from the last of them).
        """
        p = self.p
        P = self.box if start is None else start
        A = [P.A]
        b = [P.b]
        passed, fraction, rounds = False, 1.0, 0
        for k in range(1, p.max_iterations_separating_planes + 1):
            rounds = k
            N = test_samples(p.epsilon, p.test_delta(iteration, k), p.tau)
            n = max(N, p.num_particles)
            thresh = (1.0 - p.tau) * p.epsilon * N
            known = self.known
            reuse = (
                k == 1 and known is not None and known[0] is P and start is P and len(known[1]) >= n
            )
            har = None if reuse else _HitAndRun(P.A, P.b, self._chain_starts(P), p.mixing_steps, self.rng)
            colliding: list[np.ndarray] = []
            n_col_test = n_col = drawn = 0
            while drawn < n:
                if har is None:  # the known samples of the start polytope, at once
                    X, free = known[1][:n], np.asarray(known[2][:n], dtype=bool)
                else:
                    X = har.emit()[: n - drawn]
                    free = self.checker.free(X)
                self.samples += len(X)
                idx = np.arange(drawn, drawn + len(X))
                bad = ~free
                n_col_test += int(np.count_nonzero(bad & (idx < N)))
                take = X[bad][: max(0, p.num_particles - n_col)]
                if len(take):
                    colliding.append(take)
                    n_col += len(take)
                drawn += len(X)
                if n_col_test > thresh and n_col >= min(p.num_particles, p.failed_round_particles):
                    break  # the round has failed and has its particles for planes
            if har is None:
                self.chains = known[1][-p.sampling_chains :].copy()
            else:
                self.sample_time += har.time
                self.chains = har.Y
            passed = n_col_test <= thresh
            fraction = n_col_test / min(N, drawn)
            if passed and not p.remove_all_collisions_possible:
                break
            if n_col == 0:
                break
            As, bs = self.bisect_and_place(np.vstack(colliding), c, ATA)
            log.debug(
                "iteration %d round %d: N=%d drawn=%d colliding=%d (test %d, threshold %.1f) rows=%d planes+%d",
                iteration,
                k,
                N,
                drawn,
                n_col,
                n_col_test,
                thresh,
                P.num_rows,
                len(As),
            )
            if As:
                A.append(np.array(As))
                b.append(np.array(bs))
                P = HPolytope(np.vstack(A), np.concatenate(b))
            if passed:
                break
        return P, passed, rounds, fraction


def grow_region(
    scene: Any,
    seed: Any,
    params: GeneratorParams | None = None,
    rng: np.random.Generator | None = None,
    *,
    name: str = "",
    check_clearance: bool = True,
) -> GrownRegion:
    """Grow one convex region around ``seed`` on ``scene``'s collision oracle (IRIS-ZO style).

    P starts as the joint-limit box and E as a ball of radius ``initial_radius`` at the seed.
    Outer iteration i: reset P to the box; rounds k = 1, 2, ... draw
    ``max(N_k, num_particles)`` hit-and-run samples in P, N_k = ⌈2 ln(1/δ_k)/(τ² ε)⌉ with
    δ_k = δ_i 6/(π² k²), δ_i = δ 6/(π² (i+1)²); the round passes when at most (1 − τ) ε N_k of
    the first N_k samples collide. Colliding samples are bisected towards E's centre and the
    nearest collisions (in E's metric) get planes (≤ ``max_separating_planes_per_iteration``).
    Then E ← the maximum-volume inscribed ellipsoid of P. Stops on a small relative volume
    change, the iteration cap, or a colliding centre.

    Parameters
    ----------
    scene : Scene
        The scene; its boolean oracle decides collisions.
    seed : (dim,) array_like
        A collision-free configuration inside the joint bounds (rad / m).
    params : GeneratorParams, optional
        Settings (defaults: Drake's IrisZo defaults).
    rng : numpy.random.Generator, optional
        Drives every random choice (default: ``default_rng(0)``).
    name : str
        A label stored with the region.
    check_clearance : bool
        Also require a positive clearance at the seed (one distance query; it catches seeds the
        boolean check passes in degenerate contacts, e.g. a disc centred on a box corner).

    Returns
    -------
    GrownRegion
        The region (it contains the seed) and its record.

    Raises
    ------
    ValueError
        If the seed has the wrong shape, lies outside the bounds or collides.
    """
    t_start = time.perf_counter()
    params = GeneratorParams() if params is None else params
    if not isinstance(params, GeneratorParams):
        raise TypeError(f"params must be GeneratorParams, not {type(params).__name__}")
    rng = np.random.default_rng(0) if rng is None else rng
    q0 = scene.check_configuration(seed, bounds=True).copy()
    label = f" {name!r}" if name else ""
    g = RegionGrower(scene, q0, params, rng)
    if not g.checker.free(q0[None, :])[0]:
        raise ValueError(f"seed{label} {np.array2string(q0, precision=4)} is in collision")
    if check_clearance:
        _check_seed_clearance(scene, q0, label)
    d = scene.dim
    grown = grow_from(g, q0.copy(), np.eye(d) / params.initial_radius**2, label=label)
    P, tests = grown.polytope, grown.tests
    if not P.contains(q0):  # cannot happen: every plane keeps the seed strictly inside
        raise RuntimeError(f"grow_region{label}: the seed left its region (a bug; please report)")
    return GrownRegion(
        polytope=P,
        seed=q0,
        status=RegionStatus.ACCEPTED if tests[-1] else RegionStatus.UNFINISHED,
        iterations=len(tests),
        rounds=grown.rounds,
        samples=g.samples,
        planes=P.num_rows - g.box.num_rows,
        checks=g.checker.checks - g.checks0,
        time=time.perf_counter() - t_start,
        check_time=g.checker.time - g.time0,
        sample_time=g.sample_time,
        ellipsoid_time=grown.ellipsoid_time,
        stop=grown.stop,
        tests=tuple(tests),
        last_fraction=float(grown.last_fraction),
        name=name,
    )


@dataclass(frozen=True, eq=False)
class Growth:
    """What :func:`grow_from` ends with: the polytope and how its outer loop went."""

    polytope: HPolytope
    tests: tuple[bool, ...]  # whether each outer iteration's last round passed its test
    rounds: int
    ellipsoid_time: float  # s in the maximum-volume ellipsoid programs
    stop: StopReason
    last_fraction: float  # colliding fraction of the last test's samples


def grow_from(
    grower: RegionGrower,
    c: np.ndarray,
    ATA: np.ndarray,
    *,
    start: HPolytope | None = None,
    iterations: int | None = None,
    label: str = "",
    ellipsoid: Any = None,
) -> Growth:
    """The generator's outer loop from the ellipsoid ``{x : (x − c)ᵀ ATA (x − c) ≤ 1}``.

    Each outer iteration runs :meth:`RegionGrower.separating_planes` on ``start`` (default: the
    joint-limit box) with the current ellipsoid, then moves the ellipsoid to the polytope's
    maximum-volume inscribed ellipsoid; it stops on a small relative volume change, after
    ``iterations`` (default ``max_iterations``) outer iterations, when the ellipsoid program
    fails, or when the new centre collides. :func:`grow_region` starts it from a small ball at
    the seed; the library refinement from a region's old polytope. ``ellipsoid(A, b) -> (C, c)``
    replaces :func:`~ompl_gcscert.geometry.convex.max_volume_inscribed_ellipsoid` (the
    refinement's looser-tolerance one).
    """
    params = grower.p
    n_it = params.max_iterations if iterations is None else int(iterations)
    d = len(c)
    prev_logvol = -np.inf
    prev_vol_abs = 0.0
    tests: list[bool] = []
    rounds = 0
    ell_time = 0.0
    stop = StopReason.ITERATIONS
    P = grower.box if start is None else start
    fraction = 1.0
    for it in range(n_it):
        P, passed, r, fraction = grower.separating_planes(it, c, ATA, start=start)
        rounds += r
        tests.append(passed)
        if it + 1 >= n_it:
            stop = StopReason.ITERATIONS
            break
        t_e = time.perf_counter()
        try:
            from ..geometry.convex import max_volume_inscribed_ellipsoid

            C, c_new = (ellipsoid or max_volume_inscribed_ellipsoid)(P.A, P.b)
        except (ValueError, RuntimeError) as exc:
            log.debug("grow_region%s: ellipsoid step failed (%s); keeping the polytope", label, exc)
            ell_time += time.perf_counter() - t_e
            stop = StopReason.MVIE_FAILED
            break
        ell_time += time.perf_counter() - t_e
        sign, logvol = np.linalg.slogdet(C)
        if sign <= 0 or not np.isfinite(logvol):
            stop = StopReason.MVIE_FAILED
            break
        grew = math.expm1(logvol - prev_logvol) if np.isfinite(prev_logvol) else math.inf
        if (
            params.relative_termination_threshold >= 0
            and grew <= params.relative_termination_threshold
        ):
            stop = StopReason.VOLUME
            break
        if params.termination_threshold >= 0:
            vol = math.exp(logvol + _log_unit_ball(d))
            if vol - prev_vol_abs <= params.termination_threshold:
                stop = StopReason.VOLUME
                break
            prev_vol_abs = vol
        if not grower.checker.free(c_new[None, :])[0]:
            stop = StopReason.CENTER_IN_COLLISION
            break
        prev_logvol = logvol
        c = np.asarray(c_new, dtype=float)
        Cinv = np.linalg.inv(C)
        ATA = Cinv.T @ Cinv
        ATA = 0.5 * (ATA + ATA.T)
    return Growth(P, tuple(tests), rounds, ell_time, stop, float(fraction))


def _check_seed_clearance(scene: Any, q: np.ndarray, label: str) -> None:
    phi = scene.clearance(q, check=False)
    if phi <= 0.0:
        raise ValueError(
            f"seed{label} {np.array2string(q, precision=4)} has clearance {phi:.4g} m although the "
            "boolean check passes it (a degenerate contact); move it"
        )


def _log_unit_ball(d: int) -> float:
    return 0.5 * d * math.log(math.pi) - math.lgamma(0.5 * d + 1.0)


# ----------------------------------------------------------------------------------------------
# many regions


_WORKER_SCENES: dict[tuple, Any] = {}


def scene_token(scene: Any) -> tuple:
    """What a worker process needs to rebuild ``scene`` once (:func:`scene_from_token`): its
    pickle recipe, geometry hash and name."""
    fn, args = scene.__reduce__()[:2]
    return (fn, args, scene.geometry_hash, scene.name)


def scene_from_token(token: tuple) -> Any:
    """The scene of a :func:`scene_token`, built once per worker process and geometry hash
    (``ValueError`` when the worker's scene files give another hash)."""
    fn, args, ghash, name = token
    key = (ghash, name)
    scene = _WORKER_SCENES.get(key)
    if scene is None:
        if args and isinstance(args[0], str) and not os.path.exists(args[0]):
            # another machine: the same scene by its shipped name
            args = (os.path.splitext(os.path.basename(args[0]))[0],) + tuple(args[1:])
        scene = fn(*args)
        if scene.geometry_hash != ghash:
            raise ValueError(
                f"worker loaded scene {scene.name!r} with geometry hash {scene.geometry_hash[:12]}…, "
                f"expected {ghash[:12]}…: workers need the same scene files"
            )
        _WORKER_SCENES[key] = scene
    return scene


def _grow_task(
    token: tuple, q: np.ndarray, params: GeneratorParams, ss: np.random.SeedSequence, name: str
) -> GrownRegion:
    """Executor task: one region (worker side)."""
    limit_worker_threads()
    scene = scene_from_token(token)
    return grow_region(
        scene, q, params, np.random.default_rng(ss), name=name, check_clearance=False
    )


class _Progress:
    """A one-line progress bar on stderr (plain lines when stderr is not a terminal)."""

    def __init__(self, total: int, enabled: bool, label: str = "regions") -> None:
        self.total, self.enabled, self.label = total, enabled, label
        self.t0 = time.perf_counter()
        self.done = self.unfinished = 0
        self.tty = enabled and sys.stderr.isatty()
        self.next_line = 0.0

    def update(self, region: GrownRegion) -> None:
        self.done += 1
        self.unfinished += not region.accepted
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        rate = self.done / el * 60 if el > 0 else 0.0
        eta = (self.total - self.done) / (self.done / el) if self.done and el > 0 else 0.0
        text = (
            f"{self.done}/{self.total} {self.label} ({self.unfinished} unfinished) "
            f"{rate:.1f}/min, {el:.0f} s elapsed, ETA {eta:.0f} s"
        )
        if self.tty:
            width = 24
            fill = int(width * self.done / max(self.total, 1))
            sys.stderr.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {text}\x1b[K")
            if self.done == self.total:
                sys.stderr.write("\n")
            sys.stderr.flush()
        elif self.done == self.total or el >= self.next_line:
            sys.stderr.write(text + "\n")
            sys.stderr.flush()
            self.next_line = el + 30.0


def _seed_list(scene: Any, seeds: Any) -> tuple[list[np.ndarray], list[str]]:
    if isinstance(seeds, Mapping):
        names = [str(k) for k in seeds]
        qs = [np.asarray(v, dtype=float) for v in seeds.values()]
    else:
        arr = seeds
        if isinstance(arr, np.ndarray) and arr.ndim == 1:
            arr = arr[None, :]
        qs = [np.asarray(v, dtype=float) for v in arr]
        names = [""] * len(qs)
    if not qs:
        raise ValueError("no seeds given")
    out = []
    for i, q in enumerate(qs):
        label = names[i] or f"#{i}"
        try:
            q = scene.check_configuration(q, bounds=True)
        except ValueError as exc:
            raise ValueError(f"seed {label}: {exc}") from None
        if not scene.is_valid(q, check=False):
            raise ValueError(f"seed {label} {np.array2string(q, precision=4)} is in collision")
        _check_seed_clearance(scene, q, f" {label}")
        out.append(q.copy())
    return out, names


CHECKPOINT_FORMAT = "ompl_gcscert.iris_checkpoint"


class RegionCheckpoint:
    """Regions of a build saved as they complete, so that a failure later (or an interrupt)
    loses no grown region: ``grow_library(..., reuse=RegionCheckpoint.load(path))`` (or
    ``gcscert build-library ... --reuse path``) takes them back.

    ``meta`` holds what decides reuse (scene hash, settings, root seed); ``regions`` and
    ``region_meta`` map the seed position to the polytope and its record.
    """

    def __init__(
        self, meta: dict[str, Any], regions: dict[int, HPolytope], region_meta: dict[int, dict]
    ) -> None:
        self.meta, self.regions, self.region_meta = dict(meta), dict(regions), dict(region_meta)

    def save(self, path: str | os.PathLike) -> None:
        """Write ``path`` (.npz) atomically."""
        import json

        arrays: dict[str, np.ndarray] = {}
        for i, P in self.regions.items():
            arrays[f"A_{i}"] = np.asarray(P.A)
            arrays[f"b_{i}"] = np.asarray(P.b)
        header = {
            "format": CHECKPOINT_FORMAT,
            "meta": self.meta,
            "region_meta": {str(i): m for i, m in self.region_meta.items()},
        }
        arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
        path = os.fspath(path)
        tmp = path + ".tmp"
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> RegionCheckpoint:
        """Read a checkpoint; ``ValueError`` if the file is something else."""
        import json

        with np.load(os.fspath(path), allow_pickle=False) as z:
            if "header" not in z.files:
                raise ValueError(f"{path}: not a region checkpoint")
            header = json.loads(bytes(z["header"]).decode())
            if header.get("format") != CHECKPOINT_FORMAT:
                raise ValueError(f"{path}: not a region checkpoint")
            rm = {int(k): v for k, v in header["region_meta"].items()}
            regions = {i: HPolytope(z[f"A_{i}"], z[f"b_{i}"]) for i in rm}
        return cls(header["meta"], regions, rm)


def _reuse_items(obj: Any) -> dict[int, tuple[HPolytope, dict]]:
    if isinstance(obj, RegionCheckpoint):
        return {i: (obj.regions[i], obj.region_meta[i]) for i in obj.regions}
    return {i: (P, m) for i, (P, m) in enumerate(zip(obj.regions, obj.region_meta))}


def _reusable(
    lib: Any, scene: Any, params: GeneratorParams, seed: int, qs: list[np.ndarray], names: list[str]
) -> dict[int, GrownRegion]:
    """Regions of an earlier build (library or checkpoint) this build would grow bit-identically."""
    if lib is None:
        return {}
    m = lib.meta
    if (
        m.get("scene_hash") != scene.geometry_hash
        or m.get("root_seed") != seed
        or m.get("generator") != "iris_zo"
        or m.get("generator_params") != dataclasses.asdict(params)
    ):
        return {}
    items = _reuse_items(lib)
    out = {}
    for i, (q, name) in enumerate(zip(qs, names)):
        if i not in items:
            continue
        P, rm = items[i]
        if not np.array_equal(np.asarray(rm.get("seed", []), dtype=float), q):
            continue
        out[i] = GrownRegion(
            polytope=P,
            seed=q.copy(),
            status=RegionStatus(rm["status"]),
            iterations=int(rm["iterations"]),
            rounds=int(rm["rounds"]),
            samples=int(rm["samples"]),
            planes=int(rm["planes"]),
            checks=int(rm["checks"]),
            time=float(rm["time"]),
            check_time=float(rm["check_time"]),
            sample_time=float(rm["sample_time"]),
            ellipsoid_time=float(rm["ellipsoid_time"]),
            stop=StopReason(rm["stop"]),
            tests=tuple(bool(t) for t in rm["tests"]),
            last_fraction=float(rm["last_fraction"]),
            name=name,
        )
    return out


def grow_library(
    scene: Any,
    seeds: Any,
    params: GeneratorParams | None = None,
    *,
    executor: Executor | str | None = None,
    seed: int = 0,
    progress: bool = True,
    jobs: int | None = None,
    meta: Mapping[str, Any] | None = None,
    on_region: Callable[[int, GrownRegion], None] | None = None,
    reuse: Any = None,
    checkpoint: str | os.PathLike | None = None,
) -> Any:
    """Grow one region per seed and build their :class:`~ompl_gcscert.regions.library.RegionLibrary`.

    Region ``i`` draws its random numbers from child ``i`` of ``numpy.random.SeedSequence(seed)``
    and nothing else, so the same seeds give bit-identical regions serially, over local
    processes or over a cluster.

    Parameters
    ----------
    scene : Scene
        The scene (it must pickle, i.e. come from a file or a spec, to go to other processes).
    seeds : (n, dim) array_like, sequence of configurations, or mapping name → configuration
        Collision-free seeds inside the joint bounds (rad / m).
    params : GeneratorParams, optional
        Generator settings.
    executor : concurrent.futures.Executor, "serial", "processes" or None
        Where regions grow. ``None`` / ``"processes"``: a local process pool over ``jobs`` (default
        all) cores, serial for one seed or one core; ``"serial"``: this process; an Executor (e.g.
        ``dask.distributed.Client(address).get_executor()``) is used as given and not shut down.
    seed : int
        Root of the per-region random streams.
    progress : bool
        Show a progress bar on stderr.
    jobs : int, optional
        Worker processes of the default pool.
    meta : mapping, optional
        Extra library metadata.
    on_region : callable, optional
        Called as ``on_region(i, region)`` when region ``i`` is done (in completion order).
    reuse : RegionLibrary, optional
        An earlier build: region ``i`` is taken from it instead of grown when it was grown for
        the same scene geometry, settings, root seed and seed ``i`` (the region would come out
        bit-identical anyway), so appending seeds to a build grows only the new ones. A
        :class:`RegionCheckpoint` works the same way.
    checkpoint : path, optional
        Save the grown regions here as they complete (every 30 s and at the end of growth), so
        that nothing is lost if building the interface graph fails or the run is interrupted.

    Returns
    -------
    RegionLibrary
        Regions in seed order; ``region_meta[i]`` is :meth:`GrownRegion.to_meta`; ``meta`` carries
        the scene, its geometry hash, the generator settings, the root seed and build figures.

    Raises
    ------
    ValueError
        If a seed is malformed, outside the bounds or in collision.
    """
    from .library import RegionLibrary

    t0 = time.perf_counter()
    params = GeneratorParams() if params is None else params
    qs, names = _seed_list(scene, seeds)
    children = np.random.SeedSequence(int(seed)).spawn(len(qs))
    results: list[GrownRegion | None] = [None] * len(qs)
    for i, r in _reusable(reuse, scene, params, int(seed), qs, names).items():
        results[i] = r
    todo = [i for i in range(len(qs)) if results[i] is None]
    bar = _Progress(len(todo), progress)
    ck_meta = {
        "scene": scene.name,
        "scene_hash": scene.geometry_hash,
        "scene_source": scene.reference,
        "generator": "iris_zo",
        "generator_params": dataclasses.asdict(params),
        "root_seed": int(seed),
    }
    ck_last = [time.perf_counter()]

    def save_checkpoint(force: bool = False) -> None:
        if checkpoint is None or not (force or time.perf_counter() - ck_last[0] > 30.0):
            return
        done = {i: r for i, r in enumerate(results) if r is not None}
        meta_now = dict(ck_meta, grow_time=round(time.perf_counter() - t0, 3))
        RegionCheckpoint(
            meta_now,
            {i: r.polytope for i, r in done.items()},
            {i: r.to_meta() for i, r in done.items()},
        ).save(checkpoint)
        ck_last[0] = time.perf_counter()

    own = None
    workers = 1
    if executor is None or executor == "processes":
        workers = max(1, int(jobs) if jobs else (os.cpu_count() or 1))
        workers = min(workers, len(qs))
        if workers > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            own = executor = ProcessPoolExecutor(
                max_workers=workers, mp_context=mp.get_context("spawn")
            )
        else:
            executor = "serial"
    elif executor != "serial" and not isinstance(executor, Executor):
        raise ValueError(
            f"executor must be an Executor, 'serial', 'processes' or None, not {executor!r}"
        )
    log.info(
        "growing %d regions on %s (%s)",
        len(qs),
        scene.name,
        "serial" if executor == "serial" else type(executor).__name__,
    )
    try:
        if executor == "serial":
            for i in todo:
                results[i] = grow_region(
                    scene,
                    qs[i],
                    params,
                    np.random.default_rng(children[i]),
                    name=names[i],
                    check_clearance=False,
                )
                bar.update(results[i])
                save_checkpoint()
                if on_region is not None:
                    on_region(i, results[i])
        else:
            token = scene_token(scene)
            futures: dict[Future, int] = {
                executor.submit(_grow_task, token, qs[i], params, children[i], names[i]): i
                for i in todo
            }
            from concurrent.futures import as_completed

            for fut in as_completed(futures):
                i = futures[fut]
                results[i] = fut.result()
                bar.update(results[i])
                save_checkpoint()
                if on_region is not None:
                    on_region(i, results[i])
    finally:
        if own is not None:
            own.shutdown(cancel_futures=True)
        save_checkpoint(force=True)
    grow_time = time.perf_counter() - t0
    regions = [r for r in results if r is not None]
    checks = sum(r.checks for r in regions)
    check_time = sum(r.check_time for r in regions)
    info = {
        **ck_meta,  # scene identity, generator and its settings, root seed
        "reused": len(qs) - len(todo),
        "accepted": sum(r.accepted for r in regions),
        "unfinished": sum(not r.accepted for r in regions),
        "grow_time": round(grow_time, 3),
        "region_time": round(sum(r.time for r in regions), 3),
        "checks": checks,
        "checks_per_second": round(checks / check_time, 1) if check_time > 0 else None,
    }
    n_reused = len(qs) - len(todo)
    prior = (
        float(reuse.meta.get("grow_wall_total", reuse.meta.get("grow_time", 0.0)))
        if n_reused
        else 0.0
    )
    info["grow_wall_total"] = round(prior + grow_time, 3)  # wall time over incremental builds
    info.update(dict(meta or {}))
    t1 = time.perf_counter()
    lib = RegionLibrary(
        [r.polytope for r in regions], meta=info, region_meta=[r.to_meta() for r in regions]
    )
    lib.meta["graph_time"] = round(time.perf_counter() - t1, 3)
    lib.meta["build_time"] = round(time.perf_counter() - t0, 3)
    log.info(
        "grew %d regions (%d unfinished) in %.1f s; %d interfaces",
        len(regions),
        info["unfinished"],
        grow_time,
        len(lib.interfaces),
    )
    return lib
