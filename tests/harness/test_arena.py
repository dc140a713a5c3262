"""Benchmark log -> Planner Arena database (ompl_gcscert.arena).

The reference is OMPL's own converter (the ``ompl_script`` fixture, :mod:`arena_tools`).
"""

from __future__ import annotations

import math
import sqlite3
from pathlib import Path

import pytest
from arena_tools import assert_same_db as _assert_same
from arena_tools import dump_db as _dump
from arena_tools import run_ompl_script as _run_script

from ompl_gcscert.harness.arena import (
    ExperimentParameter,
    LogFormatError,
    Property,
    insert_progress,
    logs_to_sqlite,
    read_log,
)

# --------------------------------------------------------------------------------------------
# Logs
# --------------------------------------------------------------------------------------------

SYNTHETIC = """\
OMPL version 1.7.0
Experiment my benchmark
2 experiment properties
scene name STRING = two discs
max-speed REAL = 1.5
Running on testhost
Starting at 2024-01-02 03:04:05
<<<|
setup line 1
  indented line 2 
|>>>
<<<|
cpu: imaginary
|>>>
42 is the random seed
5 seconds per run
1024 MB per run
2 runs per planner
12.5 seconds spent to collect the data
2 enum types
status|Unknown status|Invalid start|Invalid goal|Unrecognized goal type|Timeout|Approximate solution|Exact solution|Crash
mode|slow|fast
2 planners
my planner A
2 common properties
range = 0.5
sampler name = uniform sampler
6 properties for each run
time REAL
solved BOOLEAN
status ENUM
note STRING
graph states INTEGER
mode ENUM
2 runs
0.25; 1; 6; all good here; 120; 1; 
0.5; 0; 4; ; ; 0; 
2 progress properties for each run
time REAL
best cost REAL
2 runs
0.1,inf,;0.2,3.5,;
0.1,nan,;
.
planner B
0 common properties
4 properties for each run
time REAL
solved BOOLEAN
simplification time REAL
extra metric REAL
2 runs
1.5; 1; 0.01; nan; 
2.5; 1; 0.02; 7; 
.
"""


@pytest.fixture(scope="session")
def real_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A log from ot.Benchmark: RRTConnect and PRM on a 2-D box with a disc, 3 runs each."""
    from ompl_gcscert.ompl import ob, og, ot, ou

    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_WARN)
    try:
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0.0)
        bounds.setHigh(1.0)
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)

        def is_valid(state) -> bool:
            return math.hypot(state[0] - 0.5, state[1] - 0.5) > 0.2

        ss.setStateValidityChecker(ob.StateValidityCheckerFn(is_valid))
        start, goal = ob.State(space), ob.State(space)
        start()[0], start()[1] = 0.1, 0.1
        goal()[0], goal()[1] = 0.9, 0.9
        ss.setStartAndGoalStates(start, goal)
        si = ss.getSpaceInformation()

        bench = ot.Benchmark(ss, "arena_test")
        bench.addPlanner(og.RRTConnect(si))
        bench.addPlanner(og.PRM(si))

        def post_run(planner, run) -> None:
            run["certified BOOLEAN"] = "1"
            run["my value REAL"] = "0.5"

        bench.setPostRunEvent(ot.PostSetupEvent(post_run))
        bench.addExperimentParameter("scene", "STRING", "disc")
        req = ot.Benchmark.Request(0.2, 100.0, 3)
        req.displayProgress = False
        req.saveConsoleOutput = False
        bench.benchmark(req)
        path = tmp_path_factory.mktemp("log") / "real.log"
        bench.saveResultsToFile(str(path))
    finally:
        ou.setLogLevel(level)
    assert path.is_file()
    return path


@pytest.fixture
def synthetic_log(tmp_path: Path) -> Path:
    path = tmp_path / "synthetic.log"
    path.write_text(SYNTHETIC)
    return path


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def _rows(db: Path, sql: str, args: tuple = ()) -> list[tuple]:
    with sqlite3.connect(db) as conn:
        return conn.execute(sql, args).fetchall()


def _columns(db: Path, table: str) -> list[tuple[str, str]]:
    return [(r[1], r[2]) for r in _rows(db, f"PRAGMA table_info({table})")]


# --------------------------------------------------------------------------------------------
# 1. A real log
# --------------------------------------------------------------------------------------------


def test_read_real_log(real_log: Path) -> None:
    log = read_log(real_log)
    exp = log.experiment
    assert (exp.name, exp.library, exp.version) == ("arena_test", "OMPL", "1.7.0")
    assert exp.time_limit == pytest.approx(0.2)
    assert exp.memory_limit == pytest.approx(100.0)
    assert exp.run_count == 3
    assert exp.total_time > 0 and exp.host and exp.date
    assert "RealVectorSpace" in exp.setup and exp.cpu_info is not None
    assert exp.parameters == [ExperimentParameter("scene", "STRING", "disc")]
    assert log.enums["status"][6] == "Exact solution"
    assert [p.name for p in log.planners] == ["geometric_RRTConnect", "geometric_PRM"]
    for planner in log.planners:
        assert len(planner.runs) == 3
        assert Property("certified", "BOOLEAN") in planner.run_properties
        assert Property("my value", "REAL") in planner.run_properties
        assert Property("status", "ENUM") in planner.run_properties
        for k in range(3):
            run = planner.run(k)
            assert run["certified"] is True and run["my value"] == 0.5
            assert isinstance(run["solved"], bool) and isinstance(run["status"], int)
            assert isinstance(run["graph states"], int) and isinstance(run["time"], float)
    assert "range" in log.planner("geometric_RRTConnect").config
    prm = log.planner("geometric_PRM")
    assert Property("time", "REAL") in prm.progress_properties
    assert len(prm.progress) == 3 and all(prm.progress)  # C++ progress properties of PRM
    assert all(isinstance(s["iterations"], int) for s in prm.progress_of(0))


def test_real_log_to_sqlite(real_log: Path, tmp_path: Path) -> None:
    db = tmp_path / "arena.db"
    logs_to_sqlite([real_log], db)
    count = {t: _rows(db, f"SELECT COUNT(*) FROM {t}")[0][0]
             for t in ("experiments", "plannerConfigs", "runs", "progress", "enums")}  # fmt: skip
    assert count["experiments"] == 1 and count["plannerConfigs"] == 2 and count["runs"] == 6
    assert count["enums"] == len(read_log(real_log).enums["status"])
    assert count["progress"] >= 3

    ((name, runcount, timelimit, version, scene, scene_t, seed_t),) = _rows(
        db, "SELECT name, runcount, timelimit, version, scene, typeof(scene), typeof(seed) "
        "FROM experiments",
    )  # fmt: skip
    assert (name, runcount, version, scene) == ("arena_test", 3, "OMPL 1.7.0", "disc")
    assert timelimit == pytest.approx(0.2) and (scene_t, seed_t) == ("text", "text")
    assert ("scene", "STRING") in _columns(db, "experiments")

    cols = dict(_columns(db, "runs"))
    assert cols["certified"] == "BOOLEAN" and cols["my_value"] == "REAL"
    assert cols["status"] == "ENUM" and cols["graph_states"] == "INTEGER"
    assert cols["best_cost"] == "REAL"  # PRM only: added when its section came
    runs = _rows(
        db, "SELECT plannerConfigs.name, certified, typeof(certified), my_value, solved, "
        "typeof(solved), time, typeof(time), status, best_cost FROM runs "
        "JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid ORDER BY runs.id",
    )  # fmt: skip
    assert [r[0] for r in runs] == ["geometric_RRTConnect"] * 3 + ["geometric_PRM"] * 3
    for _name, cert, cert_t, my_value, solved, solved_t, t, t_t, status, best in runs:
        assert (cert, cert_t, my_value, solved_t, t_t) == (1, "integer", 0.5, "integer", "real")
        assert solved in (0, 1) and 0 < t < 1.0 and 0 <= status < 10
    assert all(r[-1] is None for r in runs[:3])  # RRTConnect has no best cost; PRM's is nan

    prm_runs = {r[0] for r in _rows(db, "SELECT runs.id FROM runs JOIN plannerConfigs ON "
                                       "plannerConfigs.id = plannerid WHERE name='geometric_PRM'")}
    progress = _rows(db, "SELECT runid, time, typeof(time), iterations FROM progress")
    assert {r[0] for r in progress} == prm_runs
    assert all(r[2] == "real" and r[3] >= 0 for r in progress)
    assert {"time", "best_cost", "iterations"} <= {c for c, _t in _columns(db, "progress")}
    assert _rows(db, "SELECT description FROM enums WHERE name='status' AND value=6") == [
        ("Exact solution",)
    ]
    assert len(_rows(db, "SELECT * FROM bestPlannerConfigs")) == 2
    assert len(_rows(db, "SELECT * FROM bestPlannerConfigsPerExperiment")) == 2


def test_synthetic_log_parse(synthetic_log: Path) -> None:
    log = read_log(synthetic_log)
    exp = log.experiment
    assert exp.name == "my benchmark" and exp.seed == 42 and exp.run_count == 2
    assert exp.setup == "setup line 1\n  indented line 2 \n" and exp.cpu_info == "cpu: imaginary\n"
    assert exp.parameters == [
        ExperimentParameter("scene name", "STRING", "two discs"),
        ExperimentParameter("max-speed", "REAL", 1.5),
    ]
    assert [p.column for p in exp.parameters] == ["scenename", "max_speed"]  # as OMPL's script
    assert log.enums["mode"] == ("slow", "fast")
    a, b = log.planners
    assert a.name == "my planner A" and b.name == "planner B"
    assert a.config == {"range": "0.5", "sampler name": "uniform sampler"}
    assert a.settings == "range = 0.5\n;sampler name = uniform sampler\n;"
    assert a.runs[0] == (0.25, True, 6, "all good here", 120, 1)
    assert a.runs[1] == (0.5, False, 4, None, None, 0)
    assert a.progress[0][0][0] == 0.1 and math.isinf(a.progress[0][0][1])
    assert a.progress[0][1] == (0.2, 3.5) and math.isnan(a.progress[1][0][1])
    assert b.config == {} and b.progress == [] and math.isnan(b.runs[0][3])


def test_synthetic_log_to_sqlite(synthetic_log: Path, tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    logs_to_sqlite(synthetic_log, db)
    ((name, scene, speed),) = _rows(db, "SELECT name, scenename, max_speed FROM experiments")
    assert (name, scene, speed) == ("my benchmark", "two discs", 1.5)
    rows = _rows(db, "SELECT plannerid, time, solved, note, graph_states, simplification_time, "
                     "extra_metric FROM runs ORDER BY id")  # fmt: skip
    assert rows == [
        (1, 0.25, 1, "all good here", 120, None, None),
        (1, 0.5, 0, None, None, None, None),
        (2, 1.5, 1, None, None, 0.01, None),  # nan -> NULL
        (2, 2.5, 1, None, None, 0.02, 7.0),
    ]
    assert _rows(db, "SELECT runid, time, best_cost FROM progress ORDER BY runid, time") == [
        (1, 0.1, None), (1, 0.2, 3.5), (2, 0.1, None),
    ]  # fmt: skip
    assert _rows(db, "SELECT name FROM plannerConfigs ORDER BY id") == [
        ("my planner A",), ("planner B",),
    ]  # fmt: skip
    assert _rows(db, "SELECT value, description FROM enums WHERE name='mode'") == [
        (0, "slow"), (1, "fast"),
    ]  # fmt: skip


def test_several_logs_and_append(real_log: Path, synthetic_log: Path, tmp_path: Path) -> None:
    both, appended = tmp_path / "both.db", tmp_path / "appended.db"
    logs_to_sqlite([real_log, synthetic_log, real_log], both)
    assert _rows(both, "SELECT COUNT(*) FROM experiments") == [(3,)]
    assert _rows(both, "SELECT COUNT(*) FROM plannerConfigs") == [(4,)]  # same config reused
    assert _rows(both, "SELECT COUNT(*) FROM runs") == [(16,)]
    assert _rows(both, "SELECT COUNT(DISTINCT name) FROM enums") == [(2,)]

    logs_to_sqlite([real_log], appended)
    logs_to_sqlite([synthetic_log, real_log], appended, append=True)
    _assert_same(_dump(appended), _dump(both))
    logs_to_sqlite([synthetic_log], appended)  # without append: replaced
    assert _rows(appended, "SELECT COUNT(*) FROM experiments") == [(1,)]


def test_deliberate_differences(tmp_path: Path) -> None:
    text = SYNTHETIC.replace("0.5; 0; 4; ; ; 0; ", "-nan; true; 4; ; ; 0; ")
    path = tmp_path / "d.log"
    path.write_text(text)
    db = tmp_path / "d.db"
    logs_to_sqlite([path], db)
    assert _rows(db, "SELECT time, solved FROM runs WHERE id = 2") == [(None, 1)]


# --------------------------------------------------------------------------------------------
# 2. Against OMPL's own script
# --------------------------------------------------------------------------------------------


def test_same_as_ompl_script_real_log(ompl_script: Path, real_log: Path, tmp_path: Path) -> None:
    ours, theirs = tmp_path / "ours.db", tmp_path / "theirs.db"
    logs_to_sqlite([real_log], ours)
    _run_script(ompl_script, [real_log], theirs)
    _assert_same(_dump(ours), _dump(theirs))


def test_same_as_ompl_script_several_logs(
    ompl_script: Path, real_log: Path, synthetic_log: Path, tmp_path: Path
) -> None:
    # A second configuration of "my planner A" (other settings, worse results) exercises the
    # views' choice among configurations of one planner name.
    variant = tmp_path / "variant.log"
    variant.write_text(
        SYNTHETIC.replace("range = 0.5", "range = 0.7").replace("0.25; 1; 6;", "0.75; 0; 4;")
    )
    logs = [real_log, synthetic_log, real_log, variant]
    ours, theirs = tmp_path / "ours.db", tmp_path / "theirs.db"
    logs_to_sqlite(logs, ours)
    _run_script(ompl_script, logs, theirs)
    a, b = _dump(ours), _dump(theirs)
    # The one difference on these logs: the script keeps only the last word of a name.
    name = [c[1] for c in a["experiments.columns"]].index("name")  # type: ignore[union-attr]
    for k in (1, 3):
        assert a["experiments.rows"][k][name] == ("str", "my benchmark")  # type: ignore[index]
        assert b["experiments.rows"][k][name] == ("str", "benchmark")  # type: ignore[index]
        for dump in (a, b):
            row = list(dump["experiments.rows"][k])  # type: ignore[index]
            row[name] = None
            dump["experiments.rows"][k] = tuple(row)  # type: ignore[index]
    assert len(a["plannerConfigs.rows"]) == 5  # type: ignore[arg-type]
    _assert_same(a, b)


# --------------------------------------------------------------------------------------------
# 3. insert_progress
# --------------------------------------------------------------------------------------------


def _run_id(db: Path, experiment: int, planner: str, index: int) -> int:
    ids = _rows(db, "SELECT runs.id FROM runs JOIN plannerConfigs ON plannerConfigs.id = plannerid"
                    " WHERE name = ? AND experimentid = ? ORDER BY runs.id", (planner, experiment))
    return ids[index][0]


def test_insert_progress(real_log: Path, tmp_path: Path) -> None:
    db = tmp_path / "p.db"
    logs_to_sqlite([real_log, real_log], db)
    before = _rows(db, "SELECT COUNT(*) FROM progress")[0][0]
    curve = [(0.01, math.inf), (0.05, 2.5), (0.12, 1.75)]
    insert_progress(db, 1, "geometric_RRTConnect", 1, curve)
    run = _run_id(db, 1, "geometric_RRTConnect", 1)
    got = _rows(db, "SELECT time, best_cost FROM progress WHERE runid=? ORDER BY time", (run,))
    assert got == [(0.01, None), (0.05, 2.5), (0.12, 1.75)]
    assert _rows(db, "SELECT COUNT(*) FROM progress")[0][0] == before + 3

    # New columns are added; None = the newest experiment; a known time updates that sample.
    insert_progress(db, None, "geometric_RRTConnect", 2, [(0.05, 3.0, True, 7), (0.1, 2.0, 1, 9)],
                    columns=("time REAL", "best cost REAL", "certified BOOLEAN", "regions INTEGER"))
    cols = dict(_columns(db, "progress"))
    assert (cols["certified"], cols["regions"]) == ("BOOLEAN", "INTEGER")
    run2 = _run_id(db, 2, "geometric_RRTConnect", 2)
    insert_progress(db, 2, "geometric_RRTConnect", 2, [(0.05, 2.75)])
    assert _rows(db, "SELECT time, best_cost, certified, regions FROM progress WHERE runid=? "
                     "ORDER BY time", (run2,)) == [(0.05, 2.75, 1, 7), (0.1, 2.0, 1, 9)]
    # A C++ progress sample of PRM keeps its values when another column is added at its time.
    prm = _run_id(db, 1, "geometric_PRM", 0)
    ((t, iters),) = _rows(db, "SELECT time, iterations FROM progress WHERE runid=? "
                              "ORDER BY time LIMIT 1", (prm,))
    insert_progress(
        db, 1, "geometric_PRM", 0, [(t, True)], columns=("time REAL", "certified BOOLEAN")
    )
    assert _rows(db, "SELECT iterations, certified FROM progress WHERE runid=? AND time=?",
                 (prm, t)) == [(iters, 1)]  # fmt: skip

    for args, kwargs in [
        ((db, 1, "no such planner", 0, curve), {}),
        ((db, 1, "geometric_RRTConnect", 3, curve), {}),
        ((db, 7, "geometric_RRTConnect", 0, curve), {}),
        ((db, 1, "geometric_RRTConnect", 0, [(0.1,)]), {}),
        ((db, 1, "geometric_RRTConnect", 0, [(math.nan, 1.0)]), {}),
        ((db, 1, "geometric_RRTConnect", 0, [(0.1, "x")]), {}),
        ((db, 1, "geometric_RRTConnect", 0, [(1.0,)]), {"columns": ("best cost REAL",)}),
        ((db, 1, "geometric_RRTConnect", 0, [(1.0, 2)]), {"columns": ("time REAL", "n blob?")}),
        ((tmp_path / "missing.db", 1, "geometric_RRTConnect", 0, curve), {}),
    ]:
        with pytest.raises(ValueError):
            insert_progress(*args, **kwargs)
    assert _rows(db, "SELECT COUNT(*) FROM progress WHERE runid=?",
                 (_run_id(db, 1, "geometric_RRTConnect", 0),)) == [(0,)]  # fmt: skip


# --------------------------------------------------------------------------------------------
# 4. Malformed logs
# --------------------------------------------------------------------------------------------

_LINES = SYNTHETIC.splitlines()


def _line(text: str) -> int:
    """1-based number of the first line equal to ``text``."""
    return _LINES.index(text) + 1


def _replace(text: str, new: str) -> tuple[str, int]:
    n = _line(text)
    lines = list(_LINES)
    lines[n - 1] = new
    return "\n".join(lines) + "\n", n


_MALFORMED = {
    "bad planner count": _replace("2 planners", "two planners"),
    "short run row": _replace("0.25; 1; 6; all good here; 120; 1; ", "0.25; 1; 6; "),
    "value with '; '": _replace("0.25; 1; 6; all good here; 120; 1; ",
                                "0.25; 1; 6; all; good; 120; 1; "),  # fmt: skip
    "bad REAL": _replace("1.5; 1; 0.01; nan; ", "1.5; 1; fast; nan; "),
    "bad BOOLEAN": _replace("2.5; 1; 0.02; 7; ", "2.5; yes; 0.02; 7; "),
    "bad INTEGER": _replace("0.25; 1; 6; all good here; 120; 1; ",
                            "0.25; 1; 6; all good here; many; 1; "),  # fmt: skip
    "unknown type": _replace("extra metric REAL", "extra metric real-valued"),
    "no experiment": _replace("Experiment my benchmark", "Benchmark my benchmark"),
    "bad seed": _replace("42 is the random seed", "x42 is the random seed"),
    "bad progress": _replace("0.1,nan,;", "0.1,nan;"),
    "no end of section": (_replace("0.1,nan,;", "0.1,nan,;\n1,2,;")[0], _line("0.1,nan,;") + 1),
    "reserved column": _replace("note STRING", "plannerid INTEGER"),
    "trailing text": ("\n".join(_LINES + ["", "garbage"]) + "\n", len(_LINES) + 2),
    "truncated": ("\n".join(_LINES[: _line("2.5; 1; 0.02; 7; ") - 1]) + "\n",
                  _line("2.5; 1; 0.02; 7; ")),  # fmt: skip
    "unclosed block": ("\n".join(_LINES[: _line("cpu: imaginary")]) + "\n",
                       _line("cpu: imaginary") + 1),  # fmt: skip
}


@pytest.mark.parametrize("case", sorted(_MALFORMED))
def test_malformed_log(case: str, tmp_path: Path) -> None:
    text, line = _MALFORMED[case]
    path = tmp_path / "bad.log"
    path.write_text(text)
    with pytest.raises(ValueError, match=rf", line {line}: ") as info:
        read_log(path)
    assert isinstance(info.value, LogFormatError) and info.value.line == line


def test_malformed_log_leaves_database(synthetic_log: Path, tmp_path: Path) -> None:
    db = tmp_path / "keep.db"
    logs_to_sqlite([synthetic_log], db)
    before = _dump(db)
    bad = tmp_path / "bad.log"
    bad.write_text(_replace("2 planners", "two planners")[0])
    for append in (False, True):
        with pytest.raises(ValueError, match="bad.log, line"):
            logs_to_sqlite([synthetic_log, bad], db, append=append)
        assert _dump(db) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.log", "keep.db", "synthetic.log"]


def test_other_sql_type_words_pass_through_like_omplscript(tmp_path: Path) -> None:
    """BIT* logs a progress property 'best cost DOUBLE'; OMPL's script passes such types to SQLite."""
    text, _ = _replace("extra metric REAL", "extra metric DOUBLE")
    path = tmp_path / "double.log"
    path.write_text(text)
    log = read_log(path)
    prop = next(p for pl in log.planners for p in pl.run_properties if p.name == "extra metric")
    assert prop.type == "DOUBLE"
    db = tmp_path / "double.db"
    logs_to_sqlite([path], db)
    with sqlite3.connect(db) as con:
        types = {r[1]: r[2] for r in con.execute("PRAGMA table_info(runs)")}
    assert types["extra_metric"] == "DOUBLE"
