"""The progress bar of ``db add`` (the CLI prints; the library logs)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """A progress bar on stderr (when it is a terminal) under the per-item lines printed on stdout."""

    def __init__(self, total: int, *, width: int = 30) -> None:
        self.total, self.width, self.done = total, width, 0
        self.start = time.perf_counter()
        self.live = sys.stderr.isatty() and total > 0

    def step(self, line: str) -> None:
        """Print ``line`` and advance the bar by one."""
        self.done += 1
        if self.live:
            sys.stderr.write("\r\033[K")
        print(line, flush=True)
        if not self.live:
            return
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        filled = int(self.width * self.done / self.total)
        bar = "#" * filled + "." * (self.width - filled)
        sys.stderr.write(f"[{bar}] {self.done}/{self.total}  {elapsed:.0f} s elapsed, ~{eta:.0f} s left")
        sys.stderr.flush()

    def close(self) -> None:
        """End the bar's line."""
        if self.live:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()
