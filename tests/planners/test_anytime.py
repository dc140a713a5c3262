"""CertifiedGCS as an anytime planner: more time is never worse, every improvement reaches the
problem definition, OMPL's termination conditions and cost thresholds stop it, and objectives it
cannot optimise are refused."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest

from ompl_gcscert.certify.certificate import verify_path
from ompl_gcscert.certify.validators import make_setup
from ompl_gcscert.harness.experiments import named_pairs
from ompl_gcscert.ompl import ob
from ompl_gcscert.planners.certified import CertifiedGCS, is_path_length
from ompl_gcscert.planners.engine import STEPS, CertifiedEngine
from ompl_gcscert.planners.ompl_io import waypoints
from ompl_gcscert.planners.params import PlannerParams, SolveStatus
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.scene import load_scene

LIMITS = (0.5, 2.0, 8.0)


def _arm(name):
    scene = load_scene(name)
    return scene, RegionLibrary.load(scene.default_library, scene)


@pytest.fixture(scope="module")
def panda():
    return _arm("panda_shelf")


@pytest.fixture(scope="module")
def floorplan():
    return _arm("floorplan2d")


def _timed(seconds):
    deadline = time.perf_counter() + seconds
    return lambda: time.perf_counter() > deadline


def _monotone(scene, lib, pairs, limits=LIMITS, seed=0):
    """Each query solved afresh at every limit (same seed): costs non-increasing (no answer costs
    inf), certified at the longest limit."""
    for a, b in pairs:
        costs = []
        for T in limits:
            eng = CertifiedEngine(lib, scene, PlannerParams(seed=seed))
            eng.prepare()
            rep = eng.solve(scene.named(a), scene.named(b), ptc=_timed(T))
            if rep.certified:
                assert rep.cost == pytest.approx(rep.anytime[-1][1])
                assert all(x[1] > y[1] for x, y in itertools.pairwise(rep.anytime))
            else:
                assert rep.status is SolveStatus.TIMEOUT and T < limits[-1], (a, b, T, rep.reason)
            costs.append(rep.cost)
        assert math.isfinite(costs[-1])
        assert all(later <= earlier + 1e-12 for earlier, later in itertools.pairwise(costs)), (a, b, costs)


def test_more_time_never_costs_more_floorplan2d(floorplan):
    scene, lib = floorplan
    _monotone(scene, lib, [("start", "goal"), ("room_se", "room_nw")])


def test_more_time_never_costs_more_panda_shelf(panda):
    scene, lib = panda
    pairs = named_pairs(scene, lib)
    _monotone(scene, lib, [pairs[18], pairs[54]])


@pytest.mark.slow
def test_more_time_never_costs_more_on_more_task_queries():
    for name, picks in (("panda_shelf", (36, 72, 90)), ("bimanual_shelf", (0, 9, 18))):
        scene, lib = _arm(name)
        pairs = named_pairs(scene, lib)
        _monotone(scene, lib, [pairs[k % len(pairs)] for k in picks])


@pytest.mark.slow
def test_every_incumbent_passes_the_judge_segment_by_segment(panda):
    """Long solves, down to the finest corner cuts: every path reported as an incumbent is
    certified segment by segment by the judge's own certificate (a piece of a certified segment
    is collision-free, but only its own certificate proves it as a segment)."""
    from ompl_gcscert.certify.certificate import certify_path

    scene, lib = panda
    for a, b in (("grasp_low_right_deep", "grasp_mid_right_wall"), ("grasp_low_left_high", "grasp_mid_left_high")):
        seen: list[np.ndarray] = []
        eng = CertifiedEngine(lib, scene)
        eng.prepare()
        rep = eng.solve(scene.named(a), scene.named(b), ptc=_timed(20.0),
                        on_incumbent=lambda W, c, seen=seen: seen.append(W))
        assert rep.certified and len(seen) > 5
        assert all(certify_path(scene, W).certified for W in seen), (a, b)


def test_every_step_is_booked_and_the_answer_is_post_processed(panda):
    scene, lib = panda
    a, b = named_pairs(scene, lib)[18]
    eng = CertifiedEngine(lib, scene, PlannerParams(rounds=2))
    eng.prepare()
    rep = eng.solve(scene.named(a), scene.named(b), ptc=_timed(3.0))
    assert rep.certified and set(rep.gains) == set(STEPS)
    assert rep.gains["polish"] > 0 and rep.gains["cut_corners"] > 0
    first = rep.anytime[0][1]
    assert first - rep.cost == pytest.approx(sum(rep.gains.values()))
    assert rep.cost < rep.raw_cost and rep.cost < rep.polished_cost
    assert 0 < rep.clearance_queries_to_first < rep.clearance_queries
    assert verify_path(scene, rep.path, 2000).certified


def test_the_direct_route_finds_the_way_no_region_covers(panda):
    """grasp_low_left → grasp_low_left_high: the straight segment is nearly free, and the way
    around what blocks it passes where the regions' corridors do not lead; the direct route
    finds it (booked to ``direct``), and the answer is cheaper than without it."""
    scene, lib = panda
    qa, qb = scene.named("grasp_low_left"), scene.named("grasp_low_left_high")
    reps = {}
    for budget in (0, 48):
        eng = CertifiedEngine(lib, scene, PlannerParams(rounds=2, seed=0, direct_route=budget))
        eng.prepare()
        reps[budget] = eng.solve(qa, qb, ptc=_timed(20.0))
        assert reps[budget].certified and verify_path(scene, reps[budget].path, 2000).certified
    assert reps[0].gains["direct"] == 0 and reps[48].gains["direct"] > 0
    assert reps[48].cost < reps[0].cost - 0.02  # rad


# -- OMPL -------------------------------------------------------------------------------------


def _status(status):
    """The status type of an ``ob.PlannerStatus`` (the object itself compares by identity)."""
    return status.getStatus()


def _setup(scene, lib, a, b, params=None):
    ss = make_setup(scene)
    planner = CertifiedGCS(ss.getSpaceInformation(), lib, scene, params)
    ss.setPlanner(planner)
    s, g = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
    qa, qb = scene.named(a), scene.named(b)
    for i in range(scene.dim):
        s[i], g[i] = float(qa[i]), float(qb[i])
    ss.setStartAndGoalStates(s, g)
    return ss, planner


def test_every_improvement_reaches_the_problem_definition(panda):
    scene, lib = panda
    a, b = named_pairs(scene, lib)[18]
    ss, planner = _setup(scene, lib, a, b)
    assert planner.getSpecs().optimizingPaths
    assert _status(ss.solve(1.0)) == ob.PlannerStatus.EXACT_SOLUTION
    pdef = ss.getProblemDefinition()
    rep = planner.last_result
    assert pdef.hasOptimizationObjective() and is_path_length(pdef.getOptimizationObjective())
    assert pdef.getSolutionCount() == len(rep.anytime) > 1  # every incumbent, none twice
    best = waypoints(pdef.getSolutionPath(), scene.dim)
    np.testing.assert_allclose(best, rep.path)
    assert pdef.getSolutionPath().length() == pytest.approx(rep.cost)
    lengths = sorted(s.length_ for s in pdef.getSolutions())
    assert lengths == pytest.approx(sorted(c for _, c in rep.anytime))


def test_exact_solution_termination_stops_at_the_first_certified_path(panda):
    scene, lib = panda
    a, b = named_pairs(scene, lib)[54]
    ss, planner = _setup(scene, lib, a, b)
    ss.setup()
    pdef = ss.getProblemDefinition()
    t = time.perf_counter()
    status = ss.solve(ob.exactSolnPlannerTerminationCondition(pdef))
    took = time.perf_counter() - t
    rep = planner.last_result
    assert _status(status) == ob.PlannerStatus.EXACT_SOLUTION and rep.certified
    assert len(rep.anytime) == 1 and pdef.getSolutionCount() == 1
    assert rep.cost == pytest.approx(rep.anytime[0][1])
    assert took < 5.0 and rep.solve_time < rep.time_to_first + 0.5
    assert verify_path(scene, rep.path, 2000).certified


def test_a_cost_threshold_stops_the_solve_when_a_certified_path_meets_it(panda):
    scene, lib = panda
    a, b = named_pairs(scene, lib)[54]
    ss, planner = _setup(scene, lib, a, b)
    ss.solve(1.0)
    free = planner.last_result  # no threshold: the whole second
    first, one_second = free.anytime[0][1], free.cost
    threshold = 0.5 * (first + one_second)  # met after the first path, before the end

    ss, planner = _setup(scene, lib, a, b)
    obj = ob.PathLengthOptimizationObjective(ss.getSpaceInformation())
    obj.setCostThreshold(ob.Cost(threshold))
    ss.setOptimizationObjective(obj)
    t = time.perf_counter()
    assert _status(ss.solve(300.0)) == ob.PlannerStatus.EXACT_SOLUTION
    took = time.perf_counter() - t
    rep = planner.last_result
    assert rep.cost < threshold and took < 5.0
    pdef = ss.getProblemDefinition()
    assert pdef.hasOptimizedSolution()  # OMPL's flag: the solution meets the objective
    assert rep.anytime[-2][1] >= threshold  # it stopped at the first path under the threshold
    assert verify_path(scene, rep.path, 2000).certified


def test_an_objective_it_cannot_optimise_is_refused(floorplan):
    scene, lib = floorplan
    ss, planner = _setup(scene, lib, "start", "goal")
    ss.setOptimizationObjective(ob.MaximizeMinClearanceObjective(ss.getSpaceInformation()))
    status = ss.solve(1.0)
    assert _status(status) == ob.PlannerStatus.ABORT
    assert not ss.getProblemDefinition().hasSolution()
    rep = planner.last_result
    assert rep.status is SolveStatus.INVALID_INPUT and rep.path is None
    assert "path length" in rep.reason and "Maximizing Minimum Clearance" in rep.reason
    assert rep.as_properties()["certified BOOLEAN"] == "0"

    class Weighted(ob.PathLengthOptimizationObjective):
        def motionCost(self, s1, s2):  # a different cost: refused as well
            return ob.Cost(2.0)

    assert not is_path_length(Weighted(ss.getSpaceInformation()))
    # path length itself, set by the user, is used as it is
    ss2, planner2 = _setup(scene, lib, "start", "goal")
    obj = ob.PathLengthOptimizationObjective(ss2.getSpaceInformation())
    ss2.setOptimizationObjective(obj)
    assert _status(ss2.solve(1.0)) == ob.PlannerStatus.EXACT_SOLUTION
    assert math.isfinite(planner2.last_result.cost)


def test_the_polish_keeps_raw_crossings_where_a_contaminated_corridor_fails(floorplan):
    """Regions grown into the walls: the polish never fails for want of a certificate (it keeps
    the raw path's crossings where its own segments do not certify), and is never worse."""
    scene, _ = floorplan
    from ompl_gcscert.geometry.polytope import HPolytope

    # the south-west room grown 0.35 m into the wall at y = 5 and a north-west room overlapping it
    boxes = [([0.3, 0.3], [4.6, 5.35]), ([0.3, 4.65], [4.6, 6.8]), ([3.5, 4.0], [4.6, 6.0])]
    polys = [HPolytope.from_box(np.array(lo), np.array(hi)) for lo, hi in boxes]
    lib = RegionLibrary.from_arrays([P.A for P in polys], [P.b for P in polys], scene=scene, executor=None)
    rng = np.random.default_rng(1)
    polished = 0
    for _ in range(8):
        qs = np.array([rng.uniform(0.5, 3.0), rng.uniform(0.5, 4.4)])
        qg = np.array([rng.uniform(0.5, 3.0), rng.uniform(5.6, 6.6)])
        rep = CertifiedEngine(lib, scene, PlannerParams(shortcut=False, rounds=2)).solve(qs, qg)
        if not rep.certified:
            continue
        assert verify_path(scene, rep.path, probes=2000).certified
        assert math.isfinite(rep.polished_cost) and rep.polished_cost <= rep.raw_cost + 1e-9
        assert rep.cost == pytest.approx(min(rep.raw_cost, rep.polished_cost))
        polished += rep.gains["polish"] > 0
    assert polished >= 6  # 8 of 8 here, 4 of them through the raw crossings


def test_clear_forgets_the_queries_but_keeps_what_setup_built(panda):
    """OMPL's Benchmark calls clear() before every run: the next run must not pay for setup()
    again, and must answer exactly as a freshly set-up planner (no edge certified before)."""
    scene, lib = panda
    pairs = named_pairs(scene, lib)
    (a, b), (c, d) = pairs[18], pairs[54]
    # runs to its end well within the limit; a pinned seed (else every run after clear() draws one)
    params = PlannerParams(rounds=2, cut_corners=False, seed=0)
    ss, planner = _setup(scene, lib, a, b, params)
    ss.setup()
    engine, setup_time = planner.engine, planner.setup_time
    ss.solve(300.0)
    first = planner.last_result
    ss.setStartAndGoalStates(*_states(ss, scene.named(c), scene.named(d)))
    ss.solve(300.0)  # another query on the same roadmap: certified edges, later samples
    assert planner.engine.roadmap.edges
    planner.clear()
    ss.getProblemDefinition().clearSolutionPaths()
    assert planner.engine is engine and planner.setup_time == setup_time
    assert not planner.engine.roadmap.edges
    ss.setStartAndGoalStates(*_states(ss, scene.named(a), scene.named(b)))
    ss.solve(300.0)
    again = planner.last_result
    np.testing.assert_array_equal(again.path, first.path)
    assert again.clearance_queries == first.clearance_queries
    # an engine prepared afresh answers the same
    fresh = CertifiedEngine(lib, scene, params)
    fresh.prepare()
    np.testing.assert_array_equal(fresh.solve(scene.named(a), scene.named(b)).path, first.path)


def _states(ss, qa, qb):
    s, g = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
    for i in range(len(qa)):
        s[i], g[i] = float(qa[i]), float(qb[i])
    return s, g


def test_the_first_search_is_weighted_a_star_within_its_bound(panda):
    """Before the first certified path the search is weighted A* (``first_weight``): its path
    costs at most the weight times the shortest; with a cost cap the weight is ignored."""
    from ompl_gcscert.planners.roadmap import GOAL, START

    scene, lib = panda
    eng = CertifiedEngine(lib, scene)
    eng.prepare()
    pairs = named_pairs(scene, lib)
    detours = 0
    for a, b in (pairs[18], pairs[54], pairs[90]):
        qs, qg = scene.named(a), scene.named(b)
        ids, X_nodes, regions = eng.round_nodes(np.ones(len(lib.interfaces), bool), 1, qs, qg)
        reg_s = tuple(int(r) for r in lib.regions_containing(qs))
        reg_g = tuple(int(r) for r in lib.regions_containing(qg))
        assert reg_s and reg_g
        X = np.vstack([qs, X_nodes, qg])
        regs = [reg_s, *regions, reg_g]
        all_ids = np.concatenate([[START], ids, [GOAL]])

        def cost(weight, cap=math.inf, X=X, regs=regs, all_ids=all_ids):
            path, _ = eng.roadmap.search(X, regs, len(X) - 1, set(), all_ids, cap, None, weight)
            return float(np.sum(np.linalg.norm(np.diff(X[path], axis=0), axis=1)))

        shortest = cost(1.0)
        for w in (1.15, 2.0, 4.0):
            assert shortest - 1e-9 <= cost(w) <= w * shortest + 1e-9
        detours += cost(4.0) > shortest + 1e-9  # the weight is used
        assert cost(4.0, cap=1.01 * shortest) == pytest.approx(shortest)
    assert detours >= 1
    with pytest.raises(ValueError, match="first_weight"):
        PlannerParams(first_weight=0.9)
