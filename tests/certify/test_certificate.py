"""The continuous clearance certificate and the independent judge (ompl_gcscert.certify.certificate).

Soundness is the claim that matters: no certified segment may touch an obstacle anywhere. It is
checked by dense boolean probes through the scene's own ``is_valid_batch`` and, on the disc
scene, by an analytic judge that does not use coal at all. ``test_unsound_chain_is_caught`` shows
that these checks fail when the certificate is made unsound.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from disc_judge import DiscJudge
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ompl_gcscert.certify.certificate import (
    PHI_MIN,
    binding_stride,
    certify_path,
    certify_segment,
    paper_ball_chain,
    verify_path,
)
from ompl_gcscert.scene import DISTANCE_MARGIN, Scene, load_scene

MODES = ("global", "directional")
PROBES = 10_000


# ----------------------------------------------------------------------------------------------
# helpers: an analytic judge for the disc scene, segment generators, dense probes


def probe_points(a: np.ndarray, b: np.ndarray, n: int = PROBES) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n + 1)  # n + 1 points: t = 0.5 is one of them
    return a[None] + t[:, None] * (b - a)[None]


def random_segments(scene: Scene, n: int, rng: np.random.Generator, max_len: float) -> list:
    lo, hi = scene.bounds
    out = []
    while len(out) < n:
        a = rng.uniform(lo, hi)
        u = rng.normal(size=scene.dim)
        b = np.clip(a + rng.uniform(0.02, 1.0) * max_len * u / np.linalg.norm(u), lo, hi)
        if scene.is_valid(a) and scene.is_valid(b):
            out.append((a, b))
    return out


def grazing_segments(
    scene: Scene,
    n: int,
    rng: np.random.Generator,
    max_len: float,
    depth: float = 5e-3,
    tangent: bool = True,
):
    """Chords with valid endpoints through points whose clearance is within ±depth of contact.

    A point p near contact is found by bisection on φ along a ray from a valid to an invalid
    configuration. With ``tangent`` the chord runs along the level set of φ at p (a random
    direction orthogonal to the finite-difference gradient, tilted by ~1 %), so it hugs the
    obstacle: some chords stay clear by a hair and some dip in (those must not be certified).
    Otherwise its direction is random and most chords cut into the obstacle.
    """
    lo, hi = scene.bounds
    out = []
    while len(out) < n:
        a, c = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if not scene.is_valid(a) or scene.is_valid(c):
            continue
        target = rng.uniform(-depth, depth)
        if scene.clearance(a) <= target:
            continue
        t0, t1 = 0.0, 1.0  # φ(t0) > target ≥ φ(t1) (c is in collision: φ ≤ 0)
        for _ in range(25):
            tm = 0.5 * (t0 + t1)
            if scene.clearance(a + tm * (c - a)) > target:
                t0 = tm
            else:
                t1 = tm
        p = a + t0 * (c - a)
        g = None
        if tangent:
            h = 1e-5
            phi = scene.clearance(p)
            g = np.array([(scene.clearance(p + h * e) - phi) / h for e in np.eye(scene.dim)])
            norm = np.linalg.norm(g)
            g = g / norm if norm > 0 else None
        for _ in range(20):
            u = rng.normal(size=scene.dim)
            if g is not None:
                u -= (u @ g) * g
                u = u / np.linalg.norm(u) + rng.normal(0.0, 0.01) * g
            u /= np.linalg.norm(u)
            half = rng.uniform(0.05, 1.0) * max_len / 2
            q0, q1 = p - half * u, p + half * u
            inside = np.all(q0 >= lo) and np.all(q0 <= hi) and np.all(q1 >= lo) and np.all(q1 <= hi)
            if inside and scene.is_valid(q0) and scene.is_valid(q1):
                out.append((q0, q1))
                break
    return out


def check_soundness(scene: Scene, segments: list, modes=MODES, judge: DiscJudge | None = None):
    """Certify every segment in each mode; probe each certified one at 10^4 points.

    Returns per-mode counts and the list of (mode, index) of certified segments that collide.
    """
    certified = {m: [] for m in modes}
    queries = {m: [] for m in modes}
    for i, (a, b) in enumerate(segments):
        for m in modes:
            c = certify_segment(scene, a, b, mode=m)
            queries[m].append(c.queries)
            if c.certified:
                certified[m].append(i)
    bad = []
    for i in sorted(set().union(*certified.values())):
        Q = probe_points(*segments[i])
        ok = scene.is_valid_batch(Q, check=False)
        if judge is not None:
            ok &= judge.clearance(Q) > 0
        if not ok.all():
            bad.extend((m, i) for m in modes if i in certified[m])
    return certified, queries, bad


# ----------------------------------------------------------------------------------------------
# hand-checked numbers


def test_hand_checked_free_segment(floor):
    # (1, 1) -> (3, 1): clearance 0.8 m all along (south wall and west wall both 0.8 away)
    a, b = np.array([1.0, 1.0]), np.array([3.0, 1.0])
    phi = 0.8 - DISTANCE_MARGIN
    L = math.sqrt(2.0)
    # global, anchored, plain chain: a (frontier 0.8/√2 = 0.566 m), b (frontier 2 - 0.566 =
    # 1.434 m), then a-chain points 0.566 → 1.131 and 1.131 → 1.697 > 1.434: 4 queries
    c = certify_segment(floor, a, b, mode="global", lookahead=0.0)
    assert c.certified and c.queries == 4 and c.reason == "certified"
    assert c.min_clearance == pytest.approx(phi, abs=1e-6)
    assert c.min_stride == pytest.approx(phi / L, abs=1e-6)
    assert c.length == pytest.approx(2.0) and c.last_valid_t == 1.0 and c.failure_t is None
    # a_only: 0, 0.566, 1.131, 1.697 (→ 2.263 > 2), then b itself: 5 queries
    assert certify_segment(floor, a, b, mode="global", ends="a_only", lookahead=0.0).queries == 5
    # look-ahead 0.7: after a and b the next query goes to 0.566 + min(0.7 · 0.566, half the
    # gap 0.434) = 0.962 m, whose ball [0.396, 1.528] joins both: 3 queries
    c = certify_segment(floor, a, b, mode="global")
    assert c.certified and c.queries == 3
    assert certify_segment(floor, a, b, mode="global", ends="a_only").queries == 4
    # directional along x: every pair's rate is |u_x| + |u_y| = 1, stride 0.8 m:
    # a (→ 0.8), b (→ 1.2), 0.8 (→ 1.6 > 1.2): 3 queries; a_only: 0, 0.8, 1.6 (→ 2.4), b: 4
    c = certify_segment(floor, a, b, lookahead=0.0)
    assert c.certified and c.queries == 3 and c.mode == "directional"
    assert c.min_stride == pytest.approx(phi, abs=1e-6)
    assert certify_segment(floor, a, b, ends="a_only", lookahead=0.0).queries == 4
    assert certify_segment(floor, a, b, ends="alternate", lookahead=0.0).queries == 3
    # look-ahead: a (→ 0.8), b (→ 1.2), 0.8 + min(0.56, 0.2) = 1.0 (ball [0.2, 1.8]): 3
    assert certify_segment(floor, a, b).queries == 3
    with pytest.raises(ValueError, match="lookahead"):
        certify_segment(floor, a, b, lookahead=-1.0)


def test_hand_checked_wall_hit(floor):
    # (4, 1) -> (6, 1) runs into the wall x ∈ [4.9, 5.1]: contact when the disc centre is at 4.7
    a, b = np.array([4.0, 1.0]), np.array([6.0, 1.0])
    c = certify_segment(floor, a, b, mode="global", lookahead=0.0)
    assert not c.certified and c.reason == "stall"
    # the global chain converges geometrically on 4.7 and stalls once φ < φ_min
    x = c.failure_q[0]
    assert 4.7 - PHI_MIN <= x <= 4.7
    assert c.failure_t == pytest.approx((x - 4.0) / 2.0)
    assert c.failure_clearance == pytest.approx(4.7 - x - DISTANCE_MARGIN, abs=1e-6)
    assert 0 < c.failure_clearance < PHI_MIN
    assert 0 < c.last_valid_t < c.failure_t  # the previous point of the chain from a
    # directional: one stride of 0.7 m lands on the contact point itself
    c = certify_segment(floor, a, b, lookahead=0.0)
    assert not c.certified and c.reason in ("stall", "collision")
    assert c.failure_q[0] == pytest.approx(4.7 - DISTANCE_MARGIN, abs=1e-6)
    assert abs(c.failure_clearance) < 1e-6
    assert c.last_valid_t == 0.0
    assert c.queries == 4  # a, b, the contact point, and φ there for the report
    # with the look-ahead the third query lands beyond the contact, inside the wall's reach:
    # a proven collision, reported where it was found (a at 0 m is all the chain proved)
    for mode in ("global", "directional"):
        c = certify_segment(floor, a, b, mode=mode)
        assert not c.certified and c.reason == "collision" and c.queries == 3
        assert 4.7 < c.failure_q[0] < 5.3 and c.failure_clearance < 0
        assert c.last_valid_t == 0.0


def test_stall_rule(floor):
    # sliding parallel to the south wall (y = 0) at clearance h: global needs φ ≥ φ_min;
    # directional needs a stride ≥ φ_min / L, and along x the stride is h / 1
    L = floor.lipschitz
    for h, global_ok, directional_ok in [
        (1.5e-3, False, True),  # 1.5 mm: below φ_min, but the stride 1.5 mm > 2 mm / √2
        (1.0e-3, False, False),  # 1.0 mm < 1.41 mm
        (2.5e-3, True, True),
    ]:
        a, b = np.array([1.0, 0.2 + h]), np.array([3.0, 0.2 + h])
        g, d = certify_segment(floor, a, b, mode="global"), certify_segment(floor, a, b)
        assert g.certified is global_ok, h
        assert d.certified is directional_ok, h
        if not g.certified:
            assert g.failure_t == 0.0 and g.reason == "stall" and g.last_valid_t == 0.0
        if not d.certified:
            assert d.failure_t == 0.0 and d.min_stride < PHI_MIN / L
    # every directional stall is a global stall at the same point: φ < φ_min there
    rng = np.random.default_rng(7)
    for a, b in grazing_segments(floor, 40, rng, 3.0):
        d = certify_segment(floor, a, b)
        if not d.certified:
            assert d.failure_clearance < PHI_MIN


def test_global_certificate_keeps_half_phi_min_margin(floor):
    # between two chain points φ ≥ φ_min / 2: check it with the analytic clearance
    judge = DiscJudge(floor)
    rng = np.random.default_rng(11)
    n = 0
    for a, b in grazing_segments(floor, 150, rng, 3.0, depth=2e-2):
        if certify_segment(floor, a, b, mode="global").certified:
            n += 1
            assert judge.clearance(probe_points(a, b, 2000)).min() >= PHI_MIN / 2 - 1e-4
    assert n > 10


def test_binding_stride_matches_public_directional_stride(klink, panda):
    # binding_stride uses Scene.min_distance_ratio; keep it identical to directional_stride
    rng = np.random.default_rng(3)
    for s in (klink, panda):
        lo, hi = s.bounds
        for _ in range(30):
            q = rng.uniform(lo, hi)
            u = rng.normal(size=s.dim)
            u /= np.linalg.norm(u)
            w = np.maximum(s.pair_reaches @ np.abs(u), 1e-12)
            stride, d = binding_stride(s, q, w)
            assert stride == pytest.approx(s.directional_stride(q, u), abs=1e-6)  # GJK tolerance
            if stride > 0:
                # the binding pair's distance is one of the pair distances and ≥ φ
                assert d >= s.clearance(q) - 1e-6
                assert np.min(np.abs(s.pair_distances(q) - d)) < 1e-6


# ----------------------------------------------------------------------------------------------
# soundness


def test_soundness_floorplan_thousands_analytic(floor):
    """2000 segments, half of them grazing: the analytic judge at 10^4 points, both modes."""
    judge = DiscJudge(floor)
    rng = np.random.default_rng(0)
    segs = random_segments(floor, 1000, rng, 4.0) + grazing_segments(
        floor, 1000, rng, 3.0, depth=1e-2
    )
    n_cert = {m: 0 for m in MODES}
    for a, b in segs:
        certified = [m for m in MODES if certify_segment(floor, a, b, mode=m).certified]
        for m in certified:
            n_cert[m] += 1
        if certified:
            assert judge.clearance(probe_points(a, b)).min() > 0, (certified, a, b)
    assert min(n_cert.values()) > 800
    assert max(n_cert.values()) < len(segs) - 200  # the grazing set holds colliding chords


def test_soundness_floorplan_grazing_is_valid_batch(floor):
    rng = np.random.default_rng(1)
    segs = grazing_segments(floor, 100, rng, 3.0, depth=5e-3)
    certified, _, bad = check_soundness(floor, segs, judge=DiscJudge(floor))
    assert bad == []
    assert all(len(v) > 15 for v in certified.values())


def test_soundness_klink(klink):
    rng = np.random.default_rng(2)
    segs = random_segments(klink, 25, rng, 1.0) + grazing_segments(klink, 40, rng, 1.0)
    certified, _, bad = check_soundness(klink, segs)
    assert bad == []
    assert all(len(v) > 20 for v in certified.values())


def test_soundness_panda_shelf(panda):
    rng = np.random.default_rng(3)
    segs = random_segments(panda, 3, rng, 1.0) + grazing_segments(panda, 12, rng, 1.0, depth=1e-2)
    certified, _, bad = check_soundness(panda, segs)
    assert bad == []
    assert all(len(v) >= 3 for v in certified.values())


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, n, max_len",
    [("floorplan2d", 2000, 3.0), ("klink", 1000, 1.0), ("panda_shelf", 300, 0.6)],
)
def test_soundness_many(name, n, max_len):
    s = load_scene(name)
    rng = np.random.default_rng(100)
    segs = random_segments(s, n // 2, rng, max_len) + grazing_segments(s, n // 2, rng, max_len)
    _, _, bad = check_soundness(s, segs, judge=DiscJudge(s) if s.dim == 2 else None)
    assert bad == []


def test_unsound_chain_is_caught(floor, monkeypatch):
    """The checks above can fail: with L and the reaches divided by 4 they find collisions."""
    rng = np.random.default_rng(4)
    segs = grazing_segments(floor, 100, rng, 3.0, depth=1e-2)
    judge = DiscJudge(floor)
    monkeypatch.setattr(floor, "lipschitz", floor.lipschitz / 4)
    monkeypatch.setattr(floor, "pair_reaches", floor.pair_reaches / 4)
    monkeypatch.setattr(floor, "geometry_reaches", floor.geometry_reaches / 4)  # piece_rates'
    caught = {}
    for i, (a, b) in enumerate(segs):
        for m in MODES:
            if m in caught or not certify_segment(floor, a, b, mode=m).certified:
                continue
            if judge.clearance(probe_points(a, b)).min() <= 0:
                caught[m] = i
        if len(caught) == len(MODES):
            break
    assert set(caught) == set(MODES)
    _, _, bad = check_soundness(floor, [segs[i] for i in caught.values()], judge=judge)
    assert {m for m, _ in bad} == set(MODES)


_obstacle_boxes = DiscJudge(load_scene("floorplan2d"))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    box=st.integers(0, len(_obstacle_boxes.lo) - 1),
    side=st.floats(0.0, 1.0),
    offset=st.floats(-0.01, 0.02),
    tilt=st.floats(-0.1, 0.1),
    half=st.floats(0.01, 1.5),
    mode=st.sampled_from(MODES),
)
def test_property_no_certified_floorplan_segment_collides(
    floor, box, side, offset, tilt, half, mode
):
    """Chords through a point at ``offset`` from an obstacle's inflated boundary, ``tilt`` rad off
    its tangent."""
    judge = DiscJudge(floor)
    lo, hi = judge.lo[box], judge.hi[box]
    # a point on the boundary of the box footprint inflated by radius + offset
    per = 2 * (hi - lo).sum()
    s = side * per
    w, h = hi - lo
    if s < w:
        p = np.array([lo[0] + s, lo[1]])
    elif s < w + h:
        p = np.array([hi[0], lo[1] + s - w])
    elif s < 2 * w + h:
        p = np.array([hi[0] - (s - w - h), hi[1]])
    else:
        p = np.array([lo[0], hi[1] - (s - 2 * w - h)])
    centre = 0.5 * (lo + hi)
    outward = np.sign(p - centre) * (np.isclose(p, lo) | np.isclose(p, hi))
    outward = outward / max(np.linalg.norm(outward), 1e-12)
    p = p + (judge.radius + offset) * outward
    tangent = np.array([-outward[1], outward[0]])
    u = math.cos(tilt) * tangent + math.sin(tilt) * outward
    a, b = p - half * u, p + half * u
    blo, bhi = floor.bounds
    assume(np.all(a >= blo) and np.all(a <= bhi) and np.all(b >= blo) and np.all(b <= bhi))
    assume(floor.is_valid(a) and floor.is_valid(b))
    c = certify_segment(floor, a, b, mode=mode)
    if c.certified:
        Q = probe_points(a, b)
        assert judge.clearance(Q).min() > 0
        assert floor.is_valid_batch(Q[::5], check=False).all()
    else:
        assert c.failure_clearance < PHI_MIN
        assert 0.0 <= c.failure_t <= 1.0
        assert c.failure_q == pytest.approx(a + c.failure_t * (b - a))
        if c.reason == "collision":
            # φ ≤ 0 as reported, i.e. true clearance ≤ the oracle's safety margin
            assert judge.clearance(c.failure_q[None])[0] <= DISTANCE_MARGIN + 1e-6


# ----------------------------------------------------------------------------------------------
# directional vs global


def test_directional_uses_fewer_queries(klink, panda):
    # the two stride rules compared on the plain chain (the look-ahead helps both)
    rng = np.random.default_rng(5)
    for s, goal in ((klink, 2.0), (panda, 2.0)):
        segs = random_segments(s, 40 if s is klink else 25, rng, 1.0)
        res = {m: [certify_segment(s, a, b, mode=m, lookahead=0.0) for a, b in segs] for m in MODES}
        both = [
            i
            for i in range(len(segs))
            if res["global"][i].certified and res["directional"][i].certified
        ]
        assert len(both) > len(segs) // 2
        qg = sum(res["global"][i].queries for i in both)
        qd = sum(res["directional"][i].queries for i in both)
        assert qg / qd >= goal, (s.name, qg, qd)


def test_lookahead_saves_queries_on_certified_segments(panda):
    rng = np.random.default_rng(12)
    segs = random_segments(panda, 30, rng, 1.0)
    plain = [certify_segment(panda, a, b, lookahead=0.0) for a, b in segs]
    ahead = [certify_segment(panda, a, b) for a, b in segs]
    both = [i for i in range(len(segs)) if plain[i].certified and ahead[i].certified]
    assert len(both) > len(segs) // 2
    assert sum(ahead[i].queries for i in both) <= 0.85 * sum(plain[i].queries for i in both)
    lo, hi = panda.bounds
    for (a, b), c in zip(segs, ahead):
        if c.certified:  # dense probes agree (clipped: the last probe may round past a bound)
            Q = np.clip(probe_points(a, b, 2000), lo, hi)
            assert panda.is_valid_batch(Q, check=False).all()


def test_rates_at_the_query_save_queries(panda):
    """Rates bounded at each query (the default) against the constant rates: the same segments
    certified or more, fewer queries on those both certify."""
    rng = np.random.default_rng(13)
    segs = random_segments(panda, 30, rng, 1.0)
    const = [certify_segment(panda, a, b, local_rates=False) for a, b in segs]
    local = [certify_segment(panda, a, b) for a, b in segs]
    assert all(c.certified <= l.certified for c, l in zip(const, local))
    both = [i for i in range(len(segs)) if const[i].certified]
    assert len(both) > len(segs) // 2
    assert sum(local[i].queries for i in both) <= 0.9 * sum(const[i].queries for i in both)


def test_memo_changes_only_the_query_count(klink, panda):
    """Segments that share endpoints (a star and a polyline): with a ConfigurationMemo every
    verdict, failure point and clearance is the one without it, padded or not, and the shared
    endpoints cost fewer queries."""
    from ompl_gcscert.scene.rates import ConfigurationMemo

    rng = np.random.default_rng(14)
    for s in (klink, panda):
        lo, hi = s.bounds
        Q = rng.uniform(lo, hi, (60, s.dim))
        Q = Q[s.is_valid_batch(Q)][:9]
        hub = Q[0]
        segs = [(hub, q) for q in Q[1:]] + [(q, hub) for q in Q[1:]] + list(itertools.pairwise(Q))
        for padding in (0.0, 0.01):
            memo = ConfigurationMemo(capacity=4)  # small: entries are dropped and queried again
            plain = [certify_segment(s, a, b, padding=padding) for a, b in segs]
            kept = [certify_segment(s, a, b, padding=padding, memo=memo) for a, b in segs]
            for p, k in zip(plain, kept):
                # equal up to GJK's warm starts (the memo changes which pairs are computed when)
                assert (p.certified, p.reason) == (k.certified, k.reason)
                assert k.last_valid_t == pytest.approx(p.last_valid_t, abs=1e-9)
                assert (k.failure_t is None) == (p.failure_t is None)
                if p.failure_t is not None:
                    assert k.failure_t == pytest.approx(p.failure_t, abs=1e-9)
                assert k.min_clearance == pytest.approx(p.min_clearance, abs=1e-9, nan_ok=True)
                assert k.queries <= p.queries
            assert sum(k.queries for k in kept) < sum(p.queries for p in plain)
            assert len(memo) <= 4


def test_directional_pads_with_L(klink):
    rng = np.random.default_rng(8)
    for a, b in random_segments(klink, 20, rng, 1.0):
        c1 = certify_segment(klink, a, b)
        if c1.certified:
            break
    c2 = certify_segment(klink, a, b, L=2 * klink.lipschitz)
    assert c1.certified and c2.certified and c2.queries > c1.queries
    assert c2.min_stride == pytest.approx(c1.min_stride / 2, rel=0.2)


# ----------------------------------------------------------------------------------------------
# inputs, paths, the judge


def test_bad_inputs_raise(floor):
    a, b = [1.0, 1.0], [3.0, 1.0]
    with pytest.raises(ValueError, match="Lipschitz"):
        certify_segment(floor, a, b, L=0.5 * floor.lipschitz)
    with pytest.raises(ValueError, match="mode"):
        certify_segment(floor, a, b, mode="fast")
    with pytest.raises(ValueError, match="ends"):
        certify_segment(floor, a, b, ends="both")
    with pytest.raises(ValueError, match="phi_min"):
        certify_segment(floor, a, b, phi_min=0.0)
    with pytest.raises(ValueError, match="shape"):
        certify_segment(floor, [1.0, 1.0, 1.0], b)
    with pytest.raises(ValueError, match="NaN"):
        certify_segment(floor, [math.nan, 1.0], b)
    with pytest.raises(ValueError, match="waypoints"):
        certify_path(floor, np.zeros((3, 3)))


def test_out_of_bounds_and_degenerate_segments(floor):
    c = certify_segment(floor, [1.0, 1.0], [11.0, 1.0])
    assert not c.certified and c.reason == "out_of_bounds" and c.failure_t == 1.0 and c.queries == 0
    c = certify_segment(floor, [2.5, 2.5], [2.5, 2.5])
    assert c.certified and c.queries == 1 and c.length == 0.0
    c = certify_segment(floor, [5.0, 1.0], [5.0, 1.0])  # inside a wall
    assert not c.certified and c.reason == "collision" and c.failure_clearance < 0


def test_certify_path(floor):
    W = np.array([[1.0, 1.0], [3.0, 1.0], [4.0, 1.0], [6.0, 1.0], [6.0, 3.0], [7.0, 4.0]])
    p = certify_path(floor, W)
    assert not p.certified and p.first_failure == 2 and len(p.segments) == 3 and p.num_segments == 5
    assert p.queries == sum(s.queries for s in p.segments)
    full = certify_path(floor, W, stop_at_first=False)
    assert len(full.segments) == 5 and full.first_failure == 2 and full.failing_segments == (2,)
    ok = certify_path(floor, W[:2], mode="global")  # 3 queries with the look-ahead (see above)
    assert ok.certified and ok.queries == 3 and ok.min_clearance == pytest.approx(0.8, abs=1e-4)
    single = certify_path(floor, W[:1])
    assert single.certified and single.num_segments == 0


def test_ball_chain_hand_checked(floor):
    # at (2.5, 2.5) the nearest walls are mid_v_south (x = 4.9) and mid_h_west (y = 4.9):
    # clearance 4.9 - 2.5 - 0.2 = 2.2 m, L = sqrt(2), so the first ball has radius 2.2 / sqrt(2)
    W = np.array([[2.5, 2.5], [2.5, 0.6]])
    balls, covered = paper_ball_chain(floor, W)
    assert floor.lipschitz == pytest.approx(math.sqrt(2))
    assert balls[0].clearance == pytest.approx(2.2, abs=1e-4)
    assert balls[0].radius == pytest.approx(2.2 / math.sqrt(2), abs=1e-4)
    assert covered
    # a chain: each next centre sits on the previous ball's rim, and the last ball reaches b
    for b0, b1 in itertools.pairwise(balls):
        assert np.linalg.norm(b1.center - b0.center) == pytest.approx(b0.radius, rel=1e-9)
    assert np.linalg.norm(W[1] - balls[-1].center) <= balls[-1].radius + 1e-12
    # the union covers the segment, and every ball is collision-free: probe its rim
    C = np.array([bl.center for bl in balls])
    R = np.array([bl.radius for bl in balls])
    for q in W[0] + np.linspace(0, 1, 400)[:, None] * (W[1] - W[0]):
        assert np.any(np.linalg.norm(C - q, axis=1) <= R + 1e-12)
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    for bl in balls:
        rim = bl.center + 0.999 * bl.radius * np.column_stack([np.cos(ang), np.sin(ang)])
        rim = rim[np.all((rim >= 0) & (rim <= 10), axis=1)]
        assert floor.is_valid_batch(rim).all()


def test_ball_chain_stalls_below_phi_min(floor):
    # above the south wall φ(2.5, y) = y - 0.2 m (less the 1e-5 m margin), L = sqrt(2): from
    # y = 2.5 the chain queries y = 2.5, 0.944, 0.418, 0.264; with a floor of 0.2 m the last
    # query (φ = 0.064 m) stalls before the chain reaches y = 0.22
    W = np.array([[2.5, 2.5], [2.5, 0.22]])
    balls, covered = paper_ball_chain(floor, W, phi_min=0.2)
    assert not covered
    assert [bl.center[1] for bl in balls] == pytest.approx([2.5, 0.9444, 0.4180, 0.2639], abs=1e-4)
    assert [bl.clearance for bl in balls] == pytest.approx([2.2, 0.7444, 0.2180, 0.0639], abs=1e-4)
    assert paper_ball_chain(floor, W)[1]  # with the default floor (2 mm) the same segment is covered
    # through the wall at y = 5: the first segment stalls (φ < PHI_MIN) before the wall; the
    # second, free one is still walked and covered by the balls after the stall
    W = np.array([[1.5, 4.0], [1.5, 6.0], [2.5, 6.0]])
    assert not paper_ball_chain(floor, W[:2])[1]
    balls, covered = paper_ball_chain(floor, W)
    stall = next(i for i, bl in enumerate(balls) if bl.clearance < PHI_MIN)
    assert not covered and balls[stall].center[1] < 4.7
    assert all(bl.clearance >= PHI_MIN for k, bl in enumerate(balls) if k != stall)
    assert np.allclose(balls[stall + 1].center, W[1])
    assert np.linalg.norm(W[2] - balls[-1].center) <= balls[-1].radius + 1e-12
    # a single waypoint is one ball; an L below the scene's proven bound is refused
    one, ok = paper_ball_chain(floor, W[0])
    assert ok and len(one) == 1 and one[0].radius == pytest.approx(0.7 / math.sqrt(2), abs=1e-4)
    with pytest.raises(ValueError, match="Lipschitz"):
        paper_ball_chain(floor, W, L=1.0)


def test_verify_path_depth_profile(floor):
    # through the wall x ∈ [4.9, 5.1]: the disc (r = 0.2) collides for x ∈ (4.7, 5.3) and its
    # penetration is 0.3 − |x − 5| m, deepest (0.3 m) at x = 5
    W = np.array([[4.0, 1.0], [6.0, 1.0], [6.0, 3.0]])
    v = verify_path(floor, W, probes=4001)
    assert not v.certified and not v.probes_clean
    assert not v.certificate.certified and v.certificate.failing_segments == (0,)
    spacing = 4.0 / 4000
    assert v.colliding_fraction == pytest.approx(0.6 / 4.0, abs=2 * spacing / 4.0)
    assert v.longest_colliding_share == pytest.approx(v.colliding_fraction)
    ((s0, s1),) = v.collision_intervals
    assert s0 == pytest.approx(0.7, abs=2 * spacing) and s1 == pytest.approx(1.3, abs=2 * spacing)
    assert v.colliding_segments == (0,)
    assert v.max_penetration == pytest.approx(0.3, abs=1e-3)
    assert v.max_penetration_mm == pytest.approx(300, abs=1)
    x = 4.0 + v.depth_profile[:, 0]
    assert np.allclose(v.depth_profile[:, 1], 0.3 - np.abs(x - 5.0), atol=1e-3)
    assert v.colliding_probes == len(v.depth_profile) and v.out_of_bounds_probes == 0
    assert v.depth_profile_mm[:, 1].max() == pytest.approx(300, abs=1)
    assert "max_penetration" in v.summary()


def test_verify_path_two_stretches_and_clean_path(floor):
    W = np.array([[4.0, 1.0], [6.0, 1.0], [6.0, 3.0], [4.0, 3.0]])  # through the wall twice
    v = verify_path(floor, W)
    assert len(v.collision_intervals) == 2 and v.colliding_segments == (0, 2)
    assert v.colliding_fraction == pytest.approx(1.2 / 6.0, abs=0.01)
    assert v.longest_colliding_share == pytest.approx(0.6 / 6.0, abs=0.01)
    clean = verify_path(floor, np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 3.0]]))
    assert clean.certified and clean.probes_clean and clean.max_penetration == 0.0
    assert clean.collision_intervals == () and clean.queries > 0 and clean.probes >= 2000
    assert clean.length == pytest.approx(4.0)
    judged = verify_path(floor, np.array([[1.0, 1.0], [3.0, 1.0]]), certify=False)
    assert judged.certificate is None and judged.probes_clean and not judged.certified


def test_verify_path_catches_what_the_certificate_cannot_judge(floor):
    # a collision exactly at a waypoint is probed even when the spacing would step over it
    W = np.array([[4.5, 1.0], [5.0, 1.0], [5.5, 1.0]])
    v = verify_path(floor, W, probes=2)
    assert v.colliding_probes >= 1 and v.colliding_segments == (0, 1)
    with pytest.raises(ValueError, match="probes"):
        verify_path(floor, W, probes=1)


# ----------------------------------------------------------------------------------------------
# safety margin (padding)


@pytest.mark.parametrize("padding", [0.02, 0.1])
def test_padding_keeps_clearance_along_accepted_floorplan_segments(floor, padding):
    """The analytic judge at 10^4 points: accepted segments keep clearance >= padding, both modes;
    padding rejects chords that a collision-only certificate accepts."""
    judge = DiscJudge(floor)
    rng = np.random.default_rng(11)
    segs = random_segments(floor, 300, rng, 4.0) + grazing_segments(floor, 300, rng, 3.0, depth=padding)
    accepted = {m: 0 for m in MODES}
    only_without = 0
    for a, b in segs:
        for m in MODES:
            c = certify_segment(floor, a, b, mode=m, padding=padding)
            if c.certified:
                accepted[m] += 1
                assert judge.clearance(probe_points(a, b)).min() >= padding - 1e-9, (m, a, b)
            elif certify_segment(floor, a, b, mode=m).certified:
                only_without += 1
                assert c.reason in ("margin", "stall"), c.reason
    assert min(accepted.values()) > 100
    assert only_without > 20


def test_padding_keeps_exact_pair_distances_on_klink(klink):
    """Coal's exact all-pairs clearance at 2000 points of every accepted segment: >= padding."""
    padding = 0.01
    rng = np.random.default_rng(12)
    segs = random_segments(klink, 25, rng, 1.0) + grazing_segments(klink, 25, rng, 1.0, depth=padding)
    n = 0
    for a, b in segs:
        for m in MODES:
            if certify_segment(klink, a, b, mode=m, padding=padding).certified:
                n += 1
                Q = probe_points(a, b, 2000)
                assert min(klink.clearance_exact(q, check=False) for q in Q) >= padding - 1e-6, (m, a, b)
    assert n > 20


def test_padding_is_checked_and_reported(floor):
    a, b = np.array([1.0, 1.0]), np.array([1.0, 4.0])
    with pytest.raises(ValueError, match="padding"):
        certify_segment(floor, a, b, padding=-0.1)
    with pytest.raises(ValueError, match="padding"):
        certify_segment(floor, a, b, padding=math.nan)
    phi = floor.clearance(a)
    c = certify_segment(floor, a, b, padding=phi + 0.05)  # a itself is closer than the margin
    assert not c.certified and c.reason == "margin" and c.failure_t == 0.0
    v = verify_path(floor, np.array([a, b]), padding=phi + 0.05)
    assert not v.certified and v.margin_probes > 0 and v.colliding_probes == 0
    assert verify_path(floor, np.array([a, b])).certified
