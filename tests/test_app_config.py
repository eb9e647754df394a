"""The app's configuration refuses mistakes when it is composed, picks the schedule of the chosen data,
and `debug=smoke` shrinks any run with keys every DataModule accepts."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import hydra
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException
from omegaconf import DictConfig

from helpers import SHARED, run_cli
from mscvp_lit.app.messages import describe_compose_error
from mscvp_lit.config.compose import config_dir

CONF = config_dir()


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


def compose_main(*overrides: str, hydra_config: bool = False) -> DictConfig:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("main", overrides=list(overrides), return_hydra_config=hydra_config)


def compose_error(*overrides: str) -> str:
    with pytest.raises(HydraException) as info:
        compose_main(*overrides)
    message = describe_compose_error(info.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize(
    ("override", "guess"),
    [
        ("experiment=ablation_oursx", "experiment=ablation_ours"),
        ("table=table5", "table="),
        ("debug=smok", "debug=smoke"),
    ],
)
def test_unknown_group_option_lists_the_choices(override: str, guess: str) -> None:
    group, name = override.split("=")
    message = compose_error(override)
    assert f"unknown {group} '{name}'" in message and guess in message
    available = sorted(p.stem for p in (CONF / group).glob("*.yaml"))
    assert ", ".join(available) in message


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("train=flase", "train=flase: Value 'flase' is not a valid bool"),
        ("test=nope", "test=nope: Value 'nope' is not a valid bool"),
        ("seed=abc", "seed=abc: Value 'abc' of type 'str' could not be converted to Integer"),
        ("init_strict=maybe", "init_strict=maybe"),
        ("sed=3", "sed=3: the top level has no key 'sed'; did you mean seed=3?"),
    ],
)
def test_top_level_flags_are_typed(override: str, expected: str) -> None:
    assert expected in compose_error(override)


def test_flags_of_the_right_type_compose() -> None:
    cfg = compose_main("train=false", "seed=7", "ckpt_path=/x/last.ckpt", "init_from=null")
    assert (cfg.train, cfg.seed, cfg.ckpt_path, cfg.init_from, cfg.init_strict) == (
        False,
        7,
        "/x/last.ckpt",
        None,
        True,
    )


def test_job_name_and_help() -> None:
    cfg = compose_main(hydra_config=True)
    assert cfg.hydra.job.name == "mscvp_lit"
    template = cfg.hydra.help.template
    assert "$APP_CONFIG_GROUPS" in template
    for flag in ("train=", "test=", "ckpt_path=", "init_from=", "seed="):
        assert flag in template
    assert "powered by Hydra" not in cfg.hydra.help.header


def test_schedule_follows_the_data() -> None:
    synthetic = compose_main()
    assert synthetic.trainer.max_epochs == 2
    assert synthetic.callbacks.test_export.fusion == "synthetic"
    assert synthetic.callbacks.test_export.fusion_overrides is None
    for data in ("dtu", "blendedmvs", "mvsnet_folder"):
        real = compose_main(f"data={data}")
        assert real.trainer.max_epochs == 40, data
        # DTU fuses as the paper and the released scripts do (fusibile), own photos with the preset chosen on
        # real frames, BlendedMVS with the CVP filter
        expected = {"dtu": "fusibile", "mvsnet_folder": "photos"}.get(data, "cvp")
        assert real.callbacks.test_export.fusion == expected, data
    assert compose_main("data=dtu", "trainer.max_epochs=3").trainer.max_epochs == 3


def test_synthetic_preset_is_its_own_name() -> None:
    from mscvp_lit.fusion import FUSION_PRESETS

    loose, cvp = FUSION_PRESETS["synthetic"].as_kwargs(), FUSION_PRESETS["cvp"].as_kwargs()
    assert loose["conf_threshold"] < cvp["conf_threshold"] and loose["min_views"] < cvp["min_views"]


@pytest.mark.parametrize("data", ["blendedmvs", "dtu", "mvsnet_folder", "synthetic"])
def test_smoke_keeps_the_data_named_on_the_command_line(data: str, tmp_path: Path) -> None:
    cfg = compose_main(f"data={data}", f"data.root={tmp_path}", "debug=smoke")
    assert cfg.data._target_.endswith(
        {"blendedmvs": "BlendedMVSDataModule", "dtu": "DTUDataModule"}.get(
            data, "MVSNetFolderDataModule" if data == "mvsnet_folder" else "SyntheticDataModule"
        )
    )
    assert list(cfg.data.test_resize) == [128, 160] and cfg.data.test_crop is None
    assert cfg.trainer.limit_train_batches == 4
    hydra.utils.instantiate(cfg.data)  # every key smoke sets is one the DataModule accepts


@pytest.mark.parametrize(
    ("experiment", "layout"),
    [("ablation_ms_u2net", "dtu"), ("main_dtu", "dtu"), ("main_blendedmvs", "blendedmvs")],
)
def test_smoke_experiments_run_on_synthetic_scenes_in_their_layout(experiment: str, layout: str) -> None:
    cfg = compose_main(f"experiment={experiment}", "debug=smoke")
    assert cfg.data._target_.endswith("SyntheticDataModule")
    assert cfg.data.layout == layout
    assert compose_main(f"experiment={experiment}").data._target_.endswith(
        "BlendedMVSDataModule" if layout == "blendedmvs" else "DTUDataModule"
    )


def test_cli_refuses_a_typo_in_one_line() -> None:
    result = run_cli("experiment=ablation_oursx")
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "did you mean experiment=ablation_ours?" in lines[0], result.stderr


def test_cfg_job_resolve_works_with_the_default_logger() -> None:
    result = run_cli("--cfg", "job", "--resolve")
    assert result.returncode == 0, result.stderr[-2000:]
    assert "task_name: mscvp" in result.stdout and "${" not in result.stdout


def test_real_data_problem_stops_before_training(tmp_path: Path) -> None:
    """The HoloLens sample's last view has 3 sources; 5 test views need 4: found before any training."""
    root = SHARED / "data" / "hololens_mini"
    if not root.is_dir():
        pytest.skip(f"{root} not present")
    result = run_cli("data=blendedmvs", f"data.root={root}", "logger=csv", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 2
    message = result.stderr.strip().splitlines()
    assert len(message) == 1 and "Traceback" not in result.stderr, result.stderr[-3000:]
    assert "pair.txt:151" in message[0] and "data.test_views=4" in message[0]
    # stopped at start-up: no record, no checkpoint (the error is on the terminal)
    assert tmp_path.is_dir() and list(tmp_path.iterdir()) == []
