"""One typed ``name=value`` parser for every settings dataclass of the package.

The command line's ``--param name=value`` (planners), ``--params key=value`` (the region
generator), scene overrides (``klink:k=7``) and OMPL's string parameters (``setParam``) all read
text into typed fields here, so they accept the same spellings:

* booleans: ``1 true yes on`` / ``0 false no off`` (any case);
* integers: decimal (``int("7")``);
* floats: anything ``float`` reads (``2e-3``, ``inf``); ``none`` for an optional field;
* strings: as given (stripped).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Any

TRUE = ("1", "true", "yes", "on")
FALSE = ("0", "false", "no", "off")

__all__ = ["FALSE", "TRUE", "field_kinds", "parse_assignments", "parse_bool", "parse_value", "settings_from_strings"]


def parse_bool(text: str) -> bool:
    """``True`` for 1/true/yes/on, ``False`` for 0/false/no/off; ``ValueError`` otherwise."""
    t = str(text).strip().lower()
    if t in TRUE:
        return True
    if t in FALSE:
        return False
    raise ValueError(f"{text!r} is not a boolean (use one of {', '.join(TRUE + FALSE)})")


def _kind(annotation: Any) -> tuple[type, bool]:
    """(base type, optional) of a field annotation: ``float | None`` → ``(float, True)``."""
    if isinstance(annotation, str):  # ``from __future__ import annotations``: text
        text = annotation.replace(" ", "")
        optional = "None" in text.split("|") or text.startswith("Optional[")
        base = text.replace("|None", "").replace("None|", "").removeprefix("Optional[").rstrip("]")
        return {"bool": bool, "int": int, "float": float, "str": str}.get(base, str), optional
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return (args[0] if len(args) == 1 else str), True
    return (annotation if annotation in (bool, int, float, str) else str), False


def field_kinds(cls: type) -> dict[str, tuple[type, bool]]:
    """Field name → (base type, optional) of a settings dataclass."""
    return {f.name: _kind(f.type) for f in dataclasses.fields(cls)}


def parse_value(text: str, kind: type, optional: bool = False) -> Any:
    """``text`` as a value of ``kind`` (bool, int, float or str); ``none`` → ``None`` if optional."""
    t = str(text).strip()
    if optional and t.lower() in ("none", "auto"):
        return None
    if kind is bool:
        return parse_bool(t)
    if kind is int:
        try:
            return int(t)
        except ValueError:
            raise ValueError(f"{text!r} is not an integer") from None
    if kind is float:
        try:
            return float(t)
        except ValueError:
            raise ValueError(f"{text!r} is not a number") from None
    return t


def parse_assignments(items: Iterable[str] | None, what: str = "parameter") -> dict[str, str]:
    """``["a=1", "b = x"]`` → ``{"a": "1", "b": "x"}``; ``ValueError`` for an item without ``=``."""
    out: dict[str, str] = {}
    for item in items or ():
        key, eq, value = str(item).partition("=")
        if not eq or not key.strip():
            raise ValueError(f"{what} {item!r} must be name=value")
        out[key.strip()] = value.strip()
    return out


def settings_from_strings(cls: type, items: Mapping[str, str], what: str = "parameter") -> dict[str, Any]:
    """Typed keyword arguments for dataclass ``cls`` from ``name -> text`` pairs.

    Dashes in names count as underscores. Unknown names and unreadable values raise
    ``ValueError`` naming the field and the known names.
    """
    kinds = field_kinds(cls)
    out: dict[str, Any] = {}
    for raw_key, text in items.items():
        key = raw_key.strip().replace("-", "_")
        if key not in kinds:
            raise ValueError(f"unknown {what} {raw_key!r}; known: {', '.join(sorted(kinds))}")
        kind, optional = kinds[key]
        try:
            value = parse_value(text, kind, optional)
            if isinstance(value, float) and math.isnan(value):
                raise ValueError("nan")
        except ValueError:
            name = kind.__name__ + (" or none" if optional else "")
            raise ValueError(f"{what} {key}: cannot read {text!r} as {name}") from None
        out[key] = value
    return out
