"""``gcscert figure`` and ``gcscert replay``: the method's figures, experiment plots, the 3-D replay.

    gcscert figure all --out docs/figures
    gcscert replay panda_shelf home:grasp_mid_centre --out replay.html
    gcscert replay panda_shelf --path path.json --out replay.html   # a path file (gcscert plan --out)
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .common import Command, UserError, parse_query

log = logging.getLogger("ompl_gcscert")

FIGURES = ("decomposition", "method", "failure")
PLOTS = ("dimension-law", "head-to-head")
#: Default queries (``A:B``, named configurations or ``x,y``) of the floor-plan figures.
METHOD_QUERY = "9.3,4.3:9.3,6.0"
FAILURE_QUERY = "start:goal"


def _library(scene: Any, path: str | None, *, required: bool = True):
    """The library at ``path``, else the scene's default one (``None`` if absent and not required)."""
    from ..regions.shipped import scene_library

    try:
        return scene_library(scene, path, required=required)
    except FileNotFoundError as exc:
        raise UserError(str(exc)) from None


def _describe(res: Any) -> str:
    size = (res.png.stat().st_size + 1023) // 1024
    costs = ", ".join(
        f"{k} {v:.3f}" for k, v in res.costs.items() if isinstance(v, float) and math.isfinite(v)
    )
    return f"{res.png} ({size} kB) + {res.svg.name}" + (f": {costs}" if costs else "")


# ----------------------------------------------------------------------------------------------
# gcscert figure


def configure_figure(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert figure``."""
    p.add_argument(
        "which",
        choices=[*FIGURES, "all", *PLOTS],
        help="figure to draw (all = the three floor-plan figures)",
    )
    p.add_argument("--out", default="docs/figures", help="output directory (default docs/figures)")
    p.add_argument("--scene", default="floorplan2d", help="planar scene (default floorplan2d)")
    p.add_argument(
        "--library",
        help="region library .npz (default: the scene's shipped library; without one, the built-in demo boxes)",
    )
    p.add_argument(
        "--query", help=f"A:B for method/failure (defaults {METHOD_QUERY} and {FAILURE_QUERY})"
    )
    p.add_argument(
        "--samples",
        type=int,
        default=20,
        metavar="N",
        help="samples per interface in the decomposition (default 20)",
    )
    p.add_argument(
        "--next-round",
        type=int,
        default=2,
        metavar="R",
        help="the later round of the method figure (default 2)",
    )
    p.add_argument(
        "--depth",
        type=float,
        default=None,
        metavar="M",
        help="residual wedge thickness in m (default: the thinnest that captures the optimum)",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the decomposition samples (default 0)"
    )
    p.add_argument("--data", help="JSON file of the benchmark (dimension-law, head-to-head)")


def cmd_figure(args: argparse.Namespace) -> int:
    """Draw the paper's figures on a planar scene, or a plot of the benchmark's data."""
    from ..viz import figures as F
    from ..viz import planar, plots

    out = Path(args.out)
    if args.which in PLOTS:
        if not args.data:
            raise UserError(f"figure {args.which} needs --data FILE.json (the benchmark's output)")
        try:
            data = json.loads(Path(args.data).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise UserError(f"{args.data}: {exc}") from None
        fn = plots.plot_dimension_law if args.which == "dimension-law" else plots.plot_head_to_head
        res = fn(data, out / args.which.replace("-", "_"))
        print(_describe(res))
        return 0

    from ..scene import load_scene

    scene = load_scene(args.scene)
    if scene.dim != 2:
        raise UserError(
            f"the figures need a planar scene; {scene.name!r} has dimension {scene.dim}"
        )
    library = _library(scene, args.library, required=False)
    if library is None:
        library = planar.demo_library(scene)
        print(
            f"no library at {scene.default_library}: using the built-in demo boxes ({library.num_regions} regions)"
        )
    which = FIGURES if args.which == "all" else (args.which,)
    for name in which:
        t0 = time.perf_counter()
        if name == "decomposition":
            res = F.figure_decomposition(
                scene, library, out / name, samples_per_interface=args.samples, seed=args.seed
            )
        elif name == "method":
            qs, qg = parse_query(scene, args.query or METHOD_QUERY)
            res = F.figure_method(scene, library, qs, qg, out / name, next_round=args.next_round)
        else:
            qs, qg = parse_query(scene, args.query or FAILURE_QUERY)
            grown = planar.residual_library(scene, library, qs, qg, depth=args.depth)
            res = F.figure_failure(scene, grown, qs, qg, out / name)
        print(f"{_describe(res)} [{time.perf_counter() - t0:.1f} s]")
    return 0


# ----------------------------------------------------------------------------------------------
# gcscert replay


def configure_replay(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert replay``."""
    p.add_argument("scene", help="scene name or TOML path (panda_shelf, bimanual_shelf, ...)")
    p.add_argument(
        "query",
        nargs="?",
        help="A:B, two named configurations of the scene (or comma-separated joint values); "
        "not with --path",
    )
    p.add_argument(
        "--path",
        type=Path,
        metavar="FILE",
        help="play this path file (gcscert plan --out) instead of planning; it must be of SCENE",
    )
    p.add_argument("--out", default="replay.html", help="HTML file to write (default replay.html)")
    p.add_argument("--library", help="region library .npz (default: the scene's shipped library)")
    p.add_argument("--frames", type=int, default=150, help="frames per path (default 150)")
    p.add_argument(
        "--time-limit",
        type=float,
        default=120.0,
        metavar="S",
        help="certified planner time limit in s (default 120)",
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="certified planner parameter (repeatable)",
    )
    p.add_argument(
        "--trajectory",
        action="store_true",
        help="play the certified answer as its certified timed trajectory, in real time",
    )


def reference_answer(
    library: Any, qs: np.ndarray, qg: np.ndarray, region_sequence: Sequence[int]
) -> tuple[np.ndarray | None, str]:
    """The reference's answer: GCS* (:func:`~ompl_gcscert.planners.gcs_star.gcs_star`), else the
    corridor optimum over ``region_sequence`` (the certified path's regions).

    Returns ``(waypoints or None, description)``.
    """
    from ..planners.gcs_star import gcs_star

    res = gcs_star(library, qs, qg)
    if res.solved:
        return np.asarray(res.waypoints, dtype=float), f"GCS* optimum, cost {res.cost:.3f}"
    log.warning(
        "GCS* found no path (%s); using the corridor optimum of the certified path", res.reason
    )
    if region_sequence:
        from ..geometry.convex import corridor_polish

        poly = corridor_polish([library.regions[r] for r in region_sequence], qs, qg)
        if poly.status == "optimal":
            return (
                poly.waypoints,
                f"corridor optimum of the certified path's regions, cost {poly.cost:.3f}",
            )
    return None, f"GCS*: {res.reason}"


def replay_path_file(args: argparse.Namespace, scene: Any) -> int:
    """``gcscert replay SCENE --path FILE``: play one path file (refused if of another scene)."""
    from ..planners.path_file import read_path
    from ..viz.replay import write_replay

    if args.query:
        raise UserError("give either a query or --path, not both")
    try:
        pf = read_path(args.path, scene)
    except OSError as exc:
        raise UserError(f"{args.path}: {exc.strerror or exc}") from None
    label = pf.planner or "path"
    info = pf.info
    note = f"{label} from {args.path.name}"
    if "certified" in info:
        note += ", certified by the judge" if info["certified"] else ", NOT certified by the judge"
    res = write_replay(
        scene, {label: pf.waypoints}, args.out, notes={label: note}, frames=args.frames,
        title=f"{scene.name}: {args.path.name}",
    )
    bad = res.colliding_frames.get(label, 0)
    print(f"{res.out} ({(res.bytes + 1023) // 1024} kB): {label}: {bad} of {res.frames} frames in collision")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    """Write an offline HTML replay of the reference and the certified answer to one query."""
    from ..planners.engine import CertifiedEngine
    from ..options import parse_assignments
    from ..planners.params import PlannerParams
    from ..viz.replay import write_replay
    from ..scene import load_scene

    scene = load_scene(args.scene)
    if args.path is not None:
        return replay_path_file(args, scene)
    if not args.query:
        raise UserError("give a query A:B (or --path FILE)")
    qs, qg = parse_query(scene, args.query)
    library = _library(scene, args.library)
    params = PlannerParams.from_strings(parse_assignments(args.param, "--param"))
    deadline = time.perf_counter() + args.time_limit
    rep = CertifiedEngine(library, scene, params).solve(
        qs, qg, ptc=lambda: time.perf_counter() > deadline
    )
    W_ref, ref_note = reference_answer(library, qs, qg, rep.region_sequence)
    paths, notes = {}, {}
    if W_ref is not None:
        paths["reference"] = W_ref
        notes["reference"] = ref_note + " (never collision-checked)"
    if rep.certified:
        paths["certified"] = rep.path
        notes["certified"] = (
            f"CertifiedGCS, cost {rep.cost:.3f}, certified in {rep.solve_time:.1f} s"
        )
        if args.trajectory:
            from ..trajectory.timing import time_parameterize

            paths["certified"] = traj = time_parameterize(scene, rep.path)
            notes["certified"] += f"; certified trajectory {traj.duration:.2f} s ({traj.blends.summary()})"
    else:
        print(f"the certified planner returned no path: {rep.status.value} ({rep.reason})")
    if not paths:
        raise UserError("neither planner found a path for this query")
    res = write_replay(
        scene, paths, args.out, notes=notes, frames=args.frames, title=f"{scene.name}: {args.query}"
    )
    parts = [
        f"{k}: {v} of {res.frames} frames in collision" for k, v in res.colliding_frames.items()
    ]
    print(f"{res.out} ({(res.bytes + 1023) // 1024} kB): " + "; ".join(parts))
    return 0


COMMANDS = (
    Command("figure", "draw the method's figures on floorplan2d, or plot experiment data", configure_figure, cmd_figure),
    Command("replay", "write an offline 3-D HTML replay of the reference and certified answers", configure_replay,
            cmd_replay),
)
