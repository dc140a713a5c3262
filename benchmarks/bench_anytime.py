"""The anytime curve: CertifiedGCS against the sampling planners with the certificate, and GCS*.

Run (from the repository root):

    PYTHONPATH=. .venv/bin/python benchmarks/bench_anytime.py [--scenes panda_shelf bimanual_shelf]
        [--limit 12] [--times 1 5 30] [--arms CertifiedGCS RRTConnect+cert BITstar+cert AITstar+cert
        GCSStar] [--jobs 2] [--out results/anytime] [--reuse [--rerun ARM ...]] [--plot docs/figures/anytime]
    PYTHONPATH=. .venv/bin/python benchmarks/bench_anytime.py --steps [--scenes ...] [--limit 12]
        [--time 5]
    flock LOCK env PYTHONPATH=. .venv/bin/python benchmarks/bench_anytime.py --first-answer
        [--scenes ...] [--times 1 30] [--jobs 1] [--out results/anytime_first]

The first form runs, per scene and time limit, OMPL Benchmark jobs (``run_benchmark``: one fresh
process per query and arm, every delivered path judged by ``verify_path``: the sampling planners'
paths after OMPL's simplifier, as their users get them) on ``--limit`` task queries spread over
the scene's grasp pairs, and prints

* per time limit the certified cost of every arm on every query, whether CertifiedGCS costs no
  more than every certified competitor, and the price of certification (CertifiedGCS's cost over
  GCS*'s claimed cost, where GCS* answers);
* the first answer: CertifiedGCS's median time and clearance queries to its first certified path
  (its runs at the shortest limit) against RRTConnect+cert's median time to its certified answer
  (its runs at the longest limit), both in fresh job processes;
* the anytime curve: median over the queries of the best certified cost by time t, CertifiedGCS
  from its recorded incumbents (run at the longest limit), the other arms from their runs at each
  limit;

and draws the curve (``--plot STEM``: ``STEM.png`` and ``STEM.svg`` in the project's style).
``--reuse`` reads the runs of an earlier call from ``--out`` (one folder per scene, limit and arm)
instead of running them again; ``--rerun ARM ...`` runs those arms again. ``--seed S`` (default
1) seeds OMPL's RNG in every job, which draws each run's planner seed: runs with other seeds (in
another ``--out``) show how much a median over 12 queries owes to the seeds.

``--first-answer`` runs only what the first answer needs, side by side (CertifiedGCS at the
shortest limit, RRTConnect+cert at the longest, one job at a time: run it under a lock that keeps
other timing runs off the machine) and prints that line.

``--steps`` measures what each post-processing step buys, in this process (CertifiedGCS in a
``SimpleSetup``): the median cost at ``--time`` with the steps switched on one after the other,
and the median gain booked to each step by the default configuration.
"""

from __future__ import annotations

import argparse
import json
import math
import sqlite3
import sys
import time
from pathlib import Path

import numpy as np

from ompl_gcscert.cli.benchmark import select_queries
from ompl_gcscert.harness.benchmark import run_benchmark
from ompl_gcscert.harness.records import RunRecord, record_from_json
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.scene import load_scene

OURS = "CertifiedGCS"
SAMPLING = ("RRTConnect+cert", "BITstar+cert", "AITstar+cert")
REFERENCE = "GCSStar"
ARMS = (OURS, *SAMPLING, REFERENCE)
#: the curve of CertifiedGCS's recorded incumbents
ANYTIME = OURS + " (anytime)"
#: the time grid of that curve (s)
GRID = (0.05, 0.1, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0)


# -- running ----------------------------------------------------------------------------------


def run_scene(
    scene_name: str,
    limit: int,
    times: list[float],
    arms: list[str],
    out: Path,
    jobs: int,
    reuse: bool,
    params: dict[str, str],
    rerun: list[str],
    seed: int = 1,
) -> dict[float, tuple[list[RunRecord], dict]]:
    """Run (or read back) every time limit's benchmark of one scene, one folder per arm: records
    and run rows (``--reuse`` reads an arm's earlier runs unless it is in ``rerun``; ``seed``:
    OMPL's RNG seed in every job, which draws the planners' seeds)."""
    from concurrent.futures import ThreadPoolExecutor

    scene = load_scene(scene_name)
    lib = RegionLibrary.load(scene.default_library, scene)
    queries = select_queries(scene, lib, "grasp", limit)
    res = {}
    for T in times:
        records: list[RunRecord] = []
        rows: dict = {}
        for arm in arms:
            where = out / scene_name / f"t{T:g}" / arm.replace("+", "_")
            runs = where / "runs.json"
            if not (reuse and runs.is_file() and arm not in rerun):
                t0 = time.perf_counter()
                with ThreadPoolExecutor(max_workers=jobs) as ex:
                    run_benchmark(
                        scene_name,
                        str(lib.path),
                        queries,
                        [arm],
                        runs=1,
                        time_limit=T,
                        seed=seed,
                        out_dir=where,
                        experiment=f"anytime {scene_name} {T:g}s",
                        executor=ex,
                        planner_params=params if arm == OURS else None,
                    )
                print(
                    f"  [{scene_name} {T:g} s {arm}: {len(queries)} queries in "
                    f"{time.perf_counter() - t0:.0f} s]",
                    file=sys.stderr,
                    flush=True,
                )
            records.extend(record_from_json(r) for r in json.loads(runs.read_text()))
            rows.update(run_rows(where / "benchmark.db", arm))
        res[T] = (records, rows)
    return res


def run_rows(db: Path, arm: str) -> dict[tuple[str, str], dict]:
    """``(query, arm) -> run row`` (every run property, by column name) of the benchmark database
    of one arm's folder (its Planner Arena database: one experiment per query)."""
    if not db.is_file():
        return {}
    with sqlite3.connect(db) as con:
        con.row_factory = sqlite3.Row
        rows = con.execute(
            "SELECT e.query AS q, r.* FROM runs r JOIN experiments e ON r.experimentid = e.id"
        ).fetchall()
    return {(r["q"], arm): dict(r) for r in rows}


# -- tables -----------------------------------------------------------------------------------


def certified_cost(rec: RunRecord | None) -> float:
    """The judged length of a certified delivered path, else inf."""
    return (
        rec.length if rec is not None and rec.certified and math.isfinite(rec.length) else math.inf
    )


def fmt(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{x:.3f}"


def per_query_table(
    scene_name: str, T: float, records: list[RunRecord], arms: list[str]
) -> list[str]:
    """Markdown rows: the certified cost of every arm per query, and who CertifiedGCS beats."""
    by = {(r.query, r.arm): r for r in records}
    queries = list(dict.fromkeys(r.query for r in records))
    comp = [a for a in arms if a != OURS]
    head = ["query", *arms, "ours ≤ all certified"]
    lines = [
        (
            f"\n{scene_name}, {T:g} s: certified cost per query (— none; GCS* in brackets: claimed, "
            "its answer fails the judge)"
        ),
        "| " + " | ".join(head) + " |",
        "| " + " | ".join(["---"] + ["---:"] * (len(head) - 1)) + " |",
    ]
    wins = 0
    for q in queries:
        ours = certified_cost(by.get((q, OURS)))
        cells = [q]
        best_other = math.inf
        for a in arms:
            rec = by.get((q, a))
            c = certified_cost(rec)
            if a != OURS:
                best_other = min(best_other, c)
            if a == REFERENCE and rec is not None and rec.solved and not rec.certified:
                cells.append(f"({fmt(rec.length)})")
            else:
                cells.append(fmt(c))
        ok = math.isfinite(ours) and ours <= best_other + 1e-9
        wins += ok
        cells.append(
            "yes"
            if ok
            else (
                "no answer"
                if not math.isfinite(ours)
                else f"no (+{100 * (ours / best_other - 1):.1f} %)"
            )
        )
        lines.append("| " + " | ".join(cells) + " |")
    lines.append(
        f"CertifiedGCS costs no more than every certified competitor ({', '.join(comp)}) on "
        f"{wins} of {len(queries)} queries."
    )
    return lines


def price_of_certification(records: list[RunRecord]) -> tuple[float, int]:
    """Median of CertifiedGCS's cost over GCS*'s claimed cost (where GCS* answered), and count."""
    by = {(r.query, r.arm): r for r in records}
    ratios = []
    for (q, a), rec in by.items():
        if a != REFERENCE or not rec.solved or not math.isfinite(rec.length):
            continue
        ours = certified_cost(by.get((q, OURS)))
        if math.isfinite(ours):
            ratios.append(ours / rec.length)
    return (float(np.median(ratios)) if ratios else math.nan), len(ratios)


def first_answer(res: dict[float, tuple[list[RunRecord], dict]]) -> tuple[float, float, float, int]:
    """Medians over the queries, in fresh job processes: CertifiedGCS's time and clearance queries
    to its first certified path (its runs at the shortest limit), RRTConnect+cert's time to its
    certified answer (its runs at the longest limit; inf where it has none), and the number of
    queries."""
    shortest, longest = res[min(res)], res[max(res)]
    ours = [r for r in shortest[0] if r.arm == OURS]
    t_ours = [r.time_to_first_certified for r in ours]
    q_ours = [shortest[1].get((r.query, OURS), {}).get("clearance_queries_to_first") for r in ours]
    q_ours = [x for x in q_ours if x is not None and x >= 0]
    rrt = [
        r.time_to_first_certified if r.certified else math.inf
        for r in longest[0]
        if r.arm == "RRTConnect+cert"
    ]
    med = lambda xs: float(np.median(xs)) if xs else math.nan
    return med(t_ours), med(q_ours), med(rrt), len(ours)


# -- the anytime curve ------------------------------------------------------------------------


def best_by(trace: list[tuple[float, float]], t: float) -> float:
    """The best cost of an anytime trace by time ``t`` (inf before its first point)."""
    c = math.inf
    for s, v in trace:
        if s <= t:
            c = min(c, v)
    return c


def curves(
    res: dict[float, tuple[list[RunRecord], dict]], arms: list[str]
) -> dict[str, list[tuple[float, float]]]:
    """``arm -> [(t, median certified cost by t)]`` over the queries: every arm at the time limits
    (its answer at each limit), and ``CertifiedGCS (anytime)`` on :data:`GRID` from the incumbents
    its runs at the longest limit recorded."""
    times = sorted(res)
    longest = res[times[-1]][0]
    queries = list(dict.fromkeys(r.query for r in longest))
    out: dict[str, list[tuple[float, float]]] = {}
    for a in arms:
        pts = []
        for T in times:
            by = {r.query: r for r in res[T][0] if r.arm == a}
            pts.append((T, float(np.median([certified_cost(by.get(q)) for q in queries]))))
        out[a] = pts
    ours = {r.query: r for r in longest if r.arm == OURS}
    if ours:
        pts = []
        for t in [g for g in GRID if g <= times[-1]]:
            vals = [
                best_by(ours[q].anytime, t) if q in ours and ours[q].certified else math.inf
                for q in queries
            ]
            pts.append((t, float(np.median(vals))))
        out[ANYTIME] = pts
    return out


def plot_curves(
    all_curves: dict[str, dict[str, list[tuple[float, float]]]], stem: str
) -> list[Path]:
    """The anytime curves, one panel per scene, in the project's style (PNG + SVG)."""
    from ompl_gcscert.viz.style import (
        COLORS,
        TITLE_SIZE,
        figure_legend,
        new_figure,
        save_figure,
        style_plot_axes,
    )

    colors = {
        OURS: COLORS["certified"],
        ANYTIME: COLORS["certified"],
        "RRTConnect+cert": COLORS["time"],
        "BITstar+cert": "#9467bd",
        "AITstar+cert": "#8c564b",
    }
    fig, axes = new_figure(len(all_curves), width=4.6, height=3.6)
    handles, labels = {}, {}
    for ax, (scene_name, cs) in zip(axes, all_curves.items()):
        for name, pts in cs.items():
            if name not in colors:  # GCS*: its certified answers are too few for a median
                continue
            xs = [t for t, c in pts if math.isfinite(c)]
            ys = [c for t, c in pts if math.isfinite(c)]
            if not xs:
                continue
            style = {"color": colors[name], "lw": 1.6}
            if name == ANYTIME:
                (h,) = ax.step(xs, ys, where="post", **style)
            elif name == OURS:
                (h,) = ax.plot(xs, ys, "o", ms=6, mfc="white", **style)
            else:
                (h,) = ax.plot(xs, ys, "o--", ms=4, **style)
            handles[name] = h
            labels[name] = {
                OURS: "CertifiedGCS (answer at each limit)",
                ANYTIME: "CertifiedGCS (best certified path by time t)",
            }.get(name, name)
        ax.set_xscale("log")
        ax.set_xlabel("time limit / time since the solve began (s)")
        ax.set_ylabel("median certified cost over the queries (rad)")
        ax.set_title(scene_name, fontsize=TITLE_SIZE)
        style_plot_axes(ax)
    figure_legend(fig, list(handles.values()), list(labels.values()), ncol=3)
    return list(save_figure(fig, stem))


# -- what each step buys ------------------------------------------------------------------------

#: configurations that switch the post-processing steps on one after the other
STEPS = (
    ("polish only (the paper)", {"shortcut": "false"}),
    ("+ shortcuts", {"cut_corners": "false", "repolish": "false"}),
    ("+ corner cuts", {"repolish": "false", "direct_route": "0"}),
    ("+ re-polish", {"direct_route": "0"}),
    ("+ direct route (default)", {}),
    ("+ OMPL PathSimplifier", {"ompl_simplifier": "true"}),
)


_SEEDED: list[bool] = []


def steps(scene_name: str, limit: int, T: float) -> None:
    """Median cost at ``T`` with the steps on one after the other; the default's gains by step."""
    from ompl_gcscert.certify.validators import make_setup
    from ompl_gcscert.ompl import ob, ou
    from ompl_gcscert.planners.certified import CertifiedGCS
    from ompl_gcscert.planners.params import PlannerParams

    ou.setLogLevel(ou.LOG_WARN)
    if not _SEEDED:
        ou.RNG.setSeed(1)
        _SEEDED.append(True)
    scene = load_scene(scene_name)
    lib = RegionLibrary.load(scene.default_library, scene)
    queries = select_queries(scene, lib, "grasp", limit)
    print(f"\n{scene_name}: {len(queries)} task queries, {T:g} s each, one process")
    print("| configuration | median cost | cost sum | median time to first (s) |")
    print("| --- | ---: | ---: | ---: |")
    gains: dict[str, list[float]] = {}
    for label, kw in STEPS:  # OMPL's RNG (the simplifier's moves): seeded once per process
        ss = make_setup(scene, "certificate")
        planner = CertifiedGCS(ss.getSpaceInformation(), lib, scene, PlannerParams.from_strings(kw))
        ss.setPlanner(planner)
        ss.setup()
        costs, firsts = [], []
        for q in queries:
            a, b = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
            for i in range(scene.dim):
                a[i], b[i] = q.start[i], q.goal[i]
            planner.clearQuery()
            ss.getProblemDefinition().clearSolutionPaths()
            ss.setStartAndGoalStates(a, b)
            ss.solve(T)
            rep = planner.last_result
            costs.append(rep.cost if rep is not None else math.inf)
            firsts.append(rep.time_to_first if rep is not None else math.inf)
            if not kw and rep is not None:
                for k, v in rep.gains.items():
                    gains.setdefault(k, []).append(v)
        print(
            f"| {label} | {np.median(costs):.3f} | {np.sum(costs):.3f} | {np.median(firsts):.3f} |",
            flush=True,
        )
    print(
        "\nmedian gain by step in the default configuration (rad), and its total over the queries:"
    )
    for k, v in gains.items():
        print(f"  {k:12s} median {np.median(v):.3f}, total {np.sum(v):.3f}")


# -- main ---------------------------------------------------------------------------------------


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=["panda_shelf", "bimanual_shelf"])
    ap.add_argument(
        "--limit", type=int, default=12, help="task queries per scene (spread over the grasp pairs)"
    )
    ap.add_argument(
        "--times", nargs="*", type=float, default=[1.0, 5.0, 30.0], help="time limits (s)"
    )
    ap.add_argument("--arms", nargs="*", default=list(ARMS))
    ap.add_argument("--jobs", type=int, default=2, help="parallel job processes")
    ap.add_argument("--out", type=Path, default=Path("results/anytime"))
    ap.add_argument("--reuse", action="store_true", help="read runs of an earlier call from --out")
    ap.add_argument(
        "--rerun", nargs="*", default=[], metavar="ARM", help="with --reuse: run these arms again"
    )
    ap.add_argument(
        "--plot", default=None, metavar="STEM", help="write the curve to STEM.png / STEM.svg"
    )
    ap.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE", help="CertifiedGCS parameter"
    )
    ap.add_argument(
        "--steps", action="store_true", help="measure what each post-processing step buys"
    )
    ap.add_argument("--time", type=float, default=5.0, help="time per query of --steps (s)")
    ap.add_argument(
        "--seed",
        type=int,
        default=1,
        help="OMPL's RNG seed in every job (it draws the planners' seeds; OMPL ignores 0)",
    )
    ap.add_argument(
        "--first-answer",
        action="store_true",
        help="only the first answer, side by side (run under flock): CertifiedGCS at the shortest "
        "limit, RRTConnect+cert at the longest",
    )
    args = ap.parse_args()
    if args.steps:
        for s in args.scenes:
            steps(s, args.limit, args.time)
        return
    params = dict(p.split("=", 1) for p in args.param)
    if args.first_answer:
        lo, hi = min(args.times), max(args.times)
        for s in args.scenes:
            run = lambda T, arm, s=s: run_scene(
                s, args.limit, [T], [arm], args.out, args.jobs, args.reuse, params, args.rerun,
                args.seed,
            )[T]
            t1, q1, rrt, n = first_answer({lo: run(lo, OURS), hi: run(hi, "RRTConnect+cert")})
            print(
                f"{s}: first certified answer, median over {n} queries in fresh job processes: "
                f"CertifiedGCS {t1:.3f} s ({q1:.0f} clearance queries; its runs at {lo:g} s), "
                f"RRTConnect+cert {fmt(rrt)} s (its runs at {hi:g} s); ratio of medians "
                f"{rrt / t1 if t1 > 0 else math.nan:.0f}x",
                flush=True,
            )
        return
    all_curves = {}
    for s in args.scenes:
        res = run_scene(
            s,
            args.limit,
            sorted(args.times),
            args.arms,
            args.out,
            args.jobs,
            args.reuse,
            params,
            args.rerun,
            args.seed,
        )
        for T, (records, _rows) in sorted(res.items()):
            print("\n".join(per_query_table(s, T, records, args.arms)))
            price, n = price_of_certification(records)
            print(
                f"price of certification (CertifiedGCS / GCS* claimed, median over {n} queries GCS* "
                f"answered): {price:.3f}"
            )
        if OURS in args.arms and "RRTConnect+cert" in args.arms:
            t1, q1, rrt, n = first_answer(res)
            print(
                f"\n{s}: first certified answer, median over {n} queries in fresh job processes: "
                f"CertifiedGCS {t1:.3f} s ({q1:.0f} clearance queries; its runs at {min(res):g} s), "
                f"RRTConnect+cert {fmt(rrt)} s (its runs at {max(res):g} s); ratio of medians "
                f"{rrt / t1 if t1 > 0 else math.nan:.0f}x"
            )
        cs = curves(res, args.arms)
        all_curves[s] = cs
        limits = [t for t, _ in cs[args.arms[0]]]
        print(
            f"\n{s}: median certified cost over the queries at each time limit (— : most queries "
            "have no certified answer)"
        )
        print("| arm | " + " | ".join(f"{t:g} s" for t in limits) + " |")
        print("| --- |" + " ---: |" * len(limits))
        for name in args.arms:
            print(f"| {name} | " + " | ".join(fmt(c) for _, c in cs[name]) + " |")
        if ANYTIME in cs:
            print(
                f"\n{s}: CertifiedGCS's anytime curve (its runs at {limits[-1]:g} s), median best "
                "certified cost by time t"
            )
            print("| t | " + " | ".join(f"{t:g} s" for t, _ in cs[ANYTIME]) + " |")
            print("| --- |" + " ---: |" * len(cs[ANYTIME]))
            print("| cost | " + " | ".join(fmt(c) for _, c in cs[ANYTIME]) + " |")
    if args.plot:
        files = plot_curves(all_curves, args.plot)
        print("\nplot: " + ", ".join(str(f) for f in files))


if __name__ == "__main__":
    main()
