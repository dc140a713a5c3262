"""Head-to-head benchmarks inside OMPL's own harness, judged by one independent verifier.

A benchmark is a set of *jobs*, one per (query, planner arm). Each job runs ``ot.Benchmark`` on
one ``SimpleSetup`` with the scene's coal checker in a fresh process (``python -m
ompl_gcscert.harness.benchmark --job SPEC``), in a temporary directory of the machine that runs
it, and ends with ``os._exit``: BIT*/AIT* crash at interpreter exit and a crashing planner must
cost one failed job, never the benchmark. Jobs fan out over any ``concurrent.futures.Executor``
(default: local processes, one per core) or a ``dask.distributed.Client``
(:mod:`~ompl_gcscert.harness.cluster`): a job returns its judged runs *and* its OMPL log text
(:class:`JobResult`), and the client alone writes files, so no filesystem need be shared. A job
log (``jobs/<query>__<arm>.log``) holds one planner; the logs of a query's jobs are merged
(:func:`~ompl_gcscert.harness.arena.merge_logs`) into ``logs/<query>.log``, the one experiment of
that query with every arm in it, so Planner Arena compares them side by side. Arms that differ
only in the motion validator have distinct planner names: a sampling planner with the
certificate as its motion validator is logged as ``<OMPL name>+cert`` (``geometric_RRTConnect``
and ``geometric_RRTConnect+cert``).

Every run is judged after it ends (Benchmark's post-run event) by :func:`verify_path` on the path
a user gets: the raw output for the GCS planners, OMPL's simplified path for the sampling
planners (whose raw output is judged too). The verdict becomes run properties in the log. The
client converts all logs into one Planner Arena SQLite database, adds our planners' anytime
curves to its ``progress`` table, and writes a markdown report and plots. Finished jobs are kept
in ``jobs/<query>__<arm>.json`` (runs, log text, key): ``resume=True`` takes those whose key —
the job's specification and the code version — matches and runs only the rest.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..planners.arms import (
    ARMS,
    DRAKE_ARMS,
    EDGE_RESOLUTION,
    GCS_PLANNERS,
    check_drake_arms,
    drake_params,
    make_planner,
)
from ..planners.base import PlannerBase
from ..planners.ompl_io import waypoints
from ..progress import Progress
from ..viz.plots import plot_benchmark
from .cluster import (
    JobRefused,
    Lost,
    ResultStore,
    as_executor,
    code_version,
    fan_out,
    file_hash,
    is_dask_client,
    job_key,
    library_file,
    share,
)
from .cluster import host as cluster_host
from .records import Query, RunRecord, record_from_json
from .report import summarize, write_report

log = logging.getLogger("ompl_gcscert")

#: What a sampling planner's name gets in logs when the certificate is its motion validator.
CERT_SUFFIX = "+cert"


@dataclass(frozen=True)
class JobSpec:
    """One job: a query, a planner arm, how many runs, and where the job process writes.

    ``scene`` and ``library`` are named as on the client (a path or a shipped name); the hashes
    let another machine find the same files (:class:`~ompl_gcscert.scene.identity.SceneIdentity`,
    the library by path or beside the scene) and refuse other ones; ``code`` is the client's
    :func:`~ompl_gcscert.harness.cluster.code_version` (empty: none of these checks). ``out_dir``
    is the job process's own folder (a temporary one on the worker; empty in what the client
    submits).
    """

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
    scene_hash: str = ""
    library_hash: str = ""
    code: str = ""
    scene_changes: list = field(default_factory=list)  # Scene.changes applied to the loaded scene
    stale_library: bool = False  # use the library with the changed scene on purpose (used_with)

    @property
    def stem(self) -> str:
        """File name stem of the job's outputs."""
        return f"{self.query.name}__{self.arm}".replace("/", "_").replace(" ", "_")

    @property
    def key(self) -> str:
        """What decides the job's result, hashed (:func:`~ompl_gcscert.harness.cluster.job_key`):
        every field but the output folder, the library by its hash, and the code version."""
        d = asdict(self)
        d["out_dir"] = None
        if self.library_hash:
            d["library"] = None
        return job_key(d)


@dataclass
class JobResult:
    """What a job sends back to the client: its judged runs and its OMPL log, nothing on disk.

    ``log`` is the text ``ot.Benchmark`` wrote (empty when the job process died before);
    ``status`` the job process's exit status (``None``: killed at its time-out); ``host`` where
    it ran; ``wall_time`` the job's seconds there, process start to exit.
    """

    key: str
    stem: str
    records: list[RunRecord]
    log: str = ""
    status: int | None = 0
    error: str = ""
    host: str = ""
    wall_time: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """The JSON form (the resume store's payload)."""
        d = asdict(self)
        d["records"] = [asdict(r) for r in self.records]
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> JobResult:
        """A result from :meth:`to_json`'s form."""
        names = ("key", "stem", "log", "status", "error", "host", "wall_time")
        fields = {k: d[k] for k in names if k in d}
        return cls(records=[record_from_json(dict(r)) for r in d["records"]], **fields)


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
    from ..certify.validators import make_setup
    from ..ompl import ob, og, ot, ou
    from ..regions.library import RegionLibrary
    from ..scene import load_scene
    from ..scene.identity import SceneIdentity

    planner_name, validator = ARMS[spec.arm]
    if spec.code and spec.code != code_version():
        raise JobRefused(
            f"this machine runs ompl_gcscert {code_version()}, the client {spec.code}: "
            "install the same version of the package on every worker"
        )
    if spec.scene_hash:  # found by path or shipped name, checked against the client's geometry
        base = SceneIdentity(spec.scene, spec.scene_hash).load()
    else:
        base = load_scene(spec.scene)
    scene = base.apply_changes(spec.scene_changes)
    library = None
    if spec.library:  # a stale library is loaded for the scene it was built for, then used_with
        library = RegionLibrary.load(job_library(spec, base), None if spec.stale_library else scene)
        if spec.stale_library:
            library = library.used_with(scene)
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


def job_library(spec: JobSpec, scene: Any) -> str:
    """The job's library file on this machine (:func:`~ompl_gcscert.harness.cluster.library_file`:
    the client's path, else the file of that name beside the scene, with the client's hash)."""
    assert spec.library
    return library_file(spec.library, spec.library_hash, scene)


#: Exit status of a job process that refuses its job (another scene, library or code here).
REFUSED = 3
#: Exit statuses of a job process stopped by a signal sent to everything (Ctrl-C, kill, hang-up):
#: an interruption, not the job's result, so it is not kept for ``resume``.
INTERRUPTED = (-2, -15, -1)


def _job_main(spec_path: str, parent: int | None = None) -> None:
    """Entry of a job process: run, write the records as JSON, leave with os._exit.

    With ``parent`` (the launching process), the job dies with it (Linux: ``PR_SET_PDEATHSIG``):
    a killed worker leaves no job behind.
    """
    from ..ompl import hard_exit
    from ..scene.identity import SceneMismatch

    if parent is not None:
        _die_with_parent(parent)
    rc = 0
    spec_file = Path(spec_path)
    try:
        spec = _spec_from_json(json.loads(spec_file.read_text()))
        out = Path(spec.out_dir) / "jobs" / f"{spec.stem}.json"
        try:
            records = run_job(spec)
        except (JobRefused, SceneMismatch) as exc:
            out.write_text(json.dumps({"refused": str(exc)}))
            hard_exit(REFUSED)
        out.write_text(json.dumps([asdict(r) for r in records], default=_json_float))
    except Exception:  # noqa: BLE001
        traceback.print_exc()
        rc = 1
    hard_exit(rc)


def _die_with_parent(parent: int) -> None:
    """Have the kernel kill this process when its parent dies (Linux; elsewhere nothing)."""
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before prctl
        os._exit(1)


def _json_float(o: Any) -> Any:
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o).__name__)


def _spec_from_json(d: dict[str, Any]) -> JobSpec:
    q = d.pop("query")
    return JobSpec(query=Query(q["name"], tuple(q["start"]), tuple(q["goal"])), **d)


# ----------------------------------------------------------------------------------------------
# on the machine that runs the job (a cluster worker, or the client itself)


def execute_job(spec: JobSpec, timeout: float, library: bytes | None = None) -> JobResult:
    """Run ``spec`` in a fresh process in a temporary directory here; return what it produced.

    The directory (inside a dask worker's local directory when run by one) is removed afterwards:
    the runs and the log text travel back in the :class:`JobResult`. ``library`` holds the
    library file's bytes when the client ships them. A crash or a hang becomes failed run
    records; a job this machine refuses (another scene, library or code) raises
    :class:`~ompl_gcscert.harness.cluster.JobRefused`.
    """
    t0 = time.perf_counter()
    host = cluster_host()
    with tempfile.TemporaryDirectory(prefix="gcscert-job-", dir=_scratch_dir()) as tmp_name:
        tmp = Path(tmp_name)
        (tmp / "jobs").mkdir()
        lib = spec.library
        if library is not None and spec.library:
            lib = str(tmp / Path(spec.library).name)
            Path(lib).write_bytes(library)
        local = replace(spec, out_dir=str(tmp), library=lib)
        spec_path = tmp / "spec.json"
        spec_path.write_text(json.dumps(asdict(local)))
        result, log_file = tmp / "jobs" / f"{spec.stem}.json", tmp / "jobs" / f"{spec.stem}.log"
        err, status = "", None
        cmd = [sys.executable, "-m", "ompl_gcscert.harness.benchmark", "--job", str(spec_path),
               "--parent", str(os.getpid())]
        try:
            proc = subprocess.run(
                cmd, check=False, capture_output=True, text=True, timeout=timeout, cwd=tmp
            )
            status = proc.returncode
            if status == REFUSED and result.is_file():
                raise JobRefused(f"{host}: {json.loads(result.read_text())['refused']}")
            if status != 0:
                last = proc.stderr.strip().splitlines()[-1:] or ""
                err = f"job exited with status {status}: {last}"
        except subprocess.TimeoutExpired:
            err = f"job exceeded {timeout:.0f} s"
        text = log_file.read_text() if log_file.is_file() else ""
        if result.is_file() and not err:
            records = [record_from_json(r) for r in json.loads(result.read_text())]
        else:
            records = _failed(spec, err or "no result")
    wall = time.perf_counter() - t0
    return JobResult(spec.key, spec.stem, records, text, status, err, host, wall)


def _failed(spec: JobSpec, error: str) -> list[RunRecord]:
    q, arm = spec.query.name, spec.arm
    return [RunRecord(q, arm, i, crashed=True, error=error) for i in range(spec.runs)]


def _scratch_dir() -> str | None:
    """A dask worker's local directory when this runs in one, else the system's default."""
    if "distributed" in sys.modules:
        try:
            from distributed import get_worker

            return get_worker().local_directory
        except (ImportError, ValueError, AttributeError):
            pass
    return None


# ----------------------------------------------------------------------------------------------
# in the client


def launch_job(spec: JobSpec, timeout: float) -> list[RunRecord]:
    """Run ``spec`` in a fresh process (:func:`execute_job`) and write its log and runs into
    ``spec.out_dir/jobs/``; a crash or a hang becomes failed run records."""
    res = execute_job(replace(spec, out_dir=""), timeout)
    _store_job(ResultStore(Path(spec.out_dir) / "jobs"), res)
    return res.records


def _store_job(store: ResultStore, res: JobResult) -> None:
    """Write a finished job into the client's ``jobs/``: its log (``<stem>.log``, removed when
    the job wrote none) and its resume record (``<stem>.json``: runs, log text, key)."""
    _write_log(store, res)
    store.put(res.stem, res.key, res.to_json())


def _write_log(store: ResultStore, res: JobResult) -> None:
    """The job's OMPL log as ``<stem>.log`` beside its record (removed when it has none)."""
    log_path = store.folder / f"{res.stem}.log"
    if res.log:
        if not log_path.is_file() or log_path.read_text() != res.log:
            log_path.write_text(res.log)
    else:
        log_path.unlink(missing_ok=True)


@dataclass
class BenchmarkResult:
    """All judged runs of a benchmark and where its files are.

    ``jobs_run`` jobs ran in this call, ``jobs_kept`` were taken from an earlier one
    (``resume``), ``jobs_lost`` failed on their executor every time (their runs are failed
    records with the reason; a later ``resume`` runs them again).
    """

    records: list[RunRecord]
    out_dir: Path
    db: Path | None = None
    report: Path | None = None
    plots: list[Path] = field(default_factory=list)
    wall_time: float = 0.0
    jobs_run: int = 0
    jobs_kept: int = 0
    jobs_lost: int = 0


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
    executor: Executor | Any | None = None,
    progress: Callable[[int, int], None] | None = None,
    planner_params: dict[str, str] | None = None,
    probes: int = 2000,
    padding: float = 0.0,
    resume: bool = False,
    retries: int = 2,
    scene_changes: Sequence[dict[str, Any]] = (),
    stale_library: bool = False,
) -> BenchmarkResult:
    """Run every (query, arm) job, merge logs into SQLite, write report and plots.

    Parameters
    ----------
    executor : concurrent.futures.Executor, dask.distributed.Client or None
        Where jobs run (default: one local process per core at a time). A dask ``Client`` runs
        them on its cluster and ships the library file to the workers; any executor's workers
        need the package and the scene files only (found by path or shipped name, checked
        against the geometry hash). Every job's runs and log come back through its future.
    progress : callable
        ``progress(done, total)`` after each job; a :class:`~ompl_gcscert.progress.Progress`
        also gets the failed and kept counts.
    resume : bool
        Keep the jobs an earlier call finished in ``out_dir/jobs`` (same specification, same
        code version) and run only the others.
    retries : int
        Times a job is submitted again after its executor failed it (a lost worker).
    scene_changes : sequence of dict
        A changed scene's ``Scene.changes``, applied to ``scene`` in every job.
    stale_library : bool
        Use the library with that changed scene on purpose (``RegionLibrary.used_with``)
        instead of requiring it to be built for it.
    """
    from ..scene import load_scene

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
    scene_hash = load_scene(scene).geometry_hash
    lib_hash = file_hash(library) if library else ""
    code = code_version()
    specs = [
        JobSpec(scene, str(library) if library else None, q, arm, runs, time_limit, seed, "",
                experiment, probes, _arm_params(arm, planner_params, padding), padding,
                scene_hash, lib_hash, code, list(scene_changes), stale_library)
        for q in queries
        for arm in arms
    ]
    store = ResultStore(out / "jobs")
    results: list[JobResult | None] = [None] * len(specs)
    if resume:
        for i, spec in enumerate(specs):
            kept = store.get(spec.stem, spec.key)
            if kept is not None:
                results[i] = JobResult.from_json(kept)
                _write_log(store, results[i])
    todo = [i for i, r in enumerate(results) if r is None]
    n_kept = len(specs) - len(todo)
    if n_kept:
        log.info("resume: %d of %d jobs kept from %s", n_kept, len(specs), store.folder)
    timeout = 120.0 + runs * (time_limit * 3 + 60.0)
    failed = sum(_job_failed(r) for r in results if r is not None)
    done, lost = n_kept, 0

    def report(i: int, res: JobResult | Lost) -> None:
        nonlocal done, failed, lost
        spec = specs[todo[i]]
        if isinstance(res, Lost):
            log.warning("job %s lost after %d attempts: %s", spec.stem, res.attempts, res.error)
            runs_lost = _failed(spec, f"lost: {res.error}")
            res = JobResult(spec.key, spec.stem, runs_lost, status=None, error=res.error)
            _write_log(store, res)  # none: an earlier run's log of this job is not merged
            lost += 1
        elif res.status not in INTERRUPTED:  # a job stopped by a signal to all is not finished
            _store_job(store, res)
        results[todo[i]] = res
        done += 1
        failed += _job_failed(res)
        if isinstance(progress, Progress):
            progress(done, len(specs), failed=failed, kept=n_kept)
        elif progress:
            progress(done, len(specs))

    if isinstance(progress, Progress) and n_kept:
        progress(done, len(specs), failed=failed, kept=n_kept)
    own = executor is None
    ex = ThreadPoolExecutor(max_workers=os.cpu_count() or 1) if own else as_executor(executor)
    try:
        if todo:
            ship = library and is_dask_client(executor)  # once to every worker, not per job
            shipped = share(executor, Path(library).read_bytes()) if ship else None
            jobs = [specs[i] for i in todo]
            fan_out(execute_job, jobs, ex, args=(timeout, shipped), retries=retries,
                    on_result=report)
    except BaseException:
        if own:  # interrupted: leave now; running job processes die with this one
            ex.shutdown(wait=False, cancel_futures=True)
        raise
    if own:
        ex.shutdown()
    done_results = [r for r in results if r is not None]
    records = [rec for r in done_results for rec in r.records]
    result = BenchmarkResult(records, out, jobs_run=len(todo), jobs_kept=n_kept, jobs_lost=lost)
    result.db = _write_db(out, specs, records)
    label = Path(scene).stem if str(scene).endswith(".toml") else scene
    result.report = write_report(records, out / "report.md", title=f"{experiment}: {label}")
    if records:
        result.plots = list(plot_benchmark(summarize(records), out / "benchmark").files)
    (out / "runs.json").write_text(json.dumps([asdict(r) for r in records], default=_json_float, indent=0))
    result.wall_time = time.perf_counter() - t0
    return result


def _job_failed(res: JobResult) -> bool:
    """Whether a job has a failed run (crashed, lost or a judge error)."""
    return any(r.crashed or r.error for r in res.records)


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
    ap.add_argument("--parent", type=int, default=None, help="die with this process (its pid)")
    args = ap.parse_args(argv)
    _job_main(args.job, args.parent)


if __name__ == "__main__":
    main()
