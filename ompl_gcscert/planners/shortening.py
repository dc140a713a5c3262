"""Certified path shortening: local moves that make a certified polyline shorter, free of OMPL.

Beyond the paper. Every move replaces a piece of a certified polyline by straight segments and is
kept only when each segment it leaves that was not a segment before passes the given check (the
planner's certificate), the pieces of cut segments included: a piece of a certified segment is
collision-free, but a point inside it may be closer to an obstacle than the certificate's stall
floor, so only a check of the piece itself proves it *as a segment* (the judge, ``verify_path``,
certifies every segment of a path on its own). So every segment of the output is a segment that
passed the check, whenever the input's are, and the output is never longer.

The moves:

* **vertex shortcuts** (:meth:`PathShortener.shortcut`): from each kept vertex, the farthest later
  vertex joined by a certified straight segment (regions do not matter: the certificate is the
  proof);
* **corner cuts** (:meth:`PathShortener.cut_corners`): a vertex ``v`` between ``a`` and ``b`` is
  replaced by ``p`` on ``[v, a]`` and ``r`` on ``[v, b]``, both at distance ``t`` from ``v``, when
  ``p → r`` is certified, and then the pieces ``a → p`` and ``r → b``. ``t`` starts at the shorter
  of the two segments (the cut then removes ``v``, or ends at a neighbour) and halves on every
  failure down to a floor. A failed try costs one check, on a segment near the corner: repeated,
  the cuts pull the path taut around the obstacles it touches, like OMPL's B-spline smoothing.

:meth:`PathShortener.run` alternates both until a pass gains less than ``tol`` of the length at
the finest floor, asking the termination condition before every certificate. It is deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["PathShortener", "ShortenerStats", "path_length"]

#: How many vertices on the shortcuts between corner-cut passes look (the first call looks at all).
LOCAL = 4
#: A check of the straight segment ``a → b``: True only when it is certified.
SegmentCheck = Callable[[np.ndarray, np.ndarray], bool]


def path_length(W: np.ndarray) -> float:
    """Length of the polyline ``W`` (n, dim) (rad / m)."""
    W = np.asarray(W, dtype=float)
    return float(np.sum(np.linalg.norm(np.diff(W, axis=0), axis=1))) if len(W) > 1 else 0.0


@dataclass
class ShortenerStats:
    """What a shortener did: checks asked, checks passed, passes run."""

    checks: int = 0
    accepted: int = 0
    passes: int = 0


class PathShortener:
    """Certified vertex shortcuts and corner cuts (see the module docstring).

    Parameters
    ----------
    check : callable
        ``check(a, b) -> bool``: True only when the segment ``a → b`` is certified.
    first_cut : float
        Floor of the corner cuts' ``t`` in the first passes, as a share of the path length; it
        halves whenever a pass gains less than ``tol``, down to ``min_cut``.
    min_cut : float
        Finest floor of ``t`` (share of the path length).
    tol : float
        A pass that gains less than this share of the length at the finest floor ends the run.
    max_vertices : int
        Corner cuts stop adding vertices beyond this count (the shortcuts remove them again).
    """

    def __init__(
        self,
        check: SegmentCheck,
        *,
        first_cut: float = 2e-3,
        min_cut: float = 2.5e-4,
        tol: float = 1e-4,
        max_vertices: int = 64,
    ) -> None:
        self._check = check
        self.first_cut = float(first_cut)
        self.min_cut = float(min_cut)
        self.tol = float(tol)
        self.max_vertices = int(max_vertices)
        self.stats = ShortenerStats()
        self.floor: float | None = None  # the corner cuts' current floor (share of the length)
        self.converged = False

    def check(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The segment check, counted."""
        self.stats.checks += 1
        ok = bool(self._check(a, b))
        self.stats.accepted += ok
        return ok

    # -- moves ---------------------------------------------------------------------------------

    def shortcut(
        self,
        W: np.ndarray,
        ptc: Callable[[], bool],
        max_checks: int | None = None,
        window: int | None = None,
    ) -> np.ndarray:
        """Greedy certified shortcuts: from each kept vertex, the farthest later vertex (at most
        ``window`` vertices on) joined by a certified straight segment (at most ``max_checks``
        checks, default ``4 · len(W)``)."""
        W = np.asarray(W, dtype=float)
        budget = 4 * len(W) if max_checks is None else int(max_checks)
        out, i, spent = [W[0]], 0, 0
        while i < len(W) - 1:
            j = len(W) - 1 if window is None else min(len(W) - 1, i + window)
            while j > i + 1 and spent < budget and not ptc():
                spent += 1
                if self.check(W[i], W[j]):
                    break
                j -= 1
            else:  # no certified shortcut from W[i] (or out of budget): keep the next vertex
                j = i + 1
            out.append(W[j])
            i = j
        return np.array(out)

    def cut_corners(self, W: np.ndarray, ptc: Callable[[], bool], floor: float) -> np.ndarray:
        """One pass of corner cuts over the vertices of ``W``; ``floor``: smallest ``t`` (rad / m)."""
        pts = [np.asarray(w, dtype=float) for w in W]
        i = 1
        while i < len(pts) - 1 and not ptc():
            a, v, b = pts[i - 1], pts[i], pts[i + 1]
            da, db = a - v, b - v
            la, lb = float(np.linalg.norm(da)), float(np.linalg.norm(db))
            if la < 1e-12 or lb < 1e-12:  # a repeated vertex: drop it
                del pts[i]
                continue
            cos = float(da @ db) / (la * lb)
            t = min(la, lb)
            # the most a cut at v can gain: 2 t (1 - sin(angle / 2)); skip nearly straight vertices
            gain = 2.0 * t * (1.0 - math.sqrt(max(0.0, 0.5 * (1.0 - cos))))
            if gain < floor * 1e-2:
                i += 1
                continue
            new: list[np.ndarray] | None = None
            while t >= floor and not ptc():
                p = a if t >= la else v + (t / la) * da
                r = b if t >= lb else v + (t / lb) * db
                if (
                    self.check(p, r)
                    and (t >= la or self.check(a, p))
                    and (t >= lb or self.check(r, b))
                ):
                    new = ([p] if t < la else []) + ([r] if t < lb else [])
                    break
                t *= 0.5
            if new is None:
                i += 1
                continue
            if len(pts) + len(new) - 1 > self.max_vertices and len(new) == 2:
                i += 1  # no more room: leave this corner
                continue
            pts[i : i + 1] = new
            i += len(new)  # a removed vertex: its successor is looked at next, from index i
        return np.array(pts)

    # -- the loop ------------------------------------------------------------------------------

    def run(
        self,
        W: np.ndarray,
        ptc: Callable[[], bool],
        on_better: Callable[[np.ndarray, float], None] | None = None,
        max_passes: int | None = None,
    ) -> np.ndarray:
        """Shortcuts, then passes of corner cuts and local shortcuts until they stop paying (or
        ``ptc``, or ``max_passes`` passes in this call).

        ``on_better(path, length)`` is called after every pass that shortened the path, so a caller
        interrupted by ``ptc`` keeps what the finished passes gained. A later call goes on from the
        floor this one reached (:attr:`floor`); :attr:`converged` says the finest floor stopped
        paying.
        """
        W = np.asarray(W, dtype=float)
        best = path_length(W)
        if self.floor is None:  # the first call: long shortcuts first
            self.floor = self.first_cut
            W2 = self.shortcut(W, ptc)
            c2 = path_length(W2)
            if c2 < best - 1e-12:
                W, best = W2, c2
                if on_better is not None:
                    on_better(W, best)
        passes = 0
        while not ptc() and not self.converged and len(W) > 2 and best > 0:
            if max_passes is not None and passes >= max_passes:
                break
            passes += 1
            self.stats.passes += 1
            W2 = self.shortcut(self.cut_corners(W, ptc, self.floor * best), ptc, window=LOCAL)
            c2 = path_length(W2)
            gained = best - c2
            if gained > 1e-12:
                W, best = W2, c2
                if on_better is not None:
                    on_better(W, best)
            if gained < self.tol * best and not ptc():
                if self.floor <= self.min_cut * (1 + 1e-9):
                    self.converged = True
                self.floor = max(self.min_cut, 0.5 * self.floor)
        return W
