"""Running a network on an :class:`~mscvp_lit.types.MVSBatch`, whole or one sample at a time."""

from __future__ import annotations

from typing import Any, cast

import torch
from torch import Tensor, nn

from mscvp_lit.types import LevelOutput, MVSBatch, NetworkOutput


def forward_batch(
    net: nn.Module, batch: MVSBatch, num_levels: int | None = None, batchnorm: str | None = None
) -> NetworkOutput:
    """``net(images, intrinsics, extrinsics, depth_min, depth_max, num_levels=..., batchnorm=...)`` from
    a batch (``batchnorm`` is passed only when given, for networks without that argument)."""
    options: dict[str, Any] = {"num_levels": num_levels}
    if batchnorm is not None:
        options["batchnorm"] = batchnorm
    return net(
        batch["images"],
        batch["intrinsics"],
        batch["extrinsics"],
        batch["depth_min"],
        batch["depth_max"],
        **options,
    )


def split_batch(batch: MVSBatch) -> list[MVSBatch]:
    """The B samples of ``batch`` as B batches of one (tensors keep their leading batch dimension)."""
    size = batch["images"].shape[0]
    samples: list[dict[str, Any]] = [{} for _ in range(size)]
    for key, value in batch.items():
        for index, sample in enumerate(samples):
            sample[key] = value[index : index + 1] if isinstance(value, Tensor | list) else value
    return cast(list[MVSBatch], samples)


def concatenate_outputs(outputs: list[NetworkOutput]) -> NetworkOutput:
    """One :class:`NetworkOutput` from per-sample outputs of the same network (tensors joined on dim 0)."""
    first = outputs[0]
    levels: list[LevelOutput] = []
    for index, level in enumerate(first["levels"]):
        joined: dict[str, Any] = {}
        for key, value in level.items():
            if isinstance(value, Tensor):
                joined[key] = torch.cat([out["levels"][index][key] for out in outputs])  # type: ignore[literal-required]
            else:
                joined[key] = value
        levels.append(cast(LevelOutput, joined))
    joined_output: NetworkOutput = {
        "depth": torch.cat([out["depth"] for out in outputs]),
        "confidence": torch.cat([out["confidence"] for out in outputs]),
        "levels": levels,
    }
    if all("unseen_fraction" in out for out in outputs):
        joined_output["unseen_fraction"] = torch.cat([out["unseen_fraction"] for out in outputs])
    return joined_output
