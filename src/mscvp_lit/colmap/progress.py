"""Stage-by-stage progress on stderr: ``[2/5] matching (exhaustive): 2775 pairs, 398 verified (6.6 s)``.

On a terminal the running count of a stage is redrawn in place; elsewhere (logs, CI) only each stage's
final line is printed.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Prints numbered stages; ``update`` redraws the current one, ``done`` closes it with a summary."""

    def __init__(
        self, total_stages: int, stream: TextIO | None = None, quiet: bool = False, done_stages: int = 0
    ) -> None:
        """``done_stages``: stages another display already showed (numbering continues after them)."""
        self.total = total_stages
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        self.live = bool(getattr(self.stream, "isatty", lambda: False)())
        self._index = done_stages
        self._title = ""
        self._start = time.perf_counter()

    def stage(self, title: str) -> None:
        self._index += 1
        self._title = title
        self._start = time.perf_counter()
        self.update("...")

    def update(self, text: str) -> None:
        if self.live and not self.quiet:
            self.stream.write(f"\r\033[K[{self._index}/{self.total}] {self._title}: {text}")
            self.stream.flush()

    def done(self, summary: str) -> None:
        seconds = time.perf_counter() - self._start
        if not self.quiet:
            prefix = "\r\033[K" if self.live else ""
            self.stream.write(
                f"{prefix}[{self._index}/{self.total}] {self._title}: {summary} ({seconds:.1f} s)\n"
            )
            self.stream.flush()

    def note(self, text: str) -> None:
        """A line of its own (a warning or a list of names)."""
        if not self.quiet:
            self.stream.write(f"{text}\n")
            self.stream.flush()
