"""The certificate on curves (ompl_gcscert.certify.curve) and the pieces it certifies.

Same discipline as the segment certificate's tests: no certified piece may touch an obstacle
anywhere. Certified arcs are probed densely by the scene's own ``is_valid_batch`` and, on the
disc scene, by an analytic judge without coal. ``test_unsound_speed_bounds_are_caught`` shows
that these checks fail when a piece's speed bounds lie. The pieces' own promises (unit speed,
speed bounds, hull) are checked against dense samples, since the proof rests on them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from disc_judge import DiscJudge
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ompl_gcscert import certify_curve
from ompl_gcscert.certify.certificate import PHI_MIN, certify_path, certify_segment
from ompl_gcscert.certify.curve import CurveCertificate, CurvePiece, certify_piece
from ompl_gcscert.scene import DISTANCE_MARGIN, Scene, load_scene
from ompl_gcscert.trajectory.curve import Arc, BlendedCurve, Line, max_blends

MODES = ("global", "directional")
PROBES = 10_000


def dense(piece, n: int = PROBES) -> np.ndarray:
    return piece.evaluate(np.linspace(0.0, piece.length, n + 1))


def random_unit(rng: np.random.Generator, dim: int) -> np.ndarray:
    u = rng.normal(size=dim)
    return u / np.linalg.norm(u)


# ----------------------------------------------------------------------------------------------
# the pieces keep the promises the proof rests on


@pytest.mark.parametrize("dim", [2, 3, 7, 14])
def test_arc_keeps_its_promises(dim):
    rng = np.random.default_rng(dim)
    n_checked = 0
    while n_checked < 40:
        u1, u2 = random_unit(rng, dim), random_unit(rng, dim)
        if not 0.01 < math.acos(np.clip(u1 @ u2, -1, 1)) < math.pi - 0.01:
            continue
        corner = rng.normal(size=dim)
        arc = Arc(corner, u1, u2, float(rng.uniform(0.01, 2.0)))
        n_checked += 1
        assert isinstance(arc, CurvePiece)
        assert np.allclose(arc.point(0.0), arc.start, atol=1e-12)
        assert np.allclose(arc.point(1.0), arc.end, atol=1e-12)
        assert np.allclose(arc.start, corner - arc.delta * u1) and np.allclose(
            arc.end, corner + arc.delta * u2
        )
        sig = np.linspace(0.0, arc.length, 4001)
        P, D1, D2 = arc.evaluate(sig), arc.evaluate(sig, 1), arc.evaluate(sig, 2)
        # unit speed and the tangents of the two segments at the ends (a C¹ blend)
        assert np.allclose(np.linalg.norm(D1, axis=1), 1.0, atol=1e-12)
        assert np.allclose(D1[0], u1, atol=1e-12) and np.allclose(D1[-1], u2, atol=1e-12)
        assert np.allclose(np.linalg.norm(D2, axis=1), 1.0 / arc.radius, rtol=1e-12)
        h = sig[1] - sig[0]
        assert np.allclose((P[2:] - P[:-2]) / (2 * h), D1[1:-1], atol=1e-5)
        # |point(t) - point(t0)| ≤ length |t - t0|
        t = rng.uniform(0, 1, 200)
        t0 = rng.uniform(0, 1, 200)
        gap = np.linalg.norm([arc.point(a) - arc.point(b) for a, b in zip(t, t0)], axis=1)
        assert np.all(gap <= arc.length * np.abs(t - t0) * (1 + 1e-12) + 1e-15)
        # speed bounds hold, and are tight (the maximum of |c_i'| over the arc)
        m = np.abs(D1).max(axis=0)
        assert np.all(m <= arc.speed_bounds() + 1e-12)
        assert np.allclose(m, arc.speed_bounds(), atol=1e-5)
        # the arc lies in the triangle start, corner, end: barycentric weights >= 0
        T = arc.hull()
        B = np.column_stack([T[0] - T[1], T[2] - T[1]])
        lam, *_ = np.linalg.lstsq(B, (P - T[1]).T, rcond=None)
        assert np.allclose(B @ lam, (P - T[1]).T, atol=1e-9)
        assert lam.min() >= -1e-9 and (1 - lam.sum(axis=0)).min() >= -1e-9
        # the deviation is the distance from the corner to the arc's midpoint
        assert np.linalg.norm(arc.point(0.5) - corner) == pytest.approx(arc.deviation, rel=1e-9)


def test_line_is_the_segment_certificate(floor, panda):
    rng = np.random.default_rng(3)
    for s in (floor, panda):
        lo, hi = s.bounds
        for _ in range(8):
            a = rng.uniform(lo, hi)
            b = np.clip(a + 0.5 * random_unit(rng, s.dim), lo, hi)
            line = Line(a, b)
            assert np.allclose(line.speed_bounds(), np.abs(b - a) / np.linalg.norm(b - a))
            for mode in MODES:
                c, ref = certify_piece(s, line, mode=mode), certify_segment(s, a, b, mode=mode)
                for key in (
                    "certified",
                    "queries",
                    "reason",
                    "failure_t",
                    "last_valid_t",
                    "length",
                ):
                    assert getattr(c, key) == getattr(ref, key), key
                assert c.min_clearance == pytest.approx(ref.min_clearance, abs=1e-6, nan_ok=True)


# ----------------------------------------------------------------------------------------------
# hand-checked numbers


def test_hand_checked_arc(floor):
    # the quarter circle of radius 0.5 about (1.5, 1.5) from (1.5, 1.0) to (2.0, 1.5), length
    # π/4: nearest obstacle the south wall (y ≤ 0), so φ = y − 0.2 (disc radius) − margin, 0.8 m
    # at the start and 1.3 m at the end. Global: the start's ball (radius 0.8/√2 = 0.566 of
    # arc length) and the end's (1.3/√2 = 0.919 > π/4) overlap at once: 2 queries.
    arc = Arc.at_corner([1.0, 1.0], [2.0, 1.0], [2.0, 3.0], 0.5)
    assert arc.radius == pytest.approx(0.5) and arc.length == pytest.approx(math.pi / 4)
    assert np.allclose(arc.center, [1.5, 1.5]) and np.allclose(arc.speed_bounds(), [1.0, 1.0])
    phi = 0.8 - DISTANCE_MARGIN
    for mode in MODES:
        c = certify_piece(floor, arc, mode=mode, lookahead=0.0)
        assert c.certified and c.queries == 2 and c.reason == "certified"
        assert c.min_clearance == pytest.approx(phi, abs=1e-6)
        # directional: the disc's pairs have reaches (1, 1), so Σ r_i max|c_i'| = 2 > √2 = |r|:
        # the Cauchy-Schwarz cap keeps the stride at φ/√2, the global one
        assert c.min_stride == pytest.approx(phi / math.sqrt(2), abs=1e-6)
    cert = certify_curve(floor, [arc, Line(arc.end, [2.0, 3.0])])
    assert isinstance(cert, CurveCertificate) and cert.certified and cert.num_pieces == 2
    assert cert.queries == sum(p.queries for p in cert.pieces) and cert.first_failure is None
    assert cert.length == pytest.approx(math.pi / 4 + 1.5)
    assert cert.min_clearance == pytest.approx(phi, abs=1e-6)


def test_blend_that_cuts_into_an_obstacle_is_rejected(floor):
    # up over the south wall's top (x ∈ [4.9, 5.1], y ≤ 2: in C-space y ≤ 2.2) and down again:
    # both segments clear its corners by 3 cm, the corner (5, 2.6) clears it by 0.4 m, but the
    # largest blend dips 0.52 m below the corner, to y = 2.08, into the wall
    W = np.array([[4.0, 1.0], [5.0, 2.6], [6.0, 1.0]])
    judge = DiscJudge(floor)
    poly = certify_curve(floor, BlendedCurve(W))
    assert poly.certified and poly.num_pieces == 2
    assert poly.queries == certify_path(floor, W).queries  # straight pieces: the same chains
    curve = BlendedCurve(W, max_blends(W))
    (arc,) = [p for p in curve.pieces if isinstance(p, Arc)]
    assert arc.deviation == pytest.approx(0.523, abs=1e-3)
    assert judge.clearance(dense(arc)).min() < -0.1  # the blend really collides
    for mode in MODES:
        cert = certify_curve(floor, curve, mode=mode)
        assert not cert.certified and cert.failing_pieces == (1,) and cert.first_failure == 1
        assert cert.pieces[1].reason in ("collision", "stall")
        assert cert.pieces[0].certified and cert.pieces[2].certified
        stop = certify_curve(floor, curve, mode=mode, stop_at_first=True)
        assert len(stop.pieces) == 2 and stop.num_pieces == 3 and not stop.certified
    # a quarter of that blend stays clear: certified, and the judge agrees
    small = BlendedCurve(W, max_blends(W) / 4)
    assert certify_curve(floor, small).certified
    assert judge.clearance(small.evaluate(np.linspace(0, small.length, PROBES))).min() > 0


def test_curve_through_an_obstacle_is_rejected(floor):
    # an arc across the pillar (x, y ∈ [7, 8] x [2, 3])
    arc = Arc.at_corner([6.0, 2.5], [7.5, 2.5], [7.5, 4.0], 1.0)
    assert DiscJudge(floor).clearance(dense(arc)).min() < 0
    for mode in MODES:
        c = certify_piece(floor, arc, mode=mode)
        assert not c.certified and c.reason in ("collision", "stall")
        assert c.failure_clearance < PHI_MIN
        assert c.failure_q == pytest.approx(arc.point(c.failure_t))


def test_out_of_bounds_and_bad_inputs(floor):
    c = certify_piece(floor, Line([9.5, 5.0], [10.5, 5.0]))
    assert not c.certified and c.reason == "out_of_bounds" and c.failure_t == 1.0 and c.queries == 0
    # a corner outside the bounds: the hull leaves them even though both ends are inside
    arc = Arc.at_corner([9.5, 4.0], [10.2, 5.0], [9.5, 6.0], 0.5)
    assert np.all(arc.start <= 10.0) and np.all(arc.end <= 10.0)
    c = certify_piece(floor, arc)
    assert c.reason == "out_of_bounds" and c.queries == 0
    with pytest.raises(ValueError, match="padding"):
        certify_curve(floor, [Line([1.0, 1.0], [2.0, 1.0])], padding=-1.0)
    with pytest.raises(ValueError, match="Lipschitz"):
        certify_curve(floor, [Line([1.0, 1.0], [2.0, 1.0])], L=0.1)
    with pytest.raises(TypeError, match="lacks"):
        certify_curve(floor, [np.zeros(2)])
    with pytest.raises(ValueError, match="no blend"):
        Arc([1.0, 1.0], [1.0, 0.0], [1.0, 0.0], 0.1)  # no turn


# ----------------------------------------------------------------------------------------------
# soundness


_boxes = DiscJudge(load_scene("floorplan2d"))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    box=st.integers(0, len(_boxes.lo) - 1),
    side=st.floats(0.0, 1.0),
    offset=st.floats(-0.01, 0.03),
    heading=st.floats(0.0, 2 * math.pi),
    turn=st.floats(0.05, 3.0),
    sign=st.sampled_from([-1.0, 1.0]),
    delta=st.floats(0.005, 1.0),
    mode=st.sampled_from(MODES),
)
def test_property_no_certified_floorplan_arc_collides(
    floor, box, side, offset, heading, turn, sign, delta, mode
):
    """Arcs with their corner ``offset`` from an inflated obstacle's boundary, turning both ways."""
    judge = _boxes
    lo, hi = judge.lo[box], judge.hi[box]
    per = 2 * (hi - lo).sum()
    s = side * per
    w, h = hi - lo
    if s < w:
        p, out = np.array([lo[0] + s, lo[1]]), np.array([0.0, -1.0])
    elif s < w + h:
        p, out = np.array([hi[0], lo[1] + s - w]), np.array([1.0, 0.0])
    elif s < 2 * w + h:
        p, out = np.array([hi[0] - (s - w - h), hi[1]]), np.array([0.0, 1.0])
    else:
        p, out = np.array([lo[0], hi[1] - (s - 2 * w - h)]), np.array([-1.0, 0.0])
    corner = p + (judge.radius + offset) * out
    u1 = np.array([math.cos(heading), math.sin(heading)])
    a2 = heading + sign * turn
    u2 = np.array([math.cos(a2), math.sin(a2)])
    arc = Arc(corner, u1, u2, delta)
    blo, bhi = floor.bounds
    H = arc.hull()
    assume(np.all(H >= blo) and np.all(H <= bhi))
    c = certify_piece(floor, arc, mode=mode)
    if c.certified:
        Q = dense(arc)
        assert judge.clearance(Q).min() > 0
        assert floor.is_valid_batch(Q[::5], check=False).all()
    else:
        assert c.failure_clearance < PHI_MIN or c.reason == "out_of_bounds"
        if c.reason != "out_of_bounds":
            assert c.failure_q == pytest.approx(arc.point(c.failure_t))


def near_contact_arcs(
    scene: Scene, n: int, rng: np.random.Generator, max_delta: float
) -> list[Arc]:
    """Arcs whose corner is within a few mm of contact, turning in random directions.

    The corner is found by bisection on φ along a ray from a valid to an invalid configuration;
    about half the arcs turn toward the obstacle and dip into it.
    """
    lo, hi = scene.bounds
    out = []
    while len(out) < n:
        a, c = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if not scene.is_valid(a) or scene.is_valid(c):
            continue
        target = rng.uniform(2e-3, 2e-2)
        if scene.clearance(a) <= target:
            continue
        t0, t1 = 0.0, 1.0
        for _ in range(25):
            tm = 0.5 * (t0 + t1)
            if scene.clearance(a + tm * (c - a)) > target:
                t0 = tm
            else:
                t1 = tm
        corner = a + t0 * (c - a)
        for _ in range(20):
            u1, u2 = random_unit(rng, scene.dim), random_unit(rng, scene.dim)
            if not 0.1 < math.acos(np.clip(u1 @ u2, -1, 1)) < 3.0:
                continue
            arc = Arc(corner, u1, u2, float(rng.uniform(0.05, 1.0) * max_delta))
            H = arc.hull()
            if np.all(H >= lo) and np.all(H <= hi):
                out.append(arc)
                break
    return out


def check_soundness(scene: Scene, arcs: list[Arc], judge: DiscJudge | None = None):
    certified = {m: [] for m in MODES}
    for i, arc in enumerate(arcs):
        for m in MODES:
            if certify_piece(scene, arc, mode=m).certified:
                certified[m].append(i)
    bad = []
    for i in sorted(set().union(*certified.values())):
        Q = dense(arcs[i], 2000)
        ok = scene.is_valid_batch(Q, check=False)
        if judge is not None:
            ok &= judge.clearance(Q) > 0
        if not ok.all():
            bad.extend((m, i) for m in MODES if i in certified[m])
    return certified, bad


def test_soundness_klink_arcs(klink):
    arcs = near_contact_arcs(klink, 40, np.random.default_rng(5), 0.5)
    certified, bad = check_soundness(klink, arcs)
    assert bad == []
    assert all(8 <= len(v) < len(arcs) for v in certified.values())


def test_soundness_panda_arcs(panda):
    arcs = near_contact_arcs(panda, 14, np.random.default_rng(6), 0.4)
    certified, bad = check_soundness(panda, arcs)
    assert bad == []
    assert all(3 <= len(v) < len(arcs) for v in certified.values())


@pytest.mark.slow
@pytest.mark.parametrize("name, n, max_delta", [("klink", 400, 0.5), ("panda_shelf", 150, 0.4)])
def test_soundness_many_arcs(name, n, max_delta):
    s = load_scene(name)
    _, bad = check_soundness(s, near_contact_arcs(s, n, np.random.default_rng(100), max_delta))
    assert bad == []


def test_unsound_speed_bounds_are_caught(floor, monkeypatch):
    """The checks above can fail: arcs that claim a tenth of their speed certify collisions."""
    rng = np.random.default_rng(9)
    arcs = near_contact_arcs(floor, 60, rng, 1.0)
    judge = DiscJudge(floor)
    monkeypatch.setattr(Arc, "speed_bounds", lambda self: 0.1 * np.abs(self.u1))
    caught = [
        i
        for i, arc in enumerate(arcs)
        if certify_piece(floor, arc, mode="directional").certified
        and judge.clearance(dense(arc)).min() <= 0
    ]
    assert caught
    _, bad = check_soundness(floor, [arcs[i] for i in caught], judge=judge)
    assert {m for m, _ in bad} == {"directional"}


def test_padding_keeps_the_clearance(floor):
    # every pair keeps `padding` metres along a certified piece: checked with the analytic judge
    judge = DiscJudge(floor)
    arcs = near_contact_arcs(floor, 120, np.random.default_rng(13), 1.0)
    arcs += [
        Arc(a.corner + 0.06 * random_unit(np.random.default_rng(i), 2), a.u1, a.u2, a.delta)
        for i, a in enumerate(arcs)
    ]
    pad = 0.05
    n = 0
    for arc in arcs:
        if np.any(arc.hull() < 0) or np.any(arc.hull() > 10):
            continue
        for mode in MODES:
            c = certify_piece(floor, arc, mode=mode, padding=pad)
            if c.certified:
                n += 1
                assert judge.clearance(dense(arc, 2000)).min() >= pad - 1e-4
                assert certify_piece(floor, arc, mode=mode).certified  # padding only removes
    assert n > 10
