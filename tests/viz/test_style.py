"""The one plot style: grids of panels, legends above or below, the overlap check, arm looks."""

from __future__ import annotations

import pytest

from ompl_gcscert.viz.style import (
    arm_style,
    figure_legend,
    legend_below,
    legend_overlaps,
    log_axis,
    new_figure,
    tick_label_overlaps,
)


def test_new_figure_grid_is_row_major():
    fig, axes = new_figure(2, nrows=2, width=3.0, height=2.0)
    assert len(axes) == 4
    assert tuple(fig.get_size_inches()) == (6.0, 4.0)
    fig.draw_without_rendering()
    (x0, y0), (x1, _), (x2, y2) = (axes[k].get_position().p0 for k in (0, 1, 2))
    assert x1 > x0 and abs(y0 - axes[1].get_position().p0[1]) < 1e-9  # first row: left, right
    assert y2 < y0 and abs(x2 - x0) < 1e-9  # second row under the first
    one, _ = new_figure(1)
    assert tuple(one.get_size_inches()) == (4.6, 5.3)  # the default panel, as before


def test_legend_overlaps_finds_a_legend_over_data_and_none_outside():
    fig, [ax] = new_figure(1, width=4.0, height=3.0)
    ax.plot([0, 1], [0, 1], label="diagonal", gid="line:diag")
    ax.bar([0.5], [0.9], width=0.9, label="bar", gid="bar:one")
    figure_legend(fig, *ax.get_legend_handles_labels(), ncol=2)
    figure_legend(fig, *ax.get_legend_handles_labels(), ncol=2, edge="upper")
    legend_below(ax)
    assert legend_overlaps(fig) == []
    # the same data with a legend inside the panel, on the bar
    fig2, [ax2] = new_figure(1, width=4.0, height=3.0)
    ax2.plot([0, 1], [0, 1], label="diagonal", gid="line:diag")
    ax2.bar([0.5], [0.9], width=0.9, label="bar", gid="bar:one")
    ax2.legend(loc="center")
    figure_legend(fig2, *ax2.get_legend_handles_labels(), ncol=2, side="left")
    figure_legend(fig2, *ax2.get_legend_handles_labels(), ncol=2, side="center")
    found = legend_overlaps(fig2)
    assert "legend 0 (diagonal, bar, ...) over legend 1" in found  # two legends on one spot
    assert any("panel 0" in f for f in found)
    assert any("'bar:one'" in f for f in found) and any("'line:diag'" in f for f in found)


def test_figure_legend_edges():
    fig, [ax] = new_figure(1, width=3.0, height=2.0)
    (h,) = ax.plot([0, 1], [0, 1], label="x")
    assert figure_legend(fig, [h], ["x"], edge="upper") == ["x"]
    fig.draw_without_rendering()
    assert fig.legends[0].get_window_extent().y0 > ax.get_window_extent().y1  # above the panel
    with pytest.raises(ValueError, match="edge"):
        figure_legend(fig, [h], ["x"], edge="left")


def test_arm_style_hue_by_planner_dash_by_validator():
    assert arm_style("BITstar")["color"] == arm_style("BITstar+cert")["color"]
    assert (
        arm_style("BITstar")["linestyle"] == "-" and arm_style("BITstar+cert")["linestyle"] == "--"
    )
    hues = {
        arm_style(a)["color"]
        for a in ("CertifiedGCS", "GCSStar", "RRTConnect", "BITstar", "AITstar")
    }
    assert len(hues) == 5
    assert arm_style("SomethingNew") == arm_style("SomethingNew")  # stable for unknown planners


def test_tick_label_overlaps_finds_crowded_labels_and_log_axis_avoids_them():
    from matplotlib.ticker import LogFormatterSciNotation

    fig, [ax] = new_figure(1, width=2.5, height=2.0)
    ax.plot([0.2, 4.0], [1, 2])
    ax.set_xscale("log")
    ax.set_xlim(0.2, 4.0)  # 1.3 decades: matplotlib labels the minor ticks
    ax.xaxis.set_minor_formatter(LogFormatterSciNotation(labelOnlyBase=False))
    ax.tick_params(which="both", labelsize=10)
    assert any(f.startswith("panel 0 x:") for f in tick_label_overlaps(fig))
    fig2, [ax2] = new_figure(1, width=2.5, height=2.0)
    ax2.plot([0.2, 4.0], [1, 2])
    log_axis(ax2, 0.2, 4.0)
    assert tick_label_overlaps(fig2) == []
    lo, hi = ax2.get_xlim()
    assert hi / lo == pytest.approx(100.0) and lo < 0.2 and hi > 4.0  # widened to two decades
    with pytest.raises(ValueError, match="0 < lo"):
        log_axis(ax2, 0.0, 1.0)
