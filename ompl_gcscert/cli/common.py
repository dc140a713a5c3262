"""What every subcommand of ``gcscert`` shares: the command record, user errors, argument readers."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "EXIT_NO_PATH",
    "EXIT_OK",
    "EXIT_UNCERTIFIED",
    "EXIT_USER",
    "Command",
    "UserError",
    "check_positive",
    "parse_configuration",
    "parse_query",
]

#: Exit statuses of ``gcscert`` (docs/cli.md): done, and every delivered path certified by the judge
EXIT_OK = 0
#: the planner found no path (a refusal or a time-out), or the command failed (a bug: traceback)
EXIT_NO_PATH = 1
#: a mistake in the input (one line on stderr; nothing written)
EXIT_USER = 2
#: a path was delivered but the judge (``verify_path``) finds it colliding or uncertified
EXIT_UNCERTIFIED = 3


class UserError(Exception):
    """A mistake in the user's input: reported in one line, exit status 2."""


@dataclass(frozen=True)
class Command:
    """One subcommand: its name, a one-line help, ``configure(parser)`` and ``run(args) -> int``."""

    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]

    @property
    def description(self) -> str:
        """The first line of ``run``'s docstring (the subcommand's ``--help`` description)."""
        return (self.run.__doc__ or self.help).strip().splitlines()[0]


def check_positive(args: argparse.Namespace, *names: str, allow_zero: bool = False) -> None:
    """``UserError`` when one of the named options is given and not > 0 (``>= 0`` with ``allow_zero``)."""
    for name in names:
        value = getattr(args, name, None)
        if value is not None and not (value >= 0 if allow_zero else value > 0):
            flag = "--" + name.replace("_", "-")
            raise UserError(f"{flag} must be {'>= 0' if allow_zero else '> 0'}, got {value}")


def parse_configuration(scene: Any, text: str) -> np.ndarray:
    """A named configuration of ``scene``, or comma-separated joint values (rad / m), checked."""
    text = text.strip()
    if text in scene.named_configurations:
        if text in scene.named_in_collision:
            raise UserError(f"named configuration {text!r} of {scene.name!r} is in collision")
        return scene.named(text)
    try:
        q = np.array([float(v) for v in text.split(",")])
    except ValueError:
        known = ", ".join(sorted(scene.named_configurations)) or "none"
        raise UserError(
            f"{text!r} is neither a named configuration of {scene.name!r} ({known}) "
            "nor comma-separated numbers"
        ) from None
    try:
        return scene.check_configuration(q)
    except ValueError as exc:
        raise UserError(f"configuration {text!r}: {exc}") from None


def parse_query(scene: Any, text: str) -> tuple[np.ndarray, np.ndarray]:
    """``"A:B"`` → two configurations, each named or comma-separated numbers."""
    parts = text.split(":")
    if len(parts) != 2 or not all(p.strip() for p in parts):
        raise UserError(f"query {text!r} must be A:B (two named configurations, or comma-separated coordinates)")
    return parse_configuration(scene, parts[0]), parse_configuration(scene, parts[1])
