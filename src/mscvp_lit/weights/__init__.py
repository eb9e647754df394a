"""The packaged weights: ``<name>.ckpt`` (weights only) beside its card ``<name>.json`` (how it was
trained, what it was measured on).

- ``pretrain_matching``: the default network trained with ``experiment=pretrain_matching`` on the
  scattered built-in scenes, where only parallax tells the depth. ``data=blendedmvs`` and
  ``data=mvsnet_folder`` trainings start from it (``init_from: packaged:pretrain_matching`` in their
  schedule; ``init_from=null`` trains from scratch).
- ``real_frames``: that pretraining fine-tuned on hand-held HoloLens frames; what
  ``python -m mscvp_lit.reconstruct`` uses without ``--ckpt``.

``init_from=packaged:NAME`` names one of them on the command line.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mscvp_lit.errors import ConfigError

WEIGHTS_DIR = Path(__file__).resolve().parent
PACKAGED_PREFIX = "packaged:"


def packaged_names() -> list[str]:
    """The names of the packaged checkpoints (those with a card)."""
    return sorted(p.stem for p in WEIGHTS_DIR.glob("*.ckpt") if p.with_suffix(".json").is_file())


def is_packaged(value: str | None) -> bool:
    """Whether ``value`` names packaged weights (``packaged:NAME``)."""
    return value is not None and str(value).startswith(PACKAGED_PREFIX)


def packaged_path(name: str) -> Path:
    """The checkpoint of the packaged weights ``name``; :class:`ConfigError` listing the names if none."""
    path = WEIGHTS_DIR / f"{name}.ckpt"
    if name not in packaged_names():
        raise ConfigError(
            f"init_from={PACKAGED_PREFIX}{name}: no packaged weights of that name; the packaged ones: "
            + ", ".join(f"{PACKAGED_PREFIX}{n}" for n in packaged_names())
        )
    return path


def resolve_weights(value: str) -> Path:
    """``packaged:NAME`` as its file, any other value as the path it names."""
    if is_packaged(value):
        return packaged_path(str(value).removeprefix(PACKAGED_PREFIX))
    return Path(value)


def card(name: str) -> dict[str, Any]:
    """The card (``<name>.json``) of the packaged weights ``name``."""
    card_path: dict[str, Any] = json.loads(packaged_path(name).with_suffix(".json").read_text())
    return card_path
