"""What a forward benchmark runs: the configured network in default or faithful mode."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from torch import Tensor, nn

from bench.compose import build_net, find_feature_extractor
from mscvp_lit.models.batch_forward import forward_batch
from mscvp_lit.types import MVSBatch

# mode -> model/net config option: "default" is the paper's final model the app trains by default,
# "cvp" the CVP-MVSNet re-implementation in default (corrected) mode
NET_CONFIGS = {"default": "mscvp", "cvp": "cvp"}
# the official-equivalent CVP-MVSNet (faithful mode), the network the official timings compare with
FAITHFUL_VARIANT = "cvp_mvsnet"


@dataclass
class ForwardTarget:
    """A network ready to run: ``depth(batch, num_levels) -> [B,H,W]`` and its feature extractor."""

    module: nn.Module
    depth: Callable[[MVSBatch, int], Tensor]
    feature: nn.Module | None
    description: str
    # how its BatchNorm normalises: "batch" (each level's volume; the UNet is not banded) or "running"
    batchnorm: str = "running"


def _pyramid_target(net: nn.Module, batchnorm: str, description: str) -> ForwardTarget:
    """Runs ``net`` as the test step does: BatchNorm as ``model.test_batchnorm`` says."""

    def depth(batch: MVSBatch, num_levels: int) -> Tensor:
        return forward_batch(net, batch, num_levels, batchnorm)["depth"]

    return ForwardTarget(net, depth, find_feature_extractor(net), description, batchnorm)


def _official_target(views: int, levels: int, overrides: Sequence[str]) -> ForwardTarget:
    """``compat.OfficialModel`` (the official ``network(args)`` interface) called with official arguments."""
    from mscvp_lit.compat import OfficialModel

    if overrides:
        raise ValueError(f"the faithful model is built by compat.OfficialModel, not from config: {overrides}")
    model = OfficialModel(FAITHFUL_VARIANT, nsrc=views - 1, nscale=levels, mode="test")

    def depth(batch: MVSBatch, num_levels: int) -> Tensor:
        if num_levels != levels:
            raise ValueError(f"this official model was built for {levels} levels, asked for {num_levels}")
        output = model(
            batch["images"][:, 0],
            batch["images"][:, 1:],
            batch["intrinsics"][:, 0],
            batch["intrinsics"][:, 1:],
            batch["extrinsics"][:, 0],
            batch["extrinsics"][:, 1:],
            batch["depth_min"],
            batch["depth_max"],
        )
        return output["depth_est_list"][0]

    description = (
        f"compat.OfficialModel({FAITHFUL_VARIANT!r}, nsrc={views - 1}, nscale={levels}, mode='test')"
    )
    return ForwardTarget(model, depth, find_feature_extractor(model), description)


def build_target(mode: str, views: int, levels: int, overrides: Sequence[str] = ()) -> ForwardTarget:
    """The network of ``mode`` ("default", "cvp" or "faithful") for ``views`` views and ``levels`` levels.

    ``overrides`` are Hydra overrides of the network config (config-built modes only).
    """
    if mode in NET_CONFIGS:
        name = NET_CONFIGS[mode]
        description = " ".join([f"model/net={name}", *overrides])
        return _pyramid_target(*build_net(name, overrides), description)
    if mode == "faithful":
        return _official_target(views, levels, overrides)
    raise ValueError(f"unknown forward mode {mode!r}; expected one of {[*NET_CONFIGS, 'faithful']}")
