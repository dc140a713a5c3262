"""The paper's experiments on our scenes; each writes JSON + markdown under ``results/``.

1. :func:`contamination`: interface and volume statistics per shipped library, and the k-link
   dimension series (contamination and colliding reference answers vs k).
2. :func:`answer_failure`: GCS* answers on the task queries (pairs of grasp configurations the
   library connects) judged by ``verify_path``: how many collide, how deep, how long.
3. :func:`head_to_head`: CertifiedGCS against GCS* (and Drake's GcsTrajectoryOptimization when
   pydrake is installed) in OMPL's Benchmark on the same queries.
4. :func:`sampling_planners`: RRT-Connect / BIT* / AIT* with both motion validators.
5. :func:`remedies`: uniform erosion sweep and a stricter acceptance contract.
6. :func:`aerial` (``harness/aerial.py``): the twelve aerial worlds, their libraries' audit and
   the head to head of every arm on each world's queries.
7. :func:`sos_regions` (``harness/sos_regions.py``): C-IRIS's sums-of-squares certified regions
   against ours from the same seeds on a 2-DOF testbed, and our planner on both (needs pydrake).
8. :func:`carried` (``harness/carried.py``): a bottle carried between shelves (the reference's
   penetration, bottle and robot apart, beside the certified answer) and a handover between arms.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..certify.certificate import verify_path
from ..regions.audit import audit_library
from ..regions.library import RegionLibrary
from ..regions.shipped import scene_library
from ..scene import load_scene
from .aerial import aerial  # noqa: F401 - experiment 6, re-exported
from .carried import carried  # noqa: F401 - experiment 8, re-exported
from .records import write_experiment
from .sos_regions import sos_regions  # noqa: F401 - experiment 7, re-exported

#: Scenes whose default libraries ship with the package (the contamination experiment audits them).
SHIPPED_SCENES = ("floorplan2d", "panda_shelf", "bimanual_shelf")
KLINK = (2, 3, 5, 7, 10, 14)


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


# ----------------------------------------------------------------------------------------------
# queries and verdicts


def named_pairs(scene: Any, library: RegionLibrary, prefix: str = "grasp") -> list[tuple[str, str]]:
    """Pairs of named configurations (names starting with ``prefix``) the library connects."""
    named = {k: v for k, v in scene.named_configurations.items() if k.startswith(prefix)}
    names = sorted(named)
    return [(a, b) for i, a in enumerate(names) for b in names[i + 1 :] if library.connects(named[a], named[b])]


@dataclass(frozen=True)
class AnswerVerdict:
    """A planner's answer to one query and what the judge says of it (mm, shares in 0..1)."""

    query: str
    solved: bool
    claimed_cost: float
    certified: bool
    colliding: bool
    max_penetration_mm: float
    colliding_fraction: float
    longest_colliding_share: float
    solve_time: float


def judge_reference(scene: Any, library: RegionLibrary, pairs: Sequence[tuple[str, str]], *, probes: int = 2000,
                    timeout: float = 60.0, executor: Any = None, out: Path | None = None, resume: bool = False,
                    progress: Any = None) -> list[AnswerVerdict]:
    """GCS* on each pair, its answer judged by ``verify_path``.

    Here, one pair after the other, or on ``executor`` (any executor or a dask ``Client``: one
    task per pair, the scene and library found on the worker as a benchmark job finds them).
    With ``out``, each verdict is kept in ``out/jobs`` as it comes, and ``resume`` takes the kept
    ones (same pair, settings, scene, library and code) instead of solving again.
    """
    if executor is None and out is None:
        return [_judge_pair(scene, library, a, b, probes, timeout) for a, b in pairs]
    from ..scene.identity import SceneIdentity
    from .cluster import (
        Lost,
        ResultStore,
        code_version,
        file_hash,
        is_dask_client,
        job_key,
        run_tasks,
        share,
    )

    lib_path = str(library.path)
    lib_hash = file_hash(lib_path)
    names = [f"{a}-{b}" for a, b in pairs]
    keys = [job_key({"task": "answers", "pair": [a, b], "probes": probes, "timeout": timeout,
                     "scene": scene.geometry_hash, "library": lib_hash, "code": code_version()}) for a, b in pairs]
    store = ResultStore(Path(out) / "jobs") if out is not None else None
    if executor is None:
        fn, args = (lambda pair: asdict(_judge_pair(scene, library, *pair, probes, timeout))), ()
    else:
        shipped = share(executor, Path(lib_path).read_bytes()) if is_dask_client(executor) else None
        fn, args = judge_task, (SceneIdentity.of(scene), lib_path, lib_hash, shipped, probes, timeout)
    done = run_tasks(fn, list(pairs), names=names, keys=keys, executor=executor, store=store, resume=resume,
                     args=args, progress=progress)
    return [AnswerVerdict(n, False, math.inf, False, False, 0.0, 0.0, 0.0, math.nan) if isinstance(d, Lost)
            else AnswerVerdict(**d) for n, d in zip(names, done)]


def _judge_pair(scene: Any, library: RegionLibrary, a: str, b: str, probes: int, timeout: float) -> AnswerVerdict:
    """GCS* from named configuration ``a`` to ``b`` within ``timeout`` s, judged."""
    from ..planners.gcs_star import gcs_star

    qs, qg = scene.named(a), scene.named(b)
    t = time.perf_counter()
    deadline = t + timeout
    res = gcs_star(library, qs, qg, should_stop=lambda deadline=deadline: time.perf_counter() > deadline)
    dt = time.perf_counter() - t
    if not res.solved:
        return AnswerVerdict(f"{a}-{b}", False, math.inf, False, False, 0.0, 0.0, 0.0, dt)
    v = verify_path(scene, res.waypoints, probes)
    return AnswerVerdict(f"{a}-{b}", True, res.cost, v.certified, v.colliding_probes > 0, v.max_penetration_mm,
                         v.colliding_fraction, v.longest_colliding_share, dt)


def judge_task(pair: tuple[str, str], scene: Any, library: str, library_hash: str, shipped: bytes | None,
               probes: int, timeout: float) -> dict[str, Any]:
    """One pair of :func:`judge_reference` on a worker (``scene``: a ``SceneIdentity``)."""
    from .cluster import worker_inputs

    sc, lib = worker_inputs(scene, library, library_hash, shipped)
    return asdict(_judge_pair(sc, lib, *pair, probes, timeout))


def _answer_stats(verdicts: Sequence[AnswerVerdict]) -> dict[str, Any]:
    solved = [v for v in verdicts if v.solved]
    coll = [v for v in solved if v.colliding]
    depths = [v.max_penetration_mm for v in coll]
    return {
        "queries": len(verdicts),
        "answered": len(solved),
        "uncertified": sum(not v.certified for v in solved),
        "colliding": len(coll),
        "depth_median_mm": float(np.median(depths)) if depths else 0.0,
        "depth_max_mm": float(max(depths)) if depths else 0.0,
        "longest_stretch_max": float(max((v.longest_colliding_share for v in coll), default=0.0)),
        "solve_time_median": float(np.median([v.solve_time for v in verdicts])) if verdicts else math.nan,
    }


# ----------------------------------------------------------------------------------------------
# 1. contamination


def contamination(out: Path = Path("results/contamination"), *, samples: int = 2000, klink: Sequence[int] = KLINK,
                  answers: bool = True, seed: int = 0) -> dict[str, Any]:
    """Interface vs volume statistics per shipped library, and the k-link dimension series."""
    rows = []
    for scene_name in SHIPPED_SCENES:
        scene = load_scene(scene_name)
        lib = scene_library(scene, required=False)
        if lib is None:
            continue
        lib_name = lib.path.stem
        rep = audit_library(lib, scene, samples, rng=seed)
        rows.append({"scene": scene_name, "library": lib_name, "dim": scene.dim, "regions": lib.num_regions,
                     "interfaces": len(lib.interfaces), "interface_contamination": rep.interface_contamination,
                     "interface_colliding": rep.interface_colliding, "interface_samples": rep.interface_samples,
                     "volume_contamination": rep.volume_contamination})
    series = []
    for k in klink:
        scene = load_scene("klink", k=k)
        lib = scene_library(scene, required=False)
        if lib is None:
            continue
        rep = audit_library(lib, scene, samples, rng=seed)
        row = {"k": k, "regions": lib.num_regions, "interfaces": len(lib.interfaces),
               "interface_contamination": rep.interface_contamination, "volume_contamination": rep.volume_contamination}
        if answers:
            stats = _answer_stats(judge_reference(scene, lib, named_pairs(scene, lib, prefix="")))
            row.update({"answers_total": stats["answered"], "answers_colliding": stats["colliding"],
                        "answers_uncertified": stats["uncertified"]})
        series.append(row)
    md = ["# Contamination", "", f"Uniform samples: {samples} on interfaces, {samples} in region volumes (seed {seed}).", "",
          "| scene | library | DOF | regions | interfaces | interface contamination | volume contamination |",
          "| --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    md += [f"| {r['scene']} | {r['library']} | {r['dim']} | {r['regions']} | {r['interfaces']} | {_pct(r['interface_contamination'])} "
           f"({r['interface_colliding']}/{r['interface_samples']}) | {_pct(r['volume_contamination'])} |" for r in rows]
    if series:
        md += ["", "## k-link series", "", "| k | regions | interfaces | interface | volume | reference answers colliding |",
               "| ---: | ---: | ---: | ---: | ---: | ---: |"]
        md += [f"| {r['k']} | {r['regions']} | {r['interfaces']} | {_pct(r['interface_contamination'])} | "
               f"{_pct(r['volume_contamination'])} | {r.get('answers_colliding', '—')} / {r.get('answers_total', '—')} |" for r in series]
    data = {"libraries": rows, "klink": series, "samples": samples, "seed": seed}
    data["files"] = write_experiment(out, "contamination", data, "\n".join(md))
    return data


# ----------------------------------------------------------------------------------------------
# 2. answer-level failure


def answer_failure(scene_name: str = "bimanual_shelf", library: str | None = None,
                   out: Path = Path("results/answers"), *, probes: int = 2000, timeout: float = 60.0,
                   limit: int | None = None, executor: Any = None, resume: bool = False,
                   progress: Any = None) -> dict[str, Any]:
    """GCS* answers on the task queries (grasp pairs the library connects; the first ``limit``), judged.

    Each verdict is kept in ``out/jobs`` as it comes (``resume`` takes them back); ``executor``
    solves the queries there (:func:`judge_reference`).
    """
    scene = load_scene(scene_name)
    lib = scene_library(scene, library)
    pairs = named_pairs(scene, lib)
    total = len(pairs)
    pairs = pairs[:limit] if limit else pairs
    verdicts = judge_reference(scene, lib, pairs, probes=probes, timeout=timeout, executor=executor, out=out,
                               resume=resume, progress=progress)
    stats = _answer_stats(verdicts)
    md = [f"# Answer-level failure of GCS* on {scene_name}", "",
          f"{len(pairs)} of {total} task queries; GCS* time limit {timeout:g} s per query; answers judged by verify_path.", "",
          (f"{stats['colliding']} of {stats['answered']} answered task queries collide under 2000 probes "
           f"({stats['uncertified']} fail the certificate); penetration median {stats['depth_median_mm']:.1f} mm, "
           f"max {stats['depth_max_mm']:.1f} mm; longest colliding stretch {_pct(stats['longest_stretch_max'])} of a path."), "",
          "| query | claimed cost | certified | max penetration (mm) | in collision | longest stretch |",
          "| --- | ---: | :---: | ---: | ---: | ---: |"]
    md += [f"| {v.query} | {v.claimed_cost:.4f} | {'yes' if v.certified else 'no'} | {v.max_penetration_mm:.1f} | "
           f"{_pct(v.colliding_fraction)} | {_pct(v.longest_colliding_share)} |" for v in verdicts if v.solved]
    data = {"scene": scene_name, "summary": stats, "timeout": timeout, "task_queries": total,
            "answers": [asdict(v) for v in verdicts]}
    data["files"] = write_experiment(out, f"answers_{scene_name}", data, "\n".join(md))
    return data


# ----------------------------------------------------------------------------------------------
# 3 + 4. head to head and sampling planners (OMPL Benchmark)


def _bench_queries(scene: Any, lib: RegionLibrary, limit: int | None):
    from .records import grasp_queries

    qs = grasp_queries(scene, lib)
    return qs[:limit] if limit else qs


def head_to_head(scene_name: str = "bimanual_shelf", library: str | None = None, out: Path = Path("results/head_to_head"), *,
                 seeds: Sequence[int] = (0, 1, 2), time_limit: float = 60.0, limit: int | None = None, executor=None,
                 progress=None, drake_arms: Sequence[str] = ("DrakeGCS",),
                 certified_time: float | None = None, reuse_reference: bool = False,
                 resume: bool = False) -> dict[str, Any]:
    """CertifiedGCS (one run per seed) against GCS* on the task queries, in OMPL's Benchmark.

    ``time_limit`` (s) bounds every reference run; ``certified_time`` (default: the same) bounds
    CertifiedGCS's anytime runs (their time to the first certified answer is what is compared).
    ``reuse_reference`` runs CertifiedGCS only and takes the GCS* and Drake runs a previous run
    left in ``out`` (the reference planners do not change when ours does).

    ``drake_arms`` (``DrakeGCS``: corridor mode; ``DrakeGCS-full``: the whole library) also run
    Drake's GcsTrajectoryOptimization on the same queries; they are skipped with a one-line
    notice when pydrake is not installed, and ``()`` skips them.

    ``executor`` (any executor or a dask ``Client``) runs the jobs; ``resume`` keeps the jobs an
    interrupted run finished (:func:`~ompl_gcscert.harness.benchmark.run_benchmark`).
    """
    from ..planners.arms import available_arms
    from .benchmark import run_benchmark

    scene = load_scene(scene_name)
    lib = scene_library(scene, library)
    path = lib.path
    queries = _bench_queries(scene, lib, limit)
    if reuse_reference:
        stored = out / "reference" / "runs.json"
        if not stored.is_file():
            raise ValueError(f"--reuse-reference: no earlier GCS* runs in {stored}")
        names = {r["query"] for r in json.loads(stored.read_text())}
        missing = [q.name for q in queries if q.name not in names]
        if missing:
            raise ValueError(f"--reuse-reference: the stored GCS* runs lack {len(missing)} of the queries (e.g. {missing[0]})")
        for stale in out.glob("certified_s*"):  # the report reads every seed directory
            if int(stale.name.split("_s")[-1]) not in seeds:
                shutil.rmtree(stale)
        for s in seeds:
            shutil.rmtree(out / f"certified_s{s}", ignore_errors=True)
            run_benchmark(scene_name, str(path), queries, ["CertifiedGCS"], time_limit=certified_time or time_limit,
                          out_dir=out / f"certified_s{s}", experiment="head-to-head", executor=executor,
                          progress=progress, planner_params={"seed": str(s)}, resume=resume)
        return head_to_head_from_runs(out, scene_name)
    ref = run_benchmark(scene_name, str(path), queries, ["GCSStar"], time_limit=time_limit, out_dir=out / "reference",
                        experiment="head-to-head", executor=executor, progress=progress, resume=resume)
    ours = []
    for s in seeds:
        res = run_benchmark(scene_name, str(path), queries, ["CertifiedGCS"], time_limit=certified_time or time_limit,
                            out_dir=out / f"certified_s{s}",
                            experiment="head-to-head", executor=executor, progress=progress, planner_params={"seed": str(s)},
                            resume=resume)
        ours.append(res.records)
    drake = {}
    for arm in available_arms(drake_arms):
        res = run_benchmark(scene_name, str(path), queries, [arm], time_limit=time_limit, out_dir=out / arm.lower(),
                            experiment="head-to-head", executor=executor, progress=progress, resume=resume)
        drake[arm] = res.records
    return head_to_head_report(scene_name, [q.name for q in queries], ref.records, ours, list(seeds), time_limit, out,
                                drake=drake)


def head_to_head_from_runs(out: Path = Path("results/head_to_head"), scene_name: str = "bimanual_shelf") -> dict[str, Any]:
    """Rebuild the head-to-head report from the ``runs.json`` files a previous run wrote."""
    from ..planners.arms import DRAKE_ARMS
    from .records import record_from_json

    def load(d: Path):
        return [record_from_json(r) for r in json.loads((d / "runs.json").read_text())]

    ref = load(out / "reference")
    dirs = sorted(out.glob("certified_s*"))
    ours = [load(d) for d in dirs]
    seeds = [int(d.name.split("_s")[-1]) for d in dirs]
    queries = list(dict.fromkeys(r.query for r in ref))
    t = max((r.time for r in ref if math.isfinite(r.time)), default=math.nan)
    drake = {a: load(out / a.lower()) for a in DRAKE_ARMS if (out / a.lower() / "runs.json").is_file()}
    return head_to_head_report(scene_name, queries, ref, ours, seeds, t, out, drake=drake)


def _drake_cell(records, query: str) -> dict[str, Any]:
    """One Drake arm's judged answer to ``query`` (absent: not solved)."""
    r = next((x for x in records if x.query == query), None)
    if r is None:
        return {"solved": False, "certified": False, "colliding": False, "cost": math.inf, "time": math.nan}
    return {"solved": r.solved, "certified": r.certified, "colliding": r.colliding_probes > 0,
            "cost": r.length if r.solved else math.inf, "time": r.time, "error": r.error}


def _judged(certified: bool, colliding: bool, solved: bool) -> str:
    """The judge's word for one delivered answer (or its absence)."""
    return "valid" if certified else ("collides" if colliding else ("uncertified" if solved else "no answer"))


def head_to_head_report(scene_name, query_names, ref_records, ours, seeds, time_limit, out, drake=None) -> dict[str, Any]:
    """The head-to-head table and JSON from judged runs: GCS* (``ref_records``), CertifiedGCS per seed
    (``ours``, one record list per seed) and the Drake arms (``drake``: arm -> records)."""
    class _Q:  # the loop below reads q.name
        def __init__(self, name):
            self.name = name

    queries = [_Q(n) for n in query_names]

    class _Ref:
        records = ref_records

    ref = _Ref
    rows = []
    for qi, q in enumerate(queries):
        r = next(x for x in ref.records if x.query == q.name)
        mine = [next(x for x in recs if x.query == q.name) for recs in ours]
        certified = [m for m in mine if m.certified]
        costs = [m.length for m in certified]
        rows.append({
            "query": q.name,
            "reference_solved": r.solved, "reference_certified": r.certified, "reference_colliding": r.colliding_probes > 0,
            "reference_cost": r.length if r.solved else math.inf, "reference_time": r.time,
            "certified_runs": len(certified), "runs": len(mine), "refused_runs": sum(not m.solved for m in mine),
            "invalid_runs": sum(m.solved and not m.certified for m in mine),
            "cost_median": float(np.median(costs)) if costs else math.inf,
            "cost_cv": float(np.std(costs) / np.mean(costs)) if len(costs) > 1 else 0.0,
            "t_first_median": float(np.median([m.time_to_first_certified for m in certified])) if certified else math.inf,
        })
        if drake:
            rows[-1]["drake"] = {arm: _drake_cell(recs, q.name) for arm, recs in drake.items()}
    valid = [x for x in rows if x["reference_certified"] and x["certified_runs"]]
    rescued = [x for x in rows if x["reference_solved"] and not x["reference_certified"] and x["certified_runs"]]
    summary = {
        "queries": len(rows),
        "reference_unsolved": sum(not x["reference_solved"] for x in rows),
        "reference_invalid": sum(x["reference_solved"] and not x["reference_certified"] for x in rows),
        "reference_colliding": sum(x["reference_colliding"] for x in rows),
        "certified_queries": sum(x["certified_runs"] > 0 for x in rows),
        "certified_invalid_runs": sum(x["invalid_runs"] for x in rows),
        "refused_queries": sum(x["certified_runs"] == 0 for x in rows),
        "t_first_median": float(np.median([x["t_first_median"] for x in rows if math.isfinite(x["t_first_median"])])) if any(math.isfinite(x["t_first_median"]) for x in rows) else math.inf,
        "reference_time_median": float(np.median([x["reference_time"] for x in rows])) if rows else math.nan,
        "equal_cost_where_reference_valid": sum(abs(x["cost_median"] - x["reference_cost"]) <= 1e-4 * x["reference_cost"] for x in valid),
        "reference_valid_and_certified": len(valid),
        "rescued": len(rescued),
        "rescue_premium_median": float(np.median([x["cost_median"] / x["reference_cost"] - 1 for x in rescued if math.isfinite(x["reference_cost"])])) if rescued else math.nan,
        "cost_cv_median": float(np.median([x["cost_cv"] for x in rows if x["certified_runs"] > 1])) if any(x["certified_runs"] > 1 for x in rows) else 0.0,
        "seeds": list(seeds),
    }
    for arm in drake or {}:
        cells = [x["drake"][arm] for x in rows]
        ok = [(c, x) for c, x in zip(cells, rows) if c["certified"] and x["reference_certified"]]
        summary.setdefault("drake", {})[arm] = {
            "unsolved": sum(not c["solved"] for c in cells),
            "invalid": sum(c["solved"] and not c["certified"] for c in cells),
            "colliding": sum(c["colliding"] for c in cells),
            "time_median": float(np.median([c["time"] for c in cells])) if cells else math.nan,
            "cost_over_reference_median": float(np.median([c["cost"] / x["reference_cost"] for c, x in ok])) if ok else math.nan,
        }
    md = [f"# Head to head on {scene_name}: CertifiedGCS vs GCS*", "",
          f"{summary['queries']} task queries; CertifiedGCS with seeds {list(seeds)}; every delivered path judged by verify_path.", "",
          f"- GCS* time limit {time_limit:.0f} s; queries it did not answer in time: {summary['reference_unsolved']}",
          f"- reference answers that fail the judge: **{summary['reference_invalid']}** ({summary['reference_colliding']} probe-confirmed collisions)",
          f"- CertifiedGCS: certified answers on **{summary['certified_queries']}** queries, invalid runs **{summary['certified_invalid_runs']}**, refusals {summary['refused_queries']}",
          f"- time to first certified (median) **{summary['t_first_median']:.3f} s**; GCS* solve time (median, unverified) {summary['reference_time_median']:.3f} s",
          f"- equal cost (1e-4 relative) on {summary['equal_cost_where_reference_valid']} of {summary['reference_valid_and_certified']} queries whose reference answer is valid",
          f"- rescued queries {summary['rescued']}, median cost premium {100 * summary['rescue_premium_median']:.1f} %" if rescued else "- rescued queries 0",
          f"- certified cost variation over seeds: median coefficient of variation {100 * summary['cost_cv_median']:.3f} %"]
    for arm, d in summary.get("drake", {}).items():
        md.append(f"- {arm} (Drake's GcsTrajectoryOptimization, {'full library' if arm.endswith('-full') else 'Dijkstra corridor'}): "
                  f"no answer {d['unsolved']}, answers that fail the judge **{d['invalid']}** ({d['colliding']} colliding), "
                  f"median time {d['time_median']:.3f} s, median cost / GCS* (both valid) {d['cost_over_reference_median']:.4f}")
    arms = list(drake or {})
    md += ["", "| query | GCS* cost | GCS* judged | certified runs | our median cost | first certified (s) |"
           + "".join(f" {a} cost | {a} judged |" for a in arms),
           "| --- | ---: | :---: | ---: | ---: | ---: |" + " ---: | :---: |" * len(arms)]
    md += [f"| {x['query']} | {x['reference_cost']:.4f} | {_judged(x['reference_certified'], x['reference_colliding'], x['reference_solved'])} | "
           f"{x['certified_runs']}/{x['runs']} | {x['cost_median']:.4f} | {x['t_first_median']:.3f} |"
           + "".join(f" {x['drake'][a]['cost']:.4f} | {_judged(x['drake'][a]['certified'], x['drake'][a]['colliding'], x['drake'][a]['solved'])} |" for a in arms) for x in rows]
    data = {"scene": scene_name, "summary": summary, "queries": rows, "planners": _planner_rows(rows),
            "cost_ratio_label": "delivered cost / GCS* claimed cost (queries GCS* answered)"}
    data["files"] = write_experiment(out, "head_to_head", data, "\n".join(md))
    return data


def _planner_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per-planner outcome counts over the queries, for ``figures.plot_head_to_head``.

    A query counts as *certified* for CertifiedGCS when any seed's run certified, *invalid* when
    none did but some delivered a path that fails the judge, else *refused*. The cost ratio is a
    planner's delivered cost over GCS*'s claimed cost (its modeled optimum, valid or not), on the
    queries GCS* answered; times in seconds.
    """
    def med(v: Sequence[float]) -> float | None:
        v = [float(a) for a in v if math.isfinite(a)]
        return float(np.median(v)) if v else None

    answered = [x for x in rows if x["reference_solved"] and math.isfinite(x["reference_cost"])]
    ref_ok = [x for x in rows if x["reference_certified"]]
    ours_ok = [x for x in rows if x["certified_runs"]]
    return [
        {"name": "GCS*",
         "invalid": sum(x["reference_solved"] and not x["reference_certified"] for x in rows),
         "certified": len(ref_ok), "refused": sum(not x["reference_solved"] for x in rows),
         "t_first_median": med([x["reference_time"] for x in rows if x["reference_solved"]]),
         "cost_ratio_median": 1.0 if answered else None},
        {"name": "CertifiedGCS",
         "invalid": sum(not x["certified_runs"] and x["invalid_runs"] > 0 for x in rows),
         "certified": len(ours_ok), "refused": sum(not x["certified_runs"] and not x["invalid_runs"] for x in rows),
         "t_first_median": med([x["t_first_median"] for x in ours_ok]),
         "cost_ratio_median": med([x["cost_median"] / x["reference_cost"] for x in answered if x["certified_runs"]])},
    ] + [
        {"name": arm,
         "invalid": sum(c["solved"] and not c["certified"] for c in cells),
         "certified": sum(c["certified"] for c in cells), "refused": sum(not c["solved"] for c in cells),
         "t_first_median": med([c["time"] for c in cells if c["solved"]]),
         "cost_ratio_median": med([c["cost"] / x["reference_cost"] for c, x in zip(cells, rows)
                                   if c["solved"] and x in answered])}
        for arm in (rows[0].get("drake", {}) if rows else {})
        for cells in [[x["drake"][arm] for x in rows]]
    ]


def sampling_planners(scene_name: str = "panda_shelf", library: str | None = None, out: Path = Path("results/sampling"), *,
                      arms: Sequence[str] = ("CertifiedGCS", "RRTConnect", "RRTConnect+cert", "BITstar", "BITstar+cert", "AITstar", "AITstar+cert"),
                      runs: int = 5, time_limit: float = 10.0, limit: int | None = None, executor=None, progress=None,
                      resume: bool = False) -> dict[str, Any]:
    """Share of delivered paths that certify, time to first certified, paired cost ratio.

    The cost ratio is paired by query (``harness.report``): an arm's certified cost over the best
    certified cost any arm found on the query, its median over the same queries for every arm.
    ``executor`` and ``resume`` as for :func:`~ompl_gcscert.harness.benchmark.run_benchmark`.
    """
    from .benchmark import run_benchmark
    from .report import summarize, summary_table

    scene = load_scene(scene_name)
    lib = scene_library(scene, library)
    path = lib.path
    queries = _bench_queries(scene, lib, limit)
    res = run_benchmark(scene_name, str(path), queries, list(arms), runs=runs, time_limit=time_limit, out_dir=out,
                        experiment="sampling", executor=executor, progress=progress, resume=resume)
    recs = res.records
    rows = [{"arm": s.arm, "runs": s.runs, "solved": s.solved, "certified": s.certified,
             "certified_share": s.certified / max(s.runs, 1),
             "queries_never_certified": len(s.queries) - s.certified_queries,
             "t_first_certified_median": s.t_first_certified_median,
             "t_final_median": s.t_final_median,
             "cost_ratio_median": s.cost_ratio_median} for s in summarize(recs)]
    md = [f"# Sampling-based planners on {scene_name}", "", (f"{len(queries)} queries x {runs} runs, {time_limit:g} s per run. "
          "Delivered path = OMPL's simplified path (raw path for the GCS planners)."), "",
          ("| planner | runs | certified share | queries never certified | first certified (median s) | "
          "final answer (median s) | cost / best certified (median) |"),
          "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    md += [f"| {r['arm']} | {r['runs']} | {_pct(r['certified_share'])} | {r['queries_never_certified']} | "
           f"{r['t_first_certified_median']:.3f} | {r['t_final_median']:.3f} | {r['cost_ratio_median']:.3f} |" for r in rows]
    md += ["", "## Benchmark summary", "", summary_table(recs)]
    data = {"scene": scene_name, "rows": rows, "db": str(res.db), "report": str(res.report)}
    data["files"] = write_experiment(out, "sampling", data, "\n".join(md))
    return data


# ----------------------------------------------------------------------------------------------
# 5. library remedies


def remedies(scene_name: str = "panda_shelf", library: str | None = None, out: Path = Path("results/remedies"), *,
             margins: Sequence[float] = (0.0, 0.005, 0.01, 0.02, 0.03, 0.05, 0.07, 0.1), samples: int = 2000,
             strict_scene: str | None = "klink:k=7", strict_seeds: int = 60, seed: int = 0, executor: Any = None,
             resume: bool = False) -> dict[str, Any]:
    """Erosion sweep (contamination vs connected task queries) and a stricter-contract rebuild.

    The rebuild grows its regions on ``executor`` (any executor or a dask ``Client``; default:
    local processes) and keeps them in ``out/strict_<i>.regions.npz`` as they come; ``resume``
    takes them back (same scene, settings and seed) and grows only the others.
    """
    scene = load_scene(scene_name)
    lib = scene_library(scene, library)
    pairs = [(a, b) for i, a in enumerate(sorted(k for k in scene.named_configurations if k.startswith("grasp")))
             for b in sorted(k for k in scene.named_configurations if k.startswith("grasp"))[i + 1 :]]
    sweep = []
    for delta in margins:
        regions = [P.erode(delta) for P in lib.regions]
        keep = [i for i, P in enumerate(regions) if not P.is_empty() and P.chebyshev()[1] > 1e-9]
        if not keep:
            sweep.append({"margin": delta, "regions": 0, "interfaces": 0, "interface_contamination": math.nan, "connected": 0})
            continue
        eroded = RegionLibrary([regions[i] for i in keep], meta=dict(lib.meta))
        rep = audit_library(eroded, scene, samples, rng=seed)
        connected = sum(eroded.connects(scene.named(a), scene.named(b)) for a, b in pairs)
        sweep.append({"margin": delta, "regions": len(keep), "interfaces": len(eroded.interfaces),
                      "interface_contamination": rep.interface_contamination, "volume_contamination": rep.volume_contamination,
                      "connected": connected, "pairs": len(pairs)})
    strict = None
    if strict_scene:
        strict = _strict_contract(strict_scene, strict_seeds, samples, seed, executor=executor, out=out, resume=resume)
    md = [f"# Library remedies on {scene_name}", "", "## Uniform erosion", "",
          "| margin (rad) | regions | interfaces | interface contamination | connected grasp pairs |", "| ---: | ---: | ---: | ---: | ---: |"]
    md += [f"| {r['margin']:g} | {r['regions']} | {r['interfaces']} | {_pct(r['interface_contamination'])} | {r['connected']} / {r.get('pairs', len(pairs))} |" for r in sweep]
    if strict:
        md += ["", f"## Stricter acceptance contract on {strict_scene}", "",
               "| contract | regions kept | unfinished | interfaces | interface contamination | build time (s) |", "| --- | ---: | ---: | ---: | ---: | ---: |"]
        md += [f"| {r['contract']} | {r['regions']} | {r['unfinished']} | {r['interfaces']} | {_pct(r['interface_contamination'])} | {r['build_time']:.0f} |" for r in strict]
    data = {"scene": scene_name, "erosion": sweep, "strict": strict}
    data["files"] = write_experiment(out, "remedies", data, "\n".join(md))
    return data


def _strict_contract(scene_name: str, n_seeds: int, samples: int, seed: int, *, executor: Any = None,
                     out: Path | None = None, resume: bool = False) -> list[dict[str, Any]]:
    """Default vs ε = 0.1 %, δ = 1 % with the test enforced as a gate (unfinished regions dropped)."""
    from ..regions.generator import GeneratorParams, RegionCheckpoint, grow_library
    from .cluster import as_executor

    scene = load_scene(scene_name)
    lo, hi = scene.bounds
    rng = np.random.default_rng(seed)
    seeds = []
    while len(seeds) < n_seeds:
        q = rng.uniform(lo, hi)
        if scene.is_valid(q):
            seeds.append(q)
    rows = []
    for n, (label, params) in enumerate((("default (ε = 1 %, δ = 5 %)", GeneratorParams()),
                          ("strict (ε = 0.1 %, δ = 1 %, 4x particles, 10x rounds), gate",
                           GeneratorParams(epsilon=0.001, delta=0.01, num_particles=4000, max_iterations_separating_planes=200)))):
        t = time.perf_counter()
        kept = None
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
        checkpoint = out / f"strict_{n}.regions.npz" if out is not None else None
        if resume and checkpoint is not None and checkpoint.is_file():
            kept = RegionCheckpoint.load(checkpoint)
        lib = grow_library(scene, np.array(seeds), params, seed=seed, progress=False, executor=as_executor(executor),
                           reuse=kept, checkpoint=checkpoint)
        dt = time.perf_counter() - t
        unfinished = [i for i, m in enumerate(lib.region_meta) if m.get("status") != "accepted"]
        if "gate" in label:
            keep = [i for i in range(lib.num_regions) if i not in unfinished]
            lib = RegionLibrary([lib.regions[i] for i in keep], meta=dict(lib.meta)) if keep else None
        rep = audit_library(lib, scene, samples, rng=seed) if lib is not None else None
        rows.append({"contract": label, "regions": 0 if lib is None else lib.num_regions, "unfinished": len(unfinished),
                     "interfaces": 0 if lib is None else len(lib.interfaces),
                     "interface_contamination": math.nan if rep is None else rep.interface_contamination, "build_time": dt})
    return rows
