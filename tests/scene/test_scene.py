"""The scene loader and the collision oracle: the facts every certificate rests on."""

from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from ompl_gcscert.scene import DISTANCE_MARGIN, Scene, estimate_lipschitz, load_scene, scenes_dir

SCENES = ["floorplan2d", "klink", "panda_shelf", "bimanual_shelf"]
GJK_TOL = 1e-6  # coal's default GJK tolerance: two runs may differ by this much


@pytest.fixture(scope="module", params=SCENES)
def scene(request) -> Scene:
    return load_scene(request.param)


def _random(scene: Scene, n: int, seed: int = 0) -> np.ndarray:
    lo, hi = scene.bounds
    return np.random.default_rng(seed).uniform(lo, hi, (n, scene.dim))


def test_scenes_load_with_expected_dimensions():
    dims = {name: load_scene(name).dim for name in SCENES}
    assert dims == {"floorplan2d": 2, "klink": 7, "panda_shelf": 7, "bimanual_shelf": 14}
    for k in (2, 3, 5, 10, 14):
        s = load_scene("klink", k=k)
        assert s.dim == k
        assert load_scene(f"klink:k={k}").dim == k


def test_bimanual_is_one_model_with_prefixed_names():
    s = load_scene("bimanual_shelf")
    assert all(n.startswith(("left_", "right_")) for n in s.joint_names)
    assert len({n for n in s.joint_names}) == 14
    names = {g.name for g in s.geometries}
    assert any(n.startswith("left_panda_link") for n in names)
    assert any(n.startswith("right_panda_link") for n in names)
    # arm-arm pairs are checked; static-static and same-link pairs are not
    kinds = [(s.geometries[a], s.geometries[b]) for a, b in s.pairs]
    assert any(ga.name.startswith("left") and gb.name.startswith("right") for ga, gb in kinds)
    assert not any(ga.joint == 0 and gb.joint == 0 for ga, gb in kinds)
    assert not any(ga.joint == gb.joint for ga, gb in kinds)


def test_srdf_filters_pairs():
    s = load_scene("panda_shelf")
    pairs = {frozenset((s.geometries[a].name, s.geometries[b].name)) for a, b in s.pairs}
    # panda.srdf disables these (touching by design, or never in reach)
    for a, b in [("panda_link5_0", "panda_link7_0"), ("panda_hand_0", "panda_link3_0"), ("panda_link1_0", "panda_link3_0")]:
        assert frozenset((a, b)) not in pairs
    # and leaves these to be checked
    assert frozenset(("panda_link1_0", "panda_link6_0")) in pairs
    assert frozenset(("panda_hand_0", "board_mid")) in pairs
    assert frozenset(("panda_link0_0", "floor")) not in pairs  # static-static


def test_named_configurations_are_valid(scene):
    assert scene.named_configurations, "every shipped scene names some configurations"
    for name, q in scene.named_configurations.items():
        assert scene.is_valid(q), name
        assert scene.clearance(q) > 0, name


def test_culled_clearance_is_exact_and_never_larger(scene):
    n = 400 if scene.dim > 7 else 1500
    Q = _random(scene, n, seed=1)
    fast = scene.clearance_batch(Q)
    exact = np.array([scene.clearance_exact(q) for q in Q])
    assert np.all(fast <= exact + 2 * GJK_TOL), np.max(fast - exact)
    free = exact > 0
    assert free.any()
    # in free space the culled value is the exact minimum, not merely a bound
    np.testing.assert_allclose(fast[free], exact[free], atol=2 * GJK_TOL)
    assert np.all(fast[~free] <= 2 * GJK_TOL)


def test_validity_agrees_with_clearance_sign(scene):
    Q = _random(scene, 500, seed=2)
    valid = scene.is_valid_batch(Q)
    clear = scene.clearance_batch(Q)
    decided = np.abs(clear) > 1e-4  # touching contacts may go either way
    assert np.array_equal(valid[decided], clear[decided] > 0)
    assert 0 < valid.mean() < 1


def _rect_distance(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    gap = np.maximum(lo - p, 0) + np.maximum(p - hi, 0)
    return float(np.linalg.norm(gap))


def test_floorplan_clearance_matches_geometry():
    s = load_scene("floorplan2d")
    rects = [(g.points.min(axis=0)[:2], g.points.max(axis=0)[:2]) for g in s.geometries if g.kind == "obstacle"]
    Q = _random(s, 2000, seed=3)
    truth = np.array([min(_rect_distance(q, lo, hi) for lo, hi in rects) - 0.2 for q in Q])
    free = truth > 1e-3
    got = s.clearance_batch(Q[free])
    assert np.all(got <= truth[free]), "the oracle must never claim more clearance than there is"
    np.testing.assert_allclose(got, truth[free], atol=DISTANCE_MARGIN + 1e-5)


def _world_axis_and_origin(scene: Scene, data, joint: int) -> tuple[np.ndarray, np.ndarray, bool]:
    J = pin.getJointJacobian(scene.model, data, joint, pin.WORLD)[:, scene.model.joints[joint].idx_v]
    lin, ang = np.asarray(J[:3]), np.asarray(J[3:])
    origin = np.asarray(data.oMi[joint].translation)
    if np.linalg.norm(ang) < 1e-9:
        return lin / np.linalg.norm(lin), origin, True
    return ang / np.linalg.norm(ang), origin, False


@pytest.mark.parametrize("name", ["klink", "panda_shelf", "bimanual_shelf"])
def test_reaches_bound_every_observed_distance(name):
    s = load_scene(name)
    model, data = s.model, s.model.createData()
    worst_ratio = 0.0
    for q in _random(s, 300, seed=4):
        pin.computeJointJacobians(model, data, q)
        for g, info in enumerate(s.geometries):
            if info.joint == 0:
                continue
            M = data.oMi[info.joint]
            pts = info.points @ np.asarray(M.rotation).T + np.asarray(M.translation)
            j = info.joint
            while j != 0:
                axis, origin, prismatic = _world_axis_and_origin(s, data, j)
                iq = model.joints[j].idx_q
                if not prismatic:
                    rel = pts - origin
                    dist = np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1).max() + info.pad
                    r = s.geometry_reaches[g, iq]
                    assert dist <= r + 1e-9, (info.name, s.joint_names[iq], dist, r)
                    worst_ratio = max(worst_ratio, dist / r)
                j = model.parents[j]
    assert worst_ratio > 0.5, "reach bounds should not be absurdly loose"


def test_lipschitz_bound_dominates_measured_rate(scene, capsys):
    measured = estimate_lipschitz(scene, 600 if scene.dim > 7 else 1500, rng=np.random.default_rng(5))
    assert measured > 0
    assert measured <= scene.lipschitz
    with capsys.disabled():
        print(f"\n{scene.name}: L = {scene.lipschitz:.3f}, measured {measured:.3f}, safety x{scene.lipschitz / measured:.2f}")


def test_directional_stride_is_sound_and_not_shorter(scene):
    rng = np.random.default_rng(6)
    Q = _random(scene, 300, seed=6)
    Q = Q[scene.is_valid_batch(Q)][:80]
    lo, hi = scene.bounds
    for q in Q:
        u = rng.normal(size=scene.dim)
        u /= np.linalg.norm(u)
        s = scene.directional_stride(q, u)
        phi = scene.clearance(q)
        assert s >= phi / scene.lipschitz - 1e-12
        # every probe inside the proven stride is free (clipped to the bounds)
        ts = np.linspace(0, s, 60, endpoint=False)
        probes = np.clip(q + np.outer(ts, u), lo, hi)
        assert scene.is_valid_batch(probes).all()


@pytest.mark.parametrize("slack", [0.0, 0.5, 0.9])
def test_piece_rates_bound_every_pair_distance(scene, slack):
    """The rates at the configuration (scene/rates.py) prove each pair's stride: along it the
    pair stays ``offset`` apart, with the offset at a share of its distance (a tight test of
    each pair's rate, not only of the binding one); the minimum equals min_stride's (culling)
    and is never below the constant rates' stride."""
    rng = np.random.default_rng(11)
    Q = _random(scene, 200, seed=11)
    Q = Q[scene.is_valid_batch(Q)][:12]
    lo, hi = scene.bounds
    used = 0.0
    for q in Q:
        u = rng.normal(size=scene.dim)
        u /= np.linalg.norm(u)
        rates = scene.piece_rates(np.abs(u))
        d0 = scene.pair_distances(q)
        offset = slack * np.maximum(d0, 0.0)
        st = scene.pair_strides(q, rates, offset=offset)
        assert np.all(st > 0)
        if slack == 0.0:
            s, _k, _d = scene.min_stride(q, rates)
            assert s == pytest.approx(st.min(), abs=1e-6)
            assert s >= scene.min_distance_ratio(q, rates.const)[0] - 1e-9
        for p in rng.choice(len(st), min(12, len(st)), replace=False):
            for t in (-1.0, -0.6, 0.3, 0.8, 0.999):
                qt = q + t * st[p] * u
                if np.any(qt < lo) or np.any(qt > hi):
                    continue
                dt = scene.pair_distances(qt, check=False)[p]
                assert dt >= offset[p] - 1e-6
                used = max(used, (d0[p] - dt) / (d0[p] - offset[p]))
    assert used > 0.3  # the strides are not so short that the test proves nothing


def test_attached_object_is_part_of_the_robot(tmp_path):
    base = scenes_dir() / "panda_shelf.toml"
    text = base.read_text()
    with_bottle = text.replace(
        "[named_configurations]",
        '[[attached]]\nname = "bottle"\nlink = "panda_hand"\nshape = "cylinder"\nradius = 0.035\n'
        "length = 0.22\nxyz = [0.0, 0.0, 0.16]\n\n[named_configurations]",
    )
    path = tmp_path / "panda_bottle.toml"
    path.write_text(with_bottle)
    plain, bottle = load_scene(base), load_scene(path)
    assert bottle.num_pairs > plain.num_pairs
    assert np.all(bottle.joint_reaches >= plain.joint_reaches - 1e-12)
    assert bottle.joint_reaches[0] > plain.joint_reaches[0] + 0.05
    Q = _random(plain, 400, seed=7)
    cp, cb = plain.clearance_batch(Q), bottle.clearance_batch(Q)
    assert np.all(cb <= cp + 2 * GJK_TOL)  # more geometry never adds clearance
    assert np.any(cb < cp - 1e-3)


@pytest.mark.parametrize(
    "q, msg",
    [
        (np.zeros(3), "shape"),
        (np.array([np.nan, 1.0]), "NaN"),
        (np.array([11.0, 1.0]), "outside its bounds"),
    ],
)
def test_bad_configurations_raise_clear_errors(q, msg):
    s = load_scene("floorplan2d")
    with pytest.raises(ValueError, match=msg):
        s.clearance(q)
    with pytest.raises(ValueError, match=msg):
        s.check_configuration(q)


def test_is_valid_is_false_outside_bounds_and_raises_on_garbage():
    s = load_scene("floorplan2d")
    assert not s.is_valid(np.array([11.0, 5.0]))
    with pytest.raises(ValueError):
        s.is_valid(np.array([np.inf, 5.0]))
    with pytest.raises(ValueError):
        s.is_valid_batch(np.zeros((3, 5)))


def test_unknown_named_configuration():
    with pytest.raises(ValueError, match="known"):
        load_scene("floorplan2d").named("nowhere")


BAD_SCENES = {
    "malformed TOML": ("name = 'x'\n[[robot]\n", ValueError),
    "at least one": ("name = 'x'\n", ValueError),
    "URDF not found": ("[[robot]]\nurdf = 'missing.urdf'\n", FileNotFoundError),
    "unknown generated": ("[[robot]]\nurdf = 'generated:teapot'\n", ValueError),
    "shape must be": (
        "[[robot]]\nurdf = 'generated:disc'\n[[obstacle]]\nshape = 'torus'\n",
        ValueError,
    ),
    "mesh not found": (
        "[[robot]]\nurdf = 'generated:disc'\n[[obstacle]]\nshape = 'mesh'\npath = 'nope.stl'\n",
        FileNotFoundError,
    ),
    "box sizes": (
        "[[robot]]\nurdf = 'generated:disc'\n[[obstacle]]\nshape = 'box'\nsize = [1, -1, 1]\n",
        ValueError,
    ),
    "outside the joint bounds": (
        "[[robot]]\nurdf = 'generated:disc'\n[[obstacle]]\nshape = 'sphere'\nradius = 0.1\n"
        "[named_configurations]\nfar = [20.0, 1.0]\n",
        ValueError,
    ),
    "must be 2 finite": (
        "[[robot]]\nurdf = 'generated:disc'\n[[obstacle]]\nshape = 'sphere'\nradius = 0.1\n"
        "[named_configurations]\nshort = [1.0]\n",
        ValueError,
    ),
    "locked joint": (
        "[[robot]]\nurdf = 'generated:disc'\nlocked = { z = 1.0 }\n[[obstacle]]\nshape = 'sphere'\nradius = 0.1\n",
        ValueError,
    ),
    "attached to unknown link": (
        "[[robot]]\nurdf = 'generated:disc'\n[[obstacle]]\nshape = 'sphere'\nradius = 0.1\n"
        "[[attached]]\nlink = 'hand'\nshape = 'sphere'\nradius = 0.1\n",
        ValueError,
    ),
}


@pytest.mark.parametrize("msg", sorted(BAD_SCENES))
def test_bad_scene_files_raise_clear_errors(tmp_path, msg):
    text, exc = BAD_SCENES[msg]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(exc, match=msg):
        load_scene(path)


def test_unknown_scene_lists_shipped_ones():
    with pytest.raises(FileNotFoundError, match="floorplan2d"):
        load_scene("no_such_scene")
    with pytest.raises(ValueError, match="outside"):
        load_scene("klink", k=20)
    with pytest.raises(ValueError, match="unknown scene parameter"):
        load_scene("klink", links=3)


def test_scene_pickles_for_process_pools():
    s = load_scene("klink", k=5)
    s2 = pickle.loads(pickle.dumps(s))
    assert s2.dim == 5 and s2.geometry_hash == s.geometry_hash
    q = _random(s, 1)[0]
    assert s2.clearance(q) == pytest.approx(s.clearance(q), abs=1e-9)


def test_geometry_hash_tracks_collision_geometry(tmp_path):
    base = scenes_dir() / "floorplan2d.toml"
    a = load_scene(base)
    renamed = tmp_path / "renamed.toml"
    renamed.write_text(base.read_text().replace("room_sw = [2.5, 2.5]", "room_sw = [2.4, 2.5]"))
    moved = tmp_path / "moved.toml"
    moved.write_text(base.read_text().replace("xyz = [7.5, 2.5, 0.0]", "xyz = [7.4, 2.5, 0.0]"))
    assert load_scene(renamed).geometry_hash == a.geometry_hash  # named configs decide no collision
    assert load_scene(moved).geometry_hash != a.geometry_hash
    assert load_scene("klink", k=3).geometry_hash != load_scene("klink", k=4).geometry_hash


def test_counters_count_queries():
    s = load_scene("floorplan2d")
    s.counters.reset()
    q = np.array([1.0, 1.0])
    s.is_valid(q)
    s.clearance(q)
    s.clearance(q)
    snap = s.counters.snapshot()
    assert snap["valid_checks"] == 1 and snap["clearance_queries"] == 2
    assert 1 <= snap["pair_distances"] <= 2 * s.num_pairs


def test_ompl_module_imports_and_exits_cleanly():
    code = "import ompl_gcscert.ompl as m; from ompl_gcscert.ompl import ob, og, ot, ou; print(og.RRTConnect)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "RRTConnect" in res.stdout


@pytest.mark.parametrize("name", ["panda_shelf", "bimanual_shelf"])
def test_broadphase_check_equals_all_pairs_check(name):
    s = load_scene(name)
    Q = _random(s, 1500, seed=8)
    fast = s.is_valid_batch(Q)
    naive = np.array(
        [not pin.computeCollisions(s.model, s.data, s.geom_model, s.geom_data, q, False) for q in Q]
    )
    assert np.array_equal(fast, naive)
    assert 0.1 < fast.mean() < 0.95


def test_package_import_limits_blas_to_one_thread():
    code = (
        "import ompl_gcscert, ctypes\n"
        "paths = sorted({l.split()[-1] for l in open('/proc/self/maps') if 'openblas' in l.lower() and '.so' in l})\n"
        "n = []\n"
        "for p in paths:\n"
        "    lib = ctypes.CDLL(p)\n"
        "    for s in ('scipy_openblas_get_num_threads64_', 'openblas_get_num_threads64_', 'openblas_get_num_threads'):\n"
        "        f = getattr(lib, s, None)\n"
        "        if f is not None:\n"
        "            n.append(f()); break\n"
        "print(n)\n"
    )
    import os

    env = {k: v for k, v in os.environ.items() if k != "GCSCERT_BLAS_THREADS"}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert res.returncode == 0, res.stderr
    counts = eval(res.stdout.strip())  # noqa: S307 - our own printed list
    assert counts and all(c == 1 for c in counts)
