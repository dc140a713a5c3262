"""The input checks every planner of the package makes: space, library and scene must agree.

Used by the OMPL planner base (:class:`~ompl_gcscert.planners.base.PlannerBase`, at ``setup``) and
by the OMPL-free :class:`~ompl_gcscert.planners.engine.CertifiedEngine` (at construction), so
both say the same thing in the same words.  This module imports no OMPL.
"""

from __future__ import annotations

from typing import Any

__all__ = ["check_planner_inputs"]


def check_planner_inputs(
    who: str, library: Any, scene: Any = None, space_dim: int | None = None
) -> None:
    """Raise ``ValueError`` (one line) when the state space, the library and the scene disagree.

    Parameters
    ----------
    who : str
        The planner's name, the first word of every message.
    library : RegionLibrary
        Its ``dim`` must match; its recorded geometry hash ``meta["scene_hash"]`` (written by
        ``RegionLibrary.save`` / ``from_arrays(scene=...)``, so present for file-loaded and for
        in-memory libraries) must equal ``scene.geometry_hash``, unless the library was chosen
        for this scene on purpose (``library.used_with(scene)`` records the scene's hash in
        ``meta["used_with"]``).  A library without a recorded hash passes.
    scene : Scene, optional
        The collision scene; without one only the dimensions of space and library are compared.
    space_dim : int, optional
        The OMPL state space's dimension; None when there is no space (the engine).
    """
    ldim = int(getattr(library, "dim", -1))
    if scene is not None and space_dim is not None and int(scene.dim) != space_dim:
        raise ValueError(
            f"{who}: the state space has dimension {space_dim}, the scene {scene.name!r} "
            f"has {scene.dim}"
        )
    want = space_dim if space_dim is not None else (None if scene is None else int(scene.dim))
    if want is not None and ldim != want:
        against = "the state space" if space_dim is not None else f"the scene {scene.name!r}"
        raise ValueError(f"{who}: the library has dimension {ldim}, {against} has {want}")
    if scene is None:
        return
    meta = getattr(library, "meta", None) or {}
    recorded = meta.get("scene_hash")
    chosen = (meta.get("used_with") or {}).get("scene_hash")
    if recorded is not None and scene.geometry_hash not in (recorded, chosen):
        raise ValueError(
            f"{who}: the library was built for scene {meta.get('scene')!r} (geometry hash "
            f"{str(recorded)[:12]}…), not for {scene.name!r} ({scene.geometry_hash[:12]}…); "
            "load the library that belongs to this scene (or, on purpose, library.used_with(scene))"
        )
