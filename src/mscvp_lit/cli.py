"""The Hydra app: ``python -m mscvp_lit [overrides]``.

Builds data, model, callbacks, loggers and trainer from the composed config, trains and/or tests,
writes ``metrics.json`` and the resolved config into the run's output dir, and prints a summary.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
import time
import traceback
import warnings
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from mscvp_lit.config import (
    ConfigError,
    config_dir,
    instantiate_collection,
    instantiate_node,
    validate_config,
)
from mscvp_lit.runtime import peak_memory, reset_peak_memory

log = logging.getLogger("mscvp_lit")


def _quiet_libraries() -> None:
    for name in ("lightning.pytorch", "lightning.fabric", "lightning", "torch.distributed"):
        logging.getLogger(name).setLevel(logging.WARNING)
    warnings.filterwarnings("ignore", message=".*does not have many workers.*")
    warnings.filterwarnings("ignore", message=".*LeafSpec.*")
    warnings.filterwarnings("ignore", message=".*`isinstance\\(treespec, LeafSpec\\)`.*")


def _write_json_atomic(path: Path, payload: dict[str, Any]) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(payload, indent=2, sort_keys=True, default=_jsonable))
    os.replace(tmp, path)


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


def run(cfg: DictConfig) -> dict[str, Any]:
    """Train and/or test as configured; returns the metrics.json payload."""
    import lightning as L

    start = time.perf_counter()
    output_dir = Path(cfg.paths.output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    validate_config(cfg)
    if _is_rank_zero():
        (output_dir / "config_resolved.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))

    L.seed_everything(cfg.seed, workers=True, verbose=False)
    datamodule = instantiate_node(cfg, "data")
    model = instantiate_node(cfg, "model")
    if cfg.get("stop_on_nonfinite_loss") is not None:
        model.stop_on_nonfinite = bool(cfg.stop_on_nonfinite_loss)
    callbacks = instantiate_collection(cfg, "callbacks")
    loggers = instantiate_collection(cfg, "logger")
    trainer = instantiate_node(
        cfg, "trainer", callbacks=callbacks, logger=loggers or False, default_root_dir=str(output_dir)
    )
    for logger in loggers:
        if hasattr(logger, "log_hyperparams"):
            logger.log_hyperparams(OmegaConf.to_container(cfg, resolve=True))

    if not cfg.get("train") and cfg.get("ckpt_path") is None:
        log.warning(
            "train=false without ckpt_path: testing the freshly initialised network (seed %s)", cfg.seed
        )
    metrics: dict[str, Any] = {}
    if cfg.get("train"):
        trainer.fit(model=model, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"))
        metrics.update({k: v for k, v in trainer.callback_metrics.items() if k.startswith("val/")})
    test_seconds_per_view = None
    if cfg.get("test"):
        reset_peak_memory()
        trainer.test(model=model, datamodule=datamodule, ckpt_path=_checkpoint_to_test(trainer, cfg))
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
        "test_num_levels": model.test_num_levels or getattr(model.net, "num_levels", None),
        "config_overrides": _task_overrides(),
        "global_step": int(trainer.global_step),
    }
    if trainer.is_global_zero:
        _write_json_atomic(output_dir / "metrics.json", payload)
        _print_summary(payload, output_dir)
    return payload


def _task_overrides() -> list[str]:
    try:
        return list(HydraConfig.get().overrides.task)
    except ValueError:
        return []


def _print_summary(payload: dict[str, Any], output_dir: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"mscvp_lit: {payload['experiment'] or 'run'} ({output_dir})", show_lines=False)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in payload["metrics"].items():
        if "/stage" in key:
            continue
        table.add_row(key, "n/a" if value is None else f"{value:.4f}")
    table.add_row("wall time (s)", f"{payload['wall_time_s']:.1f}")
    table.add_row(
        f"peak memory ({payload['peak_memory_kind']}, MB)", f"{payload['peak_memory_bytes'] / 2**20:.0f}"
    )
    if payload["test_seconds_per_view"] is not None:
        table.add_row("test seconds per view", f"{payload['test_seconds_per_view']:.3f}")
    Console(stderr=False).print(table)


def _write_failure(cfg: DictConfig, err: BaseException) -> None:
    try:
        output_dir = Path(cfg.paths.output_dir)
        output_dir.mkdir(parents=True, exist_ok=True)
        peak_bytes, peak_kind = peak_memory()
        _write_json_atomic(
            output_dir / "metrics.json",
            {
                "experiment": cfg.get("experiment_name"),
                "seed": int(cfg.get("seed", 0)),
                "status": "failed",
                "error": f"{type(err).__name__}: {err}",
                "metrics": {},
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


@hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="main")
def main(cfg: DictConfig) -> float | None:
    """Entry point; returns the final test (or val) MAE for Hydra sweepers."""
    from mscvp_lit.models.module import NonFiniteLossError

    _quiet_libraries()
    try:
        payload = run(cfg)
    except (ConfigError, NonFiniteLossError) as err:
        _write_failure(cfg, err)
        _close_wandb()
        print(f"mscvp_lit: error: {err}", file=sys.stderr)
        if _is_multirun():
            return None
        raise SystemExit(2) from None
    except Exception as err:
        _write_failure(cfg, err)
        _close_wandb()
        if _is_multirun():  # one failed job must not stop the sweep; it is recorded as failed
            traceback.print_exc()
            return None
        raise
    _close_wandb()
    return payload["metrics"].get("test/mae", payload["metrics"].get("val/mae"))


if __name__ == "__main__":
    main()
