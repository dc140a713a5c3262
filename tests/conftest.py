"""Pytest hooks shared by all tests."""

from __future__ import annotations

import math

import pytest

_status = {"code": 0}


@pytest.fixture
def run_record():
    """``run_record(query, arm, solved, certified, length, t=1.0)``: a judged benchmark run
    (a path that is solved but not certified has probe-confirmed collisions)."""
    from ompl_gcscert.harness.records import RunRecord

    def make(q, arm, solved, certified, length, t=1.0):
        r = RunRecord(q, arm, 0, solved=solved, certified=certified, length=length, time=t)
        r.time_to_first_certified = t if certified else math.inf
        r.colliding_probes = 0 if certified or not solved else 5
        return r

    return make


@pytest.fixture(scope="session")
def ompl_script(tmp_path_factory):
    """Folder holding OMPL's ``ompl_benchmark_statistics.py`` (the 2.0.1 wheel's ``ompl/*.py``,
    :func:`arena_tools.fetch_ompl_script`); skips when it cannot be had."""
    from arena_tools import fetch_ompl_script

    return fetch_ompl_script(tmp_path_factory.mktemp("ompl201"))


def pytest_sessionfinish(session, exitstatus):  # noqa: D103
    _status["code"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """End with os._exit: a process that ran BIT*/AIT* otherwise segfaults at exit (OMPL 1.7.0)."""
    import sys

    if "ompl_gcscert.ompl" in sys.modules:
        from ompl_gcscert.ompl import hard_exit

        hard_exit(_status["code"])
