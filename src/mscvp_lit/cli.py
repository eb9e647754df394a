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
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException, MissingConfigException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from mscvp_lit.config import (
    ConfigError,
    config_dir,
    instantiate_collection,
    instantiate_node,
    validate_config,
)
from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats import atomic_open
from mscvp_lit.hardware import warn_if_bf16_emulated
from mscvp_lit.run_guards import (
    RunDirInUse,
    check_output_dir,
    check_run_mode,
    command_line,
    keep_csv_history,
    run_status,
)
from mscvp_lit.run_summary import empty_cloud_warnings, print_summary
from mscvp_lit.runtime import peak_memory, reset_peak_memory

log = logging.getLogger("mscvp_lit")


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


def _load_checkpoints(cfg: DictConfig, model: Any) -> None:
    """Check ``ckpt_path`` and load ``init_from`` before anything is trained (CheckpointError)."""
    from mscvp_lit.checkpoints import check_checkpoint, load_initial_weights

    net_choice = _choice("model/net")
    init_from, ckpt_path = cfg.get("init_from"), cfg.get("ckpt_path")
    if init_from is not None:
        if ckpt_path is not None:
            raise ConfigError(
                f"init_from={init_from} and ckpt_path={ckpt_path} are both set: ckpt_path resumes a "
                "training (or evaluates a checkpoint), init_from starts one from other weights; keep one"
            )
        left = load_initial_weights(model, init_from, strict=bool(cfg.init_strict), net_choice=net_choice)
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
    output_dir.mkdir(parents=True, exist_ok=True)
    validate_config(cfg)
    warn_if_bf16_emulated(
        OmegaConf.select(cfg, "trainer.precision"),
        OmegaConf.select(cfg, "model.net.execution.inference_dtype"),
        OmegaConf.select(cfg, "trainer.accelerator", default="auto"),
    )
    if _is_rank_zero():
        with atomic_open(output_dir / "config_resolved.yaml") as handle:
            handle.write(OmegaConf.to_yaml(cfg, resolve=True))

    L.seed_everything(cfg.seed, workers=True, verbose=False)
    datamodule = instantiate_node(cfg, "data")
    model = instantiate_node(cfg, "model")
    _load_checkpoints(cfg, model)
    callbacks = instantiate_collection(cfg, "callbacks")
    progress.callbacks = callbacks
    check_run_inputs(datamodule, model, callbacks, train=bool(cfg.get("train")), test=bool(cfg.get("test")))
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
        "warnings": empty_cloud_warnings(callbacks) if cfg.get("test") else [],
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
    if isinstance(err, RunDirInUse):  # the earlier run's metrics.json stays as it is
        return
    try:
        output_dir = Path(cfg.paths.output_dir)
        output_dir.mkdir(parents=True, exist_ok=True)
        peak_bytes, peak_kind = peak_memory()
        metrics = progress.collect() if progress is not None else {}
        _write_json_atomic(
            output_dir / "metrics.json",
            {
                "experiment": cfg.get("experiment_name"),
                "seed": int(cfg.get("seed", 0)),
                "status": "failed",
                "error": f"{type(err).__name__}: {err}",
                "metrics": {k: _finite_or_none(v) for k, v in sorted(metrics.items())},
                "wall_time_s": None,
                "peak_memory_bytes": peak_bytes,
                "peak_memory_kind": peak_kind,
                "test_seconds_per_view": None,
                "test_num_levels": None,
                "config_overrides": _task_overrides(),
            },
        )
    except Exception:  # the original error matters more than the failure record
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


def interrupt_message(cfg: DictConfig, progress: _Progress) -> str:
    """One line for Ctrl-C: the checkpoint written and the exact command that resumes from it."""
    saved = progress.exception_checkpoint()
    step = getattr(progress.trainer, "global_step", None)
    where = f" at step {step}" if step is not None else ""
    if saved is None:
        return f"mscvp_lit: interrupted{where}; no checkpoint was written (training had not started)."
    kept = [o for o in _task_overrides() if not o.startswith(("ckpt_path=", "overwrite="))]
    resume = command_line([*kept, f"ckpt_path={saved}", f"hydra.run.dir={cfg.paths.output_dir}"])
    return f"mscvp_lit: interrupted{where}; checkpoint written: {saved}; resume with: {resume}"


def _interrupted(progress: _Progress) -> bool:
    return bool(getattr(progress.trainer, "interrupted", False))


@hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="main")
def _app(cfg: DictConfig) -> float | None:
    """The Hydra task; returns the final test (or val) MAE for Hydra sweepers."""
    from mscvp_lit.checkpoints import CheckpointError
    from mscvp_lit.models.module import NonFiniteLossError

    _quiet_libraries()
    output_dir = Path(cfg.paths.output_dir)
    if _skip_done(cfg) and run_status(output_dir) == "ok":
        print(f"mscvp_lit: {output_dir} is done (metrics.json: ok): skipped (sweep.skip_done=true)")
        return _stored_objective(output_dir)
    progress = _Progress()
    try:
        payload = run(cfg, progress)
    except (KeyboardInterrupt, SystemExit) as err:
        # Lightning turns Ctrl-C during fit/test into sys.exit(1) after its on_exception hooks
        if isinstance(err, SystemExit) and not _interrupted(progress):
            raise
        _write_failure(cfg, KeyboardInterrupt("interrupted (Ctrl-C)"), progress)
        _close_wandb()
        print(interrupt_message(cfg, progress), file=sys.stderr)
        raise SystemExit(130) from None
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
    user_full_error = "HYDRA_FULL_ERROR" in os.environ
    if not user_full_error:
        os.environ["HYDRA_FULL_ERROR"] = "1"  # composition errors then reach this function
    from mscvp_lit.sweep_report import last_sweep_failed

    launcher_problem = check_launcher(sys.argv[1:])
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
