"""Certified time parameterization: blend the corners the certificate allows, time them with toppra.

:func:`time_parameterize` takes any planner answer with waypoints (an array, an
``og.PathGeometric``, an ``og.SimpleSetup``, a CertifiedGCS ``SolveReport``, a reference planner's
result) and returns a :class:`~ompl_gcscert.trajectory.trajectory.Trajectory`:

1. **The polyline is certified** piece by piece with
   :func:`~ompl_gcscert.certify.curve.certify_piece` (a path that fails raises
   :class:`CertificationError`: it is not ours to execute).
2. **Corner blends.** Each turning waypoint gets the largest circular blend the path allows
   (``blend`` of the shorter neighbouring segment). Every arc, and every straight piece between
   arcs, is certified as the curve it is. A blend whose arc (or a neighbouring straight piece)
   fails shrinks by ``shrink`` and is certified again, at most ``max_shrinks`` times; then the
   corner is kept exact and the motion stops there (zero velocity at the corner). The result is a
   curve whose every piece, blends included, carries a certificate.
3. **Timing.** Between stops the curve is C¹ with analytic derivatives; toppra (Pham & Pham,
   "A New Approach to Time-Optimal Path Parameterization Based on Reachability Analysis", T-RO
   2018) computes the time-optimal rest-to-rest path speed under the joint velocity and
   acceleration limits at gridpoints (both sides of every curvature jump are gridpoints).
   Between gridpoints the path acceleration is constant (toppra's ``ParametrizeConstAccel``).
   toppra enforces the limits at gridpoints only; :func:`limit_bound` bounds both over every
   instant of a section (exact on straight pieces, a Lipschitz bound on arcs), and the section's
   time is stretched uniformly by that bound where it exceeds 1 (typically by well under 1 %).
   So the limits hold at every instant, not only at samples.

The timing never changes the curve: positions are points of the certified curve at all times.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from ..certify.certificate import LOOKAHEAD, PHI_MIN, SegmentCertificate
from ..certify.curve import CurveCertificate, certify_piece
from .curve import REVERSAL_TOL, TURN_TOL, Arc, BlendedCurve, Line, max_blends
from .trajectory import BlendReport, TimeLaw, Trajectory

__all__ = [
    "CertificationError",
    "answer_waypoints",
    "choose_blends",
    "limit_bound",
    "time_curve",
    "time_parameterize",
]

log = logging.getLogger("ompl_gcscert")
logging.getLogger("toppra").setLevel(logging.ERROR)  # its per-call INFO lines are not ours

#: Gridpoints per section (toppra); arcs get at least :data:`MIN_ARC_POINTS` of them.
GRIDPOINTS = 1000
MIN_ARC_POINTS = 12
#: Gridpoints on both sides of a curvature jump are this far apart (share of the section).
_JUMP = 1e-7


class CertificationError(ValueError):
    """The path (or the curve built on it) does not certify, so no trajectory is delivered.

    Attributes
    ----------
    certificate : SegmentCertificate
        The failing piece's certificate.
    segment : int
        Index of the failing segment of the path.
    """

    def __init__(self, message: str, certificate: SegmentCertificate, segment: int) -> None:
        super().__init__(message)
        self.certificate = certificate
        self.segment = segment


# ----------------------------------------------------------------------------------------------
# inputs


def answer_waypoints(scene: Any, answer: Any) -> np.ndarray:
    """The waypoints (n, dim) of any planner answer, repeated waypoints removed.

    Accepts an array (n, dim), an ``og.PathGeometric``, an ``og.SimpleSetup`` with a solution, a
    CertifiedGCS :class:`~ompl_gcscert.planners.params.SolveReport` (``path``) or a reference
    planner's result (``waypoints``).
    """
    if hasattr(answer, "getSolutionPath"):  # og.SimpleSetup
        if not answer.haveSolutionPath():
            raise ValueError("the setup holds no solution path")
        answer = answer.getSolutionPath()
    if hasattr(answer, "getStateCount") and hasattr(answer, "getState"):  # og.PathGeometric
        W = np.array(
            [
                [answer.getState(i)[j] for j in range(scene.dim)]
                for i in range(answer.getStateCount())
            ],
            dtype=float,
        )
    elif hasattr(answer, "waypoints") and not isinstance(answer, np.ndarray):
        W = answer.waypoints
    elif hasattr(answer, "path") and hasattr(answer, "status"):  # SolveReport
        W = answer.path
    else:
        W = answer
    if W is None:
        raise ValueError("the answer holds no path")
    W = np.array(W, dtype=float)
    if W.ndim == 1 and W.size == scene.dim:
        W = W.reshape(1, -1)
    if W.ndim != 2 or W.shape[1] != scene.dim or len(W) == 0:
        raise ValueError(f"waypoints must have shape (n >= 1, {scene.dim}), got {W.shape}")
    if not np.all(np.isfinite(W)):
        raise ValueError("waypoints contain NaN or inf")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(W, axis=0), axis=1) > 1e-12])
    return W[keep]


def _limits(scene: Any, vel_scale: float, acc_scale: float) -> tuple[np.ndarray, np.ndarray]:
    for name, k in (("vel_scale", vel_scale), ("acc_scale", acc_scale)):
        if not (0.0 < k <= 1.0):
            raise ValueError(f"{name} must lie in (0, 1] (a share of the joint limits), got {k!r}")
    return scene.velocity_limits * vel_scale, scene.acceleration_limits * acc_scale


# ----------------------------------------------------------------------------------------------
# blends the certificate allows


def _piece_key(curve: BlendedCurve, k: int) -> tuple:
    kind, i = curve.origins[k]
    d = curve.blends
    return ("arc", i, float(d[i])) if kind == "arc" else ("line", i, float(d[i]), float(d[i + 1]))


def choose_blends(
    scene: Any,
    waypoints: np.ndarray,
    *,
    blend: float = 0.5,
    shrink: float = 0.5,
    max_shrinks: int = 4,
    **cert: Any,
) -> tuple[BlendedCurve, CurveCertificate, BlendReport]:
    """The blended curve on ``waypoints`` whose every piece certifies, with its certificate.

    Parameters
    ----------
    scene : Scene
    waypoints : ndarray, shape (n, dim)
        The path (consecutive waypoints distinct).
    blend : float
        First blend size at each corner, as a share (≤ 0.5) of the shorter neighbouring segment.
    shrink : float
        Factor (0 < shrink < 1) applied to a blend whose arc or neighbouring straight piece
        fails the certificate.
    max_shrinks : int
        Shrinks before the corner is kept exact (the motion stops there).
    **cert
        ``L``, ``phi_min``, ``mode``, ``lookahead``, ``padding`` of
        :func:`~ompl_gcscert.certify.curve.certify_piece`.

    Raises
    ------
    CertificationError
        A segment of the path itself fails the certificate.
    """
    if not 0.0 < shrink < 1.0:
        raise ValueError(f"shrink must lie in (0, 1), got {shrink!r}")
    if max_shrinks < 0:
        raise ValueError(f"max_shrinks must be >= 0, got {max_shrinks!r}")
    W = np.asarray(waypoints, dtype=float)
    cache: dict[tuple, SegmentCertificate] = {}
    # the path itself: every segment must certify, or there is nothing to execute
    for i in range(len(W) - 1):
        c = certify_piece(scene, Line(W[i], W[i + 1]), **cert)
        cache[("line", i, 0.0, 0.0)] = c
        if not c.certified:
            raise CertificationError(
                f"segment {i} of the path does not certify ({c.reason} at t = {c.failure_t:.4g}): "
                "only a certified path can be time-parameterized",
                c,
                i,
            )
    first = max_blends(W, blend)
    d = first.copy()
    tries = np.zeros(len(W), dtype=int)
    rounds = 0
    while True:
        rounds += 1
        curve = BlendedCurve(W, d)
        certs, bad = [], set()
        for k, piece in enumerate(curve.pieces):
            key = _piece_key(curve, k)
            if key not in cache:
                cache[key] = certify_piece(scene, piece, **cert)
            c = cache[key]
            certs.append(c)
            if not c.certified:
                kind, i = curve.origins[k]
                bad |= {i} if kind == "arc" else {j for j in (i, i + 1) if d[j] > 0}
        if not bad:
            break
        for i in bad:
            if tries[i] < max_shrinks:
                d[i] *= shrink
                tries[i] += 1
            else:
                d[i] = 0.0
    turning = np.zeros(len(W), dtype=bool)
    turning[1:-1] = curve.turn_angles[1:-1] > TURN_TOL
    reversal = turning & (curve.turn_angles >= math.pi - REVERSAL_TOL)
    report = BlendReport(
        corners=int(turning.sum()),
        blended=curve.num_blends,
        shrunk=int(np.sum((d > 0) & (d < first))),
        stopped=int(np.sum(turning & ~reversal & (d == 0))),
        unblendable=int(reversal.sum()),
        rounds=rounds,
    )
    total = sum(c.queries for c in cache.values())
    cert_out = CurveCertificate.combine(certs, float(cert.get("padding", 0.0)))
    log.info("blends: %s; %d clearance queries in %d rounds", report.summary(), total, rounds)
    return curve, cert_out, report


# ----------------------------------------------------------------------------------------------
# timing


_SECTION_PATH: type | None = None


def _section_path(curve: BlendedCurve, s0: float, s1: float) -> Any:
    """One section of the curve as the geometric path toppra times (an ``AbstractGeometricPath``).

    The class is made on first use so that importing this module does not import toppra.
    """
    global _SECTION_PATH
    if _SECTION_PATH is None:
        from toppra.interpolator import AbstractGeometricPath

        class SectionPath(AbstractGeometricPath):
            def __init__(self, curve: BlendedCurve, s0: float, s1: float) -> None:
                self.curve, self.s0, self.s1 = curve, s0, s1
                self.pieces = curve.section_pieces(s0, s1)

            def __call__(self, ss: Any, order: int = 0) -> np.ndarray:
                return self.curve.evaluate(ss, order, pieces=self.pieces)

            @property
            def dof(self) -> int:
                return self.curve.dim

            @property
            def path_interval(self) -> np.ndarray:
                return np.array([self.s0, self.s1])

        _SECTION_PATH = SectionPath
    return _SECTION_PATH(curve, s0, s1)


def _gridpoints(curve: BlendedCurve, s0: float, s1: float, n: int) -> np.ndarray:
    """About ``n`` gridpoints on ``[s0, s1]``, spread by length, ≥ MIN_ARC_POINTS per arc, and a
    close pair on both sides of every break between pieces (where the curvature jumps)."""
    k0, k1 = curve.section_pieces(s0, s1)
    span = s1 - s0
    pts = []
    for k in range(k0, k1 + 1):
        a, b = curve.breaks[k], curve.breaks[k + 1]
        m = max(math.ceil(n * (b - a) / span), 2)
        if curve.origins[k][0] == "arc":
            m = max(m, MIN_ARC_POINTS)
        pts.append(np.linspace(a, b, m + 1)[1:-1])
    eps = _JUMP * span
    jumps = curve.breaks[k0 + 1 : k1 + 1]
    g = np.concatenate([[s0], *pts, jumps - eps, jumps + eps, [s1]])
    g = np.unique(g)
    return g[(g >= s0) & (g <= s1)]


#: Spacing (rad) of the limit bound's check points on an arc (see :func:`limit_bound`).
ARC_CHECK = 1e-4
_CHUNK = 20_000  # cuts per batch in limit_bound


def _cut_bounds(
    curve: BlendedCurve, law: TimeLaw, pts: np.ndarray, pieces: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of ``|q̇_i|`` and ``|q̈_i|`` (units/s, units/s²) on each cut between ``pts``."""
    k0, k1 = pieces
    a, b = pts[:-1], pts[1:]
    mid = 0.5 * (a + b)
    piece = np.clip(curve.piece_index(mid), k0, k1)
    g = np.clip(np.searchsorted(law.s, mid, side="right") - 1, 0, len(law.u) - 1)
    u = law.u[g]

    def x_at(s: np.ndarray) -> np.ndarray:
        return np.maximum(law.sd[g] ** 2 + 2.0 * u * (s - law.s[g]), 0.0)

    xa, xb = x_at(a), x_at(b)
    d1a, d1b, d2a, d2b = (np.empty((len(a), curve.dim)) for _ in range(4))
    lip_v = np.zeros((len(a), curve.dim))  # Lipschitz constant of |c_i'| on the cut
    lip_a = np.zeros((len(a), curve.dim))  # ... of q̈_i
    for k in np.unique(piece):
        m = piece == k
        p, s0 = curve.pieces[k], curve.breaks[k]
        d1a[m], d1b[m] = p.evaluate(a[m] - s0, 1), p.evaluate(b[m] - s0, 1)
        d2a[m], d2b[m] = p.evaluate(a[m] - s0, 2), p.evaluate(b[m] - s0, 2)
        if isinstance(p, Arc):
            amp = np.hypot(p.u1, p.x)[None, :]
            r = p.radius
            lip_v[m] = amp / r
            xmax = np.maximum(xa[m], xb[m])[:, None]
            lip_a[m] = amp * (xmax / r**2 + 3.0 * np.abs(u[m])[:, None] / r)
    h = (b - a)[:, None]
    speed = np.sqrt(np.maximum(xa, xb))[:, None]
    vel = (np.maximum(np.abs(d1a), np.abs(d1b)) + 0.5 * lip_v * h) * speed
    fa = d2a * xa[:, None] + d1a * u[:, None]
    fb = d2b * xb[:, None] + d1b * u[:, None]
    acc = 0.5 * (np.abs(fa) + np.abs(fb)) + 0.5 * lip_a * h
    return vel, acc


def limit_bound(curve: BlendedCurve, law: TimeLaw, vlim: np.ndarray, alim: np.ndarray) -> float:
    """An upper bound of ``max(|q̇_i|/v_i, sqrt(|q̈_i|/a_i))`` over a whole section, every instant.

    The section is cut at its gridpoints, at the breaks between pieces and, on arcs, every
    :data:`ARC_CHECK` rad. On each cut ``[a, b]`` one piece is traversed with one constant path
    acceleration ``u``, so ``x = ṡ²`` is linear and ``ṡ`` monotone. On a straight piece
    ``q̇_i = c_i' ṡ`` peaks at an end and ``q̈_i = c_i' u`` is constant: the ends give the exact
    maximum. On an arc of radius r the second and third derivatives of ``c_i`` are at most
    ``A_i / r`` and ``A_i / r²`` with ``A_i = hypot(u1_i, x_i)``, so ``|c_i'|`` and
    ``q̈_i = c_i'' x + c_i' u`` are Lipschitz in s with constants ``A_i / r`` and
    ``A_i (x_max / r² + 3|u| / r)``; a Lipschitz function on ``[a, b]`` never exceeds the mean
    of its end values plus ``Lip · (b − a) / 2``.
    """
    k0, k1 = curve.section_pieces(float(law.s[0]), float(law.s[-1]))
    cuts = [law.s, curve.breaks[k0 : k1 + 2]]
    for k in range(k0, k1 + 1):
        p = curve.pieces[k]
        if isinstance(p, Arc):
            m = math.ceil(p.angle / ARC_CHECK)
            cuts.append(curve.breaks[k] + np.linspace(0.0, p.length, m + 1))
    pts = np.unique(np.concatenate(cuts))
    pts = pts[(pts >= law.s[0]) & (pts <= law.s[-1])]
    rv = ra = 0.0
    for c0 in range(0, len(pts) - 1, _CHUNK):  # bounded memory on long arcs
        cv, ca = _cut_bounds(curve, law, pts[c0 : c0 + _CHUNK + 1], (k0, k1))
        rv = max(rv, float(np.max(cv / vlim, initial=0.0)))
        ra = max(ra, float(np.max(ca / alim, initial=0.0)))
    return max(rv, math.sqrt(ra))


def time_curve(
    curve: BlendedCurve,
    velocity_limits: np.ndarray,
    acceleration_limits: np.ndarray,
    *,
    gridpoints: int = GRIDPOINTS,
) -> list[TimeLaw]:
    """Time-optimal rest-to-rest time laws for every section of ``curve`` (toppra).

    Parameters
    ----------
    curve : BlendedCurve
    velocity_limits, acceleration_limits : ndarray, shape (dim,)
        Symmetric joint limits (units/s, units/s²).
    gridpoints : int
        About this many toppra gridpoints per section.
    """
    import toppra.algorithm as algo
    import toppra.constraint as tc

    if gridpoints < 10:
        raise ValueError(f"gridpoints must be >= 10, got {gridpoints!r}")
    v = np.asarray(velocity_limits, dtype=float)
    a = np.asarray(acceleration_limits, dtype=float)
    constraints = [
        tc.JointVelocityConstraint(np.column_stack([-v, v])),
        tc.JointAccelerationConstraint(np.column_stack([-a, a])),
    ]
    laws = []
    for s0, s1 in curve.sections():
        inst = algo.TOPPRA(
            constraints,
            _section_path(curve, s0, s1),
            gridpoints=_gridpoints(curve, s0, s1, gridpoints),
            solver_wrapper="seidel",
            parametrizer="ParametrizeConstAccel",
        )
        _, sd, _ = inst.compute_parameterization(0.0, 0.0)
        if sd is None:
            raise RuntimeError(
                f"toppra found no parameterization of the section [{s0:.4g}, {s1:.4g}] "
                f"(return code {inst.problem_data.return_code})"
            )
        sd = np.maximum(np.asarray(sd, dtype=float), 0.0)
        sd[0] = sd[-1] = 0.0  # rest to rest (toppra's ends are 0 up to its tolerance)
        law = TimeLaw(inst.problem_data.gridpoints, sd)
        k = limit_bound(curve, law, v, a)
        if k > 1.0:
            law = law.scaled(k * (1.0 + 1e-12))
        laws.append(law)
    return laws


def time_parameterize(
    scene: Any,
    path: Any,
    *,
    vel_scale: float = 1.0,
    acc_scale: float = 1.0,
    padding: float = 0.0,
    blend: float = 0.5,
    shrink: float = 0.5,
    max_shrinks: int = 4,
    certify: bool = True,
    mode: str = "directional",
    phi_min: float = PHI_MIN,
    L: float | None = None,
    lookahead: float = LOOKAHEAD,
    gridpoints: int = GRIDPOINTS,
) -> Trajectory:
    """A certified, time-optimal, rest-to-rest trajectory along a planner's answer.

    Parameters
    ----------
    scene : Scene
        Its ``velocity_limits`` (URDF) and ``acceleration_limits`` (scene file) are the limits.
    path : array_like (n, dim), og.PathGeometric, og.SimpleSetup, SolveReport, ReferenceResult
        The planner's answer (see :func:`answer_waypoints`).
    vel_scale, acc_scale : float
        Shares in (0, 1] of the velocity and acceleration limits (MoveIt's scaling factors).
    padding : float
        Clearance (m) every collision pair must keep along the whole executed curve (0: the
        certificate proves it collision-free).
    blend : float
        First blend size at each corner as a share of the shorter neighbouring segment (0 to
        0.5; 0: stop at every corner).
    shrink, max_shrinks
        The fallback: a blend that fails the certificate shrinks by ``shrink``, at most
        ``max_shrinks`` times, before the motion stops at the exact corner.
    certify : bool
        Certify the curve (default). ``False`` keeps every blend at its first size unchecked and
        delivers an uncertified trajectory (for comparisons only).
    mode, phi_min, L, lookahead
        The certificate's settings (:func:`~ompl_gcscert.certify.curve.certify_curve`).
    gridpoints : int
        About this many toppra gridpoints per section between stops.

    Returns
    -------
    Trajectory
        ``trajectory.certificate`` covers every piece of the executed curve.

    Raises
    ------
    CertificationError
        The path itself does not certify (with ``certify=True``).
    """
    vlim, alim = _limits(scene, vel_scale, acc_scale)
    W = answer_waypoints(scene, path)
    if certify:
        curve, certificate, report = choose_blends(
            scene, W, blend=blend, shrink=shrink, max_shrinks=max_shrinks,
            L=L, phi_min=phi_min, mode=mode, lookahead=lookahead, padding=padding,
        )  # fmt: skip
    else:
        curve, certificate = BlendedCurve(W, max_blends(W, blend)), None
        report = BlendReport(
            corners=int(np.sum(curve.turn_angles[1:-1] > TURN_TOL)), blended=curve.num_blends
        )
    laws = time_curve(curve, vlim, alim, gridpoints=gridpoints)
    traj = Trajectory(
        curve,
        laws,
        joint_names=scene.joint_names,
        velocity_limits=vlim,
        acceleration_limits=alim,
        certificate=certificate,
        certified=False if certificate is None else None,
        blends=report,
        scene_name=scene.name,
    )
    log.info("trajectory: %.3f s over %.4f (%s)", traj.duration, curve.length, report.summary())
    return traj
