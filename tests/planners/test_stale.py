"""A library built before the world changed: refused by accident, used on purpose, never unsound."""

from __future__ import annotations

import itertools

import pytest

from ompl_gcscert.certify.certificate import verify_path
from ompl_gcscert.certify.validators import make_setup
from ompl_gcscert.ompl import ob
from ompl_gcscert.planners.certified import CertifiedGCS
from ompl_gcscert.planners.engine import CertifiedEngine
from ompl_gcscert.planners.gcs_star import gcs_star
from ompl_gcscert.planners.params import PlannerParams
from ompl_gcscert.planners.reference import GCSStar
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.scene import load_scene


@pytest.fixture(scope="module")
def world():
    """floorplan2d, its shipped library, and crates dropped on GCS*'s answers of the unchanged
    scene (start and goal configurations kept 0.1 m clear)."""
    scene = load_scene("floorplan2d")
    lib = RegionLibrary.load(scene.default_library, scene)
    named = scene.named_configurations
    pairs = list(itertools.combinations(sorted(named), 2))
    crates, answers = [], {}
    for n, (a, b) in enumerate(pairs[:6]):
        path = answers[a, b] = gcs_star(lib, named[a], named[b]).waypoints
        if len(path) < 2:
            continue
        mid = (
            0.5 * (path[len(path) // 2 - 1] + path[len(path) // 2])
            if len(path) > 2
            else path.mean(axis=0)
        )
        crate = {
            "name": f"crate{n}",
            "shape": "box",
            "size": [0.25, 0.25, 0.5],
            "xyz": [*map(float, mid), 0.0],
        }
        trial = scene.with_obstacles([*crates, crate])
        if all(trial.clearance(q) > 0.1 for q in named.values()):
            crates.append(crate)
    changed = scene.with_obstacles(crates)
    return scene, lib, changed, pairs, answers


def _setup(scene, planner, qs, qg):
    ss = make_setup(scene)
    ss.setPlanner(planner(ss.getSpaceInformation()))
    a, b = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
    for i in range(scene.dim):
        a[i], b[i] = float(qs[i]), float(qg[i])
    ss.setStartAndGoalStates(a, b)
    return ss


def test_an_accidental_mismatch_is_refused_in_one_line(world):
    _, lib, changed, _, _ = world
    ss = _setup(changed, lambda si: CertifiedGCS(si, lib, changed), [1.0, 1.0], [9.0, 9.0])
    with pytest.raises(ValueError, match="geometry hash") as err:
        ss.getPlanner().setup()
    assert "\n" not in str(err.value) and "used_with" in str(err.value)
    with pytest.raises(ValueError, match="geometry hash"):
        CertifiedEngine(lib, changed)


@pytest.mark.parametrize("cls", [CertifiedGCS, GCSStar], ids=lambda c: c.NAME)
def test_explicit_use_is_accepted_and_recorded(world, cls):
    scene, lib, changed, _, _ = world
    stale = lib.used_with(changed)
    assert stale.stale and not lib.stale and stale.regions is lib.regions
    assert stale.meta["scene_hash"] == scene.geometry_hash  # what it was built for, kept
    quick = (PlannerParams(rounds=2),) if cls is CertifiedGCS else ()
    ss = _setup(changed, lambda si: cls(si, stale, changed, *quick), [1.0, 1.0], [9.0, 9.0])
    assert ss.solve(5.0)
    props = ss.getPlanner().run_properties()
    assert props["library stale BOOLEAN"] == "1"
    assert props["library built for STRING"] == f"floorplan2d {scene.geometry_hash[:12]}"
    fresh = _setup(scene, lambda si: cls(si, lib, scene, *quick), [1.0, 1.0], [9.0, 9.0])
    assert fresh.solve(5.0)
    assert fresh.getPlanner().run_properties()["library stale BOOLEAN"] == "0"
    with pytest.raises(ValueError, match="dimension"):
        lib.used_with(load_scene("klink", k=3))


@pytest.mark.parametrize("mode", ["keep", "drop"])
def test_certified_answers_with_a_stale_library_never_cross_the_new_obstacles(world, mode):
    _, lib, changed, pairs, _ = world
    named = changed.named_configurations
    engine = CertifiedEngine(
        lib.used_with(changed), changed, PlannerParams(rounds=4, stale_regions=mode)
    )
    if mode == "drop":
        assert engine.dropped_regions and len(engine.library.regions) < len(lib.regions)
    certified = 0
    for a, b in pairs:
        rep = engine.solve(named[a], named[b])
        if rep.certified:
            certified += 1
            verdict = verify_path(changed, rep.path, 4000)
            assert verdict.certified and verdict.colliding_probes == 0, (a, b)
    # keeping the invaded regions loses nothing here; dropping them loses coverage (the benchmark
    # measures both: docs/planners.md)
    assert certified >= (len(pairs) - 2 if mode == "keep" else 1)


def test_the_regions_trusting_reference_collides_with_the_stale_library(world):
    """What the benchmark shows: GCS* plans through the crates the stale regions still hold."""
    _, _, changed, _, answers = world
    colliding = sum(
        verify_path(changed, W, 2000).colliding_probes > 0 for W in answers.values() if len(W) >= 2
    )
    assert colliding >= 1
