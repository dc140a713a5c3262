"""The carried-objects experiment, short: one panda_bottle query, GCS* and CertifiedGCS, judged;
the colliding-pair report on a path known to hit the shelf; the handover's legs join."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ompl_gcscert.certify.certificate import verify_path
from ompl_gcscert.harness.carried import (
    HANDOVER,
    carried,
    carried_queries,
    colliding_pairs,
    handover_task,
    leg_join,
    path_clearance,
)
from ompl_gcscert.regions.shipped import scene_library
from ompl_gcscert.scene import load_scene


@pytest.fixture(scope="module")
def panda():
    return load_scene("panda_bottle")


def test_queries_move_the_bottle_between_compartments(panda):
    lib = scene_library(panda)
    pairs = carried_queries(panda, lib)
    assert len(pairs) >= 6
    for a, b in pairs:
        assert (
            a.startswith("grasp_") and b.startswith("grasp_") and a.split("_")[1] != b.split("_")[1]
        )
        assert lib.connects(panda.named(a), panda.named(b))
    assert carried_queries(panda, lib, limit=2) == pairs[:2]


def test_colliding_pairs_name_the_bottle_and_the_board(panda):
    # straight from a grasp over board_low to one under board_mid on the other side: through boards
    W = np.vstack([panda.named("grasp_low_left"), panda.named("grasp_mid_right")])
    v = verify_path(panda, W, 400, certify=False)
    assert v.colliding_probes > 0
    pairs = colliding_pairs(panda, W, [s for s, _ in v.depth_profile])
    assert pairs and all(x > 0 for x in pairs.values())
    assert list(pairs.values()) == sorted(pairs.values(), reverse=True)
    assert max(pairs.values()) == pytest.approx(1e3 * v.max_penetration, rel=1e-6, abs=1e-6)
    assert any("bottle" in k for k in pairs)  # the carried bottle is among the bodies that hit
    assert path_clearance(panda, W) < 0


def test_short_carried_experiment(tmp_path, panda):
    data = carried(
        tmp_path,
        scenes=("panda_bottle",),
        limit=1,
        time_limit=5.0,
        reference_time=3.0,
        probes=300,
        arms=("GCSStar", "CertifiedGCS"),
        handover=False,
    )
    assert json.loads((tmp_path / "carried.json").read_text())["settings"]["limit"] == 1
    md = (tmp_path / "carried.md").read_text()
    assert md.startswith("# Carried objects") and "panda_bottle" in md
    (q,) = data["queries"]
    arms = {a["arm"]: a for a in q["answers"]}
    assert set(arms) == {"GCSStar", "CertifiedGCS"}
    for a in arms.values():
        if not a["solved"]:
            continue
        assert math.isfinite(a["cost"]) and a["cost"] > 0
        if a["colliding_probes"]:  # a collision is told apart: the bottle's and the robot's own
            assert a["max_penetration_mm"] == pytest.approx(
                max(a["carried_penetration_mm"], a["robot_penetration_mm"]), abs=1e-6
            )
            assert a["colliding_pairs"]
    ours = arms["CertifiedGCS"]
    if ours["solved"]:  # CertifiedGCS never answers with an uncertified path
        assert ours["certified"] and ours["colliding_probes"] == 0 and ours["clearance_mm"] > 0
        assert "certified, clearance" in md


def test_the_handover_legs_join():
    j = leg_join(HANDOVER)
    assert j["configuration_difference"] == 0.0
    assert j["placement_difference"] < 1e-6
    assert j["holders"] == ["left_panda_joint7", "right_panda_joint7"]


@pytest.mark.slow
def test_handover_task_end_to_end():
    task = handover_task(arms=("CertifiedGCS",), time_limit=60.0, probes=500)
    leg1, leg2 = (leg["answers"][0] for leg in task["legs"])
    assert leg1["certified"] and leg2["certified"]
    assert np.allclose(leg1["waypoints"][-1], leg2["waypoints"][0])
    assert task["whole"]["CertifiedGCS"]["certified"]
