"""The data of a benchmark: named queries, the judged record of every run, and their JSON form."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Query", "RunRecord", "grasp_queries", "json_default", "record_from_json", "write_experiment"]


@dataclass(frozen=True)
class Query:
    """A named start/goal pair (rad / m)."""

    name: str
    start: tuple[float, ...]
    goal: tuple[float, ...]


@dataclass
class RunRecord:
    """The judged facts of one run (lengths rad / m, depths mm, times s)."""

    query: str
    arm: str
    run: int
    solved: bool = False
    time: float = math.nan
    length: float = math.inf
    certified: bool = False  # the delivered path passes verify_path
    raw_certified: bool = False
    colliding_probes: int = 0
    max_penetration_mm: float = 0.0
    colliding_fraction: float = 0.0
    longest_colliding_share: float = 0.0
    time_to_first_certified: float = math.inf
    claimed_cost: float = math.inf
    refused: bool = False
    crashed: bool = False
    error: str = ""
    anytime: list[tuple[float, float]] = field(default_factory=list)


def record_from_json(d: dict[str, Any]) -> RunRecord:
    """A :class:`RunRecord` from its JSON form (a job's result file or ``runs.json``)."""
    d["anytime"] = [tuple(x) for x in d.get("anytime", [])]
    return RunRecord(**d)


def grasp_queries(scene: Any, library: Any = None, *, prefix: str = "grasp", limit: int | None = None) -> list[Query]:
    """All pairs of named configurations starting with ``prefix`` (that the library connects)."""
    named = {k: v for k, v in scene.named_configurations.items() if k.startswith(prefix)}
    names = sorted(named)
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            if library is not None and not library.connects(named[a], named[b]):
                continue
            out.append(Query(f"{a}-{b}", tuple(map(float, named[a])), tuple(map(float, named[b]))))
    return out[:limit] if limit else out


def json_default(o: Any) -> Any:
    """``json.dumps(..., default=json_default)``: NumPy scalars and arrays as plain numbers and lists."""
    import numpy as np

    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


def write_experiment(out: Path, stem: str, data: dict[str, Any], markdown: str) -> dict[str, str]:
    """Write ``out/<stem>.json`` and ``out/<stem>.md``; their paths."""
    out.mkdir(parents=True, exist_ok=True)
    j, m = out / f"{stem}.json", out / f"{stem}.md"
    j.write_text(json.dumps(data, indent=1, default=json_default) + "\n")
    m.write_text(markdown.rstrip() + "\n")
    return {"json": str(j), "markdown": str(m)}
