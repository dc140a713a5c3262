"""Scene files: finding them, their parameters and overrides, and the checked reading of values.

A scene is a small TOML file (see docs/scenes.md). ``parse_scene_name("klink:k=7")`` splits the
overrides off a name, :func:`find_scene_file` finds shipped scenes under :func:`scenes_dir`,
:func:`substitute` fills in ``$name`` parameters, and :func:`vector` / :func:`scene_error` read
values and word mistakes the same way for every key.
"""

from __future__ import annotations

import json
import os
import re
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

SCENES_ENV = "GCSCERT_SCENES"

__all__ = [
    "SCENES_ENV",
    "find_scene_file",
    "parse_scene_name",
    "resolve_path",
    "robot_data_share",
    "scene_error",
    "scenes_dir",
    "substitute",
    "vector",
]


def scenes_dir() -> Path:
    """Directory of the shipped scenes (``$GCSCERT_SCENES`` overrides it)."""
    env = os.environ.get(SCENES_ENV)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "scenes"


def robot_data_share() -> Path:
    """The ``share`` folder holding example-robot-data (package root for ``package://`` URIs)."""
    for entry in sys.path:
        cand = Path(entry) / "cmeel.prefix" / "share"
        if (cand / "example-robot-data").is_dir():
            return cand
    raise FileNotFoundError("example-robot-data is not installed (pip install example-robot-data)")


def scene_error(source: str, msg: str) -> ValueError:
    """A ``ValueError`` naming the scene file (or ``<scene>``) and the problem."""
    return ValueError(f"{source}: {msg}")


def vector(source: str, value: Any, n: int, what: str) -> np.ndarray:
    """``value`` as ``n`` finite floats, or a :func:`scene_error` naming ``what``."""
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise scene_error(source, f"{what} must be a list of {n} numbers") from None
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise scene_error(source, f"{what} must be {n} finite numbers, got {value!r}")
    return arr


def resolve_path(uri: str, base: Path) -> Path:
    """A file of a scene: ``erd:<path>`` inside example-robot-data, else relative to ``base``."""
    if uri.startswith("erd:"):
        return robot_data_share() / "example-robot-data" / "robots" / uri[4:]
    p = Path(uri)
    return p if p.is_absolute() else (base / p)


def find_scene_file(name_or_path: str | os.PathLike) -> Path:
    """The TOML file of a shipped scene name or a path; ``FileNotFoundError`` listing the shipped ones."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise FileNotFoundError(f"scene file not found: {p}")
        return p
    cand = scenes_dir() / f"{p.name}.toml"
    if cand.is_file():
        return cand
    known = sorted(f.stem for f in scenes_dir().glob("*.toml"))
    raise FileNotFoundError(f"unknown scene {str(name_or_path)!r}; shipped scenes: {', '.join(known)}")


def parse_scene_name(name: str) -> tuple[str, dict[str, Any]]:
    """``"klink:k=7"`` → ``("klink", {"k": 7})``."""
    if ":" not in name or os.path.exists(name):
        return name, {}
    base, _, rest = name.partition(":")
    out: dict[str, Any] = {}
    for item in filter(None, rest.split(",")):
        key, eq, val = item.partition("=")
        if not eq:
            raise ValueError(f"scene override {item!r} must be key=value")
        try:
            out[key.strip()] = json.loads(val)
        except json.JSONDecodeError:
            out[key.strip()] = val
    return base, out


def substitute(value: Any, params: Mapping[str, Any]) -> Any:
    """Replace parameters, recursively: a whole ``"$name"`` string by the parameter's value, and
    ``${name}`` inside a longer string by its text (``"k${k}"`` → ``"k7"``)."""
    if isinstance(value, str) and value.startswith("$") and not value.startswith("${"):
        key = value[1:]
        if key not in params:
            raise KeyError(key)
        return params[key]
    if isinstance(value, str) and "${" in value:
        def text(m: re.Match) -> str:
            if m.group(1) not in params:
                raise KeyError(m.group(1))
            return str(params[m.group(1)])

        return re.sub(r"\$\{(\w+)\}", text, value)
    if isinstance(value, list):
        return [substitute(v, params) for v in value]
    if isinstance(value, dict):
        return {k: substitute(v, params) for k, v in value.items()}
    return value
