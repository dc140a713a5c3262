"""The drawing kit of the planar figures: obstacles, regions, interfaces, samples, roadmaps, paths,
endpoints, ellipses, certificate balls, the residual and legend proxies.

Each function draws on one matplotlib ``Axes`` in the project's style (:mod:`.style`) and gives
its artists a ``gid`` naming their role (:data:`GID`), so a test can count them on the live
figure and SVG readers can find them by id. Geometry in configuration units (m on
``floorplan2d``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from ..regions.library import RegionLibrary
from .planar import polygon_vertices, robot_radius, scene_box
from .style import BALL_EDGE, BALL_FACE, COLORS, LABEL_SIZE, SYMBOL_SIZE, TITLE_SIZE, region_colors

__all__ = [
    "GID",
    "ball_proxy",
    "draw_balls",
    "draw_ellipse",
    "draw_endpoints",
    "draw_interface",
    "draw_obstacles",
    "draw_path",
    "draw_regions",
    "draw_residual",
    "draw_roadmap",
    "draw_samples",
    "draw_seeds",
    "proxy",
    "region_proxy",
    "samples_proxy",
    "seed_proxy",
    "setup_scene_axes",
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


def setup_scene_axes(ax: Any, scene: Any, title: str) -> None:
    """Frame a panel on the scene's bounds (2 % margin), equal aspect, joint names as labels."""
    lo, hi = scene_box(scene)
    pad = 0.02 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    names = list(getattr(scene, "joint_names", ["q1", "q2"]))
    ax.set_xlabel(f"{names[0]} (m)")
    ax.set_ylabel(f"{names[1]} (m)")
    ax.set_title(title, fontsize=TITLE_SIZE)
    ax.tick_params(labelsize=LABEL_SIZE)


def draw_obstacles(ax: Any, scene: Any, *, cspace: bool = True) -> int:
    """Workspace boxes (dark) and, with ``cspace``, their C-space inflation by the robot (grey).

    Returns the number of obstacles drawn.
    """
    from matplotlib.patches import FancyBboxPatch, Rectangle

    r = robot_radius(scene)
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


def draw_regions(
    ax: Any,
    scene: Any,
    library: RegionLibrary,
    *,
    filled: bool = True,
    alpha: float = 0.32,
    mono: str | None = None,
) -> int:
    """One polygon per region: filled (gid ``region``; one hue each, or ``mono`` for all) or an
    outline (gid ``region-outline``). Returns the number of polygons drawn."""
    from matplotlib.colors import to_rgba
    from matplotlib.patches import Polygon

    lo, hi = scene_box(scene)
    colors = [to_rgba(mono)] * library.num_regions if mono else region_colors(library.num_regions)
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


def draw_interface(
    ax: Any, F: Any, *, color: str, gid: str, alpha: float = 0.75, zorder: float = 3
) -> bool:
    """One interface of a library: a filled polygon (overlap) or a thick segment (shared face).

    Returns False when the interface is empty (nothing drawn).
    """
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


def draw_samples(
    ax: Any, X: np.ndarray, *, size: float, rejected: bool = False, gid: str | None = None
) -> Any:
    """Sample points: green dots, or black crosses with ``rejected`` (the checker refused them)."""
    if rejected:
        sc = ax.scatter(
            X[:, 0], X[:, 1], s=size, c=COLORS["rejected"], marker="x", zorder=7, linewidths=0.9
        )
    else:
        sc = ax.scatter(X[:, 0], X[:, 1], s=size, c=COLORS["samples"], zorder=7, linewidths=0)
    sc.set_gid(gid or GID["rejected" if rejected else "samples"])
    return sc


def draw_seeds(ax: Any, S: np.ndarray) -> Any:
    """Region seeds as yellow stars."""
    st = ax.scatter(
        S[:, 0],
        S[:, 1],
        marker="*",
        s=90,
        c=COLORS["seed"],
        edgecolors="black",
        linewidths=0.7,
        zorder=8,
    )
    st.set_gid(GID["seed"])
    return st


def draw_roadmap(ax: Any, segments: np.ndarray, *, linewidth: float) -> Any:
    """Roadmap edges, ``(m, 2, 2)`` segments, as one grey line collection."""
    from matplotlib.collections import LineCollection

    lc = LineCollection(segments, colors=COLORS["roadmap"], linewidths=linewidth, zorder=4)
    lc.set_gid(GID["roadmap"])
    ax.add_collection(lc)
    return lc


def draw_path(
    ax: Any,
    W: np.ndarray,
    *,
    label: str,
    color: str,
    style: str = "-",
    width: float = 2.2,
    zorder: float = 6,
) -> None:
    """A polyline ``W`` (n, 2) with gid ``path:<label>``."""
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


def draw_endpoints(ax: Any, qs: np.ndarray, qg: np.ndarray) -> None:
    """The query's start and goal as black dots labelled ``q_s`` and ``q_g``."""
    pts = ax.scatter(
        [qs[0], qg[0]],
        [qs[1], qg[1]],
        s=46,
        c=[COLORS["endpoint"], COLORS["endpoint"]],
        marker="o",
        zorder=9,
        edgecolors="white",
        linewidths=1.0,
    )
    pts.set_gid(GID["endpoint"])
    ax.annotate(
        "$q_s$", qs, xytext=(5, -12), textcoords="offset points", fontsize=SYMBOL_SIZE, zorder=9
    )
    ax.annotate(
        "$q_g$", qg, xytext=(5, 4), textcoords="offset points", fontsize=SYMBOL_SIZE, zorder=9
    )


def draw_ellipse(
    ax: Any,
    qs: np.ndarray,
    qg: np.ndarray,
    c: float,
    *,
    style: str,
    label: str,
    color: str = COLORS["ellipse"],
) -> bool:
    """The informed ellipse of cost ``c``: foci ``qs``, ``qg``, major axis ``c``.

    Returns False (nothing drawn) when ``c`` is not finite or not longer than ``|qg − qs|``.
    """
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


def draw_balls(ax: Any, balls: Iterable[Any]) -> int:
    """Certificate balls (anything with ``center`` and ``radius``, e.g.
    :class:`~ompl_gcscert.certify.certificate.Ball`) as faint green discs. Returns the count."""
    from matplotlib.patches import Circle

    n = 0
    for bl in balls:
        circ = Circle(
            tuple(bl.center),
            bl.radius,
            facecolor=BALL_FACE,
            edgecolor=BALL_EDGE,
            linewidth=0.5,
            zorder=4,
        )
        circ.set_gid(GID["ball"])
        ax.add_patch(circ)
        n += 1
    return n


def draw_residual(ax: Any, xs: np.ndarray, ys: np.ndarray, mask: np.ndarray) -> Any:
    """The residual as a filled contour of the grid mask (marching squares: no staircase).

    ``(xs, ys, mask)`` as :func:`~ompl_gcscert.viz.planar.residual_grid` returns them; nothing is
    drawn (``None``) when the mask is empty.
    """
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


def proxy(kind: str, label: str, **kw: Any) -> Any:
    """A legend entry without data: ``kind="patch"`` (a swatch) or a line/marker."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if kind == "patch":
        return Patch(label=label, **kw)
    return Line2D([], [], label=label, **kw)


def region_proxy(label: str) -> Any:
    """The legend swatch of filled regions (one blue for the many hues)."""
    return proxy("patch", label, facecolor=(0.2, 0.5, 0.8, 0.35), edgecolor=(0.2, 0.5, 0.8))


def samples_proxy(label: str) -> Any:
    """The legend entry of sample points (green dots)."""
    return proxy("line", label, marker="o", color=COLORS["samples"], linestyle="none", markersize=4)


def seed_proxy(label: str) -> Any:
    """The legend entry of region seeds (yellow stars)."""
    return proxy(
        "line",
        label,
        marker="*",
        color=COLORS["seed"],
        markeredgecolor="black",
        linestyle="none",
        markersize=10,
    )


def ball_proxy(label: str) -> Any:
    """The legend entry of certificate balls (a faint green disc)."""
    return proxy(
        "line",
        label,
        marker="o",
        markerfacecolor=(*BALL_FACE[:3], 0.15),
        markeredgecolor=COLORS["ball"],
        linestyle="none",
        markersize=8,
    )
