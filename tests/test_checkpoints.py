"""Checkpoints: clear errors for files that cannot be used, weights-only initialisation, atomic saving
that honours the umask, and the exception checkpoint of a stopped fit."""

from __future__ import annotations

import os
import stat
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch
from lightning.pytorch.trainer.states import TrainerFn
from torch import nn

from mscvp_lit.checkpoints import (
    AtomicCheckpointIO,
    FitExceptionCheckpoint,
    check_checkpoint,
    load_initial_weights,
    read_checkpoint,
)
from mscvp_lit.errors import CheckpointError
from mscvp_lit.formats import atomic_open


class Module(nn.Module):
    """A stand-in for MVSModule: the network under ``net.``."""

    def __init__(self, width: int = 4) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(3, width), nn.Linear(width, 1))


def lightning_checkpoint(path: Path, module: nn.Module, **extra: object) -> Path:
    torch.save({"state_dict": module.state_dict(), "epoch": 0, "global_step": 0, **extra}, path)
    return path


def test_garbage_and_empty_files_are_named_corrupt(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.ckpt"
    garbage.write_bytes(os.urandom(512))
    with pytest.raises(CheckpointError, match=r"garbage\.ckpt is corrupt or truncated.*last\.ckpt"):
        read_checkpoint(garbage)
    empty = tmp_path / "empty.ckpt"
    empty.touch()
    with pytest.raises(CheckpointError, match=r"empty\.ckpt is empty \(0 bytes\)"):
        read_checkpoint(empty)
    truncated = tmp_path / "truncated.ckpt"
    truncated.write_bytes(lightning_checkpoint(tmp_path / "full.ckpt", Module()).read_bytes()[:300])
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        read_checkpoint(truncated)


@pytest.mark.parametrize(
    ("longrange", "variant", "net"),
    [(True, "mscvp_mvsnet", "mscvp_official"), (False, "cvp_mvsnet", "cvp_official")],
)
def test_unconverted_official_checkpoint_says_how_to_convert(
    tmp_path: Path, longrange: bool, variant: str, net: str
) -> None:
    state = {"featurePyramid.conv0aa.0.weight": torch.zeros(64, 3, 3, 3)}
    if longrange:
        state["cost_reg_longrange.conv0.0.weight"] = torch.zeros(1)
    path = tmp_path / "model_000027.ckpt"
    torch.save({"epoch": 27, "model": state, "optimizer": {}}, path)
    with pytest.raises(CheckpointError) as info:
        read_checkpoint(path)
    message = str(info.value)
    assert f"python -m mscvp_lit.compat convert {path}" in message and f"--variant {variant}" in message
    assert f"model/net={net}" in message


def test_converted_checkpoint_for_another_network_is_refused(tmp_path: Path) -> None:
    module = Module()
    path = lightning_checkpoint(
        tmp_path / "converted.ckpt",
        module,
        hyper_parameters={"official_variant": "mscvp_mvsnet", "net_config": "mscvp_official"},
    )
    with pytest.raises(CheckpointError, match="add model/net=mscvp_official"):
        check_checkpoint(path, module, key="ckpt_path", net_choice="mscvp")
    check_checkpoint(path, module, key="ckpt_path", net_choice="mscvp_official")
    with pytest.raises(CheckpointError, match=f"init_from={path}"):  # weights only: cannot resume
        check_checkpoint(path, module, key="ckpt_path", net_choice="mscvp_official", resume=True)


def test_parameters_that_do_not_fit_are_listed(tmp_path: Path) -> None:
    path = lightning_checkpoint(tmp_path / "wide.ckpt", Module(width=8))
    with pytest.raises(CheckpointError, match=r"does not fit.*3 of another shape \(first: net\.0\.weight"):
        check_checkpoint(path, Module(width=4), key="ckpt_path")


def test_init_from_loads_weights_only_strict_by_default(tmp_path: Path) -> None:
    source = Module()
    path = lightning_checkpoint(tmp_path / "trained.ckpt", source)
    target = Module()
    assert load_initial_weights(target, path) == []
    assert all(torch.equal(a, b) for a, b in zip(source.state_dict().values(), target.state_dict().values()))

    partial = {k: v for k, v in source.state_dict().items() if not k.startswith("net.1.")}
    torch.save({"state_dict": partial}, tmp_path / "partial.ckpt")
    with pytest.raises(CheckpointError, match=r"missing from the checkpoint.*init_strict=false"):
        load_initial_weights(Module(), tmp_path / "partial.ckpt")
    assert load_initial_weights(Module(), tmp_path / "partial.ckpt", strict=False) == [
        "net.1.weight",
        "net.1.bias",
    ]


def test_atomic_checkpoint_save_leaves_nothing_on_failure(tmp_path: Path, monkeypatch) -> None:
    io = AtomicCheckpointIO()
    target = tmp_path / "checkpoints" / "last.ckpt"
    io.save_checkpoint({"state_dict": Module().state_dict()}, target)
    before = target.read_bytes()

    def full_disk(obj: object, handle, *args: object, **kwargs: object) -> None:
        handle.write(b"partial bytes")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(torch, "save", full_disk)
    with pytest.raises(OSError, match="No space left"):
        io.save_checkpoint({"state_dict": {}}, target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in target.parent.iterdir()) == ["last.ckpt"]


def test_atomic_writes_honour_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        with atomic_open(tmp_path / "metrics.json") as handle:
            handle.write("{}")
        AtomicCheckpointIO().save_checkpoint({"x": 1}, tmp_path / "a.ckpt")
    finally:
        os.umask(old)
    for name in ("metrics.json", "a.ckpt"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o640, name


def test_exception_checkpoint_only_while_fitting(tmp_path: Path) -> None:
    saved: list[Path] = []
    callback = FitExceptionCheckpoint(tmp_path, "on_exception")

    def trainer(fn: TrainerFn) -> SimpleNamespace:
        return SimpleNamespace(
            state=SimpleNamespace(fn=fn), save_checkpoint=saved.append, is_global_zero=True
        )

    callback.on_exception(trainer(TrainerFn.TESTING), None, RuntimeError())
    assert saved == []
    callback.on_exception(trainer(TrainerFn.FITTING), None, RuntimeError())
    assert saved == [tmp_path / "on_exception.ckpt"]


def test_app_loads_init_from_and_refuses_it_with_ckpt_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    # called as the Python API, outside a Hydra app (an earlier in-process test may leave one set)
    monkeypatch.setattr(HydraConfig.instance(), "cfg", None)

    from mscvp_lit.app.start import load_checkpoints
    from mscvp_lit.errors import ConfigError

    source, target = Module(), Module()
    path = lightning_checkpoint(tmp_path / "trained.ckpt", source)
    cfg = OmegaConf.create({"init_from": str(path), "init_strict": True, "ckpt_path": None, "train": True})
    load_checkpoints(cfg, target)
    assert torch.equal(target.net[0].weight, source.net[0].weight)
    cfg.ckpt_path = str(path)
    with pytest.raises(ConfigError, match=r"init_from=.* and ckpt_path=.* are both set"):
        load_checkpoints(cfg, Module())
    weights_only = tmp_path / "weights.ckpt"
    torch.save({"state_dict": source.state_dict()}, weights_only)
    cfg.init_from, cfg.ckpt_path = None, str(weights_only)
    with pytest.raises(CheckpointError, match="cannot resume"):
        load_checkpoints(cfg, Module())
    cfg.train = False
    load_checkpoints(cfg, Module())  # evaluating needs the weights only
