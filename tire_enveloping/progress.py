"""Progress on stderr for long work (fits, diagnosis): a bar on a terminal, silence elsewhere."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """``with Progress(total, 'fit cam') as p: p.update(1, 'eps 0.41 %')``; drawn only on a tty."""

    def __init__(self, total: int, label: str, stream: TextIO | None = None, enabled: bool | None = None) -> None:
        self.total, self.label = max(total, 1), label
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.done = 0
        self.t0 = time.monotonic()
        self._last = 0.0
        self._note = ""

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc: object) -> None:
        if self.enabled:
            self._draw("", final=True)

    def update(self, n: int = 1, note: str = "") -> None:
        self.done = min(self.done + n, self.total)
        now = time.monotonic()
        if self.enabled and (now - self._last > 0.1 or self.done == self.total):
            self._last = now
            self._draw(note)

    def refresh(self) -> None:
        """Redraw the bar as it is (the elapsed time moves on)."""
        if self.enabled:
            self._last = time.monotonic()
            self._draw(self._note)

    def write(self, line: str, stream: TextIO | None = None) -> None:
        """Print a line (default: stdout) above the bar: the bar is cleared first and redrawn."""
        out = stream or sys.stdout
        if self.enabled:
            self.stream.write("\r" + " " * 120 + "\r")
            self.stream.flush()
        out.write(line + "\n")
        out.flush()
        if self.enabled:
            self._draw(self._note)

    def _draw(self, note: str, final: bool = False) -> None:
        self._note = note
        frac = self.done / self.total
        bar = "#" * int(24 * frac)
        line = f"\r{self.label:<18} [{bar:<24}] {100 * frac:5.1f}% {time.monotonic() - self.t0:6.1f}s {note}"
        self.stream.write(line[:120].ljust(120) + ("\n" if final else ""))
        self.stream.flush()
