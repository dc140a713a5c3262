"""A replay of legs in different scenes: the handover's bottle moves with the hand that holds it."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ompl_gcscert.scene import load_scene
from ompl_gcscert.scene.attached import geometry_placement
from ompl_gcscert.viz.replay import write_legs_replay


def _data(path: Path) -> dict:
    block = r'<script id="replay-data" type="application/json">(.*?)</script>'
    m = re.search(block, path.read_text(), re.DOTALL)
    assert m, "the replay data block is missing"
    return json.loads(m.group(1))


@pytest.fixture(scope="module")
def legs():
    return load_scene("bimanual_handover"), load_scene("bimanual_handover_right")


def test_the_bottle_changes_hands_in_the_replay(legs, tmp_path):
    leg1, leg2 = legs
    h = leg1.named("handover")
    a = h.copy()
    a[:7] += 0.2  # leg 1: the left arm (with the bottle) comes to the handover
    b = h.copy()
    b[7:] -= 0.2  # leg 2: the right arm (with the bottle) leaves it
    frames = 12
    res = write_legs_replay(
        [leg1, leg2],
        {"handover": [np.vstack([a, h]), np.vstack([h, b])]},
        tmp_path / "h.html",
        frames=frames,
        probes=50,
    )
    assert res.frames == 2 * frames and res.out.is_file()
    D = _data(res.out)
    names = [m["name"] for m in D["meshes"]]
    g = names.index("bottle")
    assert D["meshes"][g]["joint"] == D["njoints"] - 1  # posed per frame, not by a joint
    P = np.asarray(D["views"][0]["poses"]).reshape(2 * frames, D["njoints"], 7)[:, -1]

    def placement(p):
        x, y, z, w, *t = p
        return pin.SE3(pin.Quaternion(w, x, y, z).matrix(), np.array(t)).homogeneous

    for f, (scene, q) in {
        0: (leg1, a),
        frames - 1: (leg1, h),
        frames: (leg2, h),
        2 * frames - 1: (leg2, b),
    }.items():
        np.testing.assert_allclose(
            placement(P[f]), geometry_placement(scene, q, "bottle"), atol=2e-5
        )
    # the bottle is still across the handover (the two legs join), and moves in both legs
    np.testing.assert_allclose(P[frames - 1], P[frames], atol=2e-5)
    assert np.linalg.norm(P[0, 4:] - P[frames - 1, 4:]) > 0.01
    assert np.linalg.norm(P[-1, 4:] - P[frames, 4:]) > 0.01
    assert len(D["views"][0]["s"]) == 2 * frames


def test_legs_replay_refuses_mismatched_scenes(legs, tmp_path):
    leg1, _ = legs
    with pytest.raises(ValueError, match="geometries"):
        write_legs_replay(
            [leg1, load_scene("panda_bottle")],
            {"x": [np.zeros((2, 14)), np.zeros((2, 7))]},
            tmp_path / "x.html",
        )
    with pytest.raises(ValueError, match="legs"):
        write_legs_replay([leg1, leg1], {"x": [np.zeros((2, 14))]}, tmp_path / "x.html")
