"""What every subcommand of ``gcscert`` shares: the command record, user errors, argument readers."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Command", "UserError", "parse_configuration", "parse_query"]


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
