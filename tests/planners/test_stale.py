"""A library built before the world changed: refused by accident, used on purpose, never unsound."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ompl_gcscert.certify.certificate import verify_path
from ompl_gcscert.certify.validators import make_setup
from ompl_gcscert.geometry.polytope import HPolytope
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


def _split_at(lib, q):
    """``lib`` with the neighbours of the regions holding ``q`` cut down to small boxes at their
    centres (each its old polytope plus four rows): ``q``'s regions lose their links."""
    holders = {int(i) for i in lib.regions_containing(q)}
    near = {F.v if F.u in holders else F.u for F in lib.interfaces if (F.u in holders) != (F.v in holders)}

    def tiny(P):
        c, _ = P.chebyshev()
        box = HPolytope.from_box(c - 0.05, c + 0.05)
        return HPolytope(np.vstack([P.A, box.A]), np.concatenate([P.b, box.b]))

    return lib.replace_regions({i: tiny(lib.regions[i]) for i in near}, shrunk=sorted(near), executor=None)


@pytest.mark.parametrize("fallback", [True, False])
def test_a_query_the_refined_graph_refuses_is_planned_on_the_regions_before_refinement(world, fallback):
    scene, lib, _, _, _ = world
    qs, qg = scene.named("start"), scene.named("goal")
    refined = _split_at(lib, qg)
    assert refined.regions_containing(qg).size and not refined.connects(qs, qg)
    refined.before_refinement = lib
    params = PlannerParams(rounds=2, direct_route=0, refined_fallback=fallback)
    ss = _setup(scene, lambda si: CertifiedGCS(si, refined, scene, params), qs, qg)
    solved = bool(ss.solve(5.0))
    planner = ss.getPlanner()
    report = planner.last_result
    props = planner.run_properties()
    if not fallback:
        assert not solved and report.status.value == "refused"
        assert "different components" in report.reason
        assert props["regions before refinement BOOLEAN"] == "0"
        return
    assert solved and report.certified and report.before_refinement
    assert props["regions before refinement BOOLEAN"] == "1"
    assert verify_path(scene, report.path, 2000).certified
    # the refused attempt's clearance queries and time are part of the one report
    assert 0 < report.time_to_first <= report.solve_time
    assert report.anytime and report.anytime[0][0] == pytest.approx(report.time_to_first)
    # a second solve reuses the prepared engine on the old regions
    ss.clear()
    assert ss.solve(5.0) and planner.last_result.before_refinement

