"""Carried objects: where an ``[[attached]]`` geometry is, and handing it to another link.

A scene's ``[[attached]]`` geometry is rigid with its link, so it is part of the robot's
geometry: it moves with the link in the collision model and in every drawing. Handing it over
changes the collision model, so the receiving side is a scene of its own: :func:`reattach` gives
the ``[[attached]]`` entry that holds the object where it is at a configuration, rigid with
another link, and :func:`reattached_scene` the scene with that entry in place of the old one.
At that configuration both scenes put the object at the same world placement, so a motion
planned in the first scene that ends there joins a motion planned in the second that starts
there (docs/scenes.md, "Carried objects").
"""

from __future__ import annotations

import copy
import tomllib
from typing import Any

import numpy as np

from .model import Scene

__all__ = ["attached_names", "geometry_placement", "reattach", "reattached_scene", "scene_spec"]

#: Decimals of the ``xyz`` (m) and ``rpy`` (rad) of a re-attached entry (as written in a file).
DECIMALS = 9


def attached_names(scene: Scene) -> list[str]:
    """Names of the scene's attached (carried) geometries."""
    return [g.name for g in scene.geometries if g.kind == "attached"]


def _geometry_id(scene: Scene, name: str) -> int:
    names = [g.name for g in scene.geometries]
    if name not in names:
        raise ValueError(f"scene {scene.name!r} has no geometry {name!r}; it has {names}")
    return names.index(name)


def geometry_placement(scene: Scene, q: Any, name: str) -> np.ndarray:
    """World placement (4×4 homogeneous, m) of the collision geometry ``name`` at ``q``."""
    import pinocchio as pin

    q = np.asarray(q, dtype=float)
    data, gdata = scene.model.createData(), scene.geom_model.createData()
    pin.forwardKinematics(scene.model, data, q)
    pin.updateGeometryPlacements(scene.model, data, scene.geom_model, gdata)
    return np.array(gdata.oMg[_geometry_id(scene, name)].homogeneous)


def scene_spec(scene: Scene) -> dict[str, Any]:
    """The scene's TOML file as a table (a copy; ``ValueError`` for a scene without a file)."""
    if scene.source is None:
        raise ValueError(f"scene {scene.name!r} was not read from a file")
    return copy.deepcopy(tomllib.loads(scene.source.read_text()))


def reattach(scene: Scene, q: Any, name: str, link: str) -> dict[str, Any]:
    """The ``[[attached]]`` entry that holds ``name`` rigidly to ``link`` where it is at ``q``.

    Parameters
    ----------
    scene : Scene
        A scene read from a file that carries ``name`` (an ``[[attached]]`` entry).
    q : array_like
        The handover configuration (the scene's joint vector).
    name, link : str
        The carried geometry and the frame (a link of the robot) that takes it.

    Returns
    -------
    dict
        The entry of the file with ``link`` and the new ``xyz`` (m) and ``rpy`` (rad), rounded to
        :data:`DECIMALS` (the object moves by well under a micrometre).
    """
    import pinocchio as pin

    entries = [e for e in scene_spec(scene).get("attached", []) if e.get("name") == name]
    if not entries:
        raise ValueError(
            f"scene {scene.name!r} carries no {name!r}: attached are {attached_names(scene)}"
        )
    if not scene.model.existFrame(link):
        raise ValueError(f"scene {scene.name!r} has no link {link!r}")
    q = np.asarray(q, dtype=float)
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    oMf = data.oMf[scene.model.getFrameId(link)]
    local = oMf.inverse() * pin.SE3(geometry_placement(scene, q, name))
    entry = dict(entries[0])
    entry["link"] = link
    entry["xyz"] = [round(float(v), DECIMALS) + 0.0 for v in local.translation]
    entry["rpy"] = [round(float(v), DECIMALS) + 0.0 for v in pin.rpy.matrixToRpy(local.rotation)]
    return entry


def reattached_scene(
    scene: Scene, q: Any, name: str, link: str, *, scene_name: str | None = None
) -> Scene:
    """``scene`` with ``name`` held by ``link`` where it is at ``q`` (:func:`reattach`).

    ``scene_name`` names the new scene (default: the old name with ``@<link>``); its named
    configurations are the old scene's.
    """
    spec = scene_spec(scene)
    entry = reattach(scene, q, name, link)
    spec["attached"] = [entry if e.get("name") == name else e for e in spec.get("attached", [])]
    spec["name"] = scene_name or f"{spec.get('name', scene.name)}@{link}"
    spec.pop("default_library", None)
    if scene.parameters:  # the values this scene was loaded with become the file's defaults
        spec["parameters"] = dict(scene.parameters)
    return Scene(spec, source=scene.source)
