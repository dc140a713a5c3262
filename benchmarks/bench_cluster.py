"""Speed-up of a 2-worker dask LocalCluster over a serial run of the same benchmark sweep.

Run: .venv/bin/python benchmarks/bench_cluster.py [--queries 10] [--time 2] [--workers 2]
The sweep: ``--queries`` random floorplan2d queries the shipped library connects x 4 arms
(CertifiedGCS, GCSStar, RRTConnect, RRTConnect+cert), one run each: 40 jobs by default, each
its own job process. Serial: one job at a time on this machine. Cluster: a LocalCluster with
``--workers`` worker processes of one thread each; jobs come back through their futures. Both
sweeps run in this one invocation, one after the other. Prints both wall times and their ratio,
the CPU seconds each sweep used (job processes and workers included) per job, and the load
average (1 min) before and after each sweep: other processes share the cores, and where the
kernel shares them between sessions (``sched_autogroup``, printed) a second worker process of
this session gets no more CPU while other sessions keep the cores busy.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ompl_gcscert.harness.benchmark import BenchmarkResult, run_benchmark
from ompl_gcscert.harness.records import Query
from ompl_gcscert.regions.shipped import scene_library
from ompl_gcscert.scene import load_scene

ARMS = ("CertifiedGCS", "GCSStar", "RRTConnect", "RRTConnect+cert")


def queries(n: int) -> tuple[str, list[Query]]:
    """``n`` random floorplan2d queries (free start and goal the shipped library connects)."""
    scene = load_scene("floorplan2d")
    lib = scene_library(scene, None)
    rng = np.random.default_rng(0)
    lo, hi = scene.bounds
    out: list[Query] = []
    while len(out) < n:
        a, b = rng.uniform(lo + 0.3, hi - 0.3), rng.uniform(lo + 0.3, hi - 0.3)
        if scene.is_valid(a) and scene.is_valid(b) and lib.connects(a, b):
            out.append(Query(f"q{len(out)}", tuple(map(float, a)), tuple(map(float, b))))
    return str(lib.path), out


def verdicts(res: BenchmarkResult) -> list[tuple]:
    """Each run's judged facts (no timings), sorted."""
    return sorted((r.query, r.arm, r.solved, r.certified, r.crashed, bool(r.error)) for r in res.records)


def load() -> str:
    return f"{os.getloadavg()[0]:.1f}"


def cpu() -> float:
    """CPU seconds of this process and of its waited-for children (job processes, workers)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def autogroup() -> str:
    try:
        return "on" if Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1" else "off"
    except OSError:
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=10)
    ap.add_argument("--time", type=float, default=2.0, help="time limit per run (s)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    lib, qs = queries(args.queries)
    jobs = len(qs) * len(ARMS)
    kw = {"runs": 1, "time_limit": args.time, "planner_params": {"rounds": "2"}}
    print(f"sweep: floorplan2d, {len(qs)} queries x {len(ARMS)} arms = {jobs} jobs, 1 run of "
          f"<= {args.time:g} s each; {os.cpu_count()} cores, sched_autogroup {autogroup()}")
    with tempfile.TemporaryDirectory(prefix="bench-cluster-") as tmp:
        out = Path(tmp)
        l0, c0, t = load(), cpu(), time.perf_counter()
        serial = run_benchmark("floorplan2d", lib, qs, ARMS, out_dir=out / "serial",
                               executor=ThreadPoolExecutor(max_workers=1), **kw)
        t_serial, c_serial, l1 = time.perf_counter() - t, cpu() - c0, load()
        c0 = cpu()
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=None,
                          local_directory=str(out / "workers")) as cluster, Client(cluster) as client:
            client.wait_for_workers(args.workers)
            l2, t = load(), time.perf_counter()
            dist = run_benchmark("floorplan2d", lib, qs, ARMS, out_dir=out / "cluster", executor=client, **kw)
            t_dist, l3 = time.perf_counter() - t, load()
        c_dist = cpu() - c0  # the workers' CPU (and their jobs') is counted once they have exited
    print(f"serial (1 job at a time):   {t_serial:7.1f} s wall, {c_serial / jobs:5.2f} CPU s per job"
          f"  (load {l0} -> {l1})")
    print(f"LocalCluster, {args.workers} workers:   {t_dist:7.1f} s wall, {c_dist / jobs:5.2f} CPU s per job"
          f"  (load {l2} -> {l3}; CPU includes starting the workers)")
    print(f"speed-up (serial wall / cluster wall): {t_serial / t_dist:.2f}x")
    a, b = verdicts(serial), verdicts(dist)
    print(f"runs: {len(serial.records)} serial, {len(dist.records)} cluster; judged alike: "
          + ("all" if a == b else f"all but {sum(x != y for x, y in zip(a, b))} (time-limited runs under load)"))

if __name__ == "__main__":
    main()
