"""Test helpers: repository paths, CLI runs in a subprocess, reading metrics.json."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, open_dict

from mscvp_lit.config.compose import config_dir

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(__file__).resolve().parents[2] / "shared"
# A guard against a hung subprocess, not a speed requirement: the suite must pass on slow and shared
# machines (the main job's wall time differs several-fold between CPUs and under load).
SUBPROCESS_TIMEOUT_S = 3600.0


# ``debug=smoke`` made smaller, for the tests that check what a run writes and not what it learns: one
# training step and every split at 96x128 (0.6 of the smoke size's pixels; a 4-level pyramid still fits)
SMALL_SMOKE = (
    "debug=smoke",
    "trainer.limit_train_batches=1",
    "data.train_resize=[96,128]",
    "data.val_resize=[96,128]",
    "data.test_resize=[96,128]",
)


def cli_env(tmp_cache: Path | None = None) -> dict[str, str]:
    env = dict(os.environ)
    env["WANDB_MODE"] = "offline"
    env.setdefault("MSCVP_CACHE", str(REPO / ".cache" / "mscvp_lit"))
    env["PYTHONWARNINGS"] = "ignore"
    if tmp_cache is not None:
        env["MSCVP_CACHE"] = str(tmp_cache)
    return env


def run_cli(
    *overrides: str,
    timeout: float = SUBPROCESS_TIMEOUT_S,
    module: str = "mscvp_lit",
    extra_env: dict[str, str] | None = None,
) -> subprocess.CompletedProcess[str]:
    """Run ``python -m mscvp_lit <overrides>`` and capture its output."""
    return subprocess.run(
        [sys.executable, "-m", module, *overrides],
        cwd=REPO,
        env={**cli_env(), **(extra_env or {})},
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def read_metrics(run_dir: Path) -> dict[str, Any]:
    return json.loads((run_dir / "metrics.json").read_text())


def compose_app(overrides: list[str], output_dir: Path) -> DictConfig:
    """The app's config as ``python -m mscvp_lit <overrides>`` composes it, its run dir ``output_dir``
    (Hydra's runtime config set, so that resolvers reading it work outside the app)."""
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("main", overrides=overrides, return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(output_dir)
        cfg.hydra.job.num = 0
    HydraConfig.instance().set_config(cfg)
    return cfg


# the README's hold-out split of hololens_mini: the last 15 frames held out, 4 frames apart
HOLOLENS_SPLIT_ARGS = ("--scan", "hololens000", "--val-first", "60", "--gap", "4")


def make_hololens_split(hololens_mini: Path, out: Path) -> Path:
    """Write the README's hold-out split of ``hololens_mini`` (56 training, 15 validation frames) to ``out``."""
    from mscvp_lit.data.holdout import main as holdout_main

    holdout_main([str(hololens_mini), str(out), *HOLOLENS_SPLIT_ARGS])
    return out
