"""One progress display for a long command: the phase it is in and how far along it is.

The library reports through a plain callable, ``progress(phase, done, total)``: ``phase`` names
the stage ("starting point search", "compiling", "warm-up", "sampling", "predictive checks",
"writing", ...), ``done`` of ``total`` units are finished (``total = 0``: a stage of unknown
length). :func:`reporter` makes the callable the CLI hands down. On a terminal it keeps one line
up to date; into a file or a pipe it writes plain lines, one when a phase starts or ends and at
most one every :data:`LOG_INTERVAL` seconds in between, so a redirected log stays readable.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from typing import TextIO

LOG_INTERVAL = 10.0  # s, least time between two plain lines of the same phase
TTY_INTERVAL = 0.1  # s, least time between two redraws of the terminal line

Progress = Callable[[str, int, int], None]


def _fmt_elapsed(seconds: float) -> str:
    if seconds < 60:
        return f"{seconds:.0f} s"
    return f"{int(seconds // 60)} min {seconds % 60:02.0f} s"


class Reporter:
    """The callable :func:`reporter` returns; :meth:`finish` ends the display."""

    def __init__(self, stream: TextIO, tty: bool, clock: Callable[[], float] = time.monotonic):
        self.stream = stream
        self.tty = tty
        self.clock = clock
        self._lock = threading.Lock()
        self._phase: str | None = None
        self._phase_start = 0.0
        self._last = -float("inf")
        self._width = 0

    def _text(self, phase: str, done: int, total: int) -> str:
        elapsed = _fmt_elapsed(self.clock() - self._phase_start)
        if total > 0:
            return f"uavuq: {phase} {done}/{total} ({100 * done / total:.0f} %), {elapsed}"
        return f"uavuq: {phase}, {elapsed}" if done else f"uavuq: {phase}"

    def __call__(self, phase: str, done: int = 0, total: int = 0) -> None:
        with self._lock:
            now = self.clock()
            new_phase = phase != self._phase
            if new_phase:
                self._phase, self._phase_start = phase, now
            finished = total > 0 and done >= total
            interval = TTY_INTERVAL if self.tty else LOG_INTERVAL
            if not (new_phase or finished or now - self._last >= interval):
                return
            self._last = now
            text = self._text(phase, done, total)
            if self.tty:
                pad = max(0, self._width - len(text))
                self.stream.write("\r" + text + " " * pad)
                self._width = len(text)
            else:
                self.stream.write(text + "\n")
            self.stream.flush()

    def finish(self) -> None:
        """End the terminal line, so that what the command prints next starts on its own."""
        with self._lock:
            if self.tty and self._width:
                self.stream.write("\n")
                self.stream.flush()
            self._width = 0
            self._phase = None


def reporter(stream: TextIO | None = None) -> Reporter:
    """A progress callable ``(phase, done, total) -> None`` writing to ``stream`` (stderr)."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return Reporter(stream, bool(isatty and isatty()))
