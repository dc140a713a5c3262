"""The plots of the experiments and of the benchmark harness, in the project's one style.

* :func:`plot_dimension_law` — residual against C-space dimension (the contamination
  experiment's JSON).
* :func:`plot_head_to_head` — outcomes, time to first answer and cost ratio per planner (the
  head-to-head experiment's JSON).
* :func:`plot_benchmark` — outcome shares, paired cost ratios, time to the first certified answer
  and the anytime curves per planner arm (the per-arm summaries of
  :func:`~ompl_gcscert.harness.report.summarize`).

Each takes plain data (mappings, or records with the named attributes), draws on
:func:`~ompl_gcscert.viz.style.new_figure`, keeps its legend outside the panels, writes
``<out_stem>.png`` and ``<out_stem>.svg`` and returns a
:class:`~ompl_gcscert.viz.result.FigureResult`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from .result import FigureResult
from .style import (
    COLORS,
    LABEL_SIZE,
    NOTE_SIZE,
    TITLE_SIZE,
    arm_style,
    figure_legend,
    log_axis,
    new_figure,
    save_figure,
    style_plot_axes,
)

__all__ = [
    "AnytimeData",
    "ArmOutcomes",
    "plot_benchmark",
    "plot_dimension_law",
    "plot_head_to_head",
]


def _require_fields(data: Mapping[str, Any], keys: Sequence[str], what: str) -> None:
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
    _require_fields(data, keys, "dimension-law data")
    arrs = {k: np.asarray(data[k], dtype=float) for k in keys}
    n = len(arrs["k"])
    if n == 0 or any(len(v) != n for v in arrs.values()):
        raise ValueError(
            "dimension-law data: fields must be non-empty lists of equal length, got "
            f"{[len(v) for v in arrs.values()]}"
        )
    k = arrs["k"]
    total = arrs["answers_total"]
    share = np.divide(arrs["answers_colliding"], total, out=np.full(n, np.nan), where=total > 0)
    fig, (ax_a, ax_b) = new_figure(2, width=4.6, height=3.9)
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
        color=COLORS["secondary"],
        label="volume contamination",
        gid="series:volume",
    )
    ax_a.set_xlabel("C-space dimension k")
    ax_a.set_ylabel("samples in collision (%)")
    ax_a.set_title("(a) contamination", fontsize=TITLE_SIZE)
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
                fontsize=NOTE_SIZE,
            )
    ax_b.set_xlabel("C-space dimension k")
    ax_b.set_ylabel("answers colliding (%)")
    ax_b.set_title("(b) reference answers that collide", fontsize=TITLE_SIZE)
    ax_b.set_ylim(
        bottom=0,
        top=max(105.0, float(np.nanmax(100 * share)) + 10 if np.isfinite(share).any() else 105.0),
    )
    for ax in (ax_a, ax_b):
        style_plot_axes(ax)
        ax.set_xticks(np.unique(k))
    legend = figure_legend(fig, *ax_a.get_legend_handles_labels(), ncol=2, side="left")
    legend += figure_legend(fig, *ax_b.get_legend_handles_labels(), ncol=1, side="right")
    png, svg = save_figure(fig, out_stem)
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
    _require_fields(data, ("planners",), "head-to-head data")
    rows = list(data["planners"])
    if not rows:
        raise ValueError("head-to-head data: no planners")
    for r in rows:
        _require_fields(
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
    fig, (ax_a, ax_b, ax_c) = new_figure(3, width=4.0, height=0.9 + 0.45 * len(rows) + 1.6)
    bars = 0
    for vals, left, color, label in (
        (inv, 0 * inv, COLORS["invalid"], "invalid"),
        (cer, inv, COLORS["certified"], "certified"),
        (ref, inv + cer, COLORS["refused"], "refused"),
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
                    fontsize=NOTE_SIZE,
                    color="white",
                    clip_on=True,
                )
    ax_a.set_title("(a) outcomes (queries)", fontsize=TITLE_SIZE)
    ax_a.set_xlabel("queries")
    pos = tf[np.isfinite(tf) & (tf > 0)]
    lo_t = float(pos.min()) / 3 if len(pos) else 1e-3
    ax_b.barh(
        y,
        np.where(np.isfinite(tf) & (tf > 0), tf, lo_t),
        left=0,
        color=COLORS["time"],
        height=0.6,
        gid="bars:t_first",
    )
    for yi, v in zip(y, tf):
        ax_b.text(
            v if np.isfinite(v) and v > 0 else lo_t,
            yi,
            f" {v:.2g} s" if np.isfinite(v) else " n/a",
            va="center",
            fontsize=NOTE_SIZE,
            clip_on=True,
        )
    if len(pos):
        ax_b.set_xscale("log")
        ax_b.set_xlim(lo_t, float(pos.max()) * 8)
    ax_b.set_title("(b) median time to first answer", fontsize=TITLE_SIZE)
    ax_b.set_xlabel("seconds")
    finite = cr[np.isfinite(cr)]
    c_lo = min(0.9, float(finite.min()) - 0.05) if len(finite) else 0.0
    ax_c.barh(
        y,
        np.where(np.isfinite(cr), cr - c_lo, 0.0),
        left=c_lo,
        color=COLORS["ratio"],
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
            fontsize=NOTE_SIZE,
            clip_on=True,
        )
    if len(finite):
        ax_c.set_xlim(c_lo, float(finite.max()) * 1.12 + 0.02)
    ax_c.set_title("(c) median cost ratio", fontsize=TITLE_SIZE)
    ax_c.set_xlabel(
        str(data.get("cost_ratio_label", "cost / best certified cost")), fontsize=LABEL_SIZE
    )
    for ax in (ax_a, ax_b, ax_c):
        ax.set_yticks(y)
        ax.set_yticklabels(names if ax is ax_a else [""] * len(names), fontsize=LABEL_SIZE)
        ax.invert_yaxis()
        style_plot_axes(ax, grid_axis="x")
    handles, labels = ax_a.get_legend_handles_labels()
    legend = figure_legend(fig, handles, labels, ncol=3)
    png, svg = save_figure(fig, out_stem)
    return FigureResult(
        "head_to_head",
        png,
        svg,
        legend=tuple(legend),
        facts={"planners": names, "bars": bars},
        costs={n: float(v) for n, v in zip(names, cr)},
        figure=fig,
    )


# ----------------------------------------------------------------------------------------------
# the benchmark harness


class AnytimeData(Protocol):
    """What :func:`plot_benchmark` reads of an anytime curve (``harness.report.AnytimeCurve``)."""

    @property
    def times(self) -> Sequence[float]: ...  # s since the solve began
    @property
    def ratios(self) -> Sequence[float]: ...  # median cost ratio at each time (inf: none yet)
    @property
    def measured(self) -> bool: ...  # False: the runs recorded no anytime data


class ArmOutcomes(Protocol):
    """What :func:`plot_benchmark` reads of one arm (``harness.report.ArmSummary``)."""

    @property
    def arm(self) -> str: ...
    @property
    def runs(self) -> int: ...
    @property
    def certified(self) -> int: ...  # runs whose delivered path passes verify_path
    @property
    def colliding(self) -> int: ...  # runs whose delivered path has probe-confirmed collisions
    @property
    def uncertified(
        self,
    ) -> int: ...  # runs with a path that passes the probes, not the certificate
    @property
    def no_answer(self) -> int: ...  # runs without an answer
    @property
    def cost_ratios(self) -> Sequence[float]: ...  # per query; inf: none certified; NaN: no best
    @property
    def cost_ratio_median(self) -> float: ...
    @property
    def t_first_certified(self) -> Sequence[float]: ...  # per query, s; inf: never
    @property
    def t_first_certified_median(self) -> float: ...
    @property
    def t_final_median(self) -> float: ...  # s
    @property
    def anytime_planner(self) -> bool: ...
    @property
    def anytime(self) -> AnytimeData | None: ...


#: The outcome bars of :func:`plot_benchmark`: (attribute, label, colour key).
OUTCOME_BARS = (
    ("certified", "certified", "certified"),
    ("colliding", "colliding", "invalid"),
    ("uncertified", "uncertified, probes clean", "uncertified"),
    ("no_answer", "no answer", "refused"),
)


def _strip(
    ax: Any,
    y: np.ndarray,
    arms: Sequence[ArmOutcomes],
    values: list[np.ndarray],
    medians: Sequence[float],
    what: str,
) -> list[int]:
    """Per-query points of each arm on its row (a small fixed jitter), the median as a bar.

    Returns the number of finite points per arm; the row's right margin says ``k/n``.
    """
    drawn = []
    for yi, a, v, med in zip(y, arms, values, medians):
        fin = v[np.isfinite(v)]
        jitter = (np.arange(len(fin)) % 5 - 2) * 0.07
        ax.scatter(
            fin,
            yi + jitter,
            s=14,
            color=arm_style(a.arm)["color"],
            alpha=0.75,
            linewidths=0,
            zorder=3,
            gid=f"{what}:{a.arm}",
        )
        if math.isfinite(med):
            ax.plot(
                [med],
                [yi],
                marker="|",
                markersize=14,
                markeredgewidth=2,
                color="black",
                linestyle="none",
                zorder=4,
                gid=f"median:{what}:{a.arm}",
            )
        n = int(np.sum(~np.isnan(v)))
        ax.annotate(
            f"{len(fin)}/{n}",
            (1.01, yi),
            xycoords=("axes fraction", "data"),
            va="center",
            fontsize=NOTE_SIZE,
            annotation_clip=False,
        )
        drawn.append(len(fin))
    return drawn


def _log_limits(ax: Any, values: np.ndarray, *, pad: float = 1.6) -> None:
    """Log x axis around the finite positive ``values`` (nothing to show: leave it linear)."""
    pos = values[np.isfinite(values) & (values > 0)]
    if len(pos):
        log_axis(ax, float(pos.min()) / pad, float(pos.max()) * pad)


def _ratio_log_axis(ax: Any, lo: float, hi: float) -> None:
    """A log x axis for cost ratios, labelled at round ratios (1, 1.5, 2, 3, 5, 10, ...)."""
    from matplotlib.ticker import NullFormatter

    ax.set_xscale("log")
    ax.set_xlim(lo, hi)
    steps = (1, 2, 5, 10, 20, 50, 100, 200, 500) if hi / lo > 20 else (1, 1.5, 2, 3, 5, 10, 20)
    ticks = [t for t in steps if lo <= t <= hi]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.xaxis.set_minor_formatter(NullFormatter())


def plot_benchmark(arms: Sequence[ArmOutcomes], out_stem: str | os.PathLike) -> FigureResult:
    """Outcomes, paired cost ratios, time to the first certified answer and anytime curves.

    ``arms`` are the per-arm summaries in plotting order (the harness passes
    ``harness.report.summarize(records)``; per-query tuples in the same query order for every
    arm). Panels:

    (a) share of runs per outcome (certified green, colliding red, uncertified although every
        probe was clean orange, no answer grey), stacked;
    (b) each query's cost ratio (the arm's certified cost over the best certified cost any arm
        found on that query; a log axis labelled at round ratios when it spans more than 3×),
        the median as a black bar;
        ``k/n`` at the right: queries with a certified answer of those some arm certified;
    (c) each query's time to the first certified answer (log axis; s), the median as a black
        bar, the median time to the final answer as an open square;
    (d) for anytime arms, the median over queries of the cost ratio of the best certified answer
        held at each moment (log time axis); an anytime arm whose runs recorded no anytime data
        is drawn as one open diamond at (median final time, median cost ratio) and named under
        the panel.

    Legends sit above and below the panels, never over them. Raises ``ValueError`` when ``arms``
    is empty.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if not arms:
        raise ValueError("benchmark plot: no planner arms")
    names = [a.arm for a in arms]
    y = np.arange(len(names))
    fig, (ax_a, ax_b, ax_c, ax_d) = new_figure(
        2, nrows=2, width=5.0, height=1.3 + 0.32 * len(names)
    )

    # (a) outcomes
    runs = np.array([max(a.runs, 1) for a in arms], dtype=float)
    shares = {
        attr: np.array([getattr(a, attr) for a in arms], dtype=float) / runs
        for attr, _, _ in OUTCOME_BARS
    }
    left = np.zeros(len(names))
    outcome_handles = []
    for attr, label, color in OUTCOME_BARS:
        cont = ax_a.barh(y, shares[attr], left=left, color=COLORS[color], height=0.65, label=label)
        for p in cont.patches:
            p.set_gid(f"bar:{attr}")
        for yi, v, lft, a in zip(y, shares[attr], left, arms):
            if v >= 0.12:
                ax_a.text(
                    lft + v / 2,
                    yi,
                    str(getattr(a, attr)),
                    ha="center",
                    va="center",
                    fontsize=NOTE_SIZE,
                    color="white",
                    clip_on=True,
                )
        outcome_handles.append(Patch(color=COLORS[color], label=label))
        left = left + shares[attr]
    ax_a.set_xlim(0, 1)
    ax_a.set_xlabel("share of runs", fontsize=LABEL_SIZE)
    ax_a.set_title("(a) outcomes, as the judge sees them", fontsize=TITLE_SIZE)

    # (b) paired cost ratios
    ratios = [np.asarray(a.cost_ratios, dtype=float) for a in arms]
    drawn_ratio = _strip(ax_b, y, arms, ratios, [a.cost_ratio_median for a in arms], "ratio")
    fin = np.concatenate([r[np.isfinite(r)] for r in ratios]) if ratios else np.array([])
    if len(fin) and fin.max() > 3 * max(fin.min(), 1e-9):
        _ratio_log_axis(ax_b, float(fin.min()) / 1.15, float(fin.max()) * 1.15)
    elif len(fin):
        ax_b.set_xlim(min(0.97, float(fin.min()) - 0.03), float(fin.max()) * 1.06 + 0.02)
    ax_b.axvline(1.0, color="black", linewidth=0.8, linestyle=":", gid="ratio:one")
    ax_b.set_xlabel("certified cost / best certified cost on the query", fontsize=LABEL_SIZE)
    ax_b.set_title("(b) paired cost ratio per query", fontsize=TITLE_SIZE)

    # (c) time to the first certified answer
    t_first = [np.asarray(a.t_first_certified, dtype=float) for a in arms]
    drawn_time = _strip(
        ax_c, y, arms, t_first, [a.t_first_certified_median for a in arms], "t_first"
    )
    t_final = np.array([a.t_final_median for a in arms], dtype=float)
    ok = np.isfinite(t_final) & (t_final > 0)
    ax_c.plot(
        t_final[ok],
        y[ok],
        marker="s",
        markersize=6,
        markerfacecolor="none",
        markeredgecolor=COLORS["secondary"],
        linestyle="none",
        zorder=4,
        gid="t_final",
    )
    _log_limits(ax_c, np.concatenate([*t_first, t_final]))
    ax_c.set_xlabel("seconds (log)", fontsize=LABEL_SIZE)
    ax_c.set_title("(c) time to the first certified answer", fontsize=TITLE_SIZE)

    for ax in (ax_a, ax_b, ax_c):
        ax.set_yticks(y)
        ax.set_yticklabels(names if ax is not ax_b else [""] * len(names), fontsize=LABEL_SIZE)
        ax.set_ylim(len(names) - 0.5, -0.5)
        style_plot_axes(ax, grid_axis="x")

    # (d) anytime curves
    curve_arms, final_only, missing = [], [], []
    for a in arms:
        if a.anytime is not None and a.anytime.measured:
            t = np.asarray(a.anytime.times, dtype=float)
            r = np.asarray(a.anytime.ratios, dtype=float)
            ax_d.plot(
                t,
                np.where(np.isfinite(r), r, np.nan),
                drawstyle="steps-post",
                linewidth=1.6,
                gid=f"anytime:{a.arm}",
                label=a.arm,
                **arm_style(a.arm),
            )
            curve_arms.append(a.arm)
        elif a.anytime_planner:
            missing.append(a.arm)
            if math.isfinite(a.t_final_median) and math.isfinite(a.cost_ratio_median):
                ax_d.plot(
                    [a.t_final_median],
                    [a.cost_ratio_median],
                    marker="D",
                    markersize=6,
                    markerfacecolor="none",
                    markeredgewidth=1.4,
                    linestyle="none",
                    color=arm_style(a.arm)["color"],
                    gid=f"final:{a.arm}",
                    label=f"{a.arm} (final answer)",
                )
                final_only.append(a.arm)
    ax_d.set_title("(d) anytime: median cost ratio over time", fontsize=TITLE_SIZE)
    ax_d.set_ylabel("cost / best certified cost", fontsize=LABEL_SIZE)
    xlabel = "seconds since the solve began (log)"
    if missing:
        xlabel += "\nno anytime data recorded: " + ", ".join(missing) + " (final answers only)"
    if curve_arms or final_only:
        times = [t for a in arms if a.anytime is not None for t in a.anytime.times if t > 0]
        times += [a.t_final_median for a in arms if a.arm in final_only]
        log_axis(ax_d, min(times), max(times) * 1.1)
        ax_d.axhline(1.0, color="black", linewidth=0.8, linestyle=":", gid="anytime:one")
    else:
        xlabel = "no anytime arm answered" if missing else "no anytime arm in this line-up"
        ax_d.set_xticks([])
        ax_d.set_yticks([])
    ax_d.set_xlabel(xlabel, fontsize=LABEL_SIZE)
    style_plot_axes(ax_d)

    legend = figure_legend(
        fig, outcome_handles, [h.get_label() for h in outcome_handles], ncol=4, edge="upper"
    )
    marks = [
        Line2D(
            [],
            [],
            marker="o",
            color=COLORS["secondary"],
            linestyle="none",
            markersize=4,
            label="one query (arm's colour)",
        ),
        Line2D(
            [],
            [],
            marker="|",
            color="black",
            linestyle="none",
            markersize=10,
            markeredgewidth=2,
            label="median over queries",
        ),
        Line2D(
            [],
            [],
            marker="s",
            color=COLORS["secondary"],
            markerfacecolor="none",
            linestyle="none",
            label="final answer, median (c)",
        ),
    ]
    handles = marks + list(ax_d.get_legend_handles_labels()[0])
    legend += figure_legend(fig, handles, [h.get_label() for h in handles], ncol=4)
    png, svg = save_figure(fig, out_stem)
    return FigureResult(
        "benchmark",
        png,
        svg,
        legend=tuple(legend),
        costs={a.arm: float(a.cost_ratio_median) for a in arms},
        facts={
            "arms": names,
            "outcome_shares": {attr: shares[attr].tolist() for attr, _, _ in OUTCOME_BARS},
            "ratio_points": drawn_ratio,
            "time_points": drawn_time,
            "anytime_curves": curve_arms,
            "anytime_final_only": final_only,
            "anytime_missing": missing,
        },
        figure=fig,
    )
