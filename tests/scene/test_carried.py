"""The carried-object scenes: they load, their grasps are free with the bottle, the bottle moves
with the hand, and the handover's re-attachment gives two scenes that join at ``handover``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ompl_gcscert.scene import load_scene
from ompl_gcscert.scene.attached import (
    attached_names,
    geometry_placement,
    reattach,
    reattached_scene,
    scene_spec,
)

CARRIED = {
    "panda_bottle": {"bottle": "panda_hand"},
    "bimanual_bottles": {"bottle_left": "left_panda_hand", "bottle_right": "right_panda_hand"},
    "bimanual_handover": {"bottle": "left_panda_hand"},
    "bimanual_handover_right": {"bottle": "right_panda_hand"},
}


@pytest.fixture(scope="module")
def scenes():
    return {name: load_scene(name) for name in CARRIED}


def test_carried_scenes_load_with_their_bottles(scenes):
    for name, held in CARRIED.items():
        s = scenes[name]
        assert sorted(attached_names(s)) == sorted(held)
        assert s.dim == (7 if name == "panda_bottle" else 14)
        # every bottle is checked against the shelf: some pair holds it and an obstacle
        geo = s.geometries
        for bottle in held:
            g = [g.name for g in geo].index(bottle)
            others = {int(b if a == g else a) for a, b in s.pairs if g in (a, b)}
            assert any(geo[o].kind == "obstacle" for o in others), (name, bottle)


def test_the_hand_holding_the_bottle_is_not_checked_against_it(scenes):
    s = scenes["panda_bottle"]
    names = [g.name for g in s.geometries]
    b = names.index("bottle")
    partners = {names[int(x if y == b else y)] for x, y in s.pairs if b in (x, y)}
    assert not any(
        n.startswith(
            ("panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_link7", "panda_link6")
        )
        for n in partners
    )
    # the SRDF's hand-forearm exclusions are not the bottle's: it reaches past the hand
    assert {"panda_link3_0", "panda_link4_0", "panda_link5_0"} <= partners
    # in the bimanual scene the other arm's hand is checked against it
    s = scenes["bimanual_handover"]
    names = [g.name for g in s.geometries]
    b = names.index("bottle")
    partners = {names[int(x if y == b else y)] for x, y in s.pairs if b in (x, y)}
    assert any(n.startswith("right_panda_hand") for n in partners)
    assert not any(n.startswith("left_panda_hand") for n in partners)


def test_named_configurations_are_free_with_the_bottle(scenes):
    for name, s in scenes.items():
        named = s.named_configurations
        assert len([n for n in named if n.startswith("grasp_")]) >= 10, name
        for cname, q in named.items():
            c = s.clearance(q)
            floor = 0.004 if cname == "handover" else 0.01
            assert c >= floor, (name, cname, c)
            if cname.startswith("pre_"):  # the approach to the grasp is free too
                g = named[cname[4:]]
                Q = q[None] + np.linspace(0, 1, 60)[:, None] * (g - q)[None]
                assert s.is_valid_batch(Q).all(), (name, cname)


def test_the_bottle_moves_with_the_hand(scenes):
    s = scenes["panda_bottle"]
    entry = scene_spec(s)["attached"][0]
    local = pin.SE3(pin.rpy.rpyToMatrix(*entry["rpy"]), np.array(entry["xyz"], dtype=float))
    data = s.model.createData()
    fid = s.model.getFrameId("panda_hand")
    seen = []
    for cname in ("home", "grasp_low_left", "grasp_mid_centre"):
        q = s.named(cname)
        pin.framesForwardKinematics(s.model, data, q)
        want = (data.oMf[fid] * local).homogeneous
        got = geometry_placement(s, q, "bottle")
        np.testing.assert_allclose(got, want, atol=1e-9)
        seen.append(got[:3, 3])
    assert np.linalg.norm(seen[0] - seen[1]) > 0.1  # it really moved


def test_handover_reattachment_joins_the_legs(scenes):
    leg1, leg2 = scenes["bimanual_handover"], scenes["bimanual_handover_right"]
    q = leg1.named("handover")
    np.testing.assert_array_equal(q, leg2.named("handover"))
    # the shipped right-hand hold is what reattach computes at the handover
    entry = reattach(leg1, q, "bottle", "right_panda_hand")
    shipped = scene_spec(leg2)["attached"][0]
    assert entry["link"] == shipped["link"] == "right_panda_hand"
    np.testing.assert_allclose(entry["xyz"], shipped["xyz"], atol=1e-9)
    np.testing.assert_allclose(entry["rpy"], shipped["rpy"], atol=1e-9)
    # the re-attached scene puts the bottle where leg 1 has it, at the handover only
    re = reattached_scene(leg1, q, "bottle", "right_panda_hand")
    assert re.name == "bimanual_handover@right_panda_hand"
    for other in (re, leg2):
        np.testing.assert_allclose(
            geometry_placement(other, q, "bottle"), geometry_placement(leg1, q, "bottle"), atol=1e-6
        )
    q2 = q.copy()
    q2[7] += 0.3  # the right arm moves: now the bottle goes with it in leg 2 only
    P1, P2 = geometry_placement(leg1, q2, "bottle"), geometry_placement(re, q2, "bottle")
    np.testing.assert_allclose(P1, geometry_placement(leg1, q, "bottle"), atol=1e-12)
    assert np.abs(P2 - P1).max() > 0.01
    assert leg1.clearance(q) >= 0.004 and leg2.clearance(q) >= 0.004


def test_reattach_refuses_what_is_not_there(scenes):
    s = scenes["panda_bottle"]
    with pytest.raises(ValueError, match="carries no"):
        reattach(s, s.named("home"), "panda_link0_0", "panda_hand")
    with pytest.raises(ValueError, match="no link"):
        reattach(s, s.named("home"), "bottle", "no_such_link")
