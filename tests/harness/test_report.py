"""The report: paired cost ratios, outcome counts, the two times and the anytime curves, computed
on hand-made runs whose right answers are worked out in the comments; the tables that show them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_gcscert.harness.records import RunRecord
from ompl_gcscert.harness.report import (
    anytime_curves,
    best_certified_costs,
    cost_ratio_table,
    first_certified_time,
    outcome,
    summarize,
    summary_table,
    time_table,
    write_report,
)

INF = math.inf


@pytest.fixture
def runs(run_record):
    """Four queries, three arms, one run each.

    query | CertifiedGCS        | RRTConnect         | BITstar
    a     | 2.0 certified       | 3.0 certified      | 1.5 colliding
    b     | 5.0 certified       | 4.0 certified      | no answer
    c     | no answer           | 1.0 colliding      | 0.9 uncertified (probes clean)
    d     | 1.0 certified       | no answer          | 1.1 certified

    Best certified costs: a 2.0, b 4.0, c none, d 1.0.
    """
    rec = run_record
    rs = [
        rec("a", "CertifiedGCS", True, True, 2.0, 0.1),
        rec("a", "RRTConnect", True, True, 3.0, 0.5),
        rec("a", "BITstar", True, False, 1.5, 5.0),
        rec("b", "CertifiedGCS", True, True, 5.0, 0.2),
        rec("b", "RRTConnect", True, True, 4.0, 0.7),
        rec("b", "BITstar", False, False, INF, 5.0),
        rec("c", "CertifiedGCS", False, False, INF, 5.0),
        rec("c", "RRTConnect", True, False, 1.0, 0.3),
        rec("c", "BITstar", True, False, 0.9, 5.0),
        rec("d", "CertifiedGCS", True, True, 1.0, 0.3),
        rec("d", "RRTConnect", False, False, INF, 9.0),
        rec("d", "BITstar", True, True, 1.1, 5.0),
    ]
    for r in rs:
        if r.arm == "CertifiedGCS":
            r.time = 5.0  # anytime: the first certified answer comes early, the run uses its budget
        if r.arm == "BITstar" and r.query == "c":
            r.colliding_probes = 0  # every probe clean, the certificate fails
        if r.query == "a" and r.arm == "BITstar":
            r.max_penetration_mm = 3.25
    return rs


def test_outcomes_of_single_runs(runs):
    by = {(r.query, r.arm): outcome(r) for r in runs}
    assert by["a", "CertifiedGCS"] == "certified"
    assert by["a", "BITstar"] == "colliding"
    assert by["c", "BITstar"] == "uncertified"
    assert by["b", "BITstar"] == "no answer"


def test_paired_cost_ratios_against_the_best_of_each_query(runs):
    assert best_certified_costs(runs) == {"a": 2.0, "b": 4.0, "c": INF, "d": 1.0}
    s = {x.arm: x for x in summarize(runs)}
    assert s["CertifiedGCS"].queries == ("a", "b", "c", "d")
    # c: no arm certified, so no arm has a ratio there (NaN), and c is left out of every median
    assert s["CertifiedGCS"].cost_ratios[:2] == (1.0, 1.25) and math.isnan(
        s["CertifiedGCS"].cost_ratios[2]
    )
    assert s["CertifiedGCS"].cost_ratios[3] == 1.0
    assert s["RRTConnect"].cost_ratios[0] == 1.5 and s["RRTConnect"].cost_ratios[1] == 1.0
    assert s["RRTConnect"].cost_ratios[3] == INF  # no answer on d
    assert s["BITstar"].cost_ratios[0] == INF and s["BITstar"].cost_ratios[3] == pytest.approx(1.1)
    # medians over the same three queries (a, b, d) for every arm, infinity counted
    assert s["CertifiedGCS"].cost_ratio_median == 1.0  # median(1.0, 1.25, 1.0)
    assert s["RRTConnect"].cost_ratio_median == 1.5  # median(1.5, 1.0, inf)
    assert s["BITstar"].cost_ratio_median == INF  # median(inf, inf, 1.1): certified only d
    # the unpaired median of certified costs would rank BITstar first (1.1 < 2.0 < 3.5)
    assert s["CertifiedGCS"].certified_queries == 3 and s["RRTConnect"].certified_queries == 2
    assert s["BITstar"].certified_queries == 1 and s["BITstar"].certified_query_share == 0.25


def test_outcome_counts_per_arm(runs):
    s = {x.arm: x for x in summarize(runs)}
    assert s["BITstar"].outcome_counts == {
        "certified": 1,
        "colliding": 1,
        "uncertified": 1,
        "no answer": 1,
    }
    assert s["RRTConnect"].outcome_counts == {
        "certified": 2,
        "colliding": 1,
        "uncertified": 0,
        "no answer": 1,
    }
    assert (s["CertifiedGCS"].runs, s["CertifiedGCS"].solved, s["CertifiedGCS"].invalid) == (
        4,
        3,
        0,
    )
    assert s["BITstar"].invalid == 2 and s["BITstar"].colliding == 1 and s["BITstar"].refused == 1


def test_first_certified_and_final_times_are_separate(runs):
    s = {x.arm: x for x in summarize(runs)}
    # CertifiedGCS reports its first certified answer per run: 0.1, 0.2, never, 0.3
    assert s["CertifiedGCS"].t_first_certified == (0.1, 0.2, INF, 0.3)
    assert s["CertifiedGCS"].t_first_certified_median == pytest.approx(
        0.25
    )  # median(0.1, 0.2, 0.3, inf)
    assert (
        s["CertifiedGCS"].t_final == (5.0, 5.0, 5.0, 5.0)
        and s["CertifiedGCS"].t_final_median == 5.0
    )
    # RRTConnect certified 2 of 4: the median time to a certified answer is "never"
    assert s["RRTConnect"].t_first_certified == (0.5, 0.7, INF, INF)
    assert s["RRTConnect"].t_first_certified_median == INF
    assert s["RRTConnect"].t_final_median == pytest.approx(0.6)  # median(0.5, 0.7, 0.3, 9.0)


def test_first_certified_time_restarts_sampling_planners_and_takes_the_median_for_gcs():
    def run(arm, k, certified, t, first=INF):
        return RunRecord(
            "q",
            arm,
            k,
            solved=True,
            certified=certified,
            length=1.0,
            time=t,
            time_to_first_certified=first,
        )

    # RRT-Connect: run 0 (1.0 s) fails the judge, run 1 (2.0 s) certifies -> restart time 3.0 s
    assert (
        first_certified_time([run("RRTConnect", 1, True, 2.0), run("RRTConnect", 0, False, 1.0)])
        == 3.0
    )
    assert first_certified_time([run("RRTConnect", 0, False, 1.0)]) == INF
    # CertifiedGCS: per run; a run the judge rejects counts as never
    gcs = [
        run("CertifiedGCS", 0, True, 5.0, 0.1),
        run("CertifiedGCS", 1, True, 5.0, 0.3),
        run("CertifiedGCS", 2, False, 5.0, 0.05),
    ]
    assert first_certified_time(gcs) == 0.3  # median(0.1, 0.3, inf)


def test_several_runs_per_query_count_uncertified_runs_as_infinite():
    rs = [
        RunRecord("q", "RRTConnect+cert", k, solved=True, certified=c, length=x, time=1.0)
        for k, (c, x) in enumerate([(True, 2.0), (True, 2.4), (False, 1.0)])
    ]
    rs.append(RunRecord("q", "CertifiedGCS", 0, solved=True, certified=True, length=2.0, time=1.0))
    s = {x.arm: x for x in summarize(rs)}
    assert s["RRTConnect+cert"].cost_ratios == (pytest.approx(1.2),)  # median(1.0, 1.2, inf)
    assert s["RRTConnect+cert"].certified == 2 and s["RRTConnect+cert"].certified_queries == 1


def test_anytime_curve_steps_down_and_sampling_arms_without_data_are_flagged(runs):
    ours = [r for r in runs if r.arm == "CertifiedGCS"]
    for r in ours:  # found 1.5x the best at 0.1 s, 1.1x at 0.5 s; the judged final answer at 5 s
        if r.certified:
            r.anytime = [(0.1, 1.5 * r.length), (0.5, 1.1 * r.length)]
    curves = anytime_curves(runs)
    assert set(curves) == {"CertifiedGCS", "BITstar"}  # RRTConnect is not an anytime planner
    assert curves["CertifiedGCS"].measured and not curves["BITstar"].measured
    t = np.array(curves["CertifiedGCS"].times)
    r = np.array(curves["CertifiedGCS"].ratios)
    assert t[0] < 0.1 and t[-1] == pytest.approx(5.0)
    # per query (a, b, d): 1.5x, then 1.1x the final ratios 1.0, 1.25, 1.0; medians 1.5, 1.1, 1.0
    assert np.all(np.isinf(r[t < 0.1]))
    assert r[(t >= 0.1) & (t < 0.5)] == pytest.approx(1.5)
    assert r[(t >= 0.5) & (t < 5.0)] == pytest.approx(1.1)
    assert r[-1] == pytest.approx(1.0)
    assert np.all(np.diff(r[np.isfinite(r)]) <= 0)
    # BITstar without anytime data: only its one certified final answer (d at 5 s); never a median
    assert np.all(np.isinf(curves["BITstar"].ratios))
    s = {x.arm: x for x in summarize(runs)}
    assert s["BITstar"].anytime_planner and s["BITstar"].anytime == curves["BITstar"]
    assert not s["RRTConnect"].anytime_planner and s["RRTConnect"].anytime is None


def test_summary_table_shows_paired_medians_and_both_times(runs):
    rows = {
        line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
        for line in summary_table(runs).splitlines()[2:]
    }
    # certified queries, certified, colliding, uncertified, no answer, ratio, first, final
    assert rows["CertifiedGCS"] == ["3/4", "3", "0", "0", "1", "1.00", "0.250", "5.000"]
    assert rows["RRTConnect"] == ["2/4", "2", "1", "0", "1", "1.50", "—", "0.600"]
    assert rows["BITstar"] == ["1/4", "1", "1", "1", "1", "—", "—", "5.000"]


def test_per_query_tables(runs):
    lines = cost_ratio_table(runs).splitlines()
    assert lines[0] == "| query | best certified cost | CertifiedGCS | RRTConnect | BITstar |"
    cells = {
        line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]] for line in lines[2:]
    }
    assert cells["a"] == ["2.0000", "1.00", "1.50", "colliding 3.2 mm"]
    assert cells["b"] == ["4.0000", "1.25", "1.00", "no answer"]
    assert cells["c"] == ["—", "no answer", "colliding 0.0 mm", "uncertified"]
    assert cells["d"] == ["1.0000", "1.00", "no answer", "1.10"]
    times = {
        line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
        for line in time_table(runs).splitlines()[2:]
    }
    assert times["a"] == ["0.100 / 5.000", "0.500 / 0.500", "— / 5.000"]


def test_write_report(runs, tmp_path):
    for r in runs:
        if r.arm == "CertifiedGCS" and r.certified:
            r.anytime = [(0.1, r.length)]
    text = write_report(runs, tmp_path / "report.md", title="t").read_text()
    assert text.startswith("# t\n")
    assert "over the same 3 of 4 queries" in text
    assert (
        summary_table(runs) in text and cost_ratio_table(runs) in text and time_table(runs) in text
    )
    assert (
        "Anytime arms without anytime data (only their final answers are known): BITstar." in text
    )
