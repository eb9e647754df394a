"""Ctrl-C and SIGTERM during a long run: said at once, acted on where the run can save its progress.

Python runs a signal handler only when the main thread is back in the interpreter, which during one
long tensor operation (a training step's backward pass at full resolution) can take many seconds: a
Ctrl-C then looks ignored, and users press it again. Here the C-level handler writes the signal's
number to a wake-up pipe at once (``signal.set_wakeup_fd``); a watcher thread reads it and prints what
will happen. The Python handler, when it runs, raises :class:`KeyboardInterrupt`, which Lightning turns
into its on-exception hooks (the app's ``on_exception.ckpt``). A second Ctrl-C before the first was
acted on ends the process at once, without a checkpoint. SIGTERM (a time limit, a SLURM pre-emption) is
handled as the first Ctrl-C and recorded by its own name (:func:`stop_reason`).
"""

from __future__ import annotations

import os
import select
import signal
import sys
import threading
from collections.abc import Callable
from typing import TextIO

# exit statuses: 128 + the signal's number, as a shell reports a process the signal ended
EXIT_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}
_NAMES = {signal.SIGINT: "Ctrl-C", signal.SIGTERM: "SIGTERM"}


class InterruptWatch:
    """The process's Ctrl-C / SIGTERM handling (:meth:`install` from the main thread, once).

    Args:
        stream: where the messages go (default: the process's stderr at the time).
    """

    def __init__(self, stream: TextIO | None = None) -> None:
        self._describe_position: Callable[[], str] = lambda: ""
        self._stream = stream
        self.received: list[signal.Signals] = []
        self._acted = False
        self._read_fd = -1

    def install(self) -> bool:
        """Install the handlers; False (nothing changed) outside the main thread or where a signal is
        ignored (a shell's background job starts with SIGINT ignored: it stays ignored)."""
        if threading.current_thread() is not threading.main_thread():
            return False
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)
        for signum in _NAMES:
            if signal.getsignal(signum) is not signal.SIG_IGN:
                signal.signal(signum, self._raise_in_main_thread)
        signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        self._read_fd = read_fd
        threading.Thread(target=self._watch, name="mscvp_lit-interrupts", daemon=True).start()
        return True

    def follow(self, describe_position: Callable[[], str]) -> None:
        """What the run is doing now, for the message ("(train, step 12)"; "" when unknown)."""
        self._describe_position = describe_position

    def stop_reason(self) -> str | None:
        """``SIGTERM`` / ``Ctrl-C``: the first signal received, None when none was."""
        return _NAMES[self.received[0]] if self.received else None

    def exit_status(self) -> int:
        """The exit status for the first signal received (130 for Ctrl-C, 143 for SIGTERM)."""
        return EXIT_STATUS[self.received[0]] if self.received else EXIT_STATUS[signal.SIGINT]

    def _say(self, text: str) -> None:
        stream = self._stream if self._stream is not None else sys.stderr
        stream.write(f"mscvp_lit: {text}\n")
        stream.flush()

    def _raise_in_main_thread(self, signum: int, frame: object) -> None:
        if not self._acted:
            self._acted = True
            raise KeyboardInterrupt(_NAMES.get(signal.Signals(signum), "signal"))

    def _watch(self) -> None:
        while True:
            select.select([self._read_fd], [], [])
            try:
                data = os.read(self._read_fd, 64)
            except OSError:
                return
            for number in data:
                if number in set(_NAMES):
                    self._received(signal.Signals(number))

    def _received(self, signum: signal.Signals) -> None:
        if self.received and signum == signal.SIGINT and not self._acted:
            self._say("second Ctrl-C: stopping now, without a checkpoint")
            os._exit(EXIT_STATUS[signal.SIGINT])
        if self.received:
            return
        self.received.append(signum)
        position = self._describe_position()
        where = f" {position}" if position else ""
        cause = "Ctrl-C" if signum == signal.SIGINT else "SIGTERM (a time limit or pre-emption)"
        again = "; Ctrl-C again stops at once, without one" if signum == signal.SIGINT else ""
        self._say(
            f"{cause}{where}: stopping when the running operation returns, then writing a checkpoint "
            f"(of a training){again}"
        )
