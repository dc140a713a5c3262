"""``gcscert audit``, ``import`` and ``export``: a region library's contamination, (A, b) files."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from .common import Command, UserError

__all__ = ["COMMANDS", "cmd_audit", "cmd_export", "cmd_import"]


def configure_audit(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert audit``."""
    p.add_argument("library", help="library file (.npz), SCENE/NAME, or SCENE (its default library)")
    p.add_argument("--scene", help="scene to check against (default: the one named in the header)")
    p.add_argument("--samples", type=int, default=2000, help="uniform interface samples (default 2000)")
    p.add_argument("--volume-samples", type=int, default=None, help="uniform region samples (default: --samples)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--json", type=Path, default=None, help="also write the full report as JSON here")
    p.add_argument("--worst", type=int, default=10, help="rows of the worst interfaces/regions to print")


def cmd_audit(args: argparse.Namespace) -> int:
    """Audit a region library: interface contamination and the volume statistic against the oracle."""
    from ..regions.audit import audit_library, write_report
    from ..regions.shipped import load_library

    if args.samples < 0:
        raise UserError("--samples must be >= 0")
    lib, scene = load_library(args.library, args.scene)
    t = time.perf_counter()
    rep = audit_library(lib, scene, args.samples, volume_samples=args.volume_samples, rng=args.seed)
    print(rep.table(args.worst))
    print(f"  ({time.perf_counter() - t:.1f} s)")
    if args.json:
        write_report(rep, args.json)
        print(f"  report written to {args.json}")
    return 0


def configure_import(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert import``."""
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


def configure_export(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert export``."""
    p.add_argument("library", help="library file (.npz), SCENE/NAME, or SCENE (its default library)")
    p.add_argument("out", type=Path, help="plain .npz to write with keys A_i, b_i")


def cmd_export(args: argparse.Namespace) -> int:
    """Write a library's regions as a plain .npz of (A, b) pairs (for Drake's HPolyhedron)."""
    from ..regions.library import RegionLibrary, write_ab_file
    from ..regions.shipped import library_file

    path, _ = library_file(args.library)
    lib = RegionLibrary.load(path)
    As, bs = lib.to_arrays()
    write_ab_file(args.out, As, bs)
    print(f"{len(As)} regions written to {args.out}")
    return 0


COMMANDS = (
    Command("audit", "measure how much of a library's interfaces and volume is in collision", configure_audit, cmd_audit),
    Command("import", "import (A, b) regions from a plain .npz as a library of a scene", configure_import, cmd_import),
    Command("export", "export a library's regions as plain (A, b) arrays", configure_export, cmd_export),
)
