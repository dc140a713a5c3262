"""Scene files: finding them, their parameters and overrides, and the checked reading of values.

A scene is a small TOML file (see docs/scenes.md). ``parse_scene_name("klink:k=7")`` splits the
overrides off a name, :func:`find_scene_file` finds shipped scenes under :func:`scenes_dir`,
:func:`substitute` fills in ``$name`` parameters, and :func:`vector` / :func:`scene_error` read
values and word mistakes the same way for every key.
"""

from __future__ import annotations

import difflib
import os
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..options import parse_value

SCENES_ENV = "GCSCERT_SCENES"

__all__ = [
    "SCENES_ENV",
    "SHAPES",
    "KeyLines",
    "check_keys",
    "check_obstacle_tables",
    "find_scene_file",
    "load_obstacles",
    "parse_scene_name",
    "resolve_path",
    "robot_data_share",
    "scene_error",
    "scenes_dir",
    "substitute",
    "typed_parameter",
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
    """``"klink:k=7"`` → ``("klink", {"k": "7"})``: the overrides as text (typed by
    :func:`typed_parameter` against the scene's own defaults)."""
    if ":" not in name or os.path.exists(name):
        return name, {}
    base, _, rest = name.partition(":")
    out: dict[str, Any] = {}
    for item in filter(None, rest.split(",")):
        key, eq, val = item.partition("=")
        if not eq or not key.strip():
            raise ValueError(f"scene override {item!r} of {name!r} must be key=value")
        out[key.strip()] = val.strip()
    return base, out


def typed_parameter(source: str, key: str, value: Any, default: Any) -> Any:
    """A scene parameter override as the type of the scene's default (text is parsed).

    ``ValueError`` naming the file, the parameter and the expected type otherwise.
    """
    kind = type(default) if isinstance(default, (bool, int, float, str)) else str
    if isinstance(value, str) and kind is not str:
        try:
            return parse_value(value, kind)
        except ValueError:
            pass
    elif isinstance(value, kind) and not (kind is int and isinstance(value, bool)):
        return value
    elif kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    want = {bool: "a boolean", int: "an integer", float: "a number", str: "text"}[kind]
    raise ValueError(f"{source}: scene parameter {key}={value!r} must be {want} (default {default!r})")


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


# ----------------------------------------------------------------------------------------------
# the schema: every table and key a scene file may hold


#: Keys of the top level (value kinds are checked where they are read, with the same messages).
TOP_KEYS = frozenset({
    "name", "description", "units", "default_library", "reach_pad", "parameters", "parameter_ranges",
    "robot", "bounds", "obstacle", "attached", "named_configurations", "acceleration_limits",
    "generated_obstacles",
})
#: Keys of ``[generated_obstacles]`` (the generator checks its own ``params``; scene/worlds.py).
GENERATED_KEYS = frozenset({"generator", "params"})
#: Keys of one ``[[robot]]``.
ROBOT_KEYS = frozenset({"urdf", "srdf", "prefix", "base_xyz", "base_rpy", "locked", "params", "package_dirs"})
#: Keys every ``[[obstacle]]`` / ``[[attached]]`` may hold whatever its shape.
PLACED_KEYS = frozenset({"name", "shape", "xyz", "rpy"})
#: Shape → (required keys, optional keys).
SHAPE_KEYS: dict[str, tuple[frozenset, frozenset]] = {
    "box": (frozenset({"size"}), frozenset()),
    "sphere": (frozenset({"radius"}), frozenset()),
    "cylinder": (frozenset({"radius", "length"}), frozenset()),
    "capsule": (frozenset({"radius", "length"}), frozenset()),
    "mesh": (frozenset({"path"}), frozenset({"scale"})),
}
SHAPES = tuple(SHAPE_KEYS)
#: Tables whose keys are the user's own names (joints, parameters, configurations).
_FREE_TABLES = ("parameters", "parameter_ranges", "bounds", "named_configurations", "acceleration_limits")


class KeyLines:
    """Line numbers of the keys of a TOML text: ``line(table, index, key)`` (1-based, or None).

    ``table`` is ``""`` for the top level, ``"robot"`` for ``[[robot]]`` (``index`` counts its
    entries from 0), ``"named_configurations"`` for ``[named_configurations]``. Only what the
    schema needs to point at is read: header lines and ``key =`` lines.
    """

    _HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\"' ]+?)\s*\]\]?\s*(#.*)?$")
    _KEY = re.compile(r"^\s*([A-Za-z0-9_\-]+|\"[^\"]*\"|'[^']*')\s*=")

    def __init__(self, text: str) -> None:
        self._lines: dict[tuple[str, int, str], int] = {}
        self._headers: dict[tuple[str, int], int] = {}
        table, index, counts = "", 0, {}
        for n, line in enumerate(text.splitlines(), start=1):
            m = self._HEADER.match(line)
            if m:
                table = m.group(2).strip().strip("\"'")
                index = counts.get(table, -1) + 1 if m.group(1) == "[[" else 0
                counts[table] = index
                self._headers.setdefault((table, index), n)
                continue
            m = self._KEY.match(line)
            if m:
                self._lines.setdefault((table, index, m.group(1).strip("\"'")), n)

    def line(self, table: str, index: int, key: str | None = None) -> int | None:
        """The line of ``key`` in entry ``index`` of ``table`` (the header's line when ``key`` is None)."""
        if key is None:
            return self._headers.get((table, index))
        found = self._lines.get((table, index, key))
        if found is None and table == "":  # a top-level table is a header line: [key] / [[key]]
            found = self._headers.get((key, 0))
        return found


def _suggest(key: str, valid: frozenset | set) -> str:
    close = difflib.get_close_matches(key, sorted(valid), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else f"; valid keys: {', '.join(sorted(valid))}"


def check_keys(spec: Mapping[str, Any], source: str, text: str | None = None) -> None:
    """Raise a one-line ``ValueError`` (file, line, key, closest valid key) for any key or table
    the schema does not know, a shape key that the shape does not take, or a missing shape key."""
    lines = KeyLines(text) if text is not None else None

    def where(table: str, index: int, key: str | None) -> str:
        n = lines.line(table, index, key) if lines is not None else None
        return f"{source}:{n}" if n else source

    for key in spec:
        if key not in TOP_KEYS:
            raise ValueError(f"{where('', 0, key)}: unknown table or key {key!r}{_suggest(key, TOP_KEYS)}")
    for table in _FREE_TABLES:
        if table in spec and not isinstance(spec[table], Mapping):
            raise ValueError(f"{where('', 0, table)}: {table!r} must be a table")
    generated = spec.get("generated_obstacles")
    if generated is not None:
        if not isinstance(generated, Mapping):
            raise ValueError(f"{where('', 0, 'generated_obstacles')}: 'generated_obstacles' must be a table")
        for key in generated:
            if key not in GENERATED_KEYS:
                raise ValueError(
                    f"{where('generated_obstacles', 0, key)}: unknown key {key!r} in [generated_obstacles]"
                    f"{_suggest(key, GENERATED_KEYS)}"
                )
        if "generator" not in generated:
            raise ValueError(f"{where('generated_obstacles', 0, None)}: [generated_obstacles]: missing 'generator'")
    robots = spec.get("robot", [])
    for n, robot in enumerate([robots] if isinstance(robots, Mapping) else robots):
        if not isinstance(robot, Mapping):
            raise ValueError(f"{source}: [[robot]] entries must be tables")
        for key in robot:
            if key not in ROBOT_KEYS:
                raise ValueError(
                    f"{where('robot', n, key)}: unknown key {key!r} in [[robot]] {n + 1}{_suggest(key, ROBOT_KEYS)}"
                )
    for table in ("obstacle", "attached"):
        entries = spec.get(table, [])
        if isinstance(entries, Mapping):
            raise ValueError(f"{where('', 0, table)}: write [[{table}]] (an array of tables), not [{table}]")
        for n, entry in enumerate(entries):
            if not isinstance(entry, Mapping):
                raise ValueError(f"{source}: [[{table}]] entries must be tables")
            label = f"[[{table}]] {n + 1}" + (f" ({entry['name']!r})" if "name" in entry else "")
            shape = entry.get("shape")
            if shape not in SHAPE_KEYS:
                raise ValueError(
                    f"{where(table, n, 'shape' if 'shape' in entry else None)}: {label}: shape must be one of "
                    f"{', '.join(SHAPES)}, got {shape!r}"
                )
            required, optional = SHAPE_KEYS[shape]
            allowed = PLACED_KEYS | required | optional | ({"link"} if table == "attached" else set())
            for key in entry:
                if key not in allowed:
                    other = [s for s, (req, opt) in SHAPE_KEYS.items() if key in req | opt]
                    hint = f"; a {shape} takes {', '.join(sorted(required | optional))}" if other else _suggest(key, allowed)
                    raise ValueError(f"{where(table, n, key)}: unknown key {key!r} in {label}{hint}")
            missing = sorted(required - set(entry))
            if table == "attached" and "link" not in entry:
                missing.append("link")
            if missing:
                raise ValueError(f"{where(table, n, None)}: {label}: missing {', '.join(map(repr, missing))}")


def check_obstacle_tables(entries: Sequence[Any], source: str) -> None:
    """Check obstacle tables given in code by the scene file's schema (:func:`check_keys`).

    A table with ``link`` is checked as an ``[[attached]]`` entry, any other as an
    ``[[obstacle]]``; the message names ``source`` and the table's name.
    """
    for n, entry in enumerate(entries, start=1):
        if not isinstance(entry, Mapping):
            raise ValueError(f"{source}: obstacle {n} must be a table (a dict), not {type(entry).__name__}")
    check_keys(
        {
            "obstacle": [e for e in entries if "link" not in e],
            "attached": [e for e in entries if "link" in e],
        },
        source,
    )


#: Top-level tables of an obstacles file (``gcscert refine-library --obstacles FILE``).
OBSTACLE_FILE_KEYS = frozenset({"obstacle", "attached"})


def load_obstacles(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The ``[[obstacle]]`` and ``[[attached]]`` tables of a TOML file, checked by the scene schema.

    Returns them as one list (obstacles first; attached objects keep their ``link``), ready for
    :meth:`Scene.with_obstacles`. ``FileNotFoundError`` / ``ValueError`` naming the file, the line
    and the key otherwise.
    """
    import tomllib

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"obstacles file not found: {path}")
    text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: malformed TOML: {exc}") from None
    lines = KeyLines(text)
    for key in data:
        if key not in OBSTACLE_FILE_KEYS:
            n = lines.line("", 0, key)
            at = f"{path}:{n}" if n else str(path)
            raise ValueError(
                f"{at}: unknown table or key {key!r}; an obstacles file holds [[obstacle]] and [[attached]] tables"
            )
    check_keys(data, str(path), text)
    entries = [*data.get("obstacle", []), *data.get("attached", [])]
    if not entries:
        raise ValueError(f"{path}: no [[obstacle]] or [[attached]] tables")
    return [dict(e) for e in entries]
