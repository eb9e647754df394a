"""The app's log and warning plumbing: quiet third-party loggers, one-line warnings, and the run's log files
(a run that stops before it began takes back what it wrote into them)."""

from __future__ import annotations

import logging
import os
import warnings
from pathlib import Path


def quiet_libraries() -> None:
    for name in ("lightning.pytorch", "lightning.fabric", "lightning", "torch.distributed"):
        logging.getLogger(name).setLevel(logging.WARNING)
    warnings.filterwarnings("ignore", message=".*does not have many workers.*")
    warnings.filterwarnings("ignore", message=".*LeafSpec.*")
    # CPU-only runs: torch warns that pinned memory needs an accelerator; nothing to act on
    warnings.filterwarnings("ignore", message=".*pin_memory.*")
    # "warning: <message>", not the file of the library frame that happened to call the code warning
    warnings.formatwarning = format_warning
    warnings.filterwarnings("ignore", message=".*`isinstance\\(treespec, LeafSpec\\)`.*")
    # a resumed run's CSV history is kept (metrics.1.csv, ...) before the logger starts its file anew
    warnings.filterwarnings("ignore", message=".*Previous log files in this directory will be deleted.*")
    # a run dir copied or moved before its resume: the best-checkpoint bookkeeping starts anew there
    warnings.filterwarnings("ignore", message=".*The dirpath has changed from.*")


def format_warning(
    message: Warning | str, category: type[Warning], filename: str, lineno: int, line: str | None = None
) -> str:
    return f"warning: {message}\n"


def run_log_handlers() -> list[logging.FileHandler]:
    return [h for h in logging.getLogger().handlers if isinstance(h, logging.FileHandler)]


# the size of each run log file when the task started (None: not there yet), so that a run stopped
# before it began can take back what its warnings wrote into the run dir
_LOG_SIZES_AT_START: dict[str, int | None] = {}


def note_log_sizes() -> None:
    _LOG_SIZES_AT_START.clear()
    for handler in run_log_handlers():
        path = Path(handler.baseFilename)
        _LOG_SIZES_AT_START[str(path)] = path.stat().st_size if path.is_file() else None


def undo_log_writes() -> None:
    """Close the run's log files and bring each back to what it was at the start (a new one removed)."""
    for handler in run_log_handlers():
        handler.close()
        logging.getLogger().removeHandler(handler)
    for name, size in _LOG_SIZES_AT_START.items():
        path = Path(name)
        try:
            if size is None:
                path.unlink(missing_ok=True)
            elif path.is_file() and path.stat().st_size > size:
                os.truncate(path, size)
        except OSError:
            pass


def log_to_file(message: str) -> None:
    """``message`` as an ERROR record in the run's log file only (the terminal has it already)."""
    record = logging.LogRecord("mscvp_lit", logging.ERROR, __file__, 0, message, None, None)
    for handler in run_log_handlers():
        handler.handle(record)


def remove_started_dir(output_dir: Path) -> None:
    """Remove the run dir of a run that stopped before it began, when it holds only its log file."""
    try:
        entries = list(output_dir.iterdir())
        if any(not (p.is_file() and p.suffix == ".log") for p in entries):
            return
        for handler in run_log_handlers():
            if Path(handler.baseFilename).parent.resolve() == output_dir.resolve():
                handler.close()
                logging.getLogger().removeHandler(handler)
        for entry in entries:
            entry.unlink()
        output_dir.rmdir()
    except OSError:
        pass
