"""Drake's GcsTrajectoryOptimization as a reference arm: optima, answers, OMPL, benchmark.

Ground truth as in test_reference: on floorplan2d's exact box decomposition brute force over
every simple region sequence gives the modeled optimum; on the shipped library GCS* and our
relaxation's lower bound bracket it.
"""

from __future__ import annotations

import itertools
import math
import sqlite3
import tomllib

import numpy as np
import pytest

pytest.importorskip("pydrake")

from test_reference import brute_force, free_boxes

from ompl_gcscert.harness.benchmark import run_benchmark
from ompl_gcscert.harness.records import Query
from ompl_gcscert.planners.arms import available_arms
from ompl_gcscert.certify.certificate import verify_path
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.planners.drake_gcs import (
    DrakeGCSParams,
    dijkstra_corridor,
    drake_available,
    drake_gcs,
)
from ompl_gcscert.planners.gcs_relaxation import gcs_relaxation
from ompl_gcscert.planners.gcs_star import gcs_star
from ompl_gcscert.planners.reference_types import ReferenceStatus
from ompl_gcscert.geometry.polytope import HPolytope
from ompl_gcscert.scene import load_scene, scenes_dir

NAMES = ["start", "goal", "room_sw", "room_se", "room_nw", "room_ne"]
PAIRS = list(itertools.combinations(NAMES, 2))
REL = 1e-6
FULL = DrakeGCSParams(mode="full")


@pytest.fixture(scope="module")
def scene():
    return load_scene("floorplan2d")


@pytest.fixture(scope="module")
def shipped(scene):
    return RegionLibrary.load(scenes_dir() / "floorplan2d" / "floorplan2d.npz", scene)


@pytest.fixture(scope="module")
def exact(scene):
    spec = tomllib.loads((scenes_dir() / "floorplan2d.toml").read_text())
    obstacles = [(o["xyz"][:2], o["size"][:2]) for o in spec["obstacle"]]
    boxes = free_boxes(obstacles, scene.bounds[0], scene.bounds[1], 0.2)
    return RegionLibrary(
        [HPolytope.from_box(lo, hi) for lo, hi in boxes],
        meta={"scene": scene.name, "scene_hash": scene.geometry_hash},
        executor=None,
    )


def check_answer(lib, r, qs, qg):
    """Solved, from q_s to q_g, every segment inside one region, cost = polyline length."""
    assert r.status is ReferenceStatus.SOLVED, r.reason
    W = r.waypoints
    assert np.array_equal(W[0], qs) and np.array_equal(W[-1], qg)
    assert math.isclose(r.cost, float(np.linalg.norm(np.diff(W, axis=0), axis=1).sum()))
    for a, b in itertools.pairwise(W):
        common = set(lib.regions_containing(a, 1e-6)) & set(lib.regions_containing(b, 1e-6))
        assert common, (a, b)
    assert r.region_sequence and set(r.region_sequence) <= set(range(lib.num_regions))
    assert r.region_sequence[0] in lib.regions_containing(qs)
    assert r.region_sequence[-1] in lib.regions_containing(qg)


def test_drake_is_available():
    assert drake_available()


def test_exact_library_full_matches_brute_force_corridor_never_beats_it(scene, exact):
    """Drake's defaults (5 rounded paths) reach the optimum on 13 of 15 pairs, 20 on all."""
    hits = 0
    for a, b in PAIRS:
        qs, qg = scene.named(a), scene.named(b)
        opt = brute_force(exact, qs, qg, max_len=9)[0]
        full = drake_gcs(exact, qs, qg, FULL)
        corridor = drake_gcs(exact, qs, qg)
        for r in (full, corridor):
            check_answer(exact, r, qs, qg)
            assert r.cost >= opt * (1 - REL)
        assert full.drake.mode == "full" and full.drake.regions == exact.num_regions
        assert corridor.drake.mode == "corridor" and corridor.drake.regions == len(corridor.drake.corridor)
        hits += full.cost <= opt * (1 + 1e-4)
        if (a, b) == ("start", "goal"):
            assert full.cost == pytest.approx(opt, rel=1e-4)
        if full.cost > opt * (1 + 1e-4):
            more = drake_gcs(exact, qs, qg, DrakeGCSParams(mode="full", max_rounded_paths=20))
            assert more.cost == pytest.approx(opt, rel=1e-4)
    assert hits >= 12


def test_shipped_library_full_matches_gcs_star(scene, shipped):
    qs, qg = scene.named("start"), scene.named("room_se")
    ref = gcs_star(shipped, qs, qg)
    bound = gcs_relaxation(shipped, qs, qg).lower_bound
    full = drake_gcs(shipped, qs, qg, FULL)
    corridor = drake_gcs(shipped, qs, qg)
    for r in (full, corridor):
        check_answer(shipped, r, qs, qg)
        assert r.cost >= bound * (1 - REL)
        assert math.isnan(r.lower_bound) and r.solve_time >= r.solver_time > 0
    assert full.cost == pytest.approx(ref.cost, rel=1e-4)
    assert corridor.cost >= full.cost * (1 - REL)
    assert full.drake.solution_result == "kSolutionFound" and full.drake.edges == 2 * len(shipped.interfaces)
    assert corridor.drake.regions < 10 and "corridor" in corridor.reason
    assert verify_path(scene, corridor.waypoints, 2000).certified


def test_corridor_is_a_chain_of_neighbours(scene, shipped):
    qs, qg = scene.named("start"), scene.named("goal")
    regions, length = dijkstra_corridor(
        shipped, qs, qg, shipped.regions_containing(qs), shipped.regions_containing(qg)
    )
    assert regions[0] in shipped.regions_containing(qs) and regions[-1] in shipped.regions_containing(qg)
    assert all(v in shipped.neighbors(u) for u, v in itertools.pairwise(regions))
    assert length >= np.linalg.norm(qg - qs)


def test_outside_unreachable_and_timeout(scene, shipped):
    g = np.linspace(0.05, 9.95, 100)
    outside = next(
        np.array([x, y]) for x in g for y in g if shipped.regions_containing(np.array([x, y])).size == 0
    )
    for params in (DrakeGCSParams(), FULL):
        r = drake_gcs(shipped, outside, scene.named("goal"), params)
        assert r.status is ReferenceStatus.START_OUTSIDE and not r.solved and r.waypoints.shape == (0, 2)
        assert math.isinf(r.cost) and "start" in r.reason
        r = drake_gcs(shipped, scene.named("goal"), outside, params)
        assert r.status is ReferenceStatus.GOAL_OUTSIDE
    apart = RegionLibrary(
        [HPolytope.from_box([0, 0], [1, 1]), HPolytope.from_box([2, 0], [3, 1])], executor=None
    )
    r = drake_gcs(apart, [0.5, 0.5], [2.5, 0.5], FULL)
    assert r.status is ReferenceStatus.UNREACHABLE and r.drake.solution_result == "not run"
    r = drake_gcs(shipped, scene.named("start"), scene.named("goal"), should_stop=lambda: True)
    assert r.status is ReferenceStatus.TIMEOUT
    r = drake_gcs(shipped, scene.named("start"), scene.named("goal"), DrakeGCSParams(time_limit=1e-9))
    assert r.status is ReferenceStatus.TIMEOUT


def test_drake_throwing_is_a_failed_query(scene, shipped, monkeypatch):
    import pydrake.planning

    class Boom:
        def __init__(self, *a, **k):
            raise RuntimeError("no such program")

    monkeypatch.setattr(pydrake.planning, "GcsTrajectoryOptimization", Boom)
    r = drake_gcs(shipped, scene.named("start"), scene.named("goal"))
    assert r.status is ReferenceStatus.SOLVER_FAILED and "no such program" in r.reason


def test_params_are_checked():
    assert (DrakeGCSParams().mode, DrakeGCSParams().time_limit, DrakeGCSParams().order) == ("corridor", 60.0, 1)
    assert DrakeGCSParams().max_rounded_paths == 5
    for bad in ({"mode": "half"}, {"time_limit": 0.0}, {"max_rounded_paths": 0}, {"threads": 0}):
        with pytest.raises(ValueError):
            DrakeGCSParams(**bad)


# ---------------------------------------------------------------------------------------------
# through OMPL and the benchmark
# ---------------------------------------------------------------------------------------------


def _query(ss, qs, qg):
    from ompl_gcscert.ompl import ob

    a, b = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
    for i in range(len(qs)):
        a[i], b[i] = float(qs[i]), float(qg[i])
    ss.setStartAndGoalStates(a, b)


def test_simple_setup_solves_through_drake(scene, shipped):
    from ompl_gcscert.ompl import ob, ou
    from ompl_gcscert.planners.reference import DrakeGCS
    from ompl_gcscert.certify.validators import make_setup

    ou.setLogLevel(ou.LOG_ERROR)
    ss = make_setup(scene)
    _query(ss, scene.named("room_sw"), scene.named("room_ne"))
    planner = DrakeGCS(ss.getSpaceInformation(), shipped, scene)
    assert planner.getName() == "DrakeGCS"
    ss.setPlanner(planner)
    status = ss.solve(10.0)
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    props = planner.run_properties()
    assert props["drake mode STRING"] == "corridor" and props["param mode STRING"] == "corridor"
    assert math.isclose(ss.getSolutionPath().length(), float(props["claimed cost REAL"]), rel_tol=1e-12)
    pd = ob.PlannerData(ss.getSpaceInformation())
    planner.getPlannerData(pd)
    assert {k.key(): k.data() for k in pd.properties}["drake mode STRING"] == "corridor"
    assert DrakeGCS(ss.getSpaceInformation(), shipped, scene, FULL).getName() == "DrakeGCS-full"


def test_without_pydrake_setup_and_bench_say_so(scene, shipped, monkeypatch, caplog, tmp_path):
    import ompl_gcscert.planners.drake_gcs as dg
    import ompl_gcscert.planners.reference as ref
    from ompl_gcscert.certify.validators import make_setup

    monkeypatch.setattr(ref, "drake_available", lambda: False)
    monkeypatch.setattr(dg, "drake_available", lambda: False)
    ss = make_setup(scene)
    _query(ss, scene.named("start"), scene.named("goal"))
    ss.setPlanner(ref.DrakeGCS(ss.getSpaceInformation(), shipped, scene))
    with pytest.raises(RuntimeError, match="pydrake"):
        ss.setup()
    q = [Query("q", (1.0, 1.0), (9.0, 9.0))]
    with pytest.raises(ValueError, match="pydrake"):
        run_benchmark("floorplan2d", str(shipped.path), q, ["GCSStar", "DrakeGCS-full"], out_dir=tmp_path)
    assert available_arms(["GCSStar", "DrakeGCS", "DrakeGCS-full"]) == ["GCSStar"]
    assert "skipping DrakeGCS, DrakeGCS-full" in caplog.text


def test_bench_runs_the_drake_arms(scene, tmp_path):
    boxes = [([0.25, 0.25], [4.65, 4.65]), ([4.05, 2.25], [5.95, 2.85]), ([5.35, 0.25], [6.75, 4.65]),
             ([5.35, 0.25], [9.75, 1.75])]
    lib = RegionLibrary.from_arrays(
        [HPolytope.from_box(lo, hi).A for lo, hi in boxes],
        [HPolytope.from_box(lo, hi).b for lo, hi in boxes],
        scene=scene,
        executor=None,
    )
    path = lib.save(tmp_path / "lib" / "four.npz")
    q = [Query("a", (1.0, 1.0), (8.8, 1.0))]
    res = run_benchmark("floorplan2d", str(path), q, ["DrakeGCS", "DrakeGCS-full"], time_limit=5.0,
                        out_dir=tmp_path / "b")
    assert [(r.arm, r.solved, r.certified, r.error) for r in res.records] == [
        ("DrakeGCS", True, True, ""), ("DrakeGCS-full", True, True, "")
    ]
    assert res.records[0].claimed_cost == pytest.approx(res.records[1].claimed_cost, rel=1e-6)
    with sqlite3.connect(res.db) as con:
        rows = con.execute(
            "SELECT p.name, r.drake_mode, r.param_time_limit, r.address_space_limit_gb FROM runs r "
            "JOIN plannerConfigs p ON p.id = r.plannerid ORDER BY p.name"
        ).fetchall()
    assert rows == [("geometric_DrakeGCS", "corridor", 5.0, 0.0), ("geometric_DrakeGCS-full", "full", 5.0, 8.0)]


def test_head_to_head_report_has_the_drake_rows(tmp_path, run_record):
    from ompl_gcscert.harness.experiments import head_to_head_report

    rec = run_record

    ref = [rec("a", "GCSStar", True, True, 2.0), rec("b", "GCSStar", True, False, 1.0)]
    ours = [[rec("a", "CertifiedGCS", True, True, 2.0), rec("b", "CertifiedGCS", True, True, 1.5)]]
    drake = {"DrakeGCS": [rec("a", "DrakeGCS", True, True, 2.2, 0.5), rec("b", "DrakeGCS", True, False, 1.0, 0.5)]}
    data = head_to_head_report("floorplan2d", ["a", "b"], ref, ours, [0], 60.0, tmp_path, drake=drake)
    rows = {r["name"]: r for r in data["planners"]}
    assert (rows["DrakeGCS"]["certified"], rows["DrakeGCS"]["invalid"], rows["DrakeGCS"]["refused"]) == (1, 1, 0)
    # delivered cost over GCS*'s claimed cost where GCS* answered: a 2.2 / 2.0, b 1.0 / 1.0
    assert rows["DrakeGCS"]["cost_ratio_median"] == pytest.approx(1.05)
    assert data["summary"]["drake"]["DrakeGCS"]["cost_over_reference_median"] == pytest.approx(1.1)
    text = tmp_path.joinpath("head_to_head.md").read_text()
    assert "DrakeGCS cost" in text and "collides" in text
