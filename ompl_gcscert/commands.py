"""Subcommands of ``gcscert`` beyond ``scene`` and ``demo``: libraries, audit, interop."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from .cli import UserError, command


def _library_path(arg: str) -> tuple[Path, str | None]:
    """A library argument: a path, or ``SCENE/NAME`` / ``SCENE`` for a shipped library."""
    from .scene import scenes_dir

    p = Path(arg)
    if p.suffix == ".npz" or p.exists():
        return p, None
    scene, _, name = arg.partition("/")
    if not name:
        from .scene import load_scene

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
    from .library import RegionLibrary
    from .scene import load_scene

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
    from .audit import audit_library, write_report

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
    from .library import RegionLibrary, read_ab_file
    from .scene import load_scene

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
    from .library import RegionLibrary, write_ab_file

    path, _ = _library_path(args.library)
    lib = RegionLibrary.load(path)
    As, bs = lib.to_arrays()
    write_ab_file(args.out, As, bs)
    print(f"{len(As)} regions written to {args.out}")
    return 0


cmd_export.configure = _configure_export
command("export", "export a library's regions as plain (A, b) arrays")(cmd_export)


# ----------------------------------------------------------------------------------------------
# library generation (ompl_gcscert.build)

try:
    from .build import cmd_build_library, configure_build_library
except ImportError as _exc:  # the generator is optional at import time only while it is built
    if "ompl_gcscert.build" not in str(_exc) and "cmd_build_library" not in str(_exc):
        raise
else:
    cmd_build_library.configure = configure_build_library
    command("build-library", "grow a region library for a scene (IRIS-ZO style)")(cmd_build_library)
