"""Reference GCS planners: median solve time, SOCPs per query, and where the time goes.

Run: ``.venv/bin/python benchmarks/bench_reference.py [--limit 12] [--timeout 60] [--skip-scale]
[--profile]``

1. Queries.  On the shipped bimanual library (``scenes/bimanual_shelf/<default>.npz``) the task
   queries are the pairs of grasp configurations the library connects (the benchmark's and the
   head-to-head's queries; ``--limit N`` keeps the first N, ``--all-named`` takes every pair of
   named configurations instead); without it, a synthetic
   14-D library (random-walk centres, random-halfspace regions) and random region-to-region
   queries stand in (the script says which).  For GCS* and the GCS relaxation it prints, per
   query, status, claimed cost, lower bound, SOCPs and time, then the medians and the profile
   split: seconds inside Clarabel against Python overhead (goal: Python below solver time).
   With the real scene, answers are judged by ``verify_path`` (2000 probes + certificate).
2. Scale (skip with ``--skip-scale``): the full relaxation of an ~80-region 7-D library
   (``scenes/panda_shelf/<default>.npz`` if shipped, else a synthetic one with ~1500 directed
   edges) in a child process: wall time and peak memory against the goal of 60 s and 2 GB.

Results go to ``results/bench_reference.json``; synthetic libraries are cached in
``results/cache/``.  Timings on shared machines are noisy: the load average is printed.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import math
import multiprocessing as mp
import os
import pstats
import resource
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.planners.gcs_relaxation import GCSRelaxationParams, gcs_relaxation
from ompl_gcscert.planners.gcs_star import GCSStarParams, RegionSamples, gcs_star
from ompl_gcscert.planners.restriction import RestrictionSolver
from ompl_gcscert.geometry.polytope import HPolytope

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"


# ---------------------------------------------------------------------------------------------
# libraries and queries
# ---------------------------------------------------------------------------------------------


def synthetic_library(
    dim: int, n: int, rows: int, spread: float, seed: int = 0, radius: float = 1.0
) -> RegionLibrary:
    """Random regions around a random walk of centres (cached under ``results/cache``).

    Centre ``i`` is a random earlier centre plus a Gaussian step of length ~``spread``; region
    ``i`` is cut by ``rows`` random unit half-spaces at distances ``U(0.6, 1.4) * radius`` from
    its centre.  Consecutive walk steps overlap, so the library is (mostly) connected.
    """
    path = RESULTS / "cache" / f"synthetic_{dim}d_{n}r_{rows}h_{spread:g}s_{seed}.npz"
    if path.is_file():
        return RegionLibrary.load(path)
    rng = np.random.default_rng(seed)
    C = np.zeros((n, dim))
    for i in range(1, n):
        C[i] = C[rng.integers(0, i)] + rng.normal(size=dim) * spread / math.sqrt(dim)
    regions = []
    for c in C:
        A = rng.normal(size=(rows, dim))
        A /= np.linalg.norm(A, axis=1, keepdims=True)
        regions.append(HPolytope(A, A @ c + radius * rng.uniform(0.6, 1.4, rows)))
    lib = RegionLibrary(regions, meta={"scene": "synthetic", "seed": seed})
    lib.save(path)
    lib.path = path
    return lib


def scene_library(scene_name: str) -> tuple[object, RegionLibrary] | None:
    """``(scene, library)`` for a scene's shipped default library, or None when absent."""
    toml = ROOT / "scenes" / f"{scene_name}.toml"
    if not toml.is_file():
        return None
    name = tomllib.loads(toml.read_text()).get("default_library", scene_name)
    path = ROOT / "scenes" / scene_name / f"{name}.npz"
    if not path.is_file():
        return None
    from ompl_gcscert.scene import load_scene

    scene = load_scene(scene_name)
    return scene, RegionLibrary.load(path, scene)


def task_queries(scene: object, lib: RegionLibrary) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Pairs of named configurations that the library connects."""
    named = scene.named_configurations
    names = sorted(named)
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            if lib.connects(named[a], named[b]):
                out.append((f"{a}-{b}", named[a], named[b]))
    return out


def random_queries(
    lib: RegionLibrary, k: int, seed: int = 1
) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``k`` queries between random points of two regions of one component, >= 3 hops apart."""
    rng = np.random.default_rng(seed)
    comp = lib.components
    n = len(lib.regions)
    hops = _hop_distances(lib)
    out = []
    while len(out) < k:
        i, j = (int(x) for x in rng.choice(n, 2, replace=False))
        if comp[i] != comp[j] or hops[i][j] < 3:
            continue
        qs = lib.regions[i].sample("area", 1, rng)[0]
        qg = lib.regions[j].sample("area", 1, rng)[0]
        out.append((f"r{i}-r{j}", qs, qg))
    return out


def _hop_distances(lib: RegionLibrary) -> list[list[float]]:
    from collections import deque

    n = len(lib.regions)
    nbrs = [lib.neighbors(u) for u in range(n)]
    out = []
    for s in range(n):
        dist = [math.inf] * n
        dist[s] = 0
        dq = deque([s])
        while dq:
            u = dq.popleft()
            for v in nbrs[u]:
                if dist[v] == math.inf:
                    dist[v] = dist[u] + 1
                    dq.append(v)
        out.append(dist)
    return out


# ---------------------------------------------------------------------------------------------
# the query benchmark
# ---------------------------------------------------------------------------------------------


def run_queries(
    lib, queries, timeout: float, scene=None, profile: bool = False, arms_wanted=None
) -> dict:
    solver = RestrictionSolver(lib.regions)
    samples = RegionSamples(lib.regions, 1, "area", 0)
    arms = {
        "GCSStar": lambda qs, qg: gcs_star(
            lib, qs, qg, GCSStarParams(timeout=timeout), solver=solver, samples=samples
        ),
        "GCSRelaxation": lambda qs, qg: gcs_relaxation(
            lib, qs, qg, GCSRelaxationParams(timeout=timeout), solver=solver
        ),
    }
    arms = {k: v for k, v in arms.items() if arms_wanted is None or k in arms_wanted}
    verify = None
    if scene is not None:
        try:
            from ompl_gcscert.certify.certificate import verify_path as verify
        except ImportError:  # pragma: no cover - the certificate module not there yet
            verify = None
    report: dict = {}
    for arm, fn in arms.items():
        print(f"\n{arm}")
        print(
            f"  {'query':24s} {'status':10s} {'cost':>9s} {'bound':>9s} {'SOCPs':>6s} "
            f"{'time s':>7s} {'clarabel':>8s} {'python':>7s} {'asm':>6s}"
            + ("  verdict" if verify else "")
        )
        rows = []
        prof = cProfile.Profile() if profile else None
        for name, qs, qg in queries:
            if prof:
                prof.enable()
            r = fn(qs, qg)
            if prof:
                prof.disable()
            row = {
                "query": name,
                "status": r.status.value,
                "cost": r.cost,
                "lower_bound": r.lower_bound,
                "socps": r.socps,
                "time": r.solve_time,
                "solver_time": r.solver_time,
                "python_time": r.python_time,
                "assembly_time": solver.assembly_time,
                "regions": len(r.region_sequence),
                "expansions": r.expansions,
                "pruned": r.pruned,
                "reason": r.reason,
            }
            if r.relaxation is not None:
                row["relaxation_time"] = r.relaxation.solve_time
                row["relaxation_iterations"] = r.relaxation.iterations
            line = (
                f"  {name:24s} {r.status.value:10s} {r.cost:9.4f} {r.lower_bound:9.4f} "
                f"{r.socps:6d} {r.solve_time:7.2f} {r.solver_time:8.2f} {r.python_time:7.2f} "
                f"{solver.assembly_time:6.2f}"
            )
            if verify and r.solved:
                v = verify(scene, r.waypoints, 2000)
                row.update(
                    certified=bool(v.certified),
                    colliding_probes=int(v.colliding_probes),
                    max_penetration_mm=float(v.max_penetration_mm),
                    longest_colliding_share=float(v.longest_colliding_share),
                )
                line += (
                    f"  {'certified' if v.certified else 'FAILS'} "
                    f"{v.colliding_probes} probes, {v.max_penetration_mm:.1f} mm, "
                    f"{100 * v.longest_colliding_share:.0f} % stretch"
                )
            print(line, flush=True)
            rows.append(row)
        solved = [x for x in rows if x["status"] == "solved"]
        t_solver = sum(x["solver_time"] for x in rows)
        t_python = sum(x["python_time"] for x in rows)
        summary = {
            "queries": len(rows),
            "solved": len(solved),
            "median_time": float(np.median([x["time"] for x in rows])),
            "median_socps": float(np.median([x["socps"] for x in rows])),
            "solver_time": t_solver,
            "python_time": t_python,
            "python_below_solver": t_python < t_solver,
        }
        if verify:
            summary["colliding_answers"] = sum(1 for x in solved if not x.get("certified", True))
        print(
            f"  median solve time {summary['median_time']:.2f} s, median SOCPs "
            f"{summary['median_socps']:.0f}, solved {len(solved)}/{len(rows)}"
        )
        print(
            f"  profile: {t_solver:.2f} s in Clarabel, {t_python:.2f} s Python "
            f"({'below' if t_python < t_solver else 'ABOVE'} solver time; goal: below)"
        )
        if verify:
            print(f"  answers failing verify_path: {summary['colliding_answers']} of {len(solved)}")
        for why in sorted({x["reason"] for x in rows if x["status"] == "solver_failed"}):
            print(f"  not solved: {why}")
        if prof:
            s = io.StringIO()
            pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(8)
            print("\n".join("    " + ln for ln in s.getvalue().splitlines()[:30]))
        report[arm] = {"summary": summary, "rows": rows}
    return report


# ---------------------------------------------------------------------------------------------
# the relaxation at scale (child process: its own peak memory)
# ---------------------------------------------------------------------------------------------


def _scale_child(lib_path: str, scene_name: str | None, out: mp.Queue) -> None:
    t0 = time.perf_counter()
    if scene_name:
        from ompl_gcscert.scene import load_scene

        lib = RegionLibrary.load(lib_path, load_scene(scene_name))
    else:
        lib = RegionLibrary.load(lib_path)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    centres = np.array([P.chebyshev()[0] for P in lib.regions])
    D = np.linalg.norm(centres[:, None] - centres[None], axis=2)
    comp = lib.components
    D[comp[:, None] != comp[None, :]] = -1
    i, j = np.unravel_index(int(np.argmax(D)), D.shape)
    load = time.perf_counter() - t0
    r = gcs_relaxation(lib, centres[i], centres[j], GCSRelaxationParams(timeout=3600.0))
    x = r.relaxation
    out.put(
        {
            "regions": len(lib.regions),
            "dim": lib.dim,
            "directed_edges": 2 * len(lib.interfaces),
            "rows_per_region": float(np.mean([P.num_rows for P in lib.regions])),
            "status": r.status.value,
            "relaxation_status": x.status if x else "",
            "edges_in_program": x.edges if x else 0,
            "variables": x.variables if x else 0,
            "constraints": x.constraints if x else 0,
            "nonzeros": x.nonzeros if x else 0,
            "factor_nonzeros": x.factor_nonzeros if x else 0,
            "iterations": x.iterations if x else 0,
            "build_time": x.build_time if x else math.nan,
            "relaxation_time": x.solve_time if x else math.nan,
            "query_time": r.solve_time,
            "lower_bound": r.lower_bound,
            "rounded_cost": r.cost,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "rss_before_mb": rss0 / 1024,
            "load_time": load,
        }
    )


def relaxation_scale() -> dict:
    real = scene_library("panda_shelf")
    if real is not None:
        scene, lib = real
        lib_path, scene_name = str(lib.path), scene.name
        what = f"shipped panda_shelf library {lib_path}"
    else:
        lib = synthetic_library(7, 82, 60, 1.45, seed=0)
        lib_path, scene_name = str(lib.path), None
        what = "synthetic 7-D library (no panda_shelf library shipped)"
    print(f"\nFull relaxation at scale: {what}: {lib}")
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_scale_child, args=(lib_path, scene_name, q))
    p.start()
    res = q.get()
    p.join()
    res["library"] = what
    ok_t, ok_m = res["relaxation_time"] <= 60.0, res["peak_rss_mb"] <= 2048
    print(
        f"  {res['regions']} regions, {res['directed_edges']} directed edges, "
        f"{res['rows_per_region']:.0f} rows per region; program {res['variables']} variables, "
        f"{res['constraints']} rows, {res['nonzeros']} nonzeros, LDL {res['factor_nonzeros']}"
    )
    print(
        f"  relaxation {res['relaxation_status']} in {res['relaxation_time']:.1f} s "
        f"({res['iterations']} iterations; build {res['build_time']:.1f} s), peak memory "
        f"{res['peak_rss_mb']:.0f} MB  -> goal 60 s: {'met' if ok_t else 'MISSED'}, "
        f"2 GB: {'met' if ok_m else 'MISSED'}"
    )
    print(f"  lower bound {res['lower_bound']:.4f}, best rounded path {res['rounded_cost']:.4f}")
    return res


def grasp_queries(scene: object, lib: RegionLibrary) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Pairs of grasp configurations the library connects, in the benchmark harness's order."""
    from ompl_gcscert.harness.records import grasp_queries as bench_queries

    return [(q.name, np.array(q.start), np.array(q.goal)) for q in bench_queries(scene, lib)]


def query_library(
    k: int, limit: int | None = None, all_named: bool = False
) -> tuple[object | None, RegionLibrary, list, str]:
    """The shipped bimanual library and its task queries, else a synthetic 14-D stand-in."""
    real = scene_library("bimanual_shelf")
    if real is not None:
        scene, lib = real
        queries = task_queries(scene, lib) if all_named else grasp_queries(scene, lib)
        total = len(queries)
        queries = queries[:limit] if limit else queries
        return (
            scene,
            lib,
            queries,
            (
                f"shipped bimanual_shelf library ({lib.path}), {len(queries)} of {total} "
                f"{'named-pair' if all_named else 'grasp-pair'} task queries"
            ),
        )
    lib = synthetic_library(14, 100, 60, 3.0, seed=0)
    queries = random_queries(lib, k)
    return (
        None,
        lib,
        queries,
        (
            f"synthetic 14-D library (no bimanual_shelf library shipped), "
            f"{len(queries)} random queries"
        ),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=8, help="synthetic queries (no real library)")
    ap.add_argument("--limit", type=int, default=None, help="first N task queries (default all)")
    ap.add_argument("--all-named", action="store_true", help="every connected named pair")
    ap.add_argument("--arms", nargs="*", default=["GCSStar", "GCSRelaxation"], help="planners")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per query and planner")
    ap.add_argument("--skip-scale", action="store_true", help="skip the 7-D relaxation")
    ap.add_argument("--skip-queries", action="store_true", help="only the 7-D relaxation")
    ap.add_argument("--profile", action="store_true", help="cProfile top functions per arm")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    report: dict = {}
    if not args.skip_queries:
        scene, lib, queries, what = query_library(args.queries, args.limit, args.all_named)
        faces = sum(F.kind == "face" for F in lib.interfaces)
        print(
            f"Queries on the {what}: {lib} ({faces} faces), "
            f"{np.mean([P.num_rows for P in lib.regions]):.0f} rows per region"
        )
        report["library"] = what
        report["queries"] = run_queries(lib, queries, args.timeout, scene, args.profile, args.arms)
    if not args.skip_scale:
        report["relaxation_scale"] = relaxation_scale()
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / "bench_reference.json"
    out.write_text(json.dumps(report, indent=1, default=float))
    print(f"\nwrote {out}")


if __name__ == "__main__":
    sys.exit(main())
