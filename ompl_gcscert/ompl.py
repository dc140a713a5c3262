"""The one place OMPL is imported.

The ``ompl==1.7.0`` wheel ctypes-loads ``site-packages/libompl.so`` with RTLD_GLOBAL while its
extensions link the vendored copy in ``ompl.libs``; static objects then get destroyed twice and
the interpreter exits with SIGSEGV. Disabling the loader before importing the submodules avoids
it. The second workaround (``os._exit`` after BIT*/AIT* benchmarks) lives in :func:`hard_exit`.
"""

from __future__ import annotations

import logging
import os
import sys

import ompl as _ompl

_ompl.dll_loader = lambda lib, path: None  # the vendored libraries are already linked

from ompl import base as ob  # noqa: E402
from ompl import geometric as og  # noqa: E402
from ompl import tools as ot  # noqa: E402
from ompl import util as ou  # noqa: E402

__all__ = ["ob", "og", "ot", "ou", "hard_exit", "OMPL_VERSION"]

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
