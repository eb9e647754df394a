"""Locating, validating and instantiating the composed Hydra configuration."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig, OmegaConf


class ConfigError(ValueError):
    """A composed configuration that cannot run; the message is meant for the user."""


def config_dir() -> Path:
    """The ``conf/`` directory: packaged inside the wheel, or the checkout's top-level one."""
    packaged = Path(__file__).resolve().parent / "conf"
    if packaged.is_dir():
        return packaged
    checkout = Path(__file__).resolve().parents[2] / "conf"
    if checkout.is_dir():
        return checkout
    raise ConfigError(f"no configuration directory found (looked for {packaged} and {checkout})")


def _get(cfg: DictConfig, key: str) -> Any:
    return OmegaConf.select(cfg, key, default=None, throw_on_missing=False)


def validate_config(cfg: DictConfig) -> None:
    """Check the composed config once at start-up; raise :class:`ConfigError` listing every problem."""
    from mscvp_lit.config_types import type_problems
    from mscvp_lit.losses.levels import resolve_level_weights

    problems: list[str] = []
    for group in ("data", "model", "trainer"):
        node = _get(cfg, group)
        if node is None or "_target_" not in node:
            problems.append(f"config group '{group}' is missing or has no _target_")
    data = _get(cfg, "data")
    # built-in synthetic scenes are generated on first use, so their root need not exist yet
    generated = "synthetic" in str(_get(cfg, "data._target_")).lower()
    if data is not None:
        problems.extend(_data_root_problems(cfg, generated))
    if data is not None and not generated:
        # DTU may take its training and evaluation sets from separate roots
        split_roots = {k: _get(cfg, f"data.{k}") for k in ("train_root", "test_root")}
        roots = {k: v for k, v in split_roots.items() if v is not None} or {"root": _get(cfg, "data.root")}
        for key, root in roots.items():
            if root is None:
                problems.append("data.root is not set: point it at the dataset, e.g. data.root=/path/to/dtu")
            elif not Path(str(root)).expanduser().exists():
                problems.append(f"data.{key}={root} does not exist")
        gt_root = _get(cfg, "data.dtu_gt_root")
        if gt_root is not None and not Path(str(gt_root)).expanduser().exists():
            problems.append(f"data.dtu_gt_root={gt_root} does not exist")
    lr = _get(cfg, "model.optimizer.lr")
    if lr is not None and not (isinstance(lr, (int, float)) and lr > 0):
        problems.append(f"model.optimizer.lr={lr} must be a positive number")
    for key in ("model.net.num_levels", "model.test_num_levels"):
        value = _get(cfg, key)
        if value is not None and (not isinstance(value, int) or value < 1):
            problems.append(f"{key}={value} must be a positive integer")
    weights, levels = _get(cfg, "model.loss.level_weights"), _get(cfg, "model.net.num_levels")
    if weights is not None and isinstance(levels, int) and levels >= 1:
        try:  # the losses' own rule
            resolve_level_weights(list(weights), levels)
        except (TypeError, ValueError) as err:
            problems.append(str(err))
    batch_size = _get(cfg, "data.batch_size")
    if batch_size is not None and (not isinstance(batch_size, int) or batch_size < 1):
        problems.append(f"data.batch_size={batch_size} must be a positive integer")
    if not cfg.get("train") and not cfg.get("test"):
        problems.append("train=false and test=false: nothing to do")
    ckpt = cfg.get("ckpt_path")
    if ckpt is not None and not Path(str(ckpt)).expanduser().is_file():
        problems.append(f"ckpt_path={ckpt} is not a file")
    accelerator = str(_get(cfg, "trainer.accelerator") or "").lower()
    if accelerator in ("gpu", "cuda"):
        import torch

        if not torch.cuda.is_available():
            problems.append(
                f"trainer.accelerator={accelerator} (trainer=gpu) but no CUDA GPU is visible on this "
                "machine: drop trainer=gpu (the default trainer picks what is there) or set "
                "trainer.accelerator=cpu"
            )
    problems.extend(type_problems(cfg, ("data", "model", "trainer", "callbacks", "logger")))
    if problems:
        raise ConfigError("invalid configuration: " + "; ".join(problems) + ".")


def _data_root_problems(cfg: DictConfig, generated: bool) -> list[str]:
    """A data root in another layout than ``data=`` names (or the user's data given without ``data=``)."""
    from mscvp_lit.data.detect import OPTION_OF_TARGET, root_problem, synthetic_root_problem

    root = _get(cfg, "data.root")
    if generated:
        cache = _get(cfg, "paths.cache_dir")
        if root is None:
            return []
        problem = synthetic_root_problem(Path(str(root)), None if cache is None else Path(str(cache)))
        return [problem] if problem else []
    option = OPTION_OF_TARGET.get(str(_get(cfg, "data._target_")).rpartition(".")[2])
    if option is None:
        return []
    split_roots = {k: _get(cfg, f"data.{k}") for k in ("train_root", "test_root")}
    roots = {k: v for k, v in split_roots.items() if v is not None} or {"root": root}
    found = (
        root_problem(option, f"data.{key}", Path(str(value)).expanduser())
        for key, value in roots.items()
        if value is not None
    )
    return [problem for problem in found if problem]


def instantiate_node(cfg: DictConfig, key: str, **kwargs: Any) -> Any:
    """``hydra.utils.instantiate`` of ``cfg.<key>`` with the underlying error as a readable ConfigError."""
    node = _get(cfg, key)
    try:
        return hydra.utils.instantiate(node, **kwargs)
    except Exception as err:  # instantiate wraps everything; report the failing node and the root cause
        root: BaseException = err
        while root.__cause__ is not None:
            root = root.__cause__
        lines = [line.strip() for line in str(err).splitlines() if line.strip()]
        full_key = next(
            (line.split(":", 1)[1].strip() for line in lines if line.startswith("full_key:")), key
        )
        outer = (
            lines[0].replace(", set env var HYDRA_FULL_ERROR=1 to see chained exception", "") if lines else ""
        )
        cause = str(root).strip().splitlines()[0] if str(root).strip() else type(root).__name__
        detail = outer if root is err else f"{outer} ({type(root).__name__}: {cause})"
        target = _get(cfg, f"{full_key}._target_") or _get(cfg, f"{key}._target_")
        raise ConfigError(f"cannot build '{full_key}' (_target_: {target}): {detail}") from err


def instantiate_collection(cfg: DictConfig, key: str) -> list[Any]:
    """Instantiate every entry of a dict-of-configs group (callbacks, logger); ``None`` entries are skipped."""
    node = _get(cfg, key)
    if not node:
        return []
    objects = []
    for name, sub in node.items():
        if isinstance(sub, DictConfig) and "_target_" in sub:
            objects.append(instantiate_node(cfg, f"{key}.{name}"))
    return objects
