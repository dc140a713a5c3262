"""What a benchmark's judged runs say: paired comparisons, per-arm summaries, tables, the report.

Every comparison is *paired by query*. On each query the best certified cost is the shortest
path any arm delivered that the judge certified; an arm's *cost ratio* on the query is its
certified cost over that best (1 = the best any arm found; ∞ = the arm delivered no certified
answer). Medians run over the same queries for every arm — those some arm certified — with ∞
counted, so a median is finite only when the arm certified more than half of them; a median over
only the queries an arm happened to certify would compare different problems.

Times are per query too: the time to the first certified answer (∞ when none came) and the time
to the final answer (the run's solve time: when the planner returned, or gave up). Anytime arms
also get a curve: the median over queries of the cost ratio of the best certified answer held at
each moment.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..planners.arms import ARMS, GCS_PLANNERS
from .records import RunRecord

__all__ = [
    "ANYTIME_PLANNERS",
    "OUTCOMES",
    "AnytimeCurve",
    "ArmSummary",
    "anytime_curves",
    "best_certified_costs",
    "cost_ratio_table",
    "first_certified_time",
    "outcome",
    "summarize",
    "summary_table",
    "time_table",
    "write_report",
]

#: The outcome of a run, as the judge sees it: the delivered path certifies; it collides (a
#: probe found a collision); it is uncertified but every probe was clean (it comes closer than
#: the certificate's floor); no answer (refused, timed out or crashed).
OUTCOMES = ("certified", "colliding", "uncertified", "no answer")
#: Planners that improve their answer until the time limit (their runs use the whole budget).
ANYTIME_PLANNERS = ("CertifiedGCS", "BITstar", "ABITstar", "AITstar", "EITstar", "RRTstar")
#: Sample times of the anytime curves (log-spaced between the first answer and the last run).
CURVE_POINTS = 120


def outcome(r: RunRecord) -> str:
    """The judge's word for one run: one of :data:`OUTCOMES`."""
    if not r.solved:
        return "no answer"
    if r.certified:
        return "certified"
    return "colliding" if r.colliding_probes > 0 else "uncertified"


def planner_of(arm: str) -> str:
    """The planner of an arm (``"BITstar+cert"`` → ``"BITstar"``)."""
    return ARMS[arm][0] if arm in ARMS else arm.split("+")[0]


def _median(xs: Sequence[float]) -> float:
    """Median with ∞ counted (NaN dropped); ∞ for no value."""
    v = [x for x in xs if not math.isnan(x)]
    return float(np.median(v)) if v else math.inf


def best_certified_costs(records: Sequence[RunRecord]) -> dict[str, float]:
    """Per query (first-seen order): the shortest certified path of any arm (rad or m; ∞: none)."""
    best = {q: math.inf for q in dict.fromkeys(r.query for r in records)}
    for r in records:
        if r.certified and math.isfinite(r.length):
            best[r.query] = min(best[r.query], r.length)
    return best


def _ratio(r: RunRecord, best: float) -> float:
    """One run's certified cost over the query's best: ∞ when not certified, NaN when no best."""
    if not math.isfinite(best):
        return math.nan
    return r.length / best if r.certified and math.isfinite(r.length) else math.inf


def _query_ratio(runs: Sequence[RunRecord], best: float) -> float:
    """One arm's cost ratio on one query: the median over its runs (∞ counted; NaN: no best)."""
    if not math.isfinite(best):
        return math.nan
    return _median([_ratio(r, best) for r in runs]) if runs else math.inf


def first_certified_time(runs: Sequence[RunRecord]) -> float:
    """One arm's time to its first certified answer on one query (s; ∞: none came).

    GCS planners report it per run (the median over runs is taken, ∞ counted); the other
    planners return one answer per run, so it is the restart time: the summed run times, in run
    order, until the first run whose delivered path certifies.
    """
    rs = sorted(runs, key=lambda r: r.run)
    if not rs:
        return math.inf
    if planner_of(rs[0].arm) in GCS_PLANNERS:
        return _median([r.time_to_first_certified if r.certified else math.inf for r in rs])
    total = 0.0
    for r in rs:
        total += r.time if math.isfinite(r.time) else 0.0
        if r.certified:
            return total
    return math.inf


@dataclass(frozen=True)
class AnytimeCurve:
    """Median over queries of the best certified cost so far / the query's best, against time.

    ``measured`` is False for an anytime planner whose runs recorded no anytime data: then only
    its final answers are known, and :attr:`ratios` steps at each run's end.
    """

    arm: str
    times: tuple[float, ...]  # s since the solve began
    ratios: tuple[float, ...]  # ∞ where at most half of the queries have a certified answer yet
    measured: bool


@dataclass(frozen=True)
class ArmSummary:
    """One arm over the benchmark: run outcomes, and paired per-query cost ratios and times.

    Counts are of runs (one run per query: of queries). The per-query tuples follow
    :attr:`queries`, the same order for every arm of one summary.
    """

    arm: str
    runs: int
    solved: int
    certified: int
    invalid: int  # solved, but the delivered path fails verification
    colliding: int  # invalid with probe-confirmed collisions (the rest fail on razor-thin margins)
    refused: int  # no answer and no crash (refused or timed out)
    crashed: int
    queries: tuple[str, ...]
    certified_queries: int  # queries with at least one certified run
    cost_ratios: tuple[
        float, ...
    ]  # per query, median over runs; ∞: no certified run, NaN: no arm certified
    t_first_certified: tuple[float, ...]  # per query, s; ∞: never certified
    t_final: tuple[float, ...]  # per query, median solve time over runs, s
    cost_ratio_median: float  # over the queries some arm certified, ∞ counted
    t_first_certified_median: float  # over all queries, ∞ counted
    t_final_median: float
    anytime_planner: bool  # the planner is an anytime one (ANYTIME_PLANNERS)
    anytime: AnytimeCurve | None  # None: not an anytime arm

    @property
    def uncertified(self) -> int:
        """Runs whose path is uncertified although every probe was clean."""
        return self.invalid - self.colliding

    @property
    def no_answer(self) -> int:
        """Runs without an answer (refused, timed out or crashed)."""
        return self.runs - self.solved

    @property
    def outcome_counts(self) -> dict[str, int]:
        """Runs per outcome, in :data:`OUTCOMES` order."""
        return dict(
            zip(OUTCOMES, (self.certified, self.colliding, self.uncertified, self.no_answer))
        )

    @property
    def certified_query_share(self) -> float:
        """Share of the queries on which the arm delivered a certified answer."""
        return self.certified_queries / len(self.queries) if self.queries else 0.0


def summarize(records: Sequence[RunRecord]) -> list[ArmSummary]:
    """One :class:`ArmSummary` per arm (first-seen order), paired over the queries of records."""
    queries = tuple(dict.fromkeys(r.query for r in records))
    best = best_certified_costs(records)
    curves = anytime_curves(records)
    out = []
    for arm in dict.fromkeys(r.arm for r in records):
        rs = [r for r in records if r.arm == arm]
        by_q = {q: [r for r in rs if r.query == q] for q in queries}
        ratios = tuple(_query_ratio(by_q[q], best[q]) for q in queries)
        t_first = tuple(first_certified_time(by_q[q]) for q in queries)
        t_final = tuple(
            _median([r.time for r in by_q[q]]) if by_q[q] else math.inf for q in queries
        )
        out.append(
            ArmSummary(
                arm=arm,
                runs=len(rs),
                solved=sum(r.solved for r in rs),
                certified=sum(r.certified for r in rs),
                invalid=sum(r.solved and not r.certified for r in rs),
                colliding=sum(outcome(r) == "colliding" for r in rs),
                refused=sum(not r.solved and not r.crashed for r in rs),
                crashed=sum(r.crashed for r in rs),
                queries=queries,
                certified_queries=sum(any(r.certified for r in by_q[q]) for q in queries),
                cost_ratios=ratios,
                t_first_certified=t_first,
                t_final=t_final,
                cost_ratio_median=_median(ratios),
                t_first_certified_median=_median(t_first),
                t_final_median=_median(t_final),
                anytime_planner=planner_of(arm) in ANYTIME_PLANNERS or any(r.anytime for r in rs),
                anytime=curves.get(arm),
            )
        )
    return out


def _run_curve(r: RunRecord, best: float, grid: np.ndarray, measured: bool) -> np.ndarray:
    """Cost ratio of the best certified answer the run held at each grid time (∞: none yet).

    A run whose delivered path the judge rejects holds nothing; from the run's end on, the
    delivered (judged) cost counts.
    """
    out = np.full(len(grid), np.inf)
    if not (r.certified and math.isfinite(best) and math.isfinite(r.length)):
        return out
    if measured:
        for t, c in sorted(r.anytime):
            out = np.where(grid >= t, np.minimum(out, c / best), out)
    if math.isfinite(r.time):
        out = np.where(grid >= r.time, r.length / best, out)
    return out


def anytime_curves(
    records: Sequence[RunRecord], points: int = CURVE_POINTS
) -> dict[str, AnytimeCurve]:
    """The :class:`AnytimeCurve` of every anytime arm of ``records`` (one shared time grid).

    An arm is an anytime arm when its planner is in :data:`ANYTIME_PLANNERS` or a run of it
    recorded anytime data; per query the median over runs is taken, then the median over the
    queries some arm certified (∞ counted).
    """
    best = best_certified_costs(records)
    queries = [q for q, b in best.items() if math.isfinite(b)]
    arms = [
        a
        for a in dict.fromkeys(r.arm for r in records)
        if planner_of(a) in ANYTIME_PLANNERS or any(r.anytime for r in records if r.arm == a)
    ]
    if not queries or not arms:
        return {}
    starts = [t for r in records if r.arm in arms for t, _ in r.anytime if t > 0]
    starts += [r.time for r in records if r.arm in arms and r.certified and r.time > 0]
    ends = [r.time for r in records if r.arm in arms and math.isfinite(r.time)]
    if not starts or not ends:
        return {}
    lo, hi = max(min(starts) / 1.5, 1e-4), max(max(ends), min(starts) * 2)
    grid = np.geomspace(lo, hi, points)
    out = {}
    for arm in arms:
        rs = [r for r in records if r.arm == arm]
        measured = any(r.anytime for r in rs)
        per_query = []
        for q in queries:
            runs = [_run_curve(r, best[q], grid, measured) for r in rs if r.query == q]
            per_query.append(
                np.median(np.vstack(runs), axis=0) if runs else np.full(points, np.inf)
            )
        med = np.median(np.vstack(per_query), axis=0)
        out[arm] = AnytimeCurve(arm, tuple(map(float, grid)), tuple(map(float, med)), measured)
    return out


# ----------------------------------------------------------------------------------------------
# tables


def _fmt(x: float, spec: str = ".3f") -> str:
    return "—" if not math.isfinite(x) else format(x, spec)


def _fmt_time(x: float) -> str:
    if not math.isfinite(x):
        return "—"
    return f"{x:.3f}" if x < 10 else f"{x:.1f}"


def summary_table(records: Sequence[RunRecord]) -> str:
    """A markdown table of :func:`summarize`: outcomes, paired cost ratio, the two times."""
    head = (
        "planner",
        "certified queries",
        "certified",
        "colliding",
        "uncertified, probes clean",
        "no answer",
        "cost / best, median",
        "first certified (s), median",
        "final answer (s), median",
    )
    lines = ["| " + " | ".join(head) + " |", "| --- |" + " ---: |" * (len(head) - 1)]
    for s in summarize(records):
        none = f"{s.no_answer}" + (f" ({s.crashed} crashed)" if s.crashed else "")
        lines.append(
            f"| {s.arm} | {s.certified_queries}/{len(s.queries)} | {s.certified} | {s.colliding} | "
            f"{s.uncertified} | {none} | {_fmt(s.cost_ratio_median, '.2f')} | "
            f"{_fmt_time(s.t_first_certified_median)} | {_fmt_time(s.t_final_median)} |"
        )
    return "\n".join(lines)


def _cell(rs: Sequence[RunRecord], ratio: float) -> str:
    """One query × arm cell: the cost ratio, else the judge's word (and the deepest penetration)."""
    if not rs:
        return ""
    n_cert = sum(r.certified for r in rs)
    tail = f" ({n_cert}/{len(rs)})" if len(rs) > 1 else ""
    if n_cert:
        return _fmt(ratio, ".2f") + tail
    words = [outcome(r) for r in rs]
    word = max(set(words), key=words.count)
    if word == "colliding":
        word += f" {max(r.max_penetration_mm for r in rs):.1f} mm"
    return word + tail


def cost_ratio_table(records: Sequence[RunRecord]) -> str:
    """Per query: the best certified cost, and each arm's cost over it (or why it has none)."""
    summaries = summarize(records)
    best = best_certified_costs(records)
    arms = [s.arm for s in summaries]
    lines = [
        "| query | best certified cost | " + " | ".join(arms) + " |",
        "| --- | ---: |" + " ---: |" * len(arms),
    ]
    for k, q in enumerate(best):
        cells = [
            _cell([r for r in records if r.query == q and r.arm == s.arm], s.cost_ratios[k])
            for s in summaries
        ]
        lines.append(f"| {q} | {_fmt(best[q], '.4f')} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def time_table(records: Sequence[RunRecord]) -> str:
    """Per query and arm: time to the first certified answer / time to the final answer (s)."""
    summaries = summarize(records)
    arms = [s.arm for s in summaries]
    queries = summaries[0].queries if summaries else ()
    lines = ["| query | " + " | ".join(arms) + " |", "| --- |" + " ---: |" * len(arms)]
    for k, q in enumerate(queries):
        cells = [
            f"{_fmt_time(s.t_first_certified[k])} / {_fmt_time(s.t_final[k])}" for s in summaries
        ]
        lines.append(f"| {q} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_report(records: Sequence[RunRecord], path: Path, *, title: str = "benchmark") -> Path:
    """Markdown report: the paired summary, per-query cost ratios and times, failed runs."""
    summaries = summarize(records)
    n_best = sum(math.isfinite(b) for b in best_certified_costs(records).values())
    n_q = len(summaries[0].queries) if summaries else 0
    no_curve = [s.arm for s in summaries if s.anytime is not None and not s.anytime.measured]
    text = [
        f"# {title}",
        "",
        "Every delivered path judged by `verify_path` (2000 boolean probes + the continuous",
        "certificate). Outcomes are counts of runs: *certified*; *colliding* (a probe found a",
        "collision); *uncertified, probes clean* (every probe clean, but the path comes closer",
        "than the certificate's floor); *no answer* (refused, timed out or crashed).",
        "",
        "Paired by query: *cost / best* is an arm's certified cost over the best certified cost",
        f"any arm found on the same query; its median runs over the same {n_best} of {n_q} queries",
        "(those some arm certified) for every arm, a query without a certified answer counting ∞,",
        "so a median is finite only when the arm certified more than half of them.",
        "*First certified*: time to the first certified answer (the restart time over runs for",
        "planners that return one answer per run); *final answer*: the run's solve time, when the",
        "planner returned (anytime arms spend their whole budget). Times in seconds; — = never.",
        "",
        summary_table(records),
        "",
        "## Cost / best certified cost, per query",
        "",
        "A number is the arm's certified cost over the query's best (1.00 = the best); otherwise",
        "the judge's word for what it delivered (colliding: with the deepest penetration).",
        "",
        cost_ratio_table(records),
        "",
        "## Time to the first certified answer / to the final answer (s), per query",
        "",
        time_table(records),
        "",
    ]
    if no_curve:
        text += [
            "Anytime arms without anytime data (only their final answers are known): "
            + ", ".join(no_curve)
            + ".",
            "",
        ]
    errors = [r for r in records if r.error]
    if errors:
        text += (
            ["## Failed runs", ""]
            + [f"- {r.query} / {r.arm} run {r.run}: {r.error}" for r in errors]
            + [""]
        )
    path.write_text("\n".join(text))
    return path
