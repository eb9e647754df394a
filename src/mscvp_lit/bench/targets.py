"""What a forward benchmark runs: the configured network in default or faithful mode."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from torch import Tensor, nn

from mscvp_lit.bench.network import available_net_configs, build_net, find_feature_extractor
from mscvp_lit.types import MVSBatch

# mode -> model/net config option: "default" is the paper's final model the app trains by default,
# "cvp" the CVP-MVSNet re-implementation in default (corrected) mode
NET_CONFIGS = {"default": "mscvp", "cvp": "cvp"}
# the official-equivalent CVP-MVSNet (faithful mode), the reference the official timings compare with
FAITHFUL_NET_CONFIG = "cvp_official"


@dataclass
class ForwardTarget:
    """A network ready to run: ``depth(batch, num_levels) -> [B,H,W]`` and its feature extractor."""

    module: nn.Module
    depth: Callable[[MVSBatch, int], Tensor]
    feature: nn.Module | None
    description: str


def _pyramid_target(net: nn.Module, description: str) -> ForwardTarget:
    def depth(batch: MVSBatch, num_levels: int) -> Tensor:
        output = net(
            batch["images"],
            batch["intrinsics"],
            batch["extrinsics"],
            batch["depth_min"],
            batch["depth_max"],
            num_levels=num_levels,
        )
        return output["depth"]

    return ForwardTarget(net, depth, find_feature_extractor(net), description)


def build_target(mode: str, views: int, levels: int) -> ForwardTarget:
    """The network of ``mode`` ("default", "cvp" or "faithful") for ``views`` views and ``levels`` levels."""
    if mode in NET_CONFIGS:
        name = NET_CONFIGS[mode]
        return _pyramid_target(build_net(name), f"model/net={name}")
    if mode == "faithful":
        if FAITHFUL_NET_CONFIG in available_net_configs():
            return _pyramid_target(build_net(FAITHFUL_NET_CONFIG), f"model/net={FAITHFUL_NET_CONFIG}")
        raise ValueError(
            f"faithful mode needs conf/model/net/{FAITHFUL_NET_CONFIG}.yaml; available: {available_net_configs()}"
        )
    raise ValueError(f"unknown forward mode {mode!r}; expected one of {[*NET_CONFIGS, 'faithful']}")
