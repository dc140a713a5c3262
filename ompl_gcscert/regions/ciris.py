"""Regions certified by sums of squares: C-IRIS through Drake's ``CspaceFreePolytope``.

C-IRIS (Amice, Dai et al. 2022; Dai, Amice et al. 2024) proves a polytope of configuration space
collision-free: in the *tangent* coordinates s = tan((θ − θ*)/2) of revolute joints (s = θ − θ*
for prismatic ones) forward kinematics is rational, and a separating plane for every collision
pair, with sums-of-squares multipliers, certifies that no configuration of the polytope
``{s : C s ≤ d, s_lower ≤ s ≤ s_upper}`` collides. Drake implements it as
``pydrake.geometry.optimization.CspaceFreePolytope`` (SDPs, solved here by a solver Drake ships:
Clarabel by default; Mosek needs a licence).

This module builds the Drake testbed of any :class:`~ompl_gcscert.scene.Scene` whose geometry
C-IRIS supports (boxes, spheres, cylinders, capsules on revolute / prismatic joints) from the
scene's own pinocchio and coal models, with exactly the scene's collision pairs; grows one
certified region per seed (:func:`grow_certified_region`: a small polytope around the seed,
Drake's binary search on its scale, then its bilinear alternation); and turns the certified
s-polytope into what our planners take, a θ-space :class:`~ompl_gcscert.geometry.polytope.HPolytope`
*inside* the certified set (:func:`theta_polytope`; the image of a polytope under
θ = θ* + 2 atan(s) is not convex, so each face is replaced by a linear bound that holds over the
region's box). Regions of one library each use their own seed as θ*, where the tangent map is
least distorted.

Without pydrake everything here raises ``RuntimeError`` with :data:`DRAKE_MISSING`;
:func:`drake_available` says which.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..geometry.polytope import HPolytope
from .library import RegionLibrary

__all__ = [
    "DRAKE_MISSING",
    "CIrisParams",
    "CertifiedRegion",
    "DrakeTestbed",
    "certified_library",
    "drake_available",
    "grow_certified_region",
    "tangent_coordinates",
    "theta_polytope",
]

#: What to say when pydrake is missing.
DRAKE_MISSING = (
    "C-IRIS needs pydrake (Drake's CspaceFreePolytope): pip install 'ompl_gcscert[drake]'"
)

_SOLVERS = ("clarabel", "scs", "csdp", "mosek")


def drake_available() -> bool:
    """Whether pydrake with ``CspaceFreePolytope`` can be imported."""
    try:
        from pydrake.geometry.optimization import CspaceFreePolytope  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class CIrisParams:
    """Settings of one certified region (lengths in s units: tan of half-angles, or m).

    Attributes
    ----------
    solver : str
        Drake solver of the SOS programs: ``clarabel`` (default), ``scs``, ``csdp`` or ``mosek``.
    faces : int
        Faces of the starting polytope: in 2-D a regular polygon of this many faces; in d-D the
        2d faces ±e_i and, when more are asked for, ±(e_i ± e_j)/√2.
    initial_size : float
        Distance of the starting polytope's faces from the seed.
    scale_max : float
        Largest scale of the starting polytope the binary search tries.
    binary_iterations : int
        Iterations of Drake's binary search on the scale.
    bilinear_iterations : int
        Iterations of Drake's bilinear alternation at most (0: keep the binary search's
        polytope); 10 and ``convergence_tol`` are Drake's defaults.
    convergence_tol : float
        Relative volume change that ends the bilinear alternation.
    angle_margin : float
        Revolute joints are limited to |θ − θ*| ≤ π − ``angle_margin`` (rad), where tan stays
        finite and the programs well conditioned.
    """

    solver: str = "clarabel"
    faces: int = 8
    initial_size: float = 0.01
    scale_max: float = 300.0
    binary_iterations: int = 8
    bilinear_iterations: int = 10
    convergence_tol: float = 1e-3
    angle_margin: float = 0.25

    def __post_init__(self) -> None:
        if self.solver not in _SOLVERS:
            raise ValueError(f"solver must be one of {_SOLVERS}, got {self.solver!r}")
        if self.faces < 2 or self.initial_size <= 0 or self.scale_max <= 1:
            raise ValueError("faces >= 2, initial_size > 0 and scale_max > 1 are required")
        if self.binary_iterations < 1 or self.bilinear_iterations < 0:
            raise ValueError("binary_iterations >= 1 and bilinear_iterations >= 0 are required")
        if not 0 < self.angle_margin < math.pi / 2:
            raise ValueError("angle_margin must lie in (0, π/2) rad")


@dataclass
class CertifiedRegion:
    """One region C-IRIS certified around ``seed`` (rad / m; s-space arrays in s units).

    ``C s ≤ d`` with ``s_lower ≤ s ≤ s_upper`` is the certified set in the tangent coordinates
    about ``seed`` (:func:`tangent_coordinates`); ``polytope`` is the θ-space polytope inside it
    (``None`` when certification failed, with ``status`` saying why).
    """

    seed: np.ndarray
    C: np.ndarray
    d: np.ndarray
    s_lower: np.ndarray
    s_upper: np.ndarray
    polytope: HPolytope | None
    status: str
    time: float
    binary_time: float = 0.0
    bilinear_time: float = 0.0
    bilinear_iterations: int = 0
    programs: int = 0
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def certified(self) -> bool:
        """Whether C-IRIS certified a region (and a θ-polytope came out of it)."""
        return self.polytope is not None

    def contains(self, X: np.ndarray, revolute: np.ndarray) -> np.ndarray:
        """Which rows of ``X`` (n, d) lie in the certified set (exact, in tangent coordinates)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        T = X - self.seed
        inside = np.all(np.abs(np.where(revolute, T, 0.0)) < math.pi, axis=1)
        S = tangent_coordinates(X, self.seed, revolute)
        inside &= np.all((S >= self.s_lower - 1e-12) & (S <= self.s_upper + 1e-12), axis=1)
        return inside & np.all(S @ self.C.T <= self.d + 1e-12, axis=1)

    def record(self) -> dict[str, Any]:
        """A JSON-ready summary (times s, arrays as lists)."""
        return {
            "seed": self.seed.tolist(),
            "status": self.status,
            "time": self.time,
            "binary_time": self.binary_time,
            "bilinear_time": self.bilinear_time,
            "bilinear_iterations": self.bilinear_iterations,
            "programs": self.programs,
            "faces": int(self.C.shape[0]),
            "C": self.C.tolist(),
            "d": self.d.tolist(),
            "s_lower": self.s_lower.tolist(),
            "s_upper": self.s_upper.tolist(),
            **self.meta,
        }


def tangent_coordinates(X: np.ndarray, seed: np.ndarray, revolute: np.ndarray) -> np.ndarray:
    """s = tan((θ − θ*)/2) for revolute joints and θ − θ* for prismatic ones (rows of ``X``)."""
    T = np.atleast_2d(np.asarray(X, dtype=float)) - seed
    return np.where(revolute, np.tan(0.5 * T), T)


# ----------------------------------------------------------------------------------------------
# the Drake testbed


def _fmt(v: Sequence[float]) -> str:
    return " ".join(repr(float(x)) for x in v)


def _origin(M: Any) -> str:
    import pinocchio as pin

    return f'<origin xyz="{_fmt(M.translation)}" rpy="{_fmt(pin.rpy.matrixToRpy(M.rotation))}"/>'


def _geometry_xml(g: Any, name: str) -> str:
    import coal

    if isinstance(g, coal.Box):
        return f'<box size="{_fmt(2 * np.asarray(g.halfSide))}"/>'
    if isinstance(g, coal.Sphere):
        return f'<sphere radius="{float(g.radius)!r}"/>'
    if isinstance(g, coal.Cylinder):
        return f'<cylinder radius="{float(g.radius)!r}" length="{2 * float(g.halfLength)!r}"/>'
    if isinstance(g, coal.Capsule):
        return f'<capsule radius="{float(g.radius)!r}" length="{2 * float(g.halfLength)!r}"/>'
    raise ValueError(
        f"C-IRIS testbed: geometry {name!r} ({type(g).__name__}) is not a box, sphere, cylinder or capsule"
    )


_JOINTS = {
    f"JointModel{kind}{axis}": (urdf, vec)
    for kind, urdf in (("R", "revolute"), ("P", "prismatic"))
    for axis, vec in (("X", "1 0 0"), ("Y", "0 1 0"), ("Z", "0 0 1"))
}


def _joint_kind(joint: Any) -> tuple[str, str]:
    """(URDF type, axis) of a pinocchio joint about or along a coordinate axis."""
    name = joint.shortname()  # JointModelRZ, JointModelPX, ...
    if name not in _JOINTS:
        raise ValueError(
            f"C-IRIS testbed: joint type {name} is not a revolute or prismatic joint about an axis"
        )
    return _JOINTS[name]


class DrakeTestbed:
    """The scene as a Drake ``MultibodyPlant`` + ``SceneGraph``, one per tangent-space centre.

    The plant is written as URDF from the scene's pinocchio model (joint placements, axes) and
    coal geometry (every robot, attached and obstacle shape), with each collision geometry named
    ``g<id>`` after its index in the scene. Drake's collision pairs that the scene does not check
    (adjacent links, SRDF-disabled pairs) are ignored, and every pair the scene checks must be one
    of Drake's: C-IRIS then certifies exactly what the scene's oracle judges.
    """

    def __init__(self, scene: Any, params: CIrisParams | None = None) -> None:
        if not drake_available():
            raise RuntimeError(DRAKE_MISSING)
        self.scene = scene
        self.params = params or CIrisParams()
        model, gm = scene.model, scene.geom_model
        self.kinds = [_joint_kind(model.joints[j]) for j in range(1, model.njoints)]
        self.revolute = np.array([k == "revolute" for k, _ in self.kinds])
        self._wanted = {frozenset((int(a), int(b))) for a, b in scene.pairs}
        self._links, self._obstacles = [], []
        for j in range(1, model.njoints):
            cols = [
                f'<collision name="g{gid}">{_origin(go.placement)}<geometry>{_geometry_xml(go.geometry, go.name)}'
                "</geometry></collision>"
                for gid, go in enumerate(gm.geometryObjects)
                if int(go.parentJoint) == j
            ]
            self._links.append("".join(cols))
        for gid, go in enumerate(gm.geometryObjects):
            if int(go.parentJoint) == 0:
                self._obstacles.append(
                    f'<link name="static{gid}"><collision name="g{gid}"><geometry>{_geometry_xml(go.geometry, go.name)}'
                    f'</geometry></collision></link><joint name="static{gid}_weld" type="fixed"><parent link="world"/>'
                    f'<child link="static{gid}"/>{_origin(go.placement)}</joint>'
                )

    def limits(self, seed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint limits (rad / m) of the plant centred on ``seed``: the scene's, with revolute joints
        kept within π − ``angle_margin`` of the seed (tan((θ − θ*)/2) stays finite)."""
        lo, hi = self.scene.bounds
        reach = math.pi - self.params.angle_margin
        lo = np.where(self.revolute, np.maximum(lo, seed - reach), lo)
        hi = np.where(self.revolute, np.minimum(hi, seed + reach), hi)
        return lo, hi

    def urdf(self, seed: np.ndarray) -> str:
        """The URDF of the plant centred on ``seed``."""
        model = self.scene.model
        lo, hi = self.limits(seed)
        parts = ['<robot name="testbed">', '<link name="world"/>']
        for j in range(1, model.njoints):
            kind, axis = self.kinds[j - 1]
            iq = model.joints[j].idx_q
            parent = "world" if model.parents[j] == 0 else f"j{model.parents[j]}"
            parts.append(
                f'<link name="j{j}"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" '
                f'iyz="0"/></inertial>{self._links[j - 1]}</link>'
            )
            parts.append(
                f'<joint name="{model.names[j]}" type="{kind}"><parent link="{parent}"/><child link="j{j}"/>'
                f'{_origin(model.jointPlacements[j])}<axis xyz="{axis}"/>'
                f'<limit lower="{float(lo[iq])!r}" upper="{float(hi[iq])!r}" effort="1" velocity="1"/></joint>'
            )
        parts += self._obstacles
        parts.append("</robot>")
        return "\n".join(parts)

    def free_polytope(self, seed: np.ndarray) -> tuple[Any, Any, set]:
        """``(CspaceFreePolytope about seed, keep-alive objects, ignored geometry pairs)``."""
        from pydrake.geometry.optimization import CspaceFreePolytope, SeparatingPlaneOrder
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
        from pydrake.systems.framework import DiagramBuilder

        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        Parser(plant).AddModelsFromString(self.urdf(seed), "urdf")
        plant.Finalize()
        diagram = builder.Build()
        cfp = CspaceFreePolytope(
            plant, scene_graph, SeparatingPlaneOrder.kAffine, np.asarray(seed, dtype=float)
        )
        inspector = scene_graph.model_inspector()

        def gid(g: Any) -> int:
            return int(inspector.GetName(g).rsplit("g", 1)[-1])

        pairs = list(cfp.map_geometries_to_separating_planes())
        have = {frozenset((gid(a), gid(b))) for a, b in pairs}
        missing = self._wanted - have
        if missing:
            names = [self.scene.geometries[i].name for i in sorted(next(iter(missing)))]
            raise ValueError(
                f"C-IRIS testbed: Drake does not check the scene's pair {names} ({len(missing)} missing)"
            )
        ignored = {
            pair for pair in pairs if frozenset((gid(pair[0]), gid(pair[1]))) not in self._wanted
        }
        return cfp, (diagram, plant, scene_graph), ignored


# ----------------------------------------------------------------------------------------------
# growing and converting regions


def _directions(dim: int, faces: int) -> np.ndarray:
    """Unit face normals of the starting polytope."""
    if dim == 2:
        ang = np.linspace(0.0, 2 * math.pi, faces, endpoint=False)
        return np.column_stack([np.cos(ang), np.sin(ang)])
    eye = np.eye(dim)
    rows = [eye[i] * s for i in range(dim) for s in (1, -1)]
    for i in range(dim):
        for j in range(i + 1, dim):
            for a in (1, -1):
                for b in (1, -1):
                    if len(rows) < faces:
                        rows.append((a * eye[i] + b * eye[j]) / math.sqrt(2))
    return np.array(rows)


def _solver_id(name: str) -> Any:
    from pydrake.solvers import ClarabelSolver, CsdpSolver, MosekSolver, ScsSolver

    return {"clarabel": ClarabelSolver, "scs": ScsSolver, "csdp": CsdpSolver, "mosek": MosekSolver}[
        name
    ].id()


def _gap(c: float, alpha: float, lo: float, hi: float) -> float:
    """max over t in [lo, hi] of c tan(t/2) − α t (rad; exact up to rounding).

    The maximum sits at an end or where the derivative vanishes, c/2 sec²(t/2) = α.
    """
    cand = [lo, hi]
    if c != 0.0 and 2 * alpha / c >= 1.0:
        t = 2 * math.acos(math.sqrt(c / (2 * alpha)))
        cand += [x for x in (t, -t) if lo < x < hi]
    return max(c * math.tan(x / 2) - alpha * x for x in cand)


def _face(
    c: np.ndarray, d: float, lo: np.ndarray, hi: np.ndarray, revolute: np.ndarray
) -> tuple[np.ndarray, float]:
    """A linear face ``α·t ≤ r`` inside ``{t in [lo, hi] : Σ_j c_j s_j(t_j) ≤ d}``.

    Every α is valid with r = d − Σ_j max_t (c_j tan(t_j/2) − α_j t_j) (prismatic coordinates are
    linear: α_j = c_j exactly); α starts at the chord slopes and is moved to put the face as far
    from the seed (t = 0) as it can go, r/‖α‖, by a small Nelder–Mead search.
    """
    from scipy.optimize import minimize

    rev = [j for j in range(len(c)) if revolute[j] and c[j] != 0.0]
    alpha = np.where(revolute, 0.0, c).astype(float)
    base = d
    if not rev:
        return alpha, base

    def r_of(a: np.ndarray) -> float:
        return base - sum(
            _gap(float(c[j]), float(a[k]), float(lo[j]), float(hi[j])) for k, j in enumerate(rev)
        )

    def neg_margin(a: np.ndarray) -> float:
        full = alpha.copy()
        full[rev] = a
        n = np.linalg.norm(full)
        return -r_of(a) / n if n > 1e-12 else 1e30

    chord = np.array(
        [
            c[j] * (math.tan(hi[j] / 2) - math.tan(lo[j] / 2)) / (hi[j] - lo[j])
            if hi[j] > lo[j]
            else c[j] / 2
            for j in rev
        ]
    )
    best = minimize(
        neg_margin,
        chord,
        method="Nelder-Mead",
        options={"xatol": 1e-7, "fatol": 1e-9, "maxiter": 400},
    )
    a = best.x if best.fun < neg_margin(chord) else chord
    alpha[rev] = a
    return alpha, r_of(a) - 1e-12 * (1 + abs(base))


def _box_of_set(C, d, s_lower, s_upper, revolute) -> tuple[np.ndarray, np.ndarray]:
    """θ − θ* box of the certified set: the s-box of ``C s ≤ d`` within the s-bounds, mapped."""
    n = len(revolute)
    P = HPolytope(np.vstack([C, np.eye(n), -np.eye(n)]), np.concatenate([d, s_upper, -s_lower]))
    slo, shi = P.bounding_box()
    return np.where(revolute, 2 * np.arctan(slo), slo), np.where(revolute, 2 * np.arctan(shi), shi)


def _separable_polytope(
    C, d, tlo, thi, revolute, shrink: float, tries: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(A, b)`` in t = θ − θ*: each face of the set replaced by a linear face implying it on the box."""
    n = len(revolute)
    for _ in range(tries):
        faces = [_face(C[i], float(d[i]), tlo, thi, revolute) for i in range(C.shape[0])]
        A = np.vstack([np.array([a for a, _ in faces]), np.eye(n), -np.eye(n)])
        b = np.concatenate([np.array([r for _, r in faces]), thi, -tlo])
        if np.all(b[: C.shape[0]] > 1e-9) and np.all(thi > 0) and np.all(tlo < 0):
            return A, b
        tlo, thi = tlo * shrink, thi * shrink
    return None


def _inside_set(T: np.ndarray, C, d, tlo, thi, revolute) -> np.ndarray:
    """Which rows of T (t = θ − θ*) lie in the certified set and its box."""
    S = np.where(revolute, np.tan(0.5 * T), T)
    return np.all(S @ C.T <= d, axis=1) & np.all((T >= tlo) & (T <= thi), axis=1)


def _hull_candidate(C, d, tlo, thi, revolute, rays: int) -> tuple[np.ndarray, np.ndarray] | None:
    """``(A, b)`` of the convex hull of boundary points of the set along ``rays`` rays from t = 0."""
    from scipy.spatial import ConvexHull, QhullError

    n = len(revolute)
    if n == 2:
        ang = np.linspace(0.0, 2 * math.pi, rays, endpoint=False)
        U = np.column_stack([np.cos(ang), np.sin(ang)])
    else:  # a Fibonacci-like spread of directions: deterministic
        U = np.random.default_rng(0).normal(size=(rays * n, n))
        U /= np.linalg.norm(U, axis=1, keepdims=True)
    reach = float(np.linalg.norm(np.maximum(np.abs(tlo), np.abs(thi)))) + 1e-9
    steps = np.linspace(0.0, reach, 200)[1:]
    P = []
    for u in U:
        ok = _inside_set(steps[:, None] * u, C, d, tlo, thi, revolute)
        k = int(np.argmin(ok)) if not ok.all() else len(steps)  # first step outside
        a = steps[k - 1] if k > 0 else 0.0
        b = steps[k] if k < len(steps) else reach
        for _ in range(30):  # bisection between the last inside and the first outside step
            m = 0.5 * (a + b)
            if _inside_set((m * u)[None], C, d, tlo, thi, revolute)[0]:
                a = m
            else:
                b = m
        P.append(a * u)
    try:
        hull = ConvexHull(np.array(P))
    except QhullError:
        return None
    A, b = hull.equations[:, :-1], -hull.equations[:, -1]
    return np.vstack([A, np.eye(n), -np.eye(n)]), np.concatenate([b, thi, -tlo])


def _verified(A, b, C, d, tlo, thi, revolute, cells: int) -> bool:
    """Whether ``{t : A t ≤ b}`` lies in the certified set, proven cell by cell.

    The box is cut into ``cells`` intervals per coordinate; on a cell every face's function
    Σ_j C_ij s_j(t_j) is bounded above by a linear one (chord slopes, exact gaps, :func:`_gap`),
    whose maximum over the polytope within the cell is a linear program. A cell where even the
    cell's box keeps the bound below d_i needs no program.
    """
    from scipy.optimize import linprog

    n = len(revolute)
    edges = [np.linspace(tlo[j], thi[j], cells + 1) for j in range(n)]
    for idx in np.ndindex(*([cells] * n)):
        lo = np.array([edges[j][idx[j]] for j in range(n)])
        hi = np.array([edges[j][idx[j] + 1] for j in range(n)])
        Ab = np.vstack([A, np.eye(n), -np.eye(n)])
        bb = np.concatenate([b, hi, -lo])
        for i in range(C.shape[0]):
            alpha = np.zeros(n)
            beta = 0.0
            for j in range(n):
                c = float(C[i, j])
                if not revolute[j] or c == 0.0:
                    alpha[j] = c
                    continue
                alpha[j] = c * (math.tan(hi[j] / 2) - math.tan(lo[j] / 2)) / (hi[j] - lo[j])
                beta += _gap(c, alpha[j], float(lo[j]), float(hi[j]))
            box_max = float(np.sum(np.maximum(alpha * lo, alpha * hi))) + beta
            if box_max <= d[i] - 1e-9:
                continue
            res = linprog(-alpha, A_ub=Ab, b_ub=bb, bounds=[(None, None)] * n, method="highs")
            if res.status == 2:  # the polytope misses this cell
                break
            if res.status != 0 or -res.fun + beta > d[i] - 1e-9:
                return False
    return True


def theta_polytope(
    C: np.ndarray,
    d: np.ndarray,
    s_lower: np.ndarray,
    s_upper: np.ndarray,
    seed: np.ndarray,
    revolute: np.ndarray,
    *,
    shrink: float = 0.85,
    tries: int = 12,
    rays: int = 48,
    cells: int = 12,
    method: str = "auto",
) -> HPolytope | None:
    """A θ-space polytope inside the certified set ``{θ : C s(θ) ≤ d, s_lower ≤ s(θ) ≤ s_upper}``.

    The image of a polytope under θ = θ* + 2 atan(s) is not convex, so the polytope is built
    inside it and proven to stay there, two ways:

    1. (up to 3 joints) the convex hull of the set's boundary points along ``rays`` rays from
       the seed (``rays`` × d random directions above 2-D), proven inside cell by cell
       (:func:`_verified`) and shrunk about the seed by 3 % until it is;
    2. otherwise, over the θ-box B of the set (the s-box of ``C s ≤ d`` within the s-bounds,
       mapped), each face Σ_j C_ij tan(t_j/2) ≤ d_i (t = θ − θ*) replaced by a linear face
       α·t ≤ r that implies it on B (:func:`_face`); if the seed is not strictly inside, B
       shrinks about the seed by ``shrink`` up to ``tries`` times.

    ``method`` picks one: ``"hull"``, ``"faces"`` or ``"auto"`` (the hull up to 3 joints, the
    faces where it fails or above). Returns ``None`` when none holds the seed strictly inside.
    """
    if method not in ("auto", "hull", "faces"):
        raise ValueError(f"method must be 'auto', 'hull' or 'faces', got {method!r}")
    d = np.asarray(d, dtype=float).reshape(-1)
    tlo, thi = _box_of_set(C, d, s_lower, s_upper, revolute)
    found = None
    if method == "hull" or (method == "auto" and len(seed) <= 3):
        cand = _hull_candidate(C, d, tlo, thi, revolute, rays)
        if cand is not None:
            A, b = cand
            for _ in range(60):
                if _verified(
                    A, b, C, d, tlo, thi, revolute, cells if len(seed) < 3 else max(4, cells // 2)
                ):
                    found = (A, b)
                    break
                b = np.concatenate(
                    [0.97 * b[: -2 * len(seed)], b[-2 * len(seed) :]]
                )  # shrink about t = 0
    if found is None and method != "hull":
        found = _separable_polytope(C, d, tlo, thi, revolute, shrink, tries)
    if found is None:
        return None
    A, b = found
    Q = HPolytope(A, b + A @ seed)  # t = θ − θ*
    if Q.is_empty() or Q.chebyshev()[1] <= 1e-9 or not Q.contains(seed):
        return None
    return Q.reduce()


def grow_certified_region(
    testbed: DrakeTestbed, seed: np.ndarray, params: CIrisParams | None = None
) -> CertifiedRegion:
    """One C-IRIS region about ``seed`` (rad / m): a starting polytope of ``params.faces`` faces at
    ``initial_size`` from the seed (shrunk tenfold up to three times until certified), Drake's
    ``BinarySearch`` on its scale, then ``SearchWithBilinearAlternation`` (the seed kept inside)."""
    from pydrake.geometry.optimization import CspaceFreePolytope

    params = params or testbed.params
    seed = testbed.scene.check_configuration(seed)
    t0 = time.perf_counter()
    cfp, keep, ignored = testbed.free_polytope(seed)
    lo, hi = testbed.limits(seed)
    s_lower = tangent_coordinates(lo, seed, testbed.revolute)[0]
    s_upper = tangent_coordinates(hi, seed, testbed.revolute)[0]
    dim = len(seed)
    C = _directions(dim, params.faces)
    solver = _solver_id(params.solver)
    lag = CspaceFreePolytope.FindSeparationCertificateGivenPolytopeOptions()
    lag.solver_id = solver
    lag.parallelism = False
    programs = 0
    size = params.initial_size
    ok = False
    for _ in range(4):
        d = np.full(C.shape[0], size)
        ok, _certs = cfp.FindSeparationCertificateGivenPolytope(C, d, ignored, lag)
        programs += 1
        if ok:
            break
        size /= 10
    if not ok:
        return CertifiedRegion(
            seed,
            C,
            np.full(C.shape[0], size),
            s_lower,
            s_upper,
            None,
            "no certificate at the seed",
            time.perf_counter() - t0,
            programs=programs,
        )
    bs = CspaceFreePolytope.BinarySearchOptions()
    bs.scale_min, bs.scale_max, bs.max_iter = 1.0, params.scale_max, params.binary_iterations
    bs.find_lagrangian_options.solver_id = solver
    bs.find_lagrangian_options.parallelism = False
    t1 = time.perf_counter()
    res = cfp.BinarySearch(ignored, C, d, np.zeros(dim), bs)
    binary_time = time.perf_counter() - t1
    programs += params.binary_iterations
    if res is not None:
        C, d = np.asarray(res.C()), np.asarray(res.d()).reshape(-1)
    bilinear_time, iterations = 0.0, 0
    if params.bilinear_iterations:
        ba = CspaceFreePolytope.BilinearAlternationOptions()
        ba.max_iter, ba.convergence_tol = params.bilinear_iterations, params.convergence_tol
        ba.find_lagrangian_options.solver_id = solver
        ba.find_lagrangian_options.parallelism = False
        ba.find_polytope_options.solver_id = solver
        ba.find_polytope_options.s_inner_pts = np.zeros((dim, 1))  # the seed stays inside
        t2 = time.perf_counter()
        results = cfp.SearchWithBilinearAlternation(ignored, C, d, ba)
        bilinear_time = time.perf_counter() - t2
        iterations = len(results)
        programs += 2 * iterations
        if results:
            C, d = np.asarray(results[-1].C()), np.asarray(results[-1].d()).reshape(-1)
    del keep  # the plant and scene graph must outlive the programs
    Q = theta_polytope(C, d, s_lower, s_upper, seed, testbed.revolute)
    status = (
        "certified" if Q is not None else "certified, but no θ-polytope inside it holds the seed"
    )
    return CertifiedRegion(
        seed,
        C,
        d,
        s_lower,
        s_upper,
        Q,
        status,
        time.perf_counter() - t0,
        binary_time,
        bilinear_time,
        iterations,
        programs,
    )


def certified_library(
    scene: Any,
    seeds: Mapping[str, np.ndarray] | Sequence[np.ndarray],
    params: CIrisParams | None = None,
    *,
    progress: Any = None,
) -> tuple[RegionLibrary | None, list[CertifiedRegion]]:
    """C-IRIS regions for ``seeds`` (grown one after another in this process) and the
    :class:`RegionLibrary` of their θ-polytopes (``None`` if none certified).

    ``progress(done, total)`` is called after each region. The library's region metadata names
    each region's seed and records its certification facts; its header records the settings.
    """
    params = params or CIrisParams()
    testbed = DrakeTestbed(scene, params)
    items = (
        list(seeds.items())
        if isinstance(seeds, Mapping)
        else [(f"seed{i}", q) for i, q in enumerate(seeds)]
    )
    grown = []
    for n, (name, q) in enumerate(items):
        r = grow_certified_region(testbed, np.asarray(q, dtype=float), params)
        r.meta["name"] = name
        grown.append(r)
        if progress is not None:
            progress(n + 1, len(items))
    ok = [r for r in grown if r.certified]
    if not ok:
        return None, grown
    meta = {
        "scene": scene.name,
        "scene_hash": scene.geometry_hash,
        "scene_source": scene.reference,
        "generator": "c_iris",
        "generator_params": asdict(params),
    }
    region_meta = [
        {"name": r.meta["name"], "seed": r.seed.tolist(), "status": r.status, "time": r.time}
        for r in ok
    ]
    return RegionLibrary(
        [r.polytope for r in ok], meta=meta, region_meta=region_meta, executor=None
    ), grown
