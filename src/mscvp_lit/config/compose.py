"""Locating, validating and instantiating the composed Hydra configuration."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig, OmegaConf

from mscvp_lit.errors import ConfigError

__all__ = ["ConfigError", "config_dir", "instantiate_collection", "instantiate_node", "validate_config"]


def config_dir() -> Path:
    """The ``conf/`` directory: packaged inside the wheel, or the checkout's top-level one."""
    package = Path(__file__).resolve().parents[1]  # mscvp_lit/ (this file: mscvp_lit/config/compose.py)
    packaged = package / "conf"
    if packaged.is_dir():
        return packaged
    checkout = package.parents[1] / "conf"  # src/mscvp_lit -> the checkout
    if checkout.is_dir():
        return checkout
    raise ConfigError(f"no configuration directory found (looked for {packaged} and {checkout})")


def _get(cfg: DictConfig, key: str) -> Any:
    return OmegaConf.select(cfg, key, default=None, throw_on_missing=False)


def validate_config(cfg: DictConfig) -> None:
    """Check the composed config once at start-up; raise :class:`ConfigError` listing every problem."""
    from mscvp_lit.config.types import type_problems
    from mscvp_lit.losses.levels import resolve_level_weights

    problems: list[str] = []
    for group in ("data", "model", "trainer"):
        node = _get(cfg, group)
        if node is None or "_target_" not in node:
            problems.append(f"config group '{group}' is missing or has no _target_")
    if _get(cfg, "data") is not None:
        problems.extend(_data_problems(cfg))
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
    if not cfg.get("train") and not cfg.get("test"):
        problems.append("train=false and test=false: nothing to do")
    ckpt = cfg.get("ckpt_path")
    if ckpt is not None and Path(str(ckpt)).expanduser().is_dir():
        from mscvp_lit.checkpoints import checkpoint_folder_problem

        problems.append(checkpoint_folder_problem("ckpt_path", str(ckpt)))
    elif ckpt is not None and not Path(str(ckpt)).expanduser().is_file():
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


def _data_problems(cfg: DictConfig) -> list[str]:
    """What the ``data`` class finds wrong with its config node (``config_problems``: its roots, its
    loader settings), asked before it is built; nothing for a class without that hook."""
    try:
        data_class = hydra.utils.get_class(str(_get(cfg, "data._target_")))
    except Exception:  # an unknown _target_: building it names the problem
        return []
    check = getattr(data_class, "config_problems", None)
    if check is None:
        return []
    cache = _get(cfg, "paths.cache_dir")
    problems: list[str] = check(cfg.data, None if cache is None else Path(str(cache)))
    return problems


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
