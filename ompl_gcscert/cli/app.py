"""The ``gcscert`` command line.

Every path out of :func:`run` ends in ``os._exit`` (OMPL 1.7.0 planners with static vertex sets
segfault at interpreter exit otherwise). User mistakes print one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
import traceback
from collections.abc import Callable, Sequence

import numpy as np

log = logging.getLogger("ompl_gcscert")

COMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]] = {}


class UserError(Exception):
    """A mistake in the user's input: reported in one line, exit status 2."""


def command(name: str, help_text: str):
    """Register a subcommand: decorate ``fn(args) -> int``; ``fn.configure(parser)`` adds options."""

    def wrap(fn):
        COMMANDS[name] = (help_text, getattr(fn, "configure", lambda p: None), fn)
        return fn

    return wrap


# ----------------------------------------------------------------------------------------------
# scene


def _configure_scene(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", default="panda_shelf", help="scene name or TOML path (default panda_shelf)")
    p.add_argument("--timing", type=int, default=200, metavar="N", help="time the oracle on N random configurations")


def _oracle_timing(scene, n: int, seed: int = 0) -> dict[str, float]:
    lo, hi = scene.bounds
    Q = np.random.default_rng(seed).uniform(lo, hi, (n, scene.dim))
    out = {}
    for label, fn in (("bool", scene.is_valid), ("clearance", scene.clearance), ("all pairs", scene.clearance_exact)):
        t = time.perf_counter()
        for q in Q:
            fn(q, check=False)
        out[label] = (time.perf_counter() - t) / n * 1e6
    return out


def cmd_scene(args: argparse.Namespace) -> int:
    """Print a scene summary and the oracle's cost per query."""
    from ..scene import load_scene

    scene = load_scene(args.scene)
    print(scene.summary())
    if args.timing > 0:
        t = _oracle_timing(scene, args.timing)
        print(
            f"  oracle: boolean {t['bool']:.1f} us, clearance {t['clearance']:.1f} us "
            f"(all pairs {t['all pairs']:.1f} us, x{t['all pairs'] / t['clearance']:.1f})"
        )
    return 0


cmd_scene.configure = _configure_scene
command("scene", "describe a scene and time its collision oracle")(cmd_scene)


def _configure_demo(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", default="panda_shelf", help="scene (default: the shipped default, panda_shelf)")
    p.add_argument("--queries", type=int, default=6, help="grasp queries to run (default 6)")
    p.add_argument("--time", type=float, default=10.0, help="time limit per run in seconds (default 10)")
    p.add_argument("--out", default="results/demo", help="output folder (default results/demo)")


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job: a short head to head on the default scene's grasp queries, every answer judged."""
    from pathlib import Path

    from .commands import run_benchmark_command

    args.library = None
    args.limit = args.queries
    args.queries = "grasp"
    args.planners = "CertifiedGCS,GCSStar,RRTConnect,RRTConnect+cert"
    args.runs = 1
    args.jobs = None
    args.seed = 1
    args.param = None
    args.out = Path(args.out)
    return run_benchmark_command(args, title="demo")


cmd_demo.configure = _configure_demo
command("demo", "run the main job on the shipped default scene")(cmd_demo)


# ----------------------------------------------------------------------------------------------
# entry points


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    from .. import __version__

    p = argparse.ArgumentParser(
        prog="gcscert",
        description="Certified motion planning on graphs of convex sets (OMPL planners, region libraries, benchmarks).",
    )
    p.add_argument("--version", action="version", version=f"gcscert {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name, (help_text, configure, fn) in COMMANDS.items():
        sp = sub.add_parser(name, help=help_text, description=(fn.__doc__ or help_text).strip().splitlines()[0])
        configure(sp)
        sp.set_defaults(func=fn)
    return p


def _load_commands() -> None:
    """Import modules that register further subcommands."""
    import importlib

    for mod in ("ompl_gcscert.cli.commands",):
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen subcommand; returns the exit status."""
    _load_commands()
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (UserError, ValueError, FileNotFoundError) as exc:
        print(f"gcscert {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def run() -> None:
    """Console-script entry: run :func:`main` and leave through ``os._exit``."""
    from ..ompl import hard_exit

    try:
        rc = main()
    except SystemExit as exc:
        rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:  # noqa: BLE001 - a bug: show it, then still exit cleanly
        traceback.print_exc()
        rc = 1
    hard_exit(rc)


if __name__ == "__main__":
    run()
