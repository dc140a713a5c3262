"""Path files: a planned path with the identity of its scene, to and from ``og.PathGeometric``.

A path file is JSON::

    {
      "format": "ompl_gcscert path 1",
      "scene": {"name": "panda_shelf", "geometry_hash": "9f2c...", "reference": "/.../panda_shelf.toml"},
      "planner": "CertifiedGCS",
      "dimension": 7,
      "waypoints": [[...], ...],        # exact (JSON floats round-trip)
      "matrix": "0.1 0.2 ...\\n...",    # OMPL's PathGeometric.printAsMatrix() text
      "info": {...}                     # anything else (the judge's verdict, costs, ...)
    }

``waypoints`` are what :func:`read_path` uses: ``printAsMatrix`` prints six significant digits,
and a certified path rounded that far is no longer the certified path. ``matrix`` is there for
OMPL's tools (and for files written by them: a file with only ``matrix`` is read from it). The
scene is identified by its ``geometry_hash`` (everything that decides collisions): a path is
only meaningful in the scene it was planned in, so :func:`read_path` refuses a file of another
scene. ``reference`` is what :func:`~ompl_gcscert.scene.load_scene` takes to load it again.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["FORMAT", "PathFile", "path_geometric", "read_path", "write_path"]

#: The ``format`` field of the files this module writes.
FORMAT = "ompl_gcscert path 1"


@dataclass(frozen=True, eq=False)
class PathFile:
    """The content of a path file.

    Attributes
    ----------
    scene_name, geometry_hash : str
        The scene the path was planned in (its name and :attr:`Scene.geometry_hash`).
    reference : str or None
        :attr:`Scene.reference` (what ``load_scene`` takes), None for a scene built in memory.
    waypoints : np.ndarray
        (n, dim) configurations (rad / m).
    planner : str
        The planner (arm) that made it, if known.
    info : dict
        Anything else the writer recorded (the verdict, costs, ...).
    """

    scene_name: str
    geometry_hash: str
    reference: str | None
    waypoints: np.ndarray
    planner: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def dim(self) -> int:
        """The configuration dimension."""
        return int(self.waypoints.shape[1])

    def check_scene(self, scene: Any, source: str = "path file") -> None:
        """Raise ``ValueError`` unless ``scene`` is the scene of this path (same geometry hash)."""
        if scene.geometry_hash != self.geometry_hash:
            raise ValueError(
                f"{source} holds a path of scene {self.scene_name!r} (geometry hash "
                f"{self.geometry_hash[:12]}), not of {scene.name!r} ({scene.geometry_hash[:12]}): "
                "a path says nothing about another scene's obstacles"
            )
        if scene.dim != self.dim:  # same hash, other dimension: a damaged file
            raise ValueError(
                f"{source}: {self.dim}-D waypoints for the {scene.dim}-D scene {scene.name!r}"
            )


def _as_waypoints(path: Any, dim: int) -> np.ndarray:
    """(n, dim) waypoints of an ``og.PathGeometric`` or of an array."""
    if hasattr(path, "getStateCount"):
        from .ompl_io import waypoints

        return waypoints(path, dim)
    W = np.asarray(path, dtype=float)
    if W.ndim != 2 or W.shape[1] != dim:
        raise ValueError(f"waypoints must be (n, {dim}), got shape {W.shape}")
    return W


def matrix_text(W: np.ndarray) -> str:
    """``W`` as OMPL's ``PathGeometric::printAsMatrix`` prints it: a line per state, each value
    followed by a blank, six significant digits (``std::ostream``'s default), an empty last line."""
    return (
        "".join(" ".join(f"{v:g}" for v in row) + " \n" for row in np.asarray(W, dtype=float))
        + "\n"
    )


def _from_matrix(text: str) -> np.ndarray:
    rows = [line.split() for line in text.splitlines() if line.strip()]
    if not rows or len({len(r) for r in rows}) != 1:
        raise ValueError("matrix text must have the same number of values on every line")
    return np.array([[float(v) for v in r] for r in rows])


def write_path(
    file: str | os.PathLike,
    scene: Any,
    path: Any,
    *,
    planner: str = "",
    info: dict[str, Any] | None = None,
) -> Path:
    """Write ``path`` (an ``og.PathGeometric`` or (n, dim) waypoints) of ``scene`` as a path file.

    ``info`` must be JSON-serialisable (non-finite floats are written as strings). Returns the
    file's path.
    """
    W = _as_waypoints(path, scene.dim)
    if len(W) < 1 or not np.all(np.isfinite(W)):
        raise ValueError("a path file needs at least one finite waypoint")
    doc = {
        "format": FORMAT,
        "scene": {
            "name": scene.name,
            "geometry_hash": scene.geometry_hash,
            "reference": scene.reference,
        },
        "planner": planner,
        "dimension": int(scene.dim),
        "waypoints": W.tolist(),
        "matrix": matrix_text(W),
        "info": _json_safe(info or {}),
    }
    out = Path(file)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    return out


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return repr(x)
    return x


def read_path(file: str | os.PathLike, scene: Any = None) -> PathFile:
    """Read a path file; with ``scene``, refuse (``ValueError``) a path of another scene.

    Raises ``ValueError`` naming the file for a file that is not a path file.
    """
    src = Path(file)
    try:
        doc = json.loads(src.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{src}: not a path file ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("scene"), dict):
        raise ValueError(f"{src}: not a path file (no 'scene' record)")  # noqa: TRY004
    ident = doc["scene"]
    if not ident.get("geometry_hash"):
        raise ValueError(f"{src}: the path file does not name its scene's geometry hash")
    try:
        if "waypoints" in doc:
            W = np.asarray(doc["waypoints"], dtype=float)
        elif "matrix" in doc:
            W = _from_matrix(str(doc["matrix"]))
        else:
            raise ValueError("it has neither 'waypoints' nor 'matrix'")
        if W.ndim != 2 or len(W) < 1 or not np.all(np.isfinite(W)):
            raise ValueError(
                f"waypoints must be a non-empty (n, dim) array of numbers, got {W.shape}"
            )
        dim = int(doc.get("dimension", W.shape[1]))
        if dim != W.shape[1]:
            raise ValueError(f"'dimension' is {dim} but the waypoints have {W.shape[1]} values")
        if "waypoints" in doc and "matrix" in doc:
            M = _from_matrix(str(doc["matrix"]))
            if M.shape != W.shape or not np.allclose(M, W, rtol=1e-5, atol=1e-6):
                raise ValueError("its 'matrix' text and its 'waypoints' are different paths")
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{src}: {exc}") from None
    out = PathFile(
        scene_name=str(ident.get("name", "")),
        geometry_hash=str(ident["geometry_hash"]),
        reference=ident.get("reference"),
        waypoints=W,
        planner=str(doc.get("planner", "")),
        info=dict(doc.get("info") or {}),
    )
    if scene is not None:
        out.check_scene(scene, str(src))
    return out


def path_geometric(si: Any, path: PathFile | np.ndarray) -> Any:
    """An ``og.PathGeometric`` on ``si`` through a path file's (or an array's) waypoints.

    Raises ``ValueError`` when the space's dimension is not the path's.
    """
    from .ompl_io import path_from_waypoints

    W = path.waypoints if isinstance(path, PathFile) else np.asarray(path, dtype=float)
    dim = int(si.getStateDimension())
    if W.ndim != 2 or W.shape[1] != dim:
        raise ValueError(f"a {dim}-D state space cannot hold waypoints of shape {W.shape}")
    return path_from_waypoints(si, W)
