"""CertifiedGCS on the task queries: time to first certified answer and clearance queries.

Run: .venv/bin/python benchmarks/bench_planner.py [--scenes panda_shelf bimanual_shelf] [--limit N]
For each scene (its shipped library), every pair of grasp configurations the library connects is
solved with informed pruning on and off, in one run side by side. Prints medians and the ratio
(goal: first certified answer <= 0.1 s median on bimanual_shelf on 2 cores), plus the second-query
speed-up of the multi-query caches (same engine, queries replayed).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ompl_gcscert.experiments import SHIPPED, library_path, named_pairs
from ompl_gcscert.library import RegionLibrary
from ompl_gcscert.planners.engine import CertifiedEngine
from ompl_gcscert.planners.params import PlannerParams
from ompl_gcscert.scene import load_scene


def run(scene_name: str, limit: int | None) -> None:
    scene = load_scene(scene_name)
    lib = RegionLibrary.load(library_path(scene_name, SHIPPED[scene_name]), scene)
    pairs = named_pairs(scene, lib)[:limit] if limit else named_pairs(scene, lib)
    print(f"\n{scene_name}: {lib.num_regions} regions, {len(lib.interfaces)} interfaces, {len(pairs)} task queries")
    rows = {}
    for label, informed in (("exact SOCP", "exact"), ("box bound", "box"), ("no pruning", "off")):
        eng = CertifiedEngine(lib, scene, PlannerParams(informed=informed))
        t = time.perf_counter()
        eng.prepare()
        prep = time.perf_counter() - t
        first, total, queries, certified, costs = [], [], [], 0, []
        for a, b in pairs:
            rep = eng.solve(scene.named(a), scene.named(b))
            first.append(rep.time_to_first)
            total.append(rep.solve_time)
            queries.append(rep.clearance_queries)
            certified += rep.certified
            costs.append(rep.cost)
        # replay: the same engine answers the same queries again, with its caches warm
        again = []
        for a, b in pairs:
            again.append(eng.solve(scene.named(a), scene.named(b)).solve_time)
        rows[label] = (prep, first, total, queries, certified, costs, again)
        fin = [x for x in first if np.isfinite(x)]
        print(f"  {label:11s} setup {prep:6.2f} s | first certified median {np.median(fin) if fin else float('inf'):.3f} s | "
              f"total median {np.median(total):.3f} s | clearance queries median {np.median(queries):.0f} | "
              f"certified {certified}/{len(pairs)} | replay median {np.median(again):.3f} s (x{np.median(total) / max(np.median(again), 1e-9):.1f})")
    a, b = rows["box bound"], rows["no pruning"]
    same = all(abs(x - y) <= 1e-6 * max(1.0, abs(x)) or (x == y) for x, y in zip(a[5], b[5]))
    print(f"  total time without / with pruning: x{np.median(b[2]) / np.median(a[2]):.2f}; identical costs: {same}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=["panda_shelf", "bimanual_shelf"])
    ap.add_argument("--limit", type=int, default=None)
    args = ap.parse_args()
    for s in args.scenes:
        run(s, args.limit)


if __name__ == "__main__":
    main()
