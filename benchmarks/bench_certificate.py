"""The certificate's cost: clearance queries per certified segment, directional vs global, time per
motion against OMPL's discrete validator.

Run: .venv/bin/python benchmarks/bench_certificate.py [--n 150] [--json results/bench_certificate.json]

On each scene, random valid segments (valid endpoints, direction uniform, length uniform in
[0.02, 1] x OMPL's default planner range, 20 % of the space's extent) are certified in both modes.
Printed from one run:

0. directional mode with each pair's rate bounded at every query's configuration (the default)
   against the constant rates only (``local_rates=False``): segments certified, queries per
   segment certified by both;
1. queries per certified segment (global, the paper's φ/L chain) against the prediction
   length x L / mean clearance (mean of φ at 16 points along the segment), by quartile of the
   prediction, and the directional / global query ratio on the same segments (goal: ≥ 2x fewer);
2. the query order: anchored with the look-ahead (default) vs the plain anchored chain
   (``lookahead=0``) vs from a only vs alternating, certified and failing;
3. time per motion through OMPL (``si.checkMotion``) with the certificate validator vs
   OMPL's DiscreteMotionValidator on the same motions, timed interleaved, as ratios. Discrete
   at OMPL's default resolution (1 % of the space's extent) and at 0.01 rad (or m).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from ompl_gcscert.certify.certificate import certify_segment, verify_path
from ompl_gcscert.ompl import ob, ou
from ompl_gcscert.scene import Scene, load_scene
from ompl_gcscert.certify.validators import make_setup

SCENES = ("floorplan2d", "klink", "panda_shelf", "bimanual_shelf")
#: Query orders compared: "plain" is the anchored chain without the look-ahead.
ORDERS = ("anchored", "plain", "a_only", "alternate")


def segments(scene: Scene, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    lo, hi = scene.bounds
    step = 0.2 * float(np.linalg.norm(hi - lo))  # OMPL's default planner range: 20 % of the extent
    out = []
    while len(out) < n:
        a = rng.uniform(lo, hi)
        u = rng.normal(size=scene.dim)
        b = np.clip(a + rng.uniform(0.02, 1.0) * step * u / np.linalg.norm(u), lo, hi)
        if scene.is_valid(a) and scene.is_valid(b):
            out.append((a, b))
    return out


def _state(space, q):
    s = ob.State(space)
    for i, v in enumerate(q):
        s[i] = float(v)
    return s


def time_motions(scene: Scene, motions, repeats: int = 1) -> dict[str, float]:
    """Seconds per motion through si.checkMotion for each validator, interleaved."""
    setups = {
        "certificate": make_setup(scene),
        "discrete_default": make_setup(scene, "discrete"),
        "discrete_0.01": make_setup(scene, "discrete", resolution=0.01),
    }
    prepared = {}
    for key, ss in setups.items():
        si = ss.getSpaceInformation()
        si.setup()
        states = [(_state(ss.gcscert.space, a), _state(ss.gcscert.space, b)) for a, b in motions]
        prepared[key] = (si, states)
    totals = dict.fromkeys(setups, 0.0)
    accepted = dict.fromkeys(setups, 0)
    for _ in range(repeats):
        for i in range(len(motions)):
            for key, (si, states) in prepared.items():
                sa, sb = states[i]
                t = time.perf_counter()
                ok = si.checkMotion(sa(), sb())
                totals[key] += time.perf_counter() - t
                accepted[key] += ok
    n = max(len(motions) * repeats, 1)
    out = {k: v / n for k, v in totals.items()}
    out.update({f"accepted_{k}": accepted[k] / repeats for k in setups})
    out["queries_per_motion"] = setups["certificate"].gcscert.motion_validator.clearance_queries / n
    out["n"] = len(motions)
    return out


def run_scene(name: str, n: int, seed: int) -> dict:
    scene = load_scene(name)
    rng = np.random.default_rng(seed)
    segs = segments(scene, n, rng)
    L = scene.lipschitz
    rows = []
    for a, b in segs:
        row = {"length": float(np.linalg.norm(b - a))}
        for mode in ("global", "directional"):
            for order in ORDERS:
                kw = {"ends": "anchored", "lookahead": 0.0} if order == "plain" else {"ends": order}
                c = certify_segment(scene, a, b, mode=mode, **kw)
                row[f"{mode}/{order}"] = (c.certified, c.queries)
        c = certify_segment(scene, a, b, mode="directional", local_rates=False)
        row["directional/constant"] = (c.certified, c.queries)
        t = np.linspace(0.0, 1.0, 16)
        phi = np.array([scene.clearance(a + ti * (b - a), check=False) for ti in t])
        row["mean_clearance"] = float(phi.mean())
        row["predicted"] = row["length"] * L / row["mean_clearance"] if phi.min() > 0 else math.inf
        rows.append(row)

    both = [r for r in rows if r["global/anchored"][0] and r["directional/anchored"][0]]
    res: dict = {
        "scene": scene.name,
        "dim": scene.dim,
        "L": L,
        "segments": len(rows),
        "certified_both": len(both),
    }
    for mode in ("global", "directional"):
        # failing: segments on which every query order of this mode fails (a like-for-like mean)
        fail = [
            r
            for r in rows
            if not any(r[f"{mode}/{e}"][0] for e in ORDERS)
        ]
        for ends in ORDERS:
            key = f"{mode}/{ends}"
            cert = [r for r in both if r[key][0]]
            res[f"{key}/certified"] = sum(r[key][0] for r in rows)
            res[f"{key}/q_cert"] = float(np.mean([r[key][1] for r in cert])) if cert else math.nan
            res[f"{key}/q_fail"] = float(np.mean([r[key][1] for r in fail])) if fail else math.nan
    # the rates at the query against the constant rates (directional, anchored, look-ahead)
    pair = [r for r in rows if r["directional/anchored"][0] and r["directional/constant"][0]]
    res["constant/q_cert"] = float(np.mean([r["directional/constant"][1] for r in pair])) if pair else math.nan
    res["local/q_cert"] = float(np.mean([r["directional/anchored"][1] for r in pair])) if pair else math.nan
    res["local/certified"] = sum(r["directional/anchored"][0] for r in rows)
    res["constant/certified"] = sum(r["directional/constant"][0] for r in rows)
    qg = sum(r["global/anchored"][1] for r in both)
    qd = sum(r["directional/anchored"][1] for r in both)
    res["directional_ratio"] = qg / qd if qd else math.nan
    # queries vs prediction, by quartile of the prediction (global chain, certified segments)
    pred = np.array([r["predicted"] for r in both])
    qglob = np.array([r["global/anchored"][1] for r in both])
    qdir = np.array([r["directional/anchored"][1] for r in both])
    bins = []
    if len(both) >= 8:
        edges = np.quantile(pred, [0, 0.25, 0.5, 0.75, 1.0])
        for k in range(4):
            m = (pred >= edges[k]) & (pred <= edges[k + 1] if k == 3 else pred < edges[k + 1])
            if m.any():
                bins.append(
                    {
                        "predicted": float(pred[m].mean()),
                        "global": float(qglob[m].mean()),
                        "directional": float(qdir[m].mean()),
                        "n": int(m.sum()),
                    }
                )
    res["bins"] = bins
    res["slope_global_vs_predicted"] = (
        float(np.sum(qglob * pred) / np.sum(pred * pred)) if len(both) else math.nan
    )

    certified_motions = [(a, b) for (a, b), r in zip(segs, rows) if r["directional/anchored"][0]]
    failing_motions = [(a, b) for (a, b), r in zip(segs, rows) if not r["directional/anchored"][0]]
    res["time_certified"] = time_motions(scene, certified_motions)
    res["time_failing"] = time_motions(scene, failing_motions) if failing_motions else None
    # which rejected motions really collide (dense probes), and how many of those discrete accepts
    colliding = [
        m
        for m in failing_motions
        if verify_path(scene, m, probes=5000, certify=False).colliding_probes
    ]
    res["rejected_colliding"] = len(colliding)
    res["discrete_accepts_colliding"] = (
        int(time_motions(scene, colliding)["accepted_discrete_default"]) if colliding else 0
    )
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=150, help="segments per scene")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--scenes", nargs="*", default=list(SCENES))
    ap.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = ap.parse_args()
    ou.setLogLevel(ou.LOG_WARN)
    results = [run_scene(name, args.n, args.seed) for name in args.scenes]

    print("\n0. directional: rates bounded at each query (default) against the constant rates")
    print(f"{'scene':16s} {'certified: at q / constant':>27s} {'queries per certified: at q':>28s} {'constant':>9s} {'fewer':>6s}")
    for r in results:
        print(
            f"{r['scene']:16s} {r['local/certified']:13d} / {r['constant/certified']:<11d} "
            f"{r['local/q_cert']:28.1f} {r['constant/q_cert']:9.1f} "
            f"{1 - r['local/q_cert'] / r['constant/q_cert']:6.0%}"
        )
    print("\n1. clearance queries per certified segment (segments certified by both modes)")
    print(
        f"{'scene':16s} {'dim':>3s} {'L':>5s} {'segs':>5s} {'both':>5s} {'len·L/φ̄':>9s} {'global':>7s} "
        f"{'direct.':>7s} {'glob/dir':>8s} {'glob/pred':>9s}"
    )
    for r in results:
        preds = [b["predicted"] * b["n"] for b in r["bins"]]
        mean_pred = sum(preds) / max(sum(b["n"] for b in r["bins"]), 1)
        print(
            f"{r['scene']:16s} {r['dim']:3d} {r['L']:5.2f} {r['segments']:5d} {r['certified_both']:5d} "
            f"{mean_pred:9.1f} {r['global/anchored/q_cert']:7.1f} {r['directional/anchored/q_cert']:7.1f} "
            f"{r['directional_ratio']:7.2f}x {r['slope_global_vs_predicted']:9.2f}"
        )
    print("\n   by quartile of the prediction len·L/φ̄ (mean queries: global | directional)")
    for r in results:
        cells = "  ".join(
            f"{b['predicted']:6.1f}: {b['global']:5.1f} | {b['directional']:5.1f}"
            for b in r["bins"]
        )
        print(f"   {r['scene']:16s} {cells}")

    print(
        "\n2. query order (mean queries; certified: segments both modes certify; failing: segments all orders fail)"
    )
    print(
        f"{'scene':16s} {'mode':12s} " + "  ".join(f"{e:>16s}" for e in ORDERS) + "   (certified / failing)"
    )
    for r in results:
        for mode in ("global", "directional"):
            cells = "  ".join(
                f"{r[f'{mode}/{e}/q_cert']:7.1f} / {r[f'{mode}/{e}/q_fail']:6.1f}"
                for e in ORDERS
            )
            print(f"{r['scene']:16s} {mode:12s} {cells}")

    print(
        "\n3. time per motion through si.checkMotion, interleaved (ms; ratio = certificate / discrete)"
    )
    print(
        f"{'scene':16s} {'motions':10s} {'n':>4s} {'cert ms':>8s} {'q/motion':>8s} {'disc1% ms':>9s} {'ratio':>6s} "
        f"{'disc.01 ms':>10s} {'ratio':>6s} {'disc1% accepts':>14s}"
    )
    for r in results:
        for label in ("certified", "failing"):
            t = r[f"time_{label}"]
            if not t:
                continue
            print(
                f"{r['scene']:16s} {label:10s} {t['n']:4d} {1e3 * t['certificate']:8.2f} {t['queries_per_motion']:8.1f} "
                f"{1e3 * t['discrete_default']:9.2f} {t['certificate'] / t['discrete_default']:5.2f}x "
                f"{1e3 * t['discrete_0.01']:10.2f} {t['certificate'] / t['discrete_0.01']:5.2f}x "
                f"{int(t['accepted_discrete_default']):14d}"
            )
    print(
        "\n   rejected motions that really collide (5000 probes), and how many of them discrete 1% accepts"
    )
    for r in results:
        n_rej = r["time_failing"]["n"] if r["time_failing"] else 0
        print(
            f"   {r['scene']:16s} rejected {n_rej:3d}  colliding {r['rejected_colliding']:3d}  "
            f"accepted by discrete 1% {r['discrete_accepts_colliding']:3d}"
        )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=1, default=float))
        print(f"\nwrote {args.json}")


if __name__ == "__main__":
    main()
