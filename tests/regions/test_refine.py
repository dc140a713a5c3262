"""refine_library: regions cut for obstacles added at run time, everything else kept."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ompl_gcscert import refine_library
from ompl_gcscert.geometry.polytope import HPolytope
from ompl_gcscert.planners.checks import check_planner_inputs
from ompl_gcscert.regions.generator import GeneratorParams
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.regions.refine import (
    ChangeChecker,
    audit_change,
    built_for_scene,
    lineage_partners,
    reconnect_regions,
    screen_regions,
)
from ompl_gcscert.regions.shipped import load_library
from ompl_gcscert.scene import load_scene

CRATE = {"name": "crate", "shape": "box", "size": [0.6, 0.6, 0.5], "xyz": [1.6, 3.4, 0.0]}
#: lighter than the defaults (a test must be quick); the acceptance test is the generator's
FAST = GeneratorParams(num_particles=300, epsilon=0.05)


@pytest.fixture(scope="module")
def world():
    scene = load_scene("floorplan2d")
    lib = RegionLibrary.load(scene.default_library, scene)
    changed = scene.with_obstacles(CRATE)
    refined = refine_library(lib, changed, FAST, samples=1000)
    return scene, lib, changed, refined


def _changed_regions(lib):
    return [i for i, m in enumerate(lib.region_meta) if m.get("refined")]


def test_the_new_obstacle_leaves_the_refined_regions(world):
    scene, lib, changed, refined = world
    touched = _changed_regions(refined)
    assert touched, "the crate invades regions"
    old = [i for i in touched if i < len(lib.regions)]  # added regions fill what these lost
    assert old
    before, _ = audit_change(lib, changed, scene, old, samples=2000)
    after, drawn = audit_change(refined, changed, scene, touched, samples=2000)
    assert before > 0 and drawn == 2000 * len(touched)
    assert after == 0
    info = refined.meta["refined_for"]
    assert (
        info["cut"] + info["regrown"] + info["added"]
        == len(touched)
        <= info["invaded"] + info["added"]
    )
    assert (
        info["from_scene_hash"] == scene.geometry_hash
        and info["scene_hash"] == changed.geometry_hash
    )
    assert info["changes"] == [{"add": [CRATE]}]


def test_unaffected_regions_and_their_interfaces_are_kept_identical(world):
    _, lib, _, refined = world
    touched = set(_changed_regions(refined))
    assert len(refined.regions) == len(lib.regions) + refined.meta["refined_for"]["added"]
    for i, (P, Q) in enumerate(zip(lib.regions, refined.regions)):
        if i not in touched:
            assert np.array_equal(P.A, Q.A) and np.array_equal(P.b, Q.b)
            assert refined.region_meta[i] == lib.region_meta[i]
    old = {(F.u, F.v): F for F in lib.interfaces}
    for F in refined.interfaces:
        if F.u not in touched and F.v not in touched:
            G = old[(F.u, F.v)]
            assert F.kind == G.kind and np.array_equal(F.center, G.center) and F.radius == G.radius
    # only changed pairs were classified again, and the graph is what a full build finds
    full = RegionLibrary(refined.regions, executor=None)
    assert sorted((F.u, F.v, F.kind) for F in refined.interfaces) == sorted(
        (F.u, F.v, F.kind) for F in full.interfaces
    )


def test_cut_regions_shrink_and_keep_their_seed(world):
    _, lib, changed, refined = world
    for i in _changed_regions(refined):
        m = refined.region_meta[i]
        seed = np.asarray(m["seed"])
        if m["refined"] == "added":  # grown inside the region whose loss it fills
            P, Q = lib.regions[m["from_region"]], refined.regions[i]
            assert (
                i >= len(lib.regions)
                and np.array_equal(Q.A[: P.num_rows], P.A)
                and Q.contains(seed)
            )
        elif m["refined"] == "cut":
            P, Q = lib.regions[i], refined.regions[i]
            assert np.array_equal(Q.A[: P.num_rows], P.A) and Q.num_rows > P.num_rows
            if m["containment"] == "seed":
                assert Q.contains(seed)
        else:
            assert m["refined"] == "regrown" and refined.regions[i].contains(seed)
            assert changed.is_valid(seed)


def test_a_refined_library_belongs_to_the_changed_scene(world, tmp_path):
    scene, lib, changed, refined = world
    check_planner_inputs("CertifiedGCS", refined, changed)  # no used_with needed
    with pytest.raises(ValueError, match="geometry hash"):
        check_planner_inputs("CertifiedGCS", refined, scene)
    path = refined.save(tmp_path / "refined.npz")
    again, again_scene = load_library(path)  # the header's scene_changes are replayed
    assert again_scene.geometry_hash == changed.geometry_hash
    assert again.meta["refined_for"]["cut"] == refined.meta["refined_for"]["cut"]
    assert built_for_scene(lib, changed) is scene


def test_an_obstacle_inside_a_wall_changes_nothing(world):
    scene, lib, _, _ = world
    hidden = scene.with_obstacles(
        {"name": "in_wall", "shape": "box", "size": [0.1, 0.1, 0.1], "xyz": [5.0, 1.0, 0.0]}
    )
    screens = screen_regions(lib, hidden, scene, samples=300, params=FAST)
    assert not any(s.invaded for s in screens.values())
    same = refine_library(lib, hidden, FAST, samples=300)
    assert same.meta["refined_for"]["invaded"] == 0
    assert all(np.array_equal(P.A, Q.A) for P, Q in zip(lib.regions, same.regions))
    assert len(same.interfaces) == len(lib.interfaces)


def test_change_checker_counts_only_what_the_change_added(world):
    scene, _, changed, _ = world
    checker = ChangeChecker(changed, scene)
    Q = np.array([[1.6, 3.4], [2.5, 7.5], [4.0, 4.0]])  # in the crate, in the table, free
    assert not scene.is_valid(Q[1]) and scene.is_valid(Q[0])
    assert checker.free(Q).tolist() == [False, True, True]


def test_refine_needs_the_scene_it_was_built_for(world):
    scene, lib, _, _ = world
    other = load_scene("klink", k=2).with_obstacles(
        {"name": "b", "shape": "sphere", "radius": 0.05, "xyz": [0.9, 0.9, 0.0]}
    )
    with pytest.raises(ValueError, match="pass built_for"):
        refine_library(lib, other)
    with pytest.raises(ValueError, match="keep_fraction"):
        refine_library(lib, scene.with_obstacles(CRATE), keep_fraction=2.0)


def _full_change_check(changed, scene, Q):
    """The change-only oracle by two whole-scene checks (what ChangeChecker must equal)."""
    return ~(~changed.is_valid_batch(Q, check=False) & scene.is_valid_batch(Q, check=False))


@pytest.mark.parametrize(
    "tables",
    [
        [{"name": "ball", "shape": "sphere", "radius": 0.12, "xyz": [0.45, 0.0, 0.45]}],
        [
            {"name": "ball", "shape": "sphere", "radius": 0.12, "xyz": [0.45, 0.0, 0.45]},
            {"name": "tool", "shape": "box", "size": [0.04, 0.04, 0.2], "link": "panda_hand"},
        ],
    ],
    ids=["obstacle", "obstacle+attached"],
)
def test_change_checker_asks_only_the_new_pairs_and_agrees_with_whole_scene_checks(tables):
    scene = load_scene("panda_shelf")
    changed = scene.with_obstacles(tables)
    checker = ChangeChecker(changed, scene)
    assert 0 < len(checker.delta.collisionPairs) < len(changed.geom_model.collisionPairs)
    lo, hi = scene.bounds
    Q = np.random.default_rng(3).uniform(lo, hi, (3000, scene.dim))
    want = _full_change_check(changed, scene, Q)
    assert (~want).sum() > 20  # the change hits some of them
    assert np.array_equal(checker.free(Q), want)
    assert checker.checks == len(Q)


def test_change_checker_of_a_removal_finds_nothing():
    scene = load_scene("panda_shelf")
    fewer = scene.without_obstacles(scene.obstacle_names[0])
    checker = ChangeChecker(fewer, scene)
    Q = np.random.default_rng(4).uniform(*scene.bounds, (500, scene.dim))
    assert checker.free(Q).all() and _full_change_check(fewer, scene, Q).all()


def test_reconnect_gives_back_lost_named_configurations_and_lost_links():
    scene = load_scene("floorplan2d")
    lib = RegionLibrary.load(scene.default_library, scene)
    q = scene.named("room_se")
    holders = [int(i) for i in lib.regions_containing(q)]
    assert holders and lib.components.max() == 0

    def tiny(P):  # the region cut down to a small box at its centre: P plus four rows
        c, _ = P.chebyshev()
        box = HPolytope.from_box(c - 0.05, c + 0.05)
        return HPolytope(np.vstack([P.A, box.A]), np.concatenate([P.b, box.b]))

    cut = lib.replace_regions(
        {i: tiny(lib.regions[i]) for i in holders}, shrunk=holders, executor=None
    )
    assert not cut.regions_containing(q).size  # the grasp is in no region
    assert cut.components.max() > 0  # and the graph fell apart
    got = reconnect_regions(lib, cut, scene, scene, FAST, 0, ())
    assert got and {m["reconnects"] for _, m in got} == {"named", "interface"}
    for P, m in got:
        assert lib.regions[m["from_region"]].contains(np.array(P.chebyshev()[0]))
    out = cut.replace_regions({}, added=[P for P, _ in got], added_meta=[m for _, m in got])
    near = [lineage_partners(lib, cut, m["from_region"]) for _, m in got]
    assert all(len(js) < len(cut.regions) for js in near)  # fewer than every region
    given = cut.replace_regions(
        {}, added=[P for P, _ in got], added_meta=[m for _, m in got], added_partners=near
    )
    graph = lambda L: sorted((F.u, F.v, F.kind, F.dim) for F in L.interfaces)  # noqa: E731
    assert graph(given) == graph(out)  # the partners it proves are every one there is
    assert out.regions_containing(q).size
    assert out.components.max() == 0
    assert out.connects(q, scene.named("start"))


def test_reconnect_seeds_a_bridge_off_a_blocked_interface_centre():
    scene = load_scene("floorplan2d")
    lib = RegionLibrary.load(scene.default_library, scene)
    # a region cut down to a small box where no other region reaches: it loses every link
    rng = np.random.default_rng(5)
    for w in range(len(lib.regions)):
        X = lib.regions[w].sample("area", 200, rng)
        alone = X[lib.memberships_batch(X).sum(axis=1) == 1]
        if len(alone):
            c = alone[0]
            break
    box = HPolytope.from_box(c - 0.01, c + 0.01)
    cut = lib.replace_regions(
        {w: HPolytope(np.vstack([lib.regions[w].A, box.A]), np.concatenate([lib.regions[w].b, box.b]))},
        shrunk=[w],
        executor=None,
    )
    lost = [F for F in lib.interfaces if w in (F.u, F.v) and not cut.regions[w].contains(F.center)]
    assert lost and cut.components.max() > 0
    pegs = [  # a small post on every lost interface's centre
        {"name": f"post{k}", "shape": "box", "size": [0.04, 0.04, 0.5], "xyz": [*F.center, 0.0]}
        for k, F in enumerate(lost)
    ]
    changed = scene.with_obstacles(pegs)
    assert not any(changed.is_valid(F.center) for F in lost)
    got = reconnect_regions(lib, cut, changed, scene, FAST, 0, ())
    bridges = [(P, m) for P, m in got if m["reconnects"] == "interface"]
    assert bridges
    for P, m in bridges:
        z = np.array(m["seed"])
        assert changed.is_valid(z) and P.contains(z)
        assert not any(np.allclose(z, F.center) for F in lost)  # a sample, not the centre


def _ball_at_link3(scene, q: np.ndarray, radius: float) -> dict:
    """A sphere obstacle table centred on panda_link3's bounding sphere at ``q`` (m)."""
    import pinocchio as pin

    names = [go.name for go in scene.geom_model.geometryObjects]
    info = scene.geometries[names.index("panda_link3_0")]
    pin.forwardKinematics(scene.model, scene.data, q)
    M = scene.data.oMi[info.joint]
    at = np.asarray(M.rotation) @ info.center + np.asarray(M.translation)
    return {"name": "ball", "shape": "sphere", "radius": radius, "xyz": [float(x) for x in at]}


def test_planes_of_the_refinement_cut_only_the_coordinates_the_collision_moves():
    from ompl_gcscert.regions.refine import subspace_normal

    scene = load_scene("panda_shelf")
    q = scene.named("home")
    ball = _ball_at_link3(scene, q, 0.03)
    checker = ChangeChecker(scene.with_obstacles(ball), scene)
    assert not checker.free(q)[0]
    s = checker.moving(q)
    # links up to the fourth collide: the wrist joints (5-7) do not move them
    assert s is not None and s[:3].all() and not s[4:].any()
    wrist = q.copy()
    wrist[4:] = np.clip(q[4:] + [0.5, -0.4, 0.7], scene.bounds[0][4:], scene.bounds[1][4:])
    assert not checker.free(wrist)[0]  # a cylinder over the wrist coordinates
    far = np.clip(q + 1.0, *scene.bounds)
    assert checker.free(far)[0] and checker.moving(far) is None
    rng = np.random.default_rng(0)
    B = rng.normal(size=(7, 7))
    ATA = B @ B.T + 7 * np.eye(7)
    c = q + rng.normal(scale=0.1, size=7)
    g = subspace_normal(checker)(q, c, ATA)
    assert not g[~s].any() and g[s].any() and g @ (q - c) > 0
    # the generator's direction tilts into the wrist coordinates
    assert (ATA @ (q - c))[~s].any()


def test_a_cut_in_the_colliding_coordinates_keeps_more_of_the_region():
    from ompl_gcscert.regions.generator import RegionGrower, grow_from
    from ompl_gcscert.regions.refine import inertia_ellipsoid, subspace_normal

    scene = load_scene("panda_shelf")
    lib = RegionLibrary.load(scene.default_library, scene)
    q = scene.named("home")
    ball = _ball_at_link3(scene, q, 0.05)
    changed = scene.with_obstacles(ball)
    screens = screen_regions(lib, changed, scene, samples=600, params=FAST)
    # the five most invaded regions that keep at least half their volume free
    half = [k for k in screens if screens[k].hit.mean() < 0.5]
    some = sorted(half, key=lambda k: -screens[k].hit.mean())[:5]
    assert screens[some[-1]].hit.mean() > 0.15
    checker = ChangeChecker(changed, scene)
    kept = {"generator": [], "subspace": []}
    for i in some:
        P, X, hit = lib.regions[i], screens[i].samples, screens[i].hit
        C, c = inertia_ellipsoid(P, X)
        free = X[~hit]
        z = c if checker.free(c)[0] else free[np.argmin(np.linalg.norm(free - c, axis=1))]
        ATA = np.linalg.inv(C @ C)
        for label, normal in (("generator", None), ("subspace", subspace_normal(checker))):
            rng = np.random.default_rng(0)
            grower = RegionGrower(changed, z, FAST, rng, checker=checker, normal=normal)
            got = grow_from(grower, z.copy(), ATA, start=P, iterations=1)
            assert got.polytope.contains(z) and got.tests[-1]  # the generator's test passed
            kept[label].append(float(np.mean(got.polytope.contains(free))))
    assert np.mean(kept["subspace"]) > np.mean(kept["generator"]) + 0.05, kept


def test_too_few_samples_for_an_ellipsoid_are_topped_up_by_the_growers_chains(monkeypatch):
    from ompl_gcscert.regions import refine as refine_module
    from ompl_gcscert.regions.generator import RegionGrower

    scene = load_scene("floorplan2d")
    Q = HPolytope.from_box([0.5, 0.5], [2.5, 1.5])
    grower = RegionGrower(scene, np.array([1.0, 1.0]), FAST, np.random.default_rng(0))

    def no_program(A, b):
        raise RuntimeError("the ellipsoid program was asked")

    monkeypatch.setattr(refine_module, "_ellipsoid", no_program)
    few = np.array([[1.0, 1.0], [2.0, 1.2]])  # fewer than SAMPLED_ELLIPSOID_MIN per dimension
    with pytest.raises(RuntimeError, match="program"):
        refine_module._sampled_ellipsoid(few)(Q.A, Q.b)  # no grower: the program
    C, c = refine_module._sampled_ellipsoid(few, grower)(Q.A, Q.b)
    assert np.allclose(c, [1.5, 1.0], atol=0.1)  # the box's centre
    assert np.all(np.linalg.norm(Q.A @ C, axis=1) + Q.A @ c <= Q.b + 1e-9)  # inscribed
    w = np.linalg.svd(C, compute_uv=False)
    assert 1.5 < w[0] / w[1] < 2.5  # the box's proportions (2 : 1)


def test_the_library_before_refinement_is_kept_saved_and_checked(world, tmp_path):
    scene, lib, changed, refined = world
    before = refined.before_refinement
    assert before is not None and before.regions is lib.regions and before.before_refinement is None
    path = refined.save(tmp_path / "refined.npz")
    again = RegionLibrary.load(path, changed)
    old = again.before_refinement
    assert old is not None and len(old.regions) == len(lib.regions)
    assert all(np.array_equal(P.A, Q.A) and np.array_equal(P.b, Q.b) for P, Q in zip(old.regions, lib.regions))
    assert [(F.u, F.v) for F in old.interfaces] == [(F.u, F.v) for F in lib.interfaces]
    assert old.meta["scene_hash"] == scene.geometry_hash
    sidecar = json.loads(path.with_suffix(".json").read_text())["before_refinement"]
    assert sidecar == {"regions": len(lib.regions), "interfaces": len(lib.interfaces), "scene_hash": scene.geometry_hash}
    assert "before_refinement" not in again.meta
    # refined once more: the new library keeps the one it refined, not a chain of them
    twice = refine_library(again, changed.with_obstacles(dict(CRATE, name="crate2", xyz=[6.0, 6.0, 0.0])), FAST, samples=300)
    assert twice.before_refinement.regions is again.regions
    assert twice.before_refinement.before_refinement is None
    # the nested arrays are under the file's checksum
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["before_refinement.b"] = arrays["before_refinement.b"] + 0.01
    np.savez(tmp_path / "edited.npz", **arrays)
    with pytest.raises(ValueError, match="checksum"):
        RegionLibrary.load(tmp_path / "edited.npz")
