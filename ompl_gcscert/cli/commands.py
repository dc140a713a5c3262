"""Subcommands of ``gcscert`` beyond ``scene`` and ``demo``: libraries, audit, interop."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from .app import UserError, command


def _library_path(arg: str) -> tuple[Path, str | None]:
    """A library argument: a path, or ``SCENE/NAME`` / ``SCENE`` for a shipped library."""
    from ..scene import scenes_dir

    p = Path(arg)
    if p.suffix == ".npz" or p.exists():
        return p, None
    scene, _, name = arg.partition("/")
    if not name:
        from ..scene import load_scene

        name = load_scene(scene)._spec.get("default_library", "")
        if not name:
            raise UserError(f"scene {scene!r} names no default library; give SCENE/NAME or a path")
    path = scenes_dir() / scene.split(":")[0] / f"{name}.npz"
    if not path.is_file():
        avail = sorted(f.stem for f in (scenes_dir() / scene.split(":")[0]).glob("*.npz"))
        raise UserError(f"no library {name!r} for scene {scene!r}" + (f"; shipped: {', '.join(avail)}" if avail else ""))
    return path, scene


def load_library_and_scene(arg: str, scene_arg: str | None = None):
    """Load a library (path or SCENE/NAME) and its scene, checking they belong together."""
    from ..regions.library import RegionLibrary
    from ..scene import load_scene

    path, scene_name = _library_path(arg)
    if scene_arg is None:
        if scene_name is None:
            header = path.with_suffix(".json")
            if not header.is_file():
                raise UserError(f"{path}: no header file {header.name}; pass --scene")
            scene_name = json.loads(header.read_text()).get("scene")
            if not scene_name:
                raise UserError(f"{header}: names no scene; pass --scene")
        scene_arg = scene_name
    scene = load_scene(scene_arg)
    return RegionLibrary.load(path, scene), scene


# ----------------------------------------------------------------------------------------------
# audit


def _configure_audit(p: argparse.ArgumentParser) -> None:
    p.add_argument("library", help="library file (.npz) or SCENE/NAME of a shipped one")
    p.add_argument("--scene", help="scene to check against (default: the one named in the header)")
    p.add_argument("--samples", type=int, default=2000, help="uniform interface samples (default 2000)")
    p.add_argument("--volume-samples", type=int, default=None, help="uniform region samples (default: --samples)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--json", type=Path, default=None, help="also write the full report as JSON here")
    p.add_argument("--worst", type=int, default=10, help="rows of the worst interfaces/regions to print")


def cmd_audit(args: argparse.Namespace) -> int:
    """Audit a region library: interface contamination and the volume statistic against the oracle."""
    from ..regions.audit import audit_library, write_report

    if args.samples < 0:
        raise UserError("--samples must be >= 0")
    lib, scene = load_library_and_scene(args.library, args.scene)
    t = time.perf_counter()
    rep = audit_library(lib, scene, args.samples, volume_samples=args.volume_samples, rng=args.seed)
    print(rep.table(args.worst))
    print(f"  ({time.perf_counter() - t:.1f} s)")
    if args.json:
        write_report(rep, args.json)
        print(f"  report written to {args.json}")
    return 0


cmd_audit.configure = _configure_audit
command("audit", "measure how much of a library's interfaces and volume is in collision")(cmd_audit)


# ----------------------------------------------------------------------------------------------
# import / export of plain (A, b) files


def _configure_import(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", type=Path, help=".npz with A_0, b_0, A_1, b_1, ... (Drake HPolyhedron A(), b())")
    p.add_argument("out", type=Path, help="library file to write (.npz + .json header)")
    p.add_argument("--scene", required=True, help="the scene the regions belong to")


def cmd_import(args: argparse.Namespace) -> int:
    """Turn a plain .npz of (A, b) regions into a validated region library of a scene."""
    from ..regions.library import RegionLibrary, read_ab_file
    from ..scene import load_scene

    scene = load_scene(args.scene)
    As, bs = read_ab_file(args.source)
    lib = RegionLibrary.from_arrays(As, bs, scene=scene, meta={"source": str(args.source), "generator": "imported"})
    path = lib.save(args.out)
    print(f"{lib!r}\nwritten to {path}")
    return 0


cmd_import.configure = _configure_import
command("import", "import (A, b) regions from a plain .npz as a library of a scene")(cmd_import)


def _configure_export(p: argparse.ArgumentParser) -> None:
    p.add_argument("library", help="library file (.npz) or SCENE/NAME")
    p.add_argument("out", type=Path, help="plain .npz to write with keys A_i, b_i")


def cmd_export(args: argparse.Namespace) -> int:
    """Write a library's regions as a plain .npz of (A, b) pairs (for Drake's HPolyhedron)."""
    from ..regions.library import RegionLibrary, write_ab_file

    path, _ = _library_path(args.library)
    lib = RegionLibrary.load(path)
    As, bs = lib.to_arrays()
    write_ab_file(args.out, As, bs)
    print(f"{len(As)} regions written to {args.out}")
    return 0


cmd_export.configure = _configure_export
command("export", "export a library's regions as plain (A, b) arrays")(cmd_export)


# ----------------------------------------------------------------------------------------------
# plan


def parse_configuration(scene, text: str):
    """A named configuration of ``scene`` or comma-separated joint values."""
    import numpy as np

    if text in scene.named_configurations:
        return scene.named(text)
    try:
        q = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise UserError(
            f"{text!r} is neither a named configuration of {scene.name} ({', '.join(sorted(scene.named_configurations))}) "
            "nor comma-separated numbers"
        ) from None
    return scene.check_configuration(q)


def _params(items) -> dict[str, str]:
    out = {}
    for item in items or []:
        key, eq, val = item.partition("=")
        if not eq:
            raise UserError(f"--param {item!r} must be name=value")
        out[key.strip()] = val.strip()
    return out


def _configure_plan(p: argparse.ArgumentParser) -> None:
    from ..planners.arms import ARMS

    p.add_argument("scene", help="scene name or TOML path")
    p.add_argument("start", help="named configuration or comma-separated joint values")
    p.add_argument("goal", help="named configuration or comma-separated joint values")
    p.add_argument("--library", help="region library: path or SCENE/NAME (default: the scene's default library)")
    p.add_argument("--planner", default="CertifiedGCS", choices=sorted(ARMS), help="planner arm (default CertifiedGCS)")
    p.add_argument("--time", type=float, default=10.0, help="time limit in seconds (default 10)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE", help="CertifiedGCS parameter (repeatable)")
    p.add_argument("--seed", type=int, default=1, help="OMPL random seed (sampling planners)")
    p.add_argument("--out", type=Path, help="write the waypoints and the verdict as JSON here")


def cmd_plan(args: argparse.Namespace) -> int:
    """Plan one query with any planner arm and judge the answer with verify_path."""
    from ..planners.arms import ARMS, GCS_PLANNERS, make_planner
    from ..planners.ompl_io import waypoints
    from ..certify.certificate import verify_path
    from ..ompl import ob, ou
    from ..scene import load_scene
    from ..certify.validators import make_setup

    scene = load_scene(args.scene)
    qs, qg = parse_configuration(scene, args.start), parse_configuration(scene, args.goal)
    if args.time <= 0:
        raise UserError("--time must be > 0")
    name, validator = ARMS[args.planner]
    lib = None
    if name in GCS_PLANNERS:
        lib, _ = load_library_and_scene(args.library or scene.name.split(":")[0], scene.source and str(scene.source))
    ou.RNG.setSeed(args.seed)
    ou.setLogLevel(ou.LOG_INFO if args.verbose else ou.LOG_WARN)
    ss = make_setup(scene, validator=validator)
    planner = make_planner(name, ss.getSpaceInformation(), lib, scene, _params(args.param))
    ss.setPlanner(planner)
    a, b = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
    for i in range(scene.dim):
        a[i], b[i] = float(qs[i]), float(qg[i])
    ss.setStartAndGoalStates(a, b)
    status = ss.solve(args.time)
    print(f"{args.planner}: {status}")
    report = getattr(planner, "last_report", None)
    if report is not None:
        print(f"  {report.status.value}: {report.reason}; cost {report.cost:.4f} (raw {report.raw_cost:.4f}), "
              f"gamma {report.gamma:.3f}, first certified after {report.time_to_first:.3f} s, "
              f"{report.clearance_queries} clearance queries, {report.repairs} repairs")
    if not ss.haveExactSolutionPath():
        print("  no path")
        return 1
    W = waypoints(ss.getSolutionPath(), scene.dim)
    verdict = verify_path(scene, W)
    print(f"  judge: {verdict.summary()}")
    if args.out:
        import json

        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"scene": scene.name, "planner": args.planner, "waypoints": W.tolist(),
                                        "certified": verdict.certified, "length": verdict.length,
                                        "max_penetration_mm": verdict.max_penetration_mm}, indent=1))
        print(f"  written to {args.out}")
    return 0


cmd_plan.configure = _configure_plan
command("plan", "plan one query with a planner arm and verify the answer")(cmd_plan)


# ----------------------------------------------------------------------------------------------
# benchmark


def _configure_benchmark(p: argparse.ArgumentParser) -> None:
    from ..planners.arms import ARMS

    p.add_argument("scene", help="scene name or TOML path")
    p.add_argument("--library", help="region library: path or SCENE/NAME (default: the scene's default library)")
    p.add_argument("--queries", default="grasp", help="'grasp' (pairs of grasp_* configurations the library connects), "
                   "'named' (all named pairs) or A:B,C:D of named configurations (default grasp)")
    p.add_argument("--limit", type=int, default=None, help="use at most this many queries")
    p.add_argument("--planners", default="CertifiedGCS,GCSStar,RRTConnect,RRTConnect+cert",
                   help=f"comma-separated arms from: {', '.join(ARMS)}")
    p.add_argument("--runs", type=int, default=1, help="runs per query and planner (default 1)")
    p.add_argument("--time", type=float, default=10.0, help="time limit per run in seconds (default 10)")
    p.add_argument("--jobs", type=int, default=None, help="parallel jobs (default: one per core)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--param", action="append", metavar="NAME=VALUE", help="CertifiedGCS parameter (repeatable)")
    p.add_argument("--out", type=Path, default=Path("results/benchmark"), help="output folder (default results/benchmark)")


def _queries(scene, lib, spec: str, limit):
    from ..harness.benchmark import Query, grasp_queries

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

    from ..harness.benchmark import run_benchmark, summary_table
    from ..planners.arms import ARMS, GCS_PLANNERS
    from ..progress import Progress
    from ..scene import load_scene

    scene = load_scene(args.scene)
    arms = [a.strip() for a in args.planners.split(",") if a.strip()]
    bad = [a for a in arms if a not in ARMS]
    if bad:
        raise UserError(f"unknown planner arm(s) {bad}; known: {', '.join(ARMS)}")
    lib, lib_path = None, None
    if any(ARMS[a][0] in GCS_PLANNERS for a in arms) or args.queries == "grasp":
        lib, _ = load_library_and_scene(args.library or scene.name.split(":")[0], str(scene.source))
        lib_path = str(lib.path)
    queries = _queries(scene, lib, args.queries, args.limit)
    jobs = len(queries) * len(arms)
    print(f"{title}: {scene.name}, {len(queries)} queries x {len(arms)} planners x {args.runs} runs, "
          f"{args.time:g} s limit -> {args.out}")
    ex = ThreadPoolExecutor(max_workers=args.jobs) if args.jobs else None
    res = run_benchmark(str(scene.source), lib_path, queries, arms, runs=args.runs, time_limit=args.time, seed=args.seed,
                        out_dir=args.out, experiment=title, executor=ex, progress=Progress(jobs, "jobs"),
                        planner_params=_params(args.param))
    print(summary_table(res.records))
    print(f"\nlogs: {args.out / 'logs'}\ndatabase (Planner Arena): {res.db}\nreport: {res.report}\nplots: "
          + ", ".join(map(str, res.plots)) + f"\n({res.wall_time:.0f} s)")
    return 0


def cmd_benchmark(args: argparse.Namespace) -> int:
    """Run planners head to head in OMPL's Benchmark and judge every answer."""
    if args.runs < 1 or args.time <= 0:
        raise UserError("--runs must be >= 1 and --time > 0")
    return run_benchmark_command(args)


cmd_benchmark.configure = _configure_benchmark
command("benchmark", "run planners head to head in OMPL's Benchmark, judge every answer")(cmd_benchmark)


# ----------------------------------------------------------------------------------------------
# library generation (ompl_gcscert.cli.build_library)

from .build_library import cmd_build_library, configure_build_library  # noqa: E402

cmd_build_library.configure = configure_build_library
command("build-library", "grow a region library for a scene (IRIS-ZO style)")(cmd_build_library)

from .visual import cmd_figure, cmd_replay, configure_figure, configure_replay  # noqa: E402

cmd_figure.configure = configure_figure
command("figure", "draw the method's figures on floorplan2d, or plot experiment data")(cmd_figure)
cmd_replay.configure = configure_replay
command("replay", "write an offline 3-D HTML replay of the reference and certified answers")(cmd_replay)
