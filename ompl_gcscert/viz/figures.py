"""The paper's three method figures on a planar scene (``floorplan2d``).

* :func:`figure_decomposition` — free space, the regions (seeds as stars), the interfaces
  (volume overlaps red, shared faces magenta) with samples and the region graph (the paper's
  ``fig:interface``).
* :func:`figure_method` — round one (its roadmap and first incumbent), the informed ellipse with
  foci ``q_s, q_g``, pruned interfaces grey, the denser next round and its incumbent
  (``fig:method``).
* :func:`figure_failure` — a library with a thin residual wedge (red, see
  :func:`~ompl_gcscert.viz.planar.residual_library`), the modeled optimum pressing into it
  (dashed red) and the certified path (green) with its certificate balls (``fig:floorplan``).

Each is drawn with the kit of :mod:`.draw` in the style of :mod:`.style`, written as
``<out_stem>.png`` and ``<out_stem>.svg``, and described by a
:class:`~ompl_gcscert.viz.result.FigureResult` that records what was drawn: patch counts per
kind, sample points, paths, certificate balls, the legend texts and the costs. The planar models
they draw (polygons, the modeled optimum, the residual) are in :mod:`.planar`.

Geometry in configuration units (m on ``floorplan2d``); costs are path lengths.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from typing import Any

import numpy as np

from ..certify.certificate import paper_ball_chain, verify_path
from ..regions.library import RegionLibrary
from .draw import (
    GID,
    ball_proxy,
    draw_balls,
    draw_ellipse,
    draw_endpoints,
    draw_interface,
    draw_obstacles,
    draw_path,
    draw_regions,
    draw_residual,
    draw_roadmap,
    draw_samples,
    draw_seeds,
    proxy,
    region_proxy,
    samples_proxy,
    seed_proxy,
    setup_scene_axes,
)
from .planar import (
    modeled_optimum,
    point_at_arc,
    require_planar,
    residual_grid,
    roadmap_segments,
    robot_radius,
    round_roadmap,
    scene_box,
    seed_points,
    zoom_window,
)
from .result import FigureResult
from .style import COLORS, REGION_MONO, legend_below, new_figure, save_figure

__all__ = [
    "GID",
    "FigureResult",
    "figure_decomposition",
    "figure_failure",
    "figure_method",
]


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
    require_planar(scene, library)
    fig, (ax_a, ax_b, ax_c) = new_figure(3)
    for ax, title in (
        (ax_a, "(a) free space"),
        (ax_b, "(b) convex regions"),
        (ax_c, "(c) interfaces, samples, graph"),
    ):
        setup_scene_axes(ax, scene, title)
        draw_obstacles(ax, scene)
    legend: list[str] = []

    # (a)
    lo, hi = scene_box(scene)
    r = robot_radius(scene)
    legend += legend_below(
        ax_a,
        [
            proxy("patch", "obstacle", color=COLORS["obstacle"]),
            proxy("patch", f"C-obstacle (robot radius {r:.2f} m)", color=COLORS["cobstacle"]),
            proxy("patch", "free space", facecolor="white", edgecolor="#999999"),
        ],
    )

    # (b)
    n_regions = draw_regions(ax_b, scene, library)
    S = seed_points(library)
    handles = [region_proxy(f"{n_regions} regions")]
    if len(S):
        draw_seeds(ax_b, S)
        handles.append(seed_proxy(f"{len(S)} seeds"))
    legend += legend_below(ax_b, handles)

    # (c)
    draw_regions(ax_c, scene, library, filled=False)
    counts = {"overlap": 0, "face": 0}
    rng_root = int(seed)
    accepted, rejected = [], []
    for k, F in enumerate(library.interfaces):
        gid = GID["overlap"] if F.kind == "overlap" else GID["face"]
        color = COLORS["overlap"] if F.kind == "overlap" else COLORS["face"]
        if draw_interface(ax_c, F, color=color, gid=gid, alpha=0.4):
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
        draw_samples(ax_c, A, size=5)
    if len(R):
        draw_samples(ax_c, R, size=14, rejected=True)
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
        proxy("patch", f"{counts['overlap']} volume overlaps", color=COLORS["overlap"], alpha=0.55),
        proxy("line", f"{counts['face']} shared faces", color=COLORS["face"], linewidth=3),
        samples_proxy(f"{len(A)} samples ({samples_per_interface} per interface)"),
        proxy(
            "line", "region graph", color=COLORS["graph"], marker="o", markersize=4, linewidth=0.8
        ),
    ]
    if len(R):
        handles.insert(
            3,
            proxy(
                "line", f"{len(R)} rejected samples", marker="x", color="black", linestyle="none"
            ),
        )
    legend += legend_below(ax_c, handles, ncol=2)
    png, svg = save_figure(fig, out_stem)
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
    from ..planners.engine import CertifiedEngine
    from ..planners.params import PlannerParams

    require_planar(scene, library)
    if next_round < 2:
        raise ValueError("next_round must be >= 2")
    qs = scene.check_configuration(qs)
    qg = scene.check_configuration(qg)
    base = params if params is not None else PlannerParams(shortcut=False)
    reports, engines = [], []
    for rounds in range(1, next_round + 1):
        eng = CertifiedEngine(
            library,
            scene,
            replace(base, rounds=rounds, polish=False, stop_at_first=False, shortcut=False),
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

    fig, (ax_a, ax_b, ax_c) = new_figure(3)
    titles = (
        "(a) regions and interfaces",
        "(b) round one",
        f"(c) informed ellipse, round {next_round}",
    )
    for ax, title in zip((ax_a, ax_b, ax_c), titles):
        setup_scene_axes(ax, scene, title)
        draw_obstacles(ax, scene)
    legend: list[str] = []
    counts = {"overlap": 0, "face": 0, "pruned": 0}

    # (a)
    n_regions = draw_regions(ax_a, scene, library)
    for F in library.interfaces:
        if draw_interface(ax_a, F, color=COLORS["interface"], gid=GID[F.kind], alpha=0.45):
            counts[F.kind] += 1
    draw_endpoints(ax_a, qs, qg)
    legend += legend_below(
        ax_a,
        [
            region_proxy(f"{n_regions} regions"),
            proxy("patch", f"{len(library.interfaces)} interfaces", color=COLORS["interface"]),
        ],
    )

    # (b) round one
    draw_regions(ax_b, scene, library, filled=False)
    for F in library.interfaces:
        draw_interface(
            ax_b, F, color=COLORS["interface"], gid="interface-context", alpha=0.25, zorder=2.5
        )
    ones = np.ones(len(library.interfaces), dtype=bool)
    X1, X1all, regs1 = round_roadmap(engines[0], library, qs, qg, ones, math.inf, base.m0)
    seg1 = roadmap_segments(X1all, regs1)
    draw_roadmap(ax_b, seg1, linewidth=0.5)
    draw_samples(ax_b, X1, size=12)
    label1 = f"round 1 incumbent, cost {c1:.2f}"
    draw_path(ax_b, rep1.path, label=label1, color=COLORS["round1"])
    draw_endpoints(ax_b, qs, qg)
    legend += legend_below(
        ax_b,
        [
            samples_proxy(f"{len(X1)} crossings ({base.m0} per interface)"),
            proxy("line", f"roadmap ({len(seg1)} edges)", color=COLORS["roadmap"], linewidth=0.8),
            proxy("line", label1, color=COLORS["round1"], linewidth=2.2),
        ],
    )

    # (c) the ellipse, pruning and the next round
    draw_regions(ax_c, scene, library, filled=False)
    for k, F in enumerate(library.interfaces):
        if alive[k]:
            draw_interface(ax_c, F, color=COLORS["interface"], gid="interface-alive", alpha=0.3)
        elif draw_interface(
            ax_c, F, color=COLORS["pruned"], gid=GID["pruned"], alpha=0.7, zorder=3.3
        ):
            counts["pruned"] += 1
    XN, XNall, regsN = round_roadmap(
        engN, library, qs, qg, alive, c_prev, base.m0 * 2 ** (next_round - 1)
    )
    segN = roadmap_segments(XNall, regsN)
    draw_roadmap(ax_c, segN, linewidth=0.4)
    draw_samples(ax_c, XN, size=9)
    draw_ellipse(ax_c, qs, qg, c_prev, style="--", label=f"ellipse of cost {c_prev:.2f}")
    shown_c1 = c1 if next_round == 2 else c_prev
    labelN = f"round {next_round} incumbent, cost {cN:.2f}"
    paths = [label1]
    handles = [
        proxy(
            "line",
            f"informed ellipse, major axis {shown_c1:.2f}",
            color=COLORS["ellipse"],
            linestyle="--",
        ),
        proxy("patch", f"{counts['pruned']} pruned interfaces", color=COLORS["pruned"]),
        samples_proxy(f"{len(XN)} crossings (budget {base.m0 * 2 ** (next_round - 1)})"),
    ]
    if repN.certified:
        draw_path(
            ax_c,
            rep1.path,
            label=f"round 1, cost {c1:.2f}",
            color=COLORS["round1"],
            style=":",
            width=1.4,
            zorder=5.5,
        )
        draw_path(ax_c, repN.path, label=labelN, color=COLORS["round2"])
        paths += [f"round 1, cost {c1:.2f}", labelN]
        if draw_ellipse(ax_c, qs, qg, cN, style=":", label=f"ellipse of cost {cN:.2f}"):
            handles.append(
                proxy(
                    "line",
                    f"next ellipse, major axis {cN:.2f}",
                    color=COLORS["ellipse"],
                    linestyle=":",
                )
            )
        handles.append(proxy("line", labelN, color=COLORS["round2"], linewidth=2.2))
    draw_endpoints(ax_c, qs, qg)
    legend += legend_below(ax_c, handles, ncol=2)
    png, svg = save_figure(fig, out_stem)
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

    ``library`` should carry a residual (e.g. from
    :func:`~ompl_gcscert.viz.planar.residual_library`). The residual
    ``library ∖ free`` is estimated on a grid of ``resolution`` (m; five times finer in the
    close-up) and drawn red. The reference optimum is the modeled optimum m(U)
    (:func:`~ompl_gcscert.viz.planar.modeled_optimum`), the answer a GCS planner returns,
    judged by :func:`~ompl_gcscert.certify.certificate.verify_path`; the certified path comes from
    :class:`~ompl_gcscert.planners.engine.CertifiedEngine` and is drawn with its certificate balls
    (:func:`~ompl_gcscert.certify.certificate.paper_ball_chain`). The legend prints both costs, the
    reference's penetration depth and the ball count; panel (b) zooms on where the reference
    collides (else on the residual).
    """
    from matplotlib.colors import to_rgba
    from matplotlib.patches import Rectangle

    from ..planners.engine import CertifiedEngine
    from ..planners.params import PlannerParams

    require_planar(scene, library)
    qs = scene.check_configuration(qs)
    qg = scene.check_configuration(qg)
    W_ref, c_ref, seq_ref = modeled_optimum(library, qs, qg)
    rep = CertifiedEngine(
        library, scene, params if params is not None else PlannerParams(shortcut=False)
    ).solve(qs, qg)
    verdict = verify_path(scene, W_ref, probes=3000, certify=False) if W_ref is not None else None
    balls, covered = paper_ball_chain(scene, rep.path) if rep.certified else ([], False)
    if len(balls) > max_balls:
        balls = balls[:: math.ceil(len(balls) / max_balls)]
    xs, ys, mask = residual_grid(scene, library, resolution)
    cell = resolution * resolution

    # where to zoom: the reference's colliding stretch, else the residual
    focus = np.zeros((0, 2))
    if verdict is not None and verdict.colliding_probes:
        focus = np.array([point_at_arc(W_ref, t) for t in verdict.depth_profile[:, 0]])
    elif mask.any():
        J, I = np.nonzero(mask)
        focus = np.column_stack([xs[I], ys[J]])
    window = zoom_window(focus)

    fig, (ax, ax_z) = new_figure(2, width=5.4, height=6.0)
    setup_scene_axes(ax, scene, "(a) a residual wedge and two answers")
    setup_scene_axes(ax_z, scene, "(b) close-up")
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
        draw_obstacles(a, scene)
        n_regions = draw_regions(a, scene, library, alpha=0.16, mono=REGION_MONO)
        if a is ax_z and window is not None:
            zx, zy, zmask = residual_grid(scene, library, resolution / 5, window=window)
            draw_residual(a, zx, zy, zmask)
        else:
            draw_residual(a, xs, ys, mask)
        draw_balls(a, balls)
        if W_ref is not None:
            draw_path(
                a,
                W_ref,
                label=label_ref,
                color=COLORS["reference"],
                style="--",
                width=2.0,
                zorder=6.5,
            )
        if rep.certified:
            draw_path(a, rep.path, label=label_cert, color=COLORS["certified"], width=2.2)
        draw_endpoints(a, qs, qg)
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
        proxy(
            "patch",
            f"residual (regions ∖ free), {mask.sum() * cell * 1e4:.0f} cm²",
            color=COLORS["residual"],
        )
    ]
    if W_ref is not None:
        paths.append(label_ref)
        costs["reference"] = c_ref
        handles.append(
            proxy("line", label_ref, color=COLORS["reference"], linestyle="--", linewidth=2)
        )
    if rep.certified:
        paths.append(label_cert)
        costs["certified"] = rep.cost
        handles.append(proxy("line", label_cert, color=COLORS["certified"], linewidth=2.2))
        handles.append(ball_proxy(f"{len(balls)} certificate balls B(q, φ(q)/L)"))
    else:
        handles.append(proxy("line", f"certified planner refused: {rep.reason}", color="none"))
    legend += legend_below(ax, handles)
    legend += legend_below(
        ax_z,
        [
            proxy("patch", "obstacle", color=COLORS["obstacle"]),
            proxy("patch", "C-obstacle (robot in contact)", color=COLORS["cobstacle"]),
            proxy(
                "patch",
                "regions",
                facecolor=(*to_rgba(REGION_MONO)[:3], 0.16),
                edgecolor=REGION_MONO,
            ),
        ],
    )
    png, svg = save_figure(fig, out_stem)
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
