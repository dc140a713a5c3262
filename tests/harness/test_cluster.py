"""Benchmark sweeps on a dask cluster without a shared disk: same database and report as a serial
run, a worker killed mid-sweep costs nothing, ``--resume`` runs only the jobs an interruption left.

The workers are ``dask worker`` processes of a ``LocalCluster``'s scheduler, each in its own
temporary working and local directory. Where mount namespaces are available (root on Linux),
each worker also runs in one in which the client's folder is covered by an empty tmpfs: the
workers can neither read the client's scene and library files nor write into its output folder,
as on separate machines. Elsewhere the folders are merely separate.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from ompl_gcscert.harness.benchmark import JobResult, run_benchmark
from ompl_gcscert.harness.cluster import JobRefused, Lost, fan_out
from ompl_gcscert.harness.records import Query
from ompl_gcscert.regions.shipped import scene_library
from ompl_gcscert.scene import load_scene, scenes_dir

distributed = pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[2]
SCENE = load_scene("floorplan2d")
NAMED = SCENE.named_configurations


def _query(a: str, b: str) -> Query:
    return Query(f"{a}-{b}", tuple(map(float, NAMED[a])), tuple(map(float, NAMED[b])))


QUERIES = [_query("start", "room_se"), _query("goal", "room_nw")]
FAST = {"rounds": "2"}


def _can_hide(folder: Path) -> bool:
    """Whether a process can be started with ``folder`` covered by an empty tmpfs."""
    if not shutil.which("unshare") or sys.platform != "linux":
        return False
    probe = subprocess.run(
        [
            "unshare",
            "-m",
            "--propagation",
            "private",
            "sh",
            "-c",
            f'mount -t tmpfs none "{folder}"',
        ],
        capture_output=True,
        check=False,
    )
    return probe.returncode == 0


class Workers:
    """``dask worker`` processes (no nanny, one thread) started and stopped by this test."""

    def __init__(self, address: str, root: Path, hide: Path | None) -> None:
        self.address, self.root, self.hide = address, root, hide
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str) -> subprocess.Popen:
        home = self.root / name
        home.mkdir()
        cmd = [
            sys.executable,
            "-m",
            "distributed.cli.dask_worker",
            self.address,
            "--name",
            name,
            "--nthreads",
            "1",
            "--no-nanny",
            "--no-dashboard",
            "--local-directory",
            str(home),
        ]
        if self.hide is not None:  # the client's folder is an empty tmpfs for this worker
            script = f'mount -t tmpfs none "{self.hide}" && exec "$@"'
            cmd = ["unshare", "-m", "--propagation", "private", "sh", "-c", script, "sh", *cmd]
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        proc = subprocess.Popen(
            cmd, cwd=home, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        self.procs[name] = proc
        return proc

    def stop(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.terminate()
        for proc in self.procs.values():
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """``(client, workers, client_dir)``: a scheduler, two workers, the client's own folder."""
    base = tmp_path_factory.mktemp("cluster")
    client_dir, worker_dir = base / "client", base / "workers"
    client_dir.mkdir()
    worker_dir.mkdir()
    hide = client_dir if _can_hide(client_dir) else None
    with distributed.LocalCluster(n_workers=0, processes=True, dashboard_address=None) as lc:
        workers = Workers(lc.scheduler_address, worker_dir, hide)
        try:
            for name in ("w0", "w1"):
                workers.start(name)
            with distributed.Client(lc.scheduler_address) as client:
                client.wait_for_workers(2, timeout=120)
                yield client, workers, client_dir
        finally:
            workers.stop()


@pytest.fixture(scope="module")
def client_files(cluster):
    """The scene and a library as only the client has them: a copy of floorplan2d's TOML (the
    workers fall back to the shipped scene of that name) and of its library under a name the
    workers do not have (it reaches them through the client)."""
    _, _, client_dir = cluster
    here = client_dir / "files"
    (here / "floorplan2d").mkdir(parents=True)
    scene = here / "floorplan2d.toml"
    shutil.copy(scenes_dir() / "floorplan2d.toml", scene)
    lib = here / "floorplan2d" / "client_only.npz"
    shutil.copy(scene_library(SCENE, None).path, lib)
    return str(scene), str(lib)


def _db_facts(db: Path) -> list[tuple]:
    """Experiments, planner names and each run's verdict columns (no timings), sorted."""
    with sqlite3.connect(db) as con:
        rows = con.execute(
            "SELECT e.name, e.query, e.scene, e.runcount, p.name, p.settings, r.solved, r.certified, "
            "r.raw_certified, r.colliding_probes, r.status FROM runs r "
            "JOIN experiments e ON e.id = r.experimentid JOIN plannerConfigs p ON p.id = r.plannerid"
        ).fetchall()
    return sorted(rows)


def _report_without_times(text: str) -> list[str]:
    """The report's lines, without the time section and the time columns of its tables."""
    out, skip, drop = [], False, set()
    for line in text.splitlines():
        if line.startswith("## "):
            skip = "time" in line.lower()
        if skip:
            continue
        if line.startswith("|"):
            cells = line.strip("|").split("|")
            if "(s)" in line:  # a header: remember which columns are times
                drop = {i for i, c in enumerate(cells) if "(s)" in c}
            cells = [c for i, c in enumerate(cells) if i not in drop]
            line = "|".join(cells)
        else:
            drop = set()
        out.append(line)
    return out


def _files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}


def test_a_cluster_without_a_shared_disk_gives_the_serial_database_and_report(
    cluster, client_files
):
    client, workers, client_dir = cluster
    scene, lib = client_files
    arms = ["CertifiedGCS", "RRTConnect"]
    # a generous limit: both arms finish well inside it, so a loaded machine changes no verdict
    kw = {"runs": 1, "time_limit": 10.0, "planner_params": FAST}
    serial = run_benchmark(
        scene,
        lib,
        QUERIES,
        arms,
        out_dir=client_dir / "serial",
        executor=ThreadPoolExecutor(max_workers=1),
        **kw,
    )
    dist = run_benchmark(
        scene, lib, QUERIES, arms, out_dir=client_dir / "dist", executor=client, **kw
    )
    assert len(dist.records) == len(serial.records) == 4 and not [
        r for r in dist.records if r.error
    ]
    assert _db_facts(dist.db) == _db_facts(serial.db)
    assert _report_without_times(dist.report.read_text()) == _report_without_times(
        serial.report.read_text()
    )
    # every job ran on a worker, and the client wrote every file of the output folder
    hosts = {json.loads(p.read_text())["host"] for p in (dist.out_dir / "jobs").glob("*.json")}
    assert all(h.startswith("worker tcp://") for h in hosts)
    stems = [f"{q.name}__{a}" for q in QUERIES for a in arms]
    expected = {"benchmark.db", "report.md", "runs.json", "benchmark.png", "benchmark.svg"}
    expected |= {f"logs/{q.name}.log" for q in QUERIES}
    expected |= {f"jobs/{s}.{ext}" for s in stems for ext in ("json", "log")}
    assert _files(dist.out_dir) == expected
    # the workers' temporary job folders are gone
    assert not list(workers.root.rglob("gcscert-job-*"))


def test_a_worker_whose_scene_differs_refuses_with_the_reason(cluster, client_files):
    client, workers, client_dir = cluster
    if workers.hide is None:
        pytest.skip("needs mount namespaces: here the workers would read the client's scene file")
    scene, lib = client_files
    moved = client_dir / "moved" / "floorplan2d.toml"  # the client's floorplan2d: one wall moved
    moved.parent.mkdir()
    text = Path(scene).read_text()
    moved.write_text(text.replace("xyz = [5.0, -0.1, 0.0]", "xyz = [5.0, -0.2, 0.0]", 1))
    assert moved.read_text() != text
    with pytest.raises(JobRefused, match="geometry hash .* workers need the same scene files"):
        run_benchmark(
            str(moved),
            lib,
            QUERIES[:1],
            ["RRTConnect"],
            runs=1,
            time_limit=0.5,
            out_dir=client_dir / "refused",
            executor=client,
        )


def _job_processes(parent: int) -> list[int]:
    """Job processes (``ompl_gcscert.harness.benchmark --job``) whose parent is ``parent``."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmd = (stat.parent / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields[1]) == parent and b"ompl_gcscert.harness.benchmark" in cmd:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_worker_killed_mid_sweep_loses_no_run(cluster, client_files):
    client, workers, client_dir = cluster
    scene, lib = client_files
    victim = workers.start("victim")
    client.wait_for_workers(len(client.scheduler_info()["workers"]) + 1, timeout=120)
    killed: dict[str, list[int]] = {}

    def kill_when_busy() -> None:  # once the victim runs a job process
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and victim.poll() is None:
            jobs = _job_processes(victim.pid)
            if jobs:
                victim.kill()  # SIGKILL, as a machine that goes away
                killed["jobs"] = jobs
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_when_busy)
    killer.start()
    arms = ["RRTConnect", "CertifiedGCS"]  # CertifiedGCS crashes: an unknown sampler
    queries = QUERIES
    res = run_benchmark(
        scene,
        lib,
        queries,
        arms,
        runs=1,
        time_limit=1.0,
        out_dir=client_dir / "killed",
        executor=client,
        planner_params={"sampler": "no-such-sampler"},
    )
    killer.join()
    assert killed.get("jobs") and victim.wait(timeout=10) == -signal.SIGKILL
    assert not [pid for pid in killed["jobs"] if _alive(pid)]  # its job process died with it
    assert sorted((r.query, r.arm, r.run) for r in res.records) == sorted(
        (q.name, a, 0) for q in queries for a in arms
    )
    assert res.jobs_lost == 0
    for r in res.records:
        if r.arm == "CertifiedGCS":
            assert r.crashed and r.error  # one failed run, not a failed sweep
        else:
            assert not r.crashed and not r.error
    with sqlite3.connect(res.db) as con:
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == len(
            queries
        )  # RRTConnect's


def _cli(*args: str, cwd: Path) -> subprocess.Popen:
    code = "from ompl_gcscert.cli import run; run()"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-c", code, *args],
        cwd=cwd,
        env=env,
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        # as from a terminal: a shell without job control starts background commands with SIGINT
        # ignored, which Python would inherit (and then never raise KeyboardInterrupt)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def test_resume_after_an_interrupted_sweep_runs_only_the_missing_jobs(tmp_path):
    out = tmp_path / "sweep"
    args = [
        "benchmark",
        "floorplan2d",
        "--queries",
        "start:room_se,goal:room_nw",
        "--planners",
        "GCSStar,RRTConnect",
        "--time",
        "0.5",
        "--jobs",
        "1",
        "--out",
        str(out),
    ]
    first = _cli(*args, cwd=tmp_path)
    deadline = time.monotonic() + 120
    while not list((out / "jobs").glob("*.json")) and time.monotonic() < deadline:
        time.sleep(0.05)
    first.send_signal(signal.SIGINT)
    _, err = first.communicate(timeout=60)
    assert first.returncode == 130 and "--resume" in err
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "jobs").glob("*.json")}
    assert 1 <= len(kept) < 4 and not (out / "runs.json").exists()
    second = _cli(*args, "--resume", cwd=tmp_path)
    text, err = second.communicate(timeout=180)
    assert second.returncode == 0, err
    assert f"jobs: {4 - len(kept)} run, {len(kept)} kept" in text
    assert all((out / "jobs" / n).stat().st_mtime_ns == t for n, t in kept.items())  # not run again
    runs = json.loads((out / "runs.json").read_text())
    assert sorted((r["query"], r["arm"]) for r in runs) == sorted(
        (q, a) for q in ("start-room_se", "goal-room_nw") for a in ("GCSStar", "RRTConnect")
    )
    assert not [r for r in runs if r["crashed"] or r["error"]]


def _flaky(item: int, state: dict) -> int:
    state[item] = state.get(item, 0) + 1
    if item == 1 and state[item] == 1:
        raise ConnectionError("worker lost")
    if item == 2:
        raise OSError("always lost")
    return item * 10


def test_fan_out_submits_a_job_its_executor_lost_again():
    state: dict = {}
    got = []
    with ThreadPoolExecutor(max_workers=2) as ex:
        res = fan_out(
            _flaky, [0, 1, 2], ex, args=(state,), retries=2, on_result=lambda i, r: got.append(i)
        )
    assert res[:2] == [0, 10] and isinstance(res[2], Lost) and res[2].attempts == 3
    assert state == {0: 1, 1: 2, 2: 3} and sorted(got) == [0, 1, 2]


def _refuse(item: int) -> int:
    raise JobRefused(f"worker x: cannot run {item}")


def test_fan_out_stops_at_a_refusal():
    with ThreadPoolExecutor(max_workers=1) as ex, pytest.raises(JobRefused, match="cannot run"):
        fan_out(_refuse, [0, 1], ex)


def test_a_job_result_survives_its_json_form():
    from ompl_gcscert.harness.records import RunRecord

    res = JobResult(
        "k",
        "q__a",
        [RunRecord("q", "a", 0, solved=True, time=0.5, anytime=[(0.1, 2.0)])],
        "log text",
        0,
        "",
        "worker tcp://x",
        1.5,
    )
    assert JobResult.from_json(json.loads(json.dumps(res.to_json()))) == res


class _NoJobs(ThreadPoolExecutor):
    """An executor that must not be given work (everything is kept)."""

    def submit(self, *args, **kwargs):
        raise AssertionError("a kept task was submitted again")


def test_answers_run_on_an_executor_and_resume_from_the_kept_verdicts(tmp_path):
    from ompl_gcscert.harness.experiments import judge_reference

    lib = scene_library(SCENE, None)
    pairs = [("start", "room_se"), ("goal", "room_nw")]
    here = judge_reference(SCENE, lib, pairs, timeout=30.0)
    with ThreadPoolExecutor(max_workers=2) as ex:
        there = judge_reference(SCENE, lib, pairs, timeout=30.0, executor=ex, out=tmp_path)
    facts = [(v.query, v.solved, v.certified, round(v.claimed_cost, 9)) for v in here]
    assert [(v.query, v.solved, v.certified, round(v.claimed_cost, 9)) for v in there] == facts
    assert len(list((tmp_path / "jobs").glob("*.json"))) == 2
    with _NoJobs(max_workers=1) as ex:
        again = judge_reference(
            SCENE, lib, pairs, timeout=30.0, executor=ex, out=tmp_path, resume=True
        )
    assert again == there
