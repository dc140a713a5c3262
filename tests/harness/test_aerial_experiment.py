"""The aerial experiment, short: one world, one query, CertifiedGCS against GCS*, both judged."""

from __future__ import annotations

import json
import math

import pytest

from ompl_gcscert.harness.aerial import aerial, aerial_queries
from ompl_gcscert.regions.shipped import scene_library
from ompl_gcscert.scene import load_scene


def test_queries_are_pad_pairs_longest_first():
    scene = load_scene("aerial:world=3")
    lib = scene_library(scene)
    qs = aerial_queries(scene, lib)
    assert len(qs) == 10  # every pair of the five pads: the shipped library connects them all
    lengths = [math.dist(q.start, q.goal) for q in qs]
    assert lengths == sorted(lengths, reverse=True)
    assert {qs[0].name, qs[1].name} == {"pad_ne-pad_sw", "pad_nw-pad_se"}  # the diagonals
    assert [q.name for q in aerial_queries(scene, lib, pairs=[("pad_c", "pad_sw")])] == [
        "pad_c-pad_sw"
    ]
    assert len(aerial_queries(scene, lib, limit=3)) == 3


def test_short_aerial_experiment(tmp_path):
    data = aerial(
        tmp_path,
        worlds=[0],
        samples=100,
        pairs=[("pad_sw", "pad_c")],
        arms=["CertifiedGCS", "GCSStar"],
        time_limit=1.0,
        reference_time=3.0,
    )
    lib = data["libraries"][0]
    assert lib["world"] == 0 and lib["regions"] >= 20 and lib["interface_samples"] == 100
    assert lib["queries"] == ["pad_sw-pad_c"] and data["totals"]["queries"] == 1
    arms = {r["arm"]: r for r in data["arms"]}
    assert set(arms) == {"CertifiedGCS", "GCSStar"}
    ours = arms["CertifiedGCS"]
    assert ours["certified_queries"] == 1 and ours["colliding"] == 0  # never an invalid answer
    assert [r["query"] for r in data["runs"]] == ["world0/pad_sw-pad_c"] * 2
    ref = data["reference"]
    assert len(ref) == 1 and ref[0]["arm"] == "GCSStar"
    if ref[0]["solved"]:  # GCS* may run out of its 3 s on a loaded machine
        assert ref[0]["certified_cost"] == pytest.approx(
            min(r["length"] for r in data["runs"] if r["arm"] == "CertifiedGCS" and r["certified"])
        )
    md = (tmp_path / "aerial.md").read_text()
    assert "| 0 |" in md and "Head to head (1 queries)" in md and "CertifiedGCS" in md
    assert json.loads((tmp_path / "aerial.json").read_text())["settings"]["reference_time"] == 3.0
    assert (tmp_path / "world0" / "planners" / "benchmark.db").is_file()
    assert (tmp_path / "world0" / "reference" / "runs.json").is_file()


def test_cli_jobs_is_the_benchmark_thread_pool(tmp_path, monkeypatch, capsys):
    import argparse

    from ompl_gcscert.cli.experiment import cmd_experiment, configure_experiment
    from ompl_gcscert.harness import experiments as E

    seen = {}

    def fake_aerial(out, **kw):
        seen.update(kw)
        (out / "x.md").parent.mkdir(parents=True, exist_ok=True)
        (out / "x.md").write_text("table\n")
        return {"files": {"markdown": str(out / "x.md"), "json": ""}}

    monkeypatch.setattr(E, "aerial", fake_aerial)
    p = argparse.ArgumentParser()
    configure_experiment(p)
    assert cmd_experiment(p.parse_args(["aerial", "--jobs", "1", "--out", str(tmp_path)])) == 0
    assert seen["executor"]._max_workers == 1  # one Benchmark job at a time
    assert cmd_experiment(p.parse_args(["aerial", "--out", str(tmp_path)])) == 0
    assert seen["executor"] is None  # run_benchmark's own pool: one job per core
    from ompl_gcscert.cli.common import UserError

    with pytest.raises(UserError, match="--jobs must be > 0"):
        cmd_experiment(p.parse_args(["aerial", "--jobs", "0", "--out", str(tmp_path)]))
