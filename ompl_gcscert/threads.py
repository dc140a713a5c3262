"""One BLAS thread for this process: every matrix the planners touch is small.

Multithreaded OpenBLAS spins its threads between calls; on a two-core machine shared with other
processes a 127 x 14 by 14 x 450 product then took 31 ms instead of about 1 ms (measured here).
:func:`limit_blas_threads` asks every loaded OpenBLAS for one thread. It runs when the package
is imported, unless ``GCSCERT_BLAS_THREADS`` is set (to a number: that many threads; to ``0``:
leave BLAS alone).
"""

from __future__ import annotations

import ctypes
import os

ENV = "GCSCERT_BLAS_THREADS"
_SYMBOLS = ("scipy_openblas_set_num_threads64_", "openblas_set_num_threads64_", "openblas_set_num_threads")


def limit_blas_threads(threads: int = 1) -> int:
    """Set the thread count of every loaded OpenBLAS; returns how many libraries took it."""
    done = 0
    try:
        with open("/proc/self/maps") as fh:
            paths = sorted({line.split()[-1] for line in fh if "openblas" in line.lower() and ".so" in line})
    except OSError:
        return 0
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for sym in _SYMBOLS:
            fn = getattr(lib, sym, None)
            if fn is not None:
                fn(ctypes.c_int(int(threads)))
                done += 1
                break
    return done


def apply_default() -> None:
    """Apply the package default (one thread) or the ``GCSCERT_BLAS_THREADS`` setting."""
    setting = os.environ.get(ENV)
    if setting is None:
        limit_blas_threads(1)
        return
    try:
        n = int(setting)
    except ValueError:
        return
    if n > 0:
        limit_blas_threads(n)
