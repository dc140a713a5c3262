"""Our planners used as an OMPL user's script uses OMPL's own (issue #16).

Parameters through ``params()``, a Benchmark log and a Planner Arena database that list them,
one experiment per query in the harness, ``PlannerData`` with the roadmap, per-run seeds from
OMPL's RNG, path files, and our log messages under OMPL's log level and output handler.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math

import numpy as np
import pytest
from arena_tools import assert_same_db, db_rows, dump_db, run_ompl_script
from floor_library import QUERIES, free_library

from ompl_gcscert.certify.validators import make_setup
from ompl_gcscert.harness.arena import logs_to_sqlite, merge_logs, read_log
from ompl_gcscert.harness.benchmark import run_benchmark
from ompl_gcscert.ompl import forward_log_to_ompl, ob, og, ot, ou
from ompl_gcscert.planners.base import VertexTag
from ompl_gcscert.planners.certified import CertifiedGCS
from ompl_gcscert.planners.path_file import path_geometric, read_path, write_path
from ompl_gcscert.planners.properties import param_text
from ompl_gcscert.planners.reference import DrakeGCS, GCSRelaxation, GCSStar
from ompl_gcscert.scene import load_scene

PLANNERS = (CertifiedGCS, GCSStar, GCSRelaxation, DrakeGCS)
#: (parameter, text, value it sets) per planner, and a text the planner refuses
EXAMPLES = {
    CertifiedGCS: ([("rounds", "3", 3), ("polish", "off", False), ("sampler", "area", "area"),
                    ("L", "2.5", 2.5), ("L", "auto", None), ("seed", "11", 11)], ("rounds", "0")),
    GCSStar: ([("samples_per_vertex", "4", 4), ("domination", "none", "none")], ("tol", "-1")),
    GCSRelaxation: ([("max_rounded_paths", "7", 7), ("two_cycle_cuts", "0", False)],
                    ("max_rounded_paths", "many")),
    DrakeGCS: ([("order", "2", 2), ("rounding_seed", "3", 3)], ("mode", "everything")),
}  # fmt: skip


@pytest.fixture(scope="module")
def scene():
    return load_scene("floorplan2d")


@pytest.fixture(scope="module")
def library(scene):
    return free_library(scene)


@pytest.fixture(scope="module")
def library_file(library, tmp_path_factory):
    return str(library.save(tmp_path_factory.mktemp("lib") / "free.npz"))


@pytest.fixture
def quiet():
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_WARN)
    yield
    ou.setLogLevel(level)


def _setup(scene, start=(1.0, 1.0), goal=(8.8, 1.0)):
    ss = make_setup(scene)
    a, b = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
    for i in range(scene.dim):
        a[i], b[i] = float(start[i]), float(goal[i])
    ss.setStartAndGoalStates(a, b)
    return ss


def _names(planner) -> list[str]:
    names = ou.vectorString()
    planner.params().getParamNames(names)
    return list(names)


def _values(planner) -> dict[str, str]:
    values = ou.mapStringToString()
    planner.params().getParams(values)
    return {kv.key(): kv.data() for kv in values}


def _request(time_limit: float, runs: int):
    req = ot.Benchmark.Request(time_limit, 1024.0, runs)
    req.displayProgress = False
    req.saveConsoleOutput = False
    return req


# ----------------------------------------------------------------------------------------------
# parameters


@pytest.mark.parametrize("cls", PLANNERS, ids=lambda c: c.NAME)
def test_every_setting_is_an_ompl_parameter(scene, library, quiet, cls):
    si = make_setup(scene).getSpaceInformation()
    planner = cls(si, library, scene)
    fields = [f.name for f in dataclasses.fields(cls.PARAMS)]
    assert sorted(_names(planner)) == sorted(fields)
    defaults = cls.PARAMS()
    assert _values(planner) == {f: param_text(getattr(defaults, f)) for f in fields}
    for f in fields:
        assert planner.params().getParam(f).getRangeSuggestion()
        assert planner.params().hasParam(f)
    examples, (bad_name, bad_text) = EXAMPLES[cls]
    for name, text, value in examples:
        assert planner.params().setParam(name, text)
        assert getattr(planner.config, name) == value
        assert _values(planner)[name] == param_text(value)
    before = planner.config
    assert not planner.params().setParam(bad_name, bad_text)  # OMPL's answer: False, a warning
    assert planner.config == before
    assert not planner.params().setParam("no_such_parameter", "1")
    assert f"{examples[0][0]} = {examples[0][1]}" in planner.settings()  # OMPL's own text
    assert isinstance(planner.config, cls.PARAMS)


def test_parameters_are_the_dataclasses_and_exported():
    from ompl_gcscert import GCSRelaxationParams, GCSStarParams, PlannerParams

    assert PlannerParams().seed is None and GCSStarParams().seed is None
    assert GCSRelaxationParams(seed=3).seed == 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        PlannerParams().rounds = 2  # type: ignore[misc]


def test_setting_a_parameter_prepares_the_planner_again(scene, library, quiet):
    ss = _setup(scene)
    planner = CertifiedGCS(ss.getSpaceInformation(), library, scene)
    ss.setPlanner(planner)
    assert ss.solve(5.0)
    engine = planner.engine
    assert planner.params().setParam("seed", "5")  # the seed: a new run, the same engine
    assert planner.engine is engine and planner.run_seed is None
    assert planner.params().setParam("rounds", "2")  # anything else: built anew
    assert planner.engine is None
    assert ss.solve(5.0) and planner.engine.params.rounds == 2 and planner.run_seed == 5
    drake = DrakeGCS(ss.getSpaceInformation(), library, scene)
    assert drake.params().setParam("mode", "full") and drake.getName() == "DrakeGCS-full"
    assert drake.params().setParam("mode", "corridor") and drake.getName() == "DrakeGCS"


# ----------------------------------------------------------------------------------------------
# Benchmark logs and Planner Arena


@pytest.fixture(scope="module")
def two_settings_log(scene, library, tmp_path_factory):
    """A Benchmark of CertifiedGCS in two settings and GCSStar, 2 runs each, as a user writes it;
    the post-run event records each run's roadmap size."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_WARN)
    try:
        ss = _setup(scene)
        si = ss.getSpaceInformation()
        bench = ot.Benchmark(ss, "two_settings")
        first = CertifiedGCS(si, library, scene)
        first.params().setParam("rounds", "2")
        second = CertifiedGCS(si, library, scene)
        second.params().setParam("rounds", "3")
        second.params().setParam("polish", "0")
        for p in (first, second, GCSStar(si, library, scene)):
            bench.addPlanner(p)
        sizes = []

        def post(planner, run):
            if isinstance(planner, CertifiedGCS):
                rm = planner.engine.roadmap
                vias = sum(len(e.via) for e in rm.edges.values() if e.certified)
                n_path = len(planner.last_result.path)  # Benchmark may have simplified pdef's
                sizes.append((int(run["graph states INTEGER"]), len(rm.nodes) + vias + n_path))

        bench.setPostRunEvent(ot.PostSetupEvent(post))
        bench.benchmark(_request(3.0, 2))
        path = tmp_path_factory.mktemp("log") / "two_settings.log"
        bench.saveResultsToFile(str(path))
    finally:
        ou.setLogLevel(level)
    return path, sizes


def test_a_benchmark_log_lists_every_parameter(two_settings_log):
    path, sizes = two_settings_log
    log = read_log(path)
    fields = {f.name for f in dataclasses.fields(CertifiedGCS.PARAMS)}
    a, b, star = log.planners
    assert (a.name, b.name, star.name) == ("geometric_CertifiedGCS",) * 2 + ("geometric_GCSStar",)
    assert fields <= set(a.config) and fields <= set(b.config)
    assert (a.config["rounds"], b.config["rounds"], b.config["polish"]) == ("2", "3", "0")
    assert {f.name for f in dataclasses.fields(GCSStar.PARAMS)} <= set(star.config)
    assert "Aware of the following parameters: L certificate connect_k" in log.experiment.setup
    # the log's graph size is the roadmap's: a vertex per node and via point, plus the path
    assert len(sizes) == 4 and all(logged == ours for logged, ours in sizes)


def test_planner_arena_tells_two_settings_of_a_planner_apart(two_settings_log, tmp_path):
    path, _ = two_settings_log
    db = tmp_path / "arena.db"
    logs_to_sqlite([path], db)
    configs = db_rows(db, "SELECT name, settings FROM plannerConfigs ORDER BY id")
    assert [n for n, _ in configs] == ["geometric_CertifiedGCS"] * 2 + ["geometric_GCSStar"]
    assert configs[0][1] != configs[1][1]
    assert "rounds = 2\n;" in configs[0][1] and "rounds = 3\n;" in configs[1][1]
    per_config = db_rows(db, "SELECT plannerid, COUNT(*) FROM runs GROUP BY plannerid")
    assert sorted(n for _, n in per_config) == [2, 2, 2]


def test_the_two_settings_database_is_ompl_scripts(two_settings_log, tmp_path, ompl_script):
    path, _ = two_settings_log
    ours, theirs = tmp_path / "ours.db", tmp_path / "theirs.db"
    logs_to_sqlite([path], ours)
    run_ompl_script(ompl_script, [path], theirs)
    assert_same_db(dump_db(ours), dump_db(theirs))


ARMS = ["CertifiedGCS", "GCSStar", "RRTConnect", "RRTConnect+cert"]


@pytest.fixture(scope="module")
def harness_run(library_file, tmp_path_factory):
    return run_benchmark(
        "floorplan2d", library_file, QUERIES, ARMS, runs=1, time_limit=1.0,
        out_dir=tmp_path_factory.mktemp("bench") / "b", planner_params={"rounds": "2"},
    )  # fmt: skip


def test_the_harness_writes_one_experiment_per_query_with_every_arm(harness_run):
    res = harness_run
    assert not [r for r in res.records if r.crashed or r.error]
    exps = db_rows(res.db, "SELECT id, name, query FROM experiments ORDER BY id")
    assert [(n, q) for _, n, q in exps] == [("gcscert/a", "a"), ("gcscert/b", "b")]
    names = {"geometric_" + a for a in ("CertifiedGCS", "GCSStar", "RRTConnect", "RRTConnect+cert")}
    for eid, _, _ in exps:
        got = db_rows(
            res.db,
            "SELECT DISTINCT p.name FROM runs r JOIN plannerConfigs p ON p.id = r.plannerid "
            "WHERE r.experimentid = ?",
            (eid,),
        )
        assert {n for (n,) in got} == names
    validators = dict(
        db_rows(
            res.db,
            "SELECT DISTINCT p.name, r.validator FROM runs r JOIN plannerConfigs p "
            "ON p.id = r.plannerid",
        )
    )
    assert validators["geometric_RRTConnect"] == "discrete"
    assert validators["geometric_RRTConnect+cert"] == "certificate"
    progress = db_rows(
        res.db,
        "SELECT COUNT(*) FROM progress g JOIN runs r ON r.id = g.runid JOIN plannerConfigs p "
        "ON p.id = r.plannerid WHERE p.name = 'geometric_CertifiedGCS'",
    )
    assert progress[0][0] >= 2  # our anytime curves, one experiment per query
    assert sorted(p.name for p in (res.out_dir / "logs").glob("*.log")) == ["a.log", "b.log"]


def test_the_harness_database_is_ompl_scripts(harness_run, tmp_path, ompl_script):
    res = harness_run
    logs = [res.out_dir / "logs" / "a.log", res.out_dir / "logs" / "b.log"]
    ours, theirs = tmp_path / "ours.db", tmp_path / "theirs.db"
    logs_to_sqlite(logs, ours)
    run_ompl_script(ompl_script, logs, theirs)
    assert_same_db(dump_db(ours), dump_db(theirs))
    # the harness's database is that, plus our anytime curves in the progress table
    skip = ("progress",)
    assert_same_db(dump_db(res.db, skip), dump_db(ours, skip))


def test_merge_logs_refuses_logs_of_other_experiments(two_settings_log, tmp_path):
    path, _ = two_settings_log
    other = tmp_path / "other.log"
    other.write_text(path.read_text().replace("2 runs per planner", "3 runs per planner", 1))
    with pytest.raises(ValueError, match="not one experiment"):
        merge_logs([path, other], tmp_path / "merged.log")
    merged = merge_logs([path, path], tmp_path / "twice.log", name="twice")
    log = read_log(merged)
    assert log.experiment.name == "twice" and len(log.planners) == 6


# ----------------------------------------------------------------------------------------------
# PlannerData


def test_planner_data_has_a_vertex_per_roadmap_node(scene, library, quiet):
    ss = _setup(scene)
    si = ss.getSpaceInformation()
    planner = CertifiedGCS(si, library, scene)
    planner.params().setParam("rounds", "6")  # up to 32 samples per interface
    ss.setPlanner(planner)
    assert ss.solve(10.0) and ss.haveExactSolutionPath()
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    roadmap = planner.engine.roadmap
    tags = [data.getVertex(i).getTag() for i in range(data.numVertices())]
    certified = [(k, e) for k, e in roadmap.edges.items() if e.certified]
    path = ss.getSolutionPath()
    assert len(roadmap.nodes) > 100 and certified
    assert tags.count(VertexTag.NODE) == len(roadmap.nodes)
    assert tags.count(VertexTag.VIA) == sum(len(e.via) for _, e in certified)
    assert tags.count(VertexTag.SOLUTION) == path.getStateCount()
    assert data.numVertices() == len(tags)
    assert (
        data.numEdges() == 2 * sum(len(e.via) + 1 for _, e in certified) + path.getStateCount() - 1
    )
    for i in (0, len(roadmap.nodes) // 2, len(roadmap.nodes) - 1):  # node i is vertex i
        state = data.getVertex(i).getState()
        assert [state[j] for j in range(2)] == list(roadmap.nodes[i])
    (a, b), _ = certified[0]
    assert data.edgeExists(a, b) and data.edgeExists(b, a)
    assert data.numStartVertices() == 1 and data.numGoalVertices() == 1
    start = data.getStartVertex(0).getState()
    assert (start[0], start[1]) == (path.getState(0)[0], path.getState(0)[1])
    props = {kv.key(): kv.data() for kv in data.properties}
    assert props["seed INTEGER"] == str(planner.run_seed) and "claimed cost REAL" in props


def test_the_references_export_their_path(scene, library, quiet):
    ss = _setup(scene)
    planner = GCSStar(ss.getSpaceInformation(), library, scene)
    ss.setPlanner(planner)
    assert ss.solve(10.0)
    data = ob.PlannerData(ss.getSpaceInformation())
    planner.getPlannerData(data)
    assert data.numVertices() == ss.getSolutionPath().getStateCount()
    assert data.numEdges() == data.numVertices() - 1


# ----------------------------------------------------------------------------------------------
# seeds


def _runs(scene, library, settings: dict[str, str], runs: int = 3):
    """Run an ot.Benchmark of CertifiedGCS; per run (seed, solution length, the engine)."""
    ss = _setup(scene)
    planner = CertifiedGCS(ss.getSpaceInformation(), library, scene)
    for k, v in settings.items():
        assert planner.params().setParam(k, v)
    bench = ot.Benchmark(ss, "seeds")
    bench.addPlanner(planner)
    out = []

    def post(p, run):
        out.append((planner.run_seed, float(run["solution length REAL"]), planner.engine))

    bench.setPostRunEvent(ot.PostSetupEvent(post))
    bench.benchmark(_request(10.0, runs))
    return out


#: settings whose answer depends on the samples: random round one, no polish, no shortcut
RANDOM = {"sampler": "area", "m0": "2", "rounds": "2", "polish": "0", "shortcut": "0"}


def test_runs_of_a_benchmark_differ_and_ompls_seed_reproduces_them(scene, library):
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)  # setSeed after sampling began: OMPL says so, and still seeds
    try:
        ou.RNG.setSeed(4242)
        first = _runs(scene, library, RANDOM)
        ou.RNG.setSeed(4242)
        again = _runs(scene, library, RANDOM)
        ou.RNG.setSeed(777)
        other = _runs(scene, library, RANDOM)
        pinned = _runs(scene, library, {**RANDOM, "seed": "7"})
    finally:
        ou.setLogLevel(level)
    assert len({s for s, _, _ in first}) == 3  # a seed per run, from OMPL's RNG
    assert len({length for _, length, _ in first}) > 1  # runCount > 1 measures the variance
    assert [x[:2] for x in first] == [x[:2] for x in again]  # ou.RNG.setSeed reproduces them
    assert [x[:2] for x in other] != [x[:2] for x in first]
    assert {s for s, _, _ in pinned} == {7} and len({length for _, length, _ in pinned}) == 1


def test_a_new_seed_keeps_the_prepared_engine(scene, library, quiet):
    runs = _runs(scene, library, {"rounds": "3"})  # the default sampler: round one is seed-free
    assert len({s for s, _, _ in runs}) == 3
    assert len({id(e) for _, _, e in runs}) == 1  # one engine for every run: streams reseeded
    seeded = _runs(scene, library, {"rounds": "2", "sampler": "area"})
    assert len({id(e) for _, _, e in seeded}) == 3  # round one depends on the seed: one per run


def test_clear_rewinds_the_engine_to_its_setup(scene, library, quiet):
    ss = _setup(scene)
    planner = CertifiedGCS(ss.getSpaceInformation(), library, scene)
    planner.params().setParam("seed", "3")
    ss.setPlanner(planner)
    ss.setup()
    n_setup = len(planner.engine.roadmap.nodes)
    assert ss.solve(5.0)
    first = ss.getSolutionPath().length()
    assert len(planner.engine.roadmap.nodes) > n_setup and planner.engine.roadmap.edges
    ss.clear()
    assert len(planner.engine.roadmap.nodes) == n_setup and not planner.engine.roadmap.edges
    assert ss.solve(5.0) and ss.getSolutionPath().length() == first  # the same run again


# ----------------------------------------------------------------------------------------------
# path files


def test_a_path_file_round_trip(scene, library, tmp_path, quiet):
    ss = _setup(scene)
    ss.setPlanner(CertifiedGCS(ss.getSpaceInformation(), library, scene))
    assert ss.solve(5.0)
    path = ss.getSolutionPath()
    file = write_path(
        tmp_path / "p.json", scene, path, planner="CertifiedGCS", info={"x": math.inf}
    )
    doc = json.loads(file.read_text())
    assert doc["scene"] == {"name": "floorplan2d", "geometry_hash": scene.geometry_hash,
                            "reference": scene.reference}  # fmt: skip
    assert doc["matrix"] == path.printAsMatrix()  # OMPL's own text
    pf = read_path(file, scene)
    back = path_geometric(ss.getSpaceInformation(), pf)
    assert isinstance(back, og.PathGeometric) and back.getStateCount() == path.getStateCount()
    for i in range(path.getStateCount()):
        assert [back.getState(i)[j] for j in range(2)] == [path.getState(i)[j] for j in range(2)]
    assert back.length() == path.length() and pf.planner == "CertifiedGCS"
    assert pf.info == {"x": "inf"}
    # a file with OMPL's text only is read from it
    only = tmp_path / "matrix.json"
    only.write_text(json.dumps({**{k: doc[k] for k in ("scene", "matrix")}}))
    assert np.allclose(read_path(only, scene).waypoints, pf.waypoints, rtol=1e-5)


def test_a_path_file_of_another_scene_is_refused(scene, tmp_path):
    file = write_path(tmp_path / "p.json", scene, np.array([[1.0, 1.0], [2.0, 1.0]]))
    other = load_scene("klink", k=2)
    with pytest.raises(ValueError, match="of scene 'floorplan2d'.*not of 'klink") as err:
        read_path(file, other)
    assert "\n" not in str(err.value)
    tampered = json.loads(file.read_text())
    tampered["waypoints"][0][0] = 3.0
    (tmp_path / "t.json").write_text(json.dumps(tampered))
    with pytest.raises(ValueError, match="different paths"):
        read_path(tmp_path / "t.json", scene)
    (tmp_path / "n.json").write_text("[1, 2]")
    with pytest.raises(ValueError, match="not a path file"):
        read_path(tmp_path / "n.json")


def test_plan_out_writes_a_path_file_and_replay_plays_it(library_file, tmp_path, capsys):
    from ompl_gcscert.cli.app import main

    out = tmp_path / "plan.json"
    rc = main(["plan", "floorplan2d", "1.0,1.0", "8.8,1.0", "--library", library_file,
               "--time", "5", "--out", str(out)])  # fmt: skip
    assert rc == 0
    pf = read_path(out, load_scene("floorplan2d"))
    assert pf.planner == "CertifiedGCS" and pf.info["certified"] is True
    assert np.allclose(pf.waypoints[[0, -1]], [[1.0, 1.0], [8.8, 1.0]])
    html = tmp_path / "replay.html"
    assert (
        main(["replay", "floorplan2d", "--path", str(out), "--out", str(html), "--frames", "10"])
        == 0
    )
    assert html.is_file() and "0 of 10 frames in collision" in capsys.readouterr().out
    assert main(["replay", "klink", "--path", str(out), "--out", str(html)]) == 2
    assert "not of 'klink" in capsys.readouterr().err
    assert main(["replay", "floorplan2d", "start:goal", "--path", str(out)]) == 2


# ----------------------------------------------------------------------------------------------
# logging


class Capture(ou.OutputHandler):
    """An OMPL output handler that keeps ``(text, level)`` of every message."""

    def __init__(self) -> None:
        super().__init__()
        self.messages: list[tuple[str, int]] = []

    def log(self, text, level, filename, line):
        self.messages.append((str(text), int(level)))


@pytest.fixture
def ompl_output():
    """Our messages into a Capture (OMPL's level and our logger's level restored afterwards)."""
    logger = logging.getLogger("ompl_gcscert")
    level, own = ou.getLogLevel(), logger.level
    logger.setLevel(logging.DEBUG)  # OMPL's level decides (another test's CLI may have set one)
    handler = Capture()
    ou.useOutputHandler(handler)
    yield handler
    ou.restorePreviousOutputHandler()
    ou.setLogLevel(level)
    logger.setLevel(own)


def _solve(scene, library, monkeypatch=None):
    ss = _setup(scene)
    planner = CertifiedGCS(ss.getSpaceInformation(), library, scene)
    if monkeypatch is not None:

        def boom(*a, **k):
            raise RuntimeError("an internal failure")

        monkeypatch.setattr(planner, "solve_query", boom)
    ss.setPlanner(planner)
    return ss.solve(5.0)


def test_our_messages_follow_ompls_log_level(scene, library, ompl_output, monkeypatch):
    ou.setLogLevel(ou.LOG_INFO)
    assert _solve(scene, library)
    ours = [(t, lv) for t, lv in ompl_output.messages if t.startswith("CertifiedGCS: ")]
    assert any(t.startswith("CertifiedGCS: solving on 6 regions") for t, _ in ours)
    assert {lv for _, lv in ours} == {int(ou.LOG_INFO)}
    ou.setLogLevel(ou.LOG_WARN)
    ompl_output.messages.clear()
    assert _solve(scene, library)
    assert not [t for t, _ in ompl_output.messages if t.startswith("CertifiedGCS: ")]
    ou.setLogLevel(ou.LOG_NONE)  # silence, crash tracebacks included
    status = _solve(scene, library, monkeypatch)
    assert status.getStatus() == ob.PlannerStatus.CRASH and ompl_output.messages == []
    ou.setLogLevel(ou.LOG_ERROR)
    status = _solve(scene, library, monkeypatch)
    assert status.getStatus() == ob.PlannerStatus.CRASH
    ((text, lv),) = ompl_output.messages
    assert lv == int(ou.LOG_ERROR) and text.startswith("CertifiedGCS crashed:")
    assert "Traceback" in text and "an internal failure" in text


def test_our_messages_look_like_ompls(capfd):
    logger = logging.getLogger("ompl_gcscert")
    level, own = ou.getLogLevel(), logger.level
    logger.setLevel(logging.DEBUG)
    try:
        ou.setLogLevel(ou.LOG_INFO)
        logger.info("CertifiedGCS: a message")
        logger.debug("CertifiedGCS: not shown at LOG_INFO")
        logger.warning("CertifiedGCS: a warning")
        out, err = capfd.readouterr()
        assert "Info:    CertifiedGCS: a message\n" in out and "not shown" not in out + err
        assert "Warning: CertifiedGCS: a warning\n         at line " in err
        ou.noOutputHandler()  # what ot.Benchmark does while it runs: nothing, and no error
        logger.error("CertifiedGCS: dropped")
        ou.restorePreviousOutputHandler()
        assert "dropped" not in "".join(capfd.readouterr())
        forward_log_to_ompl(False)  # back to Python logging
        try:
            assert logger.propagate and not [
                h for h in logger.handlers if type(h).__name__ == "OMPLLogHandler"
            ]
        finally:
            forward_log_to_ompl(True)
        assert not logger.propagate
    finally:
        ou.setLogLevel(level)
        logger.setLevel(own)
