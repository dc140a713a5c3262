"""Where a scene's region libraries are: the one resolver of library arguments.

A library is named as a file path (``my/lib.npz``), as ``SCENE/NAME`` (the file ``NAME.npz`` in
the scene's library folder, :attr:`Scene.library_dir`) or as ``SCENE`` alone (the scene's
default library, :attr:`Scene.default_library`). Shipped scenes keep their libraries in
``scenes/<scene>/``; a user's ``my.toml`` keeps them in ``my/`` beside it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from ..scene import Scene, load_scene
from .library import RegionLibrary

__all__ = ["header_changes", "header_scene", "library_file", "load_library", "scene_library"]


def _looks_like_file(text: str) -> bool:
    return text.endswith(".npz") or Path(text).is_file()


def _available(scene: Scene) -> str:
    folder = scene.library_dir
    names = sorted(f.stem for f in folder.glob("*.npz")) if folder is not None and folder.is_dir() else []
    return f"; libraries of {scene.name}: {', '.join(names)}" if names else ""


def library_file(text: str | os.PathLike) -> tuple[Path, Scene | None]:
    """The file a library argument names, and the scene it was named through (if any).

    ``FileNotFoundError`` when a ``SCENE/NAME`` or ``SCENE`` argument names no existing file
    (unknown scenes raise as :func:`load_scene` does). A plain path is returned as it is.
    """
    text = str(text)
    if _looks_like_file(text):
        return Path(text), None
    scene_arg, _, name = text.partition("/")
    scene = load_scene(scene_arg)
    if name:
        if scene.library_dir is None:
            raise FileNotFoundError(f"scene {scene.name!r} has no library folder; give a library path")
        path = scene.library_dir / f"{name}.npz"
    else:
        path = scene.default_library
    if path is None or not path.is_file():
        what = f"library {name!r}" if name else f"default library {path}"
        raise FileNotFoundError(f"scene {scene.name!r}: {what} does not exist{_available(scene)}")
    return path, scene


def header_scene(path: str | os.PathLike) -> str | None:
    """How to load the scene a library file was built for, from its JSON header.

    The header's ``scene_source`` (the scene's TOML path, with overrides) when that file still
    exists; else a TOML beside the library's folder (``<dir>/<scene>.toml`` for
    ``<dir>/<scene>/<name>.npz``, the layout ``build-library`` writes); else the scene's name
    (shipped scenes). ``None`` without a readable header.
    """
    path = Path(path)
    try:
        header = json.loads(path.with_suffix(".json").read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if not isinstance(header, dict):
        return None
    source = str(header.get("scene_source") or "")
    if ".toml" in source and Path(source.rpartition(".toml")[0] + ".toml").is_file():
        return source
    beside = path.parent.parent / f"{path.parent.name}.toml"
    if beside.is_file():
        name = str(header.get("scene", ""))
        _, _, over = name.partition(":")
        return str(beside) + (f":{over}" if over else "")
    return header.get("scene") or None


def load_library(text: str | os.PathLike, scene: Scene | str | None = None) -> tuple[RegionLibrary, Scene]:
    """Load a library named by ``text`` together with its scene, checked against each other.

    The scene is ``scene`` (a :class:`Scene` or a name/path), else the one the argument was
    named through, else the one the library's header names; in the last two cases the changes
    the header records (``scene_changes``: a library refined for obstacles added at run time)
    are applied to it.
    """
    path, named_by = library_file(text)
    if isinstance(scene, str):
        scene = load_scene(scene)
    if scene is None:
        scene = named_by
        if scene is None:
            name = header_scene(path)
            if name is None:
                raise ValueError(f"{path}: no header naming its scene ({path.with_suffix('.json').name}); pass the scene")
            scene = load_scene(name)
        scene = scene.apply_changes(header_changes(path))
    return RegionLibrary.load(path, scene), scene


def header_changes(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The scene changes a library's JSON header records (``Scene.changes`` of the scene it was
    built or refined for; ``[]`` for a scene file's own world or without a header)."""
    try:
        header = json.loads(Path(path).with_suffix(".json").read_text())
    except (OSError, json.JSONDecodeError):
        return []
    changes = header.get("scene_changes") if isinstance(header, dict) else None
    return list(changes) if isinstance(changes, list) else []


def scene_library(scene: Scene, library: str | os.PathLike | None = None, *, required: bool = True) -> Any:
    """The library ``library`` names for ``scene``, checked against it.

    ``library`` is a file path, ``SCENE/NAME``, a plain ``NAME`` in the scene's library folder, or
    ``None`` for the scene's default library. Returns ``None`` when no library is named, the
    default one does not exist and it is not ``required``; otherwise a missing file is a
    ``FileNotFoundError`` that says which.
    """
    text = None if library is None else str(library)
    if text is None:
        p = scene.default_library
    elif _looks_like_file(text) or scene.library_dir is None:
        p = Path(text)
    elif "/" in text:
        p = library_file(text)[0]
    else:
        p = scene.library_dir / f"{text}.npz"
    if p is None or not p.is_file():
        if text or required:
            where = f"{p}" if text else f"the scene's default library {p}"
            raise FileNotFoundError(
                f"no region library for scene {scene.name!r}: {where} does not exist{_available(scene)}; "
                "pass --library PATH"
            )
        return None
    return RegionLibrary.load(p, scene)
