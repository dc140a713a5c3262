"""``gcscert demo`` and ``gcscert benchmark``: the line-up, what they print, the closing lines."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from ompl_gcscert.cli.benchmark import (
    DEMO_PLANNERS,
    closing_lines,
    full_benchmark_command,
)
from ompl_gcscert.harness.benchmark import BenchmarkResult
from ompl_gcscert.planners.arms import ARMS

MISSION = ("CertifiedGCS", "GCSStar", "RRTConnect", "BITstar", "AITstar")


def test_the_demo_runs_every_mission_arm_with_both_validators():
    arms = DEMO_PLANNERS.split(",")
    assert all(a in ARMS for a in arms)
    for planner in ("RRTConnect", "BITstar", "AITstar"):
        assert {ARMS[planner][1], ARMS[f"{planner}+cert"][1]} == {"discrete", "certificate"}
        assert planner in arms and f"{planner}+cert" in arms
    assert {ARMS[a][0] for a in arms} == set(MISSION)


def test_closing_lines_name_the_database_the_files_and_the_full_benchmark(tmp_path):
    res = BenchmarkResult(
        [],
        tmp_path,
        db=tmp_path / "benchmark.db",
        report=tmp_path / "report.md",
        plots=[tmp_path / "benchmark.png", tmp_path / "benchmark.svg"],
    )
    full = full_benchmark_command("panda_shelf")
    lines = closing_lines(res, full_benchmark=full)
    assert len(lines) == 3
    assert str(tmp_path / "benchmark.db") in lines[0] and "plannerarena.org" in lines[0]
    assert "ompl_benchmark_statistics.py" in lines[0] and str(tmp_path / "logs") in lines[0]
    assert str(tmp_path / "report.md") in lines[1] and str(tmp_path / "benchmark.png") in lines[1]
    assert lines[2] == f"full benchmark: {full}"
    assert full.startswith("gcscert benchmark panda_shelf --runs ")
    assert len(closing_lines(res)) == 2  # `gcscert benchmark` has no "full" one to suggest
    res.db = None
    assert closing_lines(res)[0].startswith("database: none")


def test_demo_end_to_end_on_one_query(tmp_path):
    """The main job as `make demo` runs it, on one query with short runs: all eight arms in
    OMPL's Benchmark, the paired table, the database, report and plot, the three closing lines."""
    out = tmp_path / "demo"
    code = "from ompl_gcscert.cli.app import run; run()"
    res = subprocess.run(
        [sys.executable, "-c", code, "demo", "--queries", "1", "--time", "0.5", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0].startswith("demo: panda_shelf, 1 queries x 8 planners x 1 runs, 0.5 s limit")
    assert lines[1] == "planners: " + ", ".join(DEMO_PLANNERS.split(","))
    rows = {ln.split("|")[1].strip() for ln in lines if ln.startswith("| ") and "---" not in ln}
    assert set(DEMO_PLANNERS.split(",")) <= rows
    assert "cost / best, median" in res.stdout and "first certified (s), median" in res.stdout
    assert lines[-3].startswith(f"database: {out / 'benchmark.db'}")
    assert lines[-2].startswith(f"report: {out / 'report.md'}; plots: {out / 'benchmark.png'}")
    assert lines[-1].startswith("full benchmark: gcscert benchmark panda_shelf --runs ")
    assert re.search(r"\(all \d+ queries x 8 planners x \d+ runs", lines[-1])
    for name in ("benchmark.db", "report.md", "benchmark.png", "benchmark.svg", "runs.json"):
        assert (Path(out) / name).is_file()
