"""Building the benchmarked networks from the project's real Hydra configs."""

from __future__ import annotations

from collections.abc import Sequence

import hydra
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig
from torch import nn

from mscvp_lit.config.compose import config_dir


def compose_main(overrides: Sequence[str] = ()) -> DictConfig:
    """The app's composed ``main`` config with ``overrides``, exactly as ``python -m mscvp_lit`` builds it.

    The data group stays in (main.yaml's defaults select the schedule from it); the model benchmarks
    never build it and feed their own inputs.
    """
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="main", overrides=list(overrides))


def available_net_configs() -> list[str]:
    """Option names of the ``model/net`` config group (``mscvp``, ``cvp``, ...)."""
    return sorted(p.stem for p in (config_dir() / "model" / "net").glob("*.yaml"))


# A forward record times one batch again and again: the feature cache would hand each run after the first
# the features of the one before (a scan's test loop gets its hits from different samples instead).
WITHOUT_FEATURE_CACHE = ("model.net.execution.feature_cache_bytes=null",)


def build_net(net_config: str, overrides: Sequence[str] = ()) -> tuple[nn.Module, str]:
    """``cfg.model.net`` for ``model/net=<net_config>`` plus ``overrides`` (random init; no feature cache,
    ``WITHOUT_FEATURE_CACHE``), and how the test step normalises its BatchNorm layers
    (``cfg.model.test_batchnorm``)."""
    if net_config not in available_net_configs():
        raise ValueError(
            f"no network config conf/model/net/{net_config}.yaml; available: {available_net_configs()}"
        )
    cfg = compose_main([f"model/net={net_config}", *WITHOUT_FEATURE_CACHE, *overrides])
    return hydra.utils.instantiate(cfg.model.net), str(cfg.model.test_batchnorm)


def find_feature_extractor(net: nn.Module) -> nn.Module | None:
    """The network's shared 2-D feature extractor (a submodule whose class name contains "Feature")."""
    for module in net.modules():
        if module is not net and "feature" in type(module).__name__.lower():
            return module
    return None
