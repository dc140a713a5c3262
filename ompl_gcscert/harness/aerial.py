"""The aerial experiment: twelve city worlds, their libraries' audit, and the head to head.

For each world ``aerial:world=K`` (``scenes/aerial.toml``; its shipped library
``scenes/aerial/worldK.npz``) :func:`aerial` audits the library (interface and volume
contamination, uniform samples) and runs the planner arms on the world's queries — pairs of
landing pads the library connects, longest first — in OMPL's Benchmark (``run_benchmark``): the
reference planners (GCS*, Drake's GCS on the corridor when pydrake is installed) with their own
time limit, then CertifiedGCS and the sampling planners with both motion validators. Every
delivered path faces the same judge (``verify_path``). The report pairs the arms by query over
all worlds and lists every reference answer that flies through a building while reporting
success, beside the certified answer to the same query.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..regions.audit import audit_library
from ..regions.shipped import scene_library
from ..scene import load_scene
from .records import Query, RunRecord, write_experiment

__all__ = [
    "AERIAL_ARMS",
    "REFERENCE_ARMS",
    "WORLDS",
    "aerial",
    "aerial_queries",
]

#: The worlds of the family (``aerial:world=K``).
WORLDS = tuple(range(12))
#: The arms of the head to head (the Drake arm is skipped with a notice without pydrake).
AERIAL_ARMS = (
    "CertifiedGCS",
    "GCSStar",
    "DrakeGCS",
    "RRTConnect",
    "RRTConnect+cert",
    "BITstar",
    "BITstar+cert",
    "AITstar",
    "AITstar+cert",
)
#: Arms that get the reference time limit.
REFERENCE_ARMS = ("GCSStar", "DrakeGCS", "DrakeGCS-full")


def aerial_queries(
    scene: Any,
    library: Any,
    limit: int | None = None,
    pairs: Sequence[tuple[str, str]] | None = None,
) -> list[Query]:
    """Pairs of landing pads (``pad_*``) the library connects, the longest flights first (ties by
    name); ``pairs`` names them instead; the first ``limit``."""
    named = {k: v for k, v in scene.named_configurations.items() if k.startswith("pad")}
    if pairs is None:
        names = sorted(named)
        pairs = [(a, b) for i, a in enumerate(names) for b in names[i + 1 :]]
        pairs.sort(
            key=lambda ab: (-round(float(np.linalg.norm(named[ab[0]] - named[ab[1]])), 6), ab)
        )
    out = []
    for a, b in pairs:
        qa, qb = scene.named(a), scene.named(b)
        if library.connects(qa, qb):
            out.append(Query(f"{a}-{b}", tuple(map(float, qa)), tuple(map(float, qb))))
    return out[:limit] if limit else out


def _pct(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{100 * x:.2f} %"


def aerial(
    out: Path = Path("results/aerial"),
    *,
    worlds: Sequence[int] = WORLDS,
    samples: int = 2000,
    limit: int | None = 3,
    pairs: Sequence[tuple[str, str]] | None = None,
    time_limit: float = 5.0,
    reference_time: float = 30.0,
    runs: int = 1,
    arms: Sequence[str] = AERIAL_ARMS,
    seed: int = 0,
    executor=None,
    resume: bool = False,
    progress=None,
) -> dict[str, Any]:
    """Audit the twelve aerial libraries and run the head to head on each world's queries.

    Parameters
    ----------
    out : Path
        Output folder: ``aerial.json``, ``aerial.md``, and per world the Benchmark folders
        ``world<K>/reference`` and ``world<K>/planners`` (logs, Planner Arena database, report).
    worlds : sequence of int
        Worlds to run (default all twelve).
    samples : int
        Audit samples per library, on interfaces and in region volumes each.
    limit : int, optional
        Queries per world (the longest flights first; ``None``: every connected pair of pads).
    pairs : sequence of (str, str), optional
        Pads to fly between instead of the longest flights.
    time_limit, reference_time : float
        Seconds per run for CertifiedGCS and the sampling planners, and for the reference arms.
    runs : int
        Runs per query of the non-reference arms.
    arms : sequence of str
        Planner arms (:data:`AERIAL_ARMS`; Drake arms are dropped without pydrake).
    executor, resume
        As for :func:`~ompl_gcscert.harness.benchmark.run_benchmark` (a dask ``Client`` runs the
        jobs on a cluster; ``resume`` keeps the jobs an interrupted run finished).
    """
    from ..planners.arms import available_arms
    from .benchmark import run_benchmark
    from .report import summarize, summary_table

    arms = available_arms(arms)
    ref_arms = [a for a in arms if a in REFERENCE_ARMS]
    our_arms = [a for a in arms if a not in REFERENCE_ARMS]
    libraries, records = [], []
    for k in worlds:
        name = f"aerial:world={k}"
        scene = load_scene(name)
        lib = scene_library(scene)
        rep = audit_library(lib, scene, samples, rng=seed)
        queries = aerial_queries(scene, lib, limit, pairs)
        libraries.append(
            {
                "world": k,
                "regions": lib.num_regions,
                "interfaces": len(lib.interfaces),
                "components": len(np.unique(lib.components)),
                "unfinished": sum(m.get("status") != "accepted" for m in lib.region_meta),
                "grow_time": float(lib.meta.get("grow_time", math.nan)),
                "interface_colliding": rep.interface_colliding,
                "interface_samples": rep.interface_samples,
                "interface_contamination": rep.interface_contamination,
                "volume_colliding": rep.volume_colliding,
                "volume_samples": rep.volume_samples,
                "volume_contamination": rep.volume_contamination,
                "queries": [q.name for q in queries],
                "obstacles": sum(g.kind == "obstacle" for g in scene.geometries),
            }
        )
        world_records: list[RunRecord] = []
        for group, limit_s, n_runs, sub in (
            (ref_arms, reference_time, 1, "reference"),
            (our_arms, time_limit, runs, "planners"),
        ):
            if not group or not queries:
                continue
            res = run_benchmark(
                name,
                str(lib.path),
                queries,
                group,
                runs=n_runs,
                time_limit=limit_s,
                out_dir=out / f"world{k}" / sub,
                experiment=f"aerial-world{k}",
                executor=executor,
                resume=resume,
                progress=progress,
            )
            world_records += res.records
        for r in world_records:
            r.query = f"world{k}/{r.query}"
        records += world_records
    summaries = summarize(records) if records else []
    rows = [
        {
            "arm": s.arm,
            "runs": s.runs,
            "queries": len(s.queries),
            "certified_queries": s.certified_queries,
            "certified": s.certified,
            "colliding": s.colliding,
            "uncertified": s.uncertified,
            "no_answer": s.no_answer,
            "crashed": s.crashed,
            "cost_ratio_median": s.cost_ratio_median,
            "t_first_certified_median": s.t_first_certified_median,
            "t_final_median": s.t_final_median,
        }
        for s in summaries
    ]
    reference = _reference_answers(records)
    totals = {
        "worlds": len(libraries),
        "interface_colliding": sum(x["interface_colliding"] for x in libraries),
        "interface_samples": sum(x["interface_samples"] for x in libraries),
        "volume_colliding": sum(x["volume_colliding"] for x in libraries),
        "volume_samples": sum(x["volume_samples"] for x in libraries),
        "queries": len({r.query for r in records}),
    }
    md = _markdown(
        libraries,
        totals,
        reference,
        summary_table(records) if records else "",
        time_limit,
        reference_time,
        runs,
        samples,
        seed,
    )
    data = {
        "libraries": libraries,
        "totals": totals,
        "arms": rows,
        "reference": reference,
        "settings": {
            "time_limit": time_limit,
            "reference_time": reference_time,
            "runs": runs,
            "samples": samples,
            "seed": seed,
            "limit": limit,
            "arms": list(arms),
            "worlds": list(worlds),
        },
        "runs": [asdict(r) for r in records],
    }
    data["files"] = write_experiment(out, "aerial", data, md)
    return data


def _reference_answers(records: Sequence[RunRecord]) -> list[dict[str, Any]]:
    """Each reference arm's answer per query beside CertifiedGCS's best certified answer (m, mm)."""
    ours: dict[str, float] = {}
    for r in records:
        if r.arm == "CertifiedGCS" and r.certified:
            ours[r.query] = min(ours.get(r.query, math.inf), r.length)
    out = []
    for r in records:
        if r.arm not in REFERENCE_ARMS:
            continue
        claimed = r.claimed_cost if math.isfinite(r.claimed_cost) else r.length
        mine = ours.get(r.query, math.inf)
        out.append(
            {
                "query": r.query,
                "arm": r.arm,
                "solved": r.solved,
                "certified": r.certified,
                "colliding": r.colliding_probes > 0,
                "max_penetration_mm": r.max_penetration_mm,
                "colliding_fraction": r.colliding_fraction,
                "length": r.length if r.solved else math.inf,
                "claimed_cost": claimed if r.solved else math.inf,
                "time": r.time,
                "certified_cost": mine,
                "certified_over_reference": mine / r.length
                if r.solved and math.isfinite(mine)
                else math.nan,
            }
        )
    return out


def _row(*cells: Any) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _markdown(
    libraries, totals, reference, table, time_limit, reference_time, runs, samples, seed
) -> str:
    head = (
        "world",
        "obstacles",
        "regions (unfinished)",
        "interfaces",
        "components",
        "grow time (s)",
        "interface contamination",
        "volume contamination",
        "queries",
    )
    md = [
        "# Aerial worlds",
        "",
        (
            f"{totals['worlds']} worlds; audit: {samples} uniform samples on interfaces and {samples} "
            f"in region volumes per library (seed {seed})."
        ),
        "",
        _row(*head),
        _row(*["---:"] * len(head)),
    ]
    for x in libraries:
        md.append(
            _row(
                x["world"],
                x["obstacles"],
                f"{x['regions']} ({x['unfinished']})",
                x["interfaces"],
                x["components"],
                f"{x['grow_time']:.0f}",
                f"{x['interface_colliding']}/{x['interface_samples']} ({_pct(x['interface_contamination'])})",
                f"{x['volume_colliding']}/{x['volume_samples']} ({_pct(x['volume_contamination'])})",
                len(x["queries"]),
            )
        )
    iface = totals["interface_colliding"] / max(totals["interface_samples"], 1)
    md += [
        "",
        (
            f"All libraries: interface contamination {totals['interface_colliding']}/"
            f"{totals['interface_samples']} ({_pct(iface)}), volume {totals['volume_colliding']}/"
            f"{totals['volume_samples']}."
        ),
    ]
    if table:
        md += [
            "",
            f"## Head to head ({totals['queries']} queries)",
            "",
            (
                f"Reference arms {reference_time:g} s per run, the others {time_limit:g} s per run "
                f"× {runs}; cost / best: paired by query over the best certified cost any arm found."
            ),
            "",
            table,
        ]
    bad = [x for x in reference if x["solved"] and not x["certified"]]
    answered = [x for x in reference if x["solved"]]
    if reference:
        md += [
            "",
            "## Reference answers",
            "",
            (
                f"{len(answered)} reference answers of {len(reference)} runs; {len(bad)} fail the judge "
                f"({sum(x['colliding'] for x in bad)} with probe-confirmed collisions)"
                + (", every one reported as a success." if bad else ".")
            ),
        ]
    if bad:
        head = (
            "query",
            "arm",
            "length (m)",
            "max penetration (mm)",
            "in collision",
            "certified answer (m)",
            "certified / reference",
        )
        md += ["", _row(*head), _row("---", "---", *["---:"] * (len(head) - 2))]
        for x in bad:
            mine = math.isfinite(x["certified_cost"])
            md.append(
                _row(
                    x["query"],
                    x["arm"],
                    f"{x['length']:.2f}",
                    f"{x['max_penetration_mm']:.0f}",
                    _pct(x["colliding_fraction"]),
                    f"{x['certified_cost']:.2f}" if mine else "—",
                    f"{x['certified_over_reference']:.4f}" if mine else "—",
                )
            )
    return "\n".join(md)
