"""A small progress bar on stderr (a line per step when stderr is not a terminal)."""

from __future__ import annotations

import sys
import time


class Progress:
    """``Progress(total, label)``; call it with the number of finished items."""

    def __init__(self, total: int, label: str = "", *, stream=None, width: int = 28) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = -1

    def __call__(self, done: int, total: int | None = None) -> None:
        total = self.total if total is None else max(int(total), 1)
        done = min(int(done), total)
        if done == self._last:
            return
        self._last = done
        el = time.perf_counter() - self.t0
        eta = el / done * (total - done) if done else float("nan")
        if self.tty:
            fill = int(self.width * done / total)
            bar = "#" * fill + "-" * (self.width - fill)
            end = "\n" if done == total else ""
            self.stream.write(f"\r{self.label} [{bar}] {done}/{total} {el:6.1f}s eta {eta:5.0f}s{end}")
        else:
            self.stream.write(f"{self.label} {done}/{total} ({el:.1f} s)\n")
        self.stream.flush()
