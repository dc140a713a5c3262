"""The executed curve: a polyline whose corners are replaced by circular blends.

At an interior waypoint ``W_i`` with incoming unit direction ``u1`` and outgoing ``u2`` (turning
angle α), a blend of size δ leaves the incoming segment at ``P1 = W_i − δ u1`` and joins the
outgoing one at ``P2 = W_i + δ u2`` along the circular arc tangent to both, of radius
``r = δ / tan(α/2)``, in the plane of the two segments. This is the blend of Kunz & Stilman,
"Time-Optimal Trajectory Generation for Path Following with Bounded Acceleration and Velocity"
(RSS 2012), which MoveIt's time-optimal trajectory generation uses; there the size comes from a
maximal deviation, here from what the certificate can prove (see
:func:`~ompl_gcscert.trajectory.timing.time_parameterize`).

The curve is C¹ (continuous unit tangent) wherever a corner is blended, and is parameterized by
arc length ``s`` with analytic first and second derivatives (``|c'| = 1``, ``|c''| = 1/r`` on an
arc, 0 on a straight piece). A corner with δ = 0 is a *stop*: the curve keeps the exact corner
and the trajectory comes to rest there. Every piece follows
:class:`~ompl_gcscert.certify.curve.CurvePiece`, so
:func:`~ompl_gcscert.certify.curve.certify_curve` certifies the curve exactly as it is executed.
An arc lies in the triangle ``P1 W_i P2`` (a circular arc of angle below π inside the two
tangents that meet at ``W_i``), so it stays inside the joint bounds when the polyline does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["REVERSAL_TOL", "TURN_TOL", "Arc", "BlendedCurve", "Line", "max_blends"]

#: Corners that turn by less than this (rad) are passed straight through: no blend, no stop.
TURN_TOL = 1e-9
#: Corners within this (rad) of a reversal get no blend (the arc's radius would vanish): a stop.
REVERSAL_TOL = 1e-6
_RESIDUE = 1e-9  # straight pieces shorter than this share of their segment are left out


@dataclass(frozen=True, eq=False)
class Line:
    """A straight piece ``start → end`` (configuration units), traversed at unit speed."""

    start: np.ndarray
    end: np.ndarray
    length: float = field(init=False)
    direction: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        start = np.asarray(self.start, dtype=float)
        end = np.asarray(self.end, dtype=float)
        length = float(np.linalg.norm(end - start))
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)
        object.__setattr__(self, "length", length)
        u = (end - start) / length if length > 0 else np.zeros_like(start)
        object.__setattr__(self, "direction", u)

    def point(self, t: float) -> np.ndarray:
        """Configuration at the share ``t`` of the length (the segment certificate's ``a + tΔ``)."""
        return self.start + t * (self.end - self.start)

    def evaluate(self, sigma: np.ndarray, order: int = 0) -> np.ndarray:
        """``c``, ``c'`` or ``c''`` (order 0, 1, 2) at arc lengths ``sigma`` (n,) → (n, dim)."""
        sigma = np.asarray(sigma, dtype=float)
        if order == 0:
            t = sigma / self.length if self.length > 0 else np.zeros_like(sigma)
            return self.start + t[:, None] * (self.end - self.start)
        if order == 1:
            return np.broadcast_to(self.direction, (len(sigma), len(self.start))).copy()
        return np.zeros((len(sigma), len(self.start)))

    def speed_bounds(self) -> np.ndarray:
        """``|c_i'|`` (constant: the direction's components)."""
        return np.abs(self.direction)

    def hull(self) -> np.ndarray:
        """The two endpoints."""
        return np.vstack([self.start, self.end])


@dataclass(frozen=True, eq=False)
class Arc:
    """The circular blend of the corner ``corner`` between unit directions ``u1`` and ``u2``.

    Built by :meth:`at_corner`. ``c(σ) = center + r (sin θ · u1 − cos θ · x)``, ``θ = σ / r``,
    where ``x`` is the unit component of ``u2`` normal to ``u1``; ``c(0) = start``,
    ``c(r α) = end``.
    """

    corner: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    delta: float
    angle: float = field(init=False)
    radius: float = field(init=False)
    length: float = field(init=False)
    x: np.ndarray = field(init=False, repr=False)
    center: np.ndarray = field(init=False, repr=False)
    start: np.ndarray = field(init=False, repr=False)
    end: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        u1, u2 = np.asarray(self.u1, dtype=float), np.asarray(self.u2, dtype=float)
        cos_a = float(np.clip(u1 @ u2, -1.0, 1.0))
        angle = math.acos(cos_a)
        if not (TURN_TOL < angle < math.pi - REVERSAL_TOL) or not self.delta > 0:
            raise ValueError(f"no blend for a turn of {angle:.3g} rad with delta {self.delta!r}")
        x = u2 - cos_a * u1
        x /= np.linalg.norm(x)
        r = self.delta / math.tan(angle / 2)
        start = self.corner - self.delta * u1
        for name, value in (
            ("u1", u1), ("u2", u2), ("angle", angle), ("radius", r), ("length", r * angle),
            ("x", x), ("center", start + r * x), ("start", start),
            ("end", self.corner + self.delta * u2),
        ):  # fmt: skip
            object.__setattr__(self, name, value)

    @classmethod
    def at_corner(cls, prev: np.ndarray, corner: np.ndarray, nxt: np.ndarray, delta: float) -> Arc:
        """The blend of size ``delta`` (configuration units along each segment) at ``corner``."""
        corner = np.asarray(corner, dtype=float)
        u1 = corner - np.asarray(prev, dtype=float)
        u2 = np.asarray(nxt, dtype=float) - corner
        return cls(corner, u1 / np.linalg.norm(u1), u2 / np.linalg.norm(u2), float(delta))

    @property
    def deviation(self) -> float:
        """Distance from the corner to the arc (its midpoint), configuration units."""
        return self.radius * (1.0 / math.cos(self.angle / 2) - 1.0)

    def point(self, t: float) -> np.ndarray:
        """Configuration at the share ``t`` of the arc length."""
        th = t * self.angle
        return self.center + self.radius * (math.sin(th) * self.u1 - math.cos(th) * self.x)

    def evaluate(self, sigma: np.ndarray, order: int = 0) -> np.ndarray:
        """``c``, ``c'`` or ``c''`` (order 0, 1, 2) at arc lengths ``sigma`` (n,) → (n, dim)."""
        th = np.asarray(sigma, dtype=float)[:, None] / self.radius
        s, c = np.sin(th), np.cos(th)
        if order == 0:
            return self.center + self.radius * (s * self.u1 - c * self.x)
        if order == 1:
            return c * self.u1 + s * self.x
        return (c * self.x - s * self.u1) / self.radius

    def speed_bounds(self) -> np.ndarray:
        """Max over the arc of ``|c_i'(σ)| = |u1_i cos θ + x_i sin θ|``, θ ∈ [0, α], per joint.

        The amplitude ``hypot(u1_i, x_i)`` is reached where ``θ ≡ atan2(x_i, u1_i)`` (mod π)
        falls inside [0, α]; otherwise the maximum is at an end (``|u1_i|`` or ``|u2_i|``). The
        test errs toward the amplitude (a larger bound is still sound).
        """
        amp = np.hypot(self.u1, self.x)
        peak = np.mod(np.arctan2(self.x, self.u1), math.pi)
        inside = (peak <= self.angle + 1e-9) | (peak >= math.pi - 1e-9)
        ends = np.maximum(np.abs(self.u1), np.abs(self.u2))
        return np.where(inside, amp, ends)

    def hull(self) -> np.ndarray:
        """The triangle ``start, corner, end`` that holds the arc."""
        return np.vstack([self.start, self.corner, self.end])


def _turn_angles(W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment lengths (n-1,) and turning angle at each waypoint (n,; 0 at the ends)."""
    D = np.diff(W, axis=0)
    lengths = np.linalg.norm(D, axis=1)
    angles = np.zeros(len(W))
    if len(W) > 2:
        U = D / lengths[:, None]
        cos = np.clip(np.einsum("ij,ij->i", U[:-1], U[1:]), -1.0, 1.0)
        angles[1:-1] = np.arccos(cos)
    return lengths, angles


def max_blends(waypoints: Any, share: float = 0.5) -> np.ndarray:
    """The largest blend sizes a curve allows: ``share`` of the shorter neighbouring segment.

    With ``share ≤ 0.5`` two blends never overlap on a segment. Corners that turn by less than
    :data:`TURN_TOL` or nearly reverse get 0, like the two ends.
    """
    if not 0.0 <= share <= 0.5:
        raise ValueError(f"blend share must lie in [0, 0.5], got {share!r}")
    W = np.asarray(waypoints, dtype=float)
    lengths, angles = _turn_angles(W)
    out = np.zeros(len(W))
    if len(W) > 2:
        out[1:-1] = share * np.minimum(lengths[:-1], lengths[1:])
        blendable = (angles > TURN_TOL) & (angles < math.pi - REVERSAL_TOL)
        out[~blendable] = 0.0
    return out


class BlendedCurve:
    """A polyline with circular corner blends, evaluated in arc length.

    Parameters
    ----------
    waypoints : array_like, shape (n, dim)
        The polyline (rad or m); consecutive waypoints must differ.
    blends : array_like, shape (n,), optional
        Blend size δ_i at each waypoint (configuration units along each neighbouring segment):
        0 at the two ends; at most half of each neighbouring segment; 0 at an interior corner
        means a stop there. ``None``: no blends (stop at every corner).

    Attributes
    ----------
    pieces : tuple of Line and Arc
        In curve order; straight pieces of (nearly) zero length are left out.
    breaks : ndarray, shape (len(pieces) + 1,)
        Arc length at the start of each piece, and the total length.
    stops : ndarray
        Arc lengths where the curve has a corner (and the motion must be at rest): the ends and
        every turning waypoint without a blend.
    """

    def __init__(self, waypoints: Any, blends: Any = None) -> None:
        W = np.array(waypoints, dtype=float)
        if W.ndim != 2 or len(W) < 1:
            raise ValueError(f"waypoints must have shape (n >= 1, dim), got {W.shape}")
        if not np.all(np.isfinite(W)):
            raise ValueError("waypoints contain NaN or inf")
        n = len(W)
        d = np.zeros(n) if blends is None else np.array(blends, dtype=float).reshape(-1)
        if d.shape != (n,) or not np.all(np.isfinite(d)) or np.any(d < 0):
            raise ValueError(f"blends must be {n} finite sizes >= 0")
        lengths, angles = _turn_angles(W)
        if np.any(lengths <= 0):
            raise ValueError("consecutive waypoints must differ (remove repeated waypoints)")
        if n and (d[0] > 0 or d[-1] > 0):
            raise ValueError("the two ends cannot be blended")
        blendable = (angles > TURN_TOL) & (angles < math.pi - REVERSAL_TOL)
        d = np.where(blendable, d, 0.0)
        if n > 2:
            room = 0.5 * np.minimum(lengths[:-1], lengths[1:]) * (1 + 1e-12)
            if np.any(d[1:-1] > room):
                raise ValueError("a blend exceeds half of a neighbouring segment")
        W.flags.writeable = False
        d.flags.writeable = False
        self.waypoints = W
        self.blends = d
        self.turn_angles = angles
        self.dim = W.shape[1]
        pieces: list[Line | Arc] = []
        origins: list[tuple[str, int]] = []
        vertex_piece: dict[int, int] = {}
        stop_vertices, stops = ([0], [0.0]) if n > 1 else ([], [0.0])
        run = 0.0  # arc length so far
        enter = W[0]  # where the straight piece of the current segment starts
        for i in range(1, n):
            arc = Arc.at_corner(W[i - 1], W[i], W[i + 1], d[i]) if i < n - 1 and d[i] > 0 else None
            line = Line(enter, W[i] if arc is None else arc.start)
            # two blends that meet leave a rounding residue of a straight piece: drop it (its
            # direction would be noise, and the next piece starts within ~1e-16 of its end)
            if line.length > _RESIDUE * lengths[i - 1]:
                pieces.append(line)
                origins.append(("line", i - 1))
                run += line.length
            if arc is not None:
                vertex_piece[i] = len(pieces)
                pieces.append(arc)
                origins.append(("arc", i))
                run += arc.length
                enter = arc.end
            else:
                enter = W[i]
                if i == n - 1 or angles[i] > TURN_TOL:
                    stop_vertices.append(i)
                    stops.append(run)
        self.pieces: tuple[Line | Arc, ...] = tuple(pieces)
        #: per piece: ("line", segment index) or ("arc", waypoint index)
        self.origins: tuple[tuple[str, int], ...] = tuple(origins)
        self.breaks = np.concatenate([[0.0], np.cumsum([p.length for p in pieces])])
        self.length = float(self.breaks[-1])
        self.arc_of_vertex = vertex_piece  # interior waypoint -> index of its blend in pieces
        self.stop_vertices = tuple(stop_vertices)
        self.stops = np.array(stops)
        if n > 1:
            self.stops[-1] = self.length  # the same sum, in the same order; exact by construction

    # -- structure -------------------------------------------------------------------------------

    @property
    def num_blends(self) -> int:
        """Corners replaced by an arc."""
        return len(self.arc_of_vertex)

    def sections(self) -> list[tuple[float, float]]:
        """Arc-length intervals between consecutive stops (each starts and ends at rest)."""
        return [(float(a), float(b)) for a, b in zip(self.stops[:-1], self.stops[1:]) if b > a]

    def section_pieces(self, s0: float, s1: float) -> tuple[int, int]:
        """First and last index of the pieces that make up the section ``[s0, s1]``."""
        k0 = int(np.searchsorted(self.breaks, s0, side="right") - 1)
        k1 = int(np.searchsorted(self.breaks, s1, side="left") - 1)
        n = max(len(self.pieces) - 1, 0)
        return min(max(k0, 0), n), min(max(k1, k0, 0), n)

    # -- evaluation ------------------------------------------------------------------------------

    def piece_index(self, s: np.ndarray) -> np.ndarray:
        """Index of the piece that holds each arc length (a break belongs to the later piece)."""
        k = np.searchsorted(self.breaks, np.asarray(s, dtype=float), side="right") - 1
        return np.clip(k, 0, max(len(self.pieces) - 1, 0))

    def evaluate(self, s: Any, order: int = 0, pieces: tuple[int, int] | None = None) -> np.ndarray:
        """Position (order 0), unit tangent ``c'`` (1) or ``c''`` (2) at arc lengths ``s``.

        ``s`` is a scalar (→ (dim,)) or an array (n,) (→ (n, dim)), clipped to [0, length]. A
        break between pieces belongs to the later piece, unless ``pieces = (k0, k1)`` confines
        the evaluation to those pieces (a section's ends take their derivatives from the
        section's own pieces).
        """
        if order not in (0, 1, 2):
            raise ValueError(f"order must be 0, 1 or 2, got {order!r}")
        scalar = np.ndim(s) == 0
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.length)
        if not self.pieces:
            out = (
                np.repeat(self.waypoints[:1], len(s), axis=0)
                if order == 0
                else np.zeros((len(s), self.dim))
            )
            return out[0] if scalar else out
        k = self.piece_index(s)
        if pieces is not None:
            k = np.clip(k, pieces[0], pieces[1])
        out = np.empty((len(s), self.dim))
        for j in np.unique(k):
            m = k == j
            out[m] = self.pieces[j].evaluate(s[m] - self.breaks[j], order)
        return out[0] if scalar else out

    def __repr__(self) -> str:
        return (
            f"BlendedCurve({len(self.waypoints)} waypoints, {self.num_blends} blends, "
            f"{len(self.stops) - 2 if len(self.stops) > 1 else 0} interior stops, "
            f"length {self.length:.4f})"
        )
