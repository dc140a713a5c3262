"""OMPL validators on the scene's oracle (ompl_gcscert.validators).

The thin-wall test is the classic complaint about fixed-resolution motion checks: OMPL's default
validator steps over a 5 mm wall and accepts a colliding motion; the certificate rejects it.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from ompl_gcscert.certify.certificate import certify_segment, verify_path
from ompl_gcscert.certify.validators import (
    CertificateMotionValidator,
    CoalValidityChecker,
    SetupObjects,
    make_setup,
)
from ompl_gcscert.ompl import ob, og, ou
from ompl_gcscert.scene import Scene, load_scene

ou.setLogLevel(ou.LOG_WARN)

#: Fallback goal when panda_shelf has no named grasps: the hand in the top compartment of the
#: shelf (x 0.53 m, z 0.78 m), clearance 4.6 cm; the straight motion from ``home`` is not
#: certified (found by rejection sampling, seed 5).
PANDA_REACH = np.array([0.0835, -0.1961, -0.0705, -1.6873, 0.3799, 2.4241, 0.5934])

THIN_WALL_SCENE = """
name = "thin_wall_test"
[[robot]]
urdf = "generated:disc"
params = { radius = 0.01, height = 0.1, x = [0.0, 10.0], y = [0.0, 10.0] }
[[obstacle]]
name = "wall"
shape = "box"
size = [0.005, 10.0, 0.5]
xyz = [5.0, 5.0, 0.0]
"""


def state(space, q) -> ob.State:
    s = ob.State(space)
    for i, v in enumerate(q):
        s[i] = float(v)
    return s


def path_array(path, dim: int) -> np.ndarray:
    return np.array(
        [[path.getState(k)[i] for i in range(dim)] for k in range(path.getStateCount())]
    )


# ----------------------------------------------------------------------------------------------
# the validity checker


def test_checker_agrees_with_the_oracle(panda):
    ss = make_setup(panda)
    si, space = ss.getSpaceInformation(), ss.gcscert.space
    checker = ss.gcscert.checker
    assert isinstance(checker, CoalValidityChecker)
    rng = np.random.default_rng(0)
    lo, hi = panda.bounds
    n_valid = 0
    for q in rng.uniform(lo, hi, (60, panda.dim)):
        s = state(space, q)
        assert np.array_equal(checker.configuration(s()), q)
        expected = panda.is_valid(q)
        n_valid += expected
        assert si.isValid(s()) is expected
        assert checker.clearance(s()) == pytest.approx(panda.clearance(q), abs=1e-6)
    assert 0 < n_valid < 60
    assert checker.valid_states == n_valid and checker.invalid_states == 60 - n_valid
    # outside the bounds is invalid even where nothing collides
    q = panda.named("home").copy()
    q[3] = hi[3] + 0.05
    s = state(space, q)
    assert panda.clearance(q, check=False) > 0 and not si.isValid(s())
    checker.reset_counters()
    assert checker.valid_states == checker.invalid_states == checker.clearance_calls == 0


def test_clearance_reaches_ompl_path_clearance(floor):
    ss = make_setup(floor)
    si, space = ss.getSpaceInformation(), ss.gcscert.space
    path = og.PathGeometric(si)
    states = [state(space, q) for q in ([1.0, 1.0], [3.0, 1.0])]  # keep the owners alive
    for s in states:
        path.append(s())
    assert path.clearance() == pytest.approx(0.8, abs=1e-4)
    assert ss.gcscert.checker.clearance_calls >= 2


def test_checker_rejects_a_mismatched_space(floor):
    si = ob.SpaceInformation(ob.RealVectorStateSpace(3))
    with pytest.raises(ValueError, match="dimension"):
        CoalValidityChecker(si, floor)
    with pytest.raises(ValueError, match="dimension"):
        CertificateMotionValidator(si, floor)


# ----------------------------------------------------------------------------------------------
# the classic miss


def _thin_wall_motion(scene: Scene, ss) -> tuple[np.ndarray, np.ndarray]:
    """A motion across the wall at x = 5 whose discrete samples straddle the colliding band."""
    ss.getSpaceInformation().setup()
    lam = ss.gcscert.space.getLongestValidSegmentLength()  # 1 % of the extent: 0.141 m
    # 4.5 λ long → 5 steps of 0.9 λ; the wall sits midway between samples 2 and 3 (0.45 λ from each)
    return np.array([5.0 - 2.25 * lam, 4.0]), np.array([5.0 + 2.25 * lam, 4.0])


@pytest.mark.parametrize("where", ["tmp_path", "shipped"])
def test_discrete_validator_steps_over_a_thin_wall(tmp_path: Path, where):
    if where == "tmp_path":
        path = tmp_path / "thin_wall.toml"
        path.write_text(THIN_WALL_SCENE)
        scene = load_scene(path)
    else:
        scene = load_scene("thin_walls")
        assert all(scene.is_valid(q) for q in scene.named_configurations.values())
    # the disc (r = 1 cm) collides with the 5 mm wall for |x − 5| < 1.25 cm
    discrete = make_setup(scene, "discrete")
    a, b = _thin_wall_motion(scene, discrete)
    v = verify_path(scene, [a, b], probes=10_000)
    assert v.colliding_probes > 0 and v.max_penetration == pytest.approx(0.0125, abs=1e-3)
    space = discrete.gcscert.space
    si = discrete.getSpaceInformation()
    sa, sb = state(space, a), state(space, b)
    assert si.checkMotion(sa(), sb()) is True  # the miss
    cert = make_setup(scene)
    si_c = cert.getSpaceInformation()
    si_c.setup()
    sa, sb = state(cert.gcscert.space, a), state(cert.gcscert.space, b)
    assert si_c.checkMotion(sa(), sb()) is False
    mv = cert.gcscert.motion_validator
    assert mv.invalid_motions == 1 and mv.valid_motions == 0 and mv.clearance_queries > 0
    c = mv.last_certificate
    assert c.reason in ("stall", "collision") and abs(c.failure_q[0] - 5.0) <= 0.0125 + 2e-5
    # a finer resolution would have caught it: the test is about the default
    fine = make_setup(scene, "discrete", resolution=0.005)
    fine.getSpaceInformation().setup()
    sa, sb = state(fine.gcscert.space, a), state(fine.gcscert.space, b)
    assert fine.getSpaceInformation().checkMotion(sa(), sb()) is False


def test_planning_across_thin_walls_is_certified_only_with_the_certificate():
    scene = load_scene("thin_walls")
    ss = make_setup(scene)
    space = ss.gcscert.space
    ss.setStartAndGoalStates(state(space, scene.named("start")), state(space, scene.named("goal")))
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    assert ss.solve(10.0)
    assert ss.haveExactSolutionPath()
    W = path_array(ss.getSolutionPath(), 2)
    assert verify_path(scene, W, probes=20_000).certified


# ----------------------------------------------------------------------------------------------
# the motion validator


def test_two_argument_form_matches_the_certificate(panda):
    ss = make_setup(panda)
    si, space = ss.getSpaceInformation(), ss.gcscert.space
    si.setup()
    mv = ss.gcscert.motion_validator
    rng = np.random.default_rng(1)
    lo, hi = panda.bounds
    valid = invalid = queries = 0
    for _ in range(30):
        a = rng.uniform(lo, hi)
        b = np.clip(a + rng.normal(size=7) * 0.3, lo, hi)
        expected = certify_segment(panda, a, b)
        sa, sb = state(space, a), state(space, b)
        got = si.checkMotion(sa(), sb())
        assert got is expected.certified
        valid += got
        invalid += not got
        queries += expected.queries
    assert (mv.valid_motions, mv.invalid_motions) == (valid, invalid)
    assert mv.clearance_queries == queries
    assert mv.counters() == {
        "valid_motions": valid,
        "invalid_motions": invalid,
        "clearance_queries": queries,
    }
    mv.reset_counters()
    assert mv.counters() == {"valid_motions": 0, "invalid_motions": 0, "clearance_queries": 0}


def test_last_valid_form_fills_state_and_fraction(floor):
    """KPIECE1 calls checkMotion(s1, s2, lastValid): the state it gets back must be proven free."""
    ss = make_setup(floor)
    si, space = ss.getSpaceInformation(), ss.gcscert.space
    records = []

    class Recording(CertificateMotionValidator):
        def checkMotion(self, s1, s2, lastValid=None):
            a = np.array([s1[0], s1[1]])
            b = np.array([s2[0], s2[1]])  # read first: KPIECE passes s2 as lastValid.first
            ok = super().checkMotion(s1, s2, lastValid)
            if lastValid is not None and not ok:
                records.append(
                    (a, b, lastValid.second, np.array([lastValid.first[0], lastValid.first[1]]))
                )
            return ok

    mv = Recording(si, floor)
    si.setMotionValidator(mv)
    ss.setStartAndGoalStates(state(space, [1.0, 1.0]), state(space, [9.0, 9.0]))
    ss.setPlanner(og.KPIECE1(si))
    for _ in range(4):  # a solve may need only a few rejected motions: gather enough of them
        ss.clear()
        assert ss.solve(10.0)
        if len(records) > 5:
            break
    assert len(records) > 5
    for a, b, t, q in records:
        assert 0.0 <= t < 1.0
        assert q == pytest.approx(a + t * (b - a), abs=1e-9)
        assert floor.is_valid(q)
        if t > 0:  # the prefix up to the last valid state is itself certified
            assert certify_segment(floor, a, q).certified
    W = path_array(ss.getSolutionPath(), 2)
    assert verify_path(floor, W).certified


def test_drop_in_on_a_user_made_setup(floor):
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(10.0)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()
    ss.setStateValidityChecker(CoalValidityChecker(si, floor))
    mv = CertificateMotionValidator(si, floor, mode="global")
    si.setMotionValidator(mv)
    ss.setStartAndGoalStates(state(space, floor.named("start")), state(space, floor.named("goal")))
    ss.setPlanner(og.RRTConnect(si))
    assert ss.solve(10.0) and ss.haveExactSolutionPath()
    assert mv.valid_motions > 0
    assert verify_path(floor, path_array(ss.getSolutionPath(), 2)).certified


# ----------------------------------------------------------------------------------------------
# make_setup


def test_make_setup_configuration(panda):
    ss = make_setup(panda)
    objs = ss.gcscert
    assert isinstance(objs, SetupObjects) and objs.validator == "certificate"
    assert isinstance(objs.motion_validator, CertificateMotionValidator)
    b = objs.space.getBounds()
    lo, hi = panda.bounds
    assert [b.low[i] for i in range(7)] == pytest.approx(lo)
    assert [b.high[i] for i in range(7)] == pytest.approx(hi)
    d = make_setup(panda, "discrete", resolution=0.01)
    assert d.gcscert.motion_validator is None
    si = d.getSpaceInformation()
    assert si.getStateValidityCheckingResolution() == pytest.approx(
        0.01 / d.gcscert.space.getMaximumExtent()
    )
    with pytest.raises(ValueError, match="validator"):
        make_setup(panda, "continuous")
    with pytest.raises(ValueError, match="resolution"):
        make_setup(panda, "discrete", resolution=-1.0)
    with pytest.raises(ValueError, match="Lipschitz"):
        make_setup(panda, L=0.1)
    with pytest.raises(ValueError, match="lookahead"):
        make_setup(panda, lookahead=float("nan"))
    plain = make_setup(panda, lookahead=0.0).gcscert.motion_validator
    assert plain.settings["lookahead"] == 0.0


# ----------------------------------------------------------------------------------------------
# planners on panda_shelf


def _panda_goal(scene: Scene, name: str) -> np.ndarray:
    """A named grasp of the scene when it has them, else :data:`PANDA_REACH`."""
    if name in scene.named_configurations:
        return scene.named(name)
    return PANDA_REACH


@pytest.mark.parametrize("goal_name", ["pre_grasp_mid_left", "grasp_mid_left"])
@pytest.mark.parametrize("planner", ["RRTConnect", "BITstar", "AITstar"])
def test_planners_with_the_certificate_on_panda_shelf(panda, planner, goal_name):
    start, goal = panda.named("home"), _panda_goal(panda, goal_name)
    assert panda.is_valid(goal) and not certify_segment(panda, start, goal).certified
    ss = make_setup(panda)
    si, space = ss.getSpaceInformation(), ss.gcscert.space
    ss.setStartAndGoalStates(state(space, start), state(space, goal))
    ss.setPlanner(getattr(og, planner)(si))  # set before setup (AIT* caches the validator)
    objective = ob.PathLengthOptimizationObjective(si)
    objective.setCostThreshold(ob.Cost(float("inf")))  # the first solution is enough
    ss.setOptimizationObjective(objective)
    ou.RNG.setSeed(7)  # one fixed run; the limit is generous: a loaded CI machine must not flake
    limit = 60.0
    t0 = time.perf_counter()
    assert ss.solve(limit)  # the cost threshold stops it at the first exact solution
    assert ss.haveExactSolutionPath(), planner
    assert time.perf_counter() - t0 < limit + 1.0  # the planner honours its time limit
    mv = ss.gcscert.motion_validator
    assert mv.valid_motions > 0  # the planner used our validator
    raw = path_array(ss.getSolutionPath(), 7)
    assert np.allclose(raw[0], start) and np.allclose(raw[-1], goal, atol=1e-6)
    v = verify_path(panda, raw)
    assert v.certified, v.summary()
    ss.simplifySolution(2.0)
    simplified = path_array(ss.getSolutionPath(), 7)
    v = verify_path(panda, simplified)
    assert v.certified, v.summary()
