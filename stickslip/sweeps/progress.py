"""The sweep's progress line on stderr: a tqdm bar when tqdm is installed (the ``sweep``
extra), else a plain line; nothing when quiet."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

PLAIN_INTERVAL = 2.0  # [s] between plain progress lines when stderr is not a terminal


class Progress:
    """Counts completed points; ``update(record)`` after each one, ``close()`` at the end.

    Args:
        total: points in the sweep.
        done: points already completed (a resumed sweep).
        enabled: False for none (``--quiet``).
        bar: ``"auto"`` (tqdm if importable), ``"tqdm"`` or ``"plain"``.
        stream: where to write (default ``sys.stderr``).
    """

    def __init__(self, total: int, done: int = 0, enabled: bool = True, bar: str = "auto",
                 stream: TextIO | None = None) -> None:
        self.total, self.done, self.failed = total, done, 0
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.start = time.monotonic()
        self._last = 0.0
        self._tqdm: Any = None
        if enabled and bar != "plain":
            try:
                from tqdm import tqdm
            except ImportError:
                if bar == "tqdm":
                    raise
            else:
                self._tqdm = tqdm(total=total, initial=done, unit="point", desc="sweep",
                                  file=self.stream, dynamic_ncols=True)

    def update(self, record: dict) -> None:
        self.done += 1
        self.failed += record.get("status") != "ok"
        if not self.enabled:
            return
        if self._tqdm is not None:
            self._tqdm.set_postfix_str(f"{self.failed} failed", refresh=False)
            self._tqdm.update(1)
            return
        now = time.monotonic()
        tty = getattr(self.stream, "isatty", lambda: False)()
        if now - self._last >= (0.2 if tty else PLAIN_INTERVAL) or self.done == self.total:
            self._last = now
            line = self.line()
            self.stream.write(f"\r{line}" if tty else f"{line}\n")
            self.stream.flush()

    def line(self) -> str:
        elapsed = time.monotonic() - self.start
        return (f"sweep: {self.done}/{self.total} points, {self.failed} failed, "
                f"{elapsed:.1f} s")

    def close(self) -> None:
        if self._tqdm is not None:
            self._tqdm.close()
        elif self.enabled and getattr(self.stream, "isatty", lambda: False)():
            self.stream.write("\n")
            self.stream.flush()
