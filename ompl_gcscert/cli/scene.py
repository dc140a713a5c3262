"""``gcscert scene``: a scene's summary and the cost of its collision oracle."""

from __future__ import annotations

import argparse
import time

import numpy as np

from .common import Command

__all__ = ["COMMANDS", "cmd_scene", "oracle_timing"]


def configure_scene(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert scene``."""
    p.add_argument("scene", nargs="?", default="panda_shelf", help="scene name or TOML path (default panda_shelf)")
    p.add_argument("--timing", type=int, default=200, metavar="N", help="time the oracle on N random configurations")


def oracle_timing(scene, n: int, seed: int = 0) -> dict[str, float]:
    """Mean µs per call of the boolean check, the clearance and the all-pairs clearance."""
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
        t = oracle_timing(scene, args.timing)
        print(
            f"  oracle: boolean {t['bool']:.1f} us, clearance {t['clearance']:.1f} us "
            f"(all pairs {t['all pairs']:.1f} us, x{t['all pairs'] / t['clearance']:.1f})"
        )
    return 0


COMMANDS = (Command("scene", "describe a scene and time its collision oracle", configure_scene, cmd_scene),)
