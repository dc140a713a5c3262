"""``gcscert build-library``: grow a region library for a scene and write it beside the scene.

Seed specs: see :mod:`ompl_gcscert.regions.seeds`.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from ..regions.seeds import seeds_from_specs
from .common import Command

__all__ = ["COMMANDS", "cmd_build_library", "configure_build_library"]


# ----------------------------------------------------------------------------------------------
# the command


def configure_build_library(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert build-library``."""
    p.add_argument("scene", help="scene name or TOML path (klink:k=5 sets a parameter)")
    p.add_argument(
        "--seeds",
        nargs="+",
        action="extend",
        metavar="SPEC",
        help="named | named:GLOB | random:N | grid:K | at:V1,V2,.. | line:A:B:K | FILE; several "
        "(default: named)",
    )
    p.add_argument(
        "--name", help="library name (default: the scene's default_library, else the scene's file name)"
    )
    p.add_argument(
        "--out",
        type=Path,
        help="output .npz (default: <scene folder>/<scene>/<name>.npz beside the scene's TOML; a .json header goes beside it)",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: all cores; 1: this process)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="grow on a dask.distributed cluster at ADDRESS (needs the [cluster] extra)",
    )
    p.add_argument("--seed", type=int, default=0, help="root random seed (default 0)")
    p.add_argument(
        "--params",
        nargs="+",
        action="extend",
        default=[],
        metavar="KEY=VALUE",
        help="generator settings, e.g. epsilon=0.005 max_iterations=2 (see docs/generator.md)",
    )
    p.add_argument(
        "--audit",
        type=int,
        default=2000,
        metavar="N",
        help="audit with N uniform interface samples afterwards (0: skip; default 2000)",
    )
    p.add_argument(
        "--reuse",
        type=Path,
        metavar="PATH",
        help="an earlier build of this command: regions with the same seed, position and settings "
        "are taken from it (appending seeds grows only the new ones)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _command_line(args: argparse.Namespace) -> str:
    parts = ["gcscert", "build-library", args.scene]
    parts += ["--seeds", *(args.seeds or ["named"])]
    if args.name:
        parts += ["--name", args.name]
    if args.out:
        parts += ["--out", str(args.out)]
    if args.seed:
        parts += ["--seed", str(args.seed)]
    if args.params:
        parts += ["--params", *args.params]
    return " ".join(shlex.quote(x) for x in parts)


def _named_connectivity(lib: Any, scene: Any) -> tuple[int, int, int, int]:
    """(named inside, named total, connected pairs, pairs) over the scene's named configurations."""
    named = scene.named_configurations
    comps = lib.components
    sets = []
    for q in named.values():
        r = lib.regions_containing(q)
        sets.append(set(comps[r].tolist()))
    inside = sum(bool(s) for s in sets)
    pairs = connected = 0
    for i in range(len(sets)):
        for j in range(i + 1, len(sets)):
            pairs += 1
            connected += bool(sets[i] & sets[j])
    return inside, len(sets), connected, pairs


def _executor(args: argparse.Namespace):
    if args.scheduler:
        from ..harness.cluster import connect

        client = connect(args.scheduler)
        return client.get_executor(), client
    if args.jobs is not None and args.jobs < 1:
        raise ValueError("--jobs must be >= 1")
    if args.jobs == 1:
        return "serial", None
    return None, None


def cmd_build_library(args: argparse.Namespace) -> int:
    """Grow a region library (IRIS-ZO style) for a scene and write it beside the scene's file."""
    from ..regions.generator import GeneratorParams, grow_library
    from ..scene import load_scene

    scene = load_scene(args.scene)
    params = GeneratorParams().with_strings(args.params)
    specs = args.seeds or ["named"]
    Q, names, skipped = seeds_from_specs(scene, specs, args.seed)
    if args.name is not None and (not args.name or "/" in args.name):
        raise ValueError(f"library name {args.name!r} must be a plain file name")
    out = Path(args.out) if args.out else (scene.library_dir / f"{args.name}.npz" if args.name else scene.default_library)
    name = args.name or out.stem
    if out.suffix != ".npz":
        out = out.with_suffix(".npz")
    for spec, n in skipped.items():
        print(f"seeds: {spec}: {n} candidate(s) in collision, left out")
    print(f"build-library {scene.name}: {len(Q)} seeds -> {out}", flush=True)
    reuse = None
    if args.reuse is not None:
        from ..regions.generator import RegionCheckpoint
        from ..regions.library import RegionLibrary

        if not Path(args.reuse).is_file():
            raise FileNotFoundError(f"--reuse: file not found: {args.reuse}")
        try:
            reuse = RegionCheckpoint.load(args.reuse)
        except ValueError:
            reuse = RegionLibrary.load(args.reuse, scene)
    checkpoint = out.with_name(out.stem + ".partial.npz")
    out.parent.mkdir(parents=True, exist_ok=True)
    executor, client = _executor(args)
    t0 = time.perf_counter()
    try:
        lib = grow_library(
            scene,
            dict(zip(_unique(names), Q)),
            params,
            executor=executor,
            seed=args.seed,
            progress=not args.quiet,
            jobs=args.jobs,
            meta={"library": name, "seed_specs": specs, "command": _command_line(args)},
            reuse=reuse,
            checkpoint=checkpoint,
        )
    except (RuntimeError, KeyboardInterrupt) as exc:
        if checkpoint.is_file():
            print(
                f"gcscert build-library: {type(exc).__name__}: {exc}\n"
                f"  the regions grown so far are saved in {checkpoint}; run the same command "
                f"with --reuse {checkpoint} to keep them",
                file=sys.stderr,
            )
            return 1
        raise
    finally:
        if client is not None:
            client.close()
    inside, n_named, conn, pairs = _named_connectivity(lib, scene)
    lib.meta["named_inside"] = inside
    lib.meta["named_connected_pairs"] = [conn, pairs]
    faces = sum(F.kind == "face" for F in lib.interfaces)
    n_comp = int(lib.components.max()) + 1
    print(
        f"{lib.num_regions} regions ({lib.meta['accepted']} accepted, {lib.meta['unfinished']} unfinished), "
        f"{len(lib.interfaces)} interfaces ({faces} faces), {n_comp} component(s); "
        f"grown in {lib.meta['grow_time']:.1f} s ({lib.meta['reused']} reused), graph {lib.meta['graph_time']:.1f} s"
    )
    if lib.meta.get("checks_per_second"):
        print(
            f"oracle: {lib.meta['checks']} checks, {lib.meta['checks_per_second']:.0f} checks/s per worker"
        )
    if n_named:
        print(
            f"named configurations: {inside} of {n_named} inside regions; {conn} of {pairs} pairs connected"
        )
    if args.audit > 0:
        from ..regions.audit import audit_library

        lib.save(out)  # the audit can take minutes: the library is on disk before it starts
        if checkpoint.is_file():
            checkpoint.unlink()
        ta = time.perf_counter()
        rep = audit_library(lib, scene, args.audit, volume_samples=args.audit, rng=args.seed)
        lib.meta["audit"] = {
            "interface_samples": rep.interface_samples,
            "interface_colliding": rep.interface_colliding,
            "interface_contamination": rep.interface_contamination,
            "volume_samples": rep.volume_samples,
            "volume_colliding": rep.volume_colliding,
            "volume_contamination": rep.volume_contamination,
            "seed": args.seed,
        }
        print(
            f"audit: interfaces {rep.interface_colliding}/{rep.interface_samples} in collision "
            f"({100 * rep.interface_contamination:.2f} %), volume {rep.volume_colliding}/{rep.volume_samples} "
            f"({100 * rep.volume_contamination:.2f} %) [{time.perf_counter() - ta:.1f} s]"
        )
    path = lib.save(out)
    if checkpoint.is_file():
        checkpoint.unlink()
    size = path.stat().st_size
    print(
        f"wrote {path} ({size / 1e6:.2f} MB) and {path.with_suffix('.json').name}; total {time.perf_counter() - t0:.1f} s"
    )
    return 0


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for n in names:
        k = seen.get(n, 0)
        seen[n] = k + 1
        out.append(n if k == 0 else f"{n}#{k}")
    return out


COMMANDS = (Command("build-library", "grow a region library for a scene (IRIS-ZO style)", configure_build_library,
                    cmd_build_library),)
