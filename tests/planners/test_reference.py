"""Reference GCS planners (GCS*, GCS relaxation + rounding): optima, bounds, OMPL citizenship.

The ground truth is brute force: every simple region sequence from a start region to a goal
region (up to a length bound) gets its convex restriction solved, and the cheapest is the
modeled optimum.  On floorplan2d the library is an exact box decomposition of the free space of
the square-inflated walls, built here from the scene file.
"""

from __future__ import annotations

import itertools
import math
import tomllib

import numpy as np
import pytest

from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.planners.gcs_relaxation import (
    GCSRelaxationParams,
    build_relaxation,
    gcs_relaxation,
    st_block,
)
from ompl_gcscert.planners.gcs_star import GCSStarParams, gcs_star
from ompl_gcscert.planners.reference_types import ReferenceStatus
from ompl_gcscert.planners.restriction import RestrictionSolver
from ompl_gcscert.geometry.polytope import HPolytope
from ompl_gcscert.scene import load_scene, scenes_dir

REL = 1e-6


# ---------------------------------------------------------------------------------------------
# libraries and brute force
# ---------------------------------------------------------------------------------------------


def free_boxes(obstacles, lo, hi, r):
    """Boxes covering the free space among axis-aligned boxes inflated by ``r`` (a square).

    The plan is cut into a grid at every inflated obstacle edge; each free cell not yet covered
    seeds a box grown greedily over free cells in all four directions (boxes may overlap).
    """
    obs = [
        (np.asarray(c) - np.asarray(s) / 2 - r, np.asarray(c) + np.asarray(s) / 2 + r)
        for c, s in obstacles
    ]
    cuts = []
    for k in range(2):
        vals = {lo[k], hi[k]}
        for a, b in obs:
            vals |= {min(max(a[k], lo[k]), hi[k]), min(max(b[k], lo[k]), hi[k])}
        cuts.append(sorted(vals))
    xs, ys = cuts
    nx, ny = len(xs) - 1, len(ys) - 1
    free = np.zeros((nx, ny), bool)
    for i, j in itertools.product(range(nx), range(ny)):
        if xs[i + 1] - xs[i] < 1e-9 or ys[j + 1] - ys[j] < 1e-9:
            continue
        c = np.array([(xs[i] + xs[i + 1]) / 2, (ys[j] + ys[j + 1]) / 2])
        free[i, j] = not any(np.all(c > a) and np.all(c < b) for a, b in obs)
    covered = np.zeros_like(free)
    boxes = []
    for i, j in itertools.product(range(nx), range(ny)):
        if not free[i, j] or covered[i, j]:
            continue
        i0, i1, j0, j1 = i, i, j, j
        grown = True
        while grown:
            grown = False
            if i1 + 1 < nx and free[i1 + 1, j0 : j1 + 1].all():
                i1, grown = i1 + 1, True
            if j1 + 1 < ny and free[i0 : i1 + 1, j1 + 1].all():
                j1, grown = j1 + 1, True
            if i0 > 0 and free[i0 - 1, j0 : j1 + 1].all():
                i0, grown = i0 - 1, True
            if j0 > 0 and free[i0 : i1 + 1, j0 - 1].all():
                j0, grown = j0 - 1, True
        covered[i0 : i1 + 1, j0 : j1 + 1] = True
        boxes.append(((xs[i0], ys[j0]), (xs[i1 + 1], ys[j1 + 1])))
    return boxes


@pytest.fixture(scope="module")
def floorplan():
    scene = load_scene("floorplan2d")
    spec = tomllib.loads((scenes_dir() / "floorplan2d.toml").read_text())
    obstacles = [(o["xyz"][:2], o["size"][:2]) for o in spec["obstacle"]]
    boxes = free_boxes(obstacles, scene.bounds[0], scene.bounds[1], 0.2)
    regions = [HPolytope.from_box(lo, hi) for lo, hi in boxes]
    lib = RegionLibrary(
        regions, meta={"scene": scene.name, "scene_hash": scene.geometry_hash}, executor=None
    )
    return scene, lib


def simple_paths(lib, starts, goals, max_len):
    """Every simple region sequence from a start region to a goal region, up to ``max_len``."""
    goals = {int(g) for g in goals}
    nbrs = [lib.neighbors(u) for u in range(len(lib.regions))]
    out = []

    def extend(p):
        if p[-1] in goals:
            out.append(tuple(p))
        if len(p) < max_len:
            for v in nbrs[p[-1]]:
                if v not in p:
                    extend(p + [v])

    for s in starts:
        extend([int(s)])
    return out


def brute_force(lib, qs, qg, max_len=99):
    """(optimal cost, its sequence, number of sequences) over all simple sequences."""
    solver = RestrictionSolver(lib.regions)
    paths = simple_paths(lib, lib.regions_containing(qs), lib.regions_containing(qg), max_len)
    costs = [solver.restriction(p, qs, qg).cost for p in paths]
    k = int(np.argmin(costs))
    return costs[k], paths[k], len(paths)


def random_boxes(seed, n, d=2, extent=4.0):
    """A connected random library of ``n`` overlapping boxes in ``[0, extent]^d``."""
    rng = np.random.default_rng(seed)
    for _ in range(100):
        lo = rng.uniform(0, extent - 1.0, size=(n, d))
        hi = lo + rng.uniform(0.6, 1.8, size=(n, d))
        lib = RegionLibrary([HPolytope.from_box(a, b) for a, b in zip(lo, hi)], executor=None)
        if len(set(lib.components)) == 1:
            return lib, rng
    raise RuntimeError("no connected sample")


def close(a, b, rel=REL):
    return abs(a - b) <= rel * max(1.0, abs(b))


# ---------------------------------------------------------------------------------------------
# optima on floorplan2d
# ---------------------------------------------------------------------------------------------


NAMED_PAIRS = list(
    itertools.combinations(["start", "goal", "room_sw", "room_se", "room_nw", "room_ne"], 2)
)


@pytest.fixture(scope="module")
def floorplan_optima(floorplan):
    scene, lib = floorplan
    out = {}
    for a, b in NAMED_PAIRS:
        qs, qg = scene.named(a), scene.named(b)
        out[(a, b)] = brute_force(lib, qs, qg, max_len=9)
    return out


def test_floorplan_library_is_free_and_exact(floorplan):
    """The boxes are collision-free and connect every named configuration."""
    scene, lib = floorplan
    rng = np.random.default_rng(0)
    for P in lib.regions:
        assert all(scene.is_valid(x) for x in P.sample("area", 40, rng))
    for q in scene.named_configurations.values():
        assert lib.regions_containing(q).size
    assert len(set(lib.components)) == 1


@pytest.mark.parametrize("pair", NAMED_PAIRS, ids=lambda p: "-".join(p))
def test_floorplan_gcs_star_equals_brute_force(floorplan, floorplan_optima, pair):
    scene, lib = floorplan
    qs, qg = scene.named(pair[0]), scene.named(pair[1])
    opt, _, n = floorplan_optima[pair]
    assert n > 10
    r = gcs_star(lib, qs, qg)  # the paper's configuration: ReachesCheaper, one sample
    assert r.status is ReferenceStatus.SOLVED
    assert close(r.cost, opt), (r.cost, opt)
    assert r.socps > 0 and r.expansions > 0 and 0 < r.solver_time <= r.solve_time
    assert np.allclose(r.waypoints[0], qs) and np.allclose(r.waypoints[-1], qg)
    assert math.isclose(r.cost, float(np.linalg.norm(np.diff(r.waypoints, axis=0), axis=1).sum()))
    # the path lies in its regions: segment i in region i
    for i, u in enumerate(r.region_sequence):
        P = lib.regions[u]
        assert P.contains(r.waypoints[i], tol=1e-6) and P.contains(r.waypoints[i + 1], tol=1e-6)


@pytest.mark.parametrize("pair", NAMED_PAIRS, ids=lambda p: "-".join(p))
def test_floorplan_relaxation_rounding_equals_brute_force(floorplan, floorplan_optima, pair):
    """Drake's defaults (5 rounded paths) bracket the optimum; 20 rounded paths reach it.

    The relaxation is not tight on this plan (e.g. start→goal: its bound is the straight-line
    distance, flows split around the walls), so 5 randomised roundings miss the optimum on 3 of
    the 15 pairs by 0.2–0.6 %; with 20 they find it on all.
    """
    scene, lib = floorplan
    qs, qg = scene.named(pair[0]), scene.named(pair[1])
    opt = floorplan_optima[pair][0]
    r = gcs_relaxation(lib, qs, qg)
    assert r.status is ReferenceStatus.SOLVED
    assert r.lower_bound <= opt * (1 + REL)
    assert r.cost >= opt * (1 - REL)
    assert r.lower_bound >= np.linalg.norm(qg - qs) * (1 - REL)
    assert r.relaxation is not None and r.relaxation.rounded_paths >= 1
    r20 = gcs_relaxation(lib, qs, qg, GCSRelaxationParams(max_rounded_paths=20))
    assert close(r20.cost, opt), (r20.cost, opt)
    assert close(r20.lower_bound, r.lower_bound, 1e-5)


def test_floorplan_default_rounding_mostly_optimal(floorplan, floorplan_optima):
    scene, lib = floorplan
    hits = sum(
        close(gcs_relaxation(lib, scene.named(a), scene.named(b)).cost, floorplan_optima[(a, b)][0])
        for a, b in NAMED_PAIRS
    )
    assert hits >= 12


# ---------------------------------------------------------------------------------------------
# small random graphs
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_random_graphs_exact_search_equals_brute_force(seed):
    d = 2 if seed % 2 == 0 else 3
    lib, rng = random_boxes(seed, n=7, d=d)
    for _ in range(2):
        qs, qg = (
            lib.regions[int(k)].sample("area", 1, rng)[0]
            for k in rng.choice(len(lib.regions), 2, replace=False)
        )
        opt, _, _ = brute_force(lib, qs, qg)
        exact = gcs_star(lib, qs, qg, GCSStarParams(domination="none"))
        assert exact.status is ReferenceStatus.SOLVED and close(exact.cost, opt)
        assert exact.pruned == 0
        sampled = gcs_star(lib, qs, qg)  # pruning never makes it better than the optimum
        assert sampled.status is ReferenceStatus.SOLVED and sampled.cost >= opt * (1 - REL)
        many = gcs_star(lib, qs, qg, GCSStarParams(samples_per_vertex=30))
        assert many.cost >= opt * (1 - REL)
        relax = gcs_relaxation(lib, qs, qg)
        assert relax.lower_bound <= opt * (1 + REL) and relax.cost >= opt * (1 - REL)


def test_relaxation_is_exact_on_a_chain():
    """With a single simple path the relaxation is tight: bound = rounded cost = restriction."""
    boxes = [HPolytope.from_box([i, 0.0], [i + 1.5, 1.0 + 0.3 * (i % 2)]) for i in range(6)]
    lib = RegionLibrary(boxes, executor=None)
    qs, qg = np.array([0.2, 0.9]), np.array([6.3, 0.1])
    opt, seq, n = brute_force(lib, qs, qg)
    r = gcs_relaxation(lib, qs, qg)
    assert n == 1 and r.region_sequence == seq
    assert close(r.cost, opt) and close(r.lower_bound, opt, 1e-6)


def _edges_on_simple_paths(adj, s, t):
    out = set()

    def walk(p):
        if p[-1] == t:
            out.update(frozenset(e) for e in itertools.pairwise(p))
            return
        for w in adj[p[-1]]:
            if w not in p:
                walk(p + [w])

    walk([s])
    return out


def test_st_block_matches_enumeration():
    """Preprocessing keeps exactly the edges on some simple s–t path."""
    rng = np.random.default_rng(3)
    for _ in range(30):
        n = int(rng.integers(4, 9))
        edges = [(u, v) for u, v in itertools.combinations(range(n), 2) if rng.random() < 0.35]
        s, t = 0, n - 1
        adj = {u: set() for u in range(n)}
        for u, v in edges:
            adj[u].add(v)
            adj[v].add(u)
        on_path = _edges_on_simple_paths(adj, s, t)
        got = {frozenset(edges[k]) for k in st_block(n, edges, s, t)}
        assert got == on_path


def test_preprocessing_removes_dead_ends_and_keeps_the_bound():
    # a chain with a side branch (regions 5, 6 hang off region 2)
    boxes = [HPolytope.from_box([i, 0.0], [i + 1.5, 1.0]) for i in range(5)]
    boxes += [
        HPolytope.from_box([2.6, 0.5], [2.9, 3.0]),
        HPolytope.from_box([2.0, 2.5], [4.0, 4.0]),
    ]
    lib = RegionLibrary(boxes, executor=None)
    qs, qg = np.array([0.2, 0.5]), np.array([5.3, 0.5])
    on = gcs_relaxation(lib, qs, qg)
    off = gcs_relaxation(lib, qs, qg, GCSRelaxationParams(preprocessing=False))
    assert on.relaxation.edges_removed == 4 and off.relaxation.edges_removed == 0
    assert close(on.cost, off.cost) and close(on.lower_bound, off.lower_bound, 1e-6)


def test_relaxation_program_shape():
    """Lean formulation: one (φ, y, z, ℓ) block per directed edge, cones only Zero/NonNeg/SOC."""
    lib, _ = random_boxes(1, n=6, d=3)
    solver = RestrictionSolver(lib.regions)
    edges = np.array([e for F in lib.interfaces for e in ((F.u, F.v), (F.v, F.u))])
    prog = build_relaxation(
        solver.rows,
        edges,
        np.array([0]),
        np.array([1]),
        lib.regions[0].chebyshev()[0],
        lib.regions[1].chebyshev()[0],
    )
    d, E, R = 3, len(edges), len(prog.regions)
    assert prog.A.shape[1] == E * (2 * d + 2) + 1 + (d + 2) + R  # + one flow per region
    names = {type(c).__name__ for c in prog.cones}
    assert names == {"ZeroConeT", "NonnegativeConeT", "SecondOrderConeT"}


# ---------------------------------------------------------------------------------------------
# statuses of the pure functions
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("fn", [gcs_star, gcs_relaxation])
def test_outside_and_unreachable(fn):
    boxes = [
        HPolytope.from_box([0, 0], [1, 1]),
        HPolytope.from_box([0.5, 0], [2, 1]),
        HPolytope.from_box([5, 5], [6, 6]),
    ]
    lib = RegionLibrary(boxes, executor=None)
    inside, far, nowhere = np.array([0.2, 0.5]), np.array([5.5, 5.5]), np.array([3.0, 3.0])
    r = fn(lib, nowhere, inside)
    assert r.status is ReferenceStatus.START_OUTSIDE and not r.solved and r.socps == 0
    assert "start" in r.reason and r.waypoints.shape == (0, 2) and math.isinf(r.cost)
    assert fn(lib, inside, nowhere).status is ReferenceStatus.GOAL_OUTSIDE
    assert fn(lib, inside, far).status is ReferenceStatus.UNREACHABLE
    with pytest.raises(ValueError, match="dimension"):
        fn(lib, np.zeros(3), inside)


@pytest.mark.parametrize("fn", [gcs_star, gcs_relaxation])
def test_should_stop_gives_timeout(floorplan, fn):
    scene, lib = floorplan
    r = fn(lib, scene.named("start"), scene.named("goal"), should_stop=lambda: True)
    assert r.status is ReferenceStatus.TIMEOUT and not r.solved


def test_params_validate():
    with pytest.raises(ValueError):
        GCSStarParams(samples_per_vertex=0)
    with pytest.raises(ValueError):
        GCSStarParams(domination="exact")
    with pytest.raises(ValueError):
        GCSStarParams(sample_mode="center", samples_per_vertex=3)
    with pytest.raises(ValueError):
        GCSRelaxationParams(flow_tolerance=-1.0)
    assert GCSStarParams().timeout == 60.0 and GCSStarParams().samples_per_vertex == 1
    p = GCSRelaxationParams()
    assert (p.max_rounded_paths, p.max_rounding_trials, p.flow_tolerance) == (5, 100, 1e-5)


# ---------------------------------------------------------------------------------------------
# through OMPL
# ---------------------------------------------------------------------------------------------


def _setup(dim, lo=0.0, hi=10.0):
    from ompl_gcscert.ompl import ob, og

    space = ob.RealVectorStateSpace(dim)
    bounds = ob.RealVectorBounds(dim)
    bounds.setLow(lo)
    bounds.setHigh(hi)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(ob.StateValidityCheckerFn(lambda s: True))
    return ss


def _set_query(ss, qs, qg):
    from ompl_gcscert.ompl import ob

    space = ss.getStateSpace()
    a, b = ob.State(space), ob.State(space)
    for i in range(len(qs)):
        a[i], b[i] = float(qs[i]), float(qg[i])
    ss.setStartAndGoalStates(a, b)


@pytest.fixture
def quiet_ompl():
    from ompl_gcscert.ompl import ou

    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_ERROR)
    yield
    ou.setLogLevel(level)


@pytest.mark.parametrize("name", ["GCSStar", "GCSRelaxation"])
def test_ompl_solves_with_the_claimed_cost(floorplan, quiet_ompl, name):
    from ompl_gcscert.ompl import ob, og
    from ompl_gcscert.planners import reference
    from ompl_gcscert.certify.validators import make_setup

    scene, lib = floorplan
    ss = make_setup(scene)
    qs, qg = scene.named("start"), scene.named("room_ne")
    _set_query(ss, qs, qg)
    planner = getattr(reference, name)(ss.getSpaceInformation(), lib, scene)
    # the seed the optimum below was checked with (by default each run draws one from OMPL's RNG,
    # and GCS*'s sampled domination is not exact for every seed)
    assert planner.params().setParam("seed", "0")
    ss.setPlanner(planner)
    status = ss.solve(10.0)
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    assert ss.haveExactSolutionPath()
    path = ss.getSolutionPath()
    assert isinstance(path, og.PathGeometric)
    props = planner.run_properties()
    claimed = float(props["claimed cost REAL"])
    assert math.isclose(path.length(), claimed, rel_tol=1e-12)
    assert math.isclose(claimed, planner.last_result.cost, rel_tol=1e-12)
    assert int(props["region sequence length INTEGER"]) == len(planner.last_result.region_sequence)
    assert int(props["socps solved INTEGER"]) >= 1
    pd = ob.PlannerData(ss.getSpaceInformation())
    planner.getPlannerData(pd)
    got = {k.key(): k.data() for k in pd.properties}
    assert got["claimed cost REAL"] == props["claimed cost REAL"]
    assert "param timeout REAL" in got
    opt = brute_force(lib, qs, qg, max_len=9)[0]
    assert close(claimed, opt)
    planner.clear()
    assert planner.last_result is None


def test_ompl_start_outside_every_region(floorplan, quiet_ompl):
    from ompl_gcscert.ompl import ob
    from ompl_gcscert.planners.reference import GCSStar
    from ompl_gcscert.certify.validators import make_setup

    scene, lib = floorplan
    ss = make_setup(scene)
    # collision-free (4 cm clearance by the pillar's corner) but outside the boxes, which inflate
    # the pillar by a square
    q = np.array([6.83, 1.83])
    assert scene.is_valid(q) and lib.regions_containing(q).size == 0
    _set_query(ss, q, scene.named("goal"))
    planner = GCSStar(ss.getSpaceInformation(), lib, scene)
    ss.setPlanner(planner)
    status = ss.solve(5.0)
    assert not ss.haveExactSolutionPath()
    assert status.getStatus() == ob.PlannerStatus.INVALID_START
    assert planner.run_properties()["outcome STRING"] == "start_outside"
    assert "start" in planner.run_properties()["reason STRING"]


def test_ompl_internal_error_is_a_crash(floorplan, quiet_ompl, monkeypatch, caplog):
    from ompl_gcscert.ompl import ob
    from ompl_gcscert.planners.reference import GCSRelaxation

    scene, lib = floorplan
    ss = _setup(2)
    _set_query(ss, scene.named("start"), scene.named("goal"))
    planner = GCSRelaxation(ss.getSpaceInformation(), lib, scene)

    def boom(*a, **k):
        raise RuntimeError("internal failure")

    monkeypatch.setattr(planner, "solve_query", boom)
    ss.setPlanner(planner)
    status = ss.solve(5.0)
    assert status.getStatus() == ob.PlannerStatus.CRASH
    assert not ss.haveExactSolutionPath()
    assert "internal failure" in caplog.text


def test_ompl_setup_rejects_other_dimension_or_scene(floorplan, quiet_ompl):
    from ompl_gcscert.planners.reference import GCSRelaxation, GCSStar

    scene, lib = floorplan
    lib3, _ = random_boxes(0, n=4, d=3)
    ss = _setup(2)
    ss.setPlanner(GCSStar(ss.getSpaceInformation(), lib3, None))
    with pytest.raises(ValueError, match="dimension"):
        ss.setup()
    other = RegionLibrary(
        lib.regions,
        meta={"scene": "floorplan2d", "scene_hash": "0" * 64},
        interfaces=lib.interfaces,
        executor=None,
    )
    ss = _setup(2)
    ss.setPlanner(GCSRelaxation(ss.getSpaceInformation(), other, scene))
    with pytest.raises(ValueError, match="scene"):
        ss.setup()


def test_ompl_benchmark_logs_our_properties(floorplan, quiet_ompl, tmp_path):
    from ompl_gcscert.harness.arena import read_log
    from ompl_gcscert.ompl import ot
    from ompl_gcscert.planners.reference import GCSRelaxation, GCSStar
    from ompl_gcscert.certify.validators import make_setup

    scene, lib = floorplan
    ss = make_setup(scene)
    _set_query(ss, scene.named("room_sw"), scene.named("room_ne"))
    si = ss.getSpaceInformation()
    bench = ot.Benchmark(ss, "reference")
    bench.addPlanner(GCSStar(si, lib, scene))
    bench.addPlanner(GCSRelaxation(si, lib, scene))
    seen = []

    def post_run(planner, run):
        try:
            seen.append((planner.getName(), run["claimed cost REAL"], run["socps solved INTEGER"]))
            run["judged BOOLEAN"] = "1"
        except Exception as exc:  # noqa: BLE001 - an exception here would abort the benchmark
            seen.append(("error", repr(exc), ""))

    bench.setPostRunEvent(ot.PostSetupEvent(post_run))
    req = ot.Benchmark.Request(5.0, 1000.0, 2)
    req.displayProgress = False
    req.saveConsoleOutput = False
    req.simplify = False
    bench.benchmark(req)
    assert [s[0] for s in seen] == ["GCSStar"] * 2 + ["GCSRelaxation"] * 2
    assert all(float(c) > 0 and int(n) > 0 for _, c, n in seen)
    out = tmp_path / "ref.log"
    bench.saveResultsToFile(str(out))
    log = read_log(out)
    by_name = {p.name: p for p in log.planners}  # Benchmark prefixes the planner type
    assert set(by_name) == {"geometric_GCSStar", "geometric_GCSRelaxation"}
    for p in log.planners:
        assert len(p.runs) == 2
        for k in range(2):
            run = p.run(k)
            assert run["claimed cost"] > 0 and run["judged"] in (1, True)
            assert run["region sequence length"] >= 2 and run["socps solved"] >= 1
            assert run["param timeout"] == 60.0
    relax = by_name["geometric_GCSRelaxation"]
    for k in range(2):
        run = relax.run(k)
        assert 0 < run["relaxation lower bound"] <= run["claimed cost"] * (1 + REL)


def test_ompl_termination_condition_stops_the_search(floorplan, quiet_ompl):
    from ompl_gcscert.ompl import ob
    from ompl_gcscert.planners.reference import GCSRelaxation, GCSStar

    scene, lib = floorplan
    for cls in (GCSStar, GCSRelaxation):
        ss = _setup(2)
        _set_query(ss, scene.named("start"), scene.named("goal"))
        planner = cls(ss.getSpaceInformation(), lib, scene)
        ss.setPlanner(planner)
        status = ss.solve(ob.timedPlannerTerminationCondition(0.0))
        assert status.getStatus() == ob.PlannerStatus.TIMEOUT
        assert planner.last_result.status is ReferenceStatus.TIMEOUT


# ---------------------------------------------------------------------------------------------
# the shipped bimanual library: the reference's answers face the judge
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_bimanual_reference_answers_face_verify_path():
    """Some GCS* task answers on the scaled 14-DOF library collide (count reported, not fixed)."""
    from ompl_gcscert.certify.certificate import verify_path

    scene = load_scene("bimanual_shelf")
    name = tomllib.loads((scenes_dir() / "bimanual_shelf.toml").read_text())["default_library"]
    path = scenes_dir() / "bimanual_shelf" / f"{name}.npz"
    if not path.is_file():
        pytest.skip(f"no shipped library {path}")
    lib = RegionLibrary.load(path, scene)
    named = scene.named_configurations
    pairs = [
        (a, b)
        for a, b in itertools.combinations(sorted(named), 2)
        if lib.connects(named[a], named[b])
    ]
    assert pairs
    solver = RestrictionSolver(lib.regions)
    verdicts = []
    for a, b in pairs:
        r = gcs_star(lib, named[a], named[b], solver=solver)
        if r.solved:
            verdicts.append((a, b, verify_path(scene, r.waypoints, 2000)))
    failing = [(a, b, v.max_penetration_mm) for a, b, v in verdicts if not v.certified]
    print(
        f"\nGCS* on {len(pairs)} task queries: {len(verdicts)} answers, {len(failing)} fail "
        f"verify_path: " + ", ".join(f"{a}-{b} {mm:.1f} mm" for a, b, mm in failing)
    )
    assert verdicts and failing


def test_spatial_two_cycle_cuts_keep_a_valid_tighter_bound(floorplan, floorplan_optima):
    scene, lib = floorplan
    for a, b in NAMED_PAIRS[:6]:
        qs, qg = scene.named(a), scene.named(b)
        plain = gcs_relaxation(lib, qs, qg)
        cut = gcs_relaxation(lib, qs, qg, GCSRelaxationParams(spatial_two_cycle_cuts=True))
        assert cut.lower_bound >= plain.lower_bound * (1 - 1e-6)
        assert cut.lower_bound <= floorplan_optima[(a, b)][0] * (1 + REL)


def test_active_rows_give_the_full_programs_optimum():
    """Restrictions over the rows that matter equal those over all rows (and convex.py's)."""
    from ompl_gcscert.geometry.convex import region_path_restriction

    rng = np.random.default_rng(5)
    d, k = 14, 5
    regions = []
    for i in range(k):
        c = np.zeros(d)
        c[0] = i
        A = rng.normal(size=(60, d))
        A /= np.linalg.norm(A, axis=1, keepdims=True)
        regions.append(HPolytope(A, A @ c + rng.uniform(0.7, 1.5, 60)))
    lean, full = RestrictionSolver(regions), RestrictionSolver(regions, active_set=False)
    qs = np.zeros(d)
    for trial in range(6):
        qg = np.zeros(d)
        qg[0] = k - 1
        qg[1:] = rng.normal(scale=0.1, size=d - 1)
        for end_in_last in (True, False):
            if not end_in_last:
                qg = qg + rng.normal(size=d)
            seq = list(range(k))
            a = lean.restriction(seq, qs, qg, end_in_last=end_in_last)
            b = full.restriction(seq, qs, qg, end_in_last=end_in_last)
            c = region_path_restriction(regions, qs, qg, goal_in_last=end_in_last)
            assert close(a.cost, b.cost, 1e-7) and close(b.cost, c.cost, 1e-7)
            for j, u in enumerate(seq):  # every knot satisfies every row of its regions
                assert regions[u].contains(a.waypoints[j + 1], tol=1e-6)
    assert lean.socps >= lean.restrictions and full.socps == full.restrictions
    assert sum(h.mean() for h in lean.active_rows) / k < 1.0


@pytest.mark.parametrize("pair", NAMED_PAIRS[:5], ids=lambda p: "-".join(p))
def test_relaxation_with_integral_flows_is_the_restriction(floorplan, floorplan_optima, pair):
    """Fixing φ to a region path's indicator turns the relaxation into that path's restriction."""
    import clarabel
    import scipy.sparse as sp

    from ompl_gcscert.geometry.clarabel import clarabel_settings

    scene, lib = floorplan
    qs, qg = scene.named(pair[0]), scene.named(pair[1])
    opt, seq, _ = floorplan_optima[pair]
    solver = RestrictionSolver(lib.regions)
    edges = np.array([e for F in lib.interfaces for e in ((F.u, F.v), (F.v, F.u))])
    start, goal = lib.regions_containing(qs), lib.regions_containing(qg)
    prog = build_relaxation(solver.rows, edges, start, goal, qs, qg)
    c_r, c_s, c_t = prog.phi_columns
    on = set(itertools.pairwise(seq))
    phi = np.concatenate(
        [
            [1.0 if (int(u), int(v)) in on else 0.0 for u, v in prog.edges],
            [1.0 if int(r) == seq[0] else 0.0 for r in prog.start],
            [1.0 if int(r) == seq[-1] else 0.0 for r in prog.goal],
        ]
    )
    cols = np.concatenate([c_r, c_s, c_t])
    fix = sp.csc_matrix(
        (np.ones(cols.size), (np.arange(cols.size), cols)), shape=(cols.size, prog.A.shape[1])
    )
    A = sp.vstack([prog.A, fix]).tocsc()
    b = np.concatenate([prog.b, phi])
    cones = [*prog.cones, clarabel.ZeroConeT(cols.size)]
    sol = clarabel.DefaultSolver(prog.P, prog.q, A, b, cones, clarabel_settings()).solve()
    assert str(sol.status) == "Solved"
    assert close(sol.obj_val, opt, 1e-6), (sol.obj_val, opt)


def test_an_almost_infeasible_program_is_never_a_solved_path(floorplan, monkeypatch):
    """Clarabel's AlmostPrimalInfeasible means what it means in geometry.convex (one glue): no
    path, and no claim of unreachability either (the relaxation reports a solver failure)."""
    import clarabel

    from ompl_gcscert.geometry.clarabel import ConvexStatus

    scene, lib = floorplan
    qs, qg = scene.named(NAMED_PAIRS[0][0]), scene.named(NAMED_PAIRS[0][1])
    real = clarabel.DefaultSolver

    class AlmostInfeasible:
        def __init__(self, *args):
            self.inner = real(*args)

        def __getattr__(self, name):
            return getattr(self.inner, name)

        def solve(self):
            sol = self.inner.solve()
            return type("Sol", (), {"status": clarabel.SolverStatus.AlmostPrimalInfeasible,
                                    "x": sol.x, "obj_val": sol.obj_val,
                                    "obj_val_dual": sol.obj_val_dual,
                                    "iterations": sol.iterations})()

    seq = [int(lib.regions_containing(qs)[0])]
    assert gcs_star(lib, qs, qg, GCSStarParams()).solved
    monkeypatch.setattr(clarabel, "DefaultSolver", AlmostInfeasible)
    r = RestrictionSolver(lib.regions).restriction(seq, qs, qg, end_in_last=False)
    assert r.status is ConvexStatus.FAILED and math.isinf(r.cost) and r.waypoints.shape == (0, 2)
    star = gcs_star(lib, qs, qg, GCSStarParams())
    assert not star.solved and star.waypoints.shape == (0, 2)
    relax = gcs_relaxation(lib, qs, qg, GCSRelaxationParams())
    assert relax.status is ReferenceStatus.SOLVER_FAILED and not relax.solved
    assert "AlmostPrimalInfeasible" in relax.reason


def test_relaxation_too_large_for_the_machine_is_refused_before_it_is_built(floorplan):
    scene, lib = floorplan
    qs, qg = scene.named(NAMED_PAIRS[0][0]), scene.named(NAMED_PAIRS[0][1])
    r = gcs_relaxation(lib, qs, qg, GCSRelaxationParams(max_nonzeros=10))
    assert r.status is ReferenceStatus.SOLVER_FAILED and "nonzeros" in r.reason and r.socps == 0
    assert gcs_relaxation(lib, qs, qg, GCSRelaxationParams(max_nonzeros=0)).solved
