"""The app's wiring: from a composed config to a finished run (checks, data, model, callbacks, loggers,
trainer; fit and/or test; ``metrics.json`` and the summary)."""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from mscvp_lit.app.context import choice, hydra_config, is_multirun, is_rank_zero, skip_done, task_overrides
from mscvp_lit.app.record import Progress, metrics_payload, write_metrics
from mscvp_lit.app.run_guards import (
    check_output_dir,
    check_run_mode,
    keep_csv_history,
    set_aside_earlier_results,
    write_run_record,
)
from mscvp_lit.app.run_summary import cloud_warnings, print_summary
from mscvp_lit.app.start import checkpoint_to_test, load_checkpoints
from mscvp_lit.config.compose import instantiate_collection, instantiate_node, validate_config
from mscvp_lit.formats import atomic_open
from mscvp_lit.machine.hardware import warn_if_bf16_emulated
from mscvp_lit.machine.runtime import reset_peak_memory

log = logging.getLogger("mscvp_lit")


def commit_run_dir(cfg: DictConfig, output_dir: Path) -> None:
    """The run has passed its checks: from here on it writes into its dir. An earlier run's files are
    moved aside first (overwrite=true, or a sweep's rerun of a row that is not done), then the run's
    record (``.hydra/``, ``config_resolved.yaml``) is written."""
    output_dir.mkdir(parents=True, exist_ok=True)
    if not is_rank_zero():
        return
    resumed = bool(cfg.get("train")) and cfg.get("ckpt_path") is not None
    if (bool(cfg.get("overwrite")) or skip_done(cfg)) and not resumed:
        moved = set_aside_earlier_results(output_dir)
        if moved is not None:
            print(f"mscvp_lit: the earlier results of {output_dir} were moved to {moved}", flush=True)
    write_run_record(output_dir, cfg, hydra_config())
    with atomic_open(output_dir / "config_resolved.yaml") as handle:
        handle.write(OmegaConf.to_yaml(cfg, resolve=True))


def run(cfg: DictConfig, progress: Progress | None = None) -> dict[str, Any]:
    """Train and/or test as configured; returns the metrics.json payload.

    Everything that can be checked before training is (the config, the checkpoints, every split's data,
    the pyramid levels against the image sizes, the DTU ground truth); ``progress`` records how far the
    run got, for the failure record.
    """
    progress = progress if progress is not None else Progress()
    start = time.perf_counter()
    output_dir = Path(cfg.paths.output_dir)
    check_run_mode(choice("table"), is_multirun(), task_overrides())
    check_output_dir(
        output_dir,
        overwrite=bool(cfg.get("overwrite")) or skip_done(cfg),
        ckpt_path=cfg.get("ckpt_path"),
        train=bool(cfg.get("train")),
    )
    validate_config(cfg)
    warn_if_bf16_emulated(
        OmegaConf.select(cfg, "trainer.precision"),
        OmegaConf.select(cfg, "model.net.execution.inference_dtype"),
        OmegaConf.select(cfg, "trainer.accelerator", default="auto"),
    )
    # Lightning (and torch) only now: a setting refused above is answered without their import time
    import lightning as L
    from lightning.pytorch.loggers import CSVLogger

    from mscvp_lit.app.preflight import check_run_inputs

    L.seed_everything(cfg.seed, workers=True, verbose=False)
    datamodule = instantiate_node(cfg, "data")
    model = instantiate_node(cfg, "model")
    load_checkpoints(cfg, model)
    callbacks = instantiate_collection(cfg, "callbacks")
    progress.callbacks = callbacks
    check_run_inputs(datamodule, model, callbacks, train=bool(cfg.get("train")), test=bool(cfg.get("test")))
    commit_run_dir(cfg, output_dir)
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
            model=model, datamodule=datamodule, ckpt_path=checkpoint_to_test(trainer, cfg), verbose=False
        )
        metrics.update({k: v for k, v in trainer.callback_metrics.items() if k.startswith("test/")})
        test_seconds_per_view = model.test_seconds_per_view
    payload = metrics_payload(
        cfg,
        metrics,
        wall_time_s=time.perf_counter() - start,
        test_seconds_per_view=test_seconds_per_view,
        test_num_levels=model.test_num_levels,
        global_step=int(trainer.global_step),
        warnings=cloud_warnings(callbacks) if cfg.get("test") else [],
    )
    if trainer.is_global_zero:
        write_metrics(output_dir, payload)
        print_summary(payload, output_dir)
    return payload
