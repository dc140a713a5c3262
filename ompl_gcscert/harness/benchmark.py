"""Head-to-head benchmarks inside OMPL's own harness, judged by one independent verifier.

A benchmark is a set of *jobs*, one per (query, planner arm). Each job runs ``ot.Benchmark`` on
one ``SimpleSetup`` with the scene's coal checker in a fresh process (``python -m
ompl_gcscert.harness.benchmark --job SPEC``) that ends with ``os._exit``: BIT*/AIT* crash at interpreter exit
and a crashing planner must cost one failed job, never the benchmark. Jobs fan out over any
``concurrent.futures.Executor`` (default: local processes, one per core). A job's log
(``jobs/<query>__<arm>.log``) holds one planner; the logs of a query's jobs are merged
(:func:`~ompl_gcscert.harness.arena.merge_logs`) into ``logs/<query>.log``, the one experiment of
that query with every arm in it, so Planner Arena compares them side by side. Arms that differ
only in the motion validator have distinct planner names: a sampling planner with the
certificate as its motion validator is logged as ``<OMPL name>+cert`` (``geometric_RRTConnect``
and ``geometric_RRTConnect+cert``).

Every run is judged after it ends (Benchmark's post-run event) by :func:`verify_path` on the path
a user gets: the raw output for the GCS planners, OMPL's simplified path for the sampling
planners (whose raw output is judged too). The verdict becomes run properties in the log. The
parent converts all logs into one Planner Arena SQLite database, adds our planners' anytime
curves to its ``progress`` table, and writes a markdown report and plots.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..planners.arms import ARMS, DRAKE_ARMS, EDGE_RESOLUTION, GCS_PLANNERS, check_drake_arms, drake_params, make_planner
from ..planners.base import PlannerBase
from ..planners.ompl_io import waypoints
from ..viz.plots import plot_benchmark
from .records import Query, RunRecord, record_from_json
from .report import summarize, write_report

log = logging.getLogger("ompl_gcscert")

#: What a sampling planner's name gets in logs when the certificate is its motion validator.
CERT_SUFFIX = "+cert"


@dataclass(frozen=True)
class JobSpec:
    """One job: a query, a planner arm, how many runs, and where to write."""

    scene: str
    library: str | None
    query: Query
    arm: str
    runs: int
    time_limit: float
    seed: int
    out_dir: str
    experiment: str
    probes: int = 2000
    planner_params: dict[str, str] = field(default_factory=dict)
    padding: float = 0.0  # safety margin (m) of the setup's checker, the certificate and the judge

    @property
    def stem(self) -> str:
        """File name stem of the job's outputs."""
        return f"{self.query.name}__{self.arm}".replace("/", "_").replace(" ", "_")


def _limit_memory(gb: float) -> None:
    """Cap this process's address space at ``gb`` GiB (``RLIMIT_AS``; 0: leave it)."""
    import resource

    if gb <= 0:
        return
    want = int(gb * 2**30)
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        want = min(want, hard)
    resource.setrlimit(resource.RLIMIT_AS, (want, hard))
    log.info("address space capped at %.1f GiB", want / 2**30)


def _memory_limit_gb() -> float:
    """This process's address-space cap in GiB (0: none)."""
    import resource

    soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    return 0.0 if soft == resource.RLIM_INFINITY else soft / 2**30


# ----------------------------------------------------------------------------------------------
# inside a job process


def run_job(spec: JobSpec) -> list[RunRecord]:
    """Run one job in this process: ``ot.Benchmark`` with a judging post-run event."""
    from ..certify.certificate import verify_path
    from ..regions.library import RegionLibrary
    from ..ompl import ob, og, ot, ou
    from ..scene import load_scene
    from ..certify.validators import make_setup

    planner_name, validator = ARMS[spec.arm]
    scene = load_scene(spec.scene)
    library = RegionLibrary.load(spec.library, scene) if spec.library else None
    ou.RNG.setSeed(spec.seed)
    ou.setLogLevel(ou.LOG_WARN)
    ss = make_setup(scene, validator=validator, resolution=EDGE_RESOLUTION, padding=spec.padding)
    si = ss.getSpaceInformation()
    space = ss.getStateSpace()
    start, goal = ob.State(space), ob.State(space)
    for i in range(scene.dim):
        start[i], goal[i] = float(spec.query.start[i]), float(spec.query.goal[i])
    ss.setStartAndGoalStates(start, goal)
    if planner_name in DRAKE_ARMS:
        dp = drake_params(planner_name, spec.time_limit)
        if dp.mode == "full":  # a full-graph solve can take many GB: fail as one run instead
            _limit_memory(dp.memory_limit_gb)
    planner = make_planner(planner_name, si, library, scene, spec.planner_params, spec.time_limit)
    is_gcs = planner_name in GCS_PLANNERS
    if validator == "certificate" and not is_gcs:  # its own name in logs and Planner Arena
        planner.setName(planner.getName() + CERT_SUFFIX)
    bench = ot.Benchmark(ss, spec.experiment)
    bench.addPlanner(planner)
    for key, val in (("scene", spec.scene), ("query", spec.query.name), ("arm", spec.arm), ("validator", validator)):
        bench.addExperimentParameter(key, "STRING", val)
    records: list[RunRecord] = []
    mv = ss.gcscert.motion_validator

    def pre(p: Any) -> None:
        if mv is not None:
            mv.reset_counters()

    def post(p: Any, run: Any) -> None:
        rec = RunRecord(spec.query.name, spec.arm, len(records))
        try:
            pdef = planner.getProblemDefinition()
            rec.time = float(run["time REAL"]) if "time REAL" in run else math.nan
            rec.solved = bool(pdef.hasExactSolution())
            if rec.solved:
                path = pdef.getSolutionPath()
                raw = waypoints(path, scene.dim)
                v_raw = verify_path(scene, raw, spec.probes, padding=spec.padding)
                rec.raw_certified = v_raw.certified
                verdict = v_raw
                if not is_gcs:  # what a SimpleSetup user gets: OMPL's simplified path
                    simp = og.PathGeometric(path)
                    og.PathSimplifier(si).simplify(simp, 1.0)
                    verdict = verify_path(scene, waypoints(simp, scene.dim), spec.probes, padding=spec.padding)
                rec.length = verdict.length
                rec.certified = verdict.certified
                rec.colliding_probes = verdict.colliding_probes
                rec.max_penetration_mm = verdict.max_penetration_mm
                rec.colliding_fraction = verdict.colliding_fraction
                rec.longest_colliding_share = verdict.longest_colliding_share
                if rec.certified:  # overwritten below by planners that know better (ours)
                    rec.time_to_first_certified = rec.time
            ours = isinstance(planner, PlannerBase)
            facts = planner.run_properties() if ours else {}
            for k, val in facts.items():
                run[k] = val
            if "time to first certified REAL" in facts:
                rec.time_to_first_certified = float(facts["time to first certified REAL"])
            if "claimed cost REAL" in facts:
                rec.claimed_cost = float(facts["claimed cost REAL"])
            rec.refused = not rec.solved
            rec.anytime = [tuple(x) for x in planner.anytime] if ours else []
            run["validator STRING"] = validator
            run["certified BOOLEAN"] = "1" if rec.certified else "0"
            run["raw certified BOOLEAN"] = "1" if rec.raw_certified else "0"
            run["colliding probes INTEGER"] = str(rec.colliding_probes)
            run["max penetration mm REAL"] = repr(rec.max_penetration_mm)
            run["colliding fraction REAL"] = repr(rec.colliding_fraction)
            run["longest colliding share REAL"] = repr(rec.longest_colliding_share)
            if planner_name in DRAKE_ARMS:
                import resource

                run["address space limit gb REAL"] = repr(_memory_limit_gb())
                # the job process's high-water mark so far (Linux: KiB): scene, library, Drake
                run["peak rss mb REAL"] = repr(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
            if mv is not None:
                n = mv.valid_motions + mv.invalid_motions
                run["valid segment fraction REAL"] = repr(mv.valid_motions / n if n else 0.0)
                run["certificate clearance queries INTEGER"] = str(mv.clearance_queries)
        except Exception as exc:  # noqa: BLE001 - an event that throws would abort the benchmark
            rec.error = f"judge failed: {exc}"
            log.error("judge failed:\n%s", traceback.format_exc())
        records.append(rec)

    bench.setPreRunEvent(ot.PreSetupEvent(pre))
    bench.setPostRunEvent(ot.PostSetupEvent(post))
    req = ot.Benchmark.Request(spec.time_limit, 4096.0, spec.runs)
    req.displayProgress = False
    req.saveConsoleOutput = False
    req.simplify = False
    bench.benchmark(req)
    out = Path(spec.out_dir)
    bench.saveResultsToFile(str(out / "jobs" / f"{spec.stem}.log"))
    while len(records) < spec.runs:  # runs that crashed inside C++ never reached the event
        records.append(RunRecord(spec.query.name, spec.arm, len(records), crashed=True, error="no post-run event"))
    return records


def _job_main(spec_path: str) -> None:
    """Entry of a job process: run, write the records as JSON, leave with os._exit."""
    from ..ompl import hard_exit

    rc = 0
    try:
        spec = _spec_from_json(json.loads(Path(spec_path).read_text()))
        records = run_job(spec)
        out = Path(spec.out_dir) / "jobs" / f"{spec.stem}.json"
        out.write_text(json.dumps([asdict(r) for r in records], default=_json_float))
    except Exception:  # noqa: BLE001
        traceback.print_exc()
        rc = 1
    hard_exit(rc)


def _json_float(o: Any) -> Any:
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o).__name__)


def _spec_from_json(d: dict[str, Any]) -> JobSpec:
    q = d.pop("query")
    return JobSpec(query=Query(q["name"], tuple(q["start"]), tuple(q["goal"])), **d)


# ----------------------------------------------------------------------------------------------
# in the parent


def launch_job(spec: JobSpec, timeout: float) -> list[RunRecord]:
    """Run ``spec`` in a fresh process; a crash or a hang becomes failed run records."""
    out = Path(spec.out_dir)
    spec_path = out / "jobs" / f"{spec.stem}.spec.json"
    spec_path.write_text(json.dumps(asdict(spec)))
    result = out / "jobs" / f"{spec.stem}.json"
    result.unlink(missing_ok=True)
    err = ""
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "ompl_gcscert.harness.benchmark", "--job", str(spec_path)],
            check=False, capture_output=True, text=True, timeout=timeout,
        )
        if proc.returncode != 0:
            err = f"job exited with status {proc.returncode}: {proc.stderr.strip().splitlines()[-1:] or ''}"
    except subprocess.TimeoutExpired:
        err = f"job exceeded {timeout:.0f} s"
    if result.is_file() and not err:
        return [record_from_json(r) for r in json.loads(result.read_text())]
    return [RunRecord(spec.query.name, spec.arm, i, crashed=True, error=err or "no result") for i in range(spec.runs)]


@dataclass
class BenchmarkResult:
    """All judged runs of a benchmark and where its files are."""

    records: list[RunRecord]
    out_dir: Path
    db: Path | None = None
    report: Path | None = None
    plots: list[Path] = field(default_factory=list)
    wall_time: float = 0.0


def run_benchmark(
    scene: str,
    library: str | None,
    queries: Sequence[Query],
    arms: Sequence[str],
    *,
    runs: int = 1,
    time_limit: float = 10.0,
    seed: int = 1,
    out_dir: str | os.PathLike = "results/benchmark",
    experiment: str = "gcscert",
    executor: Executor | None = None,
    progress: Callable[[int, int], None] | None = None,
    planner_params: dict[str, str] | None = None,
    probes: int = 2000,
    padding: float = 0.0,
) -> BenchmarkResult:
    """Run every (query, arm) job, merge logs into SQLite, write report and plots."""
    unknown = [a for a in arms if a not in ARMS]
    if unknown:
        raise ValueError(f"unknown planner arm(s) {unknown}; known: {', '.join(ARMS)}")
    if any(a in GCS_PLANNERS for a in arms) and not library:
        raise ValueError("the GCS planners need a region library")
    check_drake_arms(arms)
    if runs < 1 or time_limit <= 0:
        raise ValueError("runs must be >= 1 and the time limit > 0")
    t0 = time.perf_counter()
    out = Path(out_dir)
    for sub in ("logs", "jobs"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    specs = [
        JobSpec(scene, str(library) if library else None, q, arm, runs, time_limit, seed, str(out), experiment, probes,
                _arm_params(arm, planner_params, padding), padding)
        for q in queries for arm in arms
    ]
    timeout = 120.0 + runs * (time_limit * 3 + 60.0)
    own = executor is None
    executor = executor or ThreadPoolExecutor(max_workers=os.cpu_count() or 1)
    try:
        futures = [executor.submit(launch_job, s, timeout) for s in specs]
        records: list[RunRecord] = []
        for n, f in enumerate(futures):
            records.extend(f.result())
            if progress:
                progress(n + 1, len(futures))
    finally:
        if own:
            executor.shutdown()
    result = BenchmarkResult(records, out)
    result.db = _write_db(out, specs, records)
    label = Path(scene).stem if str(scene).endswith(".toml") else scene
    result.report = write_report(records, out / "report.md", title=f"{experiment}: {label}")
    if records:
        result.plots = list(plot_benchmark(summarize(records), out / "benchmark").files)
    (out / "runs.json").write_text(json.dumps([asdict(r) for r in records], default=_json_float, indent=0))
    result.wall_time = time.perf_counter() - t0
    return result


def _arm_params(arm: str, planner_params: dict[str, str] | None, padding: float) -> dict[str, str]:
    """CertifiedGCS's ``--param`` strings (with the run's padding unless given); none for others."""
    if ARMS[arm][0] != "CertifiedGCS":
        return {}
    out = dict(planner_params or {})
    if padding:
        out.setdefault("padding", repr(float(padding)))
    return out


def query_logs(out: Path, specs: Sequence[JobSpec]) -> list[Path]:
    """Merge each query's job logs into ``logs/<query>.log`` (one experiment per query, named
    ``<experiment>/<query>``, experiment properties ``scene`` and ``query``); the merged logs in
    query order (queries whose every job crashed have none)."""
    from .arena import merge_logs

    by_query: dict[str, list[JobSpec]] = {}
    for s in specs:
        by_query.setdefault(s.query.name, []).append(s)
    merged = []
    for qname, group in by_query.items():
        logs = [out / "jobs" / f"{s.stem}.log" for s in group]
        logs = [p for p in logs if p.is_file()]
        if not logs:
            continue
        first = group[0]
        target = out / "logs" / f"{_file_name(qname)}.log"
        name = "_".join(f"{first.experiment}/{qname}".split())  # OMPL's script keeps one word
        props = [("scene", "STRING", first.scene), ("query", "STRING", qname)]
        merged.append(merge_logs(logs, target, name=name, parameters=props))
    return merged


def _file_name(text: str) -> str:
    return text.replace("/", "_").replace(" ", "_")


def _write_db(out: Path, specs: Sequence[JobSpec], records: Sequence[RunRecord]) -> Path | None:
    from .arena import insert_progress, logs_to_sqlite

    logs = query_logs(out, specs)
    if not logs:
        return None
    db = out / "benchmark.db"
    logs_to_sqlite(logs, db)
    for spec in specs:
        for rec in records:
            if rec.query == spec.query.name and rec.arm == spec.arm and rec.anytime:
                try:
                    insert_progress(db, _experiment_id(db, spec), "geometric_" + ARMS[spec.arm][0], rec.run, rec.anytime)
                except ValueError as exc:
                    log.warning("progress of %s run %d not stored: %s", spec.stem, rec.run, exc)
    return db


def _experiment_id(db: Path, spec: JobSpec) -> int | None:
    """The experiment row of a job's query (one experiment per query)."""
    import sqlite3

    with sqlite3.connect(db) as con:
        cols = [r[1] for r in con.execute("PRAGMA table_info(experiments)")]
        if "query" in cols:
            sql = "SELECT id FROM experiments WHERE query = ?"
            row = con.execute(sql, (spec.query.name,)).fetchone()
            if row:
                return int(row[0])
    return None


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m ompl_gcscert.harness.benchmark --job SPEC`` (the job process)."""
    ap = argparse.ArgumentParser(prog="python -m ompl_gcscert.harness.benchmark")
    ap.add_argument("--job", required=True, help="job specification (JSON)")
    args = ap.parse_args(argv)
    _job_main(args.job)


if __name__ == "__main__":
    main()
