"""Certified trajectories (ompl_gcscert.trajectory): limits, rest, continuity, the certificate of
the executed curve, the blend fallback, exports, and the ``plan --trajectory`` command.

Every test judges the *timed* trajectory as a robot would execute it: samples at 1–10 kHz of
``position(t)``, ``velocity(t)``, ``acceleration(t)``, probed by the scene's own
``is_valid_batch`` and, on the disc scene, by the analytic judge of the certificate tests.
"""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from disc_judge import DiscJudge
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ompl_gcscert import Trajectory, certify_curve, load_scene, time_parameterize
from ompl_gcscert.certify.certificate import certify_path
from ompl_gcscert.scene import Scene
from ompl_gcscert.trajectory.curve import Arc, BlendedCurve, max_blends
from ompl_gcscert.trajectory.timing import CertificationError, answer_waypoints
from ompl_gcscert.trajectory.trajectory import TrajectorySamples, sample_times

TOL = 1e-9  # limits: |q̇| ≤ v (1 + TOL), |q̈| ≤ a (1 + TOL)
PEAK = np.array([[4.0, 1.0], [5.0, 2.6], [6.0, 1.0]])  # over the south wall's top (see below)


@pytest.fixture(scope="module")
def floor() -> Scene:
    return load_scene("floorplan2d")


@pytest.fixture(scope="module")
def panda() -> Scene:
    return load_scene("panda_shelf")


@pytest.fixture(scope="module")
def panda_answer(panda):
    """A CertifiedGCS answer between two grasps (its first certified path, polished)."""
    from ompl_gcscert.harness.experiments import named_pairs
    from ompl_gcscert.planners.engine import CertifiedEngine
    from ompl_gcscert.planners.params import PlannerParams
    from ompl_gcscert.regions.shipped import scene_library

    lib = scene_library(panda, None)
    a, b = named_pairs(panda, lib)[12]
    rep = CertifiedEngine(lib, panda, PlannerParams(stop_at_first=True)).solve(
        panda.named(a), panda.named(b)
    )
    assert rep.certified and len(rep.path) >= 4
    return rep


@pytest.fixture(scope="module")
def panda_traj(panda, panda_answer) -> Trajectory:
    return time_parameterize(panda, panda_answer)


@pytest.fixture(scope="module")
def floor_traj(floor) -> Trajectory:
    W = np.array([[1.0, 1.0], [3.0, 1.5], [4.0, 2.55], [6.0, 2.55], [7.0, 4.0], [6.3, 4.6]])
    assert certify_path(floor, W).certified
    return time_parameterize(floor, W)


def limit_ratios(traj: Trajectory, rate: float) -> tuple[float, float]:
    t = sample_times(traj.duration, rate)
    v = np.abs(traj.velocity(t)) / traj.velocity_limits
    a = np.abs(traj.acceleration(t)) / traj.acceleration_limits
    return float(v.max()), float(a.max())


def trapezoid_time(W: np.ndarray, v: np.ndarray, a: np.ndarray) -> float:
    """Rest-to-rest time along each straight segment, trapezoidal speed (by hand)."""
    total = 0.0
    for p, q in itertools.pairwise(W):
        d = np.linalg.norm(q - p)
        u = np.abs(q - p) / d
        vm, am = np.min(v / np.maximum(u, 1e-300)), np.min(a / np.maximum(u, 1e-300))
        total += 2 * math.sqrt(d / am) if d < vm * vm / am else d / vm + vm / am
    return total


# ----------------------------------------------------------------------------------------------
# limits, rest, continuity


@pytest.mark.parametrize("which", ["floor_traj", "panda_traj"])
def test_limits_respected_at_every_sample(which, request):
    traj = request.getfixturevalue(which)
    for rate in (1000.0, 10_000.0):
        rv, ra = limit_ratios(traj, rate)
        assert rv <= 1 + TOL and ra <= 1 + TOL, (rate, rv, ra)
    # time-optimal: some joint runs at a limit somewhere
    rv, ra = limit_ratios(traj, 10_000.0)
    assert max(rv, ra) > 0.999
    assert traj.limit_ratios(1000.0) == pytest.approx(limit_ratios(traj, 1000.0))


@pytest.mark.parametrize("which", ["floor_traj", "panda_traj"])
def test_starts_and_ends_at_rest_on_the_path_ends(which, request):
    traj = request.getfixturevalue(which)
    W = traj.curve.waypoints
    T = traj.duration
    assert T > 0
    assert np.array_equal(traj.position(0.0), W[0]) and np.allclose(
        traj.position(T), W[-1], atol=1e-12
    )
    assert np.all(traj.velocity(0.0) == 0) and np.all(traj.velocity(T) == 0)
    # outside [0, T] the robot stays put
    assert np.allclose(traj.position(-1.0), W[0]) and np.allclose(traj.position(T + 1.0), W[-1])
    assert traj.times(100.0)[0] == 0.0 and traj.times(100.0)[-1] == T


@pytest.mark.parametrize("which", ["floor_traj", "panda_traj"])
def test_position_and_velocity_are_continuous(which, request):
    traj = request.getfixturevalue(which)
    dt = 1e-4
    smp = traj.sample(times=np.arange(0.0, traj.duration, dt))
    # no jump: each step moves no more than the speed limit allows, and velocity changes no
    # more than the acceleration limit allows (the blends are C¹)
    dq = np.abs(np.diff(smp.positions, axis=0))
    dv = np.abs(np.diff(smp.velocities, axis=0))
    assert np.all(dq <= traj.velocity_limits * dt * (1 + 1e-6) + 1e-12)
    assert np.all(dv <= traj.acceleration_limits * dt * (1 + 1e-6) + 1e-12)
    # the derivatives agree with finite differences of the positions
    fd = (smp.positions[2:] - smp.positions[:-2]) / (2 * dt)
    assert np.allclose(fd, smp.velocities[1:-1], atol=traj.acceleration_limits.max() * dt)
    # position(t), velocity(t), acceleration(t) take scalars and arrays alike
    t = 0.37 * traj.duration
    assert np.allclose(traj.position(t), traj.position(np.array([t]))[0])
    assert traj.velocity(t).shape == (traj.dim,) and traj.acceleration([t, t]).shape == (
        2,
        traj.dim,
    )


def test_blends_beat_stopping_and_stopping_is_the_trapezoid(floor, panda, panda_answer):
    # blend=0 stops at every waypoint: the trapezoidal profile per segment, computed by hand
    for scene, W in ((floor, PEAK), (panda, panda_answer.path)):
        stop = time_parameterize(scene, W, blend=0.0)
        assert stop.blends.blended == 0 and len(stop.laws) == len(W) - 1
        want = trapezoid_time(np.asarray(W), scene.velocity_limits, scene.acceleration_limits)
        assert stop.duration == pytest.approx(want, rel=2e-3)
        blended = time_parameterize(scene, W)
        assert blended.duration < stop.duration
    # scaled limits: half the speed, a quarter of the acceleration: twice the time (up to
    # toppra's tolerances) within the scaled limits
    slow = time_parameterize(panda, panda_answer, vel_scale=0.5, acc_scale=0.25)
    assert slow.duration == pytest.approx(
        2 * time_parameterize(panda, panda_answer).duration, rel=3e-3
    )
    assert np.allclose(slow.velocity_limits, 0.5 * panda.velocity_limits)
    rv, ra = limit_ratios(slow, 1000.0)
    assert rv <= 1 + TOL and ra <= 1 + TOL
    with pytest.raises(ValueError, match="vel_scale"):
        time_parameterize(panda, panda_answer, vel_scale=1.5)


# ----------------------------------------------------------------------------------------------
# the certificate covers the executed curve


def test_certificate_covers_the_executed_curve(floor, floor_traj, panda, panda_traj):
    for scene, traj in ((floor, floor_traj), (panda, panda_traj)):
        cert = traj.certificate
        assert traj.certified and cert.certified
        assert cert.num_pieces == len(traj.curve.pieces) == len(cert.pieces)
        assert [c.length for c in cert.pieces] == pytest.approx(
            [p.length for p in traj.curve.pieces]
        )
        assert cert.length == pytest.approx(traj.length)
        # every executed position is a point of the certified curve...
        smp = traj.sample(1000.0)
        s = traj.path_position(smp.times)
        assert np.all(np.diff(s) >= 0)
        assert np.allclose(smp.positions, traj.curve.evaluate(s), atol=1e-12)
        # ...and the certificate says it again as its own proof (same verdict, recomputed)
        assert certify_curve(scene, traj.curve).certified
        # an independent probe at 1 kHz finds no collision
        assert scene.is_valid_batch(smp.positions).all()
    assert DiscJudge(floor).clearance(floor_traj.positions(10_000.0)).min() > 0
    assert floor_traj.blends.blended >= 3


def test_blend_into_an_obstacle_shrinks(floor):
    # the largest blend over the wall's top dips into it (the curve certificate tests check
    # that); the fallback halves it, certifies the half and the motion rounds the corner
    judge = DiscJudge(floor)
    raw = time_parameterize(floor, PEAK, certify=False)
    assert raw.certificate is None and not raw.certified
    assert judge.clearance(raw.positions(1000.0)).min() < 0  # what an uncertified blend does
    traj = time_parameterize(floor, PEAK)
    assert traj.certified and traj.blends.blended == 1 and traj.blends.shrunk == 1
    assert traj.curve.blends[1] == pytest.approx(0.5 * max_blends(PEAK)[1])
    assert judge.clearance(traj.positions(1000.0)).min() > 0
    assert traj.blends.rounds == 2 and len(traj.laws) == 1  # no stop in between


def test_blend_that_never_certifies_stops_at_the_exact_corner(floor):
    traj = time_parameterize(floor, PEAK, max_shrinks=0)
    assert traj.certified and traj.blends.blended == 0 and traj.blends.stopped == 1
    assert len(traj.laws) == 2  # two rest-to-rest sections
    t_corner = traj.laws[0].duration
    assert np.allclose(traj.position(t_corner), PEAK[1], atol=1e-12)
    assert np.all(np.abs(traj.velocity(t_corner)) < 1e-12)
    assert traj.curve.stops == pytest.approx([0.0, np.linalg.norm(PEAK[1] - PEAK[0]), traj.length])
    assert DiscJudge(floor).clearance(traj.positions(1000.0)).min() > 0
    # a shrunk blend is faster than the stop
    assert time_parameterize(floor, PEAK).duration < traj.duration


def test_uncertified_path_is_refused(floor):
    W = np.array([[4.0, 1.0], [6.0, 1.0]])  # through the wall x ∈ [4.9, 5.1]
    with pytest.raises(CertificationError, match="segment 0") as err:
        time_parameterize(floor, W)
    assert err.value.segment == 0 and not err.value.certificate.certified
    assert time_parameterize(floor, W, certify=False).duration > 0


def test_padding_is_kept_by_the_whole_trajectory(floor, floor_traj):
    pad = 0.1
    traj = time_parameterize(floor, floor_traj.curve.waypoints, padding=pad)
    assert traj.certified and traj.certificate.padding == pad
    assert DiscJudge(floor).clearance(traj.positions(1000.0)).min() >= pad - 1e-4
    with pytest.raises(CertificationError):
        time_parameterize(floor, floor_traj.curve.waypoints, padding=0.5)


_judge = DiscJudge(load_scene("floorplan2d"))


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    start=st.tuples(st.floats(0.3, 9.7), st.floats(0.3, 9.7)),
    steps=st.lists(st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)), min_size=2, max_size=4),
    blend=st.floats(0.05, 0.5),
    mode=st.sampled_from(["global", "directional"]),
)
def test_property_no_certified_trajectory_collides(floor, start, steps, blend, mode):
    """Random walks that certify: their timed trajectories never collide (1 kHz, analytic)."""
    W = np.cumsum(np.vstack([start, steps]), axis=0)
    assume(np.all((W > 0.0) & (W < 10.0)))
    assume(np.all(np.linalg.norm(np.diff(W, axis=0), axis=1) > 0.05))
    assume(certify_path(floor, W, mode=mode).certified)
    traj = time_parameterize(floor, W, blend=blend, mode=mode, gridpoints=200)
    assert traj.certified
    assert _judge.clearance(traj.positions(1000.0)).min() > 0
    rv, ra = limit_ratios(traj, 1000.0)
    assert rv <= 1 + TOL and ra <= 1 + TOL


# ----------------------------------------------------------------------------------------------
# inputs and exports


def test_time_parameterize_takes_an_ompl_path(floor, floor_traj):
    from ompl_gcscert.certify.validators import make_setup
    from ompl_gcscert.planners.ompl_io import path_from_waypoints

    ss = make_setup(floor)
    W = floor_traj.curve.waypoints
    path = path_from_waypoints(ss.getSpaceInformation(), W)
    assert np.array_equal(answer_waypoints(floor, path), W)
    traj = time_parameterize(floor, path)
    assert traj.duration == pytest.approx(floor_traj.duration, rel=1e-12)
    # repeated waypoints are dropped, a single waypoint is a trajectory of zero duration
    assert len(answer_waypoints(floor, np.vstack([W[:2], W[1:]]))) == len(W)
    still = time_parameterize(floor, W[:1])
    assert still.duration == 0.0 and np.array_equal(still.position(0.3), W[0])
    with pytest.raises(ValueError, match="shape"):
        time_parameterize(floor, np.zeros((3, 3)))


def test_a_sampling_arm_goes_through_the_same_door(floor):
    # RRTConnect with the certificate as its motion validator: the solved SimpleSetup itself
    from ompl_gcscert.certify.validators import make_setup
    from ompl_gcscert.ompl import ob, og, ou

    ou.RNG.setSeed(3)
    ss = make_setup(floor)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    a, b = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
    for i, (x, y) in enumerate(zip(floor.named("start"), floor.named("goal"))):
        a[i], b[i] = float(x), float(y)
    ss.setStartAndGoalStates(a, b)
    assert ss.solve(5.0) and ss.haveExactSolutionPath()
    traj = time_parameterize(floor, ss)
    assert traj.certified and np.allclose(traj.position(traj.duration), floor.named("goal"))
    assert DiscJudge(floor).clearance(traj.positions(1000.0)).min() > 0


def test_json_round_trip_is_exact(tmp_path, panda_traj):
    path = panda_traj.save(tmp_path / "t.json", rate=50.0)
    data = json.loads(path.read_text())
    assert data["certified"] and data["joint_names"] == list(panda_traj.joint_names)
    back = Trajectory.from_json(path)
    assert back.duration == panda_traj.duration and back.certified
    t = np.linspace(0, back.duration, 777)
    for f in ("position", "velocity", "acceleration"):
        assert np.array_equal(getattr(back, f)(t), getattr(panda_traj, f)(t)), f
    smp = TrajectorySamples.from_dict(data["samples"])
    assert data["samples"]["rate"] == 50.0
    assert np.array_equal(smp.positions, panda_traj.sample(50.0).positions)
    with pytest.raises(ValueError, match="format"):
        Trajectory.from_dict({"format": "other"})


def test_csv_round_trip(tmp_path, panda_traj):
    path = panda_traj.save(tmp_path / "t.csv", rate=200.0)
    head = path.read_text().splitlines()[0].split(",")
    assert head[0] == "time" and head[1] == "panda_joint1" and head[-1] == "panda_joint7.acc"
    back = TrajectorySamples.from_csv(path)
    smp = panda_traj.sample(200.0)
    assert back.joint_names == smp.joint_names
    for f in ("times", "positions", "velocities", "accelerations"):
        assert np.array_equal(getattr(back, f), getattr(smp, f)), f
    assert np.allclose(np.diff(back.times)[:-1], 1 / 200.0)
    with pytest.raises(ValueError, match="json or .csv"):
        panda_traj.save(tmp_path / "t.yaml")


def test_joint_trajectory_mapping(panda, panda_traj):
    msg = panda_traj.to_joint_trajectory(rate=100.0, frame_id="panda_link0")
    assert set(msg) == {"header", "joint_names", "points"}
    assert msg["header"]["frame_id"] == "panda_link0"
    assert msg["joint_names"] == panda.joint_names
    times = panda_traj.times(100.0)
    assert len(msg["points"]) == len(times)
    prev = -1
    for p, t in zip(msg["points"], times):
        assert set(p) == {"positions", "velocities", "accelerations", "effort", "time_from_start"}
        assert len(p["positions"]) == len(p["velocities"]) == len(p["accelerations"]) == panda.dim
        d = p["time_from_start"]
        assert isinstance(d["sec"], int) and 0 <= d["nanosec"] < 1_000_000_000
        ns = d["sec"] * 1_000_000_000 + d["nanosec"]
        assert abs(ns - t * 1e9) <= 0.5 and ns > prev
        prev = ns
    assert msg["points"][0]["velocities"] == [0.0] * panda.dim
    assert msg["points"][-1]["positions"] == pytest.approx(panda_traj.curve.waypoints[-1].tolist())
    json.dumps(msg)  # plain data


def test_curve_structure_is_what_the_fallback_reports(floor, floor_traj):
    curve = floor_traj.curve
    assert isinstance(curve, BlendedCurve) and curve.num_blends == floor_traj.blends.blended
    arcs = [p for p in curve.pieces if isinstance(p, Arc)]
    assert len(arcs) == curve.num_blends
    for i, k in curve.arc_of_vertex.items():
        assert curve.pieces[k].corner == pytest.approx(curve.waypoints[i])
    assert repr(floor_traj).startswith("Trajectory(floorplan2d")


def test_replay_plays_a_trajectory_in_real_time(tmp_path, floor, floor_traj):
    import re

    from ompl_gcscert.viz.replay import write_replay

    W = floor_traj.curve.waypoints
    res = write_replay(floor, {"timed": floor_traj, "polyline": W}, tmp_path / "r.html", fps=20.0)
    T = floor_traj.duration
    assert res.frames == math.ceil(T * 20.0) + 1
    assert res.colliding_frames == {"timed": 0, "polyline": 0}
    text = (tmp_path / "r.html").read_text()
    found = re.search(r'id="replay-data" type="application/json">(.*?)</script>', text, re.DOTALL)
    data = json.loads(found[1])
    assert data["timed"] and data["fps"] == 20.0 and data["frames"] == res.frames
    timed, poly = data["views"]
    assert timed["duration"] == pytest.approx(T, abs=1e-4) and poly["duration"] is None
    # frame k shows the trajectory at k / fps seconds
    k = res.frames // 3
    assert timed["s"][k] == pytest.approx(floor_traj.path_position(k / 20.0), abs=1e-5)


# ----------------------------------------------------------------------------------------------
# the command line


def test_plan_writes_a_trajectory(tmp_path):
    out = tmp_path / "traj.csv"
    code = "from ompl_gcscert.cli import run; run()"
    res = subprocess.run(
        [sys.executable, "-c", code, "plan", "floorplan2d", "start", "goal"]
        + ["--trajectory", str(out), "--time", "5"],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert (
        "trajectory:" in res.stdout
        and "limits at 1 kHz" in res.stdout
        and "respected" in res.stdout
    )
    smp = TrajectorySamples.from_csv(out)
    assert smp.joint_names == ("x", "y") and smp.times[0] == 0.0
    assert np.allclose(smp.positions[0], [1.0, 1.0]) and np.allclose(smp.positions[-1], [9.0, 9.0])
    bad = subprocess.run(
        [sys.executable, "-c", code, "plan", "floorplan2d", "start", "goal"]
        + ["--trajectory", str(tmp_path / "t.txt")],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert bad.returncode == 2 and ".json or .csv" in bad.stderr
