"""Runtime obstacles: certified answers from a library built before the world changed.

Run: ``PYTHONPATH=$PWD .venv/bin/python benchmarks/bench_stale.py [--scenes panda_shelf
bimanual_shelf] [--k 1 3 10] [--queries 6] [--time 5] [--ref-time 10] [--seed 0]
[--rebuild panda_shelf] [--rebuild-record FILE] [--write-rebuild-record FILE] [--out results/stale]``

For each scene and each k, k obstacles (boxes and cylinders of 3–12 cm) are added to the scene at
run time (``Scene.with_obstacles``), deterministically from ``--seed``: even-numbered ones block a
*task path* (at the wrist or hand of a configuration 30–70 % along the path of a query through
the unchanged library: its Dijkstra corridor of interface centres, the route GCS planners are
drawn to), odd-numbered ones are dropped onto a shelf board (resting on it, anywhere on it). The
obstacles of k = 1 and 3 are the first of those of k = 10. An obstacle is kept only when every
query endpoint and ``home`` stay at least 10 mm clear (the grasps themselves stay free).

The library is the scene's shipped one, built for the unchanged scene. Per k:

1. ``refine_library`` refines it for the changed scene (timed; what it invaded, cut, regrew,
   added, dropped; the new-obstacle samples in the library, stale against refined, by
   ``audit_change`` with 500 uniform samples in every region).
2. Benchmark jobs (``harness.benchmark.run_benchmark``: OMPL Benchmark in a fresh process per
   job, judged by ``verify_path`` with 2000 probes) on the task queries, per arm:
   ``CertifiedGCS+stale`` (the stale library used on purpose, ``used_with``), ``CertifiedGCS+drop``
   (the same with ``stale_regions=drop``: invaded regions found up front and dropped),
   ``CertifiedGCS+refined``, ``GCSStar+stale``, ``DrakeGCS+stale`` (skipped with a notice without
   pydrake) and ``RRTConnect+cert``. Reference arms run ``--ref-time`` seconds, the others
   ``--time``. ``CertifiedGCS+refined`` plans a query its refined graph refuses on the library
   before refinement, in the time left (``refined_fallback``, on by default); how many of its
   answers came that way is counted from its database and printed under each table.

The refinement runs in this process (``jobs=1``); its wall and CPU (``time.process_time``)
times are recorded. ``--rebuild-record FILE`` takes a rebuild measured elsewhere (JSON:
``wall``, ``cpu``, ``obstacles``, ``regions``, ``grow_time``, ``graph_time``, ``seeds``,
``connected``, ``pairs``) for the scene whose largest-k obstacles it names; the speed-ups are
then wall/wall and CPU/CPU. Otherwise a full rebuild is timed once (``--rebuild SCENE``: ``grow_library`` on the changed scene of the
largest k from the library's recorded seeds and settings over local processes, which is what
``gcscert build-library`` runs); for other scenes the rebuild time is the one the library's
header records (growth wall time over all its builds plus the graph step) and a same-session
estimate from regrowing ``--regrow-sample`` regions serially. Timings on a shared machine are
indicative; the ratios are measured side by side in one run. A rebuild too long to repeat with
every run (bimanual_shelf: ~30 min of one core) is measured once by ``--write-rebuild-record
FILE`` (serial, in one process, wall and CPU seconds; nothing else runs) and read back by
``--rebuild-record FILE``, which compares wall with wall and CPU with CPU.

Results: ``<out>/stale.json`` and ``<out>/stale.md`` (tables), the benchmark folders of every
(scene, k, group) with their Planner Arena databases, and ``<out>/<scene>_k<k>.toml`` (the
obstacles, usable with ``gcscert refine-library LIB --obstacles FILE``).
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import json
import math
import os
import sqlite3
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ompl_gcscert.harness.benchmark import run_benchmark
from ompl_gcscert.harness.records import Query, grasp_queries
from ompl_gcscert.harness.report import summarize, summary_table
from ompl_gcscert.planners.arms import available_arms
from ompl_gcscert.planners.drake_gcs import dijkstra_corridor
from ompl_gcscert.regions.generator import grow_library, grow_region
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.regions.refine import audit_change, library_params, refine_library
from ompl_gcscert.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
CLEAR = 0.010  # m every query endpoint and home keep from the new obstacles


# ---------------------------------------------------------------------------------------------
# queries, task paths, obstacles


def pick_queries(scene, lib, n: int, seed: int) -> list[Query]:
    """``n`` grasp-pair queries the library connects, drawn with ``seed``, in name order."""
    qs = grasp_queries(scene, lib)
    idx = np.random.default_rng(seed).permutation(len(qs))[:n]
    return sorted((qs[i] for i in idx), key=lambda q: q.name)


def task_path(lib, q: Query) -> np.ndarray:
    """The query's path through the unchanged library: start, the interface centres of its
    Dijkstra corridor, goal ((n, d) waypoints)."""
    qs, qg = np.array(q.start), np.array(q.goal)
    found = dijkstra_corridor(lib, qs, qg, lib.regions_containing(qs), lib.regions_containing(qg))
    pts = [qs]
    if found is not None:
        chain = found[0]
        for a, b in itertools.pairwise(chain):
            F = next(F for F in lib.interfaces_of(a) if {F.u, F.v} == {a, b})
            pts.append(np.asarray(F.center, dtype=float))
    pts.append(qg)
    return np.array(pts)


def _point_on(W: np.ndarray, t: float) -> np.ndarray:
    seg = np.linalg.norm(np.diff(W, axis=0), axis=1)
    s = t * seg.sum()
    k = int(np.searchsorted(np.cumsum(seg), s))
    k = min(k, len(seg) - 1)
    start = np.cumsum(seg)[k] - seg[k]
    return W[k] + (s - start) / max(seg[k], 1e-12) * (W[k + 1] - W[k])


def _boards(scene) -> list[dict]:
    """Shelf boards: thin horizontal boxes above the floor."""
    out = []
    for e in scene.world_tables:
        if e.get("shape") == "box" and "link" not in e and not any(e.get("rpy", [0, 0, 0])):
            sx, sy, sz = e["size"]
            if sz <= 0.03 and e["xyz"][2] > 0.05 and min(sx, sy) >= 0.15:
                out.append(e)
    return out


def _distal_geometries(scene) -> list[int]:
    """Robot geometries at least six joints down their chain (wrist and hand: what moves
    through the free space between grasps)."""
    parents = scene.model.parents
    out = []
    for g, info in enumerate(scene.geometries):
        depth, j = 0, info.joint
        while j:
            depth, j = depth + 1, parents[j]
        if info.kind != "obstacle" and depth >= 6:
            out.append(g)
    return out


def _world_centre(scene, q: np.ndarray, g: int) -> np.ndarray:
    """World position (m) of geometry ``g``'s bounding-sphere centre at ``q``."""
    import pinocchio as pin

    pin.forwardKinematics(scene.model, scene.data, q)
    info = scene.geometries[g]
    M = scene.data.oMi[info.joint]
    return np.asarray(M.rotation) @ info.center + np.asarray(M.translation)


def _shape(rng: np.random.Generator, name: str, xyz, resting_on: float | None = None) -> dict:
    """A box or an upright cylinder of a few cm at ``xyz`` (resting on a board top if given)."""
    if rng.random() < 0.5:
        size = [round(float(x), 4) for x in rng.uniform(0.03, 0.08, 3)]
        half = size[2] / 2
        table = {"name": name, "shape": "box", "size": size}
    else:
        r, length = (
            round(float(rng.uniform(0.015, 0.04)), 4),
            round(float(rng.uniform(0.04, 0.12)), 4),
        )
        half = length / 2
        table = {"name": name, "shape": "cylinder", "radius": r, "length": length}
    xyz = [float(x) for x in xyz]
    if resting_on is not None:
        xyz[2] = resting_on + half
    table["xyz"] = [round(x, 4) for x in xyz]
    yaw = float(rng.uniform(-math.pi, math.pi))
    table["rpy"] = [0.0, 0.0, round(yaw, 4)]
    return table


def place_obstacles(
    scene, queries: list[Query], paths: list[np.ndarray], k: int, seed: int
) -> list[dict]:
    """``k`` obstacles (see the module docstring), deterministic from ``seed``; nested in k."""
    rng = np.random.default_rng([seed, 22])
    keep_free = [np.array(q.start) for q in queries] + [np.array(q.goal) for q in queries]
    if "home" in scene.named_configurations:
        keep_free.append(scene.named("home"))
    boards, distal = _boards(scene), _distal_geometries(scene)
    out: list[dict] = []
    tries = 0
    while len(out) < k and tries < 4000:
        tries += 1
        j = len(out)
        name = f"runtime_{j}"
        if j % 2 == 0 or not boards:
            W = paths[(j // 2) % len(paths)]
            q = _point_on(W, float(rng.uniform(0.3, 0.7)))
            if not scene.is_valid(q):
                continue
            c = _world_centre(scene, q, int(rng.choice(distal))) + rng.uniform(-0.02, 0.02, 3)
            table = _shape(rng, name, c)
        else:
            b = boards[int(rng.integers(len(boards)))]
            (sx, sy, sz), (x, y, z) = b["size"], b["xyz"]
            c = [x + rng.uniform(-0.45, 0.45) * sx, y + rng.uniform(-0.45, 0.45) * sy, 0.0]
            table = _shape(rng, name, c, resting_on=z + sz / 2)
        trial = scene.with_obstacles([*out, table])
        if all(trial.clearance(q) >= CLEAR for q in keep_free):
            out.append(table)
    if len(out) < k:
        raise RuntimeError(
            f"{scene.name}: placed only {len(out)} of {k} obstacles in {tries} tries"
        )
    return out


def write_obstacles(path: Path, tables: list[dict]) -> None:
    """The obstacles as an obstacles file (``gcscert refine-library --obstacles``)."""
    lines = []
    for t in tables:
        lines.append("[[obstacle]]")
        for key, val in t.items():
            lines.append(f"{key} = {json.dumps(val)}")
        lines.append("")
    path.write_text("\n".join(lines))


# ---------------------------------------------------------------------------------------------
# refinement and rebuilds


def refine_params(lib: RegionLibrary, args: argparse.Namespace):
    """The library's generator settings with the refinement's own ε and particle count."""
    from dataclasses import replace

    p = library_params(lib)
    return replace(
        p,
        epsilon=args.refine_epsilon or p.epsilon,
        num_particles=args.refine_particles or p.num_particles,
    )


def free_seeds(lib: RegionLibrary, scene) -> dict[str, np.ndarray]:
    """The library's recorded region seeds that are still free in ``scene`` (name#index -> q)."""
    seeds = {}
    for i, m in enumerate(lib.region_meta):
        q = np.asarray(m["seed"], dtype=float)
        if scene.is_valid(q) and scene.clearance(q) > 0:
            seeds[f"{m.get('name') or 'seed'}#{i}"] = q
    return seeds


def time_rebuild(
    lib: RegionLibrary,
    scene,
    jobs: int | None,
    queries: list[Query],
    *,
    serial: bool = False,
    progress: bool = False,
) -> dict:
    """A full rebuild on ``scene`` from the library's recorded seeds and settings: over local
    processes, or ``serial`` in this process (then its CPU seconds are measured too)."""
    seeds = free_seeds(lib, scene)
    t, c = time.perf_counter(), time.process_time()
    new = grow_library(
        scene,
        seeds,
        library_params(lib),
        seed=int(lib.meta.get("root_seed", 0)),
        progress=progress,
        **({"executor": "serial"} if serial else {"jobs": jobs}),
    )
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    return {
        "seconds": wall,
        **({"cpu_seconds": cpu} if serial else {}),  # the workers' CPU is not this process's
        "regions": len(new.regions),
        "seeds": len(seeds),
        "seeds_in_collision": len(lib.regions) - len(seeds),
        "grow_time": new.meta["grow_time"],
        "graph_time": new.meta["graph_time"],
        "method": "measured (grow_library, serial)" if serial else f"measured (grow_library, jobs={jobs})",
        "connected": int(sum(new.connects(np.array(q.start), np.array(q.goal)) for q in queries)),
    }


def write_rebuild_record(name: str, args: argparse.Namespace, path: Path) -> dict:
    """Time a full serial rebuild of ``name``'s library on the largest k's changed scene (the
    obstacles of this benchmark's ``--seed``) in this process, wall and CPU seconds, and write
    the record ``--rebuild-record`` reads (``--write-rebuild-record``; nothing else runs)."""
    scene = load_scene(name)
    lib = RegionLibrary.load(scene.default_library, scene)
    queries = pick_queries(scene, lib, args.queries, args.seed)
    tables = place_obstacles(
        scene, queries, [task_path(lib, q) for q in queries], max(args.k), args.seed
    )
    changed = scene.with_obstacles(tables)
    pairs = grasp_queries(changed, lib)
    print(f"{name}: rebuilding {len(lib.regions)} regions' still-free seeds, serially", flush=True)
    got = time_rebuild(lib, changed, 1, pairs, serial=True, progress=True)
    rec = {
        "wall": got["seconds"],
        "cpu": got["cpu_seconds"],
        **{k: got[k] for k in ("regions", "grow_time", "graph_time", "seeds", "connected")},
        "pairs": len(pairs),
        "obstacles": tables,
    }
    path.write_text(json.dumps(rec, indent=1, default=_json))
    print(f"{name}: rebuild {rec['wall']:.0f} s wall, {rec['cpu']:.0f} s CPU -> {path}", flush=True)
    return rec


def read_rebuild_record(path: Path | None, obstacles: list[dict]) -> dict | None:
    """A rebuild measured elsewhere (``--rebuild-record``): a JSON file with ``wall`` and ``cpu``
    (``time.process_time``) seconds of ``grow_library`` on the largest k's changed scene, its
    ``obstacles`` (they must be ``obstacles``: else None, with a notice), ``regions``,
    ``grow_time``, ``graph_time``, ``seeds``, ``connected`` and ``pairs``."""
    if path is None:
        return None
    rec = json.loads(Path(path).read_text())
    if not {"wall", "cpu"} <= set(rec):
        raise SystemExit(f"{path}: no 'wall' and 'cpu' seconds (a library header, not a record?)")
    if rec.get("obstacles") is not None and json.dumps(rec["obstacles"], sort_keys=True) != (
        json.dumps(obstacles, sort_keys=True)
    ):
        print(f"{path}: recorded for other obstacles than this scene's; not used", flush=True)
        return None
    return {
        "seconds": float(rec["wall"]),
        "cpu_seconds": float(rec["cpu"]),
        "regions": rec.get("regions"),
        "seeds": rec.get("seeds"),
        "grow_time": rec.get("grow_time"),
        "graph_time": rec.get("graph_time"),
        "connected": rec.get("connected"),
        "pairs": rec.get("pairs"),
        "method": (
            f"measured: grow_library on the largest k's changed scene from the library's "
            f"{rec.get('seeds', '?')} still-free seeds and recorded settings, one process, "
            f"serial (wall and CPU seconds; record {Path(path).name})"
        ),
    }


def estimate_rebuild(lib: RegionLibrary, scene, n: int, workers: int) -> dict:
    """The header's recorded build time, and a same-session estimate from ``n`` regrown regions."""
    recorded = float(lib.meta.get("grow_wall_total", lib.meta.get("grow_time", math.nan))) + float(
        lib.meta.get("graph_time", 0.0)
    )
    params = library_params(lib)
    rng = np.random.default_rng(0)
    times = []
    for i in rng.permutation(len(lib.regions))[:n]:
        q = np.asarray(lib.region_meta[int(i)]["seed"], dtype=float)
        if not scene.is_valid(q):
            continue
        t = time.perf_counter()
        grow_region(scene, q, params, np.random.default_rng(int(i)))
        times.append(time.perf_counter() - t)
    per = float(np.mean(times)) if times else math.nan
    estimate = per * len(lib.regions) / workers + float(lib.meta.get("graph_time", 0.0))
    return {
        "seconds": recorded,
        "recorded": recorded,
        "session_estimate": estimate,
        "per_region": per,
        "regrown_sample": len(times),
        "method": "recorded in the header (grow_wall_total + graph_time)",
    }


# ---------------------------------------------------------------------------------------------
# the benchmark


def run_scene(name: str, args: argparse.Namespace, out: Path) -> dict:
    scene = load_scene(name)
    lib = RegionLibrary.load(scene.default_library, scene)
    queries = pick_queries(scene, lib, args.queries, args.seed)
    all_q = grasp_queries(scene, lib)
    paths = [task_path(lib, q) for q in queries]
    t = time.perf_counter()
    tables = place_obstacles(scene, queries, paths, max(args.k), args.seed)
    print(
        f"{name}: {len(queries)} queries, {len(tables)} obstacles placed in {time.perf_counter() - t:.1f} s",
        flush=True,
    )
    result = {
        "scene": name,
        "library": str(scene.default_library.relative_to(ROOT)),
        "queries": [q.name for q in queries],
        "k": {},
    }
    ref_arms = available_arms(["GCSStar", "DrakeGCS"])
    for k in args.k:
        t_k = time.perf_counter()
        changed = scene.with_obstacles(tables[:k])
        write_obstacles(out / f"{name}_k{k}.toml", tables[:k])
        t, cpu = time.perf_counter(), time.process_time()
        refined = refine_library(  # jobs=1: in this process, so its CPU time is this process's
            lib,
            changed,
            refine_params(lib, args),
            samples=args.refine_samples,
            seed=args.seed,
            jobs=1,
        )
        refine_s = time.perf_counter() - t
        refine_cpu = time.process_time() - cpu
        rpath = refined.save(out / f"{name}_k{k}_refined.npz")
        info = refined.meta["refined_for"]
        # every region of each library (region indices differ once regions are added or dropped)
        stale_hit = audit_change(
            lib, changed, scene, range(len(lib.regions)), samples=500, seed=args.seed
        )
        ref_hit = audit_change(
            refined, changed, scene, range(len(refined.regions)), samples=500, seed=args.seed
        )
        row = {
            "obstacles": tables[:k],
            "refine_seconds": refine_s,
            "refine_cpu_seconds": refine_cpu,
            "refine_params": {
                "epsilon": args.refine_epsilon,
                "num_particles": args.refine_particles,
                "samples": args.refine_samples,
            },
            "connected": [
                sum(L.connects(np.array(q.start), np.array(q.goal)) for q in all_q)
                for L in (lib, refined)
            ],
            "refined_for": info,
            "interfaces": [len(lib.interfaces), len(refined.interfaces)],
            "audit_stale": stale_hit,
            "audit_refined": ref_hit,
        }
        print(
            f"{name} k={k}: refine {refine_s:.1f} s (CPU {refine_cpu:.1f} s): {info['invaded']} invaded, {info['cut']} cut, "
            f"{info['regrown']} regrown, {info['added']} added ({info.get('reconnected', 0)} reconnecting), "
            f"{len(info['dropped'])} dropped (screen {info['screen_time']:.0f} s, cuts {info['cut_time']:.0f} s, "
            f"graph {info['graph_time']:.0f} s, reconnect {info.get('reconnect_time', 0):.0f} s); new-obstacle samples "
            f"{stale_hit[0]}/{stale_hit[1]} stale -> {ref_hit[0]}/{ref_hit[1]} refined; grasp pairs connected "
            f"{row['connected'][0]} -> {row['connected'][1]}",
            flush=True,
        )
        # OMPL ignores seed 0 (each job then draws a time seed and the per-query logs of one
        # experiment no longer merge): the runs use seed + 1
        base = {"runs": 1, "seed": args.seed + 1, "scene_changes": changed.changes, "probes": 2000}
        folder = out / f"{name}_k{k}"
        groups = [
            (
                "stale",
                str(scene.default_library),
                ["CertifiedGCS", "RRTConnect+cert"],
                args.time,
                {},
                True,
            ),
            ("ref", str(scene.default_library), ref_arms, args.ref_time, {}, True),
            (
                "drop",
                str(scene.default_library),
                ["CertifiedGCS"],
                args.time,
                {"stale_regions": "drop"},
                True,
            ),
            ("refined", str(rpath), ["CertifiedGCS"], args.time, {}, False),
        ]
        records = []
        pool = ThreadPoolExecutor(
            max_workers=args.jobs or os.cpu_count() or 1
        )  # job processes at once
        for group, library, arms, limit, params, stale in groups:
            if not arms:
                continue
            res = run_benchmark(
                name,
                library,
                queries,
                arms,
                time_limit=limit,
                out_dir=folder / group,
                planner_params=params,
                stale_library=stale,
                experiment=f"stale-{group}",
                executor=pool,
                **base,
            )
            for r in res.records:
                suffix = {
                    "stale": "+stale",
                    "ref": "+stale",
                    "drop": "+drop",
                    "refined": "+refined",
                }[group]
                r.arm = r.arm if r.arm.endswith("+cert") else r.arm + suffix
            records.extend(res.records)
        pool.shutdown()
        row["refined_fallback"] = fallback_answers(folder / "refined" / "benchmark.db")
        row["table"] = summary_table(records)
        row["summary"] = [_summary_dict(s) for s in summarize(records)]
        row["wall_seconds"] = time.perf_counter() - t_k
        print(row["table"], flush=True)
        result["k"][str(k)] = row
        (out / "stale.json").write_text(json.dumps([*RESULTS, result], indent=1, default=_json))
    record = read_rebuild_record(args.rebuild_record, tables[: max(args.k)])
    if record is not None:
        result["rebuild"] = record
    elif name in (args.rebuild or []):
        changed = scene.with_obstacles(tables[: max(args.k)])
        result["rebuild"] = time_rebuild(lib, changed, args.jobs, all_q)
    else:
        result["rebuild"] = estimate_rebuild(
            lib,
            scene.with_obstacles(tables[: max(args.k)]),
            args.regrow_sample,
            args.jobs or os.cpu_count() or 1,
        )
    print(
        f"{name}: rebuild {result['rebuild']['seconds']:.0f} s ({result['rebuild']['method']}); grasp pairs "
        f"connected {result['rebuild'].get('connected', '?')}",
        flush=True,
    )
    return result


def fallback_answers(db: Path) -> list[int] | None:
    """[certified runs planned on the regions before refinement, certified runs] of a
    benchmark database (None when it has no such column: an older planner)."""
    if not db.is_file():
        return None
    with contextlib.closing(sqlite3.connect(db)) as conn:
        cols = {r[1] for r in conn.execute("PRAGMA table_info(runs)")}
        if "regions_before_refinement" not in cols:
            return None
        rows = conn.execute("SELECT regions_before_refinement FROM runs WHERE certified = 1").fetchall()
    return [sum(int(r[0] or 0) for r in rows), len(rows)]


def _summary_dict(s) -> dict:
    return {
        "arm": s.arm,
        "queries": len(s.queries),
        "certified_queries": s.certified_queries,
        "certified": s.certified,
        "colliding": s.colliding,
        "uncertified": s.uncertified,
        "no_answer": s.no_answer,
        "solved": s.solved,
        "t_first_certified_median": s.t_first_certified_median,
        "cost_ratio_median": s.cost_ratio_median,
        "t_first_certified": list(s.t_first_certified),
        "cost_ratios": list(s.cost_ratios),
    }


def _json(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


def markdown(results: list[dict]) -> str:
    """The tables of docs/results.md."""
    out = []
    for res in results:
        reb = res.get("rebuild", {})
        out.append(f"### {res['scene']} ({len(res['queries'])} queries)\n")
        cpu = "cpu_seconds" in reb
        head = "refine (s) | rebuild (s) | speed-up"
        if cpu:
            head = "refine wall / CPU (s) | rebuild wall / CPU (s) | speed-up wall / CPU"
        out.append(
            "| k | invaded / cut / regrown / added / dropped | new-obstacle samples, stale → refined | interfaces | grasp pairs connected | "
            + head
            + " |"
        )
        out.append("| ---: | --- | --- | --- | --- | ---: | ---: | ---: |")
        for k, row in res["k"].items():
            f = row["refined_for"]
            sa, ra = row["audit_stale"], row["audit_refined"]
            rb = reb.get("seconds", math.nan)
            times = f"{row['refine_seconds']:.1f} | {rb:.0f} | {rb / row['refine_seconds']:.0f}×"
            if cpu and "refine_cpu_seconds" in row:
                rc, rbc = row["refine_cpu_seconds"], reb["cpu_seconds"]
                times = (
                    f"{row['refine_seconds']:.1f} / {rc:.1f} | {rb:.0f} / {rbc:.0f} | "
                    f"{rb / row['refine_seconds']:.1f}× / {rbc / rc:.1f}×"
                )
            out.append(
                f"| {k} | {f['invaded']} / {f['cut']} / {f['regrown']} / {f['added']} / {len(f['dropped'])} | {sa[0]}/{sa[1]} → {ra[0]}/{ra[1]} | "
                f"{row['interfaces'][0]} → {row['interfaces'][1]} | {row['connected'][0]} → {row['connected'][1]} | {times} |"
            )
        out.append("")
        out.append(
            f"Rebuild: {reb.get('seconds', math.nan):.0f} s"
            + (f" wall, {reb['cpu_seconds']:.0f} s CPU" if "cpu_seconds" in reb else "")
            + f", {reb.get('method', '?')}; grasp pairs the rebuilt "
            f"library connects: {reb.get('connected', '—')} (of the largest k's scene).\n"
        )
        for k, row in res["k"].items():
            out.append(f"k = {k}:\n")
            out.append(row["table"])
            fb = row.get("refined_fallback")
            if fb is not None:
                out.append(
                    f"\nCertifiedGCS+refined: {fb[0]} of its {fb[1]} certified answers came from "
                    "the regions before refinement (the refined graph refused the query: "
                    "`refined_fallback`)."
                )
            out.append("")
    return "\n".join(out)


RESULTS: list[dict] = []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["panda_shelf", "bimanual_shelf"])
    ap.add_argument("--k", nargs="+", type=int, default=[1, 3, 10])
    ap.add_argument("--queries", type=int, default=6)
    ap.add_argument(
        "--time",
        type=float,
        default=5.0,
        help="time limit of CertifiedGCS and RRTConnect+cert runs (s)",
    )
    ap.add_argument(
        "--ref-time", type=float, default=10.0, help="time limit of GCS* and DrakeGCS runs (s)"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--refine-epsilon",
        type=float,
        default=0.05,
        help="acceptance test ε of the refinement's cuts (0: the library's own)",
    )
    ap.add_argument(
        "--refine-particles",
        type=int,
        default=300,
        help="particles per round of the refinement's cuts (0: the library's own)",
    )
    ap.add_argument("--refine-samples", type=int, default=1000, help="screen samples per region")
    ap.add_argument(
        "--rebuild", nargs="*", default=["panda_shelf"], help="scenes whose full rebuild is timed"
    )
    ap.add_argument(
        "--rebuild-record",
        type=Path,
        default=None,
        help="JSON of a rebuild measured elsewhere (wall, cpu, obstacles, ...): the speed-ups "
        "are computed against it (wall/wall and CPU/CPU) for the scene whose obstacles it names",
    )
    ap.add_argument(
        "--write-rebuild-record",
        type=Path,
        default=None,
        metavar="FILE",
        help="only time a serial rebuild of the (one) scene's library on the largest k's changed "
        "scene, wall and CPU seconds, and write the record --rebuild-record reads",
    )
    ap.add_argument(
        "--regrow-sample",
        type=int,
        default=4,
        help="regions regrown for the rebuild estimate elsewhere",
    )
    ap.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="benchmark job processes at once and worker processes of the timed rebuild (default: all cores)",
    )
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "stale")
    args = ap.parse_args()
    if args.write_rebuild_record is not None:
        if len(args.scenes) != 1:
            raise SystemExit("--write-rebuild-record: name one scene (--scenes NAME)")
        write_rebuild_record(args.scenes[0], args, args.write_rebuild_record)
        return
    args.out = args.out.resolve()  # jobs run in a temporary folder: library paths must be absolute
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    for name in args.scenes:
        RESULTS.append(run_scene(name, args, args.out))
        (args.out / "stale.json").write_text(json.dumps(RESULTS, indent=1, default=_json))
    md = markdown(RESULTS)
    (args.out / "stale.md").write_text(md + "\n")
    print(md)
    print(f"total {time.perf_counter() - t0:.0f} s; load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
