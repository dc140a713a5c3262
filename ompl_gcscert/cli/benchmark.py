"""``gcscert benchmark`` and ``gcscert demo``: planners head to head in OMPL's Benchmark, judged."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import Command, UserError, check_positive, parse_configuration

__all__ = ["COMMANDS", "DEMO_PLANNERS", "cmd_benchmark", "cmd_demo", "run_benchmark_command", "select_queries"]

#: The demo's line-up and the benchmark's default.
DEMO_PLANNERS = "CertifiedGCS,GCSStar,RRTConnect,RRTConnect+cert"


def configure_benchmark(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert benchmark``."""
    from ..planners.arms import ARMS

    p.add_argument("scene", help="scene name or TOML path")
    p.add_argument("--library", help="region library: path, SCENE/NAME or SCENE (default: the scene's default library)")
    p.add_argument("--queries", default="grasp", help="'grasp' (pairs of grasp_* configurations the library connects), "
                   "'named' (all named pairs) or A:B,C:D of named configurations (default grasp)")
    p.add_argument("--limit", type=int, default=None, help="use at most this many queries")
    p.add_argument("--planners", default=DEMO_PLANNERS, help=f"comma-separated arms from: {', '.join(ARMS)}")
    p.add_argument("--runs", type=int, default=1, help="runs per query and planner (default 1)")
    p.add_argument("--time", type=float, default=10.0, help="time limit per run in seconds (default 10)")
    p.add_argument("--jobs", type=int, default=None, help="parallel jobs (default: one per core)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--param", action="append", metavar="NAME=VALUE", help="CertifiedGCS parameter (repeatable)")
    p.add_argument("--out", type=Path, default=Path("results/benchmark"), help="output folder (default results/benchmark)")
    p.add_argument("--padding", type=float, default=0.0, metavar="M",
                   help="safety margin in m: checker, certificate, CertifiedGCS and the judge prove clearance >= M (default 0)")


def select_queries(scene, lib, spec: str, limit: int | None):
    """The benchmark's queries: ``grasp``, ``named`` or ``A:B,C:D``, spread down to ``limit``."""
    from ..harness.records import Query, grasp_queries

    if spec == "grasp":
        qs = grasp_queries(scene, lib)
    elif spec == "named":
        qs = grasp_queries(scene, lib, prefix="")
    else:
        qs = []
        for item in spec.split(","):
            a, sep, b = item.partition(":")
            if not sep:
                raise UserError(f"query {item!r} must be NAME_A:NAME_B")
            qa, qb = parse_configuration(scene, a), parse_configuration(scene, b)
            qs.append(Query(f"{a}-{b}", tuple(map(float, qa)), tuple(map(float, qb))))
    if not qs:
        raise UserError(f"no queries: {spec!r} gives none on {scene.name}" + (" that the library connects" if lib else ""))
    if limit and len(qs) > limit:  # spread the chosen queries over the whole list
        step = len(qs) / limit
        qs = [qs[int(i * step)] for i in range(limit)]
    return qs


def run_benchmark_command(args: argparse.Namespace, *, title: str = "benchmark") -> int:
    """Shared by ``benchmark`` and ``demo``: run, print the table, say where the files are."""
    from concurrent.futures import ThreadPoolExecutor

    from ..harness.benchmark import run_benchmark
    from ..harness.report import summary_table
    from ..options import parse_assignments
    from ..planners.arms import ARMS, GCS_PLANNERS
    from ..progress import Progress
    from ..regions.shipped import scene_library
    from ..scene import load_scene

    scene = load_scene(args.scene)
    arms = [a.strip() for a in args.planners.split(",") if a.strip()]
    bad = [a for a in arms if a not in ARMS]
    if bad:
        raise UserError(f"unknown planner arm(s) {bad}; known: {', '.join(ARMS)}")
    lib, lib_path = None, None
    if any(ARMS[a][0] in GCS_PLANNERS for a in arms) or args.queries == "grasp":
        lib = scene_library(scene, args.library)
        lib_path = str(lib.path)
    queries = select_queries(scene, lib, args.queries, args.limit)
    jobs = len(queries) * len(arms)
    print(f"{title}: {scene.name}, {len(queries)} queries x {len(arms)} planners x {args.runs} runs, "
          f"{args.time:g} s limit -> {args.out}")
    ex = ThreadPoolExecutor(max_workers=args.jobs) if args.jobs else None
    res = run_benchmark(str(scene.source), lib_path, queries, arms, runs=args.runs, time_limit=args.time, seed=args.seed,
                        out_dir=args.out, experiment=title, executor=ex, progress=Progress(jobs, "jobs"),
                        planner_params=parse_assignments(args.param, "--param"), padding=args.padding)
    print(summary_table(res.records))
    print(f"\nlogs: {args.out / 'logs'}\ndatabase (Planner Arena): {res.db}\nreport: {res.report}\nplots: "
          + ", ".join(map(str, res.plots)) + f"\n({res.wall_time:.0f} s)")
    return 0


def cmd_benchmark(args: argparse.Namespace) -> int:
    """Run planners head to head in OMPL's Benchmark and judge every answer."""
    check_positive(args, "runs", "time", "limit", "jobs")
    check_positive(args, "padding", allow_zero=True)
    return run_benchmark_command(args)


def configure_demo(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert demo``."""
    p.add_argument("--scene", default="panda_shelf", help="scene (default: the shipped default, panda_shelf)")
    p.add_argument("--queries", type=int, default=6, help="grasp queries to run (default 6)")
    p.add_argument("--time", type=float, default=10.0, help="time limit per run in seconds (default 10)")
    p.add_argument("--out", default="results/demo", help="output folder (default results/demo)")


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job: a short head to head on the default scene's grasp queries, every answer judged."""
    check_positive(args, "queries", "time")
    bench = argparse.Namespace(
        scene=args.scene, library=None, queries="grasp", limit=args.queries, planners=DEMO_PLANNERS,
        runs=1, time=args.time, jobs=None, seed=1, param=None, out=Path(args.out), padding=0.0,
    )
    return run_benchmark_command(bench, title="demo")


COMMANDS = (
    Command("demo", "run the main job on the shipped default scene", configure_demo, cmd_demo),
    Command("benchmark", "run planners head to head in OMPL's Benchmark, judge every answer", configure_benchmark,
            cmd_benchmark),
)
