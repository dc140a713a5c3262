"""Changing a scene's world at run time: Scene.with_obstacles / without_obstacles."""

from __future__ import annotations

import pickle
import time

import numpy as np
import pinocchio as pin
import pytest

from ompl_gcscert.scene import load_scene
from ompl_gcscert.scene.spec import load_obstacles

CRATE = {"name": "crate", "shape": "box", "size": [0.6, 0.6, 0.5], "xyz": [1.6, 3.4, 0.0]}


@pytest.fixture(scope="module")
def floorplan():
    return load_scene("floorplan2d")


@pytest.fixture(scope="module")
def panda():
    return load_scene("panda_shelf")


def test_with_obstacles_has_its_own_hash_pairs_and_oracle(floorplan):
    changed = floorplan.with_obstacles(CRATE)
    assert changed.geometry_hash != floorplan.geometry_hash
    assert changed.obstacle_names == [*floorplan.obstacle_names, "crate"]
    crate = [g for g, info in enumerate(changed.geometries) if info.name == "crate"]
    assert len(crate) == 1
    with_crate = [tuple(p) for p in changed.pairs if crate[0] in p]
    assert with_crate and len(changed.pairs) == len(floorplan.pairs) + len(with_crate)
    q = np.array([1.6, 3.4])  # inside the crate, free before
    assert floorplan.is_valid(q) and floorplan.clearance(q) > 0
    assert not changed.is_valid(q)
    assert changed.clearance(q) < 0
    assert changed.is_valid_batch(q[None])[0] == np.False_
    # nothing else moved: the robot, its bounds, named configurations
    assert changed.dim == floorplan.dim and changed.joint_names == floorplan.joint_names
    assert all(np.array_equal(a, b) for a, b in zip(changed.bounds, floorplan.bounds))
    assert changed.named_configurations.keys() == floorplan.named_configurations.keys()
    assert changed.parent is floorplan and changed.ancestor(floorplan.geometry_hash) is floorplan
    assert changed.changes == [{"add": [CRATE]}]


def test_without_obstacles_restores_the_world(floorplan):
    changed = floorplan.with_obstacles(CRATE)
    back = changed.without_obstacles("crate")
    assert back.geometry_hash == floorplan.geometry_hash
    assert np.array_equal(back.pairs, floorplan.pairs)
    opened = floorplan.without_obstacles(["mid_v_centre"])
    assert "mid_v_centre" not in opened.obstacle_names
    assert opened.geometry_hash != floorplan.geometry_hash
    assert len(opened.pairs) < len(floorplan.pairs)


def test_changed_scene_shares_the_parsed_robot(panda, monkeypatch):
    def no_parse(*args, **kwargs):
        raise AssertionError("the URDF was parsed again")

    monkeypatch.setattr(pin, "buildModelFromXML", no_parse)
    monkeypatch.setattr(pin, "buildGeomFromUrdfString", no_parse)
    box = {"name": "tote", "shape": "box", "size": [0.05, 0.05, 0.08], "xyz": [0.62, 0.2, 0.66]}
    t = time.perf_counter()
    changed = panda.with_obstacles(box)
    took = time.perf_counter() - t
    assert changed.model is panda.model
    assert changed.num_pairs > panda.num_pairs
    assert (
        took < 0.5 * max(panda.load_time, 0.2) + 0.2
    )  # a fraction of a load, even on a busy machine


def test_attached_objects_mesh_and_every_shape(panda):
    tables = [
        {"name": "ball", "shape": "sphere", "radius": 0.03, "xyz": [0.6, 0.0, 0.7]},
        {"name": "can", "shape": "cylinder", "radius": 0.03, "length": 0.1, "xyz": [0.6, 0.2, 0.7]},
        {
            "name": "pill",
            "shape": "capsule",
            "radius": 0.02,
            "length": 0.05,
            "xyz": [0.6, -0.2, 0.7],
        },
        {
            "name": "hull",
            "shape": "mesh",
            "path": "erd:panda_description/meshes/collision/hand.stl",
            "xyz": [0.6, 0.0, 1.1],
            "scale": [0.5, 0.5, 0.5],
        },
        {
            "name": "bottle",
            "link": "panda_hand",
            "shape": "cylinder",
            "radius": 0.03,
            "length": 0.2,
            "xyz": [0.0, 0.0, 0.15],
        },
    ]
    changed = panda.with_obstacles(tables)
    kinds = {g.name: g.kind for g in changed.geometries}
    assert [kinds[n] for n in ("ball", "can", "pill", "hull")] == ["obstacle"] * 4
    assert kinds["bottle"] == "attached"
    bottle = next(g for g, info in enumerate(changed.geometries) if info.name == "bottle")
    # the carried bottle moves with the hand: its reach grows the Lipschitz bound
    assert changed.geometry_reaches[bottle].max() > 0
    assert changed.lipschitz >= panda.lipschitz
    assert (
        changed.without_obstacles([t["name"] for t in tables]).geometry_hash == panda.geometry_hash
    )


def test_pickling_round_trip(panda):
    changed = panda.with_obstacles(
        {"name": "tote", "shape": "box", "size": [0.05, 0.05, 0.08], "xyz": [0.62, 0.2, 0.66]}
    ).without_obstacles("divider")
    again = pickle.loads(pickle.dumps(changed))
    assert again.geometry_hash == changed.geometry_hash
    assert again.changes == changed.changes
    Q = np.random.default_rng(0).uniform(*panda.bounds, (50, panda.dim))
    assert np.array_equal(again.is_valid_batch(Q), changed.is_valid_batch(Q))


@pytest.mark.parametrize(
    "tables, message",
    [
        ({"name": "x", "shape": "box", "size": [1, 1, 1], "xzy": [0, 0, 0]}, "did you mean 'xyz'"),
        ({"name": "x", "shape": "box", "radius": 1.0}, "a box takes size"),
        ({"name": "x", "shape": "cone", "radius": 1.0}, "shape must be one of"),
        ({"shape": "sphere", "radius": 0.1}, "needs a 'name'"),
        (
            {"name": "wall_south", "shape": "sphere", "radius": 0.1},
            "already has an object named 'wall_south'",
        ),
        ({"name": "x", "shape": "sphere", "radius": -1.0}, "radius must be > 0"),
        ({"name": "x", "link": "nowhere", "shape": "sphere", "radius": 0.1}, "unknown link"),
        ("a box", "must be a table"),
    ],
)
def test_bad_obstacles_are_refused_in_one_line(floorplan, tables, message):
    with pytest.raises(ValueError, match=message) as err:
        floorplan.with_obstacles([tables] if isinstance(tables, str) else tables)
    assert "\n" not in str(err.value)


def test_removing_an_unknown_obstacle_names_the_known_ones(floorplan):
    with pytest.raises(ValueError, match="no object named 'crate'.*wall_south"):
        floorplan.without_obstacles("crate")


def test_obstacles_file(tmp_path, floorplan):
    good = tmp_path / "crates.toml"
    good.write_text(
        '[[obstacle]]\nname = "crate"\nshape = "box"\nsize = [0.6, 0.6, 0.5]\nxyz = [1.6, 3.4, 0.0]\n'
    )
    tables = load_obstacles(good)
    assert tables == [CRATE]
    assert (
        floorplan.with_obstacles(tables).geometry_hash
        == floorplan.with_obstacles(CRATE).geometry_hash
    )
    bad = tmp_path / "bad.toml"
    bad.write_text('[[obstacles]]\nname = "crate"\n')
    with pytest.raises(ValueError, match=r"bad.toml:1: unknown table or key 'obstacles'"):
        load_obstacles(bad)
    typo = tmp_path / "typo.toml"
    typo.write_text(
        '[[obstacle]]\nname = "crate"\nshape = "box"\nsize = [1, 1, 1]\nxzy = [0, 0, 0]\n'
    )
    with pytest.raises(ValueError, match=r"typo.toml:5: unknown key 'xzy'"):
        load_obstacles(typo)
