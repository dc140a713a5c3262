"""Figures: what they draw (patches per region and interface, samples, paths, balls, costs), not
only that they run; the planar models they draw; the experiment plots on synthetic data (the
benchmark plot: test_plots.py). (The certificate balls' chain is tested with the certificate, in test_certificate.py.)"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ompl_gcscert.cli.common import UserError
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.planners.engine import CertifiedEngine
from ompl_gcscert.planners.params import PlannerParams
from ompl_gcscert.geometry.polytope import HPolytope
from ompl_gcscert.scene import load_scene
from ompl_gcscert.viz.draw import GID
from ompl_gcscert.viz.figures import figure_decomposition, figure_failure, figure_method
from ompl_gcscert.viz.planar import (
    DEMO_BOXES,
    demo_library,
    modeled_optimum,
    polygon_vertices,
    residual_grid,
    residual_library,
)
from ompl_gcscert.viz.plots import plot_dimension_law, plot_head_to_head
from ompl_gcscert.viz.style import COLORS, legend_overlaps, tick_label_overlaps

# a tiny floorplan2d library: the south-west room in two halves (a shared face at x = 2.5), the
# south door (overlaps both the room and the south-east room), the south-east room west of the
# pillar and the strip south of the pillar (an overlap)
TINY = [DEMO_BOXES[i] for i in (0, 1, 2, 3, 4)]
SEEDS = [(1.0, 1.0), (3.5, 2.0), (5.0, 2.55), (6.0, 3.0), (8.0, 1.0)]
QS, QG = np.array([1.0, 3.5]), np.array([9.3, 1.0])
#: a query whose modeled optimum hugs the door of the tiny library (a wedge there captures it)
FS, FG = np.array([1.0, 4.4]), np.array([6.5, 4.4])


@pytest.fixture(scope="module")
def scene():
    return load_scene("floorplan2d")


@pytest.fixture(scope="module")
def tiny(scene):
    regions = [HPolytope.from_box(lo, hi) for lo, hi in TINY]
    return RegionLibrary.from_arrays(
        [P.A for P in regions],
        [P.b for P in regions],
        scene=scene,
        region_meta=[{"seed": list(s)} for s in SEEDS],
        executor=None,
    )


def _artists(fig, gid, kind=None):
    """All artists of the figure with this gid (optionally of one matplotlib class)."""
    out = []
    for ax in fig.axes:
        for a in [*ax.patches, *ax.lines, *ax.collections, *ax.images]:
            if a.get_gid() == gid and (kind is None or isinstance(a, kind)):
                out.append(a)
    return out


def _png_ok(path: Path) -> None:
    import matplotlib.image as mpimg

    assert path.is_file() and path.stat().st_size < 200_000
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 300
    assert float(img[..., :3].std()) > 0.05  # not blank


# ----------------------------------------------------------------------------------------------
# planar models


def test_polygon_vertices_of_box_face_and_triangle():
    V = polygon_vertices(HPolytope.from_box([0, 0], [2, 1]))
    assert len(V) == 4
    assert {tuple(np.round(v, 9)) for v in V} == {(0, 0), (2, 0), (2, 1), (0, 1)}
    face = HPolytope.from_box([0, 0], [1, 1]).intersect(HPolytope.from_box([1, 0.25], [2, 0.75]))
    E = polygon_vertices(face)
    assert len(E) == 2 and np.allclose(sorted(E[:, 1]), [0.25, 0.75]) and np.allclose(E[:, 0], 1.0)
    tri = HPolytope.from_vertices(np.array([[0, 0], [1, 0], [0, 1]]))
    T = polygon_vertices(tri)
    assert len(T) == 3
    (ux, uy), (vx, vy) = T[1] - T[0], T[2] - T[0]
    area = 0.5 * abs(ux * vy - uy * vx)
    assert area == pytest.approx(0.5)


def test_demo_library_is_exact_and_has_both_interface_kinds(scene):
    lib = demo_library(scene)
    kinds = {Fc.kind for Fc in lib.interfaces}
    assert kinds == {"overlap", "face"}
    _, _, mask = residual_grid(scene, lib, 0.1)
    assert mask.sum() == 0  # the boxes keep 5 cm from every C-obstacle: no residual


def test_modeled_optimum_matches_corridor_over_its_sequence(scene, tiny):
    from ompl_gcscert.geometry.convex import corridor_polish

    W, cost, seq = modeled_optimum(tiny, QS, QG)
    assert W is not None and np.allclose(W[0], QS) and np.allclose(W[-1], QG)
    assert cost == pytest.approx(corridor_polish([tiny.regions[r] for r in seq], QS, QG).cost)
    assert cost == pytest.approx(CertifiedEngine(tiny, scene, PlannerParams(shortcut=False)).solve(QS, QG).cost, rel=1e-6)


# ----------------------------------------------------------------------------------------------
# figure 1


def test_decomposition_draws_one_patch_per_region_and_interface(scene, tiny, tmp_path):
    from matplotlib.patches import Polygon

    res = figure_decomposition(scene, tiny, tmp_path / "decomp", samples_per_interface=7, seed=1)
    fig = res.figure
    n_over = sum(Fc.kind == "overlap" for Fc in tiny.interfaces)
    n_face = sum(Fc.kind == "face" for Fc in tiny.interfaces)
    assert n_over >= 2 and n_face == 1
    assert res.regions == tiny.num_regions == len(_artists(fig, GID["region"], Polygon))
    assert res.interfaces == {"overlap": n_over, "face": n_face}
    assert len(_artists(fig, GID["overlap"], Polygon)) == n_over
    faces = _artists(fig, GID["face"], Polygon)
    assert len(faces) == n_face and len(faces[0].get_xy()) == 2  # a face is drawn as a segment
    # samples: 7 per interface, all accepted (the tiny library is exact), drawn in one scatter
    (sc,) = _artists(fig, GID["samples"])
    assert res.samples == len(sc.get_offsets()) == 7 * len(tiny.interfaces)
    assert res.rejected_samples == 0
    # each sample lies on its interface
    pts = np.asarray(sc.get_offsets())
    on_some = np.zeros(len(pts), dtype=bool)
    for Fc in tiny.interfaces:
        on_some |= np.asarray(Fc.polytope.contains(pts, tol=1e-7))
    assert on_some.all()
    # seeds and the graph
    (st,) = _artists(fig, GID["seed"])
    assert res.seeds == len(st.get_offsets()) == len(SEEDS)
    assert res.facts["graph_edges"] == len(tiny.interfaces)
    assert f"{n_over} volume overlaps" in res.legend and f"{n_face} shared faces" in res.legend
    assert any("5 seeds" == t for t in res.legend)
    _png_ok(res.png)
    assert legend_overlaps(res.figure) == [] and tick_label_overlaps(res.figure) == []
    svg = res.svg.read_text()
    assert svg.count('id="region"') + svg.count("id='region'") >= 1 and "<svg" in svg


# ----------------------------------------------------------------------------------------------
# figure 2


def test_method_draws_rounds_ellipse_pruning_and_costs(scene, tiny, tmp_path):
    from matplotlib.patches import Ellipse, Polygon

    params = PlannerParams(sampler="area", seed=2)
    res = figure_method(scene, tiny, QS, QG, tmp_path / "method", params=params)
    fig = res.figure
    c1, c2 = res.costs["round 1"], res.costs["round 2"]
    assert c2 <= c1 + 1e-12
    # the drawn paths are the engine's incumbents (polish off)
    r1 = CertifiedEngine(
        tiny, scene, PlannerParams(sampler="area", seed=2, rounds=1, polish=False, shortcut=False)
    ).solve(QS, QG)
    assert c1 == pytest.approx(r1.cost)
    lines = {
        a.get_gid(): a for ax in fig.axes for a in ax.lines if str(a.get_gid()).startswith("path:")
    }
    line1 = lines[f"path:round 1 incumbent, cost {c1:.2f}"]
    assert np.allclose(np.column_stack(line1.get_data()), r1.path)
    line2 = lines[f"path:round 2 incumbent, cost {c2:.2f}"]
    XY = np.column_stack(line2.get_data())
    assert np.allclose(XY[0], QS) and np.allclose(XY[-1], QG)
    assert (
        f"round 1 incumbent, cost {c1:.2f}" in res.legend
        and f"round 2 incumbent, cost {c2:.2f}" in res.legend
    )
    # the informed ellipse: foci q_s, q_g, major axis c1
    ells = _artists(fig, GID["ellipse"], Ellipse)
    assert len(ells) >= 1
    e = ells[0]
    assert e.width == pytest.approx(c1) and np.allclose(e.center, (QS + QG) / 2)
    focal = math.sqrt((e.width / 2) ** 2 - (e.height / 2) ** 2)
    assert 2 * focal == pytest.approx(np.linalg.norm(QG - QS))
    # pruned interfaces: grey patches, as many as the alive mask says
    eng = CertifiedEngine(tiny, scene, PlannerParams(sampler="area", seed=2))
    alive = eng.informed_alive(QS, QG, c1)
    assert (
        res.interfaces["pruned"]
        == int((~alive).sum())
        == len(_artists(fig, GID["pruned"], Polygon))
    )
    # panel (a): one patch per region and per interface
    assert res.regions == tiny.num_regions == len(_artists(fig, GID["region"], Polygon))
    assert res.interfaces["overlap"] + res.interfaces["face"] == len(tiny.interfaces)
    assert res.facts["round1_samples"] <= len(tiny.interfaces) and res.facts["roundN_samples"] >= 1
    _png_ok(res.png)
    assert legend_overlaps(res.figure) == [] and tick_label_overlaps(res.figure) == []


def test_method_rejects_a_query_without_a_path(scene, tiny, tmp_path):
    with pytest.raises(ValueError, match="round one"):
        figure_method(scene, tiny, QS, np.array([1.0, 9.0]), tmp_path / "m")


# ----------------------------------------------------------------------------------------------
# figure 3


def test_residual_library_makes_the_modeled_optimum_collide(scene, tiny):
    from ompl_gcscert.certify.certificate import verify_path

    W0, _, _ = modeled_optimum(tiny, FS, FG)
    assert verify_path(scene, W0, certify=False).colliding_probes == 0
    grown = residual_library(scene, tiny, FS, FG)
    i = grown.meta["residual_region"]
    assert "residual" in grown.region_meta[i]
    assert all(
        np.array_equal(grown.regions[k].A, tiny.regions[k].A)
        for k in range(tiny.num_regions)
        if k != i
    )
    W, _, _ = modeled_optimum(grown, FS, FG)
    assert verify_path(scene, W, certify=False).colliding_probes > 0
    _, _, mask = residual_grid(scene, grown, 0.02)
    assert mask.sum() > 0


def test_residual_library_without_query_grows_the_longest_obstacle_facet(scene, tiny):
    grown = residual_library(scene, tiny, depth=0.1)
    _, _, mask = residual_grid(scene, grown, 0.05)
    assert mask.sum() > 0


def test_failure_draws_residual_reference_certified_path_and_balls(scene, tiny, tmp_path):
    from matplotlib.patches import Circle

    grown = residual_library(scene, tiny, FS, FG)
    res = figure_failure(scene, grown, FS, FG, tmp_path / "failure", resolution=0.05)
    fig = res.figure
    assert res.facts["certified"] and res.facts["balls_cover_path"]
    assert res.facts["reference_colliding_probes"] > 0 and res.facts["residual_cells"] > 0
    c_ref, c_cert = res.costs["reference"], res.costs["certified"]
    assert c_ref < c_cert  # the reference is cheaper because it cuts through the residual
    assert any(
        t.startswith(f"reference optimum m(U), cost {c_ref:.2f}: collides") for t in res.legend
    )
    assert f"certified path, cost {c_cert:.2f}" in res.legend
    assert f"{res.balls} certificate balls B(q, φ(q)/L)" in res.legend
    # two panels, each with the residual, both paths and every ball
    assert len(_artists(fig, GID["residual"])) == 2
    balls = _artists(fig, GID["ball"], Circle)
    assert res.balls > 0 and len(balls) == 2 * res.balls
    ref_lines = [a for ax in fig.axes for a in ax.lines if a.get_gid() == f"path:{res.paths[0]}"]
    assert (
        len(ref_lines) == 2
        and ref_lines[0].get_linestyle() == "--"
        and ref_lines[0].get_color() == COLORS["reference"]
    )
    cert_lines = [a for ax in fig.axes for a in ax.lines if a.get_gid() == f"path:{res.paths[1]}"]
    assert len(cert_lines) == 2 and cert_lines[0].get_color() == COLORS["certified"]
    # the balls are discs of radius phi / L along the certified path, each free of collision
    L = scene.lipschitz
    for circ in balls[: res.balls : max(1, res.balls // 15)]:
        c = np.asarray(circ.center)
        assert circ.radius == pytest.approx(scene.clearance(c) / L, abs=1e-6)
    assert res.regions == grown.num_regions
    _png_ok(res.png)
    assert legend_overlaps(res.figure) == [] and tick_label_overlaps(res.figure) == []


# ----------------------------------------------------------------------------------------------
# experiment plots


DIMLAW = {
    "k": [2, 3, 5, 7, 10, 14],
    "interface_contamination": [0.0, 0.001, 0.004, 0.011, 0.02, 0.032],
    "volume_contamination": [0.0, 0.0, 0.0, 0.001, 0.002, 0.003],
    "answers_colliding": [0, 1, 3, 6, 9, 18],
    "answers_total": [20, 20, 20, 20, 20, 29],
}
H2H = {
    "planners": [
        {
            "name": "CertifiedGCS",
            "invalid": 0,
            "certified": 27,
            "refused": 2,
            "t_first_median": 0.11,
            "cost_ratio_median": 1.0,
        },
        {
            "name": "GCSStar",
            "invalid": 21,
            "certified": 8,
            "refused": 0,
            "t_first_median": 1.59,
            "cost_ratio_median": 0.97,
        },
        {
            "name": "GCSRelaxation",
            "invalid": 19,
            "certified": 7,
            "refused": 3,
            "t_first_median": 3.2,
            "cost_ratio_median": None,
        },
    ]
}


def test_plot_dimension_law(tmp_path):
    res = plot_dimension_law(DIMLAW, tmp_path / "dimlaw")
    fig = res.figure
    gids = {ln.get_gid(): ln for ax in fig.axes for ln in ax.lines}
    assert np.allclose(
        gids["series:interface"].get_ydata(), 100 * np.array(DIMLAW["interface_contamination"])
    )
    assert np.allclose(gids["series:answers"].get_ydata()[-1], 100 * 18 / 29)
    notes = {t.get_text() for ax in fig.axes for t in ax.texts}
    assert "18/29" in notes and "0/20" in notes
    assert set(res.legend) == {
        "interface contamination",
        "volume contamination",
        "answers colliding",
    }
    _png_ok(res.png)
    assert legend_overlaps(res.figure) == [] and tick_label_overlaps(res.figure) == []
    # the contamination experiment's row form, with a row lacking answer counts
    rows = [{key: DIMLAW[key][i] for key in DIMLAW} for i in range(len(DIMLAW["k"]))]
    del rows[0]["answers_total"], rows[0]["answers_colliding"]
    res2 = plot_dimension_law({"klink": rows, "samples": 2000}, tmp_path / "dimlaw_rows")
    assert res2.facts["points"] == 6 and math.isnan(res2.facts["colliding_share"][0])
    assert res2.facts["colliding_share"][-1] == pytest.approx(18 / 29)
    with pytest.raises(ValueError, match="missing"):
        plot_dimension_law({"k": [1]}, tmp_path / "bad")
    with pytest.raises(ValueError, match="equal length"):
        plot_dimension_law({**DIMLAW, "k": [2, 3]}, tmp_path / "bad")


def test_plot_head_to_head(tmp_path):
    res = plot_head_to_head(H2H, tmp_path / "h2h")
    fig = res.figure
    ax_a = fig.axes[0]
    assert res.facts["bars"] == 9
    widths = {p.get_gid(): [] for p in ax_a.patches}
    for p in ax_a.patches:
        widths[p.get_gid()].append(p.get_width())
    assert widths["bar:invalid"] == [0, 21, 19] and widths["bar:certified"] == [27, 8, 7]
    assert [t.get_text() for t in ax_a.get_yticklabels()] == [
        "CertifiedGCS",
        "GCSStar",
        "GCSRelaxation",
    ]
    assert res.legend == ("invalid", "certified", "refused")
    assert math.isnan(res.costs["GCSRelaxation"]) and res.costs["GCSStar"] == pytest.approx(0.97)
    _png_ok(res.png)
    assert legend_overlaps(res.figure) == [] and tick_label_overlaps(res.figure) == []
    with pytest.raises(ValueError, match="missing"):
        plot_head_to_head({"planners": [{"name": "x"}]}, tmp_path / "bad")


# ----------------------------------------------------------------------------------------------
# the command


def _figure_args(**kw):
    from ompl_gcscert.cli.visual import configure_figure

    p = argparse.ArgumentParser()
    configure_figure(p)
    argv = [kw.pop("which")]
    for k, v in kw.items():
        argv += [f"--{k.replace('_', '-')}", str(v)]
    return p.parse_args(argv)


def test_cmd_figure_with_a_library_file(scene, tiny, tmp_path, capsys):
    from ompl_gcscert.cli.visual import cmd_figure

    path = tiny.save(tmp_path / "tiny.npz")
    assert (
        cmd_figure(
            _figure_args(which="decomposition", out=tmp_path / "out", library=path, samples=3)
        )
        == 0
    )
    assert (tmp_path / "out" / "decomposition.png").is_file() and (
        tmp_path / "out" / "decomposition.svg"
    ).is_file()
    assert "decomposition.png" in capsys.readouterr().out
    import json

    data = tmp_path / "h2h.json"
    data.write_text(json.dumps(H2H))
    assert cmd_figure(_figure_args(which="head-to-head", out=tmp_path / "out", data=data)) == 0
    assert (tmp_path / "out" / "head_to_head.png").is_file()


def test_cmd_figure_user_errors(tmp_path):
    from ompl_gcscert.cli.visual import cmd_figure

    with pytest.raises(UserError, match="--data"):
        cmd_figure(_figure_args(which="dimension-law", out=tmp_path))
    with pytest.raises(UserError, match="neither a named configuration"):
        cmd_figure(_figure_args(which="method", out=tmp_path, query="nowhere:goal"))
    with pytest.raises(UserError, match="does not exist"):
        cmd_figure(_figure_args(which="method", out=tmp_path, library=tmp_path / "missing.npz"))
    with pytest.raises(UserError, match="planar"):
        cmd_figure(_figure_args(which="decomposition", out=tmp_path, scene="panda_shelf"))


def test_head_to_head_report_feeds_the_plot(tmp_path, run_record):
    """The experiment's JSON carries the per-planner rows the plot reads, counted per query."""
    from ompl_gcscert.harness.experiments import head_to_head_report

    rec = run_record

    ref = [rec("a", "GCSStar", True, True, 2.0, 3.0), rec("b", "GCSStar", True, False, 1.0, 4.0),
           rec("c", "GCSStar", False, False, math.inf, 60.0)]
    ours = [[rec("a", "CertifiedGCS", True, True, 3.0, 0.2), rec("b", "CertifiedGCS", True, True, 1.5, 0.4),
             rec("c", "CertifiedGCS", False, False, math.inf)]]
    data = head_to_head_report("floorplan2d", ["a", "b", "c"], ref, ours, [0], 60.0, tmp_path)
    rows = {r["name"]: r for r in data["planners"]}
    assert (rows["GCS*"]["certified"], rows["GCS*"]["invalid"], rows["GCS*"]["refused"]) == (1, 1, 1)
    assert (rows["CertifiedGCS"]["certified"], rows["CertifiedGCS"]["invalid"], rows["CertifiedGCS"]["refused"]) == (2, 0, 1)
    assert rows["GCS*"]["cost_ratio_median"] == pytest.approx(1.0)
    # over GCS*'s claimed costs where it answered: a 3.0 / 2.0, b 1.5 / 1.0 (its answer is invalid)
    assert rows["CertifiedGCS"]["cost_ratio_median"] == pytest.approx(1.5)
    assert "GCS*" in data["cost_ratio_label"]
    assert rows["CertifiedGCS"]["t_first_median"] == pytest.approx(0.3)
    res = plot_head_to_head(json.loads(Path(data["files"]["json"]).read_text()), tmp_path / "h2h")
    assert res.png.is_file()
