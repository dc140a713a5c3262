"""The continuous clearance certificate: a chain of collision-free balls that covers a segment.

A clearance query at ``q`` proves a whole neighbourhood free (paper, Lemma "certificate ball"):

* **global** mode: φ is L-Lipschitz, so the ball ``B(q, φ(q)/L)`` is collision-free;
* **directional** mode (the default): along the unit direction ``u`` of the segment a point of a
  body moves at most at ``Σ_i r_i |u_i|`` and each pair only feels the joints that move one of its
  bodies and not the other, so each pair distance falls at most at
  ``w_p = Σ_i r^p_i |u_i| ≤ L`` and the stride ``s(q) = min_p d_p(q) / w_p ≥ φ(q) / L`` is proven
  free along ``u`` (in both senses: ``|u|`` is symmetric). The segment certificate also bounds
  each pair's rate *at* the query's configuration (the bodies' distances from the joint axes
  there, and how fast they can grow along the stride: :mod:`ompl_gcscert.scene.rates`), which
  proves a longer stride (``Scene.min_stride``), never a shorter one.

:func:`certify_segment` chains such strides from ``a`` until they reach ``b``'s own ball;
:func:`certify_path` does it for every segment of a polyline; :func:`verify_path` is the independent judge used on
every planner's answer (dense boolean probes in arc length plus the certificate, with a
penetration-depth profile of whatever collides). The chain itself, :func:`ball_chain`, works on
any piece given as ``at(t)`` with its arc length and per-pair rates, so that
:mod:`ompl_gcscert.certify.curve` certifies curved pieces with the same code.

Stall rule (what ``phi_min`` means)
    The paper stops a stalled advancement when φ < φ_min. Here both modes stop when the proven
    stride falls below ``phi_min / L``: in global mode that *is* φ < φ_min; in directional mode it
    is the same floor expressed as a length, and since the directional stride is never shorter
    than φ/L a directional stall at ``q`` implies φ(q) < φ_min there (every directional stall is
    a global stall at the same point). The rule bounds the work by ``length·L/phi_min + 2``
    queries (twice that with the look-ahead, whose missed queries each add one) and leaves a
    margin along the whole certified segment: every pair needs at least ``phi_min / (2L)`` more
    configuration-space travel along ``u`` before it could touch (global mode: φ ≥ phi_min/2
    everywhere on the segment). Both endpoints are queried and must pass it.

Query order ("both ends")
    Both endpoints have to be queried (the stall rule at ``b``), so ``b``'s ball is used: the
    default ``ends="anchored"`` queries ``a``, then ``b``, then advances from ``a`` until the
    chain overlaps ``b``'s ball. ``benchmarks/bench_certificate.py`` (150 random valid segments
    per scene, directional mode, look-ahead on) measured mean queries per certified / failing
    segment: anchored 6.0 / 19.8 on panda_shelf and 11.5 / 31.4 on bimanual_shelf; advancing
    from ``a`` past ``b`` and querying ``b`` last 6.6 / 24.9 and 12.1 / 30.4 (the overshoot;
    failures at a near-contact ``b`` are found late); alternating chains from both ends 6.6 /
    27.5 and 13.5 / 47.1 (both chains crawl toward the obstacle on failing segments). So
    ``failure_t`` is where the chain from ``a`` first stalled or a query found a collision,
    unless ``b`` itself fails its first query (then it is 1); ``last_valid_t`` refers to the
    chain from ``a``.

Look-ahead
    A plain chain queries exactly at the frontier of the last ball, so half of each new ball
    covers ground already proven. The chain from ``a`` queries ``lookahead`` (0.7) of the last
    stride beyond the frontier instead (never past the middle of the gap to ``b``'s ball); when
    that ball does not reach back over the frontier, the plain query at the frontier follows and
    the missed ball joins if it can. A look-ahead query in collision proves the segment collides.
    Neighbouring balls overlap by at least ``phi_min / L``, so the margin above holds at every
    point. Same proof, fewer queries: 6.0 against 8.0 per certified panda_shelf segment and 11.5
    against 17.3 on bimanual_shelf (same benchmark; failing segments 19.8 against 20.6 and 31.4
    against 31.4).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ..scene.rates import ConfigurationMemo, PairRates

if TYPE_CHECKING:
    from ..scene import Scene

__all__ = [
    "LOOKAHEAD",
    "PHI_MIN",
    "Ball",
    "PathCertificate",
    "PathVerdict",
    "SegmentCertificate",
    "ball_chain",
    "certify_path",
    "certify_segment",
    "out_of_bounds_certificate",
    "pair_rates",
    "paper_ball_chain",
    "resolve_lipschitz",
    "verify_path",
]

#: Default stall floor φ_min (m), the paper's value.
PHI_MIN = 2e-3
#: Default look-ahead of the chain from ``a`` (share of the last stride; see ``certify_segment``).
LOOKAHEAD = 0.7
Mode = Literal["directional", "global"]
_MODES = ("directional", "global")
Ends = Literal["anchored", "alternate", "a_only"]
_ENDS = ("anchored", "alternate", "a_only")


@dataclass(frozen=True, eq=False)
class SegmentCertificate:
    """Result of :func:`certify_segment`.

    Attributes
    ----------
    certified : bool
        True when the ball chain covers the whole segment and both endpoints pass the stall rule:
        every configuration on the segment is collision-free (and inside the joint bounds).
    queries : int
        Clearance queries spent (global: φ; directional: per-pair strides), including the one
        extra φ query made at a directional stall to report ``failure_clearance``.
    min_clearance : float
        Smallest clearance the chain measured (m). Global mode: φ at the queried points.
        Directional mode: the distance of the pair that bound the stride at each queried point
        (≥ φ there), and φ itself at a stall. ``nan`` when nothing was queried.
    failure_t : float or None
        Segment parameter in [0, 1] where a chain stalled (``None`` when certified).
    failure_q : ndarray or None
        Configuration at ``failure_t``.
    failure_clearance : float or None
        φ(failure_q) (m; ≤ 0 means in collision, ``nan`` when the endpoint is outside the bounds).
    length : float
        Euclidean length of the segment in configuration space (rad or m).
    mode : str
        ``"directional"`` or ``"global"``.
    reason : str
        ``"certified"``, ``"collision"`` (φ ≤ 0 at the stall), ``"margin"`` (0 < φ < padding:
        closer than the safety margin), ``"stall"`` (φ − padding < φ_min, or a directional stride
        below φ_min/L) or ``"out_of_bounds"`` (an endpoint outside the bounds).
    last_valid_t : float
        Parameter of the farthest configuration from ``a`` that the chain from ``a`` proved free
        (its last queried point that passed the stall rule; 1.0 when certified, 0.0 when ``a``
        itself failed). ``[0, last_valid_t]`` is collision-free.
    min_stride : float
        Shortest proven stride of the chain (configuration units).
    """

    certified: bool
    queries: int
    min_clearance: float
    failure_t: float | None
    failure_q: np.ndarray | None
    failure_clearance: float | None
    length: float
    mode: str
    reason: str = "certified"
    last_valid_t: float = 1.0
    min_stride: float = math.inf


@dataclass(frozen=True, eq=False)
class PathCertificate:
    """Result of :func:`certify_path`.

    Attributes
    ----------
    certified : bool
        Every segment certified (with ``stop_at_first`` the later segments are not examined once
        one fails).
    segments : tuple of SegmentCertificate
        One per examined segment, in path order.
    queries : int
        Total clearance queries.
    first_failure : int or None
        Index of the first failing segment (``None`` when certified).
    num_segments : int
        Segments in the path (``len(waypoints) - 1``; 0 for a single waypoint).
    """

    certified: bool
    segments: tuple[SegmentCertificate, ...]
    queries: int
    first_failure: int | None
    num_segments: int

    @property
    def min_clearance(self) -> float:
        """Smallest ``min_clearance`` over the examined segments (m)."""
        vals = [s.min_clearance for s in self.segments if not math.isnan(s.min_clearance)]
        return min(vals) if vals else math.nan

    @property
    def failing_segments(self) -> tuple[int, ...]:
        """Indices of the examined segments that did not certify."""
        return tuple(i for i, s in enumerate(self.segments) if not s.certified)


@dataclass(frozen=True, eq=False)
class PathVerdict:
    """Result of :func:`verify_path`: dense probes plus the certificate.

    Arc length is measured in configuration space (rad or m); penetration depths in metres.

    Attributes
    ----------
    certified : bool
        The certificate passes for every segment AND no probe collides.
    certificate : PathCertificate or None
        The certificate over all segments (``None`` when ``certify=False``).
    queries : int
        Clearance queries the certificate spent (probes' depth queries not included).
    probes : int
        Boolean probes made (equally spaced in arc length, plus every waypoint).
    colliding_probes : int
        Probes inside the joint bounds that are in collision.
    out_of_bounds_probes : int
        Probes outside the joint bounds (not counted as colliding: the path leaves the space).
    max_penetration : float
        Deepest penetration over the colliding probes (m, ≥ 0; 0 when none collides).
    colliding_fraction : float
        Share of the path length in collision (each probe stands for the arc between the
        midpoints to its neighbours).
    longest_colliding_share : float
        Longest contiguous colliding stretch as a share of the path length.
    collision_intervals : tuple of (float, float)
        Colliding stretches as arc-length intervals ``(start, end)``.
    colliding_segments : tuple of int
        Segments holding at least one colliding probe.
    depth_profile : ndarray, shape (k, 2)
        ``(arc length, penetration depth m)`` at each colliding probe (depth = max(0, −φ)).
    length : float
        Path length.
    padding : float
        The safety margin judged (m; 0: collisions only).
    margin_probes : int
        With ``padding > 0``: collision-free probes closer than ``padding`` to an obstacle
        (their clearance is queried); 0 otherwise.
    """

    certified: bool
    certificate: PathCertificate | None
    queries: int
    probes: int
    colliding_probes: int
    out_of_bounds_probes: int
    max_penetration: float
    colliding_fraction: float
    longest_colliding_share: float
    collision_intervals: tuple[tuple[float, float], ...]
    colliding_segments: tuple[int, ...]
    depth_profile: np.ndarray
    length: float
    padding: float = 0.0
    margin_probes: int = 0

    @property
    def probes_clean(self) -> bool:
        """No probe collides, leaves the joint bounds or (with a padding) comes closer than it."""
        return self.colliding_probes == 0 and self.out_of_bounds_probes == 0 and self.margin_probes == 0

    @property
    def max_penetration_mm(self) -> float:
        """Deepest penetration in millimetres."""
        return 1e3 * self.max_penetration

    @property
    def depth_profile_mm(self) -> np.ndarray:
        """``depth_profile`` with depths in millimetres."""
        out = self.depth_profile.copy()
        out[:, 1] *= 1e3
        return out

    def summary(self) -> str:
        """One line for logs and reports."""
        cert = (
            "n/a"
            if self.certificate is None
            else ("pass" if self.certificate.certified else "FAIL")
        )
        text = (
            f"certified={self.certified} certificate={cert} queries={self.queries} "
            f"probes={self.probes} colliding={self.colliding_probes}"
        )
        if self.colliding_probes:
            text += (
                f" max_penetration={self.max_penetration_mm:.2f}mm "
                f"in_collision={100 * self.colliding_fraction:.2f}% "
                f"longest={100 * self.longest_colliding_share:.2f}% segments={list(self.colliding_segments)}"
            )
        if self.out_of_bounds_probes:
            text += f" outside_bounds={self.out_of_bounds_probes}"
        if self.padding > 0:
            text += f" padding={1e3 * self.padding:.1f}mm closer={self.margin_probes}"
        return text


# ----------------------------------------------------------------------------------------------
# the ball chain


def binding_stride(
    scene: Scene,
    q: np.ndarray,
    w: np.ndarray | PairRates,
    padding: float = 0.0,
    memo: ConfigurationMemo | None = None,
) -> tuple[float, float]:
    """Directional stride at ``q`` and the binding pair's distance beyond ``padding`` (m).

    ``w`` is either constant per-pair rates (:func:`pair_rates`): the stride is
    ``min_p (d_p − padding) / w_p``, the same computation (and counters) as
    ``Scene.directional_stride`` (``Scene.min_distance_ratio``); or a segment's
    :class:`~ompl_gcscert.scene.rates.PairRates` (``Scene.piece_rates``): each pair's rate is
    bounded at ``q`` as well (``Scene.min_stride``, with its ``memo``), which proves a longer
    stride.
    """
    if isinstance(w, PairRates):
        s, _k, d = scene.min_stride(q, w, offset=padding, check=False, memo=memo)
        return (s, d) if s > 0 else (s, s)
    s, k = scene.min_distance_ratio(q, w, offset=padding, check=False)
    if s <= 0 or k < 0:
        return s, s
    return s, s * float(w[k])


def check_padding(padding: float) -> float:
    """A safety margin (m) as a float; ``ValueError`` unless it is finite and ``>= 0``."""
    value = float(padding)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"padding must be a finite distance >= 0 (m), got {padding!r}")
    return value


def check_lookahead(lookahead: float) -> float:
    """The chain's look-ahead (share of a stride) as a float; ``ValueError`` unless finite and ``>= 0``."""
    value = float(lookahead)
    if not (value >= 0 and math.isfinite(value)):
        raise ValueError(f"lookahead must be a finite number >= 0, got {lookahead!r}")
    return value


def resolve_lipschitz(scene: Scene, L: float | None, phi_min: float, mode: str) -> float:
    """The Lipschitz constant of clearance a certificate uses (m per rad), settings checked.

    ``L=None`` gives the scene's proven bound ``scene.lipschitz``; an explicit ``L`` must not be
    below it.  Raises ``ValueError`` for an unknown ``mode``, a ``phi_min`` (m) that is not a
    positive finite number, or an ``L`` that would make the certificate unsound.
    """
    if mode not in _MODES:
        raise ValueError(f"mode must be one of {_MODES}, got {mode!r}")
    if not (phi_min > 0 and math.isfinite(phi_min)):
        raise ValueError(f"phi_min must be a positive finite number (m), got {phi_min!r}")
    if L is None:
        return float(scene.lipschitz)
    L = float(L)
    if not math.isfinite(L) or L < scene.lipschitz * (1 - 1e-12):
        raise ValueError(
            f"L = {L!r} is below the scene's proven Lipschitz bound {scene.lipschitz:.6g}: "
            "the certificate would not be sound"
        )
    return L


def pair_rates(scene: Scene, speeds: np.ndarray, L: float) -> np.ndarray:
    """Per-pair rates ``w_p = Σ_i r^p_i · speeds_i`` (m per configuration unit), padded with ``L``.

    ``speeds`` (dim,) bounds ``|dq_i/ds|`` along a piece traversed at unit speed (for a segment of
    unit direction ``u``: ``|u_i|``). Along that piece pair ``p``'s distance falls at most at
    ``w_p``. The rates are scaled by ``L / scene.lipschitz`` (a padded ``L`` pads both modes
    alike) and kept ≥ 1e-12.
    """
    w = scene.pair_reaches @ speeds
    return np.maximum(w * (L / scene.lipschitz), 1e-12)


def out_of_bounds_certificate(
    t: float, q: np.ndarray, length: float, mode: str
) -> SegmentCertificate:
    """The certificate of a piece that leaves the joint bounds at ``t`` (no query is made)."""
    return SegmentCertificate(
        False, 0, math.nan, t, q.copy(), math.nan, length, mode, "out_of_bounds", 0.0, 0.0
    )


def ball_chain(
    scene: Scene,
    a: np.ndarray,
    b: np.ndarray,
    at: Callable[[float], np.ndarray],
    length: float,
    w: np.ndarray | None,
    *,
    L: float,
    phi_min: float,
    mode: str,
    ends: str = "anchored",
    lookahead: float = LOOKAHEAD,
    padding: float = 0.0,
    memo: ConfigurationMemo | None = None,
) -> SegmentCertificate:
    """The chain of proven strides that covers one piece, from ``a = at(0)`` to ``b = at(1)``.

    The engine of :func:`certify_segment` and of :func:`~ompl_gcscert.certify.curve.certify_curve`
    (query order, look-ahead and stall rule as in the module docstring); the callers check the
    settings (:func:`resolve_lipschitz`) and the joint bounds first.

    Parameters
    ----------
    scene : Scene
        The oracle.
    a, b : ndarray, shape (dim,)
        The piece's endpoints, queried as given.
    at : callable
        ``at(t)`` for ``t`` in [0, 1]: the piece's configuration at the share ``t`` of its arc
        length. Sound only when ``|at(t) − at(t0)| ≤ length · |t − t0|`` and, in directional
        mode, when ``w`` bounds every pair's rate along the piece (see :func:`pair_rates`).
    length : float
        Arc length of the piece (configuration units).
    w : ndarray or None
        Per-pair rates (directional mode) or ``None`` (global mode: strides ``φ / L``).
    L, phi_min, mode, ends, lookahead
        As in :func:`certify_segment`.
    padding : float
        Clearance (m) every pair must keep along the piece: every distance is reduced by
        ``padding`` before it proves a stride (global ``(φ − padding) / L``, directional
        ``min_p (d_p − padding) / w_p``). 0 gives exactly the unpadded chain.
    memo : ConfigurationMemo, optional
        Where the endpoints' queries keep and find what they learnt (directional mode with
        ``PairRates``): pieces that share an endpoint query it once.

    Returns
    -------
    SegmentCertificate
        ``failure_t`` and ``last_valid_t`` are shares of the piece's arc length.
    """
    directional = w is not None
    stride_min = phi_min / L

    queries = 0
    min_clear = math.inf
    min_stride = math.inf

    def probe(q: np.ndarray, end: bool = False) -> tuple[float, float, bool]:
        """(stride, clearance-ish, passes): the stride proven beyond ``padding``, and φ (global)
        or the binding pair's distance (directional)."""
        nonlocal queries, min_clear, min_stride
        mem = memo if end and directional else None
        n0 = scene.counters.clearance_queries if mem is not None else 0
        if not directional:
            phi = scene.clearance(q, check=False)
            s = (phi - padding) / L
            ok = phi - padding >= phi_min
        else:
            s, beyond = binding_stride(scene, q, w, padding, mem)
            phi = beyond + padding
            ok = s >= stride_min
        # a memo that knew everything the endpoint's stride needs makes no query
        queries += 1 if mem is None else scene.counters.clearance_queries - n0
        min_clear = min(min_clear, phi)
        min_stride = min(min_stride, s)
        return s, phi, ok

    def fail(t: float, q: np.ndarray, phi: float, t_valid: float) -> SegmentCertificate:
        nonlocal queries, min_clear
        if directional and phi > 0:  # the binding pair's distance is not φ: ask once
            phi = scene.clearance(q, check=False)
            queries += 1
            min_clear = min(min_clear, phi)
        reason = "collision" if phi <= 0 else "margin" if phi < padding else "stall"
        return SegmentCertificate(
            False, queries, min_clear, t, q.copy(), phi, length, mode, reason, t_valid, min_stride
        )

    s, phi, ok = probe(a, True)
    if not ok:
        return fail(0.0, a, phi, 0.0)
    if length == 0.0:
        return SegmentCertificate(
            True, queries, min_clear, None, None, None, 0.0, mode, "certified", 1.0, min_stride
        )
    ta, fa = 0.0, s / length  # last query from a and its frontier (exclusive)
    tb, fb = 1.0, math.inf  # last query from b and its frontier (exclusive); b not yet queried
    if ends != "a_only":
        s, phi, ok = probe(b, True)
        if not ok:
            return fail(1.0, b, phi, ta)
        fb = 1.0 - s / length
    from_b = False
    reach = fa - ta  # stride (parameter units) of the latest point that set the frontier from a
    # neighbouring balls must overlap by the stall floor's stride, so that every point of the
    # segment keeps half of it in reserve (the margin of the stall rule)
    need = stride_min / length
    while not fa > fb + need:
        island = None
        gap = (fb - fa) if math.isfinite(fb) else (1.0 - fa)
        if not from_b and lookahead > 0 and gap > 2 * need:
            # query beyond the frontier by a share of the last stride, so that the new ball
            # reaches back over the frontier instead of spending half of itself on ground
            # already covered; never past the middle of the gap to b's ball
            t = fa + min(lookahead * reach, 0.5 * gap)
            q = at(t)
            s, phi, ok = probe(q)
            if s <= 0:  # a proven collision on the segment (or, padded, a proven near miss)
                return fail(t, q, phi, ta)
            if ok and t - s / length < fa - need:
                ta, fa, reach = t, t + s / length, s / length
                if ends == "alternate":
                    from_b = not from_b
                continue
            if ok:
                island = (t, s / length)  # proven free, joined if the plain step reaches it
        if from_b:
            tb = fb
            q = at(tb)
            s, phi, ok = probe(q)
            if not ok:
                return fail(tb, q, phi, ta)
            fb = tb - s / length
        elif fa >= 1.0:  # a_only: the chain passed b, which must itself pass the stall rule
            s, phi, ok = probe(b)
            if not ok:
                return fail(1.0, b, phi, ta)
            fb = 1.0 - s / length
        else:
            t = fa
            q = at(t)
            s, phi, ok = probe(q)
            if not ok:
                return fail(t, q, phi, ta)
            ta, fa, reach = t, t + s / length, s / length
            if island is not None and fa > island[0] - island[1] + need:  # the missed ball joins
                ta = island[0]
                if island[0] + island[1] > fa:
                    fa, reach = island[0] + island[1], island[1]
        if ends == "alternate":
            from_b = not from_b
    return SegmentCertificate(
        True, queries, min_clear, None, None, None, length, mode, "certified", 1.0, min_stride
    )


def certify_segment(
    scene: Scene,
    a: Any,
    b: Any,
    *,
    L: float | None = None,
    phi_min: float = PHI_MIN,
    mode: Mode = "directional",
    ends: Ends = "anchored",
    lookahead: float = LOOKAHEAD,
    padding: float = 0.0,
    check: bool = True,
    local_rates: bool = True,
    memo: ConfigurationMemo | None = None,
) -> SegmentCertificate:
    """Prove the straight segment ``a → b`` collision-free, or report where the proof stalls.

    Parameters
    ----------
    scene : Scene
        The oracle.
    a, b : array_like, shape (dim,)
        Endpoints (rad or m).
    L : float, optional
        Lipschitz constant of φ (m per configuration unit); defaults to ``scene.lipschitz`` and
        may only be larger (a safety pad). In directional mode the per-pair rates are scaled by
        ``L / scene.lipschitz`` so that a padded ``L`` pads both modes alike.
    phi_min : float
        Stall floor (m): the chain stops when the proven stride falls below ``phi_min / L``
        (global: φ < phi_min). See the module docstring.
    mode : {"directional", "global"}
        Per-pair directional strides (default) or the paper's ``φ / L``.
    ends : {"anchored", "alternate", "a_only"}
        Order of the queries. ``"anchored"`` (default): query ``a``, then ``b``, then advance
        from ``a`` until the chain enters ``b``'s ball. ``"alternate"``: advance chains from both
        ends in turn. ``"a_only"``: advance from ``a`` past ``b``, then query ``b``. All three are
        equally sound; the options exist to reproduce the measurement in the module docstring.
    lookahead : float
        Where the chain from ``a`` queries next, beyond its frontier, as a share of the last
        stride (0: at the frontier, the plain chain). A query whose ball does not reach back
        over the frontier is followed by one at the frontier, so the proof is the same; only
        the number of queries changes (see the module docstring).
    padding : float
        Safety margin (m): prove every collision pair at least ``padding`` apart along the whole
        segment, in both modes (every distance is reduced by ``padding`` before it proves a
        stride). 0 (default) proves the segment collision-free.
    check : bool
        Validate the inputs (shape, finiteness; ``ValueError`` otherwise). Pass ``False`` on hot
        paths with arrays already checked.
    local_rates : bool
        Directional mode: bound each pair's rate at every query's configuration as well
        (``Scene.piece_rates``; default) or use the constant rates only (the measurement in
        ``benchmarks/bench_certificate.py``). Equally sound; only the strides differ.
    memo : ConfigurationMemo, optional
        Directional mode with ``local_rates``: the endpoints' queries keep what they learnt
        there (``Scene.min_stride``), so segments that share an endpoint (a path's waypoints, a
        roadmap's nodes) query it once. One memo per scene.

    Returns
    -------
    SegmentCertificate
    """
    L = resolve_lipschitz(scene, L, phi_min, mode)
    padding = check_padding(padding)
    if ends not in _ENDS:
        raise ValueError(f"ends must be one of {_ENDS}, got {ends!r}")
    check_lookahead(lookahead)
    if check:
        a = scene.check_configuration(a, bounds=False)
        b = scene.check_configuration(b, bounds=False)
    else:
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
    delta = b - a
    length = float(np.linalg.norm(delta))

    lo, hi = scene.bounds
    for t_end, q_end in ((0.0, a), (1.0, b)):
        if np.any(q_end < lo) or np.any(q_end > hi):
            return out_of_bounds_certificate(t_end, q_end, length, mode)

    directional = mode == "directional" and length > 0
    w = None
    if directional:
        speeds = np.abs(delta) / length
        w = scene.piece_rates(speeds, L / scene.lipschitz) if local_rates else pair_rates(scene, speeds, L)
    return ball_chain(
        scene, a, b, lambda t: a + t * delta, length, w,
        L=L, phi_min=phi_min, mode=mode, ends=ends, lookahead=lookahead, padding=padding,
        memo=memo if local_rates else None,
    )  # fmt: skip


def _as_waypoints(scene: Scene, waypoints: Any) -> np.ndarray:
    W = np.asarray(waypoints, dtype=float)
    if W.ndim == 1 and W.size == scene.dim:
        W = W.reshape(1, -1)
    if W.ndim != 2 or W.shape[1] != scene.dim or len(W) == 0:
        raise ValueError(
            f"waypoints must have shape (n >= 1, {scene.dim}), got {np.shape(waypoints)}"
        )
    if not np.all(np.isfinite(W)):
        raise ValueError("waypoints contain NaN or inf")
    return W


def certify_path(
    scene: Scene, waypoints: Any, *, stop_at_first: bool = True, **kw: Any
) -> PathCertificate:
    """Certify every segment of the polyline ``waypoints`` (n, dim).

    Keyword arguments go to :func:`certify_segment` (``L``, ``phi_min``, ``mode``, ``ends``).
    A single waypoint is certified as a zero-length segment. With ``stop_at_first`` (default) the
    segments after the first failure are not examined.
    """
    W = _as_waypoints(scene, waypoints)
    kw.setdefault("check", False)
    pairs = [(W[0], W[0])] if len(W) == 1 else list(itertools.pairwise(W))
    segs: list[SegmentCertificate] = []
    first = None
    for i, (a, b) in enumerate(pairs):
        c = certify_segment(scene, a, b, **kw)
        segs.append(c)
        if not c.certified and first is None:
            first = i
            if stop_at_first:
                break
    return PathCertificate(
        first is None, tuple(segs), sum(c.queries for c in segs), first, len(W) - 1
    )


# ----------------------------------------------------------------------------------------------
# the paper's plain global-mode chain (what the figures draw)


@dataclass(frozen=True, eq=False)
class Ball:
    """A certificate ball ``B(center, radius)`` of the global mode: every configuration in it is
    collision-free (paper, Lemma "certificate ball").

    Attributes
    ----------
    center : ndarray, shape (dim,)
        Where φ was queried (rad or m).
    radius : float
        ``max(φ(center), 0) / L`` (configuration units).
    clearance : float
        φ(center) (m; negative in collision).
    """

    center: np.ndarray
    radius: float
    clearance: float


def paper_ball_chain(
    scene: Scene, waypoints: Any, *, L: float | None = None, phi_min: float = PHI_MIN
) -> tuple[list[Ball], bool]:
    """The paper's ball chain along a polyline (global mode): query φ, advance by φ/L, repeat.

    Each segment is walked from its start: a ball ``B(q, φ(q)/L)`` at ``q``, the next query on
    its rim, until a ball reaches the segment's end. The chain stalls where the stall rule of
    :func:`certify_segment` does in global mode, at a query with φ < ``phi_min``; the stalled
    ball is the last one returned. This is the chain the paper's lemma describes and the figures
    draw; :func:`certify_segment` proves the same segments with directional strides (never
    shorter), both ends queried and a look-ahead, so it spends fewer queries.

    Parameters
    ----------
    scene : Scene
        The oracle.
    waypoints : array_like, shape (n, dim)
        The polyline (rad or m); a single waypoint is a zero-length segment (one ball).
    L : float, optional
        Lipschitz constant of φ (m per configuration unit); defaults to ``scene.lipschitz`` and
        may only be larger.
    phi_min : float
        Stall floor (m).

    Returns
    -------
    balls : list of Ball
        In path order: each segment's balls up to its end, or up to its stall (every segment
        is walked).
    covered : bool
        The balls cover every segment (False when some segment stalls).
    """
    L = resolve_lipschitz(scene, L, phi_min, "global")
    W = _as_waypoints(scene, waypoints)
    pairs = [(W[0], W[0])] if len(W) == 1 else list(itertools.pairwise(W))
    balls: list[Ball] = []
    covered = True
    for a, b in pairs:
        length = float(np.linalg.norm(b - a))
        t = 0.0
        while True:
            q = a + min(t, length) / length * (b - a) if length > 0 else a
            phi = float(scene.clearance(q, check=False))
            r = phi / L
            balls.append(Ball(np.array(q), max(r, 0.0), phi))
            if phi < phi_min:  # a stall: this segment is not covered; walk the next one
                covered = False
                break
            if t + r >= length:
                break
            t += r
    return balls, covered


# ----------------------------------------------------------------------------------------------
# the independent judge


def verify_path(
    scene: Scene,
    waypoints: Any,
    probes: int = 2000,
    *,
    certify: bool = True,
    **kw: Any,
) -> PathVerdict:
    """Judge a path: ``probes`` boolean checks equally spaced in arc length, plus the certificate.

    Every waypoint is probed too. Colliding probes get an exact clearance query, whose negative
    is the penetration depth (m); probes outside the joint bounds are counted apart. Keyword
    arguments go to :func:`certify_segment` (``padding`` among them: then the certificate proves
    that margin, and the collision-free probes' clearances are checked against it too); the
    certificate examines every segment (no early stop) so that the verdict names all failing ones.

    Returns
    -------
    PathVerdict
        ``certified`` is True only when the certificate passes and every probe is clean.
    """
    W = _as_waypoints(scene, waypoints)
    padding = check_padding(kw.get("padding", 0.0))
    if probes < 2:
        raise ValueError(f"probes must be >= 2, got {probes}")
    seg_len = np.linalg.norm(np.diff(W, axis=0), axis=1) if len(W) > 1 else np.zeros(0)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = float(cum[-1])

    if total > 0:
        s = np.union1d(np.linspace(0.0, total, probes), cum)
        seg = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(W) - 2)
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(seg_len[seg] > 0, (s - cum[seg]) / seg_len[seg], 0.0)
        Q = W[seg] + np.clip(frac, 0.0, 1.0)[:, None] * (W[seg + 1] - W[seg])
        # waypoints exactly (no rounding of the interpolation at vertices)
        at_vertex = np.searchsorted(s, cum)
        Q[at_vertex] = W
    else:
        s, seg, Q = np.zeros(len(W)), np.zeros(len(W), dtype=int), W.copy()

    lo, hi = scene.bounds
    oob = ~np.all((Q >= lo) & (Q <= hi), axis=1)
    valid = scene.is_valid_batch(Q, check=False) | oob  # outside the bounds is counted apart
    bad = np.flatnonzero(~valid)
    margin = 0
    if padding > 0:
        free = np.flatnonzero(valid & ~oob)
        margin = int(sum(scene.clearance(Q[i], check=False) < padding for i in free))
    depths = np.array([max(0.0, -scene.clearance(Q[i], check=False)) for i in bad])
    profile = np.column_stack([s[bad], depths]) if len(bad) else np.zeros((0, 2))

    intervals: list[tuple[float, float]] = []
    if len(bad):
        mid = 0.5 * (s[1:] + s[:-1])
        left = np.concatenate([[s[0]], mid])
        right = np.concatenate([mid, [s[-1]]])
        run_start = bad[0]
        for prev, cur in itertools.pairwise(bad):
            if cur != prev + 1:
                intervals.append((float(left[run_start]), float(right[prev])))
                run_start = cur
        intervals.append((float(left[run_start]), float(right[bad[-1]])))
    if total > 0:
        colliding_fraction = sum(e - b for b, e in intervals) / total
        longest = max((e - b for b, e in intervals), default=0.0) / total
    else:
        colliding_fraction = longest = 1.0 if len(bad) else 0.0
    # a probe at a vertex belongs to both adjacent segments
    segs_hit: set[int] = set()
    for i in bad:
        segs_hit.add(int(seg[i]))
        if total > 0 and seg[i] > 0 and np.isclose(s[i], cum[seg[i]]):
            segs_hit.add(int(seg[i]) - 1)

    cert = None
    if certify:
        cert = certify_path(scene, W, stop_at_first=False, **kw)
    clean = len(bad) == 0 and not oob.any() and margin == 0
    return PathVerdict(
        certified=bool(cert is not None and cert.certified and clean),
        certificate=cert,
        queries=0 if cert is None else cert.queries,
        probes=len(Q),
        colliding_probes=len(bad),
        out_of_bounds_probes=int(oob.sum()),
        max_penetration=float(depths.max()) if len(depths) else 0.0,
        colliding_fraction=float(colliding_fraction),
        longest_colliding_share=float(longest),
        collision_intervals=tuple(intervals),
        colliding_segments=tuple(sorted(segs_hit)),
        depth_profile=profile,
        length=total,
        padding=padding,
        margin_probes=margin,
    )
