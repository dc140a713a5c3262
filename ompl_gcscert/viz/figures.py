"""The paper's 2-D figures on a planar scene (``floorplan2d``) and the plots of the experiments.

Every figure is drawn on a bare :class:`matplotlib.figure.Figure` with the Agg canvas (no
pyplot, no display, no global backend switch), written as ``<out_stem>.png`` (small, ~110 dpi)
and ``<out_stem>.svg``, and described by a :class:`FigureResult` that records what was drawn:
patch counts per kind, sample points, paths, certificate balls, the legend texts and the costs.
Artists carry a ``gid`` naming their role (:data:`GID`), so a test can count them on the live
figure, and SVG readers can find them by id.

* :func:`figure_decomposition` — free space, the regions (seeds as stars), the interfaces
  (volume overlaps red, shared faces magenta) with samples and the region graph (the paper's
  ``fig:interface``).
* :func:`figure_method` — round one (its roadmap and first incumbent), the informed ellipse with
  foci ``q_s, q_g``, pruned interfaces grey, the denser next round and its incumbent
  (``fig:method``).
* :func:`figure_failure` — a library with a thin residual wedge (red, see
  :func:`residual_library`), the modeled optimum pressing into it (dashed red) and the certified
  path (green) with its certificate balls (``fig:floorplan``).
* :func:`plot_dimension_law`, :func:`plot_head_to_head` — the experiment plots, from the JSON the
  benchmarks write.

Geometry in configuration units (m on ``floorplan2d``); costs are path lengths.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..regions.library import RegionLibrary
from ..geometry.polytope import HPolytope

__all__ = [
    "GID",
    "Ball",
    "FigureResult",
    "certificate_balls",
    "demo_library",
    "figure_decomposition",
    "figure_failure",
    "figure_method",
    "modeled_optimum",
    "plot_dimension_law",
    "plot_head_to_head",
    "polygon_vertices",
    "residual_grid",
    "residual_library",
]

#: ``gid`` of the artists by role (tests and SVG readers find them by it).
GID = {
    "obstacle": "obstacle",  # workspace obstacles (boxes)
    "cobstacle": "c-obstacle",  # C-space obstacles of the disc robot
    "region": "region",  # filled region polygon, one per region
    "region_outline": "region-outline",  # unfilled region outline in secondary panels
    "overlap": "interface-overlap",  # volume overlap, one per overlap interface
    "face": "interface-face",  # shared face, one per face interface
    "pruned": "interface-pruned",  # interface outside the informed ellipse
    "seed": "seeds",
    "samples": "samples",
    "rejected": "samples-rejected",
    "graph": "region-graph",
    "roadmap": "roadmap",
    "path": "path",  # prefix: "path:<label>"
    "ellipse": "ellipse",
    "ball": "certificate-ball",
    "residual": "residual",
    "endpoint": "endpoints",
}

DPI = 110
COLORS = {
    "obstacle": "#3a3a3a",
    "cobstacle": "#c8c8c8",
    "overlap": "#d62728",
    "face": "#c800c8",
    "interface": "#ff8c00",
    "pruned": "#b0b0b0",
    "samples": "#2ca02c",
    "rejected": "#000000",
    "graph": "#404040",
    "roadmap": "#9a9a9a",
    "round1": "#7b3fa0",
    "round2": "#1f5fbf",
    "certified": "#1a9641",
    "reference": "#d62728",
    "residual": "#e31a1c",
    "ball": "#1a9641",
}


@dataclass(frozen=True, eq=False)
class FigureResult:
    """What a figure function drew, and where it wrote it.

    Attributes
    ----------
    name : str
        Figure name (``"decomposition"``, ``"method"``, ...).
    png, svg : Path
        The files written.
    regions : int
        Filled region patches (gid ``"region"``), one per region of the library.
    interfaces : dict of str to int
        Interface patches by kind: ``"overlap"``, ``"face"`` and, in the method figure,
        ``"pruned"`` (interfaces outside the informed ellipse).
    seeds : int
        Seed stars drawn (regions whose metadata holds a ``"seed"``).
    samples : int
        Sample points drawn (accepted interface samples or roadmap nodes).
    rejected_samples : int
        Samples the collision checker rejected (drawn as crosses).
    paths : tuple of str
        Labels of the paths drawn, in drawing order.
    balls : int
        Certificate balls drawn.
    legend : tuple of str
        Every legend entry of the figure.
    costs : dict of str to float
        The costs printed in the legend (path lengths, configuration units).
    facts : dict
        Further numbers of the figure (residual area, roadmap edges, penetration depth, ...).
    figure : matplotlib.figure.Figure
        The live figure, for inspection; it is not registered with pyplot.
    """

    name: str
    png: Path
    svg: Path
    regions: int = 0
    interfaces: dict[str, int] = field(default_factory=dict)
    seeds: int = 0
    samples: int = 0
    rejected_samples: int = 0
    paths: tuple[str, ...] = ()
    balls: int = 0
    legend: tuple[str, ...] = ()
    costs: dict[str, float] = field(default_factory=dict)
    facts: dict[str, Any] = field(default_factory=dict)
    figure: Any = field(default=None, repr=False)


# ----------------------------------------------------------------------------------------------
# geometry helpers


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


@dataclass(frozen=True)
class Ball:
    """A certificate ball ``B(center, radius)``: every configuration in it is collision-free."""

    center: np.ndarray
    radius: float
    clearance: float  # φ(center) (m)


def certificate_balls(
    scene: Any, waypoints: Any, *, L: float | None = None, phi_min: float = 2e-3
) -> tuple[list[Ball], bool]:
    """The paper's ball chain along a polyline: query φ, advance by φ/L, repeat (global mode).

    Returns the balls and whether they cover every segment (False at a stall: a stride below
    ``phi_min / L``, which is where the certificate would report a violation). ``L`` defaults to
    the scene's sound Lipschitz bound (√2 on ``floorplan2d``, so the balls are discs of radius
    φ/√2). The planner itself certifies with per-pair directional strides, which are never
    shorter; this chain is the one Lemma "certificate ball" describes and is the one drawn.
    """
    W = np.asarray(waypoints, dtype=float)
    L = float(L or scene.lipschitz)
    balls: list[Ball] = []
    covered = True
    for a, b in itertools.pairwise(W):
        length = float(np.linalg.norm(b - a))
        t = 0.0
        while True:
            q = a + min(t, length) / max(length, 1e-300) * (b - a) if length > 0 else a
            phi = float(scene.clearance(q, check=False))
            r = phi / L
            balls.append(Ball(np.array(q), max(r, 0.0), phi))
            if r < phi_min / L:
                covered = False
                break
            if t + r >= length:
                break
            t += r
    return balls, covered


def _bounds_box(scene: Any) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = scene.bounds
    return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)


def _require_planar(scene: Any, library: RegionLibrary | None = None) -> None:
    if scene.dim != 2:
        raise ValueError(
            f"2-D figures need a planar scene; {scene.name!r} has dimension {scene.dim}"
        )
    if library is not None and library.dim != 2:
        raise ValueError(f"2-D figures need a 2-D library, got dimension {library.dim}")


def _robot_radius(scene: Any) -> float:
    """Planar extent of the translating robot (disc radius on floorplan2d), m."""
    r = 0.0
    for g in scene.geometries:
        if g.kind != "obstacle":
            r = max(r, float(np.max(np.linalg.norm(g.points[:, :2], axis=1))) + g.pad)
    return r


# ----------------------------------------------------------------------------------------------
# libraries for the figures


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
    _require_planar(scene)
    regions = [HPolytope.from_box(lo, hi) for lo, hi in DEMO_BOXES]
    meta = {"generator": "hand-made free boxes (ompl_gcscert.figures.DEMO_BOXES)"}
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
    lo, hi = _bounds_box(scene)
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
    :func:`~ompl_gcscert.certify.certificate.verify_path`; the thinnest wedge that makes it collide (the
    deepest penetration among equals) is kept. Without a query, or with ``region``/``row``, the
    longest facet backing onto an obstacle is turned by ``depth`` (default 0.12 m) at its far
    end. ``region_meta[i]["residual"]`` and ``meta["residual_region"]`` mark the grown region.

    Raises ``ValueError`` when no facet backs onto an obstacle or no wedge captures the optimum.
    """
    from ..certify.certificate import verify_path
    from ..geometry.convex import corridor_polish

    _require_planar(scene, library)
    lo, hi = _bounds_box(scene)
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
    """Grid estimate of ``library ∖ free``: ``(xs, ys, mask)``, ``mask[j, i]`` at ``(xs[i], ys[j])``.

    Cell centres ``resolution`` (m) apart over the scene bounds (or ``window = (lo, hi)``); only
    centres inside some region are checked with the collision oracle.
    """
    lo, hi = window if window is not None else _bounds_box(scene)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    xs = np.arange(lo[0] + resolution / 2, hi[0], resolution)
    ys = np.arange(lo[1] + resolution / 2, hi[1], resolution)
    X, Y = np.meshgrid(xs, ys)
    Q = np.column_stack([X.ravel(), Y.ravel()])
    blo, bhi = _bounds_box(scene)
    inside = library.memberships_batch(Q).any(axis=1) & np.all((Q >= blo) & (Q <= bhi), axis=1)
    mask = np.zeros(len(Q), dtype=bool)
    idx = np.flatnonzero(inside)
    mask[idx] = ~scene.is_valid_batch(Q[idx], check=False)
    return xs, ys, mask.reshape(X.shape)


# ----------------------------------------------------------------------------------------------
# drawing primitives


def _new_figure(ncols: int, *, width: float = 4.6, height: float = 5.3):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * ncols, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(1, ncols, k + 1) for k in range(ncols)]
    return fig, axes


def _setup_axes(ax: Any, scene: Any, title: str) -> None:
    lo, hi = _bounds_box(scene)
    pad = 0.02 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    names = list(getattr(scene, "joint_names", ["q1", "q2"]))
    ax.set_xlabel(f"{names[0]} (m)")
    ax.set_ylabel(f"{names[1]} (m)")
    ax.set_title(title, fontsize=11)
    ax.tick_params(labelsize=8)


def _draw_obstacles(ax: Any, scene: Any, *, cspace: bool = True) -> int:
    """Workspace boxes (dark) and, with ``cspace``, their C-space inflation by the robot (grey)."""
    from matplotlib.patches import FancyBboxPatch, Rectangle

    r = _robot_radius(scene)
    n = 0
    for g in scene.geometries:
        if g.kind != "obstacle":
            continue
        lo, hi = g.points[:, :2].min(axis=0) - g.pad, g.points[:, :2].max(axis=0) + g.pad
        if cspace and r > 0:
            c = FancyBboxPatch(
                tuple(lo),
                *(hi - lo),
                boxstyle=f"round,pad={r:.6g}",
                facecolor=COLORS["cobstacle"],
                edgecolor="none",
                zorder=2.6,
            )
            c.set_gid(GID["cobstacle"])
            ax.add_patch(c)
        p = Rectangle(
            tuple(lo), *(hi - lo), facecolor=COLORS["obstacle"], edgecolor="none", zorder=2.7
        )
        p.set_gid(GID["obstacle"])
        ax.add_patch(p)
        n += 1
    return n


#: Region hues (no red: residual and overlaps; no orange: interfaces; no grey: obstacles).
REGION_PALETTE = (
    "#1f77b4",
    "#2ca02c",
    "#9467bd",
    "#8c564b",
    "#17becf",
    "#bcbd22",
    "#e377c2",
    "#4b6cb7",
    "#6b8e23",
    "#008b8b",
)


#: Single region hue where colours belong to the paths (the failure figure).
REGION_MONO = "#4a6fa5"


def _region_colors(n: int) -> list[Any]:
    from matplotlib.colors import to_rgba

    return [to_rgba(REGION_PALETTE[i % len(REGION_PALETTE)]) for i in range(n)]


def _draw_regions(
    ax: Any,
    scene: Any,
    library: RegionLibrary,
    *,
    filled: bool = True,
    alpha: float = 0.32,
    mono: str | None = None,
) -> int:
    """One polygon per region: filled (gid ``region``; one hue each, or ``mono`` for all) or an outline."""
    from matplotlib.colors import to_rgba
    from matplotlib.patches import Polygon

    lo, hi = _bounds_box(scene)
    colors = [to_rgba(mono)] * library.num_regions if mono else _region_colors(library.num_regions)
    n = 0
    for i, P in enumerate(library.regions):
        V = polygon_vertices(P, box=(lo - 1.0, hi + 1.0))
        if len(V) < 3:
            continue
        if filled:
            patch = Polygon(
                V,
                closed=True,
                facecolor=(*colors[i][:3], alpha),
                edgecolor=colors[i][:3],
                linewidth=0.9,
                zorder=2,
            )
            patch.set_gid(GID["region"])
        else:
            patch = Polygon(
                V,
                closed=True,
                facecolor="none",
                edgecolor=(0.35, 0.35, 0.35, 0.7),
                linewidth=0.6,
                zorder=2,
            )
            patch.set_gid(GID["region_outline"])
        ax.add_patch(patch)
        n += 1
    return n


def _draw_interface(
    ax: Any, F: Any, *, color: str, gid: str, alpha: float = 0.75, zorder: float = 3
) -> bool:
    from matplotlib.patches import Polygon

    V = polygon_vertices(F.polytope)
    if len(V) == 0:
        return False
    if F.kind == "face" or len(V) < 3:
        V = V if len(V) >= 2 else np.vstack([V, V])
        patch = Polygon(
            V,
            closed=False,
            fill=False,
            edgecolor=color,
            linewidth=3.2,
            zorder=zorder + 0.1,
            capstyle="round",
        )
    else:
        patch = Polygon(
            V,
            closed=True,
            facecolor=color,
            edgecolor=color,
            alpha=alpha,
            linewidth=0.8,
            zorder=zorder,
        )
    patch.set_gid(gid)
    ax.add_patch(patch)
    return True


def _draw_path(
    ax: Any,
    W: np.ndarray,
    *,
    label: str,
    color: str,
    style: str = "-",
    width: float = 2.2,
    zorder: float = 6,
) -> None:
    (line,) = ax.plot(
        W[:, 0],
        W[:, 1],
        style,
        color=color,
        linewidth=width,
        label=label,
        zorder=zorder,
        solid_capstyle="round",
    )
    line.set_gid(f"{GID['path']}:{label}")


def _draw_endpoints(ax: Any, qs: np.ndarray, qg: np.ndarray) -> None:
    pts = ax.scatter(
        [qs[0], qg[0]],
        [qs[1], qg[1]],
        s=46,
        c=["#000000", "#000000"],
        marker="o",
        zorder=9,
        edgecolors="white",
        linewidths=1.0,
    )
    pts.set_gid(GID["endpoint"])
    ax.annotate("$q_s$", qs, xytext=(5, -12), textcoords="offset points", fontsize=10, zorder=9)
    ax.annotate("$q_g$", qg, xytext=(5, 4), textcoords="offset points", fontsize=10, zorder=9)


def _legend(ax: Any, handles: list | None = None, *, ncol: int = 1) -> list[str]:
    kw: dict[str, Any] = {
        "loc": "upper center",
        "bbox_to_anchor": (0.5, -0.11),
        "fontsize": 8,
        "ncol": ncol,
        "frameon": False,
    }
    leg = ax.legend(handles=handles, **kw) if handles is not None else ax.legend(**kw)
    return [t.get_text() for t in leg.get_texts()]


def _save(fig: Any, out_stem: str | os.PathLike) -> tuple[Path, Path]:
    """Write ``<stem>.png`` (``DPI``, quantized to a 256-colour palette: flat plots lose nothing
    visible and the file shrinks three- to fourfold) and ``<stem>.svg``."""
    import io

    from PIL import Image

    stem = Path(out_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    png, svg = stem.with_name(stem.name + ".png"), stem.with_name(stem.name + ".svg")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight", pad_inches=0.06)
    buf.seek(0)
    with Image.open(buf) as im:
        im.convert("RGB").quantize(
            256, method=Image.Quantize.MAXCOVERAGE, dither=Image.Dither.NONE
        ).save(png, optimize=True)
    import matplotlib

    with matplotlib.rc_context({"svg.hashsalt": "ompl_gcscert"}):  # reproducible element ids
        fig.savefig(
            svg,
            metadata={"Date": None, "Creator": "ompl_gcscert"},
            bbox_inches="tight",
            pad_inches=0.06,
        )
    return png, svg


def _proxy(kind: str, label: str, **kw: Any):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if kind == "patch":
        return Patch(label=label, **kw)
    return Line2D([], [], label=label, **kw)


def _seeds(library: RegionLibrary) -> np.ndarray:
    pts = [
        np.asarray(m["seed"], dtype=float) for m in library.region_meta if m.get("seed") is not None
    ]
    return np.array(pts).reshape(-1, library.dim)


# ----------------------------------------------------------------------------------------------
# figure 1: from free space to a sampled decision set


def figure_decomposition(
    scene: Any,
    library: RegionLibrary,
    out_stem: str | os.PathLike,
    *,
    samples_per_interface: int = 20,
    seed: int = 0,
) -> FigureResult:
    """Free space, the regions grown from their seeds, the interfaces with samples and the graph.

    Panels: (a) the free space (obstacles dark, C-obstacles of the robot grey); (b) the regions
    (one filled polygon each) and their seeds (stars, where ``region_meta`` holds them); (c) the
    interfaces — volume overlaps red, shared faces magenta, one patch each — with
    ``samples_per_interface`` uniform samples on each (green; crosses where the collision
    checker rejects one) and the region graph (nodes at Chebyshev centres, lines through the
    interfaces).
    """
    _require_planar(scene, library)
    fig, (ax_a, ax_b, ax_c) = _new_figure(3)
    for ax, title in (
        (ax_a, "(a) free space"),
        (ax_b, "(b) convex regions"),
        (ax_c, "(c) interfaces, samples, graph"),
    ):
        _setup_axes(ax, scene, title)
        _draw_obstacles(ax, scene)
    legend: list[str] = []

    # (a)
    lo, hi = _bounds_box(scene)
    r = _robot_radius(scene)
    legend += _legend(
        ax_a,
        [
            _proxy("patch", "obstacle", color=COLORS["obstacle"]),
            _proxy("patch", f"C-obstacle (robot radius {r:.2f} m)", color=COLORS["cobstacle"]),
            _proxy("patch", "free space", facecolor="white", edgecolor="#999999"),
        ],
    )

    # (b)
    n_regions = _draw_regions(ax_b, scene, library)
    S = _seeds(library)
    handles = [
        _proxy(
            "patch",
            f"{n_regions} regions",
            facecolor=(0.2, 0.5, 0.8, 0.35),
            edgecolor=(0.2, 0.5, 0.8),
        )
    ]
    if len(S):
        st = ax_b.scatter(
            S[:, 0],
            S[:, 1],
            marker="*",
            s=90,
            c="#ffd400",
            edgecolors="black",
            linewidths=0.7,
            zorder=8,
        )
        st.set_gid(GID["seed"])
        handles.append(
            _proxy(
                "line",
                f"{len(S)} seeds",
                marker="*",
                color="#ffd400",
                markeredgecolor="black",
                linestyle="none",
                markersize=10,
            )
        )
    legend += _legend(ax_b, handles)

    # (c)
    _draw_regions(ax_c, scene, library, filled=False)
    counts = {"overlap": 0, "face": 0}
    rng_root = int(seed)
    accepted, rejected = [], []
    for k, F in enumerate(library.interfaces):
        gid = GID["overlap"] if F.kind == "overlap" else GID["face"]
        color = COLORS["overlap"] if F.kind == "overlap" else COLORS["face"]
        if _draw_interface(ax_c, F, color=color, gid=gid, alpha=0.4):
            counts[F.kind] = counts.get(F.kind, 0) + 1
        if samples_per_interface > 0:
            Q = F.polytope.sample(
                "area", samples_per_interface, np.random.default_rng([rng_root, k])
            )
            Q = np.clip(Q, lo, hi)
            ok = scene.is_valid_batch(Q, check=False)
            accepted.append(Q[ok])
            rejected.append(Q[~ok])
    A = np.vstack(accepted) if accepted else np.zeros((0, 2))
    R = np.vstack(rejected) if rejected else np.zeros((0, 2))
    if len(A):
        sc = ax_c.scatter(A[:, 0], A[:, 1], s=5, c=COLORS["samples"], zorder=7, linewidths=0)
        sc.set_gid(GID["samples"])
    if len(R):
        sc = ax_c.scatter(
            R[:, 0], R[:, 1], s=14, c=COLORS["rejected"], marker="x", zorder=7, linewidths=0.9
        )
        sc.set_gid(GID["rejected"])
    centres = []
    for P in library.regions:
        c = P.chebyshev()[0]
        centres.append(np.asarray(c, dtype=float) if c is not None else np.full(2, np.nan))
    C = np.array(centres)
    graph_lines = 0
    for F in library.interfaces:
        pts = np.array([C[F.u], F.center, C[F.v]])
        (ln,) = ax_c.plot(
            pts[:, 0], pts[:, 1], "-", color=COLORS["graph"], linewidth=0.6, alpha=0.8, zorder=5
        )
        ln.set_gid(GID["graph"])
        graph_lines += 1
    nodes = ax_c.scatter(
        C[:, 0], C[:, 1], s=16, c=COLORS["graph"], zorder=6, edgecolors="white", linewidths=0.5
    )
    nodes.set_gid(GID["graph"])
    handles = [
        _proxy(
            "patch", f"{counts['overlap']} volume overlaps", color=COLORS["overlap"], alpha=0.55
        ),
        _proxy("line", f"{counts['face']} shared faces", color=COLORS["face"], linewidth=3),
        _proxy(
            "line",
            f"{len(A)} samples ({samples_per_interface} per interface)",
            marker="o",
            color=COLORS["samples"],
            linestyle="none",
            markersize=4,
        ),
        _proxy(
            "line", "region graph", color=COLORS["graph"], marker="o", markersize=4, linewidth=0.8
        ),
    ]
    if len(R):
        handles.insert(
            3,
            _proxy(
                "line", f"{len(R)} rejected samples", marker="x", color="black", linestyle="none"
            ),
        )
    legend += _legend(ax_c, handles, ncol=2)
    png, svg = _save(fig, out_stem)
    return FigureResult(
        "decomposition",
        png,
        svg,
        regions=n_regions,
        interfaces=counts,
        seeds=len(S),
        samples=len(A),
        rejected_samples=len(R),
        legend=tuple(legend),
        facts={"graph_edges": graph_lines, "graph_nodes": len(C)},
        figure=fig,
    )


# ----------------------------------------------------------------------------------------------
# figure 2: the method (rounds and the informed ellipse)


def _ellipse(
    ax: Any,
    qs: np.ndarray,
    qg: np.ndarray,
    c: float,
    *,
    style: str,
    label: str,
    color: str = "#222222",
) -> bool:
    from matplotlib.patches import Ellipse

    d = float(np.linalg.norm(qg - qs))
    if not math.isfinite(c) or c <= d:
        return False
    a = c / 2.0
    b = math.sqrt(max(a * a - (d / 2.0) ** 2, 0.0))
    ang = math.degrees(math.atan2(qg[1] - qs[1], qg[0] - qs[0]))
    e = Ellipse(
        tuple((qs + qg) / 2),
        2 * a,
        2 * b,
        angle=ang,
        fill=False,
        linestyle=style,
        edgecolor=color,
        linewidth=1.5,
        zorder=8,
        label=label,
    )
    e.set_gid(GID["ellipse"])
    ax.add_patch(e)
    return True


def _roadmap_segments(X: np.ndarray, regions: Sequence[Sequence[int]]) -> np.ndarray:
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


def _round_roadmap(
    eng: Any,
    library: RegionLibrary,
    qs: np.ndarray,
    qg: np.ndarray,
    alive: np.ndarray,
    cap: float,
    budget: int,
):
    """Nodes (with regions) of one round's roadmap: the endpoints and the accepted samples (first
    ``budget`` draws) of the alive interfaces inside the ellipse of ``cap``."""
    _, X, regs = eng.round_nodes(alive, budget, qs, qg, cap)
    Xall = np.vstack([qs, X, qg])
    regs_all = [
        tuple(int(r) for r in library.regions_containing(qs)),
        *regs,
        tuple(int(r) for r in library.regions_containing(qg)),
    ]
    return X, Xall, regs_all


def figure_method(
    scene: Any,
    library: RegionLibrary,
    qs: Any,
    qg: Any,
    out_stem: str | os.PathLike,
    *,
    params: Any = None,
    next_round: int = 2,
) -> FigureResult:
    """The planner's rounds on a 2-D library: round one, the informed ellipse, a later round.

    Panels: (a) the library, interfaces orange; (b) round one — one crossing per interface
    (``m0`` of ``params``), the roadmap (nodes sharing a region are joined) and the first
    certified incumbent; (c) the ellipse of that incumbent's cost (dashed; foci ``q_s``, ``q_g``),
    the interfaces it prunes (grey), round ``next_round``'s denser samples and roadmap, its
    incumbent, and the tighter ellipse of the new cost (dotted). Paths are the raw certified
    incumbents (the corridor polish is off), computed by
    :class:`~ompl_gcscert.planners.engine.CertifiedEngine` with ``rounds=1`` and
    ``rounds=next_round``.
    """
    from matplotlib.collections import LineCollection

    from ..planners.engine import CertifiedEngine
    from ..planners.params import PlannerParams

    _require_planar(scene, library)
    if next_round < 2:
        raise ValueError("next_round must be >= 2")
    qs = scene.check_configuration(qs)
    qg = scene.check_configuration(qg)
    base = params if params is not None else PlannerParams(shortcut=False)
    reports, engines = [], []
    for rounds in range(1, next_round + 1):
        eng = CertifiedEngine(
            library, scene, replace(base, rounds=rounds, polish=False, stop_at_first=False, shortcut=False)
        )
        reports.append(eng.solve(qs, qg))
        engines.append(eng)
    rep1, repN = reports[0], reports[-1]
    if not rep1.certified:
        raise ValueError(f"round one found no certified path ({rep1.reason}); pick another query")
    c1, cN = rep1.cost, repN.cost
    c_prev = reports[-2].cost  # incumbent that pruned the last round
    engN = engines[-1]
    alive = (
        engN.informed_alive(qs, qg, c_prev)
        if base.informed != "off"
        else np.ones(len(library.interfaces), dtype=bool)
    )

    fig, (ax_a, ax_b, ax_c) = _new_figure(3)
    titles = (
        "(a) regions and interfaces",
        "(b) round one",
        f"(c) informed ellipse, round {next_round}",
    )
    for ax, title in zip((ax_a, ax_b, ax_c), titles):
        _setup_axes(ax, scene, title)
        _draw_obstacles(ax, scene)
    legend: list[str] = []
    counts = {"overlap": 0, "face": 0, "pruned": 0}

    # (a)
    n_regions = _draw_regions(ax_a, scene, library)
    for F in library.interfaces:
        if _draw_interface(ax_a, F, color=COLORS["interface"], gid=GID[F.kind], alpha=0.45):
            counts[F.kind] += 1
    _draw_endpoints(ax_a, qs, qg)
    legend += _legend(
        ax_a,
        [
            _proxy(
                "patch",
                f"{n_regions} regions",
                facecolor=(0.2, 0.5, 0.8, 0.35),
                edgecolor=(0.2, 0.5, 0.8),
            ),
            _proxy("patch", f"{len(library.interfaces)} interfaces", color=COLORS["interface"]),
        ],
    )

    # (b) round one
    _draw_regions(ax_b, scene, library, filled=False)
    for F in library.interfaces:
        _draw_interface(
            ax_b, F, color=COLORS["interface"], gid="interface-context", alpha=0.25, zorder=2.5
        )
    ones = np.ones(len(library.interfaces), dtype=bool)
    X1, X1all, regs1 = _round_roadmap(engines[0], library, qs, qg, ones, math.inf, base.m0)
    seg1 = _roadmap_segments(X1all, regs1)
    lc = LineCollection(seg1, colors=COLORS["roadmap"], linewidths=0.5, zorder=4)
    lc.set_gid(GID["roadmap"])
    ax_b.add_collection(lc)
    sc = ax_b.scatter(X1[:, 0], X1[:, 1], s=12, c=COLORS["samples"], zorder=7, linewidths=0)
    sc.set_gid(GID["samples"])
    label1 = f"round 1 incumbent, cost {c1:.2f}"
    _draw_path(ax_b, rep1.path, label=label1, color=COLORS["round1"])
    _draw_endpoints(ax_b, qs, qg)
    legend += _legend(
        ax_b,
        [
            _proxy(
                "line",
                f"{len(X1)} crossings ({base.m0} per interface)",
                marker="o",
                color=COLORS["samples"],
                linestyle="none",
                markersize=4,
            ),
            _proxy("line", f"roadmap ({len(seg1)} edges)", color=COLORS["roadmap"], linewidth=0.8),
            _proxy("line", label1, color=COLORS["round1"], linewidth=2.2),
        ],
    )

    # (c) the ellipse, pruning and the next round
    _draw_regions(ax_c, scene, library, filled=False)
    for k, F in enumerate(library.interfaces):
        if alive[k]:
            _draw_interface(ax_c, F, color=COLORS["interface"], gid="interface-alive", alpha=0.3)
        elif _draw_interface(
            ax_c, F, color=COLORS["pruned"], gid=GID["pruned"], alpha=0.7, zorder=3.3
        ):
            counts["pruned"] += 1
    XN, XNall, regsN = _round_roadmap(
        engN, library, qs, qg, alive, c_prev, base.m0 * 2 ** (next_round - 1)
    )
    segN = _roadmap_segments(XNall, regsN)
    lc = LineCollection(segN, colors=COLORS["roadmap"], linewidths=0.4, zorder=4)
    lc.set_gid(GID["roadmap"])
    ax_c.add_collection(lc)
    sc = ax_c.scatter(XN[:, 0], XN[:, 1], s=9, c=COLORS["samples"], zorder=7, linewidths=0)
    sc.set_gid(GID["samples"])
    _ellipse(ax_c, qs, qg, c_prev, style="--", label=f"ellipse of cost {c_prev:.2f}")
    shown_c1 = c1 if next_round == 2 else c_prev
    labelN = f"round {next_round} incumbent, cost {cN:.2f}"
    paths = [label1]
    handles = [
        _proxy(
            "line", f"informed ellipse, major axis {shown_c1:.2f}", color="#222222", linestyle="--"
        ),
        _proxy("patch", f"{counts['pruned']} pruned interfaces", color=COLORS["pruned"]),
        _proxy(
            "line",
            f"{len(XN)} crossings (budget {base.m0 * 2 ** (next_round - 1)})",
            marker="o",
            color=COLORS["samples"],
            linestyle="none",
            markersize=4,
        ),
    ]
    if repN.certified:
        _draw_path(
            ax_c,
            rep1.path,
            label=f"round 1, cost {c1:.2f}",
            color=COLORS["round1"],
            style=":",
            width=1.4,
            zorder=5.5,
        )
        _draw_path(ax_c, repN.path, label=labelN, color=COLORS["round2"])
        paths += [f"round 1, cost {c1:.2f}", labelN]
        if _ellipse(ax_c, qs, qg, cN, style=":", label=f"ellipse of cost {cN:.2f}"):
            handles.append(
                _proxy("line", f"next ellipse, major axis {cN:.2f}", color="#222222", linestyle=":")
            )
        handles.append(_proxy("line", labelN, color=COLORS["round2"], linewidth=2.2))
    _draw_endpoints(ax_c, qs, qg)
    legend += _legend(ax_c, handles, ncol=2)
    png, svg = _save(fig, out_stem)
    return FigureResult(
        "method",
        png,
        svg,
        regions=n_regions,
        interfaces=counts,
        samples=len(X1) + len(XN),
        paths=tuple(paths),
        legend=tuple(legend),
        costs={"round 1": c1, f"round {next_round}": cN},
        facts={
            "round1_samples": len(X1),
            "roundN_samples": len(XN),
            "round1_edges": len(seg1),
            "roundN_edges": len(segN),
            "alive": int(alive.sum()),
            "next_round": next_round,
        },
        figure=fig,
    )


# ----------------------------------------------------------------------------------------------
# figure 3: why answers fail


def _draw_residual(ax: Any, xs: np.ndarray, ys: np.ndarray, mask: np.ndarray) -> Any:
    """The residual as a filled contour of the grid mask (marching squares: no staircase)."""
    if not mask.any():
        return None
    cs = ax.contourf(
        xs,
        ys,
        mask.astype(float),
        levels=[0.5, 1.5],
        colors=[COLORS["residual"]],
        zorder=3.5,
        antialiased=True,
    )
    cs.set_gid(GID["residual"])
    return cs


def figure_failure(
    scene: Any,
    library: RegionLibrary,
    qs: Any,
    qg: Any,
    out_stem: str | os.PathLike,
    *,
    params: Any = None,
    resolution: float = 0.025,
    max_balls: int = 4000,
) -> FigureResult:
    """The residual (red), the modeled optimum pressing into it (dashed red), the certified path.

    ``library`` should carry a residual (e.g. from :func:`residual_library`). The residual
    ``library ∖ free`` is estimated on a grid of ``resolution`` (m; five times finer in the
    close-up) and drawn red. The reference optimum is the modeled optimum m(U)
    (:func:`modeled_optimum`), the answer a GCS planner returns, judged by
    :func:`~ompl_gcscert.certify.certificate.verify_path`; the certified path comes from
    :class:`~ompl_gcscert.planners.engine.CertifiedEngine` and is drawn with its certificate balls
    (:func:`certificate_balls`). The legend prints both costs, the reference's penetration depth
    and the ball count; panel (b) zooms on where the reference collides (else on the residual).
    """
    from matplotlib.colors import to_rgba
    from matplotlib.patches import Circle, Rectangle

    from ..certify.certificate import verify_path
    from ..planners.engine import CertifiedEngine
    from ..planners.params import PlannerParams

    _require_planar(scene, library)
    qs = scene.check_configuration(qs)
    qg = scene.check_configuration(qg)
    W_ref, c_ref, seq_ref = modeled_optimum(library, qs, qg)
    rep = CertifiedEngine(library, scene, params if params is not None else PlannerParams(shortcut=False)).solve(
        qs, qg
    )
    verdict = verify_path(scene, W_ref, probes=3000, certify=False) if W_ref is not None else None
    balls, covered = certificate_balls(scene, rep.path) if rep.certified else ([], False)
    if len(balls) > max_balls:
        balls = balls[:: math.ceil(len(balls) / max_balls)]
    xs, ys, mask = residual_grid(scene, library, resolution)
    cell = resolution * resolution

    # where to zoom: the reference's colliding stretch, else the residual
    focus = np.zeros((0, 2))
    if verdict is not None and verdict.colliding_probes:
        focus = np.array([_point_at_arc(W_ref, t) for t in verdict.depth_profile[:, 0]])
    elif mask.any():
        J, I = np.nonzero(mask)
        focus = np.column_stack([xs[I], ys[J]])
    window = None
    if len(focus):
        c = 0.5 * (focus.min(axis=0) + focus.max(axis=0))
        half = max(0.5, 0.6 * float(np.max(focus.max(axis=0) - focus.min(axis=0))))
        window = (c - half, c + half)

    fig, (ax, ax_z) = _new_figure(2, width=5.4, height=6.0)
    _setup_axes(ax, scene, "(a) a residual wedge and two answers")
    _setup_axes(ax_z, scene, "(b) close-up")
    label_ref = label_cert = ""
    if W_ref is not None:
        collide = verdict is not None and verdict.colliding_probes > 0
        label_ref = f"reference optimum m(U), cost {c_ref:.2f}" + (
            f": collides, {verdict.max_penetration_mm:.0f} mm deep"
            if collide
            else ": collision-free"
        )
    if rep.certified:
        label_cert = f"certified path, cost {rep.cost:.2f}"
    n_regions = 0
    for a in (ax, ax_z):
        _draw_obstacles(a, scene)
        n_regions = _draw_regions(a, scene, library, alpha=0.16, mono=REGION_MONO)
        if a is ax_z and window is not None:
            zx, zy, zmask = residual_grid(scene, library, resolution / 5, window=window)
            _draw_residual(a, zx, zy, zmask)
        else:
            _draw_residual(a, xs, ys, mask)
        for bl in balls:
            circ = Circle(
                tuple(bl.center),
                bl.radius,
                facecolor=(0.10, 0.59, 0.25, 0.10),
                edgecolor=(0.10, 0.59, 0.25, 0.55),
                linewidth=0.5,
                zorder=4,
            )
            circ.set_gid(GID["ball"])
            a.add_patch(circ)
        if W_ref is not None:
            _draw_path(
                a,
                W_ref,
                label=label_ref,
                color=COLORS["reference"],
                style="--",
                width=2.0,
                zorder=6.5,
            )
        if rep.certified:
            _draw_path(a, rep.path, label=label_cert, color=COLORS["certified"], width=2.2)
        _draw_endpoints(a, qs, qg)
    if window is not None:
        ax_z.set_xlim(window[0][0], window[1][0])
        ax_z.set_ylim(window[0][1], window[1][1])
        frame = Rectangle(
            tuple(window[0]),
            *(window[1] - window[0]),
            fill=False,
            edgecolor="black",
            linewidth=0.9,
            zorder=10,
        )
        frame.set_gid("zoom-frame")
        ax.add_patch(frame)

    legend: list[str] = []
    paths: list[str] = []
    costs: dict[str, float] = {}
    handles = [
        _proxy(
            "patch",
            f"residual (regions ∖ free), {mask.sum() * cell * 1e4:.0f} cm²",
            color=COLORS["residual"],
        )
    ]
    if W_ref is not None:
        paths.append(label_ref)
        costs["reference"] = c_ref
        handles.append(
            _proxy("line", label_ref, color=COLORS["reference"], linestyle="--", linewidth=2)
        )
    if rep.certified:
        paths.append(label_cert)
        costs["certified"] = rep.cost
        handles.append(_proxy("line", label_cert, color=COLORS["certified"], linewidth=2.2))
        handles.append(
            _proxy(
                "line",
                f"{len(balls)} certificate balls B(q, φ(q)/L)",
                marker="o",
                markerfacecolor=(0.10, 0.59, 0.25, 0.15),
                markeredgecolor=COLORS["ball"],
                linestyle="none",
                markersize=8,
            )
        )
    else:
        handles.append(_proxy("line", f"certified planner refused: {rep.reason}", color="none"))
    legend += _legend(ax, handles)
    legend += _legend(
        ax_z,
        [
            _proxy("patch", "obstacle", color=COLORS["obstacle"]),
            _proxy("patch", "C-obstacle (robot in contact)", color=COLORS["cobstacle"]),
            _proxy(
                "patch",
                "regions",
                facecolor=(*to_rgba(REGION_MONO)[:3], 0.16),
                edgecolor=REGION_MONO,
            ),
        ],
    )
    png, svg = _save(fig, out_stem)
    return FigureResult(
        "failure",
        png,
        svg,
        regions=n_regions,
        paths=tuple(paths),
        balls=len(balls),
        legend=tuple(legend),
        costs=costs,
        facts={
            "residual_cells": int(mask.sum()),
            "residual_area": float(mask.sum() * cell),
            "reference_colliding_probes": 0 if verdict is None else verdict.colliding_probes,
            "reference_max_penetration": 0.0 if verdict is None else verdict.max_penetration,
            "reference_sequence": seq_ref,
            "certified_sequence": rep.region_sequence,
            "balls_cover_path": covered,
            "certified": rep.certified,
        },
        figure=fig,
    )


def _point_at_arc(W: np.ndarray, s: float) -> np.ndarray:
    seg = np.linalg.norm(np.diff(W, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    i = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(W) - 2))
    t = (s - cum[i]) / seg[i] if seg[i] > 0 else 0.0
    return W[i] + np.clip(t, 0, 1) * (W[i + 1] - W[i])


# ----------------------------------------------------------------------------------------------
# plots of the experiments


def _require(data: Mapping[str, Any], keys: Sequence[str], what: str) -> None:
    missing = [k for k in keys if k not in data]
    if missing:
        raise ValueError(f"{what}: missing field(s) {missing}")


def plot_dimension_law(data: Mapping[str, Any], out_stem: str | os.PathLike) -> FigureResult:
    """Residual against C-space dimension, from the benchmark's JSON.

    ``data`` = ``{"k": [...], "interface_contamination": [...], "volume_contamination": [...],
    "answers_colliding": [...], "answers_total": [...]}`` (contaminations as fractions in [0, 1],
    answers as counts; equal lengths). The contamination experiment's own JSON
    (``{"klink": [{"k": ..., "interface_contamination": ..., ...}, ...]}``, one row per k) is
    accepted as well; rows without answer counts plot no answer point. Panel (a): interface and
    volume contamination vs k; panel (b): the share of answers colliding vs k, each point labelled
    ``colliding/total``.
    """
    keys = (
        "k",
        "interface_contamination",
        "volume_contamination",
        "answers_colliding",
        "answers_total",
    )
    if isinstance(data.get("klink"), list):  # rows -> columns
        rows = data["klink"]
        data = {key: [r.get(key, math.nan) for r in rows] for key in keys}
    _require(data, keys, "dimension-law data")
    arrs = {k: np.asarray(data[k], dtype=float) for k in keys}
    n = len(arrs["k"])
    if n == 0 or any(len(v) != n for v in arrs.values()):
        raise ValueError(
            f"dimension-law data: fields must be non-empty lists of equal length, got {[len(v) for v in arrs.values()]}"
        )
    k = arrs["k"]
    total = arrs["answers_total"]
    share = np.divide(arrs["answers_colliding"], total, out=np.full(n, np.nan), where=total > 0)
    fig, (ax_a, ax_b) = _new_figure(2, width=4.6, height=3.9)
    ax_a.plot(
        k,
        100 * arrs["interface_contamination"],
        "o-",
        color=COLORS["overlap"],
        label="interface contamination",
        gid="series:interface",
    )
    ax_a.plot(
        k,
        100 * arrs["volume_contamination"],
        "s--",
        color="#555555",
        label="volume contamination",
        gid="series:volume",
    )
    ax_a.set_xlabel("C-space dimension k")
    ax_a.set_ylabel("samples in collision (%)")
    ax_a.set_title("(a) contamination", fontsize=11)
    ax_b.plot(
        k,
        100 * share,
        "o-",
        color=COLORS["reference"],
        label="answers colliding",
        gid="series:answers",
    )
    for x, y, c, t in zip(k, 100 * share, arrs["answers_colliding"], total):
        if np.isfinite(y):
            ax_b.annotate(
                f"{int(c)}/{int(t)}",
                (x, y),
                xytext=(0, 6),
                textcoords="offset points",
                ha="center",
                fontsize=7,
            )
    ax_b.set_xlabel("C-space dimension k")
    ax_b.set_ylabel("answers colliding (%)")
    ax_b.set_title("(b) reference answers that collide", fontsize=11)
    ax_b.set_ylim(
        bottom=0,
        top=max(105.0, float(np.nanmax(100 * share)) + 10 if np.isfinite(share).any() else 105.0),
    )
    legend: list[str] = []
    for ax in (ax_a, ax_b):
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=8)
        ax.set_xticks(np.unique(k))
        legend += [t.get_text() for t in ax.legend(fontsize=8, loc="upper left").get_texts()]
    png, svg = _save(fig, out_stem)
    return FigureResult(
        "dimension_law",
        png,
        svg,
        paths=("interface contamination", "volume contamination", "answers colliding"),
        legend=tuple(legend),
        facts={"points": n, "colliding_share": share.tolist()},
        figure=fig,
    )


def plot_head_to_head(data: Mapping[str, Any], out_stem: str | os.PathLike) -> FigureResult:
    """Head-to-head of planners, from the benchmark's JSON.

    ``data`` = ``{"planners": [{"name", "invalid", "certified", "refused", "t_first_median",
    "cost_ratio_median"}, ...]}`` (counts of queries; seconds; a cost ratio, by default over the
    best certified cost; an optional ``"cost_ratio_label"`` names the ratio on the axis).
    Panels: (a) outcomes per planner as stacked bars (invalid red, certified green, refused
    grey), (b) median time to first answer (log scale), (c) median cost ratio.
    """
    _require(data, ("planners",), "head-to-head data")
    rows = list(data["planners"])
    if not rows:
        raise ValueError("head-to-head data: no planners")
    for r in rows:
        _require(
            r,
            ("name", "invalid", "certified", "refused", "t_first_median", "cost_ratio_median"),
            f"planner {r.get('name', '?')!r}",
        )
    names = [str(r["name"]) for r in rows]
    y = np.arange(len(rows))
    inv = np.array([float(r["invalid"]) for r in rows])
    cer = np.array([float(r["certified"]) for r in rows])
    ref = np.array([float(r["refused"]) for r in rows])
    tf = np.array(
        [float(r["t_first_median"]) if r["t_first_median"] is not None else np.nan for r in rows]
    )
    cr = np.array(
        [
            float(r["cost_ratio_median"]) if r["cost_ratio_median"] is not None else np.nan
            for r in rows
        ]
    )
    fig, (ax_a, ax_b, ax_c) = _new_figure(3, width=4.0, height=0.9 + 0.45 * len(rows) + 1.6)
    bars = 0
    for vals, left, color, label in (
        (inv, 0 * inv, COLORS["reference"], "invalid"),
        (cer, inv, COLORS["certified"], "certified"),
        (ref, inv + cer, "#9e9e9e", "refused"),
    ):
        cont = ax_a.barh(y, vals, left=left, color=color, label=label, height=0.6)
        for p in cont.patches:
            p.set_gid(f"bar:{label}")
        bars += len(cont.patches)
        for yi, v, lft in zip(y, vals, left):
            if v > 0:
                ax_a.text(
                    lft + v / 2,
                    yi,
                    f"{int(v)}",
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="white",
                    clip_on=True,
                )
    ax_a.set_title("(a) outcomes (queries)", fontsize=11)
    ax_a.set_xlabel("queries")
    pos = tf[np.isfinite(tf) & (tf > 0)]
    lo_t = float(pos.min()) / 3 if len(pos) else 1e-3
    ax_b.barh(
        y,
        np.where(np.isfinite(tf) & (tf > 0), tf, lo_t),
        left=0,
        color="#4a74b4",
        height=0.6,
        gid="bars:t_first",
    )
    for yi, v in zip(y, tf):
        ax_b.text(
            v if np.isfinite(v) and v > 0 else lo_t,
            yi,
            f" {v:.2g} s" if np.isfinite(v) else " n/a",
            va="center",
            fontsize=7,
            clip_on=True,
        )
    if len(pos):
        ax_b.set_xscale("log")
        ax_b.set_xlim(lo_t, float(pos.max()) * 8)
    ax_b.set_title("(b) median time to first answer", fontsize=11)
    ax_b.set_xlabel("seconds")
    finite = cr[np.isfinite(cr)]
    c_lo = min(0.9, float(finite.min()) - 0.05) if len(finite) else 0.0
    ax_c.barh(
        y,
        np.where(np.isfinite(cr), cr - c_lo, 0.0),
        left=c_lo,
        color="#7b7b7b",
        height=0.6,
        gid="bars:cost_ratio",
    )
    ax_c.axvline(1.0, color="black", linewidth=0.8, linestyle=":")
    for yi, v in zip(y, cr):
        ax_c.text(
            v if np.isfinite(v) else c_lo,
            yi,
            f" {v:.3f}" if np.isfinite(v) else " n/a",
            va="center",
            fontsize=7,
            clip_on=True,
        )
    if len(finite):
        ax_c.set_xlim(c_lo, float(finite.max()) * 1.12 + 0.02)
    ax_c.set_title("(c) median cost ratio", fontsize=11)
    ax_c.set_xlabel(str(data.get("cost_ratio_label", "cost / best certified cost")), fontsize=8)
    for ax in (ax_a, ax_b, ax_c):
        ax.set_yticks(y)
        ax.set_yticklabels(names if ax is ax_a else [""] * len(names), fontsize=8)
        ax.invert_yaxis()
        ax.tick_params(labelsize=8)
        ax.grid(True, axis="x", alpha=0.3)
    handles, labels = ax_a.get_legend_handles_labels()
    legend = [
        t.get_text()
        for t in fig.legend(
            handles, labels, loc="outside lower center", fontsize=8, ncol=3, frameon=False
        ).get_texts()
    ]
    png, svg = _save(fig, out_stem)
    return FigureResult(
        "head_to_head",
        png,
        svg,
        legend=tuple(legend),
        facts={"planners": names, "bars": bars},
        costs={n: float(v) for n, v in zip(names, cr)},
        figure=fig,
    )
