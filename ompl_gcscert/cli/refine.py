"""``gcscert refine-library``: a region library refined for obstacles added to its scene."""

from __future__ import annotations

import argparse
import shlex
import time
from pathlib import Path

from .common import Command, UserError, check_positive

__all__ = ["COMMANDS", "cmd_refine_library", "configure_refine_library"]


def configure_refine_library(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert refine-library``."""
    p.add_argument(
        "library", help="library file (.npz), SCENE/NAME, or SCENE (its default library)"
    )
    p.add_argument(
        "--obstacles",
        type=Path,
        metavar="FILE",
        help="TOML file of [[obstacle]] (and [[attached]]) tables, as in a scene file, added to the scene",
    )
    p.add_argument(
        "--remove",
        nargs="+",
        action="extend",
        default=[],
        metavar="NAME",
        help="obstacles of the scene to remove first",
    )
    p.add_argument(
        "--out", type=Path, help="output .npz (default: <library>_refined.npz beside the library)"
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="root random seed of the screen and the cuts (default 0)",
    )
    p.add_argument(
        "--params",
        nargs="+",
        action="extend",
        default=[],
        metavar="KEY=VALUE",
        help="generator settings (default: the ones the library's header records; see docs/generator.md)",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=None,
        metavar="N",
        help="screen samples per region (default: the generator's first test)",
    )
    p.add_argument(
        "--keep-fraction",
        type=float,
        default=0.5,
        metavar="F",
        help="regrow a cut region from its seed when it keeps less than F of its volume (default 0.5)",
    )
    p.add_argument("--no-regrow", action="store_true", help="never regrow or fill; keep every cut")
    p.add_argument(
        "--no-fill",
        action="store_true",
        help="add no region for what a cut that keeps too little loses",
    )
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.add_argument(
        "--audit",
        type=int,
        default=2000,
        metavar="N",
        help="uniform samples per changed region checked against the change (0: skip; default 2000)",
    )


def cmd_refine_library(args: argparse.Namespace) -> int:
    """Refine a region library for obstacles added to its scene: cut the invaded regions, keep the rest."""
    from ..regions.refine import audit_change, library_params, refine_library
    from ..regions.shipped import load_library
    from ..scene.spec import load_obstacles

    check_positive(args, "samples")
    check_positive(args, "jobs")
    if not (args.obstacles or args.remove):
        raise UserError("nothing to refine for: give --obstacles FILE and/or --remove NAME")
    if not 0.0 <= args.keep_fraction <= 1.0:
        raise UserError(f"--keep-fraction must lie in [0, 1], got {args.keep_fraction}")
    if args.audit < 0:
        raise UserError("--audit must be >= 0")
    lib, before = load_library(args.library)
    scene = before.without_obstacles(args.remove) if args.remove else before
    if args.obstacles:
        scene = scene.with_obstacles(load_obstacles(args.obstacles))
    if scene.named_in_collision:
        print(
            f"note: named configuration(s) in collision after the change: {', '.join(scene.named_in_collision)}"
        )
    params = library_params(lib).with_strings(args.params) if args.params else None
    src = Path(getattr(lib, "path", Path(str(args.library))))
    out = Path(args.out) if args.out else src.with_name(src.stem + "_refined.npz")
    if out.suffix != ".npz":
        out = out.with_suffix(".npz")
    print(
        f"refine-library {lib.meta.get('scene', scene.name)}: {lib.num_regions} regions -> {out}",
        flush=True,
    )
    t0 = time.perf_counter()
    ref = refine_library(
        lib,
        scene,
        params,
        built_for=before,
        samples=args.samples,
        keep_fraction=args.keep_fraction,
        regrow=not args.no_regrow,
        seed=args.seed,
        fill=not args.no_fill,
        jobs=args.jobs,
    )
    info = ref.meta["refined_for"]
    info["command"] = " ".join(shlex.quote(x) for x in ["gcscert", "refine-library", *_argv(args)])
    info["library"] = str(src)
    print(
        f"{info['invaded']} of {info['regions']} regions invaded ({info['screen_samples']} samples each): "
        f"{info['cut']} cut, {info['regrown']} regrown, {info['added']} added, {len(info['dropped'])} dropped, {info['uncut']} needed no plane; "
        f"{len(ref.interfaces)} interfaces (were {len(lib.interfaces)}); "
        f"screen {info['screen_time']:.1f} s, cuts {info['cut_time']:.1f} s, graph {info['graph_time']:.1f} s"
    )
    split = int(ref.components.max()) - int(lib.components.max())
    if split > 0:
        print(
            f"the cuts split the region graph into {split} more component(s): CertifiedGCS plans a query "
            "the refined graph refuses on the library before refinement, which the file keeps"
        )
    changed = [i for i, m in enumerate(ref.region_meta) if m.get("refined")]
    if args.audit and changed:
        ta = time.perf_counter()
        hit, n = audit_change(ref, scene, before, changed, samples=args.audit, seed=args.seed)
        info["audit"] = {"regions": len(changed), "samples": n, "colliding": hit}
        print(
            f"audit: {hit}/{n} uniform samples of the changed regions collide with the change [{time.perf_counter() - ta:.1f} s]"
        )
    path = ref.save(out)
    print(
        f"wrote {path} and {path.with_suffix('.json').name}; total {time.perf_counter() - t0:.1f} s"
    )
    return 0


def _argv(args: argparse.Namespace) -> list[str]:
    parts = [str(args.library)]
    if args.obstacles:
        parts += ["--obstacles", str(args.obstacles)]
    if args.remove:
        parts += ["--remove", *args.remove]
    if args.out:
        parts += ["--out", str(args.out)]
    if args.seed:
        parts += ["--seed", str(args.seed)]
    if args.params:
        parts += ["--params", *args.params]
    if args.samples:
        parts += ["--samples", str(args.samples)]
    if args.keep_fraction != 0.5:
        parts += ["--keep-fraction", repr(args.keep_fraction)]
    parts += ["--no-regrow"] * args.no_regrow + ["--no-fill"] * args.no_fill
    return parts


COMMANDS = (
    Command(
        "refine-library",
        "refine a region library for obstacles added to its scene (cut the invaded regions)",
        configure_refine_library,
        cmd_refine_library,
    ),
)
