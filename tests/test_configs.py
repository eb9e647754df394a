"""Every option of the app's own groups (trainer, logger, callbacks, data, model/net, model/loss) composes
and instantiates, and the config validator rejects what cannot run."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import hydra
import pytest
from hydra.core.global_hydra import GlobalHydra

from helpers import compose_app
from mscvp_lit.config.compose import config_dir, instantiate_collection, validate_config
from mscvp_lit.data import DTUDataModule, MVSDataModule
from mscvp_lit.errors import ConfigError

CONF = config_dir()


def _options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


def test_packaged_conf_has_every_group() -> None:
    for group in ("data", "model", "trainer", "logger", "callbacks", "experiment", "table", "paths", "debug"):
        assert (CONF / group).is_dir(), group
    assert (CONF / "hydra" / "launcher").is_dir()


@pytest.mark.parametrize("logger", _options("logger"))
def test_logger_options_instantiate_under_output_dir(tmp_path: Path, logger: str) -> None:
    cfg = compose_app([f"logger={logger}"], tmp_path)
    loggers = instantiate_collection(cfg, "logger")
    if logger == "none":
        assert loggers == []
        return
    assert len(loggers) == 1
    assert str(tmp_path) in str(loggers[0].save_dir)


@pytest.mark.parametrize("trainer", _options("trainer"))
def test_trainer_options_instantiate(tmp_path: Path, trainer: str) -> None:
    cfg = compose_app([f"trainer={trainer}", "trainer.accelerator=cpu"], tmp_path)
    built = hydra.utils.instantiate(cfg.trainer, logger=False, enable_checkpointing=False)
    assert built.max_epochs == cfg.trainer.max_epochs


def test_default_callbacks_instantiate(tmp_path: Path) -> None:
    cfg = compose_app([], tmp_path)
    names = {type(c).__name__ for c in instantiate_collection(cfg, "callbacks")}
    assert {"ModelCheckpoint", "DepthMapExport"} <= names
    assert names & {"RichProgressBar", "PlainProgress"}  # Rich on a terminal, plain lines otherwise


@pytest.mark.parametrize("net", [p for p in _options("model/net")])
@pytest.mark.parametrize("loss", _options("model/loss"))
def test_model_options_instantiate(tmp_path: Path, net: str, loss: str) -> None:
    cfg = compose_app([f"model/net={net}", f"model/loss={loss}"], tmp_path)
    module = hydra.utils.instantiate(cfg.model)
    assert sum(p.numel() for p in module.net.parameters()) > 0
    # default_<data> names the loss a data option trains with (paper or scale_free)
    expected = {"default_dtu": "pap", "default_synthetic": "pap"}.get(loss, loss)
    expected = {"default_blendedmvs": "sca", "default_mvsnet_folder": "sca"}.get(expected, expected)
    assert type(module.loss_fn).__name__.lower().startswith(expected[:3])


@pytest.mark.parametrize(
    ("data", "loss"),
    [
        ("dtu", "PaperLoss"),
        ("synthetic", "PaperLoss"),
        ("blendedmvs", "ScaleFreeLoss"),
        ("mvsnet_folder", "ScaleFreeLoss"),
    ],
)
def test_each_data_option_has_a_default_loss(tmp_path: Path, data: str, loss: str) -> None:
    cfg = compose_app([f"data={data}", f"data.root={tmp_path}"], tmp_path)
    assert cfg.model.loss._target_ == f"mscvp_lit.losses.{loss}"
    # the command line still picks any loss
    picked = compose_app([f"data={data}", f"data.root={tmp_path}", "model/loss=cvp"], tmp_path)
    assert picked.model.loss._target_ == "mscvp_lit.losses.CVPLoss"


def _dhs3_spacings(module: Any) -> list[float]:
    """The pixel interval of every DHS3 level of an instantiated module's plan."""
    from mscvp_lit.models.components.hypotheses import EpipolarHypotheses

    strategies = [level.strategy for level in module.net.plan.levels]
    return [s.pixel_interval for s in strategies if isinstance(s, EpipolarHypotheses)]


@pytest.mark.parametrize(
    ("overrides", "spacing"),
    [
        (["data=dtu"], 1.0),
        (["data=synthetic"], 1.0),
        (["data=blendedmvs"], 0.5),
        (["data=mvsnet_folder"], 0.5),
        (["data=mvsnet_folder", "model/net=cvp"], 0.5),
        # the paper's BlendedMVS row and the faithful networks keep the released one pixel
        (["experiment=main_blendedmvs"], 1.0),
        (["data=blendedmvs", "model/net=mscvp_official"], 1.0),
        (["data=mvsnet_folder", "model/net=cvp_official"], 1.0),
        # the command line still sets it
        (["data=blendedmvs", "epipolar_pixel_interval=1.0"], 1.0),
        (["data=dtu", "epipolar_pixel_interval=0.25"], 0.25),
    ],
)
def test_each_data_option_sets_the_dhs3_spacing(tmp_path: Path, overrides: list[str], spacing: float) -> None:
    cfg = compose_app([*overrides, f"data.root={tmp_path}"], tmp_path)
    spacings = _dhs3_spacings(hydra.utils.instantiate(cfg.model))
    assert spacings and set(spacings) == {spacing}, spacings


@pytest.mark.parametrize("spacing", ["0", "-0.5"])
def test_a_spacing_that_is_not_positive_is_refused(tmp_path: Path, spacing: str) -> None:
    cfg = compose_app(
        ["data=blendedmvs", f"data.root={tmp_path}", f"epipolar_pixel_interval={spacing}"], tmp_path
    )
    with pytest.raises(Exception, match="epipolar_pixel_interval"):
        hydra.utils.instantiate(cfg.model)


def test_every_data_option_has_a_default_loss_file() -> None:
    assert {f"default_{d}" for d in _options("data")} <= set(_options("model/loss"))


@pytest.mark.parametrize("compile_option", ["true", "{mode: max-autotune}"])
def test_model_compile_option_compiles_the_hot_paths_at_set_up(tmp_path: Path, compile_option: str) -> None:
    cfg = compose_app([f"model.compile={compile_option}"], tmp_path)
    module = hydra.utils.instantiate(cfg.model)
    assert module.compiled_modules == []
    module.configure_model()  # the hook Lightning calls when fit / test start
    assert module.compiled_modules == ["feature", "regularizers.long_range", "regularizers.refine"]
    assert module.net.feature._compiled_call_impl is not None
    default = hydra.utils.instantiate(compose_app([], tmp_path).model)
    default.configure_model()
    assert default.compiled_modules == [] and default.net.feature._compiled_call_impl is None


@pytest.mark.parametrize("data", _options("data"))
def test_data_options_compose_with_a_root(tmp_path: Path, data: str) -> None:
    cfg = compose_app([f"data={data}", f"data.root={tmp_path}"], tmp_path)
    assert cfg.data.root == str(tmp_path)
    assert "_target_" in cfg.data and "batch_size" in cfg.data


def test_validator_collects_every_problem(tmp_path: Path) -> None:
    cfg = compose_app(
        ["data=dtu", f"data.root={tmp_path}/missing", "model.optimizer.lr=0", "data.batch_size=0"], tmp_path
    )
    with pytest.raises(ConfigError) as info:
        validate_config(cfg)
    message = str(info.value)
    assert "data.root" in message and "model.optimizer.lr=0" in message and "data.batch_size=0" in message


def test_batch_sizes_are_checked_by_the_datamodule_and_the_validator_alike(tmp_path: Path) -> None:
    line = "data.val_batch_size=0 must be a positive integer"
    with pytest.raises(ValueError, match=line):
        DTUDataModule(val_batch_size=0)
    cfg = compose_app(["data=dtu", f"data.root={tmp_path}", "data.val_batch_size=0"], tmp_path)
    with pytest.raises(ConfigError, match=line):
        validate_config(cfg)


class OwnData(MVSDataModule):
    """A dataset the validator knows nothing about: it only asks the class."""

    option = "own"

    @classmethod
    def root_problems(cls, node: Any, cache_dir: Path | None) -> list[str]:
        return [f"own data at {node.get('root')} under {cache_dir}"]


def test_validator_asks_the_data_class_for_its_problems(tmp_path: Path) -> None:
    cfg = compose_app([f"data._target_={__name__}.OwnData", f"data.root={tmp_path}"], tmp_path)
    with pytest.raises(ConfigError, match=f"own data at {tmp_path} under {cfg.paths.cache_dir}"):
        validate_config(cfg)
    # the built-in scenes need no existing root: only a root outside the cache is refused
    validate_config(compose_app([], tmp_path))
    with pytest.raises(ConfigError, match=r"is given without data="):
        validate_config(compose_app([f"data.root={tmp_path}/elsewhere"], tmp_path))


def test_validator_accepts_the_default_config(tmp_path: Path) -> None:
    cfg = compose_app([], tmp_path)
    validate_config(cfg)  # the main job's config has no problem
    cfg.data.batch_size = 0  # the same config with one bad value does
    with pytest.raises(ConfigError, match=r"data.batch_size=0"):
        validate_config(cfg)


def test_a_stage_strategy_is_one_group_override(tmp_path: Path) -> None:
    """Plans pull each stage's strategy from model/net/strategy: swapping one is a single override."""
    default = hydra.utils.instantiate(compose_app([], tmp_path).model.net.plan)
    swapped = hydra.utils.instantiate(
        compose_app(
            ["model/net/strategy@model.net.plan.levels.stage2.strategy=dhs3"], tmp_path
        ).model.net.plan
    )
    names = [type(entry.strategy).__name__ for entry in default.levels]
    assert names == ["UniformFullRange", "VarianceBasedRange", "EpipolarHypotheses"]
    assert [type(entry.strategy).__name__ for entry in swapped.levels] == [
        "UniformFullRange",
        "EpipolarHypotheses",
        "EpipolarHypotheses",
    ]
    assert swapped.auf_stage == default.auf_stage == 1  # the stage keeps its AUF flag and UNet role
    assert swapped.levels[1].regularizer_role == "long_range"
