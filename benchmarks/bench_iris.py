"""Region generation speed: regions per minute, checks per second, where the time goes.

Run: .venv/bin/python benchmarks/bench_iris.py [--regions 3] [--scenes panda_shelf bimanual_shelf]
                                               [--drake] [--variant KEY=VALUE ...]
                                               [--json results/bench_iris.json]

Per scene it grows ``--regions`` regions (random collision-free seeds, plus the first grasp if the
scene names one) one after another in this process at the default GeneratorParams, then prints
seconds per region, regions per minute (one process, and the projection for two worker processes
on two cores), the oracle's rate (checks per second of oracle time) and the split of the time
between the collision oracle, hit-and-run sampling, the ellipsoid programs and the rest (Python
bookkeeping, bisection logic, LPs). It also times the oracle itself on the regions' samples:
``Scene.is_valid_batch`` (a Python loop) against the batched broadphase pool the generator uses.
``--drake`` also grows the same seeds with Drake's exact sampling budget
(``failed_round_particles = num_particles``, ``mixing_steps = 50``) for comparison, and
``--variant KEY=VALUE ...`` with any other generator settings (row ``variant``).
Timings are wall-clock on a shared machine: compare numbers measured in one run.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from ompl_gcscert.regions.generator import FastChecker, GeneratorParams, grow_region
from ompl_gcscert.scene import load_scene


def _seeds(scene, n: int, rng: np.random.Generator) -> list[tuple[str, np.ndarray]]:
    out = [(k, q) for k, q in scene.named_configurations.items() if k.startswith("grasp")][:1]
    lo, hi = scene.bounds
    while len(out) < n:
        q = rng.uniform(lo, hi)
        if scene.is_valid(q):
            out.append((f"random_{len(out)}", q))
    return out[:n]


def _oracle_rates(scene, X: np.ndarray) -> tuple[float, float]:
    """µs per check: the scene's Python loop, and the broadphase pool, on the same configurations."""
    t = time.perf_counter()
    a = scene.is_valid_batch(X, check=False)
    loop = (time.perf_counter() - t) / len(X) * 1e6
    chk = FastChecker(scene)
    t = time.perf_counter()
    b = chk.free(X)
    pool = (time.perf_counter() - t) / len(X) * 1e6
    assert np.array_equal(a, b), "the pool and the scene disagree"
    return loop, pool


def _contamination(scene, P, n: int) -> float:
    """Colliding share of ``n`` uniform samples in the region (hit-and-run, 100 steps)."""
    if n <= 0:
        return float("nan")
    X = P.sample("area", n, np.random.default_rng(5), mixing=100)
    return float(1.0 - FastChecker(scene).free(X).mean())


def _run(scene, seeds, params: GeneratorParams, label: str, n_cont: int) -> dict:
    rows, conts = [], []
    for name, q in seeds:
        r = grow_region(scene, q, params, np.random.default_rng(1), name=name)
        rows.append(r)
        conts.append(_contamination(scene, r.polytope, n_cont))
        print(
            f"  {label:7s} {name:28s} {r.status.value:10s} {r.time:6.1f} s  rounds {r.rounds:2d}  "
            f"samples {r.samples:7d}  checks {r.checks:7d}  planes {r.planes:3d}  "
            f"colliding volume {100 * conts[-1]:.2f} %",
            flush=True,
        )
    total = sum(r.time for r in rows)
    checks = sum(r.checks for r in rows)
    t_check = sum(r.check_time for r in rows)
    t_sample = sum(r.sample_time for r in rows)
    t_ell = sum(r.ellipsoid_time for r in rows)
    return {
        "label": label,
        "regions": len(rows),
        "seconds_per_region": total / len(rows),
        "regions_per_minute": 60 * len(rows) / total,
        "regions_per_minute_2_workers": 120 * len(rows) / total,
        "checks": checks,
        "samples": sum(r.samples for r in rows),
        "checks_per_second": checks / t_check if t_check else float("nan"),
        "oracle_share": t_check / total,
        "sampling_share": t_sample / total,
        "ellipsoid_share": t_ell / total,
        "python_share": 1 - (t_check + t_sample + t_ell) / total,
        "unfinished": sum(not r.accepted for r in rows),
        "volume_contamination": float(np.mean(conts)),
        "regions_detail": [r.to_meta() for r in rows],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--regions", type=int, default=3, help="regions per scene")
    ap.add_argument("--scenes", nargs="*", default=["panda_shelf", "bimanual_shelf"])
    ap.add_argument(
        "--drake", action="store_true", help="also grow with Drake's exact sampling budget"
    )
    ap.add_argument(
        "--variant", nargs="+", metavar="KEY=VALUE", default=None,
        help="also grow the same seeds with these generator settings (e.g. failed_round_particles=150)",
    )
    ap.add_argument("--contamination", type=int, default=2000, help="uniform samples per region")
    ap.add_argument("--json", type=Path, default=Path("results/bench_iris.json"))
    args = ap.parse_args()
    try:
        variant = GeneratorParams().with_strings(args.variant) if args.variant else None
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    out = []
    for name in args.scenes:
        scene = load_scene(name)
        seeds = _seeds(scene, args.regions, np.random.default_rng(0))
        print(
            f"{name} ({scene.dim} DOF, {scene.num_pairs} pairs): {len(seeds)} regions", flush=True
        )
        runs = [_run(scene, seeds, GeneratorParams(), "default", args.contamination)]
        if args.drake:
            drake = GeneratorParams(failed_round_particles=1000, mixing_steps=50)
            runs.append(_run(scene, seeds, drake, "drake", args.contamination))
        if variant is not None:
            runs.append(_run(scene, seeds, variant, "variant", args.contamination))
        lo, hi = scene.bounds
        X = np.random.default_rng(1).uniform(lo, hi, (2000, scene.dim))
        loop, pool = _oracle_rates(scene, X)
        out.append(
            {
                "scene": name,
                "dim": scene.dim,
                "pairs": scene.num_pairs,
                "runs": runs,
                "oracle_loop_us": loop,
                "oracle_pool_us": pool,
            }
        )
    print()
    print(
        f"{'scene':15s} {'run':8s} {'s/region':>8s} {'reg/min':>8s} {'2 cores':>8s} {'checks/s':>9s} "
        f"{'oracle':>7s} {'sampling':>8s} {'MVIE':>5s} {'python':>7s} {'unfin.':>6s} {'coll. vol':>9s}"
    )
    for row in out:
        for r in row["runs"]:
            print(
                f"{row['scene']:15s} {r['label']:8s} {r['seconds_per_region']:8.1f} {r['regions_per_minute']:8.2f} "
                f"{r['regions_per_minute_2_workers']:8.2f} {r['checks_per_second']:9.0f} "
                f"{100 * r['oracle_share']:6.0f}% {100 * r['sampling_share']:7.0f}% {100 * r['ellipsoid_share']:4.0f}% "
                f"{100 * r['python_share']:6.0f}% {r['unfinished']:3d}/{r['regions']} "
                f"{100 * r['volume_contamination']:8.2f}%"
            )
    print()
    print(
        f"{'scene':15s} {'is_valid_batch loop':>20s} {'broadphase pool':>16s}  (µs per check, uniform configurations)"
    )
    for row in out:
        print(f"{row['scene']:15s} {row['oracle_loop_us']:20.1f} {row['oracle_pool_us']:16.1f}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1) + "\n")
    print(f"\nwritten to {args.json}")


if __name__ == "__main__":
    main()
