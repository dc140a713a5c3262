"""The sums-of-squares experiment, tiny: two seeds, one bilinear iteration, three queries; skipped
with a one-line notice without pydrake."""

from __future__ import annotations

import argparse
import json

import pytest

from ompl_gcscert.harness import sos_regions as S
from ompl_gcscert.regions.ciris import CIrisParams, drake_available


def test_without_drake_it_is_skipped_with_a_notice(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(S, "drake_available", lambda: False)
    data = S.sos_regions(tmp_path)
    assert data["skipped"].startswith("sos-regions skipped: C-IRIS needs pydrake")
    assert (tmp_path / "sos_regions.md").read_text().strip() == data["skipped"]  # one line
    from ompl_gcscert.cli.experiment import cmd_experiment, configure_experiment

    p = argparse.ArgumentParser()
    configure_experiment(p)
    assert cmd_experiment(p.parse_args(["sos-regions", "--out", str(tmp_path / "cli")])) == 0
    assert "sos-regions skipped" in capsys.readouterr().out


@pytest.mark.skipif(not drake_available(), reason="pydrake is not installed")
def test_tiny_sos_experiment(tmp_path):
    data = S.sos_regions(
        tmp_path,
        seeds=["east", "north"],
        dense=None,
        samples=300,
        coverage_samples=3000,
        queries=3,
        time_limit=1.0,
        params=CIrisParams(bilinear_iterations=1, binary_iterations=3),
    )
    (row,) = data["rows"]
    z, c = row["iriszo"], row["ciris"]
    assert row["seeds"] == 2 and z["regions"] == 2 and c["certified_regions"] == 2
    # the certificate is real: no sample of a certified set, exact or as a θ-polytope, collides
    assert c["exact_colliding"] == 0 and c["exact_samples"] == 300
    assert c["volume_colliding"] == 0 and c["volume_samples"] == 300
    assert 0 < c["coverage"] <= c["exact_coverage"] + 0.01 and c["coverage"] < z["coverage"]
    assert row["cost_ratio"] > 1  # the SOS programs cost more than the sampled test
    assert len(row["regions"]) == 2 and all(r["status"] == "certified" for r in row["regions"])
    md = (tmp_path / "sos_regions.md").read_text()
    assert "| free space covered |" in md and "33 % against 83 %" in md
    assert json.loads((tmp_path / "sos_regions.json").read_text())["queries"] == 3
