"""CertifiedGCS: optimal where the library is exact, never a colliding answer, OMPL citizenship."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_gcscert.certify.certificate import verify_path
from ompl_gcscert.geometry.convex import corridor_polish
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.ompl import ob, ot
from ompl_gcscert.planners.certified import CertifiedGCS
from ompl_gcscert.planners.engine import PRESCREEN_CHECKS, CertifiedEngine
from ompl_gcscert.planners.params import PlannerParams, SolveStatus
from ompl_gcscert.geometry.polytope import HPolytope
from ompl_gcscert.scene import load_scene
from ompl_gcscert.certify.validators import make_setup

# free boxes of floorplan2d: the walls inflated by the disc radius (as squares, a superset of the
# true C-obstacles), then eroded by 5 cm so that every modeled optimum keeps 5 cm of clearance
FREE = [
    ([0.2, 0.2], [4.7, 4.7]),  # 0 south-west room
    ([4.0, 2.2], [6.0, 2.9]),  # 1 door through x = 5 (south)
    ([5.3, 0.2], [6.8, 4.7]),  # 2 south-east room, west of the pillar
    ([5.3, 3.2], [9.8, 4.7]),  # 3 north of the pillar
    ([8.2, 0.2], [9.8, 4.7]),  # 4 east of the pillar
    ([5.3, 0.2], [9.8, 1.8]),  # 5 south of the pillar
    ([3.4, 4.0], [4.7, 6.0]),  # 6 door through y = 5 (west)
    ([0.2, 5.3], [4.7, 6.9]),  # 7 north-west room, south of the table
    ([0.2, 5.3], [1.5, 9.8]),  # 8 west of the table
    ([3.5, 5.3], [4.7, 9.8]),  # 9 east of the table
    ([0.2, 8.1], [4.7, 9.8]),  # 10 north of the table
]
#: grown into the wall at y = 5: the disc hits mid_h_west above y = 4.7
BAD = ([0.3, 0.3], [3.0, 5.2])
QUERIES = [((1.0, 1.0), (8.8, 1.0)), ((1.0, 4.4), (9.5, 4.4)), ((4.4, 4.4), (9.5, 0.5)), ((1.0, 1.0), (1.0, 9.5)), ((2.5, 2.5), (4.2, 9.5))]


@pytest.fixture(scope="module")
def scene():
    return load_scene("floorplan2d")


def _library(scene, boxes=FREE, erode=0.05):
    regions = [HPolytope.from_box(np.array(lo) + erode, np.array(hi) - erode) for lo, hi in boxes]
    return RegionLibrary.from_arrays([P.A for P in regions], [P.b for P in regions], scene=scene, executor=None)


def _brute_force_optimum(lib: RegionLibrary, qs, qg, max_len: int = 8) -> float:
    """min over simple region sequences (up to max_len) of the corridor program's optimum."""
    starts = lib.regions_containing(qs)
    goals = set(lib.regions_containing(qg).tolist())
    best = math.inf
    stack = [[int(r)] for r in starts]
    while stack:
        seq = stack.pop()
        if seq[-1] in goals:
            res = corridor_polish([lib.regions[r] for r in seq], qs, qg)
            if res.status == "optimal":
                best = min(best, res.cost)
        if len(seq) < max_len:
            stack.extend(seq + [n] for n in lib.neighbors(seq[-1]) if n not in seq)
    return best


@pytest.mark.parametrize("query", QUERIES)
def test_answers_equal_the_brute_force_corridor_optimum(scene, query):
    lib = _library(scene)
    qs, qg = (np.array(q, dtype=float) for q in query)
    want = _brute_force_optimum(lib, qs, qg)
    rep = CertifiedEngine(lib, scene, PlannerParams(shortcut=False)).solve(qs, qg)
    assert rep.status is SolveStatus.CERTIFIED
    assert rep.cost == pytest.approx(want, rel=1e-6)
    assert rep.cost <= rep.raw_cost + 1e-12
    assert rep.gamma == pytest.approx(rep.cost / np.linalg.norm(qg - qs) - 1)
    assert verify_path(scene, rep.path).certified


def test_injected_residual_gives_a_detour_or_refusal_never_a_collision(scene):
    lib = _library(scene, FREE + [BAD], erode=0.0)
    eng = CertifiedEngine(lib, scene)
    rng = np.random.default_rng(0)
    bad = lib.num_regions - 1
    answered = 0
    for _ in range(12):
        # endpoints inside the bad region's legal part and across the building
        qs = np.array([rng.uniform(0.5, 2.8), rng.uniform(0.5, 4.5)])
        qg = np.array([rng.uniform(0.5, 4.4), rng.uniform(5.5, 9.5)])
        if not (scene.is_valid(qs) and scene.is_valid(qg)):
            continue
        rep = eng.solve(qs, qg)
        if rep.certified:
            answered += 1
            verdict = verify_path(scene, rep.path, probes=4000)
            assert verdict.certified and verdict.colliding_probes == 0
        else:
            assert rep.status is SolveStatus.REFUSED and rep.path is None and rep.reason
    assert answered > 0
    assert lib.regions[bad].contains(np.array([2.0, 5.1]))  # the residual is really there


def test_residual_shortcut_is_refused_when_only_it_connects(scene):
    # two rooms joined only through the bad region's part inside the wall
    boxes = [([0.3, 0.3], [3.0, 5.2]), ([0.3, 4.9], [3.0, 6.5])]
    lib = _library(scene, boxes, erode=0.0)
    rep = CertifiedEngine(lib, scene, PlannerParams(rounds=3)).solve(np.array([1.5, 1.0]), np.array([1.5, 6.0]))
    assert rep.status is SolveStatus.REFUSED
    assert rep.path is None and "no collision-free crossing" in rep.reason


def test_same_seed_same_answer(scene):
    lib = _library(scene)
    qs, qg = np.array([1.0, 1.0]), np.array([4.2, 9.5])
    a = CertifiedEngine(lib, scene, PlannerParams(sampler="area", seed=3)).solve(qs, qg)
    b = CertifiedEngine(lib, scene, PlannerParams(sampler="area", seed=3)).solve(qs, qg)
    c = CertifiedEngine(lib, scene, PlannerParams(sampler="area", seed=4, polish=False)).solve(qs, qg)
    assert np.array_equal(a.path, b.path) and a.cost == b.cost
    assert c.certified and not np.array_equal(a.path, c.path)


def test_lookahead_keeps_the_answer_and_saves_queries(scene):
    lib = _library(scene)
    qs, qg = np.array([1.0, 1.0]), np.array([4.2, 9.5])
    plain = CertifiedEngine(lib, scene, PlannerParams(lookahead=0.0, polish=False)).solve(qs, qg)
    ahead = CertifiedEngine(lib, scene, PlannerParams(polish=False)).solve(qs, qg)
    assert plain.certified and ahead.certified
    assert ahead.cost == pytest.approx(plain.cost)
    assert ahead.clearance_queries < plain.clearance_queries
    assert PlannerParams().as_properties()["param lookahead REAL"] == "0.7"
    with pytest.raises(ValueError, match="lookahead"):
        PlannerParams(lookahead=-0.5)


@pytest.mark.parametrize("sampler", ["center", "area", "contour", "contour_in"])
def test_every_sampler_delivers_certified_paths(scene, sampler):
    lib = _library(scene)
    rep = CertifiedEngine(lib, scene, PlannerParams(sampler=sampler, rounds=3)).solve(np.array([1.0, 1.0]), np.array([9.5, 4.4]))
    assert rep.certified and verify_path(scene, rep.path).certified


def test_informed_pruning_changes_no_answer(scene):
    lib = _library(scene)
    qs, qg = np.array([1.0, 4.4]), np.array([9.5, 4.4])
    on = CertifiedEngine(lib, scene, PlannerParams(informed="exact")).solve(qs, qg)
    off = CertifiedEngine(lib, scene, PlannerParams(informed="off")).solve(qs, qg)
    assert on.cost == pytest.approx(off.cost, rel=1e-9)


def test_second_query_reuses_certificates(scene):
    lib = _library(scene)
    eng = CertifiedEngine(lib, scene)
    qs, qg = np.array([1.0, 1.0]), np.array([8.8, 1.0])
    first = eng.solve(qs, qg)
    second = eng.solve(qs + 0.01, qg - 0.01)
    assert first.certified and second.certified
    assert second.certified_segments_cached > 0


def test_start_outside_every_region_connects_by_certified_segments(scene):
    lib = _library(scene)
    qs = np.array([5.0, 7.5])  # north-east room: free but in no region
    assert not lib.regions_containing(qs).size and scene.is_valid(qs)
    rep = CertifiedEngine(lib, scene, PlannerParams(connect_k=20)).solve(qs, np.array([1.0, 1.0]))
    assert rep.certified and verify_path(scene, rep.path).certified
    np.testing.assert_array_equal(rep.path[0], qs)
    far = np.array([9.5, 5.6])  # north of the wall y = 5: the nearest node lies behind it
    assert scene.is_valid(far) and not lib.regions_containing(far).size
    rep = CertifiedEngine(lib, scene, PlannerParams(connect_k=1)).solve(far, np.array([1.0, 1.0]))
    assert rep.status is SolveStatus.REFUSED and "outside every region" in rep.reason


def test_invalid_start_and_bad_input(scene):
    lib = _library(scene)
    eng = CertifiedEngine(lib, scene)
    assert eng.solve(np.array([5.0, 1.0]), np.array([1.0, 1.0])).status is SolveStatus.INVALID_START
    assert eng.solve(np.array([1.0, 1.0]), np.array([5.0, 1.0])).status is SolveStatus.INVALID_GOAL
    with pytest.raises(ValueError):
        eng.solve(np.array([1.0, 1.0, 1.0]), np.array([1.0, 1.0]))
    with pytest.raises(ValueError, match="geometry hash"):
        CertifiedEngine(lib, load_scene("klink", k=2))
    with pytest.raises(ValueError):
        PlannerParams(sampler="nope")


# -- through OMPL ------------------------------------------------------------------------------


def _states(ss, *qs):
    out = []
    for q in qs:
        st = ob.State(ss.getStateSpace())
        for i, v in enumerate(q):
            st[i] = float(v)
        out.append(st)
    return out


def test_simple_setup_goal_state_and_goal_states(scene):
    lib = _library(scene)
    ss = make_setup(scene)
    planner = CertifiedGCS(ss.getSpaceInformation(), lib, scene)
    ss.setPlanner(planner)
    a, b = _states(ss, (1.0, 1.0), (8.8, 1.0))
    ss.setStartAndGoalStates(a, b)
    assert ss.solve(2.0) and ss.haveExactSolutionPath()
    path = ss.getSolutionPath()
    W = np.array([[path.getState(i)[j] for j in range(2)] for i in range(path.getStateCount())])
    assert verify_path(scene, W).certified
    assert path.length() == pytest.approx(planner.last_result.cost)
    # GoalStates with two goals: the cheaper certified one wins
    ss.clear()
    ss.setStartState(a)
    goal = ob.GoalStates(ss.getSpaceInformation())
    g1, g2 = _states(ss, (9.5, 4.4), (6.0, 1.0))
    goal.addState(g1)
    goal.addState(g2)
    ss.setGoal(goal)
    assert ss.solve(2.0)
    assert np.linalg.norm(np.array([ss.getSolutionPath().getState(ss.getSolutionPath().getStateCount() - 1)[j] for j in range(2)]) - [6.0, 1.0]) < 1e-9


def test_invalid_start_is_a_status_and_a_crash_is_caught(scene):
    lib = _library(scene)
    ss = make_setup(scene)
    planner = CertifiedGCS(ss.getSpaceInformation(), lib, scene)
    ss.setPlanner(planner)
    a, b = _states(ss, (5.0, 1.0), (8.8, 1.0))  # inside the wall
    ss.setStartAndGoalStates(a, b)
    status = ss.solve(1.0)
    assert not ss.haveExactSolutionPath()
    assert str(status) in ("Invalid start", "Approximate solution", "Unknown status", "Crash") or not status

    class Broken(CertifiedGCS):
        def solve_query(self, q_start, q_goal, should_stop):
            raise RuntimeError("boom")

    ss2 = make_setup(scene)
    ss2.setPlanner(Broken(ss2.getSpaceInformation(), lib, scene))
    a, b = _states(ss2, (1.0, 1.0), (8.8, 1.0))
    ss2.setStartAndGoalStates(a, b)
    assert str(ss2.solve(1.0)) == "Crash"


def test_library_of_another_scene_is_refused_at_setup(scene):
    lib = _library(scene)
    other = load_scene("klink", k=2)
    ss = make_setup(other)
    planner = CertifiedGCS(ss.getSpaceInformation(), lib, other)
    with pytest.raises(ValueError, match="geometry hash"):
        planner.setup()
    ss3 = make_setup(load_scene("klink", k=3))
    with pytest.raises(ValueError, match="dimension"):
        CertifiedGCS(ss3.getSpaceInformation(), lib, scene).setup()


def test_benchmark_log_carries_parameters_and_facts(scene, tmp_path):
    lib = _library(scene)
    ss = make_setup(scene)
    a, b = _states(ss, (1.0, 1.0), (8.8, 1.0))
    ss.setStartAndGoalStates(a, b)
    bench = ot.Benchmark(ss, "floor")
    bench.addPlanner(CertifiedGCS(ss.getSpaceInformation(), lib, scene, PlannerParams(rounds=2)))
    req = ot.Benchmark.Request(1.0, 1000.0, 2)
    req.displayProgress = False
    req.saveConsoleOutput = False
    bench.benchmark(req)
    log = tmp_path / "b.log"
    bench.saveResultsToFile(str(log))
    text = log.read_text()
    for name in ("param sampler STRING", "time to first certified REAL", "gamma REAL", "clearance queries INTEGER", "certified BOOLEAN", "repairs INTEGER"):
        assert name in text
    assert "geometric_CertifiedGCS" in text


def test_shortcuts_are_certified_and_never_longer(scene):
    lib = _library(scene)
    for qs, qg in QUERIES:
        qs, qg = np.array(qs), np.array(qg)
        plain = CertifiedEngine(lib, scene, PlannerParams(shortcut=False, rounds=3)).solve(qs, qg)
        short = CertifiedEngine(lib, scene, PlannerParams(shortcut=True, rounds=3)).solve(qs, qg)
        assert short.certified and verify_path(scene, short.path, probes=4000).certified
        assert short.cost <= plain.cost + 1e-9
    # a free straight segment is returned as it is, with gamma 0
    rep = CertifiedEngine(lib, scene).solve(np.array([1.0, 1.0]), np.array([4.0, 4.0]))
    assert rep.certified and len(rep.path) == 2 and rep.gamma == pytest.approx(0.0)



def test_prescreen_rejects_only_segments_through_a_collision(scene):
    eng = CertifiedEngine(_library(scene), scene, PlannerParams())
    through_wall = np.array([2.0, 4.0]), np.array([2.0, 6.0])  # crosses the wall at y = 5 (x < 3.4)
    hit = eng.prescreen(*through_wall, 0.05)
    assert hit is not None and not scene.is_valid(hit[1])
    q0 = scene.counters.clearance_queries
    cert = eng.certify(*through_wall)
    assert not cert.certified and cert.reason == "collision" and scene.counters.clearance_queries == q0
    free = np.array([1.0, 1.0]), np.array([4.0, 4.0])
    n0 = scene.counters.valid_checks
    assert eng.prescreen(*free, 0.05) is None
    # a free segment 4.2 long at 0.05 spacing: 15 checks (coarsest first), not 83
    assert scene.counters.valid_checks - n0 == PRESCREEN_CHECKS == 15
    assert eng.certify(*free).certified
    # off: the certificate alone decides, and it rejects the wall segment too
    off = CertifiedEngine(_library(scene), scene, PlannerParams(prescreen=0.0))
    assert not off.certify(*through_wall).certified and scene.counters.clearance_queries > q0


def test_round_one_roadmap_shared_across_queries_changes_no_answer(scene):
    lib = _library(scene)
    shared = CertifiedEngine(lib, scene, PlannerParams())
    fresh = CertifiedEngine(lib, scene, PlannerParams())
    orig = fresh.roadmap.round_graph
    fresh.roadmap.round_graph = lambda X, regs, ids=None, core_key=None: orig(X, regs, ids, None)
    for qs, qg in QUERIES:
        a, b = shared.solve(np.array(qs), np.array(qg)), fresh.solve(np.array(qs), np.array(qg))
        assert a.certified and b.certified
        np.testing.assert_array_equal(a.path, b.path)
    assert shared.roadmap.core and not fresh.roadmap.core
    # prepare() builds round one's core (members and every region's distances) before any query
    ready = CertifiedEngine(lib, scene, PlannerParams())
    ready.prepare()
    ((key, (members, dist)),) = ready.roadmap.core.items()
    assert key[0] == 1 and members and set(dist) == set(members)
    for qs, qg in QUERIES:
        a = ready.solve(np.array(qs), np.array(qg))
        np.testing.assert_array_equal(a.path, shared.solve(np.array(qs), np.array(qg)).path)
    assert list(ready.roadmap.core) == [key]  # the queries reused it


@pytest.mark.parametrize("scene_name, library", [("panda_shelf", "curated"), ("bimanual_shelf", "scaled")])
def test_shipped_arm_libraries_every_returned_path_passes_verify_path(scene_name, library):
    """Task queries on the shipped 7-DOF and 14-DOF libraries: answers the judge accepts."""
    from ompl_gcscert.harness.experiments import named_pairs

    arm = load_scene(scene_name)
    lib = RegionLibrary.load(arm.library_dir / f"{library}.npz", arm)
    pairs = named_pairs(arm, lib)
    assert len(pairs) >= 25
    eng = CertifiedEngine(lib, arm, PlannerParams(stop_at_first=True))
    answered = 0
    for a, b in pairs[:: max(1, len(pairs) // 3)][:3]:
        rep = eng.solve(arm.named(a), arm.named(b))
        if rep.path is None:
            assert rep.status in (SolveStatus.REFUSED, SolveStatus.TIMEOUT)
            continue
        answered += 1
        v = verify_path(arm, rep.path, 2000)
        assert v.certified and v.colliding_probes == 0, (a, b, v.summary())
        np.testing.assert_allclose(rep.path[0], arm.named(a))
        np.testing.assert_allclose(rep.path[-1], arm.named(b))
    assert answered >= 2


def test_batched_overlap_samples_lie_in_both_regions_and_do_not_depend_on_history(scene):
    lib = _library(scene)
    overlaps = [k for k, F in enumerate(lib.interfaces) if F.kind == "overlap"]
    assert len(overlaps) >= 3
    a = CertifiedEngine(lib, scene, PlannerParams(seed=3))
    a.roadmap.ensure_samples(np.ones(len(lib.interfaces), dtype=bool), 6)
    b = CertifiedEngine(lib, scene, PlannerParams(seed=3))
    only = np.zeros(len(lib.interfaces), dtype=bool)
    only[overlaps[1:3]] = True
    b.roadmap.ensure_samples(only, 3)
    b.roadmap.ensure_samples(only, 6)
    for k in overlaps:
        F, pool = lib.interfaces[k], a.roadmap.interface_samples(k)
        assert len(pool) == 6
        np.testing.assert_allclose(pool[0], F.center)  # "center": the centre first
        assert len({tuple(np.round(x, 9)) for x in pool}) == 6
        for x in pool:
            assert lib.regions[F.u].contains(x, tol=1e-6) and lib.regions[F.v].contains(x, tol=1e-6)
    for k in overlaps[1:3]:
        np.testing.assert_array_equal(a.roadmap.interface_samples(k), b.roadmap.interface_samples(k))


def test_time_running_out_mid_batch_drops_the_batch_and_changes_nothing_later(scene):
    lib = _library(scene)
    overlaps = [k for k, F in enumerate(lib.interfaces) if F.kind == "overlap"]
    everyone = np.ones(len(lib.interfaces), dtype=bool)
    eng = CertifiedEngine(lib, scene, PlannerParams(seed=3))
    eng.roadmap.ensure_samples(everyone, 2)
    before = {k: len(eng.roadmap.interface_samples(k)) for k in overlaps}
    fired = {"now": False}
    inner = eng.roadmap.overlap_chains

    def late(part, ptc=None):  # the termination condition fires while the batch is drawn
        fired["now"] = True
        return inner(part, ptc)

    eng.roadmap.overlap_chains = late
    assert not eng.roadmap.ensure_samples(everyone, 8, lambda: fired["now"])
    assert {k: len(eng.roadmap.interface_samples(k)) for k in overlaps} == before  # nothing half-kept
    eng.roadmap.overlap_chains = inner
    assert eng.roadmap.ensure_samples(everyone, 8)
    fresh = CertifiedEngine(lib, scene, PlannerParams(seed=3))
    fresh.roadmap.ensure_samples(everyone, 8)
    for k in overlaps:
        np.testing.assert_array_equal(eng.roadmap.interface_samples(k), fresh.roadmap.interface_samples(k))
