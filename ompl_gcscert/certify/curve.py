"""The clearance certificate extended to curves: a chain of balls along each piece of a curve.

A clearance query at ``c(σ0)`` proves a ball of configuration space free (global mode:
``B(c(σ0), φ/L)``). A piece traversed proportionally to its arc length never moves faster than
its arc length, ``|c(σ) − c(σ0)| ≤ |σ − σ0|``, so the ball covers every point of the piece
within arc length ``φ/L`` of ``σ0`` whatever the piece's shape. Directional mode carries over
too: if ``|c_i'(σ)| ≤ m_i`` along the whole piece (unit speed), each pair distance falls at most
at ``w_p = Σ_i r^p_i m_i`` along it (the rate bound of a straight segment holds pointwise, with
``|c'|`` in place of ``|u|``), and never faster than ``|r^p|₂`` since ``|c'| = 1``; so
``min_p d_p / min(w_p, |r^p|₂)`` is a proven stride in arc length, never shorter than ``φ/L``.
The rates bounded at the query's configuration (:mod:`ompl_gcscert.scene.rates`) carry over in
the same way, with ``m`` in place of ``|u|``. For a straight piece ``m = |u|`` and the rates are
the segment certificate's.

:func:`certify_curve` runs the segment certificate's chain
(:func:`~ompl_gcscert.certify.certificate.ball_chain`: same query order, look-ahead, stall rule
and ``phi_min``) along every piece in arc length. A piece is anything that follows the
:class:`CurvePiece` protocol; the trajectory layer's straight pieces and circular corner blends
(:mod:`ompl_gcscert.trajectory.curve`) do. Joint bounds are checked on the corners of a convex
hull that holds the piece (the box of joint bounds is convex).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from .certificate import (
    LOOKAHEAD,
    PHI_MIN,
    Mode,
    SegmentCertificate,
    ball_chain,
    check_lookahead,
    check_padding,
    out_of_bounds_certificate,
    resolve_lipschitz,
)

if TYPE_CHECKING:
    from ..scene import Scene

__all__ = ["CurveCertificate", "CurvePiece", "certify_curve", "certify_piece"]


@runtime_checkable
class CurvePiece(Protocol):
    """One smooth piece of a configuration-space curve, as the certificate needs it.

    The soundness of :func:`certify_curve` rests on the three promises below; the trajectory
    layer's pieces keep them exactly (tests check them against dense samples).

    Attributes
    ----------
    length : float
        Arc length (configuration units, rad or m).
    """

    length: float

    def point(self, t: float) -> np.ndarray:
        """Configuration (dim,) at the share ``t`` in [0, 1] of the arc length.

        Promise: the piece is traversed proportionally to arc length, so
        ``|point(t) − point(t0)| ≤ length · |t − t0|``.
        """
        ...

    def speed_bounds(self) -> np.ndarray:
        """Promise: ``|c_i'(σ)| ≤ speed_bounds()[i]`` for every joint i on the unit-speed piece."""
        ...

    def hull(self) -> np.ndarray:
        """Promise: points (k, dim) whose convex hull contains the whole piece."""
        ...


@dataclass(frozen=True, eq=False)
class CurveCertificate:
    """Result of :func:`certify_curve`.

    Attributes
    ----------
    certified : bool
        Every piece certified: every configuration of the curve is collision-free and inside the
        joint bounds (with ``padding``, every pair keeps at least that distance).
    pieces : tuple of SegmentCertificate
        One per examined piece, in curve order (``failure_t`` is a share of the piece's length).
    queries : int
        Clearance queries spent.
    first_failure : int or None
        Index of the first failing piece (``None`` when certified).
    num_pieces : int
        Pieces in the curve.
    length : float
        Total arc length of the examined pieces (configuration units).
    padding : float
        Clearance (m) the certificate demanded of every pair.
    """

    certified: bool
    pieces: tuple[SegmentCertificate, ...]
    queries: int
    first_failure: int | None
    num_pieces: int
    length: float
    padding: float = 0.0

    @property
    def failing_pieces(self) -> tuple[int, ...]:
        """Indices of the examined pieces that did not certify."""
        return tuple(i for i, c in enumerate(self.pieces) if not c.certified)

    @property
    def min_clearance(self) -> float:
        """Smallest ``min_clearance`` over the examined pieces (m)."""
        vals = [c.min_clearance for c in self.pieces if not math.isnan(c.min_clearance)]
        return min(vals) if vals else math.nan

    @classmethod
    def combine(
        cls, pieces: Iterable[SegmentCertificate], padding: float = 0.0
    ) -> CurveCertificate:
        """The certificate of a curve from the certificates of its pieces, in curve order."""
        pieces = tuple(pieces)
        first = next((i for i, c in enumerate(pieces) if not c.certified), None)
        return cls(
            first is None,
            pieces,
            sum(c.queries for c in pieces),
            first,
            len(pieces),
            float(sum(c.length for c in pieces)),
            padding,
        )


def certify_piece(
    scene: Scene,
    piece: CurvePiece,
    *,
    L: float | None = None,
    phi_min: float = PHI_MIN,
    mode: Mode = "directional",
    lookahead: float = LOOKAHEAD,
    padding: float = 0.0,
) -> SegmentCertificate:
    """Prove one curve piece collision-free (see :func:`certify_curve` for the parameters)."""
    L = resolve_lipschitz(scene, L, phi_min, mode)
    check_lookahead(lookahead)
    check_padding(padding)
    length = float(piece.length)
    if not (length >= 0 and math.isfinite(length)):
        raise ValueError(f"piece length must be a finite number >= 0, got {length!r}")
    lo, hi = scene.bounds
    H = np.asarray(piece.hull(), dtype=float).reshape(-1, scene.dim)
    if not np.all(np.isfinite(H)):
        raise ValueError("piece hull contains NaN or inf")
    outside = np.flatnonzero(np.any((H < lo) | (H > hi), axis=1))
    a = np.asarray(piece.point(0.0), dtype=float)
    b = np.asarray(piece.point(1.0), dtype=float)
    if outside.size:
        # report the endpoint that leaves the bounds, else the piece's start
        for t_end, q_end in ((0.0, a), (1.0, b)):
            if np.any(q_end < lo) or np.any(q_end > hi):
                return out_of_bounds_certificate(t_end, q_end, length, mode)
        return out_of_bounds_certificate(0.0, a, length, mode)
    w = None
    if mode == "directional" and length > 0:
        rates = scene.piece_rates(np.asarray(piece.speed_bounds(), dtype=float), L / scene.lipschitz)
        # a unit-speed curve moves pair p's distance at most at |r^p|₂ (Cauchy-Schwarz), which
        # the sum of per-joint maxima can exceed on a turning piece: keep the smaller bound
        cap = np.linalg.norm(scene.pair_reaches, axis=1) * (L / scene.lipschitz)
        w = replace(rates, const=np.minimum(rates.const, np.maximum(cap, 1e-12)))
    return ball_chain(
        scene, a, b, piece.point, length, w,
        L=L, phi_min=phi_min, mode=mode, lookahead=lookahead, padding=padding,
    )  # fmt: skip


def _pieces_of(curve: Any) -> list[CurvePiece]:
    pieces = list(getattr(curve, "pieces", curve))
    for i, p in enumerate(pieces):
        if not isinstance(p, CurvePiece):
            raise TypeError(
                f"piece {i} ({type(p).__name__}) lacks length, point(t), speed_bounds() or hull()"
            )
    return pieces


def certify_curve(
    scene: Scene,
    curve: Any,
    *,
    L: float | None = None,
    phi_min: float = PHI_MIN,
    mode: Mode = "directional",
    lookahead: float = LOOKAHEAD,
    padding: float = 0.0,
    stop_at_first: bool = False,
) -> CurveCertificate:
    """Prove a piecewise-smooth configuration-space curve collision-free, piece by piece.

    Parameters
    ----------
    scene : Scene
        The oracle.
    curve : object with ``pieces``, or a sequence of CurvePiece
        E.g. a :class:`~ompl_gcscert.trajectory.curve.BlendedCurve`.
    L : float, optional
        Lipschitz constant of φ (m per configuration unit); ``scene.lipschitz`` by default, may
        only be larger.
    phi_min : float
        Stall floor (m), as in :func:`~ompl_gcscert.certify.certificate.certify_segment`: a
        proven stride shorter than ``phi_min / L`` (arc length) stops the chain.
    mode : {"directional", "global"}
        Per-pair strides with the piece's speed bounds (default), or ``φ / L``.
    lookahead : float
        Share of the last stride the chain queries beyond its frontier (0: the plain chain).
    padding : float
        Clearance (m) every pair must keep along the curve (0: collision-free is enough).
    stop_at_first : bool
        Stop at the first piece that fails (later pieces are not examined).

    Returns
    -------
    CurveCertificate
    """
    resolve_lipschitz(scene, L, phi_min, mode)
    check_lookahead(lookahead)
    check_padding(padding)
    pieces = _pieces_of(curve)
    out = []
    for piece in pieces:
        c = certify_piece(
            scene, piece, L=L, phi_min=phi_min, mode=mode, lookahead=lookahead, padding=padding
        )
        out.append(c)
        if stop_at_first and not c.certified:
            break
    cert = CurveCertificate.combine(out, padding)
    return CurveCertificate(
        cert.certified, cert.pieces, cert.queries, cert.first_failure, len(pieces),
        cert.length, padding,
    )  # fmt: skip
