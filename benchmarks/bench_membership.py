"""Benchmark: membership of one configuration in 200 regions of a 14-D configuration space.

Compares ``StackedPolytopes.memberships`` (one matmul + ``np.maximum.reduceat``) with a naive
per-region loop over ``HPolytope.contains``; prints median microseconds per call and the ratio.

Usage: ``python benchmarks/bench_membership.py [--regions 200] [--dim 14] [--calls 2000]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from ompl_gcscert.geometry.polytope import HPolytope, stack_polytopes


def random_regions(
    n_regions: int, dim: int, n_cuts: int, rng: np.random.Generator
) -> list[HPolytope]:
    """Random boxes (side 0.5-2 rad) each cut by ``n_cuts`` random halfspaces."""
    regions = []
    for _ in range(n_regions):
        lo = rng.uniform(-3.0, 1.0, dim)
        hi = lo + rng.uniform(0.5, 2.0, dim)
        center = (lo + hi) / 2
        A = rng.standard_normal((n_cuts, dim))
        A /= np.linalg.norm(A, axis=1, keepdims=True)
        b = A @ center + rng.uniform(0.2, 1.0, n_cuts)  # keeps the box centre inside
        regions.append(HPolytope.from_box(lo, hi).intersect(HPolytope(A, b)))
    return regions


def median_us(fn, x: np.ndarray, calls: int) -> float:
    """Median wall time of ``fn(x)`` over ``calls`` calls, in microseconds."""
    fn(x)
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        fn(x)
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times)


def main() -> None:
    """Build the regions, time both membership forms, print a small table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--regions", type=int, default=200)
    parser.add_argument("--dim", type=int, default=14)
    parser.add_argument(
        "--cuts", type=int, default=2, help="random cuts per box (rows = 2 dim + cuts)"
    )
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    regions = random_regions(args.regions, args.dim, args.cuts, rng)
    stacked = stack_polytopes(regions)
    x = rng.uniform(-2.0, 2.0, args.dim)

    def naive(q: np.ndarray) -> np.ndarray:
        return np.array([p.contains(q) for p in regions])

    assert np.array_equal(stacked.memberships(x), naive(x))
    t_stacked = median_us(stacked.memberships, x, args.calls)
    t_naive = median_us(naive, x, args.calls)
    rows = len(stacked.b_all)
    print(f"membership of one point: {args.regions} regions, d={args.dim}, {rows} rows in total")
    print(f"  {'method':<28}{'median [us]':>12}")
    print(f"  {'stacked (matmul+reduceat)':<28}{t_stacked:>12.1f}")
    print(f"  {'naive per-region loop':<28}{t_naive:>12.1f}")
    print(f"  speed-up: {t_naive / t_stacked:.1f}x (one run, median over {args.calls} calls)")


if __name__ == "__main__":
    main()
