"""The benchmark harness: judged runs, Planner Arena database, report, fan-out, crash isolation."""

from __future__ import annotations

import sqlite3
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from floor_library import QUERIES, free_library

from ompl_gcscert.harness.benchmark import JobSpec, launch_job, run_benchmark
from ompl_gcscert.harness.records import Query
from ompl_gcscert.harness.report import summarize
from ompl_gcscert.scene import load_scene


@pytest.fixture(scope="module")
def library_file(tmp_path_factory):
    scene = load_scene("floorplan2d")
    return str(free_library(scene).save(tmp_path_factory.mktemp("lib") / "free.npz"))


def test_benchmark_judges_every_run_and_writes_arena_db(library_file, tmp_path):
    res = run_benchmark("floorplan2d", library_file, QUERIES, ["CertifiedGCS", "GCSStar", "RRTConnect"],
                        runs=2, time_limit=2.0, out_dir=tmp_path / "b", planner_params={"rounds": "2"})
    assert len(res.records) == 2 * 3 * 2
    by_arm = {s.arm: s for s in summarize(res.records)}
    assert by_arm["CertifiedGCS"].certified == 4 and by_arm["CertifiedGCS"].invalid == 0
    assert by_arm["GCSStar"].solved == 4
    assert all(r.error == "" for r in res.records)
    with sqlite3.connect(res.db) as con:
        names = {r[0] for r in con.execute("SELECT name FROM plannerConfigs")}
        assert {"geometric_CertifiedGCS", "geometric_GCSStar", "geometric_RRTConnect"} <= names
        cols = {r[1] for r in con.execute("PRAGMA table_info(runs)")}
        assert {"certified", "colliding_probes", "max_penetration_mm", "time_to_first_certified", "valid_segment_fraction"} <= cols
        n_runs = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        assert n_runs == 12
        certified = con.execute(
            "SELECT SUM(r.certified) FROM runs r JOIN plannerConfigs p ON p.id = r.plannerid WHERE p.name = 'geometric_CertifiedGCS'"
        ).fetchone()[0]
        assert certified == 4
        # our anytime curves went into the progress table
        prog = con.execute(
            "SELECT COUNT(*) FROM progress g JOIN runs r ON r.id = g.runid JOIN plannerConfigs p ON p.id = r.plannerid "
            "WHERE p.name = 'geometric_CertifiedGCS'"
        ).fetchone()[0]
        assert prog >= 4
    text = res.report.read_text()
    assert "CertifiedGCS" in text and "certified" in text
    assert all(p.is_file() and p.stat().st_size > 1000 for p in res.plots)


def test_serial_and_parallel_give_the_same_table(library_file, tmp_path):
    arms = ["CertifiedGCS", "GCSStar"]
    kw = dict(runs=1, time_limit=2.0, planner_params={"rounds": "2"})
    serial = run_benchmark("floorplan2d", library_file, QUERIES, arms, out_dir=tmp_path / "s",
                           executor=ThreadPoolExecutor(max_workers=1), **kw)
    par = run_benchmark("floorplan2d", library_file, QUERIES, arms, out_dir=tmp_path / "p",
                        executor=ThreadPoolExecutor(max_workers=2), **kw)

    def table(rs):
        return sorted((r.query, r.arm, r.solved, r.certified, round(r.length, 9)) for r in rs)

    assert table(serial.records) == table(par.records)


def test_a_crashing_job_is_a_failed_run_not_a_dead_benchmark(library_file, tmp_path):
    out = tmp_path / "c"
    (out / "jobs").mkdir(parents=True)
    (out / "logs").mkdir()
    spec = JobSpec("floorplan2d", library_file, QUERIES[0], "CertifiedGCS", 2, 1.0, 1, str(out), "crash",
                   planner_params={"sampler": "no-such-sampler"})
    recs = launch_job(spec, timeout=120)
    assert len(recs) == 2 and all(r.crashed and r.error for r in recs)
    # and inside run_benchmark the other jobs still report
    res = run_benchmark("floorplan2d", library_file, QUERIES[:1], ["CertifiedGCS", "RRTConnect"], runs=1, time_limit=1.0,
                        out_dir=out / "mixed", planner_params={"sampler": "no-such-sampler"})
    by_arm = {s.arm: s for s in summarize(res.records)}
    assert by_arm["CertifiedGCS"].crashed == 1
    assert by_arm["RRTConnect"].solved == 1


def test_bad_arguments_are_rejected(library_file, tmp_path):
    with pytest.raises(ValueError, match="unknown planner arm"):
        run_benchmark("floorplan2d", library_file, QUERIES, ["Nope"], out_dir=tmp_path)
    with pytest.raises(ValueError, match="library"):
        run_benchmark("floorplan2d", None, QUERIES, ["CertifiedGCS"], out_dir=tmp_path)


@pytest.mark.slow
def test_a_thousand_runs_without_a_crash(library_file, tmp_path):
    rng = np.random.default_rng(0)
    scene = load_scene("floorplan2d")
    queries = []
    while len(queries) < 25:
        a, b = rng.uniform(0.5, 4.5, 2), np.array([rng.uniform(5.6, 9.5), rng.uniform(0.5, 4.4)])
        if scene.is_valid(a) and scene.is_valid(b):
            queries.append(Query(f"q{len(queries)}", tuple(a), tuple(b)))
    arms = ["CertifiedGCS", "GCSStar", "RRTConnect", "RRTConnect+cert", "BITstar", "AITstar", "AITstar+cert", "BITstar+cert"]
    res = run_benchmark("floorplan2d", library_file, queries, arms, runs=5, time_limit=0.3, out_dir=tmp_path / "k",
                        planner_params={"rounds": "2"})
    assert len(res.records) == 25 * 8 * 5 == 1000
    assert not [r for r in res.records if r.crashed or r.error]


def test_head_to_head_reuse_needs_the_stored_reference_runs(tmp_path):
    from ompl_gcscert.harness.experiments import head_to_head

    with pytest.raises(ValueError, match="no earlier GCS"):
        head_to_head("panda_shelf", out=tmp_path, seeds=[0], limit=2, reuse_reference=True)
    (tmp_path / "reference").mkdir()
    (tmp_path / "reference" / "runs.json").write_text('[{"query": "not one of ours"}]')
    with pytest.raises(ValueError, match="lack 2 of the queries"):
        head_to_head("panda_shelf", out=tmp_path, seeds=[0], limit=2, reuse_reference=True)
    assert not list(tmp_path.glob("certified_s*"))  # nothing run, nothing written


#: On the straight run of query "a" through the bottom corridor (the regions were built without it).
CRATE = {"name": "crate", "shape": "box", "size": [0.6, 0.6, 0.5], "xyz": [7.5, 1.4, 0.0]}


def test_jobs_apply_scene_changes_and_take_a_stale_library_only_on_purpose(library_file, tmp_path):
    changed = load_scene("floorplan2d").with_obstacles(CRATE)
    assert changed.is_valid(np.array(QUERIES[0].start)) and changed.is_valid(np.array(QUERIES[0].goal))
    res = run_benchmark("floorplan2d", library_file, QUERIES[:1], ["CertifiedGCS", "GCSStar"], runs=1, time_limit=2.0,
                        out_dir=tmp_path / "stale", scene_changes=changed.changes, stale_library=True)
    by_arm = {r.arm: r for r in res.records}
    ours, ref = by_arm["CertifiedGCS"], by_arm["GCSStar"]
    assert not ours.crashed and ours.colliding_probes == 0 and (ours.certified or not ours.solved)
    assert ref.solved and ref.colliding_probes > 0  # it trusts the regions the crate invades
    # without the explicit choice the job refuses the library built for the other world
    res = run_benchmark("floorplan2d", library_file, QUERIES[:1], ["CertifiedGCS"], runs=1, time_limit=1.0,
                        out_dir=tmp_path / "accident", scene_changes=changed.changes)
    (rec,) = res.records
    assert rec.crashed and "geometry hash" in rec.error
