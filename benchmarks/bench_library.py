"""Interface-graph build time and membership cost on a synthetic 200-region, 14-D library.

Run: .venv/bin/python benchmarks/bench_library.py [--regions 200] [--dim 14] [--jobs 2]
Regions are boxes around random centres (all pairs of boxes overlap: ~20k candidate pairs) cut by
random planes, like IRIS regions grown in one joint-limit box. Goals: graph <= 60 s on 2 cores,
membership of one configuration in all regions <= 1 ms.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.geometry.polytope import HPolytope


def synthetic(n: int, d: int, rng: np.random.Generator) -> list[HPolytope]:
    """``n`` overlapping regions in [-1, 1]^d: wide boxes with 16 random cuts each."""
    out = []
    for _ in range(n):
        c = rng.uniform(-0.5, 0.5, d)
        h = rng.uniform(0.6, 1.0, d)
        A = rng.normal(size=(16, d))
        A /= np.linalg.norm(A, axis=1, keepdims=True)
        b = A @ c + rng.uniform(0.3, 0.8, 16)
        box = HPolytope.from_box(np.maximum(c - h, -1), np.minimum(c + h, 1))
        out.append(HPolytope(np.vstack([box.A, A]), np.concatenate([box.b, b])))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--regions", type=int, default=200)
    ap.add_argument("--dim", type=int, default=14)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    regs = synthetic(args.regions, args.dim, np.random.default_rng(0))
    n_all = args.regions * (args.regions - 1) // 2
    with ProcessPoolExecutor(args.jobs) as ex:
        t = time.perf_counter()
        lib = RegionLibrary(regs, executor=ex)
        t_graph = time.perf_counter() - t
    faces = sum(F.kind == "face" for F in lib.interfaces)
    print(f"{args.regions} regions in {args.dim}-D: {n_all} candidate pairs, {len(lib.interfaces)} interfaces "
          f"({faces} faces), {len(lib.contacts)} contacts rejected")
    print(f"interface graph on {args.jobs} processes: {t_graph:.1f} s (goal <= 60 s)")
    Q = np.random.default_rng(1).uniform(-1, 1, (2000, args.dim))
    ts = []
    for q in Q:
        t = time.perf_counter()
        lib.memberships(q)
        ts.append(time.perf_counter() - t)
    t0 = time.perf_counter()
    for q in Q[:200]:
        [P.contains(q) for P in lib.regions]
    naive = (time.perf_counter() - t0) / 200
    med = float(np.median(ts))
    print(f"membership of one configuration in all regions: median {med * 1e6:.1f} us (goal <= 1000 us); "
          f"per-region loop {naive * 1e6:.0f} us (x{naive / med:.0f})")


if __name__ == "__main__":
    main()
