"""The one plot style of the project: resolution, colours, font sizes, figures, legends, files.

Every figure and plot of the package is made with :func:`new_figure` (a bare
:class:`matplotlib.figure.Figure` on the Agg canvas: no pyplot, no display, no global backend
switch), labels its legends with :func:`legend_below` or :func:`figure_legend` (outside the
axes, so a legend never covers data; :func:`legend_overlaps` checks it) and is written by
:func:`save_figure` as ``<stem>.png`` (:data:`DPI`, a 256-colour palette) and ``<stem>.svg``
(reproducible element ids). Planner arms keep one look across plots (:func:`arm_style`).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "ARM_COLORS",
    "BALL_EDGE",
    "BALL_FACE",
    "COLORS",
    "DPI",
    "GRID_ALPHA",
    "LABEL_SIZE",
    "NOTE_SIZE",
    "REGION_MONO",
    "REGION_PALETTE",
    "SYMBOL_SIZE",
    "TITLE_SIZE",
    "arm_style",
    "figure_legend",
    "legend_below",
    "legend_overlaps",
    "log_axis",
    "new_figure",
    "tick_label_overlaps",
    "region_colors",
    "save_figure",
    "style_plot_axes",
]

#: Resolution of the PNGs (dots per inch); small files that read well on a page.
DPI = 110
#: Font sizes (pt): panel titles; tick labels, legends and small axis labels; notes on bars and
#: points; the symbols ``q_s``, ``q_g`` at the endpoints.
TITLE_SIZE = 11
LABEL_SIZE = 8
NOTE_SIZE = 7
SYMBOL_SIZE = 10
#: Opacity of grid lines in the plots.
GRID_ALPHA = 0.3

#: Colours by meaning. Red always means "collides" (overlaps, residual, the reference answer,
#: invalid runs), green "certified", grey "obstacle" or "not examined".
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
    "ellipse": "#222222",
    "endpoint": "#000000",
    "seed": "#ffd400",
    "invalid": "#d62728",  # runs whose delivered path collides
    "uncertified": "#ff8c00",  # runs whose path passes the probes but not the certificate
    "refused": "#9e9e9e",
    "time": "#4a74b4",
    "ratio": "#7b7b7b",
    "secondary": "#555555",  # a second data series beside a coloured one
}

#: Certificate balls: a faint green disc with a darker rim (RGBA, the green of "certified").
BALL_FACE = (0.10, 0.59, 0.25, 0.10)
BALL_EDGE = (0.10, 0.59, 0.25, 0.55)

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

#: One hue per planner in the benchmark plots (no red, green, orange or grey: those are the
#: outcomes). An arm's motion validator is its line style: solid for OMPL's discrete check,
#: dashed for our certificate (``+cert``).
ARM_COLORS = {
    "CertifiedGCS": "#1f5fbf",
    "GCSStar": "#7b3fa0",
    "GCSRelaxation": "#b07cc6",
    "DrakeGCS": "#8c564b",
    "DrakeGCS-full": "#c49c94",
    "RRTConnect": "#17becf",
    "BITstar": "#bcbd22",
    "AITstar": "#e377c2",
}
_EXTRA_ARM_COLORS = ("#000000", "#4b6cb7", "#6b8e23", "#008b8b")


def arm_style(arm: str) -> dict[str, Any]:
    """Colour and line style of a planner arm (``"BITstar+cert"``: BIT*'s hue, dashed).

    Returns keyword arguments for ``Axes.plot``: ``color``, ``linestyle``.
    """
    planner, _, variant = arm.partition("+")
    color = ARM_COLORS.get(planner)
    if color is None:  # a stable hue for planners without one: by the name's bytes
        color = _EXTRA_ARM_COLORS[sum(planner.encode()) % len(_EXTRA_ARM_COLORS)]
    return {"color": color, "linestyle": "--" if variant == "cert" else "-"}


def region_colors(n: int) -> list[tuple[float, float, float, float]]:
    """RGBA colours of ``n`` regions, cycling through :data:`REGION_PALETTE`."""
    from matplotlib.colors import to_rgba

    return [to_rgba(REGION_PALETTE[i % len(REGION_PALETTE)]) for i in range(n)]


def new_figure(
    ncols: int, *, nrows: int = 1, width: float = 4.6, height: float = 5.3
) -> tuple[Any, list[Any]]:
    """A figure of ``nrows`` × ``ncols`` panels, each ``width`` × ``height`` inches.

    A bare :class:`matplotlib.figure.Figure` with its own Agg canvas and constrained layout;
    it is not registered with pyplot, so nothing has to close it.

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : list of matplotlib.axes.Axes
        The panels, row by row, left to right.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * ncols, height * nrows), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(nrows, ncols, k + 1) for k in range(nrows * ncols)]
    return fig, axes


def style_plot_axes(ax: Any, *, grid_axis: str = "both") -> None:
    """The look of a data plot's panel: small tick labels (minor ones of a log axis too) and a
    faint grid along ``grid_axis``."""
    ax.tick_params(which="both", labelsize=LABEL_SIZE)
    ax.grid(True, axis=grid_axis, alpha=GRID_ALPHA)


def log_axis(ax: Any, lo: float, hi: float, *, axis: str = "x", decades: float = 2.0) -> None:
    """A log ``axis`` ("x" or "y") showing ``[lo, hi]`` (> 0), widened about its geometric middle to
    at least ``decades`` decades, labelled at the powers of ten only (minor ticks unlabelled: on a
    short log axis matplotlib labels them, and they run into each other)."""
    from matplotlib.ticker import NullFormatter

    if not (0 < lo <= hi):
        raise ValueError(f"log axis limits must satisfy 0 < lo <= hi, got {lo}, {hi}")
    span = 10.0**decades
    if hi / lo < span:
        mid = (lo * hi) ** 0.5
        lo, hi = mid / span**0.5, mid * span**0.5
    getattr(ax, f"set_{axis}scale")("log")
    getattr(ax, f"set_{axis}lim")(lo, hi)
    getattr(ax, f"{axis}axis").set_minor_formatter(NullFormatter())


def legend_below(ax: Any, handles: Sequence[Any] | None = None, *, ncol: int = 1) -> list[str]:
    """A frameless legend under one panel (outside its axes, so it covers no data).

    ``handles`` defaults to the panel's labelled artists. Returns the legend's texts.
    """
    kw: dict[str, Any] = {
        "loc": "upper center",
        "bbox_to_anchor": (0.5, -0.11),
        "fontsize": LABEL_SIZE,
        "ncol": ncol,
        "frameon": False,
    }
    leg = ax.legend(handles=handles, **kw) if handles is not None else ax.legend(**kw)
    return [t.get_text() for t in leg.get_texts()]


def figure_legend(
    fig: Any,
    handles: Sequence[Any],
    labels: Sequence[str],
    *,
    ncol: int = 3,
    side: str = "center",
    edge: str = "lower",
) -> list[str]:
    """A frameless legend under (``edge="upper"``: above) the panels of ``fig``, outside every axes.

    ``side`` = ``"center"`` (under all panels), ``"left"`` or ``"right"`` (under the first or
    last panel: two legends of a two-panel figure, each under its panel). Returns the texts.
    """
    if edge not in ("lower", "upper"):
        raise ValueError(f"legend edge {edge!r}: 'lower' or 'upper'")
    leg = fig.legend(
        handles, labels, loc=f"outside {edge} {side}", fontsize=LABEL_SIZE, ncol=ncol, frameon=False
    )
    return [t.get_text() for t in leg.get_texts()]


def legend_overlaps(fig: Any) -> list[str]:
    """What the legends of ``fig`` cover: ``"<legend> over <what>"`` for every overlap.

    Renders ``fig`` and compares each legend's box (figure and axes legends) with the other
    legends, the plotting area of every panel and the visible box of every data artist (lines,
    patches, collections, images, texts) of every panel. An empty list: no legend covers data.
    """
    from matplotlib.transforms import Bbox

    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    out = []
    boxes = [leg.get_window_extent(renderer) for leg in legends]
    for k, leg in enumerate(legends):
        box = boxes[k]
        name = f"legend {k} ({', '.join(t.get_text() for t in leg.get_texts()[:2])}, ...)"
        out += [
            f"{name} over legend {j}" for j in range(k + 1, len(legends)) if box.overlaps(boxes[j])
        ]
        for i, ax in enumerate(fig.axes):
            panel = ax.get_window_extent(renderer)
            if box.overlaps(panel):
                out.append(f"{name} over panel {i}")
            for a in [*ax.lines, *ax.patches, *ax.collections, *ax.images, *ax.texts]:
                if not a.get_visible():
                    continue
                ext = a.get_window_extent(renderer)
                if a.get_clip_on():  # only the part inside the panel is drawn
                    ext = Bbox.intersection(ext, panel)
                if ext is not None and ext.width > 0 and ext.height > 0 and box.overlaps(ext):
                    out.append(f"{name} over {type(a).__name__} {a.get_gid() or a.get_label()!r}")
    return out


def tick_label_overlaps(fig: Any) -> list[str]:
    """Tick labels of ``fig`` that run into each other: ``"panel i x: 'a' / 'b'"`` per pair.

    Renders ``fig`` and compares the boxes of the visible, non-empty tick labels (major and
    minor) of each axis of each panel. An empty list: every label can be read.
    """
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    out = []
    for i, ax in enumerate(fig.axes):
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            labels = [
                t for t in axis.get_ticklabels(which="both") if t.get_visible() and t.get_text()
            ]
            boxes = [t.get_window_extent(renderer) for t in labels]
            for a in range(len(labels)):
                for b in range(a + 1, len(labels)):
                    if boxes[a].overlaps(boxes[b]):
                        out.append(
                            f"panel {i} {name}: {labels[a].get_text()!r} / {labels[b].get_text()!r}"
                        )
    return out


def save_figure(fig: Any, out_stem: str | os.PathLike) -> tuple[Path, Path]:
    """Write ``<stem>.png`` and ``<stem>.svg`` (creating the folder) and return both paths.

    The PNG is rendered at :data:`DPI` and quantized to a 256-colour palette: flat plots lose
    nothing visible and the file shrinks three- to fourfold. The SVG carries no date and a fixed
    hash salt, so the same figure gives the same bytes.
    """
    import matplotlib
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
    with matplotlib.rc_context({"svg.hashsalt": "ompl_gcscert"}):  # reproducible element ids
        fig.savefig(
            svg,
            metadata={"Date": None, "Creator": "ompl_gcscert"},
            bbox_inches="tight",
            pad_inches=0.06,
        )
    return png, svg
