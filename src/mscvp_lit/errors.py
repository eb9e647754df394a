"""The project's own exceptions for bad input, each with a message meant for the user.

:class:`DataFormatError`: a data file that is missing, unreadable or malformed (raised by
:mod:`mscvp_lit.formats` and the datasets). :class:`CheckpointError`: a checkpoint that cannot be used as
configured. :class:`ConfigError`: a composed configuration that cannot run. :class:`NonFiniteLossError`:
a training loss or gradient that is NaN or infinite. No torch or configuration library is imported here.
(Errors of one tool stay with it: ``SceneError`` in :mod:`mscvp_lit.colmap`, the table collector's.)
"""

from __future__ import annotations

import os
from pathlib import Path

DEFAULT_DATA_HINT = (
    "fix or replace the file, or set data.on_bad_sample=skip to leave out the samples that need it"
)


class DataFormatError(ValueError):
    """A data file is missing, unreadable or malformed. The message names the file and the problem;
    ``hint`` says how to fix it (shown by the app after the message)."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        problem: str | None = None,
        line: int | None = None,
        hint: str | None = None,
    ) -> None:
        if problem is None:
            # a DataLoader worker re-raises as ``type(message)``: keep the type, recover the message
            path, problem, line = _from_worker_message(str(path))
        self.path = Path(path)
        self.problem = problem
        self.line = line
        self.hint = hint or DEFAULT_DATA_HINT
        where = f"{self.path}:{line}" if line is not None else str(self.path)
        super().__init__(f"{where}: {problem}")

    def __reduce__(self) -> tuple[object, ...]:
        return (type(self), (self.path, self.problem, self.line, self.hint))


def _from_worker_message(message: str) -> tuple[str, str, int | None]:
    """(path, problem, line) from the text torch's DataLoader builds around a worker's error: its last
    line is ``...DataFormatError: <path>[:<line>]: <problem>``."""
    last = next(
        (ln for ln in reversed(message.splitlines()) if "DataFormatError: " in ln), message.splitlines()[-1]
    )
    text = last.split("DataFormatError: ", 1)[-1]
    where, _, problem = text.partition(": ")
    path, _, line = where.rpartition(":")
    if path and line.isdigit():
        return path, problem or text, int(line)
    return where, problem or text, None


class CheckpointError(ValueError):
    """A checkpoint that cannot be used as configured; the message names the file and the fix."""


__all__ = ["DEFAULT_DATA_HINT", "CheckpointError", "DataFormatError"]


class ConfigError(ValueError):
    """A composed configuration that cannot run; the message is meant for the user."""


class NonFiniteLossError(RuntimeError):
    """Raised when a training loss or gradient is NaN or infinite."""
