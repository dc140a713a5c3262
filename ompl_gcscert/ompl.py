"""The one place OMPL is imported.

The ``ompl==1.7.0`` wheel ctypes-loads ``site-packages/libompl.so`` with RTLD_GLOBAL while its
extensions link the vendored copy in ``ompl.libs``; static objects then get destroyed twice and
the interpreter exits with SIGSEGV. Disabling the loader before importing the submodules avoids
it. The second workaround (``os._exit`` after BIT*/AIT* benchmarks) lives in :func:`hard_exit`.

Two more things every module of the package gets from here:

* :func:`param_set`: a planner's own ``ParamSet``. The 1.7.0 bindings bind both overloads of
  ``Planner::params()`` and boost.python always picks the ``const`` one, which returns a *copy*:
  ``planner.params().add(p)`` is lost (measured). Values of parameters already in the set do
  reach the planner through the copy (``setParam``, ``getParams``), so OMPL users' scripts work
  once the parameters are in the planner's own set.
* The log handler: records of the ``ompl_gcscert`` logger go to OMPL's output handler with
  OMPL's level and prefixes (``Info:    CertifiedGCS: ...``), so ``ou.setLogLevel``,
  ``ou.useOutputHandler`` and ``ou.noOutputHandler`` govern our messages as OMPL's own
  (:func:`forward_log_to_ompl`; installed when this module is imported).
"""

from __future__ import annotations

import ctypes
import logging
import os
import sys
from typing import Any

import ompl as _ompl

_ompl.dll_loader = lambda lib, path: None  # the vendored libraries are already linked

from ompl import base as ob  # noqa: E402
from ompl import geometric as og  # noqa: E402
from ompl import tools as ot  # noqa: E402
from ompl import util as ou  # noqa: E402

__all__ = [
    "OMPL_VERSION",
    "OMPLLogHandler",
    "forward_log_to_ompl",
    "hard_exit",
    "ob",
    "og",
    "ompl_level",
    "ot",
    "ou",
    "param_set",
]

OMPL_VERSION = "1.7.0"


def hard_exit(status: int) -> None:
    """Flush stdio and logging, then leave with ``os._exit(status)``.

    Planners that keep vertices in function-local statics (BIT*, ABIT*, AIT*) free them through a
    Python-made state space after the interpreter is gone, which segfaults at exit.
    """
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - a closed stream must not block the exit
            pass
    os._exit(int(status))


# ----------------------------------------------------------------------------------------------
# a planner's own ParamSet


def _overloads(fn: Any) -> list[Any]:
    """The overload chain of a boost.python function, head first.

    ``boost::python::objects::function`` is a ``PyObject`` followed by ``py_function m_fn`` (one
    pointer) and ``handle<function> m_overloads`` (the next overload or NULL). The layout is
    checked through the type's size before any pointer is read.
    """
    ptr = ctypes.sizeof(ctypes.c_void_p)
    kind = type(fn)
    if kind.__name__ != "function" or kind.__basicsize__ < 4 * ptr:
        return [fn]
    chain = [fn]
    while len(chain) < 8:
        addr = ctypes.c_void_p.from_address(id(chain[-1]) + 3 * ptr).value
        if not addr:
            break
        nxt = ctypes.cast(addr, ctypes.py_object).value
        if type(nxt) is not kind:
            break
        chain.append(nxt)
    return chain


def _find_param_set_getter() -> Any:
    """The overload of ``ob.Planner.params`` that returns the planner's set by reference (checked:
    a parameter added through it is seen by ``params()``), or None."""

    class _Probe(ob.GenericParam):
        def setValue(self, value: str) -> bool:
            return True

        def getValue(self) -> str:
            return ""

    class _Planner(ob.Planner):  # a C++ planner's constructor may draw a seed from OMPL's RNG
        def __init__(self, si: Any) -> None:
            super().__init__(si, "probe")

    planner = _Planner(ob.SpaceInformation(ob.RealVectorStateSpace(1)))
    for fn in _overloads(ob.Planner.params):
        try:
            ps = fn(planner)
            probe = _Probe("__ompl_gcscert_probe__")
            ps.add(probe)
            found = planner.params().hasParam(probe.getName())
            ps.remove(probe.getName())
        except Exception:  # noqa: BLE001, S112 - an overload that does not fit: try the next one
            continue
        if found:
            return fn
    return None


_PARAM_SET_GETTER: Any = None


def param_set(planner: Any) -> Any:
    """``planner``'s own ``ob.ParamSet`` (where ``add`` lasts), not the copy ``params()`` returns.

    Raises ``RuntimeError`` when these bindings offer no way to reach it.
    """
    global _PARAM_SET_GETTER
    if _PARAM_SET_GETTER is None:
        _PARAM_SET_GETTER = _find_param_set_getter() or False
    if _PARAM_SET_GETTER is False:
        raise RuntimeError("these OMPL bindings do not expose a planner's ParamSet by reference")
    return _PARAM_SET_GETTER(planner)


# ----------------------------------------------------------------------------------------------
# our log messages through OMPL's output handler

LOGGER = "ompl_gcscert"


def ompl_level(levelno: int) -> Any:
    """The ``ou.LogLevel`` of a Python logging level: ERROR and above → ``LOG_ERROR``, WARNING →
    ``LOG_WARN``, INFO → ``LOG_INFO``, DEBUG → ``LOG_DEBUG``, below → ``LOG_DEV1``."""
    if levelno >= logging.ERROR:
        return ou.LogLevel.LOG_ERROR
    if levelno >= logging.WARNING:
        return ou.LogLevel.LOG_WARN
    if levelno >= logging.INFO:
        return ou.LogLevel.LOG_INFO
    if levelno >= logging.DEBUG:
        return ou.LogLevel.LOG_DEBUG
    return ou.LogLevel.LOG_DEV1


class OMPLLogHandler(logging.Handler):
    """A ``logging.Handler`` that hands records to OMPL's current output handler.

    A record passes when its OMPL level is at least ``ou.getLogLevel()`` and an output handler is
    installed (``ou.noOutputHandler()``, which ``ot.Benchmark`` uses while it runs, drops it), as
    OMPL's own ``OMPL_INFORM`` & co. do in C++ (the Python ``ou.OMPL_INFORM`` ignores the level).
    The output handler adds OMPL's prefix and, for warnings and errors, the file and line.
    """

    def emit(self, record: logging.LogRecord) -> None:
        try:
            level = ompl_level(record.levelno)
            if int(level) < int(ou.getLogLevel()):
                return
            out = ou.getOutputHandler()
            if out is None:
                return
            out.log(self.format(record), level, record.pathname, int(record.lineno))
        except Exception:  # noqa: BLE001 - logging must never raise
            self.handleError(record)


def forward_log_to_ompl(on: bool = True) -> None:
    """Route the ``ompl_gcscert`` logger through OMPL's output handler (``on``) or back to Python
    logging (``on=False``: the logger propagates to the root logger again).

    While on, the logger does not propagate (a root handler would print every message a second
    time) and, unless a level was set on it, lets every record through to OMPL's level check.
    """
    logger = logging.getLogger(LOGGER)
    ours = [h for h in logger.handlers if isinstance(h, OMPLLogHandler)]
    if on:
        if not ours:
            logger.addHandler(OMPLLogHandler())
        if logger.level == logging.NOTSET:
            logger.setLevel(logging.DEBUG)
        logger.propagate = False
    else:
        for h in ours:
            logger.removeHandler(h)
        logger.propagate = True


forward_log_to_ompl()
