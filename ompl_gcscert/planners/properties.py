"""Benchmark-log properties: the one serialiser of planner parameters and result facts.

OMPL's ``ot.Benchmark`` copies ``data.properties`` of ``getPlannerData`` into its log as per-run
columns named ``"words TYPE"`` (``TYPE`` one of ``BOOLEAN``, ``INTEGER``, ``REAL``, ``STRING``)
with string values.  Every planner of the package writes its parameters with
:func:`param_properties` and its numbers with :func:`format_real`; :func:`param_text` is the
text of one parameter value as OMPL's ``ParamSet`` shows it (``getParams``, the log's "common
properties", Planner Arena's ``plannerConfigs.settings``).  This module imports no OMPL.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

__all__ = ["format_real", "library_properties", "param_properties", "param_text"]


def format_real(x: float) -> str:
    """A ``REAL`` property value: ``repr`` of the float; ``inf``, ``-inf``, ``nan`` spelled out."""
    x = float(x)
    if math.isfinite(x):
        return repr(x)
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


def param_text(value: Any) -> str:
    """A parameter value as text that :mod:`ompl_gcscert.options` reads back: booleans ``0`` /
    ``1`` (as OMPL's ``SpecificParam<bool>``), floats by :func:`format_real`, ``None`` (a setting
    left to the planner: ``L``, a seed drawn per run) ``auto``, anything else its ``str``."""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return format_real(value)
    if value is None:
        return "auto"
    return str(value)


def param_properties(params: Any) -> dict[str, str]:
    """``"param <name> <TYPE>" -> str`` for a parameter dataclass (benchmark log columns).

    Booleans are ``BOOLEAN`` ``"0"`` / ``"1"``, integers ``INTEGER``, floats ``REAL``; ``None`` (a
    setting left to the planner, e.g. ``L``) is the ``STRING`` ``"auto"``; anything else is its
    ``str`` as a ``STRING``.
    """
    out = {}
    for k, v in asdict(params).items():
        if isinstance(v, bool):
            out[f"param {k} BOOLEAN"] = str(int(v))
        elif isinstance(v, int):
            out[f"param {k} INTEGER"] = str(v)
        elif isinstance(v, float):
            out[f"param {k} REAL"] = format_real(v)
        elif v is None:
            out[f"param {k} STRING"] = "auto"
        else:
            out[f"param {k} STRING"] = str(v)
    return out


def library_properties(library: Any, scene: Any) -> dict[str, str]:
    """What a run used: whether the library was built for another world than the run's scene.

    ``library stale BOOLEAN`` (its recorded geometry hash is not the scene's: it is used with a
    changed scene on purpose, ``RegionLibrary.used_with``), ``library built for STRING`` (scene
    name and the first 12 digits of the hash it was built or refined for) and ``library refined
    BOOLEAN`` (``refine_library`` made it).  Empty without a library or a scene.
    """
    meta = getattr(library, "meta", None)
    if meta is None or scene is None:
        return {}
    recorded = meta.get("scene_hash")
    stale = recorded is not None and recorded != scene.geometry_hash
    return {
        "library stale BOOLEAN": str(int(stale)),
        "library built for STRING": f"{meta.get('scene', '?')} {str(recorded or '?')[:12]}",
        "library refined BOOLEAN": str(int(bool(meta.get("refined_for")))),
    }
