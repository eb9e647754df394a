"""Every experiment and table config composes and instantiates; each row changes only what it claims to."""

from __future__ import annotations

import copy
import functools
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import hydra
import pytest
from hydra import compose, initialize_config_dir
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig, OmegaConf, open_dict

from mscvp_lit.tables.paper import PAPER_TABLES_DIR, load_paper_table

REPO = Path(__file__).resolve().parents[1]
CONF_DIR = REPO / "conf"
PAPER_DIR = PAPER_TABLES_DIR
EXPERIMENTS = sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml"))
TABLES = sorted(p.stem for p in (CONF_DIR / "table").glob("*.yaml"))
# the components a row may swap (conf/model/net/<group>)
COMPONENT_GROUPS = ("feature", "cost_volume", "regularizers", "plan", "auf", "warping")
ROW_IDENTITY_KEYS = ("experiment_name", "task_name", "tags")


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


@functools.cache
def _composed(overrides: tuple[str, ...]) -> DictConfig:
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("main", overrides=list(overrides), return_hydra_config=True)
    GlobalHydra.instance().clear()
    return cfg


def compose_job(overrides: Sequence[str], output_dir: Path, sweep_dir: Path | None = None) -> DictConfig:
    """The config one job of the app sees, with the Hydra runtime fields a real run would have."""
    cfg = copy.deepcopy(_composed(tuple(overrides)))
    with open_dict(cfg):
        cfg.hydra.job.num = 0
        cfg.hydra.job.id = "0"
        if sweep_dir is not None:
            cfg.hydra.sweep.dir = str(sweep_dir)
            output_dir = sweep_dir / str(OmegaConf.select(cfg, "hydra.sweep.subdir"))
        cfg.hydra.runtime.output_dir = str(output_dir)
    HydraConfig.instance().set_config(cfg)
    return cfg


def instantiate_parts(cfg: DictConfig, tmp_path: Path) -> dict[str, Any]:
    data = hydra.utils.instantiate(cfg.data)
    model = hydra.utils.instantiate(cfg.model)
    trainer = hydra.utils.instantiate(
        cfg.trainer, logger=False, enable_progress_bar=False, default_root_dir=str(tmp_path)
    )
    return {"data": data, "model": model, "trainer": trainer}


# a data root that exists (the DataModules are built, not set up, so it may hold anything)
DATA_ROOT = [f"data.root={REPO}"]


def choices(cfg: DictConfig) -> dict[str, str]:
    return {k: str(v) for k, v in cfg.hydra.runtime.choices.items()}


def without(cfg: DictConfig, drop: Sequence[str]) -> dict[str, Any]:
    """The job config as a plain dict (unresolved), without ``hydra`` and the dotted keys in ``drop``."""
    plain = OmegaConf.to_container(cfg, resolve=False)
    assert isinstance(plain, dict)
    plain.pop("hydra", None)
    for dotted in drop:
        node: Any = plain
        *parents, leaf = dotted.split(".")
        for key in parents:
            node = node.get(key, {})
        if isinstance(node, dict):
            node.pop(leaf, None)
    return plain


def sweep_jobs(table: str, extra: Sequence[str] = ()) -> list[list[str]]:
    """The job override lists Hydra's basic sweeper makes of ``-m table=<table> <extra>``, in launch order."""
    cfg = compose_job([f"table={table}"], Path("unused"))
    params = [f"{key}={value}" for key, value in cfg.hydra.sweeper.params.items()]
    parsed = OverridesParser.create().parse_overrides([*params, f"table={table}", *extra])
    batches = BasicSweeper.split_arguments(parsed, cfg.hydra.sweeper.get("max_batch_size"))
    return [list(job) for batch in batches for job in batch]


def experiment_of(job: Sequence[str]) -> str:
    return next(o.split("=", 1)[1] for o in job if o.startswith("experiment="))


# ----------------------------------------------------------------------------- every file


def test_config_files_found() -> None:
    assert len(EXPERIMENTS) >= 22
    assert {"table1", "table2", "table3", "table4", "table4_train", "table4_eval"} <= set(TABLES)


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_experiment_file_header_names_its_row(name: str) -> None:
    lines = (CONF_DIR / "experiment" / f"{name}.yaml").read_text().splitlines()
    assert lines[0] == "# @package _global_"
    # a paper row names its table (or the BlendedMVS section); a recipe says that it is not a row
    assert lines[1].startswith(("# Table ", "# BlendedMVS", "# Recipe (not a paper row)")), lines[1]


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_experiment_composes_and_instantiates(name: str, tmp_path: Path) -> None:
    cfg = compose_job([f"experiment={name}", *DATA_ROOT], tmp_path / "run")
    assert cfg.experiment_name == name
    assert cfg.task_name == name
    assert name in cfg.tags
    parts = instantiate_parts(cfg, tmp_path)
    assert parts["model"].net is not None
    # everything a run resolves (paths, checkpoint, logger names) resolves
    OmegaConf.to_container(cfg, resolve=True)


@pytest.mark.parametrize("name", TABLES)
def test_table_composes_and_instantiates(name: str, tmp_path: Path) -> None:
    cfg = compose_job([f"table={name}"], tmp_path / "run")
    assert cfg.task_name.startswith(name.split("_")[0])
    experiments = str(cfg.hydra.sweeper.params.experiment).replace(" ", "").split(",")
    for experiment in experiments:
        assert (CONF_DIR / "experiment" / f"{experiment}.yaml").is_file(), experiment
    instantiate_parts(cfg, tmp_path)


# ----------------------------------------------------------------------------- rows vs the final model


def _row_config(name: str, tmp_path: Path) -> DictConfig:
    return compose_job([f"experiment={name}", *DATA_ROOT], tmp_path / "run")


def test_final_model_is_the_default_model(tmp_path: Path) -> None:
    ours = _row_config("ablation_ours", tmp_path)
    default = compose_job([], tmp_path / "run")
    assert OmegaConf.to_container(ours.model.net) == OmegaConf.to_container(default.model.net) | {
        "num_levels": ours.model.net.num_levels
    }
    # the same components; the loss is chosen by the data (model/loss=default_<data>), so compare its config
    assert {k: v for k, v in choices(ours).items() if k.startswith("model") and k != "model/loss"} == {
        k: v for k, v in choices(default).items() if k.startswith("model") and k != "model/loss"
    }
    assert OmegaConf.to_container(ours.model.loss) == OmegaConf.to_container(default.model.loss)


PLAN_OF_STRATEGIES = {
    "DHS1": "dhs1",
    "DHS1+DHS2": "dhs1_dhs2",
    "DHS1+DHS3": "dhs1_dhs3",
    "DHS1+DHS2+DHS3": "dhs1_dhs2_dhs3",
}


def _expected_components(table: str, descriptors: dict[str, str]) -> dict[str, str]:
    """The component choices a row must make, read from the paper's check marks / strategy names."""
    if table == "table3":
        return {
            "model/net/plan": "mscvp" if descriptors["variance"] == "yes" else "cvp",
            "model/net/regularizers": "u2net" if descriptors["u2net"] == "yes" else "shared",
            "model/net/auf": "paper" if descriptors["auf"] == "yes" else "none",
            "model/net/cost_volume": "gwc",
        }
    if table == "table2":
        return {
            "model/net/plan": PLAN_OF_STRATEGIES[descriptors["strategies"]],
            "model/net/regularizers": "u2net",
            "model/net/auf": "none",
            "model/net/cost_volume": "gwc",
        }
    return {"model/net/plan": "mscvp", "model/net/regularizers": "u2net", "model/net/auf": "paper"}


@pytest.mark.parametrize("table", ["table1", "table2", "table3"])
def test_rows_differ_from_the_final_model_only_in_components(table: str, tmp_path: Path) -> None:
    ours = _row_config("ablation_ours", tmp_path)
    drop = [*ROW_IDENTITY_KEYS, *(f"model.net.{g}" for g in COMPONENT_GROUPS)]
    for row in load_paper_table(table, PAPER_DIR).rows:
        if row.experiment is None:
            continue
        cfg = _row_config(row.experiment, tmp_path)
        assert without(cfg, drop) == without(ours, drop), row.experiment
        for group, option in _expected_components(table, row.descriptors).items():
            assert choices(cfg)[group] == option, (row.experiment, group)


def test_table4_rows_change_only_levels_data_and_checkpoint(tmp_path: Path) -> None:
    ours = _row_config("ablation_ours", tmp_path)
    allowed = [*ROW_IDENTITY_KEYS, "train", "test", "ckpt_path", "table4", "model.test_num_levels"]
    for row in load_paper_table("table4", PAPER_DIR).rows:
        assert row.experiment is not None
        cfg = _row_config(row.experiment, tmp_path)
        assert (cfg.train, cfg.test) == (False, True)
        # the released level reading runs the paper's Levels_E levels
        assert cfg.model.test_num_levels == int(row.descriptors["levels_eval"])
        assert cfg.table4.train_experiment == f"table4_train_{row.descriptors['coarsest_train']}"
        train = _row_config(cfg.table4.train_experiment, tmp_path)
        assert (train.train, train.test) == (True, False)
        # an evaluation uses the network of its training run, unchanged
        assert OmegaConf.to_container(cfg.model.net) == OmegaConf.to_container(train.model.net)
        if row.descriptors["coarsest_train"] == "40x32":
            assert without(cfg, allowed) == without(ours, allowed), row.experiment


def _coarsest(height: int, width: int, num_levels: int) -> tuple[int, int]:
    for _ in range(num_levels - 1):
        height, width = height // 2, width // 2
    return width, height


@pytest.mark.parametrize("row", load_paper_table("table4", PAPER_DIR).rows, ids=lambda r: r.experiment)
def test_table4_levels_give_the_papers_coarsest_resolutions(row: Any) -> None:
    """The paper's coarsest-size labels are 1600x1184 halved Levels_E times, one halving more than the
    Levels_E pyramid levels the released reading runs (the paper's inconsistency, see experiments/README)."""
    levels_e = int(row.descriptors["levels_eval"])
    assert _coarsest(1184, 1600, levels_e + 1) == tuple(map(int, row.descriptors["coarsest_eval"].split("x")))


# ----------------------------------------------------------------------------- sweeps


@pytest.mark.parametrize("table", ["table1", "table2", "table3"])
def test_table_sweeps_run_the_papers_rows_in_order(table: str) -> None:
    jobs = sweep_jobs(table)
    assert [experiment_of(job) for job in jobs] == load_paper_table(table, PAPER_DIR).experiments
    with_seeds = sweep_jobs(table, ["seed=1,2,3"])
    assert len(with_seeds) == 3 * len(jobs)


def test_table4_sweep_trains_twice_then_evaluates_eight_times() -> None:
    for extra, seeds in (((), 1), (("seed=1,2",), 2)):
        order = [experiment_of(job) for job in sweep_jobs("table4", extra)]
        assert len(order) == seeds * 10
        trainings = [e for e in order if e.startswith("table4_train_")]
        assert len(trainings) == seeds * 2
        assert order[: len(trainings)] == trainings, "every training must come before the evaluations"
        assert sorted(set(order) - set(trainings)) == sorted(
            load_paper_table("table4", PAPER_DIR).experiments
        )
    split = [experiment_of(job) for job in sweep_jobs("table4_train")] + [
        experiment_of(job) for job in sweep_jobs("table4_eval")
    ]
    assert split == [experiment_of(job) for job in sweep_jobs("table4")]


def test_table4_sweep_hands_out_one_job_at_a_time(tmp_path: Path) -> None:
    cfg = compose_job(["table=table4"], tmp_path)
    assert cfg.hydra.sweeper.max_batch_size == 1


def test_table4_evaluations_read_the_checkpoint_of_their_training_job(tmp_path: Path) -> None:
    sweep_dir = tmp_path / "sweep"
    for job in sweep_jobs("table4", ["seed=7"]):
        experiment = experiment_of(job)
        if not experiment.startswith("table4_eval_"):
            continue
        cfg = compose_job(job, tmp_path, sweep_dir=sweep_dir)
        ckpt = Path(cfg.ckpt_path)
        train_job = ["table=table4", f"experiment={cfg.table4.train_experiment}", "seed=7"]
        train_cfg = compose_job(train_job, tmp_path, sweep_dir=sweep_dir)
        train_dir = Path(train_cfg.hydra.runtime.output_dir)
        assert train_dir.parent == sweep_dir
        # the app's checkpoint callback writes last.ckpt exactly there
        callback = train_cfg.callbacks.last_checkpoint
        assert (Path(callback.dirpath), callback.filename, callback.monitor) == (
            train_dir / "checkpoints",
            "last",
            None,
        )
        assert ckpt == train_dir / "checkpoints" / "last.ckpt"


def test_table4_evaluation_takes_an_explicit_training_dir(tmp_path: Path) -> None:
    cfg = compose_job(
        ["experiment=table4_eval_20x16_50x37", f"table4.train_dir={tmp_path / 'my_run'}"], tmp_path / "run"
    )
    assert Path(cfg.ckpt_path) == tmp_path / "my_run" / "checkpoints" / "last.ckpt"
    assert cfg.model.test_num_levels == 5
