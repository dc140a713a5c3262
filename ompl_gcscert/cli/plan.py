"""``gcscert plan``: one query with any planner arm, the answer judged by ``verify_path``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import Command, UserError, parse_configuration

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
    p.add_argument("--seed", type=int, default=1, help="OMPL random seed (sampling planners)")
    p.add_argument("--out", type=Path, help="write the waypoints and the verdict as JSON here")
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
    from ..planners.ompl_io import waypoints
    from ..regions.shipped import scene_library
    from ..scene import load_scene

    scene = load_scene(args.scene)
    qs, qg = parse_configuration(scene, args.start), parse_configuration(scene, args.goal)
    if args.time <= 0:
        raise UserError("--time must be > 0")
    if args.trajectory is not None and args.trajectory.suffix.lower() not in (".json", ".csv"):
        raise UserError(f"--trajectory {args.trajectory}: the file must end in .json or .csv")
    name, validator = ARMS[args.planner]
    lib = scene_library(scene, args.library) if name in GCS_PLANNERS else None
    ou.RNG.setSeed(args.seed)
    ou.setLogLevel(ou.LOG_INFO if args.verbose else ou.LOG_WARN)
    ss = make_setup(scene, validator=validator)
    planner = make_planner(name, ss.getSpaceInformation(), lib, scene, parse_assignments(args.param, "--param"))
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
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"scene": scene.name, "planner": args.planner, "waypoints": W.tolist(),
                                        "certified": verdict.certified, "length": verdict.length,
                                        "max_penetration_mm": verdict.max_penetration_mm}, indent=1))
        print(f"  written to {args.out}")
    if args.trajectory is not None:
        return write_trajectory(scene, W, args.trajectory, args.rate)
    return 0


def write_trajectory(scene, W, path: Path, rate: float) -> int:
    """Time a certified answer, print its duration and the 1 kHz limits check, write it."""
    from ..trajectory.timing import CertificationError, time_parameterize

    try:
        traj = time_parameterize(scene, W)
    except CertificationError as exc:
        print(f"  trajectory: none ({exc})")
        return 1
    rv, ra = traj.limit_ratios(1000.0)
    ok = "respected" if max(rv, ra) <= 1.0 + 1e-9 else "EXCEEDED"
    print(f"  trajectory: {traj.duration:.3f} s along {traj.length:.4f}; {traj.blends.summary()}; "
          f"every point certified ({traj.certificate.queries} clearance queries)")
    print(f"  limits at 1 kHz: max |velocity| / limit {rv:.4f}, max |acceleration| / limit {ra:.4f}: {ok}")
    traj.save(path, rate)
    print(f"  trajectory written to {path} ({rate:g} Hz samples)")
    return 0


COMMANDS = (Command("plan", "plan one query with a planner arm and verify the answer", configure_plan, cmd_plan),)
