"""``gcscert plan``: one query with any planner arm, the answer judged by ``verify_path``."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import (
    EXIT_NO_PATH,
    EXIT_OK,
    EXIT_UNCERTIFIED,
    Command,
    UserError,
    check_positive,
    parse_configuration,
)

__all__ = ["COMMANDS", "cmd_plan"]


def configure_plan(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert plan``."""
    from ..planners.arms import ARMS

    p.add_argument("scene", help="scene name or TOML path")
    p.add_argument("start", help="named configuration or comma-separated joint values")
    p.add_argument("goal", help="named configuration or comma-separated joint values")
    p.add_argument("--library", help="region library: path, SCENE/NAME or SCENE (default: the scene's default library)")
    p.add_argument("--planner", default="CertifiedGCS", choices=sorted(ARMS), help="planner arm (default CertifiedGCS)")
    p.add_argument("--time", type=float, default=10.0, help="time limit in seconds (default 10)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE", help="CertifiedGCS parameter (repeatable)")
    p.add_argument("--padding", type=float, default=0.0, metavar="M",
                   help="safety margin in m: checker, certificate, CertifiedGCS and the judge prove clearance >= M (default 0)")
    p.add_argument("--seed", type=int, default=1, help="OMPL random seed (sampling planners)")
    p.add_argument("--out", type=Path, help="write the path as a path file (JSON with the scene's identity, the "
                   "waypoints, OMPL's printAsMatrix text and the verdict): gcscert replay --path plays it")
    p.add_argument("--trajectory", type=Path, metavar="FILE",
                   help="time the answer (certified blends, toppra, the scene's joint limits) and write it: .json or .csv")
    p.add_argument("--rate", type=float, default=100.0, metavar="HZ", help="samples per second in --trajectory (default 100)")


def cmd_plan(args: argparse.Namespace) -> int:
    """Plan one query with any planner arm and judge the answer with verify_path."""
    from ..certify.certificate import verify_path
    from ..certify.validators import make_setup
    from ..ompl import ob, ou
    from ..options import parse_assignments
    from ..planners.arms import ARMS, GCS_PLANNERS, make_planner
    from ..planners.certified import CertifiedGCS
    from ..planners.ompl_io import waypoints
    from ..planners.path_file import write_path
    from ..regions.shipped import scene_library
    from ..scene import load_scene

    scene = load_scene(args.scene)
    qs, qg = parse_configuration(scene, args.start), parse_configuration(scene, args.goal)
    check_positive(args, "time")
    check_positive(args, "padding", allow_zero=True)
    check_positive(args, "rate")
    if args.trajectory is not None and args.trajectory.suffix.lower() not in (".json", ".csv"):
        raise UserError(f"--trajectory {args.trajectory}: the file must end in .json or .csv")
    name, validator = ARMS[args.planner]
    lib = scene_library(scene, args.library) if name in GCS_PLANNERS else None
    ou.RNG.setSeed(args.seed)
    ou.setLogLevel(ou.LOG_INFO if args.verbose else ou.LOG_WARN)
    ss = make_setup(scene, validator=validator, padding=args.padding)
    params = parse_assignments(args.param, "--param")
    if name == "CertifiedGCS" and args.padding:
        params.setdefault("padding", repr(args.padding))
    planner = make_planner(name, ss.getSpaceInformation(), lib, scene, params)
    ss.setPlanner(planner)
    a, b = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
    for i in range(scene.dim):
        a[i], b[i] = float(qs[i]), float(qg[i])
    ss.setStartAndGoalStates(a, b)
    status = ss.solve(args.time)
    print(f"{args.planner}: {status}")
    report = planner.last_result if isinstance(planner, CertifiedGCS) else None
    if report is not None:
        print(f"  {report.status.value}: {report.reason}; cost {report.cost:.4f} (raw {report.raw_cost:.4f}), "
              f"gamma {report.gamma:.3f}, first certified after {report.time_to_first:.3f} s, "
              f"{report.clearance_queries} clearance queries, {report.repairs} repairs")
        if report.before_refinement:
            print("  planned on the library before refinement: the refined graph refused the query")
    if not ss.haveExactSolutionPath():
        print("  no path")
        return EXIT_NO_PATH
    W = waypoints(ss.getSolutionPath(), scene.dim)
    verdict = verify_path(scene, W, padding=args.padding)
    print(f"  judge: {verdict.summary()}")
    if not verdict.certified:
        print("  the delivered path is NOT certified" + (" and collides" if verdict.colliding_probes else ""))
    if args.out:
        info = {"certified": verdict.certified, "length": verdict.length,
                "max_penetration_mm": verdict.max_penetration_mm, "padding": args.padding,
                "status": str(status)}
        write_path(args.out, scene, W, planner=args.planner, info=info)
        print(f"  written to {args.out}")
    if not verdict.certified:
        return EXIT_UNCERTIFIED
    if args.trajectory is not None:
        return write_trajectory(scene, W, args.trajectory, args.rate, args.padding)
    return EXIT_OK


def write_trajectory(scene, W, path: Path, rate: float, padding: float = 0.0) -> int:
    """Time a certified answer, print its duration and the 1 kHz limits check, write it."""
    from ..trajectory.timing import CertificationError, time_parameterize

    try:
        traj = time_parameterize(scene, W, padding=padding)
    except CertificationError as exc:
        print(f"  trajectory: none ({exc})")
        return EXIT_NO_PATH
    rv, ra = traj.limit_ratios(1000.0)
    ok = "respected" if max(rv, ra) <= 1.0 + 1e-9 else "EXCEEDED"
    print(f"  trajectory: {traj.duration:.3f} s along {traj.length:.4f}; {traj.blends.summary()}; "
          f"every point certified ({traj.certificate.queries} clearance queries)")
    print(f"  limits at 1 kHz: max |velocity| / limit {rv:.4f}, max |acceleration| / limit {ra:.4f}: {ok}")
    traj.save(path, rate)
    print(f"  trajectory written to {path} ({rate:g} Hz samples)")
    return EXIT_OK


COMMANDS = (Command("plan", "plan one query with a planner arm and verify the answer", configure_plan, cmd_plan),)
