"""Sums-of-squares certified regions (C-IRIS) against our IRIS-ZO generator, and our planner on both.

The paper composed C-IRIS with the certified layer on a 2-DOF testbed, the same seeds for both
generators. :func:`sos_regions` does that on ``klink:k=2`` (any scene C-IRIS supports): the
seven named configurations as seeds, and a denser budget (2.7× the seeds: the named ones and
free uniform configurations). For each budget it grows the IRIS-ZO library
(:func:`~ompl_gcscert.regions.generator.grow_library`, serially) and the C-IRIS library
(:func:`~ompl_gcscert.regions.ciris.certified_library`, Drake's ``CspaceFreePolytope``), both in
this process, and measures:

- contamination: uniform samples in the region volumes and on the interfaces, judged by the
  scene's oracle (for C-IRIS also samples of the exact certified sets, drawn in the tangent
  coordinates and mapped back);
- the generation cost (wall time, one process each) and its ratio;
- the share of free space covered (uniform samples of the joint box that are free, inside some
  region; for C-IRIS also inside some exact certified set);
- overlapping pairs (interfaces) and connected components of the region graph;
- how many of the queries (random pairs of free configurations whose straight segment does not
  certify, so the library must carry them) each library answers with CertifiedGCS, every answer
  judged by ``verify_path``.

Without pydrake the experiment is skipped with a one-line notice (the JSON says why).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..certify.certificate import certify_segment, verify_path
from ..regions.audit import audit_library
from ..regions.ciris import (
    DRAKE_MISSING,
    CIrisParams,
    DrakeTestbed,
    certified_library,
    drake_available,
)
from ..regions.generator import grow_library
from ..scene import load_scene
from .records import write_experiment

__all__ = ["PAPER", "sos_regions"]

log = logging.getLogger("ompl_gcscert")

#: The paper's numbers for the 2-DOF testbed (seven seeds; the dense budget 2.7× the seeds).
PAPER = {
    "contamination": "0 of 3 995 samples",
    "cost_ratio": "17×",
    "coverage_ciris": "33 %",
    "coverage_iriszo": "83 %",
    "overlapping_pairs_ciris": "1",
    "dense_components_ciris": "7",
    "dense_answered_ciris": "0 of 30",
}


def _random_free(scene: Any, n: int, rng: np.random.Generator) -> list[np.ndarray]:
    lo, hi = scene.bounds
    out = []
    while len(out) < n:
        q = rng.uniform(lo, hi)
        if scene.is_valid(q) and scene.clearance(q) > 0:
            out.append(q)
    return out


def _queries(scene: Any, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` pairs of free configurations whose straight segment does not certify."""
    out = []
    while len(out) < n:
        a, b = _random_free(scene, 2, rng)
        if not certify_segment(scene, a, b).certified:
            out.append((a, b))
    return out


def _exact_samples(
    regions: Sequence[Any], revolute: np.ndarray, n: int, rng: np.random.Generator
) -> np.ndarray:
    """``n`` samples spread over the exact certified sets: uniform in each s-polytope, mapped to θ."""
    from ..geometry.polytope import HPolytope

    ok = [r for r in regions if r.certified]
    out = []
    for k, r in enumerate(ok):
        m = n // len(ok) + (k < n % len(ok))
        d = len(r.seed)
        P = HPolytope(
            np.vstack([r.C, np.eye(d), -np.eye(d)]), np.concatenate([r.d, r.s_upper, -r.s_lower])
        )
        S = P.sample("area", int(m), rng)
        out.append(r.seed + np.where(revolute, 2 * np.arctan(S), S))
    return np.vstack(out) if out else np.zeros((0, len(revolute)))


def _answers(scene: Any, library: Any, queries, time_limit: float) -> dict[str, Any]:
    """CertifiedGCS on each query (``time_limit`` s each), the delivered path judged."""
    from ..planners.engine import CertifiedEngine
    from ..planners.params import PlannerParams

    if library is None:
        return {
            "answered": 0,
            "certified_by_judge": 0,
            "endpoints_inside": 0,
            "connected": 0,
            "costs": [math.inf] * len(queries),
        }
    engine = CertifiedEngine(library, scene, PlannerParams())
    answered = judged = inside = connected = 0
    costs = []
    for a, b in queries:
        ra, rb = library.regions_containing(a), library.regions_containing(b)
        inside += bool(len(ra)) and bool(len(rb))
        connected += library.connects(a, b)
        deadline = time.perf_counter() + time_limit
        rep = engine.solve(a, b, ptc=lambda deadline=deadline: time.perf_counter() > deadline)
        if rep.certified:
            answered += 1
            judged += verify_path(scene, rep.path, 2000).certified
        costs.append(rep.cost if rep.certified else math.inf)
    return {
        "answered": answered,
        "certified_by_judge": judged,
        "endpoints_inside": inside,
        "connected": connected,
        "costs": costs,
    }


def _measure(scene: Any, library: Any, free: np.ndarray, samples: int, seed: int) -> dict[str, Any]:
    if library is None:
        return {
            "regions": 0,
            "interfaces": 0,
            "components": 0,
            "coverage": 0.0,
            "interface_samples": 0,
            "interface_colliding": 0,
            "volume_samples": 0,
            "volume_colliding": 0,
        }
    rep = audit_library(library, scene, samples, rng=seed)
    covered = library.memberships_batch(free).any(axis=1)
    return {
        "regions": library.num_regions,
        "interfaces": len(library.interfaces),
        "components": len(np.unique(library.components)),
        "coverage": float(covered.mean()),
        "interface_samples": rep.interface_samples,
        "interface_colliding": rep.interface_colliding,
        "volume_samples": rep.volume_samples,
        "volume_colliding": rep.volume_colliding,
    }


def sos_regions(
    out: Path = Path("results/sos_regions"),
    *,
    scene_name: str = "klink:k=2",
    seeds: Sequence[str] | None = None,
    dense: float | None = 2.7,
    samples: int = 4000,
    coverage_samples: int = 20000,
    queries: int = 30,
    time_limit: float = 5.0,
    params: CIrisParams | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """C-IRIS against IRIS-ZO from the same seeds on a 2-DOF testbed; our planner on both.

    Parameters
    ----------
    out : Path
        Folder of ``sos_regions.json`` and ``sos_regions.md``.
    scene_name : str
        The testbed (default ``klink:k=2``).
    seeds : sequence of str, optional
        Named configurations seeding both generators (default: all of the scene's).
    dense : float, optional
        Second budget: this many times the seeds (the named ones plus free uniform ones);
        ``None`` skips it.
    samples : int
        Contamination samples per library (volumes, interfaces, exact certified sets: each).
    coverage_samples : int
        Uniform samples of the joint box; the free ones measure coverage.
    queries : int
        Random queries whose straight segment does not certify.
    time_limit : float
        Seconds per CertifiedGCS query.
    params : CIrisParams, optional
        C-IRIS settings.
    """
    if not drake_available():
        notice = f"sos-regions skipped: {DRAKE_MISSING}"
        log.warning(notice)
        data = {"skipped": notice}
        data["files"] = write_experiment(out, "sos_regions", data, notice)
        return data
    params = params or CIrisParams()
    scene = load_scene(scene_name)
    names = list(seeds) if seeds is not None else list(scene.named_configurations)
    rng = np.random.default_rng(seed)
    lo, hi = scene.bounds
    U = rng.uniform(lo, hi, (coverage_samples, scene.dim))
    free = U[scene.is_valid_batch(U)]
    qs = _queries(scene, queries, rng)
    budgets = [("seeds", {n: scene.named(n) for n in names})]
    if dense:
        extra = max(0, round(dense * len(names)) - len(names))
        more = {f"random{i}": q for i, q in enumerate(_random_free(scene, extra, rng))}
        budgets.append((f"{dense:g}x seeds", {**budgets[0][1], **more}))
    revolute = DrakeTestbed(scene, params).revolute
    rows = []
    for label, seed_map in budgets:
        t = time.perf_counter()
        zo = grow_library(scene, seed_map, executor="serial", seed=seed, progress=False)
        t_zo = time.perf_counter() - t
        t = time.perf_counter()
        ci, grown = certified_library(scene, seed_map, params)
        t_ci = time.perf_counter() - t
        X = _exact_samples(grown, revolute, samples, rng)
        exact_bad = int(len(X) - scene.is_valid_batch(X).sum()) if len(X) else 0
        exact_cover = np.zeros(len(free), dtype=bool)
        for r in grown:
            if r.certified:
                exact_cover |= r.contains(free, revolute)
        m_zo, m_ci = (
            _measure(scene, zo, free, samples, seed),
            _measure(scene, ci, free, samples, seed),
        )
        a_zo, a_ci = _answers(scene, zo, qs, time_limit), _answers(scene, ci, qs, time_limit)
        rows.append(
            {
                "budget": label,
                "seeds": len(seed_map),
                "iriszo": {**m_zo, **a_zo, "time": t_zo},
                "ciris": {
                    **m_ci,
                    **a_ci,
                    "time": t_ci,
                    "certified_regions": sum(r.certified for r in grown),
                    "exact_samples": len(X),
                    "exact_colliding": exact_bad,
                    "exact_coverage": float(exact_cover.mean()) if len(free) else 0.0,
                },
                "cost_ratio": t_ci / t_zo if t_zo > 0 else math.inf,
                "regions": [r.record() for r in grown],
            }
        )
    data = {
        "scene": scene.name,
        "seed_names": names,
        "params": asdict(params),
        "samples": samples,
        "free_samples": len(free),
        "coverage_samples": coverage_samples,
        "queries": queries,
        "time_limit": time_limit,
        "rows": rows,
        "paper": PAPER,
    }
    data["files"] = write_experiment(out, "sos_regions", data, _markdown(data))
    return data


def _pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def _markdown(data: dict[str, Any]) -> str:
    par = data["params"]
    paper = data["paper"]
    md = [
        f"# Sums-of-squares certified regions (C-IRIS) on {data['scene']}",
        "",
        (
            f"Seeds: {', '.join(data['seed_names'])} (both generators); C-IRIS through Drake's "
            f"CspaceFreePolytope ({par['solver']}), {par['bilinear_iterations']} bilinear iterations "
            f"at most; coverage over {data['free_samples']} free samples of "
            f"{data['coverage_samples']} uniform ones; {data['queries']} queries whose straight "
            f"segment does not certify, CertifiedGCS {data['time_limit']:g} s each. Times are "
            "wall-clock seconds in one process on a shared machine (indicative)."
        ),
        "",
    ]
    for row in data["rows"]:
        z, c = row["iriszo"], row["ciris"]

        def pair(key: str, z=z, c=c) -> tuple[str, str]:
            return (
                f"{z[key + '_colliding']}/{z[key + '_samples']}",
                f"{c[key + '_colliding']}/{c[key + '_samples']}",
            )

        cover_c = f"{_pct(c['coverage'])} (exact sets {_pct(c['exact_coverage'])})"
        rows = [
            (
                "regions",
                z["regions"],
                f"{c['regions']} ({c['certified_regions']} certified of {row['seeds']})",
                "",
            ),
            ("volume samples in collision", *pair("volume"), paper["contamination"]),
            (
                "exact certified sets: samples in collision",
                "—",
                f"{c['exact_colliding']}/{c['exact_samples']}",
                "",
            ),
            ("interface samples in collision", *pair("interface"), ""),
            (
                "generation time (s)",
                f"{z['time']:.1f}",
                f"{c['time']:.1f} ({row['cost_ratio']:.1f}×)",
                paper["cost_ratio"],
            ),
            (
                "free space covered",
                _pct(z["coverage"]),
                cover_c,
                f"{paper['coverage_ciris']} against {paper['coverage_iriszo']}",
            ),
            (
                "overlapping pairs",
                z["interfaces"],
                c["interfaces"],
                paper["overlapping_pairs_ciris"],
            ),
            (
                "connected components",
                z["components"],
                c["components"],
                f"{paper['dense_components_ciris']} (dense budget)",
            ),
            (
                "queries with both ends inside / connected",
                f"{z['endpoints_inside']} / {z['connected']}",
                f"{c['endpoints_inside']} / {c['connected']}",
                "",
            ),
            (
                "queries answered by CertifiedGCS (judge certified)",
                f"{z['answered']} ({z['certified_by_judge']})",
                f"{c['answered']} ({c['certified_by_judge']})",
                f"{paper['dense_answered_ciris']} (dense budget)",
            ),
        ]
        md += [
            f"## {row['budget']} ({row['seeds']} seeds)",
            "",
            "| | IRIS-ZO (ours) | C-IRIS (Drake) | paper (C-IRIS, 2-DOF) |",
            "| --- | ---: | ---: | --- |",
        ]
        md += ["| " + " | ".join(str(x) for x in r) + " |" for r in rows]
        md.append("")
    return "\n".join(md)
