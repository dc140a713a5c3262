"""OMPL validators backed by the scene's oracle: a coal validity checker and the certificate.

* :class:`CoalValidityChecker` — ``isValid`` (bounds + coal collision check) and ``clearance``
  (φ in metres), so OMPL's clearance objectives and ``PathGeometric.clearance()`` work.
* :class:`CertificateMotionValidator` — ``checkMotion`` by the continuous certificate of
  :mod:`ompl_gcscert.certify.certificate`: a motion is accepted only with a proof that covers it whole.
  Both call forms; the three-argument one fills the last valid state and its fraction.
* :func:`make_setup` — an ``og.SimpleSetup`` on a ``RealVectorStateSpace`` with the scene's joint
  bounds, the coal checker and either validator.

Usage with any planner that checks motions (EIT* does not: it checks edges through the state
validity checker, so for it the certificate can only judge the result)::

    ss = make_setup(load_scene("panda_shelf"))           # certificate validator, already set
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    ss.setStartAndGoalStates(start, goal)
    ss.solve(2.0)

States are read with ``space.copyToReals`` (measured 3.9 µs at 7 DOF and 5.5 µs at 14 DOF,
against 5.4 µs and 9.2 µs for ``s[i]`` element by element), which needs ``space.setup()``: the
constructors call it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ..ompl import ob, og, ou
from .certificate import (
    LOOKAHEAD,
    PHI_MIN,
    Mode,
    SegmentCertificate,
    certify_segment,
    check_lookahead,
    check_padding,
    resolve_lipschitz,
)
from ..scene.rates import ConfigurationMemo

if TYPE_CHECKING:
    from ..scene import Scene

__all__ = ["CertificateMotionValidator", "CoalValidityChecker", "SetupObjects", "make_setup"]

#: Configurations whose queries a motion validator keeps for motions that share them.
VALIDATOR_MEMO = 1024


class _StateReader:
    """Reads a ``RealVectorStateSpace`` state into a fresh float array."""

    def __init__(self, space: Any, dim: int) -> None:
        space.setup()  # copyToReals needs the space's value locations
        self._space = space
        self._dim = dim
        self._buf = ou.vectorDouble()

    def __call__(self, state: Any) -> np.ndarray:
        self._space.copyToReals(self._buf, state)
        return np.fromiter(self._buf, float, self._dim)


def _check_dims(si: Any, scene: Scene) -> Any:
    space = si.getStateSpace()
    if space.getDimension() != scene.dim:
        raise ValueError(f"state space has dimension {space.getDimension()}, the scene {scene.dim}")
    return space


class CoalValidityChecker(ob.StateValidityChecker):
    """``isValid`` and ``clearance`` from the scene's coal oracle.

    Parameters
    ----------
    si : ob.SpaceInformation
        Space information of a ``RealVectorStateSpace`` of the scene's dimension.
    scene : Scene
        The oracle.
    padding : float
        Safety margin (m): with ``padding > 0`` a state is valid only when its clearance is at
        least ``padding`` (one clearance query per valid state); 0 (default): collision-free.

    Attributes
    ----------
    valid_states, invalid_states, clearance_calls : int
        How often OMPL asked.
    """

    def __init__(self, si: Any, scene: Scene, *, padding: float = 0.0) -> None:
        super().__init__(si)
        self.scene = scene
        self.padding = check_padding(padding)
        self._read = _StateReader(_check_dims(si, scene), scene.dim)
        self._lo, self._hi = scene.bounds
        self.valid_states = 0
        self.invalid_states = 0
        self.clearance_calls = 0

    def configuration(self, state: Any) -> np.ndarray:
        """The state as a configuration array (rad or m)."""
        return self._read(state)

    def isValid(self, state: Any) -> bool:
        """Inside the joint bounds and collision-free (and at least ``padding`` from obstacles)."""
        q = self._read(state)
        ok = bool(np.all(q >= self._lo) and np.all(q <= self._hi)) and self.scene.is_valid(
            q, check=False
        )
        if ok and self.padding > 0:
            ok = self.scene.clearance(q, check=False) >= self.padding
        if ok:
            self.valid_states += 1
        else:
            self.invalid_states += 1
        return ok

    def clearance(self, state: Any, *rest: Any) -> float:
        """φ at the state (m): the smallest signed distance over the scene's pairs, ≤ 0 in collision.

        Outside the joint bounds there is no configuration to measure: ``-inf`` (the worst value
        for OMPL's clearance objectives; ``Scene.clearance`` raises ``ValueError`` there).
        """
        self.clearance_calls += 1
        q = self._read(state)
        if not (np.all(q >= self._lo) and np.all(q <= self._hi)):
            return -math.inf
        return float(self.scene.clearance(q, check=False))

    def reset_counters(self) -> None:
        """Set the counters to zero."""
        self.valid_states = self.invalid_states = self.clearance_calls = 0


class CertificateMotionValidator(ob.MotionValidator):
    """Motion validity by the continuous clearance certificate (no resolution parameter).

    A motion is valid only when :func:`~ompl_gcscert.certify.certificate.certify_segment` certifies the
    straight segment between the two states, so every configuration on it is collision-free.
    Set it with ``si.setMotionValidator(mv)`` before ``setup()`` (AIT* caches the validator in
    ``setup``); keep your own reference, ``si.getMotionValidator()`` raises ``TypeError``.

    Parameters
    ----------
    si : ob.SpaceInformation
        Space information of a ``RealVectorStateSpace`` of the scene's dimension.
    scene : Scene
        The oracle.
    mode, phi_min, L, lookahead, padding
        Passed to :func:`certify_segment` (directional strides, φ_min = 2 mm, the scene's L,
        look-ahead 0.7, no safety margin).

    Attributes
    ----------
    valid_motions, invalid_motions : int
        Motions accepted / rejected.
    clearance_queries : int
        Clearance queries the certificates spent.
    last_certificate : SegmentCertificate or None
        The most recent result.
    """

    def __init__(
        self,
        si: Any,
        scene: Scene,
        *,
        mode: Mode = "directional",
        phi_min: float = PHI_MIN,
        L: float | None = None,
        lookahead: float = LOOKAHEAD,
        padding: float = 0.0,
    ) -> None:
        super().__init__(si)
        self.scene = scene
        self._space = _check_dims(si, scene)
        self._read = _StateReader(self._space, scene.dim)
        check_lookahead(lookahead)
        self.padding = check_padding(padding)
        self._kw = {"mode": mode, "phi_min": phi_min, "L": L, "lookahead": lookahead, "padding": self.padding}
        resolve_lipschitz(scene, L, phi_min, mode)  # reject bad settings here, not inside a planner
        # a planner's motions start and end at its tree's states: each is queried once
        self._memo = ConfigurationMemo(VALIDATOR_MEMO)
        self.reset_counters()

    @property
    def settings(self) -> dict[str, Any]:
        """The certificate settings every motion is checked with (``mode``, ``phi_min``, ``L``,
        ``lookahead``, ``padding``)."""
        return dict(self._kw)

    def checkMotion(self, s1: Any, s2: Any, lastValid: Any = None) -> bool:
        """True when the motion ``s1 → s2`` is certified collision-free.

        With ``lastValid`` (an ``ob.pairStateDouble``) a rejected motion fills ``lastValid.second``
        with the fraction of the last configuration the certificate proved free from ``s1`` and
        ``lastValid.first`` with that state.
        """
        cert = certify_segment(
            self.scene, self._read(s1), self._read(s2), check=False, memo=self._memo, **self._kw
        )
        self.last_certificate = cert
        self.clearance_queries += cert.queries
        if cert.certified:
            self.valid_motions += 1
            return True
        self.invalid_motions += 1
        if lastValid is not None:
            t = cert.last_valid_t
            lastValid.second = t
            if lastValid.first is not None:
                self._space.interpolate(s1, s2, t, lastValid.first)
        return False

    def certify(self, s1: Any, s2: Any) -> SegmentCertificate:
        """The certificate of the motion ``s1 → s2`` (counters untouched)."""
        return certify_segment(
            self.scene, self._read(s1), self._read(s2), check=False, memo=self._memo, **self._kw
        )

    def reset_counters(self) -> None:
        """Set the counters to zero."""
        self.valid_motions = 0
        self.invalid_motions = 0
        self.clearance_queries = 0
        self.last_certificate: SegmentCertificate | None = None

    def counters(self) -> dict[str, int]:
        """Counters as a plain dict."""
        return {
            "valid_motions": self.valid_motions,
            "invalid_motions": self.invalid_motions,
            "clearance_queries": self.clearance_queries,
        }


@dataclass(frozen=True)
class SetupObjects:
    """The Python objects behind a :func:`make_setup` result (``ss.gcscert``), kept alive with it."""

    scene: Any
    space: Any
    checker: CoalValidityChecker
    motion_validator: CertificateMotionValidator | None
    validator: str


def make_setup(
    scene: Scene,
    validator: Literal["certificate", "discrete"] = "certificate",
    *,
    resolution: float | None = None,
    mode: Mode = "directional",
    phi_min: float = PHI_MIN,
    L: float | None = None,
    lookahead: float = LOOKAHEAD,
    padding: float = 0.0,
) -> Any:
    """An ``og.SimpleSetup`` for ``scene``: real-vector space, joint bounds, coal checker.

    Parameters
    ----------
    scene : Scene
        The oracle.
    validator : {"certificate", "discrete"}
        ``"certificate"``: :class:`CertificateMotionValidator` (set before ``setup``).
        ``"discrete"``: OMPL's default ``DiscreteMotionValidator`` with the coal checker.
    resolution : float, optional
        Discrete validator's step (rad or m): the longest valid segment fraction becomes
        ``resolution / space.getMaximumExtent()``. Default: OMPL's (1 % of the extent). With the
        certificate it only affects planners' own uses of the fraction, never the motion checks.
    mode, phi_min, L, lookahead
        Certificate settings (see :func:`~ompl_gcscert.certify.certificate.certify_segment`).
    padding : float
        Safety margin (m) of the checker and the certificate (0: collision-free).

    Returns
    -------
    og.SimpleSetup
        With ``ss.gcscert`` (:class:`SetupObjects`) holding the Python objects it uses.
    """
    if validator not in ("certificate", "discrete"):
        raise ValueError(f"validator must be 'certificate' or 'discrete', got {validator!r}")
    if resolution is not None and not (resolution > 0 and math.isfinite(resolution)):
        raise ValueError(f"resolution must be a positive length (rad or m), got {resolution!r}")
    space = ob.RealVectorStateSpace(scene.dim)
    bounds = ob.RealVectorBounds(scene.dim)
    lo, hi = scene.bounds
    for i in range(scene.dim):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    space.setup()
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()
    checker = CoalValidityChecker(si, scene, padding=padding)
    ss.setStateValidityChecker(checker)
    if resolution is not None:
        si.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
    mv = None
    if validator == "certificate":
        mv = CertificateMotionValidator(
            si, scene, mode=mode, phi_min=phi_min, L=L, lookahead=lookahead, padding=padding
        )
        si.setMotionValidator(mv)
    ss.gcscert = SetupObjects(scene, space, checker, mv, validator)
    return ss
