"""``gcscert build-library``: grow a region library for a scene and write it under ``scenes/``.

Seeds are given as specs (``--seeds``, repeatable, comma-separated):

``named``, ``named:GLOB``
    The scene's named configurations (all, or those whose name matches the glob). They must be
    collision-free.
``random:N``
    N collision-free configurations drawn uniformly in the joint bounds (from ``--seed``).
``grid:K``
    The centres of a K^d grid over the joint bounds, collision-free ones only (small d).
``at:V1,V2,...``
    One configuration given by its joint values (it must be collision-free).
``line:A:B:K``
    K evenly spaced configurations strictly between named configurations A and B (joint-space
    segment), collision-free ones only. A ``*`` in A is a glob whose match is substituted into B:
    ``line:grasp_*:pre_grasp_*:3`` puts 3 seeds on every grasp's retreat to its pre-grasp.
a file
    ``.npy`` / ``.txt`` / ``.csv`` rows of joint values, or ``.json`` (a list of rows or a
    ``{name: row}`` table); they must be collision-free.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["cmd_build_library", "configure_build_library", "main", "seeds_from_specs"]


# ----------------------------------------------------------------------------------------------
# seeds


def _named(scene: Any, glob: str | None) -> list[tuple[str, np.ndarray]]:
    named = scene.named_configurations
    if glob is None:
        return list(named.items())
    out = [(n, q) for n, q in named.items() if fnmatch.fnmatchcase(n, glob)]
    if not out:
        raise ValueError(
            f"no named configuration of {scene.name!r} matches {glob!r}; known: {', '.join(named) or 'none'}"
        )
    return out


def _count(text: str, what: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not an integer") from None
    if n < 1:
        raise ValueError(f"{what}: needs a positive count, got {n}")
    return n


def _random(scene: Any, n: int, rng: np.random.Generator) -> list[tuple[str, np.ndarray]]:
    """The first ``n`` free configurations (positive clearance) of uniform draws in the bounds.

    Batches of ``max(64, 2 * missing)`` draws: ``random:40`` is *not* a prefix of ``random:200``
    (kept so that the shipped libraries' commands reproduce them).
    """
    lo, hi = scene.bounds
    out: list[tuple[str, np.ndarray]] = []
    tries = 0
    while len(out) < n:
        Q = rng.uniform(lo, hi, (max(64, 2 * (n - len(out))), scene.dim))
        ok = scene.is_valid_batch(Q, check=False)
        tries += len(Q)
        for q in Q[ok]:
            if len(out) < n and scene.clearance(q, check=False) > 0.0:
                out.append((f"random_{len(out)}", q))
        if tries > 1000 * n + 100000 and len(out) < n:
            raise ValueError(
                f"random:{n}: found only {len(out)} collision-free configurations in {tries} draws"
            )
    return out


def _grid(scene: Any, k: int) -> list[tuple[str, np.ndarray]]:
    if k**scene.dim > 200_000:
        raise ValueError(f"grid:{k}: {k}^{scene.dim} points is too many (at most 200000)")
    lo, hi = scene.bounds
    axes = [lo[i] + (np.arange(k) + 0.5) * (hi[i] - lo[i]) / k for i in range(scene.dim)]
    Q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, scene.dim)
    ok = scene.is_valid_batch(Q, check=False)
    return [(f"grid_{i}", q) for i, q in zip(np.flatnonzero(ok), Q[ok])]


def _line(scene: Any, a_pat: str, b_pat: str, k: int) -> list[tuple[str, np.ndarray]]:
    named = scene.named_configurations
    pairs = []
    if "*" in a_pat:
        pre, _, post = a_pat.partition("*")
        for n in named:
            if fnmatch.fnmatchcase(n, a_pat):
                core = n[len(pre) : len(n) - len(post) if post else None]
                b = b_pat.replace("*", core)
                if b in named:
                    pairs.append((n, b))
        if not pairs:
            raise ValueError(f"line:{a_pat}:{b_pat}: no pair of named configurations matches")
    else:
        for n in (a_pat, b_pat):
            if n not in named:
                raise ValueError(
                    f"line: unknown named configuration {n!r}; known: {', '.join(named) or 'none'}"
                )
        pairs.append((a_pat, b_pat))
    out = []
    for a, b in pairs:
        for j in range(1, k + 1):
            t = j / (k + 1)
            out.append((f"{a}>{b}@{j}/{k + 1}", (1 - t) * named[a] + t * named[b]))
    return out


def _file(scene: Any, path: Path) -> list[tuple[str, np.ndarray]]:
    if not path.is_file():
        raise FileNotFoundError(f"seed file not found: {path}")
    if path.suffix == ".json":
        data = json.loads(path.read_text())
        items = (
            list(data.items())
            if isinstance(data, dict)
            else [(f"{path.stem}_{i}", q) for i, q in enumerate(data)]
        )
    elif path.suffix == ".npy":
        items = [(f"{path.stem}_{i}", q) for i, q in enumerate(np.atleast_2d(np.load(path)))]
    else:
        items = [
            (f"{path.stem}_{i}", q)
            for i, q in enumerate(
                np.atleast_2d(np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None))
            )
        ]
    out = []
    for name, q in items:
        try:
            out.append((str(name), scene.check_configuration(q, bounds=True)))
        except ValueError as exc:
            raise ValueError(f"{path}: seed {name}: {exc}") from None
    return out


def _split_specs(specs: list[str]) -> list[str]:
    """Comma-separated specs; the numbers of an ``at:`` spec stay with it."""
    out: list[str] = []
    for raw in specs:
        for piece in (p.strip() for p in raw.split(",")):
            if not piece:
                continue
            if out and out[-1].startswith("at:"):
                try:
                    float(piece)
                    out[-1] += "," + piece
                    continue
                except ValueError:
                    pass
            out.append(piece)
    return out


def seeds_from_specs(
    scene: Any, specs: list[str], seed: int = 0
) -> tuple[np.ndarray, list[str], dict[str, int]]:
    """Seeds from ``--seeds`` specs (see the module docstring), in order, duplicates dropped.

    Returns ``(Q, names, skipped)``: the seeds (n, dim), their names and, per generated spec, how
    many candidates collided and were left out. Named and file seeds must be collision-free.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7]))
    items: list[tuple[str, np.ndarray]] = []
    skipped: dict[str, int] = {}
    for spec in _split_specs(specs):
        kind, _, rest = spec.partition(":")
        if kind == "at":
            try:
                q = np.array([float(v) for v in rest.split(",")])
            except ValueError:
                raise ValueError(f"{spec!r}: expected at:V1,V2,... (joint values)") from None
            try:
                got, strict = [(spec, scene.check_configuration(q, bounds=True))], True
            except ValueError as exc:
                raise ValueError(f"{spec!r}: {exc}") from None
        elif kind == "named":
            got = _named(scene, rest or None)
            strict = True
        elif kind == "random":
            got, strict = _random(scene, _count(rest, spec), rng), True
        elif kind == "grid":
            got, strict = _grid(scene, _count(rest, spec)), False
        elif kind == "line":
            parts = rest.split(":")
            if len(parts) != 3:
                raise ValueError(f"{spec!r}: expected line:A:B:K")
            got, strict = _line(scene, parts[0], parts[1], _count(parts[2], spec)), False
        elif Path(spec).suffix in (".json", ".npy", ".txt", ".csv") or Path(spec).exists():
            got, strict = _file(scene, Path(spec)), True
        else:
            raise ValueError(
                f"unknown seed spec {spec!r}: use named, named:GLOB, random:N, grid:K, line:A:B:K or a file"
            )
        if got:
            Q = np.array([q for _, q in got])
            ok = scene.is_valid_batch(Q)
            # a positive clearance too: the boolean check can pass degenerate contacts
            ok[ok] = np.array([scene.clearance(q, check=False) > 0.0 for q in Q[ok]], dtype=bool)
            if strict and not ok.all():
                bad = [n for (n, _), v in zip(got, ok) if not v]
                raise ValueError(
                    f"seed(s) in collision: {', '.join(bad[:5])}" + (" ..." if len(bad) > 5 else "")
                )
            if not ok.all():
                skipped[spec] = int((~ok).sum())
            got = [g for g, v in zip(got, ok) if v]
        items.extend(got)
    seen: set[bytes] = set()
    names, rows = [], []
    for name, q in items:
        key = np.asarray(q, dtype=float).tobytes()
        if key in seen:
            continue
        seen.add(key)
        names.append(name)
        rows.append(np.asarray(q, dtype=float))
    if not rows:
        raise ValueError("the seed specs gave no collision-free seeds")
    return np.array(rows), names, skipped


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
        "--name", help="library name (default: the scene's default_library, else the scene name)"
    )
    p.add_argument(
        "--out",
        type=Path,
        help="output .npz (default: scenes/<scene>/<name>.npz; a .json header goes beside it)",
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
        help="generator settings, e.g. epsilon=0.005 max_iterations=2 (see docs/iris.md)",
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


def _default_name(scene: Any) -> str:
    import tomllib

    if scene.source is not None:
        try:
            spec = tomllib.loads(Path(scene.source).read_text())
            if spec.get("default_library"):
                return str(spec["default_library"])
        except (OSError, tomllib.TOMLDecodeError):
            pass
    return Path(scene.source).stem if scene.source is not None else scene.name.split(":")[0]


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
        try:
            from dask.distributed import Client
        except ImportError:
            raise ValueError(
                "--scheduler needs dask.distributed: pip install 'ompl_gcscert[cluster]' (or 'dask[distributed]')"
            ) from None
        try:
            client = Client(args.scheduler, timeout=30)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValueError(
                f"cannot reach the dask scheduler at {args.scheduler}: {exc}"
            ) from None
        return client.get_executor(), client
    if args.jobs is not None and args.jobs < 1:
        raise ValueError("--jobs must be >= 1")
    if args.jobs == 1:
        return "serial", None
    return None, None


def cmd_build_library(args: argparse.Namespace) -> int:
    """Grow a region library (IRIS-ZO style) for a scene and write it under scenes/."""
    from .iris import GeneratorParams, grow_library
    from .scene import load_scene, scenes_dir

    scene = load_scene(args.scene)
    params = GeneratorParams().with_strings(args.params)
    specs = args.seeds or ["named"]
    Q, names, skipped = seeds_from_specs(scene, specs, args.seed)
    name = args.name or _default_name(scene)
    if not name or "/" in name:
        raise ValueError(f"library name {name!r} must be a plain file name")
    base = Path(scene.source).stem if scene.source is not None else scene.name.split(":")[0]
    out = args.out or (scenes_dir() / base / f"{name}.npz")
    out = Path(out)
    if out.suffix != ".npz":
        out = out.with_suffix(".npz")
    for spec, n in skipped.items():
        print(f"seeds: {spec}: {n} candidate(s) in collision, left out")
    print(f"build-library {scene.name}: {len(Q)} seeds -> {out}", flush=True)
    reuse = None
    if args.reuse is not None:
        from .iris import RegionCheckpoint
        from .library import RegionLibrary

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
        from .audit import audit_library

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


cmd_build_library.configure = configure_build_library  # type: ignore[attr-defined]


def main(argv: list[str] | None = None) -> int:
    """``python -m ompl_gcscert.build SCENE ...`` (the same as ``gcscert build-library``)."""
    import logging

    p = argparse.ArgumentParser(prog="gcscert build-library", description=cmd_build_library.__doc__)
    p.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    configure_build_library(p)
    args = p.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s"
    )
    try:
        return cmd_build_library(args)
    except (ValueError, FileNotFoundError) as exc:
        print(f"gcscert build-library: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
