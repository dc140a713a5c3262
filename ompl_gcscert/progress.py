"""A small progress bar on stderr (a line per step when stderr is not a terminal)."""

from __future__ import annotations

import math
import sys
import time


class Progress:
    """``Progress(total, label)``; call it with the number of finished items.

    ``progress(done, total, failed=F, kept=K)`` also shows how many finished items failed and how
    many were kept from an earlier, interrupted run (``--resume``); the estimate of the time left
    counts only the items finished in this run.
    """

    def __init__(self, total: int, label: str = "", *, stream=None, width: int = 28) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last: tuple[int, int, int, int] | None = None

    def __call__(
        self, done: int, total: int | None = None, *, failed: int = 0, kept: int = 0
    ) -> None:
        total = self.total if total is None else max(int(total), 1)
        done = min(int(done), total)
        state = (done, total, failed, kept)
        if state == self._last:
            return
        if self._last is not None and (done < self._last[0] or total != self._last[1]):
            self.t0 = time.perf_counter()  # a new sweep through the same bar: a new clock
        self._last = state
        el = time.perf_counter() - self.t0
        ran = done - kept
        eta = el / ran * (total - done) if ran > 0 else math.nan
        extra = "".join([f", {failed} failed" if failed else "", f", {kept} kept" if kept else ""])
        eta_text = "?" if math.isnan(eta) else f"{eta:.0f}s"
        if self.tty:
            fill = int(self.width * done / total)
            bar = "#" * fill + "-" * (self.width - fill)
            end = "\n" if done == total else ""
            self.stream.write(
                f"\r{self.label} [{bar}] {done}/{total}{extra} {el:6.1f}s eta {eta_text:>5}\x1b[K{end}"
            )
        else:
            self.stream.write(f"{self.label} {done}/{total}{extra} ({el:.1f} s, eta {eta_text})\n")
        self.stream.flush()
