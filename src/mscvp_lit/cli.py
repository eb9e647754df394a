"""The Hydra app: ``python -m mscvp_lit [overrides]``.

Builds data, model, callbacks, loggers and trainer from the composed config, trains and/or tests,
writes ``metrics.json`` and the resolved config into the run's output dir, and prints a summary.
"""

from __future__ import annotations

import difflib
import json
import logging
import math
import os
import re
import shutil
import sys
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException, MissingConfigException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from mscvp_lit.config import (
    config_dir,
    instantiate_collection,
    instantiate_node,
    validate_config,
)
from mscvp_lit.errors import CheckpointError, ConfigError, DataFormatError, NonFiniteLossError
from mscvp_lit.formats import atomic_open
from mscvp_lit.hardware import warn_if_bf16_emulated
from mscvp_lit.interrupts import InterruptWatch
from mscvp_lit.run_guards import (
    RunDirInUse,
    check_output_dir,
    check_run_mode,
    command_line,
    keep_csv_history,
    run_dir_was_made,
    run_status,
    set_aside_earlier_results,
    write_run_record,
)
from mscvp_lit.run_summary import cloud_warnings, print_summary
from mscvp_lit.runtime import peak_memory, reset_peak_memory

log = logging.getLogger("mscvp_lit")
# Ctrl-C / SIGTERM: said at once, acted on where the run can save (installed by main())
_WATCH = InterruptWatch()


def _quiet_libraries() -> None:
    for name in ("lightning.pytorch", "lightning.fabric", "lightning", "torch.distributed"):
        logging.getLogger(name).setLevel(logging.WARNING)
    warnings.filterwarnings("ignore", message=".*does not have many workers.*")
    warnings.filterwarnings("ignore", message=".*LeafSpec.*")
    # CPU-only runs: torch warns that pinned memory needs an accelerator; nothing to act on
    warnings.filterwarnings("ignore", message=".*pin_memory.*")
    # "warning: <message>", not the file of the library frame that happened to call the code warning
    warnings.formatwarning = _format_warning
    warnings.filterwarnings("ignore", message=".*`isinstance\\(treespec, LeafSpec\\)`.*")
    # a resumed run's CSV history is kept (metrics.1.csv, ...) before the logger starts its file anew
    warnings.filterwarnings("ignore", message=".*Previous log files in this directory will be deleted.*")
    # a run dir copied or moved before its resume: the best-checkpoint bookkeeping starts anew there
    warnings.filterwarnings("ignore", message=".*The dirpath has changed from.*")


def _format_warning(
    message: Warning | str, category: type[Warning], filename: str, lineno: int, line: str | None = None
) -> str:
    return f"warning: {message}\n"


def _write_json_atomic(path: Path, payload: dict[str, Any]) -> None:
    with atomic_open(path, "w", durable=True) as handle:
        handle.write(json.dumps(payload, indent=2, sort_keys=True, default=_jsonable))


@dataclass
class _Progress:
    """What a run has reached, for the failure record: its trainer, callbacks and metrics so far."""

    metrics: dict[str, Any] = field(default_factory=dict)
    trainer: Any = None
    callbacks: list[Any] = field(default_factory=list)
    # the run passed its start-up checks and began writing into its dir
    committed: bool = False
    # Hydra made the run dir for this run (it was not there before)
    dir_was_made: bool = False

    def position(self) -> str:
        """Where the run is, for the interrupt message: "at step 12" (training), "" before it."""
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


def _choice(group: str) -> str | None:
    """The option chosen for a config group (``model/net``), when running under Hydra."""
    try:
        value = HydraConfig.get().runtime.choices.get(group)
    except ValueError:
        return None
    return None if value is None else str(value)


def _jsonable(value: Any) -> Any:
    try:
        return float(value)
    except (TypeError, ValueError):
        return str(value)


def _finite_or_none(value: Any) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def _is_rank_zero() -> bool:
    from lightning.pytorch.utilities import rank_zero_only

    return getattr(rank_zero_only, "rank", 0) == 0


def _checkpoint_to_test(trainer: Any, cfg: DictConfig) -> str | None:
    """Best-by-val checkpoint of this fit, else its last one, else the given ``ckpt_path``."""
    callback = getattr(trainer, "checkpoint_callback", None)
    if cfg.get("train") and callback is not None:
        if getattr(callback, "best_model_path", ""):
            return str(callback.best_model_path)
        if getattr(callback, "last_model_path", ""):
            return str(callback.last_model_path)
        return None
    return cfg.get("ckpt_path")


def _user_set(key: str) -> bool:
    """Whether ``key`` was given on the command line (not a default of the data or an experiment); a
    config used outside a Hydra app (the Python API) is taken as given in full."""
    if _hydra_config() is None:
        return True
    return any(o.lstrip("+~").split("=", 1)[0] == key for o in _task_overrides())


def _start_weights(cfg: DictConfig, model: Any) -> str | None:
    """The ``init_from`` this run loads, or None. A default of the data's schedule (the packaged
    pretraining) gives way to ``ckpt_path`` and is left out, with a line saying so, where the configured
    network does not fit it; given on the command line, neither is allowed (ConfigError)."""
    from mscvp_lit.checkpoints import read_checkpoint, state_dict_mismatch
    from mscvp_lit.weights import resolve_weights

    init_from, ckpt_path = cfg.get("init_from"), cfg.get("ckpt_path")
    if init_from is None:
        return None
    if _user_set("init_from"):
        if ckpt_path is not None:
            raise ConfigError(
                f"init_from={init_from} and ckpt_path={ckpt_path} are both set: ckpt_path resumes a "
                "training (or evaluates a checkpoint), init_from starts one from other weights; keep one"
            )
        return str(init_from)
    if ckpt_path is not None:
        return None
    saved = read_checkpoint(resolve_weights(str(init_from)))["state_dict"]
    problems = state_dict_mismatch(saved, model.state_dict())
    if problems:
        print(
            f"mscvp_lit: starting from random weights (seed {cfg.seed}): the data's default start "
            f"init_from={init_from} is for the default network (model/net=mscvp) and does not fit this one "
            f"({problems.split(';')[0]}); give init_from=PATH for weights of this network",
            flush=True,
        )
        return None
    return str(init_from)


def _describe_start(cfg: DictConfig, init_from: str | None) -> str:
    """One line: the weights a training starts from."""
    from mscvp_lit.weights import card, is_packaged

    if cfg.get("ckpt_path") is not None:
        return f"mscvp_lit: resuming from ckpt_path={cfg.ckpt_path}"
    if init_from is None:
        scratch = "init_from=null" if _user_set("init_from") else "no init_from"
        return f"mscvp_lit: starting from random weights (seed {cfg.seed}; {scratch})"
    if is_packaged(init_from):
        info = card(init_from.split(":", 1)[1])
        return (
            f"mscvp_lit: starting from the packaged weights init_from={init_from} ({info['trained_on']}); "
            "init_from=null trains from scratch"
        )
    return f"mscvp_lit: starting from the weights of init_from={init_from}"


def _load_checkpoints(cfg: DictConfig, model: Any) -> None:
    """Check ``ckpt_path`` and load ``init_from`` before anything is trained (CheckpointError); a
    training prints one line on the weights it starts from."""
    from mscvp_lit.checkpoints import check_checkpoint, load_initial_weights
    from mscvp_lit.weights import resolve_weights

    net_choice = _choice("model/net")
    init_from, ckpt_path = _start_weights(cfg, model), cfg.get("ckpt_path")
    if init_from is not None:
        left = load_initial_weights(
            model, resolve_weights(init_from), strict=bool(cfg.init_strict), net_choice=net_choice
        )
        if left:
            log.warning(
                "init_from=%s: %d parameter(s) keep their initial values, first %s",
                init_from,
                len(left),
                left[0],
            )
    if ckpt_path is not None:
        check_checkpoint(
            ckpt_path, model, key="ckpt_path", net_choice=net_choice, resume=bool(cfg.get("train"))
        )
    if cfg.get("train") and _is_rank_zero():
        print(_describe_start(cfg, init_from), flush=True)


def _hydra_config() -> DictConfig | None:
    try:
        return cast(DictConfig, HydraConfig.get())
    except ValueError:
        return None


def _commit_run_dir(cfg: DictConfig, output_dir: Path) -> None:
    """The run has passed its checks: from here on it writes into its dir. An earlier run's files are
    moved aside first (overwrite=true, or a sweep's rerun of a row that is not done), then the run's
    record (``.hydra/``, ``config_resolved.yaml``) is written."""
    output_dir.mkdir(parents=True, exist_ok=True)
    if not _is_rank_zero():
        return
    resumed = bool(cfg.get("train")) and cfg.get("ckpt_path") is not None
    if (bool(cfg.get("overwrite")) or _skip_done(cfg)) and not resumed:
        moved = set_aside_earlier_results(output_dir)
        if moved is not None:
            print(f"mscvp_lit: the earlier results of {output_dir} were moved to {moved}", flush=True)
    write_run_record(output_dir, cfg, _hydra_config())
    with atomic_open(output_dir / "config_resolved.yaml") as handle:
        handle.write(OmegaConf.to_yaml(cfg, resolve=True))


def run(cfg: DictConfig, progress: _Progress | None = None) -> dict[str, Any]:
    """Train and/or test as configured; returns the metrics.json payload.

    Everything that can be checked before training is (the config, the checkpoints, every split's data,
    the pyramid levels against the image sizes, the DTU ground truth); ``progress`` records how far the
    run got, for the failure record.
    """
    import lightning as L
    from lightning.pytorch.loggers import CSVLogger

    from mscvp_lit.preflight import check_run_inputs

    progress = progress if progress is not None else _Progress()
    start = time.perf_counter()
    output_dir = Path(cfg.paths.output_dir)
    check_run_mode(_choice("table"), _is_multirun(), _task_overrides())
    check_output_dir(
        output_dir,
        overwrite=bool(cfg.get("overwrite")) or _skip_done(cfg),
        ckpt_path=cfg.get("ckpt_path"),
        train=bool(cfg.get("train")),
    )
    validate_config(cfg)
    warn_if_bf16_emulated(
        OmegaConf.select(cfg, "trainer.precision"),
        OmegaConf.select(cfg, "model.net.execution.inference_dtype"),
        OmegaConf.select(cfg, "trainer.accelerator", default="auto"),
    )
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    datamodule = instantiate_node(cfg, "data")
    model = instantiate_node(cfg, "model")
    _load_checkpoints(cfg, model)
    callbacks = instantiate_collection(cfg, "callbacks")
    progress.callbacks = callbacks
    check_run_inputs(datamodule, model, callbacks, train=bool(cfg.get("train")), test=bool(cfg.get("test")))
    _commit_run_dir(cfg, output_dir)
    progress.committed = True
    loggers = instantiate_collection(cfg, "logger")
    if cfg.get("train") and cfg.get("ckpt_path") is not None:  # a resume: keep the earlier CSV rows
        for kept in keep_csv_history([Path(lg.log_dir) for lg in loggers if isinstance(lg, CSVLogger)]):
            log.warning("resumed run: the earlier CSV history is kept as %s", kept)
    trainer = instantiate_node(
        cfg, "trainer", callbacks=callbacks, logger=loggers or False, default_root_dir=str(output_dir)
    )
    progress.trainer = trainer
    for logger in loggers:
        if hasattr(logger, "log_hyperparams"):
            logger.log_hyperparams(OmegaConf.to_container(cfg, resolve=True))

    if not cfg.get("train") and cfg.get("ckpt_path") is None and cfg.get("init_from") is None:
        log.warning(
            "train=false without ckpt_path: testing the freshly initialised network (seed %s)", cfg.seed
        )
    metrics = progress.metrics
    if cfg.get("train"):
        trainer.fit(model=model, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"))
        metrics.update({k: v for k, v in trainer.callback_metrics.items() if k.startswith("val/")})
    test_seconds_per_view = None
    if cfg.get("test"):
        reset_peak_memory()
        # verbose=False: the summary below is the one table of results
        trainer.test(
            model=model, datamodule=datamodule, ckpt_path=_checkpoint_to_test(trainer, cfg), verbose=False
        )
        metrics.update({k: v for k, v in trainer.callback_metrics.items() if k.startswith("test/")})
        test_seconds_per_view = model.test_seconds_per_view
    peak_bytes, peak_kind = peak_memory()
    payload = {
        "experiment": cfg.get("experiment_name"),
        "seed": int(cfg.seed),
        "status": "ok",
        "error": None,
        "metrics": {k: _finite_or_none(v) for k, v in sorted(metrics.items())},
        "wall_time_s": time.perf_counter() - start,
        "peak_memory_bytes": peak_bytes,
        "peak_memory_kind": peak_kind,
        "test_seconds_per_view": test_seconds_per_view,
        "test_num_levels": model.test_num_levels,
        "config_overrides": _task_overrides(),
        "global_step": int(trainer.global_step),
        "warnings": cloud_warnings(callbacks) if cfg.get("test") else [],
    }
    if trainer.is_global_zero:
        _write_json_atomic(output_dir / "metrics.json", payload)
        print_summary(payload, output_dir)
    return payload


def _skip_done(cfg: DictConfig) -> bool:
    return bool(OmegaConf.select(cfg, "sweep.skip_done", default=False))


def _task_overrides() -> list[str]:
    try:
        return list(HydraConfig.get().overrides.task)
    except ValueError:
        return []


def _write_failure(cfg: DictConfig, err: BaseException, progress: _Progress | None = None) -> None:
    """The failure record: ``metrics.json`` with status failed, and the error in the run's log file.

    A refused run (the dir holds an earlier run's results) writes nothing. A single run that stops
    before it passed its start-up checks leaves nothing either (the error is on the terminal; a run dir
    Hydra made for it is removed again); a sweep job does leave its record and ``.hydra/``, which the
    sweep's report and its rerun command read."""
    if isinstance(err, RunDirInUse):  # the earlier run's files stay as they are
        _undo_log_writes()
        return
    output_dir = Path(cfg.paths.output_dir)
    committed = progress is not None and progress.committed
    if not committed and not _is_multirun():
        _undo_log_writes()
        if progress is not None and progress.dir_was_made:
            _remove_started_dir(output_dir)
        return
    try:
        output_dir.mkdir(parents=True, exist_ok=True)
        if not committed:
            write_run_record(output_dir, cfg, _hydra_config())
        peak_bytes, peak_kind = peak_memory()
        metrics = progress.collect() if progress is not None else {}
        error = f"{type(err).__name__}: {err}"
        _write_json_atomic(
            output_dir / "metrics.json",
            {
                "experiment": cfg.get("experiment_name"),
                "seed": int(cfg.get("seed", 0)),
                "status": "failed",
                "error": error,
                "metrics": {k: _finite_or_none(v) for k, v in sorted(metrics.items())},
                "wall_time_s": None,
                "peak_memory_bytes": peak_bytes,
                "peak_memory_kind": peak_kind,
                "test_seconds_per_view": None,
                "test_num_levels": None,
                "config_overrides": _task_overrides(),
            },
        )
        _log_to_file(f"the run stopped: {error}")
    except Exception:  # the original error matters more than the failure record
        pass


def _run_log_handlers() -> list[logging.FileHandler]:
    return [h for h in logging.getLogger().handlers if isinstance(h, logging.FileHandler)]


# the size of each run log file when the task started (None: not there yet), so that a run stopped
# before it began can take back what its warnings wrote into the run dir
_LOG_SIZES_AT_START: dict[str, int | None] = {}


def _note_log_sizes() -> None:
    _LOG_SIZES_AT_START.clear()
    for handler in _run_log_handlers():
        path = Path(handler.baseFilename)
        _LOG_SIZES_AT_START[str(path)] = path.stat().st_size if path.is_file() else None


def _undo_log_writes() -> None:
    """Close the run's log files and bring each back to what it was at the start (a new one removed)."""
    for handler in _run_log_handlers():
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


def _log_to_file(message: str) -> None:
    """``message`` as an ERROR record in the run's log file only (the terminal has it already)."""
    record = logging.LogRecord("mscvp_lit", logging.ERROR, __file__, 0, message, None, None)
    for handler in _run_log_handlers():
        handler.handle(record)


def _remove_started_dir(output_dir: Path) -> None:
    """Remove the run dir of a run that stopped before it began, when it holds only its log file."""
    try:
        entries = list(output_dir.iterdir())
        if any(not (p.is_file() and p.suffix == ".log") for p in entries):
            return
        for handler in _run_log_handlers():
            if Path(handler.baseFilename).parent.resolve() == output_dir.resolve():
                handler.close()
                logging.getLogger().removeHandler(handler)
        for entry in entries:
            entry.unlink()
        output_dir.rmdir()
    except OSError:
        pass


def _is_multirun() -> bool:
    try:
        mode = HydraConfig.get().mode
    except ValueError:
        return False
    return mode is not None and mode.name == "MULTIRUN"


def _close_wandb() -> None:
    if "wandb" in sys.modules:
        import wandb

        if wandb.run is not None:
            wandb.finish()


def user_message(err: BaseException, saved: Path | None = None) -> str:
    """One paragraph for an error the user can fix: what is wrong, where, and how to fix it."""
    message = str(err).rstrip(".")
    hint = getattr(err, "hint", None)
    if hint:
        message += f". To fix: {hint}"
    if saved is not None:
        message += f". The progress so far is saved: resume with ckpt_path={saved}"
    return f"mscvp_lit: error: {message}."


def _stored_objective(output_dir: Path) -> float | None:
    try:
        metrics = json.loads((output_dir / "metrics.json").read_text()).get("metrics") or {}
    except (OSError, ValueError, AttributeError):
        return None
    value = metrics.get("test/mae", metrics.get("val/mae"))
    return None if value is None else float(value)


def interrupt_message(cfg: DictConfig, progress: _Progress, stopped: str = "interrupted") -> str:
    """One line for Ctrl-C / SIGTERM: the checkpoint written and the exact command that resumes from it
    (for a sweep job: into its own job dir, without ``-m``)."""
    saved = progress.exception_checkpoint()
    step = getattr(progress.trainer, "global_step", None)
    where = f" at step {step}" if step is not None else ""
    if saved is None:
        return f"mscvp_lit: {stopped}{where}; no checkpoint was written (training had not started)."
    kept = [o for o in _task_overrides() if not o.startswith(("ckpt_path=", "overwrite="))]
    resume = command_line([*kept, f"ckpt_path={saved}", f"hydra.run.dir={cfg.paths.output_dir}"])
    return f"mscvp_lit: {stopped}{where}; checkpoint written: {saved}; resume with: {resume}"


def _interrupted(progress: _Progress) -> bool:
    return bool(getattr(progress.trainer, "interrupted", False))


@hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="main")
def _app(cfg: DictConfig) -> float | None:
    """The Hydra task; returns the final test (or val) MAE for Hydra sweepers."""
    _quiet_libraries()
    _note_log_sizes()
    output_dir = Path(cfg.paths.output_dir)
    if _skip_done(cfg) and run_status(output_dir) == "ok":
        print(f"mscvp_lit: {output_dir} is done (metrics.json: ok): skipped (sweep.skip_done=true)")
        return _stored_objective(output_dir)
    progress = _Progress(dir_was_made=run_dir_was_made())
    _WATCH.follow(progress.position)
    try:
        payload = run(cfg, progress)
    except (KeyboardInterrupt, SystemExit) as err:
        # Lightning turns Ctrl-C during fit/test into sys.exit(1) after its on_exception hooks
        if isinstance(err, SystemExit) and not _interrupted(progress):
            raise
        reason = _WATCH.stop_reason()
        stopped = "terminated (SIGTERM)" if reason == "SIGTERM" else "interrupted (Ctrl-C)"
        _write_failure(cfg, KeyboardInterrupt(stopped), progress)
        _close_wandb()
        print(interrupt_message(cfg, progress, stopped.split(" ")[0]), file=sys.stderr)
        raise SystemExit(_WATCH.exit_status()) from None
    except (ConfigError, DataFormatError, CheckpointError, NonFiniteLossError) as err:
        _write_failure(cfg, err, progress)
        _close_wandb()
        print(user_message(err, progress.exception_checkpoint()), file=sys.stderr)
        if _is_multirun():
            return None
        raise SystemExit(2) from None
    except Exception as err:
        _write_failure(cfg, err, progress)
        _close_wandb()
        if _is_multirun():  # one failed job must not stop the sweep; it is recorded as failed
            traceback.print_exc()
            return None
        raise
    _close_wandb()
    return payload["metrics"].get("test/mae", payload["metrics"].get("val/mae"))


_DETAIL_PREFIXES = ("full_key:", "object_type=", "reference_type=", "Set the environment variable")


def _describe_unknown_key(err: BaseException) -> str | None:
    """``trainer.max_epoch=3``: the closest key of the composed node and the override that sets it
    (Hydra's own advice, ``+trainer.max_epoch=3``, adds a key that the component then refuses)."""
    cause = err.__cause__
    parent = getattr(cause, "parent_node", None)
    key, full_key = getattr(cause, "key", None), getattr(cause, "full_key", None)
    given = re.search(r"Could not override '([^']+)'.*?use \+\1=(.*)$", str(err), re.S)
    if not isinstance(parent, DictConfig) or key is None or not full_key or given is None:
        return None
    override, value = given.group(1), given.group(2).strip()
    depth = len(re.sub(r"\[(\d+)\]", r".\1", str(full_key)).split(".")) - 1  # levels[0] -> levels.0
    parts = override.split(".")
    prefix, rest = ".".join(parts[:depth]), parts[depth + 1 :]
    keys = sorted(str(k) for k in parent)
    where = prefix or "the top level"
    close = difflib.get_close_matches(str(key), keys, n=1)
    if close:
        fixed = ".".join([*parts[:depth], close[0], *rest])
        return f"{override}={value}: {where} has no key '{key}'; did you mean {fixed}={value}?"
    nested = [f"{k}.{key}" for k in keys if isinstance(parent.get(k), DictConfig) and key in parent[k]]
    if nested and not rest:
        return f"{override}={value}: {where} has no key '{key}'; did you mean {nested[0]}={value}?"
    shown = ", ".join(keys[:25]) + (", ..." if len(keys) > 25 else "")
    return f"{override}={value}: {where} has no key '{key}'; its keys: {shown}"


def describe_compose_error(err: BaseException) -> str:
    """One line for a configuration Hydra could not compose (unknown option, wrong type, bad key)."""
    if isinstance(err, MissingConfigException) and err.missing_cfg_file and err.options:
        group, _, name = str(err.missing_cfg_file).rpartition("/")
        if group:
            options = sorted(str(o) for o in err.options)
            close = difflib.get_close_matches(name, options, n=1)
            guess = f" (did you mean {group}={close[0]}?)" if close else ""
            return f"unknown {group} '{name}'{guess}; choose one of: {', '.join(options)}"
    unknown = _describe_unknown_key(err)
    if unknown is not None:
        return unknown
    lines = []
    for part in (err, err.__cause__):
        if part is None:
            continue
        for line in str(part).splitlines():
            line = line.strip().rstrip(".")
            if line and not line.startswith(_DETAIL_PREFIXES) and line not in lines:
                lines.append(line)
    if lines and lines[0].startswith("Error merging override "):
        lines[0] = lines[0].removeprefix("Error merging override ") + ":"
        return " ".join(lines)
    return "; ".join(lines) or type(err).__name__


def check_launcher(argv: list[str]) -> str | None:
    """``hydra/launcher=slurm`` on a machine without SLURM: what to do instead (None when fine)."""
    chosen = [a.split("=", 1)[1] for a in argv if a.startswith("hydra/launcher=")]
    if not chosen or "slurm" not in chosen[-1] or shutil.which("sbatch") or shutil.which("srun"):
        return None
    return (
        f"hydra/launcher={chosen[-1]} submits the jobs to SLURM, but sbatch/srun are not on this machine's "
        "PATH: run the command on the cluster's login node, or use hydra/launcher=local (parallel jobs "
        "here) or no launcher (one job after another)"
    )


# Hydra's own command-line flags (python -m mscvp_lit --help lists them)
_HYDRA_FLAGS = (
    "--help", "-h", "--hydra-help", "--version", "--cfg", "-c", "--resolve", "--package", "-p", "--run",
    "-r", "--multirun", "-m", "--shell-completion", "-sc", "--config-path", "-cp", "--config-name", "-cn",
    "--config-dir", "-cd", "--experimental-rerun", "--info", "-i",
)  # fmt: skip


def check_override_syntax(argv: list[str]) -> str | None:
    """Overrides Hydra would misread, with the form to use (None when all are fine): a leading ``--``
    (``--data=blendedmvs``) and a ``~`` the shell did not expand (``data.root=~/x``)."""
    for arg in argv:
        name = arg.split("=", 1)[0]
        if arg.startswith("-") and name not in _HYDRA_FLAGS and "=" in arg:
            plain = arg.lstrip("-")
            return f"{arg}: overrides take no leading dashes: {plain}"
        if "=" in arg and not arg.startswith("-") and arg.split("=", 1)[1].startswith("~"):
            value = arg.split("=", 1)[1]
            return (
                f"{arg}: the shell expands ~ only at the start of a word, so {value} reached the app as it "
                f"is: use {name}=$HOME{value[1:]} or an absolute path"
            )
    return None


def describe_os_error(err: OSError) -> str:
    """One line for a file the app could not create or open: which, why, and the usual fix."""
    where = f" {err.filename}" if err.filename else ""
    return (
        f"cannot use{where} ({err.strerror or err}); when it is the run's output folder, choose a writable "
        "one: hydra.run.dir=DIR (hydra.sweep.dir=DIR with -m)"
    )


def main() -> None:
    """``python -m mscvp_lit``: the Hydra app. A configuration Hydra cannot compose stops it with one
    paragraph and exit status 2, like every other configuration or data error (``HYDRA_FULL_ERROR=1``
    shows Hydra's own report instead)."""
    _WATCH.install()
    user_full_error = "HYDRA_FULL_ERROR" in os.environ
    if not user_full_error:
        os.environ["HYDRA_FULL_ERROR"] = "1"  # composition errors then reach this function
    from mscvp_lit.sweep_report import last_sweep_failed

    launcher_problem = check_launcher(sys.argv[1:]) or check_override_syntax(sys.argv[1:])
    if launcher_problem is not None:
        print(f"mscvp_lit: error: {launcher_problem}", file=sys.stderr)
        raise SystemExit(2)
    try:
        _app()
    except (HydraException, OmegaConfBaseException) as err:
        if user_full_error:
            raise
        print(f"mscvp_lit: error: {describe_compose_error(err)}", file=sys.stderr)
        raise SystemExit(2) from None
    except OSError as err:  # Hydra creating the run dir, or writing its .hydra/ files
        if user_full_error:
            raise
        print(f"mscvp_lit: error: {describe_os_error(err)}", file=sys.stderr)
        raise SystemExit(2) from None
    except Exception:
        if user_full_error:
            raise
        traceback.print_exc()
        raise SystemExit(1) from None
    finally:
        if not user_full_error:
            os.environ.pop("HYDRA_FULL_ERROR", None)
    if last_sweep_failed():
        raise SystemExit(1)


if __name__ == "__main__":
    main()
