"""The scenes the certificate and validator tests probe (loaded once per module)."""

from __future__ import annotations

import pytest

from ompl_gcscert.scene import Scene, load_scene


@pytest.fixture(scope="module")
def floor() -> Scene:
    return load_scene("floorplan2d")


@pytest.fixture(scope="module")
def klink() -> Scene:
    return load_scene("klink", k=7)


@pytest.fixture(scope="module")
def panda() -> Scene:
    return load_scene("panda_shelf")
