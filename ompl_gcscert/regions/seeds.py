"""Seeds of a region library, from specs (``gcscert build-library --seeds``, comma-separated):

``named``, ``named:GLOB``
    The scene's named configurations (all, or those whose name matches the glob). They must be
    collision-free.
``random:N``
    N collision-free configurations drawn uniformly in the joint bounds (from ``--seed``).
``grid:K``
    The centres of a K^d grid over the joint bounds, collision-free ones only (small d).
``at:V1,V2,...``
    One configuration given by its joint values (it must be collision-free).
``line:A:B:K``
    K evenly spaced configurations strictly between named configurations A and B (joint-space
    segment), collision-free ones only. A ``*`` in A is a glob whose match is substituted into B:
    ``line:grasp_*:pre_grasp_*:3`` puts 3 seeds on every grasp's retreat to its pre-grasp.
a file
    ``.npy`` / ``.txt`` / ``.csv`` rows of joint values, or ``.json`` (a list of rows or a
    ``{name: row}`` table); they must be collision-free.
"""

from __future__ import annotations

import fnmatch
import json
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["seeds_from_specs"]


def _named(scene: Any, glob: str | None) -> list[tuple[str, np.ndarray]]:
    named = scene.named_configurations
    if glob is None:
        return list(named.items())
    out = [(n, q) for n, q in named.items() if fnmatch.fnmatchcase(n, glob)]
    if not out:
        raise ValueError(
            f"no named configuration of {scene.name!r} matches {glob!r}; known: {', '.join(named) or 'none'}"
        )
    return out


def _count(text: str, what: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not an integer") from None
    if n < 1:
        raise ValueError(f"{what}: needs a positive count, got {n}")
    return n


def _random(scene: Any, n: int, rng: np.random.Generator) -> list[tuple[str, np.ndarray]]:
    """The first ``n`` free configurations (positive clearance) of uniform draws in the bounds.

    Batches of ``max(64, 2 * missing)`` draws: ``random:40`` is *not* a prefix of ``random:200``
    (kept so that the shipped libraries' commands reproduce them).
    """
    lo, hi = scene.bounds
    out: list[tuple[str, np.ndarray]] = []
    tries = 0
    while len(out) < n:
        Q = rng.uniform(lo, hi, (max(64, 2 * (n - len(out))), scene.dim))
        ok = scene.is_valid_batch(Q, check=False)
        tries += len(Q)
        for q in Q[ok]:
            if len(out) < n and scene.clearance(q, check=False) > 0.0:
                out.append((f"random_{len(out)}", q))
        if tries > 1000 * n + 100000 and len(out) < n:
            raise ValueError(
                f"random:{n}: found only {len(out)} collision-free configurations in {tries} draws"
            )
    return out


def _grid(scene: Any, k: int) -> list[tuple[str, np.ndarray]]:
    if k**scene.dim > 200_000:
        raise ValueError(f"grid:{k}: {k}^{scene.dim} points is too many (at most 200000)")
    lo, hi = scene.bounds
    axes = [lo[i] + (np.arange(k) + 0.5) * (hi[i] - lo[i]) / k for i in range(scene.dim)]
    Q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, scene.dim)
    ok = scene.is_valid_batch(Q, check=False)
    return [(f"grid_{i}", q) for i, q in zip(np.flatnonzero(ok), Q[ok])]


def _line(scene: Any, a_pat: str, b_pat: str, k: int) -> list[tuple[str, np.ndarray]]:
    named = scene.named_configurations
    pairs = []
    if "*" in a_pat:
        pre, _, post = a_pat.partition("*")
        for n in named:
            if fnmatch.fnmatchcase(n, a_pat):
                core = n[len(pre) : len(n) - len(post) if post else None]
                b = b_pat.replace("*", core)
                if b in named:
                    pairs.append((n, b))
        if not pairs:
            raise ValueError(f"line:{a_pat}:{b_pat}: no pair of named configurations matches")
    else:
        for n in (a_pat, b_pat):
            if n not in named:
                raise ValueError(
                    f"line: unknown named configuration {n!r}; known: {', '.join(named) or 'none'}"
                )
        pairs.append((a_pat, b_pat))
    out = []
    for a, b in pairs:
        for j in range(1, k + 1):
            t = j / (k + 1)
            out.append((f"{a}>{b}@{j}/{k + 1}", (1 - t) * named[a] + t * named[b]))
    return out


def _file(scene: Any, path: Path) -> list[tuple[str, np.ndarray]]:
    if not path.is_file():
        raise FileNotFoundError(f"seed file not found: {path}")
    if path.suffix == ".json":
        data = json.loads(path.read_text())
        items = (
            list(data.items())
            if isinstance(data, dict)
            else [(f"{path.stem}_{i}", q) for i, q in enumerate(data)]
        )
    elif path.suffix == ".npy":
        items = [(f"{path.stem}_{i}", q) for i, q in enumerate(np.atleast_2d(np.load(path)))]
    else:
        items = [
            (f"{path.stem}_{i}", q)
            for i, q in enumerate(
                np.atleast_2d(np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None))
            )
        ]
    out = []
    for name, q in items:
        try:
            out.append((str(name), scene.check_configuration(q, bounds=True)))
        except ValueError as exc:
            raise ValueError(f"{path}: seed {name}: {exc}") from None
    return out


def _split_specs(specs: list[str]) -> list[str]:
    """Comma-separated specs; the numbers of an ``at:`` spec stay with it."""
    out: list[str] = []
    for raw in specs:
        for piece in (p.strip() for p in raw.split(",")):
            if not piece:
                continue
            if out and out[-1].startswith("at:"):
                try:
                    float(piece)
                    out[-1] += "," + piece
                    continue
                except ValueError:
                    pass
            out.append(piece)
    return out


def seeds_from_specs(
    scene: Any, specs: list[str], seed: int = 0
) -> tuple[np.ndarray, list[str], dict[str, int]]:
    """Seeds from ``--seeds`` specs (see the module docstring), in order, duplicates dropped.

    Returns ``(Q, names, skipped)``: the seeds (n, dim), their names and, per generated spec, how
    many candidates collided and were left out. Named and file seeds must be collision-free.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7]))
    items: list[tuple[str, np.ndarray]] = []
    skipped: dict[str, int] = {}
    for spec in _split_specs(specs):
        kind, _, rest = spec.partition(":")
        if kind == "at":
            try:
                q = np.array([float(v) for v in rest.split(",")])
            except ValueError:
                raise ValueError(f"{spec!r}: expected at:V1,V2,... (joint values)") from None
            try:
                got, strict = [(spec, scene.check_configuration(q, bounds=True))], True
            except ValueError as exc:
                raise ValueError(f"{spec!r}: {exc}") from None
        elif kind == "named":
            got = _named(scene, rest or None)
            strict = True
        elif kind == "random":
            got, strict = _random(scene, _count(rest, spec), rng), True
        elif kind == "grid":
            got, strict = _grid(scene, _count(rest, spec)), False
        elif kind == "line":
            parts = rest.split(":")
            if len(parts) != 3:
                raise ValueError(f"{spec!r}: expected line:A:B:K")
            got, strict = _line(scene, parts[0], parts[1], _count(parts[2], spec)), False
        elif Path(spec).suffix in (".json", ".npy", ".txt", ".csv") or Path(spec).exists():
            got, strict = _file(scene, Path(spec)), True
        else:
            raise ValueError(
                f"unknown seed spec {spec!r}: use named, named:GLOB, random:N, grid:K, line:A:B:K or a file"
            )
        if got:
            Q = np.array([q for _, q in got])
            ok = scene.is_valid_batch(Q)
            # a positive clearance too: the boolean check can pass degenerate contacts
            ok[ok] = np.array([scene.clearance(q, check=False) > 0.0 for q in Q[ok]], dtype=bool)
            if strict and not ok.all():
                bad = [n for (n, _), v in zip(got, ok) if not v]
                raise ValueError(
                    f"seed(s) in collision: {', '.join(bad[:5])}" + (" ..." if len(bad) > 5 else "")
                )
            if not ok.all():
                skipped[spec] = int((~ok).sum())
            got = [g for g, v in zip(got, ok) if v]
        items.extend(got)
    seen: set[bytes] = set()
    names, rows = [], []
    for name, q in items:
        key = np.asarray(q, dtype=float).tobytes()
        if key in seen:
            continue
        seen.add(key)
        names.append(name)
        rows.append(np.asarray(q, dtype=float))
    if not rows:
        raise ValueError("the seed specs gave no collision-free seeds")
    return np.array(rows), names, skipped
