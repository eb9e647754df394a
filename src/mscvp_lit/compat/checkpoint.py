"""Legacy official checkpoints: reading them and converting them to Lightning checkpoints."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from mscvp_lit.checkpoints import FAITHFUL_NET_CONFIG
from mscvp_lit.compat.builders import faithful_network
from mscvp_lit.compat.keys import check_variant
from mscvp_lit.compat.model import official_to_project_state_dict
from mscvp_lit.formats import atomic_open

# the LightningModule ``MVSModule`` holds the network as ``self.net``
LIGHTNING_NET_PREFIX = "net."


def load_official_checkpoint(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a legacy official checkpoint ``{'epoch', 'model', 'optimizer'}`` (or a bare state dict, or one
    under ``state_dict`` beside notes of its provenance).

    These files are plain pickles written by ``torch.save`` in the official training scripts, so this
    explicit legacy path uses ``torch.load(weights_only=False)``, which can execute code from the file:
    only load checkpoints you trust.

    Returns:
        ``{"epoch": int | None, "model": state dict, "optimizer": dict | None}``.
    Raises:
        FileNotFoundError, ValueError: naming the file when it is missing or not a checkpoint.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"official checkpoint {path} does not exist")
    try:
        data = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:  # corrupt or not a torch file
        raise ValueError(f"{path} is not a readable torch checkpoint: {err}") from err
    if isinstance(data, dict) and "model" in data and isinstance(data["model"], dict):
        return {"epoch": data.get("epoch"), "model": data["model"], "optimizer": data.get("optimizer")}
    if isinstance(data, dict) and data and all(isinstance(v, torch.Tensor) for v in data.values()):
        return {"epoch": None, "model": data, "optimizer": None}
    # a state dict saved with its provenance, {"state_dict": ..., <notes>} (e.g. the official fixtures)
    nested = data.get("state_dict") if isinstance(data, dict) else None
    if isinstance(nested, dict) and nested and all(isinstance(v, torch.Tensor) for v in nested.values()):
        return {"epoch": data.get("epoch"), "model": nested, "optimizer": None}
    raise ValueError(
        f"{path} holds neither an official checkpoint {{'epoch', 'model', 'optimizer'}} nor a state dict"
    )


def convert_official_checkpoint(
    source: str | os.PathLike[str], target: str | os.PathLike[str], variant: str, num_levels: int = 3
) -> Path:
    """Write a Lightning-style checkpoint (``state_dict`` keys ``net.*``) for ``trainer.test(ckpt_path=...)``.

    The keys follow the faithful network of ``model/net=cvp_official`` / ``mscvp_official``. The output is
    written to a temporary file in the target directory and renamed, so no partial file is left behind.
    """
    check_variant(variant)
    checkpoint = load_official_checkpoint(source)
    expected = list(faithful_network(variant, num_levels, "test").state_dict())
    renamed = official_to_project_state_dict(variant, checkpoint["model"], expected)
    import lightning

    epoch = checkpoint["epoch"]
    payload = {
        "state_dict": {LIGHTNING_NET_PREFIX + k: v for k, v in renamed.items()},
        "epoch": int(epoch) if epoch is not None else 0,
        "global_step": 0,
        "pytorch-lightning_version": lightning.__version__,
        "hyper_parameters": {"official_variant": variant, "net_config": FAITHFUL_NET_CONFIG[variant]},
    }
    target = Path(target)
    with atomic_open(target, "wb", durable=True) as handle:
        torch.save(payload, handle)
    return target
