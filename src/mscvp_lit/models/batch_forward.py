"""Running a network on an :class:`~mscvp_lit.types.MVSBatch`."""

from __future__ import annotations

from torch import nn

from mscvp_lit.types import MVSBatch, NetworkOutput


def forward_batch(net: nn.Module, batch: MVSBatch, num_levels: int | None = None) -> NetworkOutput:
    """``net(images, intrinsics, extrinsics, depth_min, depth_max, num_levels=...)`` from a batch."""
    return net(
        batch["images"],
        batch["intrinsics"],
        batch["extrinsics"],
        batch["depth_min"],
        batch["depth_max"],
        num_levels=num_levels,
    )
