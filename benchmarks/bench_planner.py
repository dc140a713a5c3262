"""CertifiedGCS on the task queries: time to first certified answer and clearance queries.

Run: .venv/bin/python benchmarks/bench_planner.py [--scenes panda_shelf bimanual_shelf] [--limit N]
                                                  [--time T] [--variants box off]
For each scene (its shipped library), every pair of grasp configurations the library connects is
solved with informed pruning on and off, in one run side by side. Prints medians and the ratio
(goal: first certified answer <= 0.1 s median on bimanual_shelf on 2 cores), plus the second-query
speed-up of the multi-query caches (same engine, queries replayed).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ompl_gcscert.harness.experiments import named_pairs
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.planners.engine import CertifiedEngine
from ompl_gcscert.planners.params import PlannerParams
from ompl_gcscert.scene import load_scene


def run(scene_name: str, limit: int | None, time_limit: float = 10.0, variants=("exact", "box", "off")) -> None:
    scene = load_scene(scene_name)
    lib = RegionLibrary.load(scene.default_library, scene)
    pairs = named_pairs(scene, lib)[:limit] if limit else named_pairs(scene, lib)
    print(f"\n{scene_name}: {lib.num_regions} regions, {len(lib.interfaces)} interfaces, {len(pairs)} task queries")
    rows = {}
    labels = {"exact": "exact SOCP", "box": "box bound", "off": "no pruning"}
    for label, informed in ((labels[v], v) for v in variants):
        eng = CertifiedEngine(lib, scene, PlannerParams(informed=informed))
        t = time.perf_counter()
        eng.prepare()
        prep = time.perf_counter() - t
        first, total, queries, certified, costs, rounds = [], [], [], 0, [], []
        for a, b in pairs:
            deadline = time.perf_counter() + time_limit
            rep = eng.solve(scene.named(a), scene.named(b), ptc=lambda d=deadline: time.perf_counter() > d)
            first.append(rep.time_to_first)
            total.append(rep.solve_time)
            queries.append(rep.clearance_queries)
            certified += rep.certified
            costs.append(rep.cost)
            rounds.append(rep.rounds)
        # replay: the same engine answers the same queries again, with its caches warm
        again = []
        for a, b in pairs:
            deadline = time.perf_counter() + time_limit
            again.append(eng.solve(scene.named(a), scene.named(b), ptc=lambda d=deadline: time.perf_counter() > d).solve_time)
        rows[label] = (prep, first, total, queries, certified, costs, again, rounds)
        fin = [x for x in first if np.isfinite(x)]
        print(f"  {label:11s} setup {prep:6.2f} s | first certified median {np.median(fin) if fin else float('inf'):.3f} s | "
              f"total median {np.median(total):.3f} s | clearance queries median {np.median(queries):.0f} | "
              f"certified {certified}/{len(pairs)} | rounds median {np.median(rounds):.0f}, cost sum {np.sum(costs):.4f} | replay median {np.median(again):.3f} s (x{np.median(total) / max(np.median(again), 1e-9):.1f})")
    if "box bound" not in rows or "no pruning" not in rows:
        return
    a, b = rows["box bound"], rows["no pruning"]
    same = all(abs(x - y) <= 1e-6 * max(1.0, abs(x)) or (x == y) for x, y in zip(a[5], b[5]))
    print(f"  total time without / with pruning: x{np.median(b[2]) / np.median(a[2]):.2f}; identical costs: {same} "
          f"(rounds completed in {time_limit:g} s: {np.median(a[7]):.0f} with pruning, {np.median(b[7]):.0f} without)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=["panda_shelf", "bimanual_shelf"])
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--time", type=float, default=10.0, help="seconds per query (the anytime rounds stop there)")
    ap.add_argument("--variants", nargs="*", default=["exact", "box", "off"], choices=["exact", "box", "off"])
    args = ap.parse_args()
    for s in args.scenes:
        run(s, args.limit, args.time, args.variants)


if __name__ == "__main__":
    main()
