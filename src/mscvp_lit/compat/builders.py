"""Faithful PyramidMVSNet instances that compute exactly what the official networks compute.

They are composed from the same configs the app uses, ``conf/model/net/{cvp,mscvp}_official.yaml``, so
the official networks are written down once.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import hydra
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig

from mscvp_lit.compat.keys import check_variant
from mscvp_lit.config.compose import config_dir
from mscvp_lit.models.network import PyramidMVSNet

# Memory format per official mode. Training replays keep the official NCHW / NCDHW layouts: the same
# convolution kernels round the same way, which the train-mode fixtures (batch-statistics BatchNorm on
# tiny volumes, a discrete confidence) need. Inference uses the fast default ("auto": channels-last on
# the CPU); the test-mode fixtures hold with it. The inference chunk limits keep their defaults too.
OFFICIAL_MEMORY_FORMAT = {"train": "contiguous", "test": "auto"}
# variant -> (net config, plan index of its DHS3 entry)
# variant -> (model/net config, the plan stage with DHS3)
OFFICIAL_NETS = {"cvp_mvsnet": ("cvp_official", "stage2"), "mscvp_mvsnet": ("mscvp_official", "stage3")}


@contextlib.contextmanager
def _hydra_on_conf() -> Iterator[None]:
    """Compose from the app's conf/ (reusing Hydra when the app already initialised it)."""
    if GlobalHydra.instance().is_initialized():
        yield
        return
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        yield


def official_net_config(variant: str, num_levels: int, mode: str) -> DictConfig:
    """The ``model.net`` config of ``variant`` with the official settings of ``mode``.

    ``mode`` is the official ``args.mode``: "train" uses the config's fixed DHS3 training interval (the
    released 6.8085 mm) whatever the BatchNorm mode; "test" computes the geometric interval (1 pixel in
    the first source view) whatever the BatchNorm mode.
    """
    check_variant(variant)
    if mode not in ("train", "test"):
        raise ValueError(f"official mode must be 'train' or 'test', got {mode!r}")
    name, dhs3 = OFFICIAL_NETS[variant]
    overrides = [
        f"model.net.num_levels={num_levels}",
        f"model.net.execution.memory_format={OFFICIAL_MEMORY_FORMAT[mode]}",
    ]
    with _hydra_on_conf():
        net = compose(f"model/net/{name}", overrides=overrides).model.net
    strategy = net.plan.levels[dhs3].strategy
    interval = strategy.train_interval if mode == "train" else None
    strategy.train_interval = strategy.test_interval = interval
    return net


def faithful_network(variant: str, num_levels: int, mode: str) -> PyramidMVSNet:
    """PyramidMVSNet with the official settings of ``variant`` (see :func:`official_net_config`)."""
    cfg = official_net_config(variant, num_levels, mode)
    for stage in range(num_levels + 1, len(cfg.plan.levels) + 1):  # fewer levels (e.g. 2-level fixtures)
        del cfg.plan.levels[f"stage{stage}"]
    return hydra.utils.instantiate(cfg)
