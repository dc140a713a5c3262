"""The IRIS-ZO-style generator: regions, bookkeeping, determinism across executors, the CLI."""

from __future__ import annotations

import json
import math
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from ompl_gcscert.cli.app import main as gcscert_main
from ompl_gcscert.regions.seeds import seeds_from_specs
from ompl_gcscert.regions.generator import (
    FastChecker,
    GeneratorParams,
    RegionStatus,
    RegionGrower,
    grow_library,
    grow_region,
    test_samples,
)
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.scene import load_scene

#: small settings for library-level tests (a floorplan region in ~0.2 s)
QUICK = GeneratorParams(max_iterations=2, max_iterations_separating_planes=4)


@pytest.fixture(scope="module")
def floorplan():
    return load_scene("floorplan2d")


@pytest.fixture(scope="module")
def room_region(floorplan):
    return grow_region(
        floorplan, floorplan.named("room_sw"), rng=np.random.default_rng(3), name="room_sw"
    )


# ----------------------------------------------------------------------------------------------
# parameters and the test size


def test_defaults_are_drakes():
    p = GeneratorParams()
    assert (p.num_particles, p.tau, p.delta, p.epsilon) == (1000, 0.5, 0.05, 0.01)
    assert (
        p.max_iterations,
        p.max_iterations_separating_planes,
        p.max_separating_planes_per_iteration,
    ) == (3, 20, 10)
    assert (p.bisection_steps, p.configuration_space_margin) == (10, 0.01)
    # the two sampling budgets that deviate for speed (Drake: 50 steps, all N samples)
    assert (p.mixing_steps, p.failed_round_particles) == (20, 300)


def test_test_samples_by_hand():
    # delta_0 = 0.05 * 6/pi^2, round 1: delta_1 = delta_0 * 6/pi^2
    d1 = 0.05 * (6 / math.pi**2) ** 2
    assert GeneratorParams().test_delta(0, 1) == pytest.approx(d1)
    assert test_samples(0.01, d1, 0.5) == math.ceil(2 * math.log(1 / d1) / (0.25 * 0.01)) == 3193
    assert GeneratorParams().test_delta(2, 20) == pytest.approx(
        0.05 * 6 / (math.pi**2 * 9) * 6 / (math.pi**2 * 400)
    )


@pytest.mark.parametrize(
    "change",
    [
        {"tau": 1.0},
        {"epsilon": 0.0},
        {"num_particles": 0},
        {"configuration_space_margin": -1},
        {"mixing_steps": 1.5},
    ],
)
def test_bad_parameters_raise(change):
    with pytest.raises(ValueError):
        GeneratorParams(**change)


def test_parameters_from_strings():
    p = GeneratorParams().with_strings(
        ["epsilon=0.005", "max_iterations=2", "remove_all_collisions_possible=false"]
    )
    assert (p.epsilon, p.max_iterations, p.remove_all_collisions_possible) == (0.005, 2, False)
    with pytest.raises(ValueError, match="unknown generator parameter"):
        GeneratorParams().with_strings(["nope=1"])
    with pytest.raises(ValueError, match="cannot read"):
        GeneratorParams().with_strings(["max_iterations=two"])


# ----------------------------------------------------------------------------------------------
# one region


def test_region_contains_seed_and_is_free_on_dense_samples(floorplan, room_region):
    r = room_region
    q = floorplan.named("room_sw")
    assert r.polytope.contains(q)
    assert r.status is RegionStatus.ACCEPTED and r.accepted and r.tests[-1]
    # walls are boxes and C-space is the workspace: the region should be (nearly) exact
    X = r.polytope.sample("area", 6000, np.random.default_rng(0), mixing=60)
    lo, hi = r.polytope.bounding_box()
    g = np.stack(
        np.meshgrid(np.linspace(lo[0], hi[0], 60), np.linspace(lo[1], hi[1], 60)), -1
    ).reshape(-1, 2)
    X = np.vstack([X, g[r.polytope.contains(g)]])
    bad = ~floorplan.is_valid_batch(X)
    assert bad.mean() <= 0.002, f"{bad.sum()} of {len(X)} dense samples collide"
    # the region is not a sliver: it fills much of the south-west room (about 4.6 m x 4.6 m free)
    assert np.prod(hi - lo) > 4.0


def test_region_record_is_consistent_and_json(floorplan, room_region):
    r = room_region
    assert r.iterations == len(r.tests) >= 1
    assert r.rounds >= r.iterations
    assert r.samples >= test_samples(0.01, GeneratorParams().test_delta(0, 1), 0.5)
    assert r.planes == r.polytope.num_rows - 2 * floorplan.dim
    assert r.checks >= r.samples  # every sample is checked at least, plus bisection
    assert 0 < r.check_time <= r.time and 0 < r.sample_time <= r.time
    meta = json.loads(json.dumps(r.to_meta()))
    assert meta["status"] == "accepted" and meta["name"] == "room_sw" and len(meta["seed"]) == 2


def test_unfinished_regions_are_kept_and_marked(floorplan):
    # one round per iteration in the full joint box cannot pass the test: admitted, marked
    p = GeneratorParams(max_iterations=1, max_iterations_separating_planes=1)
    q = floorplan.named("room_sw")
    r = grow_region(floorplan, q, p, np.random.default_rng(0))
    assert r.status is RegionStatus.UNFINISHED and not r.accepted
    assert r.tests == (False,) and r.rounds == 1 and r.iterations == 1
    assert 1 <= r.planes <= p.max_separating_planes_per_iteration
    assert r.polytope.contains(q)
    assert r.last_fraction > (1 - p.tau) * p.epsilon


def test_seed_near_an_obstacle_stays_inside(floorplan):
    # 4 mm from the south wall's C-obstacle: closer than the 10 mm plane margin
    q = np.array([1.0, 0.204])
    assert floorplan.is_valid(q)
    r = grow_region(floorplan, q, QUICK, np.random.default_rng(1))
    assert r.polytope.contains(q)
    assert np.all(r.polytope.b - r.polytope.A @ q >= -1e-12)


@pytest.mark.parametrize(
    "q, fragment",
    [
        ((5.0, 1.0), "collision"),
        ((11.0, 1.0), "outside"),
        ((1.0,), "shape"),
        (
            (7.0, 3.0),
            "clearance",
        ),  # disc centred on the pillar's corner: the boolean check misses it
    ],
)
def test_invalid_seed_raises(floorplan, q, fragment):
    with pytest.raises(ValueError, match=fragment):
        grow_region(floorplan, np.array(q), QUICK)


def test_fast_checker_agrees_with_the_scene():
    scene = load_scene("panda_shelf")
    lo, hi = scene.bounds
    Q = np.random.default_rng(0).uniform(lo, hi, (400, scene.dim))
    chk = FastChecker(scene)
    assert np.array_equal(chk.free(Q), scene.is_valid_batch(Q))
    assert chk.checks == 400


def _eager_planes(
    g: RegionGrower, Pc: np.ndarray, c: np.ndarray, ATA: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Drake's procedure as written: bisect every particle fully, sort, walk, skip redundant."""
    p = g.p
    Q = []
    for x in Pc:
        lo, hi = 0.0, 1.0
        for _ in range(p.bisection_steps):
            mid = 0.5 * (lo + hi)
            if g.checker.free((c + mid * (x - c))[None])[0]:
                lo = mid
            else:
                hi = mid
        Q.append(c + hi * (x - c))
    Q = np.array(Q)
    D = Pc - c
    hi_t = np.array([np.linalg.norm(qq - c) / np.linalg.norm(dd) for qq, dd in zip(Q, D)])
    key = hi_t**2 * np.einsum("ij,jk,ik->i", D, ATA, D)
    As, bs = [], []
    for i in np.argsort(key, kind="stable"):
        if As and np.any(np.array(As) @ Q[i] - np.array(bs) >= 0):
            continue
        a, b = g.plane(Q[i], c, ATA)
        As.append(a)
        bs.append(b)
        if len(As) == p.max_separating_planes_per_iteration:
            break
    return np.array(As), np.array(bs)


@pytest.mark.parametrize("scene_name", ["floorplan2d", "klink:k=4"])
def test_lazy_bisection_places_the_eager_planes(scene_name):
    scene = load_scene(scene_name)
    rng = np.random.default_rng(7)
    lo, hi = scene.bounds
    c = 0.5 * (lo + hi)
    while not scene.is_valid(c):
        c = rng.uniform(lo, hi)
    X = rng.uniform(lo, hi, (600, scene.dim))
    Pc = X[~scene.is_valid_batch(X)][:150]
    M = rng.standard_normal((scene.dim, scene.dim))
    ATA = M @ M.T + np.eye(scene.dim)
    g = RegionGrower(scene, c, GeneratorParams(), rng)
    As, bs = g.bisect_and_place(Pc, c, ATA)
    n_lazy = g.checker.checks
    A_ref, b_ref = _eager_planes(g, Pc, c, ATA)
    assert len(As) == len(A_ref) > 0
    np.testing.assert_allclose(np.array(As), A_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(bs), b_ref, rtol=0, atol=1e-12)
    assert n_lazy < g.checker.checks - n_lazy  # the lazy search checked less than the eager one


# ----------------------------------------------------------------------------------------------
# libraries: determinism over executors


SEEDS = {"room_sw": (2.5, 2.5), "start": (1.0, 1.0), "room_se": (8.8, 1.0)}


def _same_regions(a: RegionLibrary, b: RegionLibrary) -> None:
    assert a.num_regions == b.num_regions
    for P, Q in zip(a.regions, b.regions):
        assert np.array_equal(P.A, Q.A) and np.array_equal(P.b, Q.b)
    assert [m["status"] for m in a.region_meta] == [m["status"] for m in b.region_meta]


@pytest.fixture(scope="module")
def serial_library(floorplan):
    return grow_library(floorplan, SEEDS, QUICK, executor="serial", seed=11, progress=False)


def test_library_meta_and_seed_order(floorplan, serial_library):
    lib = serial_library
    assert [m["name"] for m in lib.region_meta] == list(SEEDS)
    assert lib.meta["scene_hash"] == floorplan.geometry_hash
    assert lib.meta["generator_params"]["max_iterations"] == 2
    assert lib.meta["accepted"] + lib.meta["unfinished"] == 3
    for q, P in zip(SEEDS.values(), lib.regions):
        assert P.contains(np.array(q))


def test_serial_and_process_pool_are_bit_identical(floorplan, serial_library):
    with ProcessPoolExecutor(max_workers=2, mp_context=mp.get_context("spawn")) as ex:
        par = grow_library(floorplan, SEEDS, QUICK, executor=ex, seed=11, progress=False)
    _same_regions(serial_library, par)


def test_other_root_seed_changes_the_regions(floorplan, serial_library):
    other = grow_library(
        floorplan, {"room_sw": SEEDS["room_sw"]}, QUICK, executor="serial", seed=12, progress=False
    )
    P, Q = serial_library.regions[0], other.regions[0]
    assert P.A.shape != Q.A.shape or not np.array_equal(P.A, Q.A)


def test_dask_local_cluster_gives_the_identical_library(floorplan, serial_library):
    distributed = pytest.importorskip("dask.distributed")
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        lib = grow_library(
            floorplan, SEEDS, QUICK, executor=client.get_executor(), seed=11, progress=False
        )
    _same_regions(serial_library, lib)


def test_appending_seeds_reuses_the_grown_regions(floorplan, serial_library):
    more = dict(SEEDS, goal=(9.0, 9.0))
    fresh = grow_library(floorplan, more, QUICK, executor="serial", seed=11, progress=False)
    inc = grow_library(
        floorplan, more, QUICK, executor="serial", seed=11, progress=False, reuse=serial_library
    )
    assert inc.meta["reused"] == 3 and fresh.meta["reused"] == 0
    _same_regions(fresh, inc)
    # other settings: nothing is reused
    other = grow_library(
        floorplan,
        SEEDS,
        QUICK.replace(epsilon=0.02),
        executor="serial",
        seed=11,
        progress=False,
        reuse=serial_library,
    )
    assert other.meta["reused"] == 0


def test_checkpoint_keeps_the_regions_for_a_rerun(floorplan, serial_library, tmp_path):
    from ompl_gcscert.regions.generator import RegionCheckpoint

    ck = tmp_path / "build.partial.npz"
    lib = grow_library(
        floorplan, SEEDS, QUICK, executor="serial", seed=11, progress=False, checkpoint=ck
    )
    _same_regions(serial_library, lib)
    saved = RegionCheckpoint.load(ck)
    assert sorted(saved.regions) == [0, 1, 2]
    again = grow_library(
        floorplan, SEEDS, QUICK, executor="serial", seed=11, progress=False, reuse=saved
    )
    assert again.meta["reused"] == 3
    _same_regions(serial_library, again)
    with pytest.raises(ValueError, match="checkpoint"):  # a library is not a checkpoint
        RegionCheckpoint.load(serial_library.save(tmp_path / "lib.npz"))


def test_library_rejects_a_colliding_seed(floorplan):
    with pytest.raises(ValueError, match="collision"):
        grow_library(
            floorplan,
            {"ok": (1.0, 1.0), "wall": (5.0, 1.0)},
            QUICK,
            executor="serial",
            progress=False,
        )


# ----------------------------------------------------------------------------------------------
# seeds and the command


def test_seed_specs(floorplan):
    Q, names, skipped = seeds_from_specs(
        floorplan, ["named:room_*", "at:5.0,2.55", "grid:4", "line:start:goal:5"], 0
    )
    assert names[:4] == ["room_sw", "room_se", "room_nw", "room_ne"]
    assert names[4] == "at:5.0,2.55" and np.allclose(Q[4], [5.0, 2.55])
    assert sum(n.startswith("grid_") for n in names) + skipped.get("grid:4", 0) <= 16
    assert floorplan.is_valid_batch(Q).all()
    Q2, names2, _ = seeds_from_specs(floorplan, ["random:5,named:start", "named:start"], 3)
    assert len(Q2) == 6 and names2[-1] == "start"  # the duplicate start is dropped
    again, _, _ = seeds_from_specs(floorplan, ["random:5,named:start"], 3)
    assert np.array_equal(again, Q2)  # the same specs and seed give the same seeds
    with pytest.raises(ValueError, match="collision"):
        seeds_from_specs(floorplan, ["at:5.0,1.0"])
    with pytest.raises(ValueError, match="unknown seed spec"):
        seeds_from_specs(floorplan, ["bogus:3"])


def test_build_library_command_writes_a_loadable_library(floorplan, tmp_path, capsys):
    out = tmp_path / "fp.npz"
    rc = gcscert_main(
        [
            "build-library",
            "floorplan2d",
            "--seeds",
            "named:room_s*",
            "--out",
            str(out),
            "--jobs",
            "1",
            "--quiet",
            "--params",
            "max_iterations=1",
            "max_iterations_separating_planes=3",
            "--audit",
            "200",
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "2 regions" in text and "audit:" in text
    lib = RegionLibrary.load(out, floorplan)
    header = json.loads(out.with_suffix(".json").read_text())
    assert lib.num_regions == 2 and header["generator"] == "iris_zo"
    assert header["command"].startswith("gcscert build-library floorplan2d")
    assert header["audit"]["interface_samples"] in (0, 200)


def test_build_library_user_errors(tmp_path, capsys):
    assert (
        gcscert_main(["build-library", "floorplan2d", "--seeds", "at:5.0,1.0", "--out", str(tmp_path / "x.npz")]) == 2
    )
    assert "collision" in capsys.readouterr().err
    assert (
        gcscert_main(["build-library", "floorplan2d", "--params", "epsilon=2", "--out", str(tmp_path / "x.npz")]) == 2
    )
    assert "epsilon" in capsys.readouterr().err


def test_a_first_round_takes_the_known_samples_of_its_start_polytope(floorplan):
    from ompl_gcscert.geometry.polytope import HPolytope

    params = GeneratorParams(num_particles=300, epsilon=0.05)
    P = HPolytope.from_box([0.2, 0.2], [9.8, 9.8])  # most of the floor: walls inside
    seed = floorplan.named("room_sw")
    grower = RegionGrower(floorplan, seed, params, np.random.default_rng(0))
    X = grower.draw(P, 2000)
    free = grower.checker.free(X)
    assert not free.all()
    c, ATA = seed, np.eye(2)
    grower.known = (P, X, np.ones(len(X), dtype=bool))  # told every sample is free
    checks = grower.checker.checks
    Q, passed, rounds, _ = grower.separating_planes(0, c, ATA, start=P)
    assert Q is P and passed and rounds == 1  # the told answers decided the round
    assert grower.checker.checks == checks  # nothing drawn or checked
    grower.known = (P, X, free)  # the true answers: planes against the walls
    Q, passed, rounds, _ = grower.separating_planes(0, c, ATA, start=P)
    assert Q.num_rows > P.num_rows and Q.contains(seed)
    for known in ((HPolytope(P.A, P.b), X, free), (P, X[:10], free[:10])):  # another P, too few
        grower.known = known
        checks = grower.checker.checks
        grower.separating_planes(0, c, ATA, start=P)
        assert grower.checker.checks > checks + len(known[1])  # drawn and checked afresh
