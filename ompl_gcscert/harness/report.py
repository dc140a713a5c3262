"""What a benchmark's judged runs say: per-arm summaries, tables and the markdown report."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..planners.arms import GCS_PLANNERS
from .records import RunRecord

__all__ = ["ArmSummary", "first_certified_times", "query_table", "summarize", "summary_table", "write_report"]


def _median(xs: Sequence[float], *, keep_inf: bool = False) -> float:
    """Median of the finite values, or (``keep_inf``) of all, where inf means 'never'."""
    xs = [x for x in xs if (keep_inf and not math.isnan(x)) or math.isfinite(x)]
    return float(np.median(xs)) if xs else math.inf


@dataclass(frozen=True)
class ArmSummary:
    """Aggregate of one planner arm over all its runs."""

    arm: str
    runs: int
    solved: int
    certified: int
    invalid: int  # solved, but the delivered path fails verification
    colliding: int  # invalid with probe-confirmed collisions (the rest fail on razor-thin margins)
    refused: int
    crashed: int
    time_median: float
    t_first_certified_median: float
    cost_median: float


def summarize(records: Sequence[RunRecord]) -> list[ArmSummary]:
    """One :class:`ArmSummary` per arm, in first-seen order."""
    arms = list(dict.fromkeys(r.arm for r in records))
    out = []
    for arm in arms:
        rs = [r for r in records if r.arm == arm]
        out.append(ArmSummary(
            arm, len(rs), sum(r.solved for r in rs), sum(r.certified for r in rs),
            sum(r.solved and not r.certified for r in rs), sum(r.solved and r.colliding_probes > 0 for r in rs),
            sum(r.refused and not r.crashed for r in rs),
            sum(r.crashed for r in rs), _median([r.time for r in rs]),
            _median(first_certified_times(rs), keep_inf=True), _median([r.length for r in rs if r.certified]),
        ))
    return out


def first_certified_times(records: Sequence[RunRecord]) -> list[float]:
    """Per query: time to the first certified answer.

    GCS planners report it per run; for sampling planners it is the restart time: the summed run
    times (in seed order) until the first run whose delivered path certifies (inf if none does).
    """
    out = []
    for q in dict.fromkeys(r.query for r in records):
        rs = sorted((r for r in records if r.query == q), key=lambda r: r.run)
        if rs and rs[0].arm.split("+")[0] in GCS_PLANNERS:
            out.extend(r.time_to_first_certified for r in rs)
            continue
        total = 0.0
        found = math.inf
        for r in rs:
            total += r.time if math.isfinite(r.time) else 0.0
            if r.certified:
                found = total
                break
        out.append(found)
    return out


def _fmt(x: float, spec: str = ".3f") -> str:
    return "—" if not math.isfinite(x) else format(x, spec)


def summary_table(records: Sequence[RunRecord]) -> str:
    """A markdown table of :func:`summarize`."""
    lines = [
        "| planner | runs | solved | certified | invalid (colliding) | refused | crashed | median time (s) | first certified (s) | median certified cost |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for s in summarize(records):
        lines.append(
            f"| {s.arm} | {s.runs} | {s.solved} | {s.certified} | {s.invalid} ({s.colliding}) | {s.refused} | {s.crashed} | "
            f"{_fmt(s.time_median)} | {_fmt(s.t_first_certified_median)} | {_fmt(s.cost_median, '.4f')} |"
        )
    return "\n".join(lines)


def query_table(records: Sequence[RunRecord]) -> str:
    """Per query and arm: certified/solved runs, deepest penetration, delivered cost."""
    lines = ["| query | planner | certified / solved | max penetration (mm) | median cost |", "| --- | --- | ---: | ---: | ---: |"]
    for q in dict.fromkeys(r.query for r in records):
        for arm in dict.fromkeys(r.arm for r in records):
            rs = [r for r in records if r.query == q and r.arm == arm]
            if not rs:
                continue
            depth = max((r.max_penetration_mm for r in rs), default=0.0)
            lines.append(f"| {q} | {arm} | {sum(r.certified for r in rs)} / {sum(r.solved for r in rs)} | {depth:.1f} | {_fmt(_median([r.length for r in rs if r.solved]), '.4f')} |")
    return "\n".join(lines)


def write_report(records: Sequence[RunRecord], path: Path, *, title: str = "benchmark") -> Path:
    """Markdown report: the summary, then per-query rows."""
    text = [f"# {title}", "", "Every delivered path judged by `verify_path` (2000 boolean probes + the continuous certificate).",
            "*invalid* = reported solved but the delivered path fails verification; in brackets those with",
            "probe-confirmed collisions (the others pass every probe but come closer than the certificate's floor).", "",
            summary_table(records), "", "## Per query", "", query_table(records), ""]
    errors = [r for r in records if r.error]
    if errors:
        text += ["## Failed runs", ""] + [f"- {r.query} / {r.arm} run {r.run}: {r.error}" for r in errors] + [""]
    path.write_text("\n".join(text))
    return path
