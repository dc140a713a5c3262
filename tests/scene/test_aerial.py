"""The aerial scene family: twelve generated cities that load fast, are deterministic, keep their
pads free, and hold what the paper's worlds hold (buildings of varied size, thin walls, overhangs)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from ompl_gcscert.scene import load_scene
from ompl_gcscert.scene.worlds import WorldStream, city_obstacles, city_pads, generate_obstacles

WORLDS = range(12)


@pytest.fixture(scope="module")
def worlds():
    t = time.perf_counter()
    scenes = [load_scene(f"aerial:world={k}") for k in WORLDS]
    return scenes, time.perf_counter() - t


def test_all_twelve_worlds_load_quickly(worlds):
    scenes, seconds = worlds
    assert seconds < 10.0, f"12 worlds took {seconds:.1f} s"
    assert [s.dim for s in scenes] == [3] * 12
    assert all(s.joint_names == ["x", "y", "z"] for s in scenes)
    assert all(s.num_pairs >= 20 for s in scenes)  # one flyer against every obstacle
    assert len({s.geometry_hash for s in scenes}) == 12  # twelve different cities
    with pytest.raises(ValueError, match="outside"):
        load_scene("aerial:world=12")


def test_worlds_are_deterministic():
    for k in (0, 7, 11):
        assert city_obstacles({"world": k}) == city_obstacles({"world": k})
        assert (
            load_scene("aerial", world=k).geometry_hash
            == load_scene(f"aerial:world={k}").geometry_hash
        )
    a, b = WorldStream(3), WorldStream(3)
    assert [a.uniform() for _ in range(5)] == [b.uniform() for _ in range(5)]
    # consecutive worlds are not one stream shifted by a few draws
    draws = {k: [WorldStream(k).uniform() for _ in range(20)] for k in range(4)}
    for k in range(3):
        assert not set(draws[k][2:]) & set(draws[k + 1])


def test_shipped_libraries_match_their_worlds(worlds):
    from ompl_gcscert.regions.library import RegionLibrary

    for scene in worlds[0]:
        path = scene.default_library
        assert path is not None and path.name == f"world{scene.parameters['world']}.npz"
        lib = RegionLibrary.load(path, scene)  # refused if the generator changed the geometry
        assert lib.dim == 3 and lib.num_regions >= 20


def test_pads_are_free_and_named(worlds):
    pads = city_pads()
    for scene in worlds[0]:
        assert not scene.named_in_collision
        assert set(scene.named_configurations) == set(pads)
        for name, q in scene.named_configurations.items():
            assert np.allclose(q, pads[name])
            assert scene.is_valid(q) and scene.clearance(q) > 1.0, (scene.name, name)


def _boxes(scene):
    return [g for g in scene.geometries if g.kind == "obstacle" and g.name != "ground"]


def test_worlds_hold_buildings_thin_walls_and_overhangs(worlds):
    for scene in worlds[0]:
        boxes = _boxes(scene)
        lo = np.array([g.points.min(axis=0) for g in boxes])
        hi = np.array([g.points.max(axis=0) for g in boxes])
        size = hi - lo
        buildings = (lo[:, 2] <= 0) & (size[:, :2].min(axis=1) > 1.0)
        assert buildings.sum() >= 8
        assert np.ptp(hi[buildings, 2]) > 8.0  # heights vary
        assert np.ptp(size[buildings, :2]) > 3.0  # footprints vary
        thin = size[:, :2].min(axis=1) <= 0.2
        assert thin.any(), f"{scene.name}: no thin wall"
        assert (lo[:, 2] > 1.0).any(), f"{scene.name}: no overhang"
        # everything stays inside the flyer's world
        assert lo[:, :2].min() >= 0 and hi[:, :2].max() <= 48 and hi[:, 2].max() <= 25


def test_thin_wall_blocks_the_flyer():
    scene = load_scene("aerial:world=0")
    wall = next(g for g in _boxes(scene) if g.name.startswith("wall"))
    lo, hi = wall.points.min(axis=0), wall.points.max(axis=0)
    centre = 0.5 * (lo + hi)
    thin = int(np.argmin(hi - lo))
    q = centre.copy()
    q[2] = min(max(q[2], 1.0), hi[2] - 0.5)
    assert not scene.is_valid(q)  # inside the wall
    q[thin] += 0.1 + 0.25 + 0.05  # half the thickness, the radius and a little more
    if scene.is_valid(q):
        assert 0 < scene.clearance(q) < 0.1


def test_flyer_robot_shapes(tmp_path):
    box = tmp_path / "box.toml"
    box.write_text(
        "[[robot]]\nurdf = 'generated:flyer'\n"
        "params = { shape = 'box', size = [0.6, 0.4, 0.2], x = [0, 5], y = [0, 5], z = [0, 3] }\n"
        "[[obstacle]]\nname = 'post'\nshape = 'box'\nsize = [1, 1, 3]\nxyz = [2.5, 2.5, 1.5]\n"
    )
    s = load_scene(box)
    assert s.dim == 3 and np.allclose(s.joint_reaches, 1.0)
    assert not s.is_valid([2.5, 2.5, 1.0]) and s.is_valid([0.5, 0.5, 1.0])
    # the box is 0.6 m long in x: its face at x = 0.8 + 0.3 is 0.9 m from the post at x = 2
    assert s.clearance([0.8, 2.5, 1.0]) == pytest.approx(2.0 - 1.1, abs=1e-4)
    bad = tmp_path / "bad.toml"
    bad.write_text("[[robot]]\nurdf = 'generated:flyer'\nparams = { shape = 'cone' }\n")
    with pytest.raises(ValueError, match="sphere' or 'box"):
        load_scene(bad)


@pytest.mark.parametrize(
    "table, msg",
    [
        (
            "[generated_obstacles]\ngenerator = 'city'\nparms = { world = 1 }\n",
            r"bad.toml:7: unknown key 'parms'.*did you mean 'params'",
        ),
        ("[generated_obstacles]\ngenerator = 'forest'\n", "generator must be one of"),
        ("[generated_obstacles]\nparams = { world = 1 }\n", "missing 'generator'"),
        ("[generated_obstacles]\ngenerator = 'city'\nparams = { wrld = 1 }\n", "unknown parameter"),
        (
            "[generated_obstacles]\ngenerator = 'city'\nparams = { world = 'x' }\n",
            "world must be a number",
        ),
        ("generated_obstacles = 3\n", "must be a table"),
    ],
)
def test_generated_obstacles_are_checked(tmp_path, table, msg):
    path = tmp_path / "bad.toml"
    robot = "[[robot]]\nurdf = 'generated:flyer'\nparams = { x = [0, 48], y = [0, 48], z = [0.5, 25] }\n\n"
    path.write_text(robot + table if table.startswith("[") else table + robot)
    with pytest.raises(ValueError, match=msg):
        load_scene(path)


def test_generated_obstacles_join_the_listed_ones():
    extra = {"name": "mast", "shape": "box", "size": [0.2, 0.2, 30.0], "xyz": [10.0, 2.0, 15.0]}
    spec = {
        "robot": [
            {"urdf": "generated:flyer", "params": {"x": [0, 48], "y": [0, 48], "z": [0.5, 25]}}
        ],
        "obstacle": [extra],
        "generated_obstacles": {"generator": "city", "params": {"world": 4}},
    }
    from ompl_gcscert.scene import Scene

    s = Scene(spec)
    names = [g.name for g in s.geometries if g.kind == "obstacle"]
    assert names[0] == "mast" and len(names) == 1 + len(
        generate_obstacles(spec["generated_obstacles"])
    )
    assert s.geometry_hash != Scene({**spec, "obstacle": []}).geometry_hash
