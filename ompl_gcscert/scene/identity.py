"""A scene as another machine finds it: its reference (path or shipped name) and geometry hash.

A job sent to a cluster worker names its scene the way the client loaded it (a TOML path with
any overrides, or a shipped name) and carries the scene's geometry hash. The worker loads the
scene by that path when it exists there, else by the shipped name of the same file stem (with the
same overrides), and refuses to go on when the geometry differs: two machines with different
scene files would otherwise judge different problems under one name.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .spec import parse_scene_name

__all__ = ["SceneIdentity", "SceneMismatch"]


class SceneMismatch(ValueError):
    """The scene this machine loads is not the one the client loaded (other files or none)."""


@dataclass(frozen=True)
class SceneIdentity:
    """What a worker needs to load the client's scene and check that it is the same.

    Attributes
    ----------
    reference : str
        What :func:`load_scene` took on the client: a shipped name (``"klink:k=7"``) or a TOML
        path, possibly with overrides (``"/home/me/scenes/klink.toml:k=7"``).
    geometry_hash : str
        :attr:`Scene.geometry_hash` on the client (empty: not checked).
    """

    reference: str
    geometry_hash: str = ""

    @classmethod
    def of(cls, scene: Any, reference: str | None = None) -> SceneIdentity:
        """The identity of a loaded scene (``reference``: how it was named; default its own)."""
        ref = reference if reference is not None else scene.reference
        if ref is None:
            raise ValueError(
                f"scene {scene.name!r} was built in memory: other machines cannot load it"
            )
        return cls(str(ref), scene.geometry_hash)

    def candidates(self) -> list[str]:
        """What this machine tries, in order: the reference itself when its file exists (or it
        is a shipped name), else the shipped scene of the same file stem."""
        base, over = parse_scene_name(self.reference)
        if not base.endswith(".toml") or os.path.exists(base):
            return [self.reference]
        tail = ",".join(f"{k}={v}" for k, v in over.items())
        return [Path(base).stem + (f":{tail}" if tail else "")]

    def load(self) -> Any:
        """Load the scene here; :class:`SceneMismatch` if it is missing or its geometry differs."""
        from .model import load_scene

        name = self.candidates()[0]
        try:
            scene = load_scene(name)
        except FileNotFoundError as exc:
            raise SceneMismatch(
                f"scene {self.reference!r} not found here ({exc}); every worker needs the scene "
                "files, at the same path or as a shipped scene"
            ) from None
        if self.geometry_hash and scene.geometry_hash != self.geometry_hash:
            raise SceneMismatch(
                f"scene {name!r} here ({scene.source}) has geometry hash "
                f"{scene.geometry_hash[:12]}…, the client's has {self.geometry_hash[:12]}…: "
                "workers need the same scene files as the client"
            )
        return scene
