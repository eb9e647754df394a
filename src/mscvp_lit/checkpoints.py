"""Checkpoints: checking one before it is used, weights-only initialisation, atomic saving.

- :func:`read_checkpoint` / :func:`check_checkpoint`: a file that cannot serve as ``ckpt_path`` or
  ``init_from`` (garbage, empty, an unconverted official checkpoint, converted for another network,
  parameters that do not fit the configured network, weights only where training should resume) raises
  :class:`CheckpointError`, one paragraph naming the file and the fix.
- :func:`load_initial_weights`: ``init_from=PATH``, the model's weights only (fine-tuning).
- :class:`AtomicCheckpointIO`: Lightning saves checkpoints through it (``trainer.plugins``): a failed
  write (full disk, crash) leaves the previous checkpoint and no temporary file.
- :class:`FitExceptionCheckpoint`: saves the progress when fitting stops on an exception.
"""

from __future__ import annotations

import codecs
import os
import pickle
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from lightning.pytorch.callbacks import Callback
from lightning.pytorch.plugins.io import TorchCheckpointIO
from lightning.pytorch.trainer.states import TrainerFn
from torch import nn

from mscvp_lit.errors import CheckpointError
from mscvp_lit.formats import atomic_open

# the app config that evaluates a converted official checkpoint of each variant (python -m mscvp_lit.compat)
FAITHFUL_NET_CONFIG = {"cvp_mvsnet": "cvp_official", "mscvp_mvsnet": "mscvp_official"}


def _official_variant(state: Mapping[str, Any]) -> str | None:
    """``cvp_mvsnet`` / ``mscvp_mvsnet`` when ``state`` has the official code's parameter names."""
    keys = [str(k).removeprefix("module.") for k in state]
    if not any(k.startswith("featurePyramid.") for k in keys):
        return None
    return "mscvp_mvsnet" if any(k.startswith("cost_reg_longrange.") for k in keys) else "cvp_mvsnet"


def _convert_hint(path: Path, variant: str) -> str:
    target = path.with_name(f"{path.stem}_lightning.ckpt")
    return (
        f"convert it first: python -m mscvp_lit.compat convert {path} {target} --variant {variant}, "
        f"then use ckpt_path={target} (or init_from=) with model/net={FAITHFUL_NET_CONFIG[variant]}"
    )


CHECKPOINTS_SHOWN = 8
"""How many checkpoint files a message about a folder lists."""


def checkpoints_in(folder: Path) -> list[Path]:
    """The ``*.ckpt`` files in ``folder`` and in its ``checkpoints/`` sub-folder (a run folder's), sorted."""
    found = [*folder.glob("*.ckpt"), *(folder / "checkpoints").glob("*.ckpt")]
    return sorted(path for path in found if path.is_file())


def checkpoint_folder_problem(key: str, folder: str | os.PathLike[str]) -> str:
    """What to say when the config key ``key`` (``ckpt_path``, ``init_from``) names a folder instead of
    a checkpoint file: the checkpoints found in it (:func:`checkpoints_in`) and one to use
    (``last.ckpt``, else the newest)."""
    path = Path(folder).expanduser()
    found = checkpoints_in(path)
    if not found:
        return (
            f"{key}={folder} is a folder, not a checkpoint file, and holds no *.ckpt file (looked in it "
            f"and in its checkpoints/ sub-folder): give a checkpoint file, e.g. {key}=<run>/checkpoints/last.ckpt"
        )
    last = [p for p in found if p.name == "last.ckpt"]
    suggested = last[0] if last else max(found, key=lambda p: p.stat().st_mtime)
    shown = ", ".join(str(p) for p in found[:CHECKPOINTS_SHOWN])
    if len(found) > CHECKPOINTS_SHOWN:
        shown += f" and {len(found) - CHECKPOINTS_SHOWN} more"
    return (
        f"{key}={folder} is a folder, not a checkpoint file: it holds {shown} (pick one, e.g. "
        f"{key}={suggested})"
    )


def read_checkpoint(path: str | os.PathLike[str], key: str = "checkpoint") -> dict[str, Any]:
    """Load a Lightning checkpoint of this project safely (``weights_only``) on the CPU.

    Args:
        key: the config key that names ``path`` (``ckpt_path``, ``init_from``), for the folder message.
    Raises:
        CheckpointError: missing, a folder, empty, corrupt, not a Lightning checkpoint, or an official one.
    """
    path = Path(path)
    if path.is_dir():
        raise CheckpointError(checkpoint_folder_problem(key, path))
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist (or is not a file)")
    if path.stat().st_size == 0:
        raise CheckpointError(
            f"checkpoint {path} is empty (0 bytes): its save was interrupted; use an earlier checkpoint "
            "of the run (checkpoints/last.ckpt or the best one)"
        )
    _check_not_text(path)
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as err:
        if "Unsupported global" in str(err):  # a real pickle with objects beyond tensors
            raise CheckpointError(
                f"checkpoint {path} holds Python objects that a safe load refuses (not a checkpoint of "
                "this project; an official checkpoint is converted with `python -m mscvp_lit.compat "
                "convert`, which loads it unsafely: convert only files you trust)"
            ) from err
        raise _corrupt(path, err) from err
    except (
        Exception
    ) as err:  # random bytes fail anywhere in the unpickler (EOFError, KeyError, AssertionError, ...)
        raise _corrupt(path, err) from err
    if not isinstance(data, dict):
        raise CheckpointError(f"checkpoint {path} holds a {type(data).__name__}, not a checkpoint dict")
    model_state = data.get("model")
    official: Mapping[str, Any] = model_state if isinstance(model_state, Mapping) else data
    variant = _official_variant(official) if "state_dict" not in data else None
    if variant is not None:
        raise CheckpointError(
            f"{path} is an official {variant} checkpoint (the official code's parameter names); "
            + _convert_hint(path, variant)
        )
    if not isinstance(data.get("state_dict"), Mapping):
        raise CheckpointError(
            f"checkpoint {path} has no state_dict: not a Lightning checkpoint (keys: {sorted(data)[:8]})"
        )
    return data


# torch.save writes a zip archive; files of torch < 1.6 are a pickle (protocol byte 0x80)
_TORCH_FILE_STARTS = (b"PK\x03\x04", b"\x80")


def _check_not_text(path: Path) -> None:
    """Refuse a text file (a config, a log, a pair list) before torch tries to unpickle it."""
    with path.open("rb") as handle:
        head = handle.read(256)
    if head.startswith(_TORCH_FILE_STARTS):
        return
    try:
        text = codecs.getincrementaldecoder("utf-8")().decode(head)  # a cut last character is fine
    except UnicodeDecodeError:
        return  # binary: torch reports whether it is corrupt
    if not all(c.isprintable() or c in "\t\r\n" for c in text):
        return
    first = text.strip().splitlines()[0][:40] if text.strip() else ""
    raise CheckpointError(
        f"{path} is a text file (starting {first!r}), not a PyTorch checkpoint: give a .ckpt written by "
        "this app (<run>/checkpoints/last.ckpt or the best one), or convert an official checkpoint with "
        "`python -m mscvp_lit.compat convert`"
    )


def _corrupt(path: Path, err: BaseException) -> CheckpointError:
    reason = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    return CheckpointError(
        f"checkpoint {path} is corrupt or truncated ({reason}); use an earlier checkpoint of the run "
        "(checkpoints/last.ckpt or the best one) or write it again"
    )


def check_checkpoint(
    path: str | os.PathLike[str],
    model: nn.Module,
    *,
    key: str,
    net_choice: str | None = None,
    resume: bool = False,
    strict: bool = True,
) -> dict[str, Any]:
    """Read ``path`` and check that it fits ``model`` as the config key ``key`` uses it.

    Args:
        key: ``ckpt_path`` or ``init_from`` (named in the messages).
        net_choice: the configured ``model/net`` choice; a converted checkpoint records the one it needs.
        resume: training resumes from it (needs the optimiser and loop state).
        strict: every parameter must match (shape mismatches are always refused).
    Returns:
        The checkpoint dict.
    """
    path = Path(path)
    data = read_checkpoint(path, key)
    recorded = (data.get("hyper_parameters") or {}).get("net_config")
    if recorded and net_choice and recorded != net_choice:
        raise CheckpointError(
            f"{key}={path} was converted for model/net={recorded}, but this run builds "
            f"model/net={net_choice}: add model/net={recorded} to the command line"
        )
    if resume and "optimizer_states" not in data:
        raise CheckpointError(
            f"ckpt_path={path} holds weights only (no optimiser or loop state, e.g. a converted official "
            f"checkpoint), so training cannot resume from it: fine-tune from it with init_from={path}, "
            "or evaluate it with train=false"
        )
    problems = state_dict_mismatch(data["state_dict"], model.state_dict(), strict=strict)
    if problems:
        relax = (
            "" if not strict or key != "init_from" else "; init_strict=false loads the parameters that match"
        )
        raise CheckpointError(
            f"{key}={path} does not fit the configured network: {problems}. Was it trained with other "
            "model/net overrides? The run that wrote it lists them in .hydra/overrides.yaml" + relax
        )
    return data


def state_dict_mismatch(
    saved: Mapping[str, Any], expected: Mapping[str, torch.Tensor], strict: bool = True
) -> str:
    """A short description of how ``saved`` differs from ``expected`` ("" when it loads)."""
    missing = [k for k in expected if k not in saved]
    unexpected = [k for k in saved if k not in expected]
    reshaped = [
        f"{k}: checkpoint {list(saved[k].shape)}, network {list(v.shape)}"
        for k, v in expected.items()
        if k in saved and isinstance(saved[k], torch.Tensor) and saved[k].shape != v.shape
    ]
    parts = []
    if strict and missing:
        parts.append(f"{len(missing)} parameter(s) missing from the checkpoint (first: {missing[0]})")
    if strict and unexpected:
        parts.append(f"{len(unexpected)} not in the network (first: {unexpected[0]})")
    if reshaped:
        parts.append(f"{len(reshaped)} of another shape (first: {reshaped[0]})")
    return "; ".join(parts)


def load_initial_weights(
    model: nn.Module, path: str | os.PathLike[str], *, strict: bool = True, net_choice: str | None = None
) -> list[str]:
    """``init_from``: copy the checkpoint's weights into ``model``; returns the parameters left as
    initialised (none when ``strict``)."""
    data = check_checkpoint(path, model, key="init_from", net_choice=net_choice, strict=strict)
    expected = model.state_dict()
    state = {k: v for k, v in data["state_dict"].items() if k in expected}
    model.load_state_dict(state, strict=strict)
    return [k for k in expected if k not in state]


class AtomicCheckpointIO(TorchCheckpointIO):
    """:class:`TorchCheckpointIO` whose local saves go to a temporary file that is flushed to disk and
    renamed into place; remote paths (``s3://`` ...) keep Lightning's own writer."""

    def save_checkpoint(
        self, checkpoint: dict[str, Any], path: str | Path, storage_options: Any | None = None
    ) -> None:
        if storage_options is not None or "://" in str(path):
            super().save_checkpoint(checkpoint, path, storage_options)
            return
        with atomic_open(path, "wb", durable=True) as handle:
            torch.save(checkpoint, handle)


class FitExceptionCheckpoint(Callback):
    """Saves ``<dirpath>/<filename>.ckpt`` when fitting stops on an exception (a data error, an
    interrupt), so that the progress so far can be resumed with ``ckpt_path``; removed after a fit that
    ends normally. Lightning's ``OnExceptionCheckpoint`` does the same but also makes every
    ``fit(ckpt_path=None)`` resume from the newest "last" checkpoint of the folder, which this app
    leaves to an explicit ``ckpt_path``."""

    def __init__(self, dirpath: str | os.PathLike[str], filename: str = "on_exception") -> None:
        if not filename:
            raise ValueError("FitExceptionCheckpoint: filename must not be empty")
        self.dirpath = Path(dirpath)
        self.filename = filename

    @property
    def ckpt_path(self) -> Path:
        return self.dirpath / f"{self.filename}.ckpt"

    def on_exception(self, trainer: Any, pl_module: Any, exception: BaseException) -> None:
        if trainer.state.fn == TrainerFn.FITTING:
            trainer.save_checkpoint(self.ckpt_path)

    def on_fit_end(self, trainer: Any, pl_module: Any) -> None:
        if trainer.is_global_zero:
            self.ckpt_path.unlink(missing_ok=True)
