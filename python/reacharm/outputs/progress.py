"""The progress of a sweep on stderr: one live line on a terminal, one line per run elsewhere."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """A one-line progress bar on stderr when it is a terminal, else one line per run.

    The bar shows the runs done, the failures and the time left, estimated from the rate so
    far (runs in flight on several workers count when they finish). Each failure is also
    reported on a line of its own with the run's id and the reason.
    """

    def __init__(self, total: int = 0, stream=None, width: int = 28):
        self.total = total
        self.done = 0
        self.failed = 0
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.width = width
        self._t0 = time.monotonic()

    def start(self, label: str):
        if self.tty:
            self._draw(f"running {label}")

    def finish(self, label: str, status: str, seconds: float | None, failed: bool = False):
        self.done += 1
        self.failed += bool(failed)
        took = f" ({seconds:.2f} s)" if seconds is not None else ""
        if self.tty:
            if failed:
                self.stream.write("\r" + " " * 120 + f"\r{label}: {status}\n")
            self._draw(f"{label}: {status}" if not failed else label)
            if self.done == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(f"[{self.done}/{self.total}] {label}: {status}{took}\n")
        self.stream.flush()

    def eta(self) -> str:
        """The time left, from the rate so far ('' before the first run is done)."""
        if not self.done or self.done >= self.total:
            return ""
        left = (time.monotonic() - self._t0) / self.done * (self.total - self.done)
        return f" ETA {left:.0f} s" if left < 90 else f" ETA {left / 60:.0f} min"

    def _draw(self, text: str):
        filled = int(self.width * self.done / max(1, self.total))
        bar = "#" * filled + "." * (self.width - filled)
        failed = f" ({self.failed} failed)" if self.failed else ""
        line = f"\r[{bar}] {self.done}/{self.total}{failed}{self.eta()} {text}"
        self.stream.write(line[:120].ljust(120))
        self.stream.flush()

    # the hooks of reacharm.api.run
    def begin(self, total: int) -> None:
        self.total = total
        self._t0 = time.monotonic()

    def started(self, task) -> None:
        self.start(task.label)

    def finished(self, task, outcome, seconds) -> None:
        status = "failed: " + outcome.error if outcome.error else ("ok" if outcome.passed else "check failed")
        self.finish(task.label, status, seconds, failed=outcome.error is not None)
