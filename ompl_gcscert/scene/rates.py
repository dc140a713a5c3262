"""How fast each collision pair's distance can fall along a piece of motion.

Along a piece traversed at unit speed with ``|dq_i/ds| ≤ speeds_i``, a point ``x`` of a body moves
at most at ``Σ_k speeds_k ρ_k(x)``, where ``ρ_k(x)`` is its distance from joint ``k``'s axis (1 for
a prismatic joint), summed over the joints that move the body. A pair's distance falls at most at
that sum over the joints that move one of its bodies and not the other (a joint that moves both
moves them rigidly together). The scene bounds ``ρ_k`` once, over all configurations (its
``pair_reaches``: the constant rate ``w_p``); :class:`PairRates` also bounds it *at* the
configuration of a query, which is usually much smaller (an arm is rarely stretched out toward
the axis it turns about):

* at ``q``, every point of a geometry lies within ``ρ_k(q) = |c − axis_k| + radius`` of revolute
  axis ``k`` (``c`` the bounding sphere's centre), never more than the constant bound;
* along the piece, ``ρ_k`` changes only through the joints between ``k`` and the body (joints
  before ``k``, and ``k`` itself, move the point and the axis rigidly together), so
  ``ρ_k(s) ≤ ρ_k(q) + V_k s`` with ``V_k = Σ_{k' after k} speeds_k' r_k'`` (constant reaches);
* so pair ``p``'s distance falls at most at ``w0_p + w1_p s`` (``w0`` at ``q``, ``w1`` the
  growth), and ``d_p(s) ≥ d_p(q) − w0_p s − w1_p s²/2``: it stays positive for
  ``s < 2 d / (w0 + √(w0² + 2 w1 d))``. The constant rate gives ``d / w_p``; either bound
  holds, so the stride is the larger of the two.

Units: m for distances, m per configuration unit for rates.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["ConfigurationMemo", "PairRates", "quadratic_strides", "stride", "strides"]


@dataclass(frozen=True, eq=False)
class PairRates:
    """Per-pair rates of a piece (unit speed, ``|dq_i/ds| ≤ speeds_i``), scaled by ``scale``
    (:meth:`Scene.piece_rates`).

    ``const`` (n_pairs,) are the constant rates ``scale · pair_reaches @ speeds`` (m per unit);
    ``growth`` (n_pairs,) the ``w1`` above (m per unit²); ``entry_speeds`` the scaled speed of
    the joint of each (geometry, revolute axis) entry of the scene's tables. The rate at a
    configuration is computed by the scene at each query (:meth:`Scene.min_stride`).
    """

    const: np.ndarray
    growth: np.ndarray
    entry_speeds: np.ndarray


def quadratic_strides(d: np.ndarray, w0: np.ndarray, w1: np.ndarray) -> np.ndarray:
    """``2d / (w0 + √(w0² + 2 w1 d))`` of each pair (configuration units; 0 where ``d ≤ 0``):
    the stride of the rate at the configuration alone, never longer than :func:`strides`."""
    pos = np.maximum(d, 0.0)
    return 2.0 * pos / (w0 + np.sqrt(w0 * w0 + 2.0 * w1 * pos))


def strides(d: np.ndarray, w0: np.ndarray, w1: np.ndarray, wc: np.ndarray) -> np.ndarray:
    """Proven stride (configuration units) of each pair from its distance ``d`` (m) beyond the
    margin: the larger of ``2d / (w0 + √(w0² + 2 w1 d))`` and ``d / wc``; ``d`` itself where
    ``d ≤ 0`` (a collision, or a margin not kept, has no stride)."""
    return np.where(d > 0, np.maximum(quadratic_strides(d, w0, w1), np.maximum(d, 0.0) / wc), d)


def stride(d: float, w0: float, w1: float, wc: float) -> float:
    """:func:`strides` of one pair (plain floats: the culling loop's per-pair step)."""
    if d <= 0:
        return d
    return max(2.0 * d / (w0 + math.sqrt(w0 * w0 + 2.0 * w1 * d)), d / wc)


class ConfigurationMemo:
    """What clearance queries learnt at configurations, for pieces that share an endpoint.

    Roadmap nodes and via points start and end many segments, each in its own direction; the
    distances at a configuration do not depend on the direction, so :meth:`Scene.min_stride`
    keeps them here (bounds, placements, the exact pair distances it computed) and computes
    only the pairs a new direction needs that it lacks. Keys are the configurations' bytes; at
    most ``capacity`` entries, the least recently used dropped first. One memo per scene.
    """

    def __init__(self, capacity: int = 4096) -> None:
        self.capacity = int(capacity)
        self._entries: OrderedDict[bytes, Any] = OrderedDict()

    def get(self, key: bytes) -> Any:
        """The entry of ``key`` (None when unknown), now the most recently used."""
        hit = self._entries.get(key)
        if hit is not None:
            self._entries.move_to_end(key)
        return hit

    def put(self, key: bytes, entry: Any) -> None:
        """Keep ``entry`` under ``key``, dropping the least recently used beyond ``capacity``."""
        self._entries[key] = entry
        self._entries.move_to_end(key)
        while len(self._entries) > self.capacity:
            self._entries.popitem(last=False)

    def clear(self) -> None:
        """Forget every entry."""
        self._entries.clear()

    def __len__(self) -> int:
        return len(self._entries)
