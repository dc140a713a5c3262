"""The plots of the experiments and of the benchmark harness, in the project's one style.

* :func:`plot_dimension_law` — residual against C-space dimension (the contamination
  experiment's JSON).
* :func:`plot_head_to_head` — outcomes, time to first answer and cost ratio per planner (the
  head-to-head experiment's JSON).
* :func:`plot_benchmark` — solve time, outcome shares and certified path length per planner arm
  (the judged runs of :func:`~ompl_gcscert.harness.benchmark.run_benchmark`).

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
    figure_legend,
    new_figure,
    save_figure,
    style_plot_axes,
)

__all__ = [
    "ArmOutcomes",
    "RunOutcome",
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


class RunOutcome(Protocol):
    """What :func:`plot_benchmark` reads of one judged run (``harness.records.RunRecord``)."""

    @property
    def arm(self) -> str: ...
    @property
    def time(self) -> float: ...  # solve time (s; NaN when not measured)
    @property
    def length(self) -> float: ...  # delivered path length (rad or m)
    @property
    def certified(self) -> bool: ...  # the delivered path passes verify_path


class ArmOutcomes(Protocol):
    """What :func:`plot_benchmark` reads of one arm's totals (``harness.benchmark.ArmSummary``)."""

    @property
    def arm(self) -> str: ...
    @property
    def runs(self) -> int: ...
    @property
    def certified(self) -> int: ...
    @property
    def invalid(self) -> int: ...  # solved, but the delivered path fails verification
    @property
    def colliding(self) -> int: ...  # invalid with probe-confirmed collisions


def plot_benchmark(
    records: Sequence[RunOutcome], arms: Sequence[ArmOutcomes], out_stem: str | os.PathLike
) -> FigureResult:
    """Solve time, outcomes and certified path length per planner arm of a benchmark.

    ``records`` are the judged runs, ``arms`` the per-arm totals in plotting order (the harness
    passes its ``RunRecord`` list and ``summarize(records)``). Panels: (a) solve time of each
    run (box plot, log scale; s), (b) share of runs certified (green), colliding (red) and
    invalid without a colliding probe (orange: the path passes the probes but not the
    certificate), stacked; the rest refused, crashed or gave no answer, (c) length of the
    certified paths (box plot; rad or m). Arms without a value in a panel get an empty slot.

    Raises ``ValueError`` when ``arms`` is empty.
    """
    from matplotlib.colors import to_rgba

    if not arms:
        raise ValueError("benchmark plot: no planner arms")
    names = [a.arm for a in arms]
    x = np.arange(len(names))
    fig, (ax_a, ax_b, ax_c) = new_figure(3, width=4.3, height=3.8)

    def boxes(ax: Any, values: list[list[float]], color: str, gid: str) -> None:
        box = ax.boxplot(
            [v or [math.nan] for v in values],
            positions=x,
            widths=0.6,
            patch_artist=True,
            boxprops={"facecolor": (*to_rgba(color)[:3], 0.35), "edgecolor": color},
            medianprops={"color": "black"},
            flierprops={"marker": ".", "markersize": 3, "markeredgecolor": color},
        )
        for p in box["boxes"]:
            p.set_gid(gid)

    times = [[r.time for r in records if r.arm == a and math.isfinite(r.time)] for a in names]
    boxes(ax_a, times, COLORS["time"], "box:time")
    if any(t > 0 for v in times for t in v):
        ax_a.set_yscale("log")
    ax_a.set_title("(a) solve time", fontsize=TITLE_SIZE)
    ax_a.set_ylabel("seconds")

    runs = np.array([max(a.runs, 1) for a in arms], dtype=float)
    share = np.array([a.certified for a in arms]) / runs
    coll = np.array([a.colliding for a in arms]) / runs
    thin = np.array([a.invalid - a.colliding for a in arms]) / runs
    bars = 0
    for vals, bottom, color, label, gid in (
        (share, 0 * share, COLORS["certified"], "certified", "bar:certified"),
        (coll, share, COLORS["invalid"], "collides", "bar:colliding"),
        (thin, share + coll, COLORS["uncertified"], "uncertified, probes clean", "bar:thin"),
    ):
        cont = ax_b.bar(x, vals, bottom=bottom, color=color, label=label, width=0.6)
        for p in cont.patches:
            p.set_gid(gid)
        bars += len(cont.patches)
    ax_b.set_ylim(0, 1)
    ax_b.set_title("(b) outcomes", fontsize=TITLE_SIZE)
    ax_b.set_ylabel("share of runs")

    lengths = [[r.length for r in records if r.arm == a and r.certified] for a in names]
    boxes(ax_c, lengths, COLORS["certified"], "box:length")
    ax_c.set_title("(c) certified path length", fontsize=TITLE_SIZE)
    ax_c.set_ylabel("path length (rad or m)")

    for ax in (ax_a, ax_b, ax_c):
        style_plot_axes(ax, grid_axis="y")
        ax.set_xticks(x, names, rotation=35, ha="right", fontsize=LABEL_SIZE)
    handles, labels = ax_b.get_legend_handles_labels()
    legend = figure_legend(fig, handles, labels, ncol=3)
    png, svg = save_figure(fig, out_stem)
    return FigureResult(
        "benchmark",
        png,
        svg,
        legend=tuple(legend),
        costs={n: float(np.median(v)) if v else math.nan for n, v in zip(names, lengths)},
        facts={
            "arms": names,
            "bars": bars,
            "certified_share": share.tolist(),
            "colliding_share": coll.tolist(),
            "uncertified_share": thin.tolist(),
        },
        figure=fig,
    )
