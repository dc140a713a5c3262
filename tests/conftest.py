"""Pytest hooks shared by all tests."""

from __future__ import annotations

import pytest

_status = {"code": 0}


def pytest_sessionfinish(session, exitstatus):  # noqa: D103
    _status["code"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """End with os._exit: a process that ran BIT*/AIT* otherwise segfaults at exit (OMPL 1.7.0)."""
    import sys

    if "ompl_gcscert.ompl" in sys.modules:
        from ompl_gcscert.ompl import hard_exit

        hard_exit(_status["code"])
