"""Region libraries: interface graph, traversability rule, files, validation, interop and audit."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ompl_gcscert.regions.audit import audit_library
from ompl_gcscert.regions.interfaces import outer_box
from ompl_gcscert.regions.library import RegionLibrary, read_ab_file, write_ab_file
from ompl_gcscert.geometry.polytope import HPolytope
from ompl_gcscert.scene import load_scene

B = HPolytope.from_box

# free boxes of floorplan2d (walls inflated by the disc radius 0.2 as squares: a superset of the
# true C-obstacles, so these regions are collision-free)
FLOOR_FREE = [
    ([0.2, 0.2], [4.7, 4.7]),  # 0 south-west room
    ([4.0, 2.2], [6.0, 2.9]),  # 1 door through x = 5
    ([5.3, 0.2], [6.8, 4.7]),  # 2 south-east room, west of the pillar
    ([5.3, 3.2], [9.8, 4.7]),  # 3 south-east room, north of the pillar
    ([8.2, 0.2], [9.8, 4.7]),  # 4 east of the pillar
    ([5.3, 0.2], [9.8, 1.8]),  # 5 south of the pillar
]
#: A region grown into the wall at y = 5 (the disc hits mid_h_west above y = 4.7)
FLOOR_BAD = ([0.3, 0.3], [3.0, 5.2])


def _floor_library(scene, with_bad: bool = False) -> RegionLibrary:
    boxes = FLOOR_FREE + ([FLOOR_BAD] if with_bad else [])
    As, bs = zip(*[(B(lo, hi).A, B(lo, hi).b) for lo, hi in boxes])
    return RegionLibrary.from_arrays(As, bs, scene=scene, executor=None)


@pytest.fixture(scope="module")
def floor():
    return load_scene("floorplan2d")


def test_interfaces_are_classified_by_dimension():
    regs = [B([0, 0], [1, 1]), B([1, 0], [2, 1]), B([0, 1], [1, 2]), B([1.5, 0.5], [2.5, 1.5]), B([5, 5], [6, 6])]
    lib = RegionLibrary(regs, executor=None)
    kinds = {(F.u, F.v): (F.kind, F.dim) for F in lib.interfaces}
    assert kinds == {(0, 1): ("face", 1), (0, 2): ("face", 1), (1, 3): ("overlap", 2)}
    # (1, 2) meet at the corner (1, 1): a contact of dimension 0, rejected by the traversability rule
    assert [(c.u, c.v, c.dim) for c in lib.contacts] == [(1, 2, 0)]
    F01 = next(F for F in lib.interfaces if (F.u, F.v) == (0, 1))
    np.testing.assert_allclose(F01.center, [1.0, 0.5], atol=1e-7)
    assert F01.radius == pytest.approx(0.5, abs=1e-7)
    F13 = next(F for F in lib.interfaces if (F.u, F.v) == (1, 3))
    np.testing.assert_allclose(F13.center, [1.75, 0.75], atol=1e-7)
    assert F13.radius == pytest.approx(0.25, abs=1e-7)
    assert list(lib.components) == [0, 0, 0, 0, 1]
    assert sorted(lib.neighbors(0)) == [1, 2]
    for u in range(lib.num_regions):
        ks = lib.interface_indices_of(u)
        assert [lib.interfaces[k] for k in ks] == lib.interfaces_of(u)
        assert all(u in (lib.interfaces[k].u, lib.interfaces[k].v) for k in ks)


def test_edge_contact_in_3d_is_rejected():
    regs = [B([0, 0, 0], [1, 1, 1]), B([1, 1, 0], [2, 2, 1]), B([1, 0, 0], [2, 1, 1])]
    lib = RegionLibrary(regs, executor=None)
    assert {(c.u, c.v, c.dim) for c in lib.contacts} == {(0, 1, 1)}
    assert {(F.u, F.v, F.kind) for F in lib.interfaces} == {(0, 2, "face"), (1, 2, "face")}
    assert not lib.connects([0.5, 0.5, 0.5], [5, 5, 5])
    assert lib.connects([0.5, 0.5, 0.5], [1.5, 1.5, 0.5])  # through region 2


def test_graph_matches_brute_force_on_random_boxes():
    rng = np.random.default_rng(3)
    d = 3
    regs = []
    for _ in range(25):
        lo = rng.integers(0, 4, d).astype(float)
        regs.append(B(lo, lo + rng.integers(1, 3, d)))
    lib = RegionLibrary(regs, executor=None)
    got = {(F.u, F.v): F.dim for F in lib.interfaces}
    want = {}
    for u in range(len(regs)):
        for v in range(u + 1, len(regs)):
            lo = np.maximum(regs[u].bounding_box()[0], regs[v].bounding_box()[0])
            hi = np.minimum(regs[u].bounding_box()[1], regs[v].bounding_box()[1])
            if np.all(hi >= lo - 1e-12):
                dim = int(np.sum(hi - lo > 1e-9))
                if dim >= d - 1:
                    want[(u, v)] = dim
    assert got == want


def test_block_lp_bounding_box_is_an_outer_bound():
    rng = np.random.default_rng(4)
    for _ in range(8):
        d = 6
        c = rng.uniform(-1, 1, d)
        A = rng.normal(size=(20, d))
        A /= np.linalg.norm(A, axis=1, keepdims=True)
        b = A @ c + rng.uniform(0.1, 0.5, 20)
        P = HPolytope(np.vstack([A, np.eye(d), -np.eye(d)]), np.concatenate([b, np.ones(d) * 3, np.ones(d) * 3]))
        lo, hi = outer_box((P.A, P.b))
        elo, ehi = P.bounding_box()
        assert np.all(lo <= elo) and np.all(hi >= ehi)
        np.testing.assert_allclose(lo, elo, atol=1e-4)
        np.testing.assert_allclose(hi, ehi, atol=1e-4)


def test_membership_matches_per_region_checks(floor):
    lib = _floor_library(floor)
    Q = np.random.default_rng(5).uniform(0, 10, (500, 2))
    M = lib.memberships_batch(Q)
    want = np.array([[P.contains(q) for P in lib.regions] for q in Q])
    assert np.array_equal(M, want)
    assert np.array_equal(lib.memberships(Q[0]), want[0])


def test_membership_through_the_boxes_matches_the_stacked_rows():
    """The box prefilter of ``memberships`` keeps every region that holds the point, also on
    facets and just outside them (the shipped bimanual library: 252 regions with boxes)."""
    scene = load_scene("bimanual_shelf")
    lib = RegionLibrary.load(scene.default_library, scene)
    assert lib.region_boxes() is not None
    rng = np.random.default_rng(0)
    lo, hi = scene.bounds
    checked = inside = 0
    for _ in range(150):
        r = int(rng.integers(len(lib.regions)))
        P = lib.regions[r]
        x0 = np.asarray(lib.region_meta[r]["seed"], dtype=float)
        u = rng.normal(size=scene.dim)
        Au = P.A @ u
        t = float(np.min(np.where(Au > 1e-12, (P.b - P.A @ x0) / np.where(Au > 1e-12, Au, 1.0), np.inf)))
        for q in (rng.uniform(lo, hi), x0, x0 + t * u, x0 + (t - 1e-12) * u, x0 + (t + 1e-12) * u):
            got, want = lib.memberships(q), lib.memberships_batch(q[None, :])[0]  # all rows
            assert np.array_equal(got, want)
            checked += 1
            inside += bool(want.any())
    assert checked == 750 and inside > 400


def test_floorplan_library_connects_rooms(floor):
    lib = _floor_library(floor)
    assert lib.connects(floor.named("start"), floor.named("room_se"))
    assert not lib.connects(floor.named("start"), floor.named("goal"))  # north rooms not covered
    assert len(lib.interfaces) >= 6 and not lib.contacts


def test_save_load_round_trip(tmp_path, floor):
    lib = _floor_library(floor)
    path = lib.save(tmp_path / "lib.npz")
    assert path.with_suffix(".json").is_file()
    header = json.loads(path.with_suffix(".json").read_text())
    assert header["scene"] == "floorplan2d" and header["regions"] == len(lib.regions)
    back = RegionLibrary.load(path, floor)
    assert len(back.regions) == len(lib.regions)
    for P, Q in zip(lib.regions, back.regions):
        assert np.array_equal(P.A, Q.A) and np.array_equal(P.b, Q.b)
    assert [(F.u, F.v, F.kind) for F in back.interfaces] == [(F.u, F.v, F.kind) for F in lib.interfaces]
    for F, G in zip(lib.interfaces, back.interfaces):
        np.testing.assert_array_equal(F.center, G.center)


def test_load_rejects_other_scene_and_corruption(tmp_path, floor):
    path = _floor_library(floor).save(tmp_path / "lib.npz")
    with pytest.raises(ValueError, match="geometry hash"):
        RegionLibrary.load(path, load_scene("klink", k=2))
    with pytest.raises(ValueError, match="dimension"):
        RegionLibrary.load(path, load_scene("klink", k=3))
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["b"] = arrays["b"] + 0.01
    bad = tmp_path / "edited.npz"
    np.savez(bad, **arrays)
    with pytest.raises(ValueError, match="checksum"):
        RegionLibrary.load(bad)
    with pytest.raises(FileNotFoundError):
        RegionLibrary.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a region library"):
        RegionLibrary.load(junk)


def test_from_arrays_validates_against_the_scene(floor):
    box = B([1, 1], [2, 2])
    with pytest.raises(ValueError, match="dimension 3"):
        RegionLibrary.from_arrays([np.eye(3)], [np.ones(3)], scene=floor)
    with pytest.raises(ValueError, match="finite"):
        RegionLibrary.from_arrays([box.A], [np.r_[box.b[:-1], np.nan]], scene=floor)
    far = B([20, 20], [21, 21])
    with pytest.raises(ValueError, match="outside the scene's joint bounds"):
        RegionLibrary.from_arrays([box.A, far.A], [box.b, far.b], scene=floor)
    with pytest.raises(ValueError, match="do not match"):
        RegionLibrary.from_arrays([box.A], [box.b[:2]], scene=floor)
    # a region sticking out of the bounds is clipped to them
    big = B([-5, -5], [3, 3])
    lib = RegionLibrary.from_arrays([big.A], [big.b], scene=floor, executor=None)
    lo, hi = lib.regions[0].bounding_box()
    np.testing.assert_allclose(lo, [0, 0], atol=1e-7)
    np.testing.assert_allclose(hi, [3, 3], atol=1e-7)


def test_ab_file_round_trip(tmp_path, floor):
    lib = _floor_library(floor)
    As, bs = lib.to_arrays()
    path = write_ab_file(tmp_path / "ab.npz", As, bs)
    As2, bs2 = read_ab_file(path)
    assert len(As2) == len(As)
    assert all(np.array_equal(a, b) for a, b in zip(As, As2))
    lib2 = RegionLibrary.from_arrays(As2, bs2, scene=floor, executor=None)
    assert len(lib2.interfaces) == len(lib.interfaces)
    np.savez(tmp_path / "wrong.npz", X=np.zeros(3))
    with pytest.raises(ValueError, match="A_0"):
        read_ab_file(tmp_path / "wrong.npz")


def test_audit_finds_the_region_grown_into_a_wall(floor):
    clean = audit_library(_floor_library(floor), floor, samples=600, rng=1)
    assert clean.interface_colliding == 0 and clean.volume_colliding == 0
    assert clean.interface_samples == 600 and clean.volume_samples == 600
    lib = _floor_library(floor, with_bad=True)
    bad = len(lib.regions) - 1
    rep = audit_library(lib, floor, samples=2000, rng=1)
    assert rep.per_region_volume[bad].colliding > 0
    assert all(r.colliding == 0 for r in rep.per_region_volume[:bad])
    # only interfaces of the bad region can be contaminated
    assert all(r.colliding == 0 for r in rep.per_interface if bad not in r.regions)
    assert 0 < rep.volume_contamination < 0.2
    assert "in collision" in rep.table()
    again = audit_library(lib, floor, samples=2000, rng=1)
    assert again.to_json() == rep.to_json()  # seeded: reproducible


def test_audit_with_more_interfaces_than_samples_draws_one_each_on_a_random_subset(floor):
    lib = _floor_library(floor)
    n_if = len(lib.interfaces)
    k = max(1, n_if // 3)
    rep = audit_library(lib, floor, samples=k, rng=4)
    counts = [r.samples for r in rep.per_interface]
    assert sum(counts) == k and max(counts) == 1
    assert any(c == 1 for c in counts[n_if // 2 :])  # not just the first interfaces
    again = audit_library(lib, floor, samples=k, rng=4)
    assert [r.samples for r in again.per_interface] == counts


def test_chebyshev_lp_matrix_and_the_clearly_empty_shortcut(monkeypatch):
    import clarabel
    import scipy.sparse as sp

    from ompl_gcscert.regions.interfaces import chebyshev_ipm, classify_intersection

    rng = np.random.default_rng(4)
    for _ in range(5):
        A = rng.normal(size=(30, 6))
        A[rng.random(A.shape) < 0.3] = 0.0  # explicit zeros must not become stored entries
        A /= np.linalg.norm(A, axis=1, keepdims=True)
        b = rng.uniform(0.1, 1.0, 30)
        # the reference: the same LP stacked by scipy, as the matrix was built before
        m, d = A.shape
        G = sp.vstack([sp.hstack([sp.csc_matrix(A), sp.csc_matrix(np.ones((m, 1)))]),
                       sp.csc_matrix(([1.0], ([0], [d])), shape=(1, d + 1))], format="csc")
        c = np.zeros(d + 1)
        c[-1] = -1.0
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.direct_solve_method = "qdldl"
        ref = np.asarray(clarabel.DefaultSolver(sp.csc_matrix((d + 1, d + 1)), c, G, np.concatenate([b, [1e3]]),
                                                [clarabel.NonnegativeConeT(m + 1)], st).solve().x)
        x, r = chebyshev_ipm(A, b)
        np.testing.assert_array_equal(np.append(x, r), ref)  # bit for bit
    # two boxes 0.5 apart: the interior-point radius is -0.25, so no simplex LP is asked
    P = HPolytope.from_box([0.0, 0.0], [1.0, 1.0]).intersect(HPolytope.from_box([1.5, 0.0], [2.5, 1.0]))
    assert chebyshev_ipm(P.A, P.b)[1] == pytest.approx(-0.25, abs=1e-6)
    with monkeypatch.context() as m:  # the clearly-empty shortcut asks no simplex LP
        m.setattr(HPolytope, "is_empty", lambda self: pytest.fail("the simplex emptiness LP was asked"))
        m.setattr(HPolytope, "chebyshev", lambda self: pytest.fail("the simplex Chebyshev LP was asked"))
        assert classify_intersection(P, 2)[0] == "empty"
    assert P.is_empty()
    touching = HPolytope.from_box([0.0, 0.0], [1.0, 1.0]).intersect(HPolytope.from_box([1.0, 0.0], [2.0, 1.0]))
    assert classify_intersection(touching, 2)[0] == "face"


def _graph(lib):
    return sorted((F.u, F.v, F.kind, F.dim) for F in lib.interfaces), sorted((c.u, c.v, c.dim) for c in lib.contacts)


def test_replace_regions_classifies_only_changed_pairs_and_equals_a_full_build(floor):
    lib = _floor_library(floor)
    cut = B([0.2, 0.2], [4.7, 4.7]).intersect(HPolytope(np.array([[1.0, 0.0]]), np.array([3.9])))
    shrunk = lib.replace_regions({0: cut}, shrunk=[0], region_meta={0: {"refined": "cut"}})
    assert _graph(shrunk) == _graph(RegionLibrary(shrunk.regions, executor=None))
    assert (0, 1) not in {(F.u, F.v) for F in shrunk.interfaces}  # the cut ends before the door
    assert shrunk.region_meta[0]["refined"] == "cut" and "refined" not in lib.region_meta[0]
    kept = {(F.u, F.v): F for F in lib.interfaces}
    for F in shrunk.interfaces:
        if 0 not in (F.u, F.v):
            assert F is kept[(F.u, F.v)]  # untouched pairs: the very same interface objects
    moved = lib.replace_regions({1: B([4.0, 3.0], [6.0, 3.1])})  # not a subset: every pair looked at
    assert _graph(moved) == _graph(RegionLibrary(moved.regions, executor=None))
    lo, hi = moved.region_boxes()
    assert np.allclose(lo[1], [4.0, 3.0], atol=1e-5) and np.allclose(hi[1], [6.0, 3.1], atol=1e-5)


def test_subset_reindexes_interfaces_without_solving(floor):
    lib = _floor_library(floor)
    sub = lib.subset([2, 3, 4])
    assert len(sub) == 3 and sub.meta["subset_of"] == [2, 3, 4]
    assert _graph(sub) == _graph(RegionLibrary(sub.regions, executor=None))
    assert all(np.array_equal(a.A, lib.regions[i].A) for a, i in zip(sub.regions, [2, 3, 4]))
    with pytest.raises(ValueError, match="at least one region"):
        lib.subset([])


def test_replace_regions_reuses_old_boxes_and_looks_only_near_where_a_region_was_added(floor):
    lib = RegionLibrary.load(floor.default_library, floor)
    P3, P32 = lib.regions[3], lib.regions[32]
    c3, _ = P3.chebyshev()
    c32, _ = P32.chebyshev()
    half = HPolytope(np.array([[1.0, 0.0]]), np.array([float(c3[0])]))
    fill = HPolytope(np.vstack([P3.A, half.A]), np.concatenate([P3.b, half.b]))  # P3 plus a row
    cut = HPolytope(np.vstack([P32.A, [[0.0, 1.0]]]), np.concatenate([P32.b, [float(c32[1])]]))
    kw = {"shrunk": [32], "added": [fill], "added_meta": [{"refined": "added"}]}
    near = lib.replace_regions({32: cut}, added_within=[3], executor=None, **kw)
    every = lib.replace_regions({32: cut}, added_within=[None], executor=None, **kw)
    assert _graph(near) == _graph(every) == _graph(RegionLibrary(near.regions, executor=None))
    assert any(42 in (F.u, F.v) for F in near.interfaces)
    lo, hi = near.region_boxes()
    lo0, hi0 = lib.region_boxes()
    # the old boxes still bound a shrunk region and one added within an old region: no LPs
    assert np.array_equal(lo[32], lo0[32]) and np.array_equal(hi[32], hi0[32])
    assert np.array_equal(lo[42], lo0[3]) and np.array_equal(hi[42], hi0[3])
    lo1, hi1 = every.region_boxes()
    assert np.all(hi1[42] <= hi0[3] + 1e-9) and hi1[42][0] < hi0[3][0] - 1e-3  # solved: tighter
    with pytest.raises(ValueError, match="not region 5's polytope"):
        lib.replace_regions({}, added=[fill], added_within=[5])


def test_replace_regions_looks_only_at_the_partners_a_caller_gives_an_added_region(floor, monkeypatch):
    from ompl_gcscert.regions import library as library_module

    lib = RegionLibrary.load(floor.default_library, floor)
    P3 = lib.regions[3]
    c3, _ = P3.chebyshev()
    half = HPolytope(np.vstack([P3.A, [[1.0, 0.0]]]), np.concatenate([P3.b, [float(c3[0])]]))
    near = sorted({3} | {F.v if F.u == 3 else F.u for F in lib.interfaces if 3 in (F.u, F.v)})
    asked = []
    classify = library_module.classify_pair

    def counting(job):
        asked.append(job)
        return classify(job)

    monkeypatch.setattr(library_module, "classify_pair", counting)
    kw = {"added": [half], "executor": None}
    given = lib.replace_regions({}, added_partners=[near], **kw)
    n_given = len(asked)
    every = lib.replace_regions({}, **kw)
    assert _graph(given) == _graph(every) == _graph(RegionLibrary(given.regions, executor=None))
    assert n_given < len(asked) - n_given  # fewer pairs classified
    # the partners are taken at their word: one left out is not looked at
    partner = next(F.v if F.u == 3 else F.u for F in every.interfaces if F.v == len(lib.regions))
    less = lib.replace_regions({}, added_partners=[[j for j in near if j != partner]], **kw)
    assert (partner, len(lib.regions)) not in {(F.u, F.v) for F in less.interfaces}
    with pytest.raises(ValueError, match="added_partners"):
        lib.replace_regions({}, added_partners=[near, near], **kw)
    # a box the caller knows holds the added region (region 3's): taken, no box LPs
    lo0, hi0 = lib.region_boxes()
    boxed = lib.replace_regions({}, added_partners=[near], added_boxes=[(lo0[3], hi0[3])], **kw)
    lo, hi = boxed.region_boxes()
    assert np.array_equal(lo[-1], lo0[3]) and np.array_equal(hi[-1], hi0[3])
    assert not np.array_equal(hi[-1], every.region_boxes()[1][-1])  # the solved box is tighter
    assert _graph(boxed) == _graph(every)
    with pytest.raises(ValueError, match="added_boxes"):
        lib.replace_regions({}, added_boxes=[None, None], **kw)


def test_chebyshev_lp_without_scipys_constructor_is_the_same_lp():
    import clarabel
    import scipy.sparse as sp

    from ompl_gcscert.regions.interfaces import chebyshev_ipm

    def by_scipy(A, b):  # the same LP, its matrices built by scipy
        m, d = A.shape
        G = sp.csc_matrix(np.block([[A, np.ones((m, 1))], [np.zeros((1, d)), np.ones((1, 1))]]))
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.direct_solve_method = "qdldl"
        c = np.zeros(d + 1)
        c[-1] = -1.0
        cones = [clarabel.NonnegativeConeT(m + 1)]
        h = np.concatenate([b, [1e3]])
        x = np.asarray(clarabel.DefaultSolver(sp.csc_matrix((d + 1, d + 1)), c, G, h, cones, settings).solve().x)
        return x[:d], x[d]

    rng = np.random.default_rng(3)
    for d, m in ((2, 5), (6, 40), (14, 120)):
        A = rng.normal(size=(m, d))
        A[rng.random(A.shape) < 0.3] = 0.0  # some zeros: sparse columns
        A /= np.linalg.norm(A, axis=1)[:, None]
        b = rng.uniform(0.1, 1.0, m)
        (x, r), (x_ref, r_ref) = chebyshev_ipm(A, b), by_scipy(A, b)
        assert r > 0 and r == r_ref and np.array_equal(x, x_ref)


def test_chebyshev_by_constraint_generation_has_the_full_lps_radius():
    from ompl_gcscert.regions.interfaces import ACTIVE_ROWS, chebyshev_ipm, chebyshev_rows

    rng = np.random.default_rng(7)
    d, m = 6, 4 * ACTIVE_ROWS  # many more rows than the first round takes
    rounds = []
    for shift in (0.0, 0.3, 2.5):  # a fat polytope, a thinner one, an empty one
        A = rng.normal(size=(m, d))
        A /= np.linalg.norm(A, axis=1)[:, None]
        b = rng.uniform(0.5, 1.5, m) - shift * (A @ np.ones(d) > 0.5)
        x_full, r_full = chebyshev_ipm(A, b)
        x, r = chebyshev_rows(A, b, rng.normal(size=d), -5 * np.ones(d), 5 * np.ones(d))
        if r_full > 0:
            assert r == pytest.approx(r_full, abs=1e-7)
            assert np.all(A @ x + r <= b + 1e-7)  # the ball lies inside every row
        else:
            assert r < 0
        rounds.append(r)
    assert rounds[-1] < 0 < rounds[0]
