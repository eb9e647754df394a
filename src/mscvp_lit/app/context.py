"""What the app asks of Hydra's runtime and the launch: the chosen options, the command-line overrides, the
run mode and the process rank. Each answer has a fallback for a config used outside a Hydra app."""

from __future__ import annotations

from typing import cast

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf


def choice(group: str) -> str | None:
    """The option chosen for a config group (``model/net``), when running under Hydra."""
    try:
        value = HydraConfig.get().runtime.choices.get(group)
    except ValueError:
        return None
    return None if value is None else str(value)


def hydra_config() -> DictConfig | None:
    try:
        return cast(DictConfig, HydraConfig.get())
    except ValueError:
        return None


def task_overrides() -> list[str]:
    try:
        return list(HydraConfig.get().overrides.task)
    except ValueError:
        return []


def is_multirun() -> bool:
    try:
        mode = HydraConfig.get().mode
    except ValueError:
        return False
    return mode is not None and mode.name == "MULTIRUN"


def user_set(key: str) -> bool:
    """Whether ``key`` was given on the command line (not a default of the data or an experiment); a
    config used outside a Hydra app (the Python API) is taken as given in full."""
    if hydra_config() is None:
        return True
    return any(o.lstrip("+~").split("=", 1)[0] == key for o in task_overrides())


def skip_done(cfg: DictConfig) -> bool:
    return bool(OmegaConf.select(cfg, "sweep.skip_done", default=False))


def is_rank_zero() -> bool:
    from lightning.pytorch.utilities import rank_zero_only

    return getattr(rank_zero_only, "rank", 0) == 0
