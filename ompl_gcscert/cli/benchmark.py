"""``gcscert benchmark`` and ``gcscert demo``: planners head to head in OMPL's Benchmark, judged."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from .common import Command, UserError, check_positive, parse_configuration

if TYPE_CHECKING:
    from ..harness.benchmark import BenchmarkResult

__all__ = [
    "COMMANDS",
    "DEMO_PLANNERS",
    "DEMO_QUERIES",
    "DEMO_SCENE",
    "DEMO_TIME",
    "FULL_RUNS",
    "FULL_TIME",
    "add_cluster_options",
    "closing_lines",
    "cmd_benchmark",
    "cmd_demo",
    "full_benchmark_command",
    "job_executor",
    "resume_hint",
    "run_benchmark_command",
    "select_queries",
]

#: The demo's line-up and the benchmark's default: our planner, GCS*, and OMPL's RRT-Connect, BIT*
#: and AIT*, each with OMPL's discrete motion validator and with our certificate (``+cert``).
DEMO_PLANNERS = (
    "CertifiedGCS,GCSStar,RRTConnect,RRTConnect+cert,BITstar,BITstar+cert,AITstar,AITstar+cert"
)
#: The demo's scene (the shipped default), grasp queries and time limit per run (s): sized so a
#: fresh clone installs and runs ``make demo`` in about 5 minutes on 2 cores.
DEMO_SCENE = "panda_shelf"
DEMO_QUERIES = 4
DEMO_TIME = 4.0
#: The full benchmark of the demo's line-up (``gcscert benchmark``'s default planners): every
#: grasp query, this many runs of this many seconds each.
FULL_RUNS, FULL_TIME = 5, 10.0


def full_benchmark_command(scene: str) -> str:
    """The command of the full benchmark on ``scene``: the demo's line-up on every grasp query."""
    return (
        f"gcscert benchmark {scene} --runs {FULL_RUNS} --time {FULL_TIME:g} --out results/benchmark"
    )


def configure_benchmark(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert benchmark``."""
    from ..planners.arms import ARMS

    p.add_argument("scene", help="scene name or TOML path")
    p.add_argument(
        "--library",
        help="region library: path, SCENE/NAME or SCENE (default: the scene's default library)",
    )
    p.add_argument(
        "--queries",
        default="grasp",
        help="'grasp' (pairs of grasp_* configurations the library connects), "
        "'named' (all named pairs) or A:B,C:D of named configurations (default grasp)",
    )
    p.add_argument("--limit", type=int, default=None, help="use at most this many queries")
    p.add_argument(
        "--planners", default=DEMO_PLANNERS, help=f"comma-separated arms from: {', '.join(ARMS)}"
    )
    p.add_argument("--runs", type=int, default=1, help="runs per query and planner (default 1)")
    p.add_argument(
        "--time", type=float, default=10.0, help="time limit per run in seconds (default 10)"
    )
    p.add_argument("--jobs", type=int, default=None, help="parallel jobs (default: one per core)")
    add_cluster_options(p)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument(
        "--param", action="append", metavar="NAME=VALUE", help="CertifiedGCS parameter (repeatable)"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("results/benchmark"),
        help="output folder (default results/benchmark)",
    )
    p.add_argument(
        "--padding",
        type=float,
        default=0.0,
        metavar="M",
        help="safety margin in m: checker, certificate, CertifiedGCS and the judge prove "
        "clearance >= M (default 0)",
    )


def add_cluster_options(p: argparse.ArgumentParser) -> None:
    """``--scheduler`` and ``--resume`` (``gcscert benchmark`` and ``gcscert experiment``)."""
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the jobs on the dask.distributed cluster at ADDRESS (tcp://host:8786; needs "
        "the [cluster] extra; docs/cluster.md)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the jobs an interrupted run of the same command finished in --out; run the rest",
    )


def job_executor(args: argparse.Namespace):
    """``(executor, client)`` for ``--scheduler`` (a dask Client, to close) or ``--jobs``."""
    from concurrent.futures import ThreadPoolExecutor

    from ..harness.cluster import connect

    if getattr(args, "scheduler", None):
        client = connect(args.scheduler)
        return client, client
    jobs = getattr(args, "jobs", None)
    return (ThreadPoolExecutor(max_workers=jobs) if jobs else None), None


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
        raise UserError(
            f"no queries: {spec!r} gives none on {scene.name}"
            + (" that the library connects" if lib else "")
        )
    if limit and len(qs) > limit:  # spread the chosen queries over the whole list
        step = len(qs) / limit
        qs = [qs[int(i * step)] for i in range(limit)]
    return qs


def run_benchmark_command(
    args: argparse.Namespace, *, title: str = "benchmark", full_benchmark: str | None = None
) -> int:
    """Shared by ``benchmark`` and ``demo``: run, print the table, say where the files are."""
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
    print(
        f"{title}: {scene.name}, {len(queries)} queries x {len(arms)} planners x {args.runs} runs, "
        f"{args.time:g} s limit, in OMPL's Benchmark -> {args.out}"
    )
    print(f"planners: {', '.join(arms)}")
    ex, client = job_executor(args)
    if client is not None:
        print(f"cluster: {args.scheduler} ({len(client.scheduler_info()['workers'])} workers)")
    try:
        res = run_benchmark(
            str(scene.source),
            lib_path,
            queries,
            arms,
            runs=args.runs,
            time_limit=args.time,
            seed=args.seed,
            out_dir=args.out,
            experiment=title,
            executor=ex,
            progress=Progress(jobs, "jobs"),
            planner_params=parse_assignments(args.param, "--param"),
            padding=args.padding,
            resume=getattr(args, "resume", False),
        )
    except KeyboardInterrupt:
        print(resume_hint(args.out), file=sys.stderr)
        raise
    finally:
        if client is not None:
            client.close()
    if res.jobs_kept or res.jobs_lost:
        print(
            f"jobs: {res.jobs_run} run, {res.jobs_kept} kept from {args.out / 'jobs'} (--resume)"
            + (f", {res.jobs_lost} lost with their workers (--resume runs them again)" if res.jobs_lost else "")
        )
    print(summary_table(res.records))
    print(
        f"\n{res.wall_time:.0f} s. cost / best: a planner's certified cost over the best "
        "certified cost any planner found on the query, median over the same queries for every "
        "planner (— : certified at most half of them)."
    )
    if full_benchmark:  # say how big it is
        n_all = len(select_queries(scene, lib, args.queries, None))
        full_benchmark += (
            f"   (all {n_all} queries x {len(arms)} planners x {FULL_RUNS} runs,"
            f" up to {FULL_TIME:g} s each)"
        )
    for line in closing_lines(res, full_benchmark=full_benchmark):
        print(line)
    return 0


def resume_hint(out: Path) -> str:
    """What to do after an interruption: the finished jobs are kept."""
    return f"finished jobs are kept under {out}: the same command with --resume runs the rest"


def closing_lines(res: BenchmarkResult, *, full_benchmark: str | None = None) -> list[str]:
    """What a newcomer can do next: open the database, read the report and plots, run more.

    The third line (the command for the full benchmark) only when ``full_benchmark`` is given.
    """
    logs = res.out_dir / "logs"
    if res.db is not None:
        db = (
            f"database: {res.db} - upload it at https://plannerarena.org or open it in a local "
            f"Planner Arena (OMPL's plannerarena); ompl_benchmark_statistics.py {logs}/*.log "
            "makes one from the OMPL logs"
        )
    else:
        db = f"database: none (no job wrote an OMPL log in {logs})"
    plots = ", ".join(str(p) for p in res.plots) or "none"
    lines = [db, f"report: {res.report}; plots: {plots}"]
    if full_benchmark:
        lines.append(f"full benchmark: {full_benchmark}")
    return lines


def cmd_benchmark(args: argparse.Namespace) -> int:
    """Run planners head to head in OMPL's Benchmark and judge every answer."""
    check_positive(args, "runs", "time", "limit", "jobs")
    check_positive(args, "padding", allow_zero=True)
    return run_benchmark_command(args)


def configure_demo(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert demo``."""
    p.add_argument(
        "--scene", default=DEMO_SCENE, help=f"scene (default: the shipped default, {DEMO_SCENE})"
    )
    p.add_argument(
        "--queries",
        type=int,
        default=DEMO_QUERIES,
        help=f"grasp queries to run, spread over all of them (default {DEMO_QUERIES})",
    )
    p.add_argument(
        "--time",
        type=float,
        default=DEMO_TIME,
        help=f"time limit per run in seconds (default {DEMO_TIME:g})",
    )
    p.add_argument("--out", default="results/demo", help="output folder (default results/demo)")


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job: CertifiedGCS, GCS* and OMPL's RRT-Connect, BIT* and AIT* (each with OMPL's
    motion check and with our certificate) on the default scene's grasp queries, every answer
    judged."""
    check_positive(args, "queries", "time")
    bench = argparse.Namespace(
        scene=args.scene,
        library=None,
        queries="grasp",
        limit=args.queries,
        planners=DEMO_PLANNERS,
        runs=1,
        time=args.time,
        jobs=None,
        seed=1,
        param=None,
        out=Path(args.out),
        padding=0.0,
        scheduler=None,
        resume=False,
    )
    return run_benchmark_command(
        bench, title="demo", full_benchmark=full_benchmark_command(args.scene)
    )


COMMANDS = (
    Command("demo", "run the main job on the shipped default scene", configure_demo, cmd_demo),
    Command(
        "benchmark",
        "run planners head to head in OMPL's Benchmark, judge every answer",
        configure_benchmark,
        cmd_benchmark,
    ),
)
