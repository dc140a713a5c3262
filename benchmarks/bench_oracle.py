"""Oracle speed: scene load time, boolean check, culled clearance vs naive all-pairs distances.

Run: .venv/bin/python benchmarks/bench_oracle.py [--n 400]
Prints, per scene, microseconds per call measured side by side in one run and the speed-up of the
culled clearance over pinocchio's all-pairs ``computeDistances`` (goal on bimanual_shelf: >= 4x).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ompl_gcscert.scene import load_scene


def _per_call(fn, Q) -> float:
    t = time.perf_counter()
    for q in Q:
        fn(q, check=False)
    return (time.perf_counter() - t) / len(Q) * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=400, help="configurations per scene")
    ap.add_argument("--scenes", nargs="*", default=["floorplan2d", "klink", "panda_shelf", "bimanual_shelf"])
    args = ap.parse_args()
    rows = []
    for name in args.scenes:
        t = time.perf_counter()
        s = load_scene(name)
        load = time.perf_counter() - t
        lo, hi = s.bounds
        Q = np.random.default_rng(0).uniform(lo, hi, (4 * args.n, s.dim))
        free = Q[s.is_valid_batch(Q)][: args.n]
        for label, X in (("free", free), ("uniform", Q[: args.n])):
            t_bool = _per_call(s.is_valid, X)
            t_fast = _per_call(s.clearance, X)
            t_all = _per_call(s.clearance_exact, X)
            s.counters.reset()
            for q in X:
                s.clearance(q, check=False)
            per = s.counters.pair_distances / len(X)
            rows.append((name, label, s.num_pairs, load, t_bool, t_fast, t_all, t_all / t_fast, per))
    print(f"{'scene':16s} {'configs':8s} {'pairs':>5s} {'load s':>7s} {'bool us':>8s} {'clear us':>9s} "
          f"{'naive us':>9s} {'speed-up':>8s} {'pairs/q':>7s}")
    for r in rows:
        print(f"{r[0]:16s} {r[1]:8s} {r[2]:5d} {r[3]:7.2f} {r[4]:8.1f} {r[5]:9.1f} {r[6]:9.1f} {r[7]:7.1f}x {r[8]:7.1f}")


if __name__ == "__main__":
    main()
