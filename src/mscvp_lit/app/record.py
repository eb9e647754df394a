"""The run's record: how far a run got (:class:`Progress`), the one writer of ``metrics.json`` (a finished
run and a failed one alike), and the one objective rule a sweeper reads (test MAE, else val MAE)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from mscvp_lit.app.context import hydra_config, is_multirun, task_overrides
from mscvp_lit.app.logs import log_to_file, remove_started_dir, undo_log_writes
from mscvp_lit.app.run_guards import RunDirInUse, write_run_record
from mscvp_lit.formats import atomic_open, finite_or_none
from mscvp_lit.machine.runtime import peak_memory


@dataclass
class Progress:
    """What a run has reached, for the failure record: its trainer, callbacks and metrics so far."""

    metrics: dict[str, Any] = field(default_factory=dict)
    trainer: Any = None
    callbacks: list[Any] = field(default_factory=list)
    # the run passed its start-up checks and began writing into its dir
    committed: bool = False
    # Hydra made the run dir for this run (it was not there before)
    dir_was_made: bool = False

    def position(self) -> str:
        """Where the run is, for the interrupt message: "(fit, step 12)" (training), "" before it."""
        step = getattr(self.trainer, "global_step", None)
        if step is None:
            return ""
        stage = getattr(getattr(getattr(self.trainer, "state", None), "stage", None), "value", None)
        return f"({stage or 'run'}, step {step})"

    def collect(self) -> dict[str, Any]:
        """The val/test metrics logged so far (also those of a fit that stopped)."""
        logged = getattr(self.trainer, "callback_metrics", None) or {}
        found = {k: v for k, v in logged.items() if k.startswith(("val/", "test/"))}
        return {**found, **self.metrics}

    def exception_checkpoint(self) -> Path | None:
        from mscvp_lit.checkpoints import FitExceptionCheckpoint

        for callback in self.callbacks:
            if isinstance(callback, FitExceptionCheckpoint) and Path(callback.ckpt_path).is_file():
                return Path(callback.ckpt_path)
        return None


def _as_float(value: Any) -> float | None:
    """A logged value (a tensor, a number) as a float; None where it is none."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def _jsonable(value: Any) -> Any:
    number = _as_float(value)
    return str(value) if number is None else number


def objective(metrics: dict[str, Any]) -> float | None:
    """What a sweeper minimises: the test MAE, else the validation MAE (None when neither was logged)."""
    value = metrics.get("test/mae", metrics.get("val/mae"))
    return None if value is None else _as_float(value)


def stored_objective(output_dir: Path) -> float | None:
    """The objective of the run recorded in ``output_dir/metrics.json`` (None when there is none)."""
    try:
        metrics = json.loads((output_dir / "metrics.json").read_text()).get("metrics") or {}
    except (OSError, ValueError, AttributeError):
        return None
    return objective(metrics)


def metrics_payload(
    cfg: DictConfig,
    metrics: dict[str, Any],
    *,
    error: str | None = None,
    wall_time_s: float | None = None,
    **run_facts: Any,
) -> dict[str, Any]:
    """The ``metrics.json`` of a run: status ``ok`` (``error`` None) or ``failed``, every metric a finite
    float or null, and what the run measured about itself (``run_facts``: test_seconds_per_view,
    test_num_levels, global_step, warnings; absent ones are null)."""
    peak_bytes, peak_kind = peak_memory()
    return {
        "experiment": cfg.get("experiment_name"),
        "seed": int(cfg.get("seed", 0)),
        "status": "ok" if error is None else "failed",
        "error": error,
        "metrics": {k: finite_or_none(_as_float(v)) for k, v in sorted(metrics.items())},
        "wall_time_s": wall_time_s,
        "peak_memory_bytes": peak_bytes,
        "peak_memory_kind": peak_kind,
        "test_seconds_per_view": run_facts.pop("test_seconds_per_view", None),
        "test_num_levels": run_facts.pop("test_num_levels", None),
        "config_overrides": task_overrides(),
        **run_facts,
    }


def write_metrics(output_dir: Path, payload: dict[str, Any]) -> None:
    """Write ``output_dir/metrics.json`` atomically (a reader never sees half of it)."""
    with atomic_open(output_dir / "metrics.json", "w", durable=True) as handle:
        handle.write(json.dumps(payload, indent=2, sort_keys=True, default=_jsonable))


def write_failure(cfg: DictConfig, err: BaseException, progress: Progress | None = None) -> None:
    """The failure record: ``metrics.json`` with status failed, and the error in the run's log file.

    A refused run (the dir holds an earlier run's results) writes nothing. A single run that stops
    before it passed its start-up checks leaves nothing either (the error is on the terminal; a run dir
    Hydra made for it is removed again); a sweep job does leave its record and ``.hydra/``, which the
    sweep's report and its rerun command read."""
    if isinstance(err, RunDirInUse):  # the earlier run's files stay as they are
        undo_log_writes()
        return
    output_dir = Path(cfg.paths.output_dir)
    committed = progress is not None and progress.committed
    if not committed and not is_multirun():
        undo_log_writes()
        if progress is not None and progress.dir_was_made:
            remove_started_dir(output_dir)
        return
    try:
        output_dir.mkdir(parents=True, exist_ok=True)
        if not committed:
            write_run_record(output_dir, cfg, hydra_config())
        error = f"{type(err).__name__}: {err}"
        metrics = progress.collect() if progress is not None else {}
        write_metrics(output_dir, metrics_payload(cfg, metrics, error=error))
        log_to_file(f"the run stopped: {error}")
    except Exception:  # the original error matters more than the failure record
        pass
