"""Planar models of the figures: polygons of 2-D polytopes, the demo library, the modeled optimum,
a residual wedge and its grid estimate, and the planner's roadmap in the plane.

Nothing here draws. Geometry in configuration units (m on ``floorplan2d``); costs are path
lengths.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..geometry.polytope import HPolytope
from ..regions.library import RegionLibrary

__all__ = [
    "DEMO_BOXES",
    "WEDGE_DEPTHS",
    "demo_library",
    "modeled_optimum",
    "point_at_arc",
    "polygon_vertices",
    "require_planar",
    "residual_grid",
    "residual_library",
    "roadmap_segments",
    "robot_radius",
    "round_roadmap",
    "scene_box",
    "seed_points",
    "zoom_window",
]


# ----------------------------------------------------------------------------------------------
# the plane


def scene_box(scene: Any) -> tuple[np.ndarray, np.ndarray]:
    """The scene's joint bounds ``(lo, hi)`` as float arrays (m on ``floorplan2d``)."""
    lo, hi = scene.bounds
    return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)


def require_planar(scene: Any, library: RegionLibrary | None = None) -> None:
    """Raise ``ValueError`` unless ``scene`` (and ``library``, if given) are 2-D."""
    if scene.dim != 2:
        raise ValueError(
            f"2-D figures need a planar scene; {scene.name!r} has dimension {scene.dim}"
        )
    if library is not None and library.dim != 2:
        raise ValueError(f"2-D figures need a 2-D library, got dimension {library.dim}")


def robot_radius(scene: Any) -> float:
    """Planar extent of the translating robot (disc radius on floorplan2d), m."""
    r = 0.0
    for g in scene.geometries:
        if g.kind != "obstacle":
            r = max(r, float(np.max(np.linalg.norm(g.points[:, :2], axis=1))) + g.pad)
    return r


def seed_points(library: RegionLibrary) -> np.ndarray:
    """The seeds recorded in ``region_meta`` (regions without one are skipped), ``(k, dim)``."""
    pts = [
        np.asarray(m["seed"], dtype=float) for m in library.region_meta if m.get("seed") is not None
    ]
    return np.array(pts).reshape(-1, library.dim)


def point_at_arc(W: np.ndarray, s: float) -> np.ndarray:
    """The point at arc length ``s`` along the polyline ``W`` (clamped to its ends)."""
    seg = np.linalg.norm(np.diff(W, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    i = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(W) - 2))
    t = (s - cum[i]) / seg[i] if seg[i] > 0 else 0.0
    return W[i] + np.clip(t, 0, 1) * (W[i + 1] - W[i])


def zoom_window(points: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """A square ``(lo, hi)`` around ``points`` (k, 2): centred on their bounding box, half-side
    0.6 × its larger extent and at least 0.5 m. ``None`` for no points."""
    if len(points) == 0:
        return None
    c = 0.5 * (points.min(axis=0) + points.max(axis=0))
    half = max(0.5, 0.6 * float(np.max(points.max(axis=0) - points.min(axis=0))))
    return c - half, c + half


# ----------------------------------------------------------------------------------------------
# polygons of 2-D polytopes


def polygon_vertices(
    P: HPolytope, *, box: tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """Vertices of a 2-D polytope in counter-clockwise order, shape ``(n, 2)``.

    A full-dimensional polygon is cut out of a bounding square by every half-plane (exact up to
    rounding, robust for thin sets); a shared face (a segment) gives its two end points, a point
    one row, the empty set ``(0, 2)``. ``box`` bounds unbounded sets (default ±1e3).
    """
    if P.dim != 2:
        raise ValueError(f"polygon_vertices needs a 2-D polytope, got dimension {P.dim}")
    if P.is_empty():
        return np.zeros((0, 2))
    hull = P.affine_hull()
    if hull.dim <= 0:
        return np.asarray(hull.point, dtype=float).reshape(1, 2)
    if hull.dim == 1:
        c = np.asarray(P.relative_chebyshev()[0], dtype=float)
        u = np.asarray(hull.basis[:, 0], dtype=float)
        Au, slack = P.A @ u, P.b - P.A @ c
        move = np.abs(Au) > 1e-12
        with np.errstate(divide="ignore"):
            t = slack[move] / Au[move]
        t_hi = float(np.min(t[Au[move] > 0], initial=1e3))
        t_lo = float(np.max(t[Au[move] < 0], initial=-1e3))
        return np.array([c + t_lo * u, c + t_hi * u])
    lo, hi = box if box is not None else (np.full(2, -1e3), np.full(2, 1e3))
    poly = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]], dtype=float)
    for a, b in zip(P.A, P.b):
        poly = _clip(poly, a, b)
        if len(poly) == 0:
            return np.zeros((0, 2))
    return poly


def _clip(poly: np.ndarray, a: np.ndarray, b: float) -> np.ndarray:
    """Sutherland–Hodgman: the part of a convex polygon with ``a·x <= b``."""
    out = []
    n = len(poly)
    s = poly @ a - b
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        sp, sq = s[i], s[(i + 1) % n]
        if sp <= 0:
            out.append(p)
        if (sp < 0 < sq) or (sq < 0 < sp):
            out.append(p + (q - p) * (sp / (sp - sq)))
    return np.array(out).reshape(-1, 2)


# ----------------------------------------------------------------------------------------------
# libraries of the figures: the demo boxes, the modeled optimum, a residual wedge


#: Hand-made free boxes of floorplan2d (lo, hi), 5 cm inside the disc's C-obstacles, with two
#: shared faces (x = 2.5 in the south-west room, x = 7.5 in the north-east room) beside the
#: volume overlaps at doors and around the pillar and table.
DEMO_BOXES: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = (
    ((0.25, 0.25), (2.5, 4.65)),  # 0 south-west room, west half
    ((2.5, 0.25), (4.65, 4.65)),  # 1 south-west room, east half (face with 0)
    ((4.0, 2.25), (6.0, 2.85)),  # 2 south door through x = 5
    ((5.35, 0.25), (6.75, 4.65)),  # 3 south-east room, west of the pillar
    ((5.35, 0.25), (9.75, 1.75)),  # 4 south of the pillar
    ((8.25, 0.25), (9.75, 4.65)),  # 5 east of the pillar
    ((5.35, 3.25), (9.75, 4.65)),  # 6 north of the pillar
    ((3.45, 4.0), (4.65, 6.0)),  # 7 west door through y = 5
    ((5.35, 4.0), (7.15, 6.0)),  # 8 east door through y = 5
    ((0.25, 5.35), (4.65, 6.85)),  # 9 north-west room, south of the table
    ((0.25, 5.35), (1.45, 9.75)),  # 10 west of the table
    ((0.25, 8.15), (4.65, 9.75)),  # 11 north of the table
    ((3.55, 5.35), (4.65, 9.75)),  # 12 east of the table
    ((4.0, 6.95), (6.0, 8.15)),  # 13 north door through x = 5
    ((5.35, 5.35), (7.5, 9.75)),  # 14 north-east room, west half
    ((7.5, 5.35), (9.75, 9.75)),  # 15 north-east room, east half (face with 14)
)


def demo_library(scene: Any) -> RegionLibrary:
    """A small exact library of ``floorplan2d``: :data:`DEMO_BOXES` (no residual, no seeds).

    Used by the figure command when the scene ships no library; any library works for the
    figures.
    """
    require_planar(scene)
    regions = [HPolytope.from_box(lo, hi) for lo, hi in DEMO_BOXES]
    meta = {"generator": "hand-made free boxes (ompl_gcscert.viz.planar.DEMO_BOXES)"}
    return RegionLibrary.from_arrays(
        [P.A for P in regions], [P.b for P in regions], scene=scene, meta=meta, executor=None
    )


def modeled_optimum(
    library: RegionLibrary, qs: Any, qg: Any, *, exact: bool = False, timeout: float = 60.0
) -> tuple[np.ndarray | None, float, tuple[int, ...]]:
    """The reference answer on ``library``: the GCS* optimum, which trusts every region.

    :func:`~ompl_gcscert.planners.gcs_star.gcs_star` with its default sampled domination (the
    paper's reference planner), or with ``exact`` plain A* over simple region paths (the modeled
    optimum m(U) itself; slower on dense graphs). Returns ``(waypoints, cost, region_sequence)``,
    or ``(None, inf, ())`` when GCS* finds no path within ``timeout`` seconds.
    """
    from ..planners.gcs_star import GCSStarParams, gcs_star

    params = GCSStarParams(timeout=timeout, domination="none" if exact else "reaches_cheaper")
    res = gcs_star(library, qs, qg, params)
    if not res.solved:
        return None, math.inf, ()
    return (
        np.asarray(res.waypoints, dtype=float),
        float(res.cost),
        tuple(int(r) for r in res.region_sequence),
    )


def _collision_strip(
    scene: Any, p0: np.ndarray, p1: np.ndarray, normal: np.ndarray, depth: float, n: int = 12
) -> np.ndarray:
    """Collision mask of points in the strip of width ``depth`` outside segment p0–p1."""
    s = np.linspace(0.0, 1.0, n)
    h = np.linspace(depth / n, depth, n)
    S, H = np.meshgrid(s, h)
    Q = p0 + S.reshape(-1, 1) * (p1 - p0) + H.reshape(-1, 1) * normal
    lo, hi = scene_box(scene)
    inside = np.all((Q >= lo) & (Q <= hi), axis=1)
    bad = np.zeros(len(Q), dtype=bool)
    bad[inside] = ~scene.is_valid_batch(Q[inside], check=False)
    return bad.reshape(S.shape)


def _tilted(
    P: HPolytope, row: int, pivot: np.ndarray, far: np.ndarray, press: np.ndarray, depth: float
) -> HPolytope:
    """``P`` with facet ``row`` turned outward about its end ``pivot``.

    The turned facet clears the old one by ``depth`` at the projection of ``press`` (so its other
    end ``far`` moves out by ``depth · |far − pivot| / |press − pivot|``).
    """
    a = P.A[row]
    along = far - pivot
    reach = float(np.dot(press - pivot, along) / max(np.dot(along, along), 1e-300))
    tip = far + a * depth / max(reach, 1e-6)
    t = tip - pivot
    n = np.array([t[1], -t[0]])
    if n @ a < 0:
        n = -n
    n /= np.linalg.norm(n)
    A = P.A.copy()
    b = P.b.copy()
    A[row], b[row] = n, float(n @ pivot)
    return HPolytope(A, b)


def _facet_ends(
    P: HPolytope, k: int, box: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray] | None:
    V = polygon_vertices(P, box=box)
    on = np.abs(V @ P.A[k] - P.b[k]) < 1e-7
    if on.sum() < 2:
        return None
    E = V[on]
    j = int(np.argmax(np.linalg.norm(E - E[0], axis=1)))
    return E[0], E[j]


def _densify(W: np.ndarray, step: float) -> np.ndarray:
    pts = [W[0]]
    for a, b in itertools.pairwise(W):
        n = max(1, math.ceil(np.linalg.norm(b - a) / step))
        pts.extend(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.array(pts)


def _distance_to_segment(X: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    d = p1 - p0
    t = np.clip((X - p0) @ d / max(float(d @ d), 1e-300), 0.0, 1.0)
    return np.linalg.norm(X - (p0 + t[:, None] * d), axis=1)


#: Wedge thicknesses (m) tried by :func:`residual_library`, thinnest first.
WEDGE_DEPTHS = (0.06, 0.1, 0.15, 0.2, 0.3)


def residual_library(
    scene: Any,
    library: RegionLibrary,
    qs: Any = None,
    qg: Any = None,
    *,
    depth: float | None = None,
    region: int | None = None,
    row: int | None = None,
) -> RegionLibrary:
    """A copy of a 2-D ``library`` with one region grown into an obstacle by a thin wedge.

    One facet of one region is turned outward about one of its ends, so that the region covers a
    wedge of colliding configurations: the residual an IRIS-ZO acceptance test tolerates.

    With a query ``(qs, qg)`` the wedge is placed where it captures the modeled optimum: every
    facet that backs onto an obstacle, of a region on the optimum's region sequence and passed
    within 0.5 m by the optimum, is turned about either end so that the wedge is ``depth`` thick
    (m) at the point of the path nearest to it (``depth=None`` tries :data:`WEDGE_DEPTHS`), and
    the corridor optimum of the sequence through the grown region is judged by
    :func:`~ompl_gcscert.certify.certificate.verify_path`; the thinnest wedge that makes it
    collide (the deepest penetration among equals) is kept. Without a query, or with
    ``region``/``row``, the longest facet backing onto an obstacle is turned by ``depth``
    (default 0.12 m) at its far end. ``region_meta[i]["residual"]`` and
    ``meta["residual_region"]`` mark the grown region.

    Raises ``ValueError`` when no facet backs onto an obstacle or no wedge captures the optimum.
    """
    from ..certify.certificate import verify_path
    from ..geometry.convex import corridor_polish

    require_planar(scene, library)
    lo, hi = scene_box(scene)
    box = (lo - 1.0, hi + 1.0)
    strip = 0.3 if depth is None else 2 * depth

    def backs_onto_obstacle(P: HPolytope, k: int, ends: tuple[np.ndarray, np.ndarray]) -> bool:
        return bool(_collision_strip(scene, ends[0], ends[1], P.A[k], strip).any())

    def build(i: int, grown: HPolytope, info: dict[str, Any]) -> RegionLibrary:
        regions = list(library.regions)
        regions[i] = grown
        meta = [dict(m) for m in library.region_meta]
        meta[i]["residual"] = info
        return RegionLibrary.from_arrays(
            [P.A for P in regions],
            [P.b for P in regions],
            scene=scene,
            meta={**library.meta, "residual_region": i},
            region_meta=meta,
            executor=None,
        )

    if qs is None or qg is None or region is not None or row is not None:
        best = None
        for i, P in enumerate(library.regions):
            if region is not None and i != region:
                continue
            for k in range(len(P.b)):
                if row is not None and k != row:
                    continue
                ends = _facet_ends(P, k, box)
                if ends is None or not backs_onto_obstacle(P, k, ends):
                    continue
                length = float(np.linalg.norm(ends[1] - ends[0]))
                if best is None or length > best[0]:
                    best = (length, i, k, ends)
        if best is None:
            raise ValueError("no region facet backs onto an obstacle: cannot grow a residual wedge")
        _, i, k, (p0, p1) = best
        d = 0.12 if depth is None else float(depth)
        grown = _tilted(library.regions[i], k, p0, p1, p1, d)
        return build(i, grown, {"row": k, "pivot": p0.tolist(), "far": p1.tolist(), "depth": d})

    qs, qg = np.asarray(qs, dtype=float), np.asarray(qg, dtype=float)
    W0, _, seq0 = modeled_optimum(library, qs, qg)
    if W0 is None:
        raise ValueError("no region path joins the query's endpoints: no optimum to capture")
    dense = _densify(W0, 0.02)
    depths = WEDGE_DEPTHS if depth is None else (float(depth),)
    trials = []  # (depth, -penetration, region, row, pivot, far, press)
    for i in dict.fromkeys(seq0):
        P = library.regions[i]
        for k in range(len(P.b)):
            ends = _facet_ends(P, k, box)
            if ends is None:
                continue
            dist = _distance_to_segment(dense, *ends)
            if dist.min() > 0.5 or not backs_onto_obstacle(P, k, ends):
                continue
            press = dense[int(np.argmin(dist))]
            for pivot, far in (ends, ends[::-1]):
                for d in depths:
                    grown = _tilted(P, k, pivot, far, press, d)
                    res = corridor_polish(
                        [grown if r == i else library.regions[r] for r in seq0], qs, qg
                    )
                    if res.status != "optimal":
                        continue
                    v = verify_path(scene, res.waypoints, probes=800, certify=False)
                    if v.colliding_probes:
                        trials.append((d, -v.max_penetration, i, k, pivot, far, press))
                        break
    trials.sort(key=lambda t: (t[0], t[1]))
    for d, _, i, k, pivot, far, press in trials[:6]:
        grown = _tilted(library.regions[i], k, pivot, far, press, d)
        info = {
            "row": k,
            "pivot": pivot.tolist(),
            "far": far.tolist(),
            "press": press.tolist(),
            "depth": d,
        }
        lib = build(i, grown, info)
        W, _, _ = modeled_optimum(lib, qs, qg)
        if W is not None and verify_path(scene, W, probes=1500, certify=False).colliding_probes:
            return lib
    raise ValueError(
        "no thin wedge makes the modeled optimum collide for this query; try another query or depth"
    )


def residual_grid(
    scene: Any,
    library: RegionLibrary,
    resolution: float = 0.025,
    *,
    window: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid estimate of ``library ∖ free``: ``(xs, ys, mask)``, ``mask[j, i]`` at
    ``(xs[i], ys[j])``.

    Cell centres ``resolution`` (m) apart over the scene bounds (or ``window = (lo, hi)``); only
    centres inside some region are checked with the collision oracle.
    """
    lo, hi = window if window is not None else scene_box(scene)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    xs = np.arange(lo[0] + resolution / 2, hi[0], resolution)
    ys = np.arange(lo[1] + resolution / 2, hi[1], resolution)
    X, Y = np.meshgrid(xs, ys)
    Q = np.column_stack([X.ravel(), Y.ravel()])
    blo, bhi = scene_box(scene)
    inside = library.memberships_batch(Q).any(axis=1) & np.all((Q >= blo) & (Q <= bhi), axis=1)
    mask = np.zeros(len(Q), dtype=bool)
    idx = np.flatnonzero(inside)
    mask[idx] = ~scene.is_valid_batch(Q[idx], check=False)
    return xs, ys, mask.reshape(X.shape)


# ----------------------------------------------------------------------------------------------
# the planner's roadmap in the plane


def roadmap_segments(X: np.ndarray, regions: Sequence[Sequence[int]]) -> np.ndarray:
    """Edges of the roadmap: node pairs that share a region, as ``(m, 2, 2)`` segments."""
    by_region: dict[int, list[int]] = {}
    for n, regs in enumerate(regions):
        for r in regs:
            by_region.setdefault(int(r), []).append(n)
    pairs = set()
    for members in by_region.values():
        for i in range(len(members)):
            for j in range(i + 1, len(members)):
                pairs.add((members[i], members[j]))
    if not pairs:
        return np.zeros((0, 2, 2))
    P = np.array(sorted(pairs))
    return np.stack([X[P[:, 0]], X[P[:, 1]]], axis=1)


def round_roadmap(
    eng: Any,
    library: RegionLibrary,
    qs: np.ndarray,
    qg: np.ndarray,
    alive: np.ndarray,
    cap: float,
    budget: int,
) -> tuple[np.ndarray, np.ndarray, list[tuple[int, ...]]]:
    """Nodes of one round's roadmap of ``eng``, a
    :class:`~ompl_gcscert.planners.engine.CertifiedEngine`.

    The accepted samples (first ``budget`` draws) of the ``alive`` interfaces inside the
    ellipse of cost ``cap``, and the endpoints. Returns ``(X, Xall, regions)``: the samples,
    ``[qs, *X, qg]`` and the regions holding each row of ``Xall``.
    """
    _, X, regs = eng.round_nodes(alive, budget, qs, qg, cap)
    Xall = np.vstack([qs, X, qg])
    regs_all = [
        tuple(int(r) for r in library.regions_containing(qs)),
        *regs,
        tuple(int(r) for r in library.regions_containing(qg)),
    ]
    return X, Xall, regs_all
