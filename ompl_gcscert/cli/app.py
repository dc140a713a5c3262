"""The ``gcscert`` command: the registry of subcommands, the parser, the one error and exit path.

Every path out of :func:`run` ends in ``os._exit`` (OMPL 1.7.0 planners with static vertex sets
segfault at interpreter exit otherwise). User mistakes print one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
import traceback
from collections.abc import Sequence

from . import benchmark, build_library, experiment, library, plan, refine, scene, visual
from .common import Command, UserError

__all__ = ["COMMANDS", "build_parser", "main", "run"]

#: Every subcommand, in the order ``gcscert --help`` lists them.
COMMANDS: dict[str, Command] = {
    c.name: c
    for c in (
        *benchmark.COMMANDS[:1],  # demo first: the main job
        *scene.COMMANDS,
        *build_library.COMMANDS,
        *refine.COMMANDS,
        *library.COMMANDS,
        *plan.COMMANDS,
        *benchmark.COMMANDS[1:],
        *experiment.COMMANDS,
        *visual.COMMANDS,
    )
}


class Parser(argparse.ArgumentParser):
    """argparse, except that a word starting with a minus and a digit (``-0.5,1.2``: joint values)
    is an argument, never an option (no option of ours starts with a digit)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # argparse's own test accepts only single numbers (-1, -.5); ours takes comma lists too
        self._negative_number_matcher = NEGATIVE_VALUES


#: ``-0.5``, ``-1e-3``, ``-0.3,1.2,-2`` (comma-separated joint values that start with a minus).
NEGATIVE_VALUES = re.compile(r"^-\.?\d[\d.eE+\-]*(,[-+]?\.?\d[\d.eE+\-]*)*$")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`COMMANDS`."""
    from .. import __version__

    p = Parser(
        prog="gcscert",
        description="Certified motion planning on graphs of convex sets (OMPL planners, region libraries, benchmarks).",
    )
    p.add_argument("--version", action="version", version=f"gcscert {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for c in COMMANDS.values():
        sp = sub.add_parser(c.name, help=c.help, description=c.description)
        c.configure(sp)
        sp.set_defaults(func=c.run)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen subcommand; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.INFO if args.verbose else logging.WARNING
    logging.basicConfig(level=level, format="%(message)s")
    # our logger goes through OMPL's output handler once OMPL is imported (ompl_gcscert.ompl);
    # its own level keeps the command's verbosity there too
    logging.getLogger("ompl_gcscert").setLevel(level)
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
