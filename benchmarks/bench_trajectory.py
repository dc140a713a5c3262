"""Certified trajectories on the task queries, against the usual ways of timing a path.

Run: .venv/bin/python benchmarks/bench_trajectory.py [--scenes panda_shelf bimanual_shelf]
         [--limit N] [--plan-time S] [--no-drake] [--drake-time S] [--out results/trajectory]

For each scene, every task query (the grasp pairs its shipped library connects; the first ``N``
with ``--limit``) is answered by CertifiedGCS (``CertifiedEngine.solve``, ``--plan-time`` seconds
of anytime rounds), and the answer is timed four ways under the scene's joint limits
(``Scene.velocity_limits``, ``Scene.acceleration_limits``):

* **ours**: ``time_parameterize`` (certified blends, toppra; every point of the curve certified);
* **stop**: rest at every waypoint, a trapezoidal speed profile on each straight segment (the
  certified polyline itself; computed in closed form);
* **spline**: the usual uncertified practice: toppra's ``SplineInterpolator`` (cubic spline
  through the same waypoints, chord-length parameter, scipy's not-a-knot ends), timed by toppra's
  ``TOPPRA`` with its default gridpoints and output (``ParametrizeSpline``);
* **drake** (when pydrake imports): Drake's ``GcsTrajectoryOptimization`` on the Dijkstra corridor
  of the same library (as ``planners/drake_gcs.py`` builds it): order-5 Bézier segments, time and
  path-length cost, C² continuity, the velocity bounds and (nonconvex, SNOPT in the restriction)
  the acceleration bounds, zero velocity at both ends. Its own path, not ours.

Every timed answer is judged by an independent probe at 1 kHz: ``scene.is_valid_batch`` on the
configuration at every millisecond (a sample outside the joint bounds counts as invalid), and the
joint velocities and accelerations at those samples against the limits (max ratio reported).
Prints a table per scene and writes ``<out>/<scene>.json`` and ``<out>/summary.md``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from ompl_gcscert.harness.experiments import named_pairs
from ompl_gcscert.planners.engine import CertifiedEngine
from ompl_gcscert.planners.params import PlannerParams
from ompl_gcscert.regions.shipped import scene_library
from ompl_gcscert.scene import load_scene
from ompl_gcscert.trajectory.timing import CertificationError, time_parameterize
from ompl_gcscert.trajectory.trajectory import sample_times

RATE = 1000.0  # Hz of the judge's probe
METHODS = ("ours", "stop", "spline", "drake")


@dataclass
class Timed:
    """One timed answer and the 1 kHz judge's verdict (durations s, depths mm)."""

    method: str
    query: str
    answered: bool
    duration: float = math.nan
    samples: int = 0
    colliding: int = 0  # samples in collision (inside the joint bounds)
    out_of_bounds: int = 0  # samples outside the joint bounds
    max_penetration_mm: float = 0.0
    vel_ratio: float = math.nan
    acc_ratio: float = math.nan
    compute_time: float = 0.0
    note: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def collides(self) -> bool:
        return self.colliding > 0

    @property
    def leaves_bounds(self) -> bool:
        return self.out_of_bounds > 0


def judge(scene, row: Timed, Q: np.ndarray, V: np.ndarray, A: np.ndarray) -> Timed:
    """Fill in the 1 kHz verdict: validity of every sample, limit ratios."""
    valid = scene.is_valid_batch(Q, check=False)
    lo, hi = scene.bounds
    oob = ~np.all((Q >= lo) & (Q <= hi), axis=1)
    bad = np.flatnonzero(~valid & ~oob)
    depth = 0.0
    for i in bad[:: max(1, len(bad) // 200)]:  # at most ~200 exact depth queries
        depth = max(depth, -scene.clearance(Q[i], check=False))
    row.samples, row.colliding, row.out_of_bounds = len(Q), len(bad), int(oob.sum())
    row.max_penetration_mm = 1e3 * max(depth, 0.0)
    row.vel_ratio = float(np.max(np.abs(V) / scene.velocity_limits))
    row.acc_ratio = float(np.max(np.abs(A) / scene.acceleration_limits))
    return row


# ----------------------------------------------------------------------------------------------
# the four timings


def ours(scene, W: np.ndarray, query: str) -> Timed:
    t0 = time.perf_counter()
    try:
        traj = time_parameterize(scene, W)
    except CertificationError as exc:
        return Timed("ours", query, False, note=str(exc))
    row = Timed("ours", query, True, traj.duration, compute_time=time.perf_counter() - t0)
    smp = traj.sample(RATE)
    row.extra = {
        "certified": traj.certified,
        "clearance_queries": traj.certificate.queries,
        **{k: v for k, v in asdict(traj.blends).items()},
    }
    return judge(scene, row, smp.positions, smp.velocities, smp.accelerations)


def stop_every_waypoint(scene, W: np.ndarray, query: str) -> Timed:
    """Rest at every waypoint; per segment the time-optimal trapezoid under the same box limits."""
    v, a = scene.velocity_limits, scene.acceleration_limits
    total = 0.0
    for p, q in itertools.pairwise(W):
        d = float(np.linalg.norm(q - p))
        u = np.abs(q - p) / d
        with np.errstate(divide="ignore"):
            vm, am = float(np.min(v / u)), float(np.min(a / u))
        total += 2.0 * math.sqrt(d / am) if d < vm * vm / am else d / vm + vm / am
    return Timed("stop", query, True, total, note="the certified polyline itself (not probed)")


def spline(scene, W: np.ndarray, query: str) -> Timed:
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as tc

    t0 = time.perf_counter()
    v, a = scene.velocity_limits, scene.acceleration_limits
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))])
    path = toppra.SplineInterpolator(ss / ss[-1], W)
    inst = algo.TOPPRA(
        [
            tc.JointVelocityConstraint(np.column_stack([-v, v])),
            tc.JointAccelerationConstraint(np.column_stack([-a, a])),
        ],
        path,
        solver_wrapper="seidel",
    )
    traj = inst.compute_trajectory(0.0, 0.0)
    if traj is None:
        return Timed("spline", query, False, note="toppra found no parameterization")
    T = float(traj.duration)
    row = Timed("spline", query, True, T, compute_time=time.perf_counter() - t0)
    t = sample_times(T, RATE)
    return judge(scene, row, traj(t), traj(t, 1), traj(t, 2))


def drake_timed(
    scene, library, qs: np.ndarray, qg: np.ndarray, query: str, time_limit: float
) -> Timed:
    """Drake's GcsTrajectoryOptimization in a child process, stopped after ``time_limit`` s.

    Drake's solve cannot be interrupted, and SNOPT's restrictions here run past any solver time
    limit, so the child is forked and killed at the wall-clock limit: the query then has no
    Drake answer.
    """
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    t0 = time.perf_counter()
    child = ctx.Process(target=_drake_child, args=(send, scene, library, qs, qg, query, time_limit))
    child.start()
    send.close()
    row = None
    if recv.poll(time_limit):
        try:
            row = recv.recv()
        except EOFError:
            row = None
    child.join(1.0)
    if child.is_alive():
        child.kill()
        child.join()
    if row is None:
        return Timed(
            "drake", query, False, compute_time=time.perf_counter() - t0,
            note=f"no answer within {time_limit:g} s (wall clock)",
        )  # fmt: skip
    return row


def _drake_child(send, scene, library, qs, qg, query, time_limit) -> None:
    try:
        send.send(_drake_solve(scene, library, qs, qg, query, time_limit))
    finally:
        send.close()


def _drake_solve(
    scene, library, qs: np.ndarray, qg: np.ndarray, query: str, time_limit: float
) -> Timed:
    """Drake's GcsTrajectoryOptimization, timed with the velocity and acceleration bounds."""
    from pydrake.common import Parallelism
    from pydrake.geometry.optimization import GraphOfConvexSetsOptions, HPolyhedron, Point
    from pydrake.planning import GcsTrajectoryOptimization
    from pydrake.solvers import ClarabelSolver, SnoptSolver, SolverOptions

    from ompl_gcscert.planners.drake_gcs import dijkstra_corridor
    from ompl_gcscert.planners.reference_types import query_regions

    t0 = time.perf_counter()
    v, a = scene.velocity_limits, scene.acceleration_limits
    qs, qg, start, goal = query_regions(library, qs, qg)
    found = dijkstra_corridor(library, qs, qg, start, goal) if len(start) and len(goal) else None
    if found is None:
        return Timed("drake", query, False, note="no corridor joins the start's and goal's regions")
    keep = list(found[0])
    local = {u: i for i, u in enumerate(keep)}
    edges = [
        e
        for f in library.interfaces
        if f.u in local and f.v in local
        for e in ((local[f.u], local[f.v]), (local[f.v], local[f.u]))
    ]
    gcs = GcsTrajectoryOptimization(scene.dim)
    regions = gcs.AddRegions(
        [HPolyhedron(library.regions[u].A, library.regions[u].b) for u in keep],
        edges_between_regions=edges, order=5, h_min=1e-3, h_max=20.0, name="regions",
    )  # fmt: skip
    source = gcs.AddRegions([Point(qs)], order=0, name="source")
    target = gcs.AddRegions([Point(qg)], order=0, name="target")
    into = gcs.AddEdges(
        source,
        regions,
        edges_between_regions=[(0, local[int(r)]) for r in start if int(r) in local],
    )
    out = gcs.AddEdges(
        regions, target, edges_between_regions=[(local[int(r)], 0) for r in goal if int(r) in local]
    )
    gcs.AddTimeCost()
    gcs.AddPathLengthCost()
    gcs.AddVelocityBounds(-v, v)
    gcs.AddNonlinearDerivativeBounds(-a, a, 2)
    gcs.AddPathContinuityConstraints(1)
    gcs.AddPathContinuityConstraints(2)
    into.AddZeroDerivativeConstraints(1)
    out.AddZeroDerivativeConstraints(1)
    options = GraphOfConvexSetsOptions()
    clarabel, snopt = ClarabelSolver(), SnoptSolver()
    options.solver = clarabel
    options.restriction_solver = snopt
    options.max_rounded_paths = 5
    options.parallelism = Parallelism(1)
    so = SolverOptions()
    so.SetOption(ClarabelSolver.id(), "time_limit", float(time_limit))
    options.solver_options = so
    try:
        traj, result = gcs.SolvePath(source, target, options)
    except Exception as exc:  # noqa: BLE001 - whatever Drake throws is a failed query
        return Timed(
            "drake",
            query,
            False,
            compute_time=time.perf_counter() - t0,
            note=f"SolvePath threw: {exc}",
        )
    dt = time.perf_counter() - t0
    if not result.is_success():
        return Timed("drake", query, False, compute_time=dt, note=str(result.get_solution_result()))
    T0, T1 = traj.start_time(), traj.end_time()
    t = T0 + sample_times(T1 - T0, RATE)
    Q = traj.vector_values(list(t)).T
    D1, D2 = traj.MakeDerivative(1), traj.MakeDerivative(2)
    row = Timed(
        "drake",
        query,
        True,
        float(T1 - T0),
        compute_time=dt,
        note=f"corridor of {len(keep)} regions",
    )
    return judge(scene, row, Q, D1.vector_values(list(t)).T, D2.vector_values(list(t)).T)


# ----------------------------------------------------------------------------------------------
# the run


def run_scene(
    name: str, limit: int | None, plan_time: float, drake: bool, drake_time: float
) -> dict:
    scene = load_scene(name)
    lib = scene_library(scene, None)
    pairs = named_pairs(scene, lib)
    total = len(pairs)
    pairs = pairs[:limit] if limit else pairs
    print(
        f"\n{name}: {len(pairs)} of {total} task queries; {lib.num_regions} regions; "
        f"limits v = {np.round(scene.velocity_limits, 3).tolist()}, "
        f"a = {np.round(scene.acceleration_limits, 3).tolist()}"
    )
    eng = CertifiedEngine(lib, scene, PlannerParams())
    eng.prepare()
    rows: list[Timed] = []
    unanswered = 0
    for qa, qb in pairs:
        query = f"{qa}-{qb}"
        qs, qg = scene.named(qa), scene.named(qb)
        deadline = time.perf_counter() + plan_time
        rep = eng.solve(qs, qg, ptc=lambda d=deadline: time.perf_counter() > d)
        if not rep.certified:
            unanswered += 1
            print(f"  {query}: CertifiedGCS: {rep.status.value} ({rep.reason})")
            continue
        W = np.asarray(rep.path, dtype=float)
        got = [ours(scene, W, query), stop_every_waypoint(scene, W, query), spline(scene, W, query)]
        if drake:
            got.append(drake_timed(scene, lib, qs, qg, query, drake_time))
        rows.extend(got)
        print(f"  {query}: " + "; ".join(
            f"{r.method} {r.duration:.2f} s"
            + (" COLLIDES" if r.collides else "")
            + (" OUT-OF-BOUNDS" if r.leaves_bounds else "")
            if r.answered else f"{r.method} -"
            for r in got
        ))  # fmt: skip
    return {"scene": name, "queries": len(pairs), "task_queries": total, "unanswered": unanswered,
            "plan_time": plan_time, "rows": rows}  # fmt: skip


def summarize(res: dict) -> tuple[list[str], dict]:
    rows: list[Timed] = res["rows"]
    by = {m: {r.query: r for r in rows if r.method == m} for m in METHODS}
    base = by["ours"]
    lines = [
        (
            f"### {res['scene']}: {len(base)} task queries answered by CertifiedGCS "
            f"(of {res['queries']} run, "
            f"{res['task_queries']} in all)"
        ),
        "",
        (
            "| timing | answers | collide at 1 kHz | leave the joint bounds | max vel / limit | "
            "max acc / limit | "
            "duration median (s) | duration / ours (median, min–max) |"
        ),
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    stats = {}
    for m in METHODS:
        got = [r for r in by[m].values() if r.answered]
        if not by[m]:
            continue
        col = sum(r.collides for r in got)
        oob = sum(r.leaves_bounds for r in got)
        ratio = [
            r.duration / base[q].duration
            for q, r in by[m].items()
            if r.answered and q in base and base[q].answered and base[q].duration > 0
        ]
        probed = [r for r in got if r.samples]
        vr = max((r.vel_ratio for r in probed), default=math.nan)
        ar = max((r.acc_ratio for r in probed), default=math.nan)
        med = float(np.median([r.duration for r in got])) if got else math.nan
        rmed = float(np.median(ratio)) if ratio else math.nan
        stats[m] = {
            "answers": len(got),
            "of": len(by[m]),
            "collide": col,
            "leave_bounds": oob,
            "vel_ratio": vr,
            "acc_ratio": ar,
            "duration_median": med,
            "ratio_median": rmed,
            "ratio_min": min(ratio, default=math.nan),
            "ratio_max": max(ratio, default=math.nan),
            "depth_max_mm": max((r.max_penetration_mm for r in got), default=0.0),
        }
        name = {
            "ours": "ours (certified curve)",
            "stop": "stop at every waypoint",
            "spline": "spline + toppra",
            "drake": "Drake GcsTrajectoryOptimization",
        }[m]
        colcell = "0 (the certified polyline)" if m == "stop" else f"{col} / {len(got)}"
        oobcell = "0" if m == "stop" else f"{oob} / {len(got)}"
        vcell = "1 (by construction)" if m == "stop" else f"{vr:.5f}"
        acell = "1 (by construction)" if m == "stop" else f"{ar:.5f}"
        rcell = (
            "1"
            if m == "ours"
            else f"{rmed:.2f} ({min(ratio):.2f}–{max(ratio):.2f})"
            if ratio
            else "—"
        )
        lines.append(
            f"| {name} | {len(got)} / {len(by[m])} | {colcell} | {oobcell} | {vcell} | {acell} "
            f"| {med:.2f} | {rcell} |"
        )
    o = [r for r in base.values() if r.answered]

    def count(key: str) -> int:
        return int(sum(r.extra[key] for r in o))

    if o:
        lines += [
            "",
            (
                f"Ours: {count('certified')} of {len(o)} trajectories certified; corners "
                f"{count('corners')}, blended {count('blended')} ({count('shrunk')} shrunk), "
                f"stops {count('stopped')}; median "
                f"{np.median([r.extra['clearance_queries'] for r in o]):.0f} clearance queries and "
                f"{np.median([r.compute_time for r in o]):.2f} s per trajectory."
            ),
        ]
    for m, what in (("spline", "splines"), ("drake", "Drake answers")):
        if m in stats and stats[m]["collide"]:
            lines.append(
                f"Colliding {what}: deepest penetration {stats[m]['depth_max_mm']:.1f} mm "
                "(at most ~200 "
                "exact depth queries per answer)."
            )
    return lines, stats


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=["panda_shelf", "bimanual_shelf"])
    ap.add_argument(
        "--limit", type=int, default=12, help="first N task queries per scene (0: all; default 12)"
    )
    ap.add_argument(
        "--plan-time", type=float, default=3.0, help="CertifiedGCS seconds per query (default 3)"
    )
    ap.add_argument(
        "--no-drake", action="store_true", help="skip Drake's timed GcsTrajectoryOptimization"
    )
    ap.add_argument(
        "--drake-time", type=float, default=60.0, help="wall-clock limit per Drake query (s, default 60)"
    )
    ap.add_argument("--out", type=Path, default=Path("results/trajectory"))
    ap.add_argument(
        "--report", action="store_true", help="print the tables of the runs already in --out (no runs)"
    )
    args = ap.parse_args()
    if args.report:
        for name in args.scenes:
            res = json.loads((args.out / f"{name}.json").read_text())
            names = {f.name for f in fields(Timed)}
            res["rows"] = [Timed(**{k: v for k, v in r.items() if k in names}) for r in res["rows"]]
            print("\n".join(summarize(res)[0]) + "\n")
        return
    from ompl_gcscert.planners.drake_gcs import DRAKE_MISSING, drake_available

    drake = not args.no_drake and drake_available()
    if not args.no_drake and not drake:
        print(f"Drake skipped: {DRAKE_MISSING}")
    t0 = time.perf_counter()
    md = [f"# Certified trajectories ({time.strftime('%Y-%m-%d')})", "",
          f"`benchmarks/bench_trajectory.py --limit {args.limit} --plan-time {args.plan_time:g}"
          + (" --no-drake" if not drake else "") + "`", ""]  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.scenes:
        res = run_scene(name, args.limit or None, args.plan_time, drake, args.drake_time)
        lines, stats = summarize(res)
        print("\n" + "\n".join(lines))
        md += lines + [""]
        (args.out / f"{name}.json").write_text(json.dumps(
            {**{k: v for k, v in res.items() if k != "rows"}, "stats": stats,
             "rows": [{**asdict(r), "collides": r.collides, "leaves_bounds": r.leaves_bounds}
                      for r in res["rows"]]},
            indent=1, default=float))  # fmt: skip
    md.append(f"Total time {time.perf_counter() - t0:.0f} s.")
    (args.out / "summary.md").write_text("\n".join(md) + "\n")
    print(f"\nwritten to {args.out}/ ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
