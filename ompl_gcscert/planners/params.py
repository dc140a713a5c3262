"""Parameters and results of the certified interface-sampling planner."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..certify.certificate import LOOKAHEAD, PHI_MIN
from ..options import settings_from_strings
from .properties import format_real, param_properties

SAMPLERS = ("center", "area", "contour", "contour_in")
INFORMED = ("exact", "box", "off")
STALE_REGIONS = ("keep", "drop")


@dataclass(frozen=True)
class PlannerParams:
    """Settings of :class:`CertifiedGCS`; defaults are the paper's benchmark configuration.

    Attributes
    ----------
    sampler : str
        Interface sampler: ``center`` (Chebyshev centre first, then uniform), ``area`` (uniform),
        ``contour`` (relative boundary), ``contour_in`` (boundary pulled inward by ``lam``).
    m0 : int
        Crossings per interface in round one; every later round doubles it on the survivors.
    rounds : int
        Number of sampling rounds (the paper: eight doubling rounds).
    phi_min : float
        Certificate stall floor φ_min (m). It bounds the certificate's work; it is not a
        distance the path keeps from obstacles (see ``padding``).
    padding : float
        Safety margin (m): every certificate proves all collision pairs at least this far apart
        along the whole path (0: collision-free, the paper's guarantee).
    L : float or None
        Lipschitz constant of clearance (m per rad); ``None`` uses the scene's sound bound.
    certificate : str
        ``directional`` (per-pair strides) or ``global`` (φ / L, the paper's).
    lookahead : float
        Beyond the paper: where the certificate's chain queries next, as a share of the last
        stride beyond its frontier (0.7; 0 = the paper's plain chain). Same proof, fewer queries.
    repair_trials : int
        Via-point trials per dirty segment, spread over ``repair_rounds`` rounds of growing radius.
    repair_rounds : int
        Rounds of repair; the search radius doubles each round.
    repair_radius : float
        First repair radius as a fraction of the segment length (the floor is 1e-3 rad).
    informed : str
        Interface pruning against the incumbent cost: ``box`` (default: a bound from the
        interface's outer box, provably ≤ ℓ(F), no solve), ``exact`` (the box bound, then the
        SOCP ℓ(F) on survivors; prunes more but its solves cost more than they save on the
        shipped libraries: benchmarks/bench_planner.py), ``off``.
    polish : bool
        Run the corridor SOCP on certified paths and re-certify the result.
    polish_corridors : int
        Distinct region sequences (corridors) of the rounds' certified paths that are
        post-processed (polish, shortcuts, corner cuts, ...), in the order the rounds find them,
        each cheaper than the last (the paper polishes the best one only: 1).
    shortcut : bool
        Beyond the paper: try the straight segment q_s → q_g first, and after the polish replace
        runs of waypoints by certified straight segments (inside the regions or not: the
        certificate is the proof). Off (which also turns off ``cut_corners``, the improvers and
        ``repolish``) reproduces the paper's corridor-bound answers.
    prescreen : float
        Beyond the paper: before a segment's certificate, boolean checks at this spacing (rad /
        m, at most 15 per segment, bisection order) reject segments through a collision for a
        few cheap checks; 0 turns it off. It only ever rejects (the certificate alone accepts).
    first_weight : float
        Beyond the paper: weight of A*'s heuristic in the searches before the query's first
        certified path (weighted A*: that roadmap path costs at most ``first_weight`` times the
        round's shortest, found with far fewer expansions); 1 is plain A*. Every later search,
        which the certified cost caps, is plain A*. The certificate decides as before.
    stop_at_first : bool
        Return the first certified path (skip further rounds; the polish and the vertex shortcuts
        still run, the corner cuts, improvers and re-polish do not).
    connect_k : int
        Nearest roadmap nodes tried when the start or goal lies outside every region.
    mixing : int
        Hit-and-run steps per uniform sample of a full-dimensional interface (the batched sampler
        of ``center`` and ``area``; other interfaces use the polytope sampler's 50).
    lam : float
        Inward pull of the ``contour_in`` sampler (fraction of the way to the centre).
    seed : int or None
        Seed of every random choice (interface samples, repair via points); ``None`` (default):
        the OMPL planner draws one from OMPL's RNG for each run (``ou.RNG.setSeed`` makes runs
        reproducible), the OMPL-free engine uses 0.
    stale_regions : str
        What a library used with a changed scene (``RegionLibrary.used_with``) does with the
        regions the change invades: ``keep`` (default: invalidated interface samples and edges
        are found lazily, by the oracle and the certificate, as queries meet them), ``drop``
        (found up front at setup by a screen of every region against the change, and not used).
        Either way every answer is certified against the current scene.
    refined_fallback : bool
        ``CertifiedGCS`` only: when the library is a refined one
        (:func:`~ompl_gcscert.regions.refine.refine_library`) and its graph refuses a query
        (start and goal in different components, no path left), plan the query again, in the
        time left, on the library it was refined from (:attr:`RegionLibrary.before_refinement`,
        used with the current scene as a stale library is). The cuts can split what the old
        regions joined; the certificate judges every answer against the current scene either
        way. The report says so (``regions before refinement``). Default on.
    cut_corners : bool
        Beyond the paper: the certified local optimiser (:mod:`~ompl_gcscert.planners.shortening`:
        corner cuts and vertex shortcuts, every new segment certified) on every post-processed
        path until it stops paying; only with ``shortcut`` on. Default on.
    repolish : bool
        Beyond the paper: after the local moves, polish the region sequence the improved path
        visits (when it stays inside the regions), certify it and improve it again. Default on.
    ompl_simplifier : bool
        Beyond the paper, ``CertifiedGCS`` only: after the local optimiser, OMPL's
        ``og.PathSimplifier`` moves (vertex reduction, shortcuts, collapsing close vertices,
        B-spline smoothing) through a motion validator that is the planner's certificate, so
        each move is certified by construction. Default off (it costs more than it gains on the
        shipped libraries: ``benchmarks/bench_anytime.py --steps``).
    direct_route : int
        Beyond the paper: after the first round, at most this many certificates for a route near
        the straight segment q_s → q_g (via points around each failure, anywhere in the bounds,
        three levels deep), post-processed like the rounds' paths when found; it finds the way
        around an obstacle that no region covers. 0 turns it off; only with ``cut_corners``.

    Every field is also an OMPL parameter of :class:`CertifiedGCS` (``params().setParam``), with
    the range suggestion in :attr:`RANGES`.
    """

    #: OMPL range suggestions (``GenericParam::setRangeSuggestion``) of the non-boolean fields.
    RANGES: ClassVar[dict[str, str]] = {
        "sampler": ",".join(SAMPLERS),
        "m0": "1:1:64",
        "rounds": "1:1:16",
        "phi_min": "0.000001:0.0001:0.01",
        "padding": "0.:0.005:0.1",
        "L": "0.:0.1:100.",
        "certificate": "directional,global",
        "lookahead": "0.:0.1:2.",
        "repair_trials": "0:1:100",
        "repair_rounds": "1:1:16",
        "repair_radius": "0.001:0.01:1.",
        "informed": ",".join(INFORMED),
        "polish_corridors": "1:1:32",
        "prescreen": "0.:0.01:0.5",
        "first_weight": "1.:0.05:3.",
        "connect_k": "1:1:64",
        "lam": "0.01:0.01:1.",
        "mixing": "1:1:200",
        "seed": "1:1:2147483647",
        "stale_regions": ",".join(STALE_REGIONS),
        "direct_route": "0:8:512",
    }

    sampler: str = "center"
    m0: int = 1
    rounds: int = 8
    phi_min: float = PHI_MIN
    padding: float = 0.0
    L: float | None = None
    certificate: str = "directional"
    lookahead: float = LOOKAHEAD
    repair_trials: int = 15
    repair_rounds: int = 4
    repair_radius: float = 0.05
    informed: str = "box"
    polish: bool = True
    polish_corridors: int = 4
    shortcut: bool = True
    prescreen: float = 0.05
    first_weight: float = 1.15
    stop_at_first: bool = False
    connect_k: int = 5
    lam: float = 0.1
    mixing: int = 20
    seed: int | None = None
    stale_regions: str = "keep"
    refined_fallback: bool = True
    cut_corners: bool = True
    repolish: bool = True
    ompl_simplifier: bool = False
    direct_route: int = 48

    def __post_init__(self) -> None:
        if self.sampler not in SAMPLERS:
            raise ValueError(f"sampler must be one of {SAMPLERS}, got {self.sampler!r}")
        if self.stale_regions not in STALE_REGIONS:
            raise ValueError(f"stale_regions must be one of {STALE_REGIONS}, got {self.stale_regions!r}")
        if self.informed not in INFORMED:
            raise ValueError(f"informed must be one of {INFORMED}, got {self.informed!r}")
        if self.certificate not in ("directional", "global"):
            raise ValueError(f"certificate must be 'directional' or 'global', got {self.certificate!r}")
        for name in ("m0", "rounds", "repair_rounds", "connect_k", "polish_corridors", "mixing"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1")
        if self.repair_trials < 0:
            raise ValueError("repair_trials must be >= 0")
        if self.direct_route < 0:
            raise ValueError("direct_route must be >= 0 (0 = off)")
        if not self.phi_min > 0:
            raise ValueError("phi_min must be > 0")
        if not (self.padding >= 0 and np.isfinite(self.padding)):
            raise ValueError("padding must be a finite distance >= 0 (m)")
        if not (self.lookahead >= 0 and np.isfinite(self.lookahead)):
            raise ValueError("lookahead must be a finite number >= 0 (0 = the plain chain)")
        if self.L is not None and not self.L > 0:
            raise ValueError("L must be > 0")
        if not 0 < self.lam <= 1:
            raise ValueError("lam must be in (0, 1]")
        if not self.prescreen >= 0:
            raise ValueError("prescreen must be >= 0 (0 = off)")
        if not self.repair_radius > 0:
            raise ValueError("repair_radius must be > 0")
        if self.seed is not None and self.seed < 0:
            raise ValueError("seed must be >= 0 (or None: drawn from OMPL's RNG per run)")
        if not (self.first_weight >= 1 and np.isfinite(self.first_weight)):
            raise ValueError("first_weight must be a finite number >= 1 (1 = plain A*)")

    @classmethod
    def from_strings(cls, items: dict[str, str]) -> PlannerParams:
        """Build from ``name -> text`` pairs (the CLI's ``--param name=value``)."""
        return cls(**settings_from_strings(cls, items, "planner parameter"))

    def as_properties(self) -> dict[str, str]:
        """``"param <name> <TYPE>" -> value`` for OMPL benchmark logs (:func:`param_properties`)."""
        return param_properties(self)


class SolveStatus(enum.Enum):
    """How a query ended."""

    CERTIFIED = "certified"
    REFUSED = "refused"  # no certified path found: an explicit refusal
    TIMEOUT = "timeout"  # the termination condition fired before any certified path
    INVALID_START = "invalid start"
    INVALID_GOAL = "invalid goal"
    INVALID_INPUT = "invalid input"


@dataclass(frozen=True, eq=False)
class SolveReport:
    """The facts of one certified-planner query (lengths in rad / m, times in seconds)."""

    status: SolveStatus
    path: np.ndarray | None  # (n, dim) certified waypoints, or None
    cost: float  # length of the delivered path (inf if none)
    raw_cost: float  # best certified cost before the polish
    polished_cost: float  # certified cost of the polished path (inf if not kept / not run)
    lower_bound: float  # LB ≤ m(U): |q_s − q_g| unless a tighter one was given
    gamma: float  # cost certificate len / LB − 1
    time_to_first: float  # seconds to the first certified path (inf if none)
    solve_time: float
    clearance_queries: int
    repairs: int
    blacklisted_edges: int
    rounds: int
    searches: int
    certified_segments_cached: int
    reason: str
    anytime: list[tuple[float, float]] = field(default_factory=list)
    region_sequence: tuple[int, ...] = ()
    #: cost removed by each step of the post-processing (``engine.STEPS``; rad / m): ``rounds``
    #: by cheaper roadmap paths, then ``polish``, ``shortcut``, ``cut_corners``, ``improvers``,
    #: ``repolish`` by their improvements of the incumbent
    gains: dict[str, float] = field(default_factory=dict)
    clearance_queries_to_first: int = -1  # spent until the first certified path (-1: none)
    #: planned on the library a refined one was refined from (``refined_fallback``)
    before_refinement: bool = False

    @property
    def certified(self) -> bool:
        """Whether a certified path is delivered."""
        return self.status is SolveStatus.CERTIFIED

    @classmethod
    def without_path(cls, status: SolveStatus, reason: str, solve_time: float = 0.0) -> SolveReport:
        """The report of a query refused before it ran (no path, nothing spent)."""
        inf = math.inf
        return cls(status, None, inf, inf, inf, 0.0, inf, inf, solve_time, 0, 0, 0, 0, 0, 0, reason)

    def as_properties(self) -> dict[str, str]:
        """Per-run facts as OMPL benchmark properties (``"name TYPE" -> str``)."""
        return {
            "certified BOOLEAN": "1" if self.certified else "0",
            "outcome STRING": self.status.value,
            "time to first certified REAL": format_real(self.time_to_first),
            "raw cost REAL": format_real(self.raw_cost),
            "polished cost REAL": format_real(self.polished_cost),
            "claimed cost REAL": format_real(self.cost),
            "gamma REAL": format_real(self.gamma),
            "lower bound REAL": format_real(self.lower_bound),
            "clearance queries INTEGER": str(self.clearance_queries),
            "clearance queries to first INTEGER": str(self.clearance_queries_to_first),
            "repairs INTEGER": str(self.repairs),
            "blacklisted edges INTEGER": str(self.blacklisted_edges),
            "rounds INTEGER": str(self.rounds),
            "searches INTEGER": str(self.searches),
            "cached certificates INTEGER": str(self.certified_segments_cached),
            "reason STRING": self.reason.replace(";", ",")[:200],
            "regions before refinement BOOLEAN": "1" if self.before_refinement else "0",
            **{f"gain {k.replace('_', ' ')} REAL": format_real(v) for k, v in self.gains.items()},
        }
