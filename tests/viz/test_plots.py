"""The benchmark plot: what each panel draws (read back from its artists by gid), on hand-made
per-arm summaries, and legends that cover nothing."""

from __future__ import annotations

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from ompl_gcscert.viz.plots import plot_benchmark
from ompl_gcscert.viz.style import legend_overlaps, tick_label_overlaps

INF, NAN = math.inf, math.nan


def _arm(arm, outcomes, ratios, t_first, t_final, *, anytime_planner=False, anytime=None):
    c, coll, unc, none = outcomes
    fin = [r for r in ratios if not math.isnan(r)]
    return NS(
        arm=arm,
        runs=sum(outcomes),
        certified=c,
        colliding=coll,
        uncertified=unc,
        no_answer=none,
        cost_ratios=ratios,
        cost_ratio_median=float(np.median(fin)) if fin else INF,
        t_first_certified=t_first,
        t_first_certified_median=float(np.median(t_first)),
        t_final_median=t_final,
        anytime_planner=anytime_planner,
        anytime=anytime,
    )


def _arms():
    """Four queries (the third certified by no arm): ours with an anytime curve, RRT-Connect, BIT*
    without anytime data (median ratio infinite) and AIT*+cert without (finite)."""
    curve = NS(times=(0.01, 0.1, 1.0, 5.0), ratios=(INF, 1.5, 1.1, 1.0), measured=True)
    return [
        _arm(
            "CertifiedGCS",
            (3, 0, 0, 1),
            (1.0, 1.25, NAN, 1.0),
            (0.01, 0.02, INF, 0.03),
            5.0,
            anytime_planner=True,
            anytime=curve,
        ),
        _arm("RRTConnect", (2, 1, 0, 1), (1.5, 1.0, NAN, INF), (0.5, 0.7, INF, INF), 0.6),
        _arm(
            "BITstar",
            (1, 1, 1, 1),
            (INF, INF, NAN, 1.1),
            (INF, INF, INF, 5.0),
            5.0,
            anytime_planner=True,
            anytime=NS(times=(0.01, 5.0), ratios=(INF, INF), measured=False),
        ),
        _arm(
            "AITstar+cert",
            (3, 0, 0, 1),
            (1.2, 1.1, NAN, 1.3),
            (5.0, 5.0, INF, 5.0),
            5.0,
            anytime_planner=True,
            anytime=NS(times=(0.01, 5.0), ratios=(INF, 1.2), measured=False),
        ),
    ]


@pytest.fixture(scope="module")
def arms():
    return _arms()


@pytest.fixture(scope="module")
def res(arms, tmp_path_factory):
    """The plot of :func:`_arms`, drawn once for the tests that read it."""
    return plot_benchmark(arms, tmp_path_factory.mktemp("plots") / "bench")


def _by_gid(fig, gid):
    return [
        a
        for ax in fig.axes
        for a in [*ax.patches, *ax.lines, *ax.collections]
        if a.get_gid() == gid
    ]


def test_outcome_panel_stacks_the_four_outcomes(res):
    fig = res.figure
    ax_a = fig.axes[0]
    widths = {}
    for p in ax_a.patches:
        widths.setdefault(p.get_gid(), []).append(p.get_width())
    assert widths == {
        "bar:certified": [0.75, 0.5, 0.25, 0.75],
        "bar:colliding": [0.0, 0.25, 0.25, 0.0],
        "bar:uncertified": [0.0, 0.0, 0.25, 0.0],
        "bar:no_answer": [0.25, 0.25, 0.25, 0.25],
    }
    # stacked: each arm's bars end at 1
    ends = {}
    for p in ax_a.patches:
        ends[p.get_y()] = max(ends.get(p.get_y(), 0.0), p.get_x() + p.get_width())
    assert all(e == pytest.approx(1.0) for e in ends.values())
    assert [t.get_text() for t in ax_a.get_yticklabels()] == [
        "CertifiedGCS",
        "RRTConnect",
        "BITstar",
        "AITstar+cert",
    ]
    assert res.legend[:4] == ("certified", "colliding", "uncertified, probes clean", "no answer")


def test_ratio_and_time_panels_draw_each_query_and_the_median(res):
    fig = res.figure
    ours = _by_gid(fig, "ratio:CertifiedGCS")[0].get_offsets()
    assert sorted(ours[:, 0]) == [1.0, 1.0, 1.25]  # the query nobody certified is not a point
    assert np.allclose(ours[:, 1], 0, atol=0.2)  # on the arm's row
    assert sorted(_by_gid(fig, "ratio:RRTConnect")[0].get_offsets()[:, 0]) == [1.0, 1.5]
    assert _by_gid(fig, "median:ratio:RRTConnect")[0].get_xdata()[0] == 1.5
    assert not _by_gid(fig, "median:ratio:BITstar")  # its median is infinite: no bar
    assert res.facts["ratio_points"] == [3, 2, 1, 3]
    notes = [t.get_text() for t in fig.axes[1].texts]
    assert notes == ["3/3", "2/3", "1/3", "3/3"]  # of the three queries some arm certified
    ax_c = fig.axes[2]
    assert ax_c.get_xscale() == "log"
    assert sorted(_by_gid(fig, "t_first:CertifiedGCS")[0].get_offsets()[:, 0]) == [0.01, 0.02, 0.03]
    assert _by_gid(fig, "median:t_first:CertifiedGCS")[0].get_xdata()[0] == pytest.approx(0.025)
    final = _by_gid(fig, "t_final")[0]
    assert list(final.get_xdata()) == [5.0, 0.6, 5.0, 5.0]  # time to the final answer, its own mark
    assert [t.get_text() for t in ax_c.texts] == ["3/4", "2/4", "1/4", "3/4"]


def test_anytime_panel_draws_curves_and_names_arms_without_data(res):
    ax_d = res.figure.axes[3]
    (curve,) = _by_gid(res.figure, "anytime:CertifiedGCS")
    assert list(curve.get_xdata()) == [0.01, 0.1, 1.0, 5.0]
    y = np.asarray(curve.get_ydata(), dtype=float)
    assert math.isnan(y[0]) and list(y[1:]) == [1.5, 1.1, 1.0]  # nothing drawn before an answer
    assert ax_d.get_xscale() == "log"
    # AIT*+cert has no anytime data but a finite final answer: one marker; BIT* none at all
    (mark,) = _by_gid(res.figure, "final:AITstar+cert")
    assert (mark.get_xdata()[0], mark.get_ydata()[0]) == (5.0, 1.2)
    assert not _by_gid(res.figure, "final:BITstar")
    assert res.facts["anytime_curves"] == ["CertifiedGCS"]
    assert res.facts["anytime_missing"] == ["BITstar", "AITstar+cert"]
    assert "no anytime data recorded: BITstar, AITstar+cert" in ax_d.get_xlabel()
    assert "CertifiedGCS" in res.legend and "AITstar+cert (final answer)" in res.legend


def test_no_legend_covers_anything_and_files_are_written(arms, res, tmp_path):
    assert legend_overlaps(res.figure) == []
    assert tick_label_overlaps(res.figure) == []
    assert res.png.is_file() and res.svg.is_file() and res.files == (res.png, res.svg)
    assert res.costs["RRTConnect"] == 1.5 and res.costs["BITstar"] == INF
    # many arms with long names: the legends still stay off the panels
    many = [
        _arm(f"{a}+cert", (1, 1, 1, 1), (1.0, 2.0, NAN, INF), (0.1, 1.0, INF, INF), 2.0)
        for a in ("RRTConnect", "BITstar", "AITstar", "GCSStar", "GCSRelaxation", "DrakeGCS-full")
    ]
    many.append(
        _arm("RRTConnect+slow", (1, 0, 0, 3), (30.0, INF, NAN, INF), (0.2, INF, INF, INF), 9.0)
    )
    fig = plot_benchmark(arms + many, tmp_path / "many").figure
    assert legend_overlaps(fig) == [] and tick_label_overlaps(fig) == []
    assert fig.axes[1].get_xscale() == "log"  # ratios from 1 to 30
    assert [t.get_text() for t in fig.axes[1].get_xticklabels()] == ["1", "2", "5", "10", "20"]


def test_without_anytime_arms_and_without_arms(tmp_path, arms):
    res = plot_benchmark(arms[1:2], tmp_path / "one")
    assert (
        res.facts["anytime_curves"] == []
        and res.figure.axes[3].get_xlabel() == "no anytime arm in this line-up"
    )
    with pytest.raises(ValueError, match="no planner arms"):
        plot_benchmark([], tmp_path / "bad")
