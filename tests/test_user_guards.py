"""Start-up refusals for what used to go silently wrong or lose work, each with its fix in one paragraph:
data roots in another layout, table= without -m, run dirs holding results, text files as checkpoints,
nested-key typos, wrong value types, GPU trainers on a CPU, SLURM without SLURM, unwritable output dirs."""

from __future__ import annotations

import io
import json
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import ConfigCompositionException

from helpers import SHARED, compose_app
from mscvp_lit.app import messages
from mscvp_lit.app.record import Progress, write_failure
from mscvp_lit.app.run import run
from mscvp_lit.app.run_guards import (
    RunDirInUse,
    check_output_dir,
    check_run_mode,
    existing_results,
    keep_csv_history,
)
from mscvp_lit.checkpoints import FitExceptionCheckpoint, read_checkpoint
from mscvp_lit.config.compose import config_dir, validate_config
from mscvp_lit.data.detect import recognise, root_problem
from mscvp_lit.data.layout import Layout
from mscvp_lit.errors import CheckpointError, ConfigError

CONF = config_dir()


@pytest.fixture(autouse=True)
def _fresh_hydra() -> Iterator[None]:
    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()


def _config_error(overrides: list[str], tmp_path: Path) -> str:
    cfg = compose_app(overrides, tmp_path / "run")
    with pytest.raises(ConfigError) as info:
        validate_config(cfg)
    return str(info.value)


# ----------------------------------------------------------------------------- data layouts


def blendedmvs_root(folder: Path) -> Path:
    for sub in ("cams", "blended_images", "rendered_depth_maps"):
        (folder / "scene0" / sub).mkdir(parents=True)
    (folder / "scene0" / "cams" / "pair.txt").write_text("0\n")
    return folder


def dtu_root(folder: Path) -> Path:
    (folder / "Cameras").mkdir(parents=True)
    (folder / "Cameras" / "pair.txt").write_text("0\n")
    (folder / "Rectified" / "scan1").mkdir(parents=True)
    return folder


def mvsnet_scene(folder: Path) -> Path:
    for sub in ("images", "cams"):
        (folder / sub).mkdir(parents=True)
    (folder / "pair.txt").write_text("0\n")
    return folder


def test_layouts_are_recognised(tmp_path: Path) -> None:
    blended, dtu, scene = (
        blendedmvs_root(tmp_path / "b"),
        dtu_root(tmp_path / "d"),
        mvsnet_scene(tmp_path / "m"),
    )
    assert [(f.option, f.root) for f in recognise(blended)] == [("blendedmvs", blended)]
    assert [(f.option, f.root) for f in recognise(blended / "scene0")] == [("blendedmvs", blended)]
    assert [(f.option, f.root) for f in recognise(dtu)] == [("dtu", dtu)]
    assert [(f.option, f.root) for f in recognise(scene)] == [("mvsnet_folder", scene)]
    assert [(f.option, f.root) for f in recognise(tmp_path)] == [("mvsnet_folder", tmp_path)]
    (tmp_path / "empty").mkdir()
    assert recognise(tmp_path / "empty") == []


def test_a_layout_that_names_its_option_is_recognised_and_advised(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A new dataset's layout recognises its own folders: no table in detect.py to extend."""
    monkeypatch.setattr(Layout, "detected", dict(Layout.detected))

    class MarkerLayout(Layout):
        option, title, expected, rank = "marker", "Marker", "a MARKER file", 3

        @classmethod
        def roots_at(cls, folder: Path, children: Sequence[Path]) -> list[Path]:
            return [folder] if (folder / "MARKER").is_file() else []

    root = tmp_path / "marked"
    root.mkdir()
    (root / "MARKER").write_text("")
    assert Layout.detected["marker"] is MarkerLayout
    assert [(f.option, f.root) for f in recognise(root)] == [("marker", root)]
    problem = root_problem("dtu", "data.root", root)
    assert problem is not None and "it looks like a Marker root: add data=marker" in problem
    (tmp_path / "empty").mkdir()
    assert "point it at the Marker data (a MARKER file)" in str(
        root_problem("marker", "k", tmp_path / "empty")
    )


@pytest.mark.skipif(not (SHARED / "data").is_dir(), reason="../shared/data is absent")
def test_the_real_sample_data_is_recognised() -> None:
    hololens, dtu = SHARED / "data" / "hololens_mini", SHARED / "data" / "dtu_scan24_mini"
    assert ("blendedmvs", hololens) in [(f.option, f.root) for f in recognise(hololens)]
    assert ("dtu", dtu) in [(f.option, f.root) for f in recognise(dtu)]


def test_data_root_without_data_names_the_layout_and_writes_nothing(tmp_path: Path) -> None:
    root = blendedmvs_root(tmp_path / "mine")
    before = sorted(p.name for p in root.iterdir())
    message = _config_error([f"data.root={root}", "train=false"], tmp_path)
    assert "given without data=" in message and "looks like a BlendedMVS root: add data=blendedmvs" in message
    assert sorted(p.name for p in root.iterdir()) == before  # no generated scenes in the user's folder


def test_data_root_without_data_of_unknown_layout_lists_the_options(tmp_path: Path) -> None:
    message = _config_error([f"data.root={tmp_path}"], tmp_path)
    assert "choose data=dtu | blendedmvs | mvsnet_folder" in message and "MSCVP_CACHE" in message


def test_the_synthetic_cache_is_still_accepted(tmp_path: Path) -> None:
    validate_config(compose_app([f"paths.cache_dir={tmp_path}/cache"], tmp_path / "run"))
    validate_config(compose_app([f"paths.cache_dir={tmp_path}", f"data.root={tmp_path}/other"], tmp_path))


def test_a_root_in_another_layout_names_the_right_option(tmp_path: Path) -> None:
    root = blendedmvs_root(tmp_path / "b")
    message = _config_error(["data=dtu", f"data.root={root}"], tmp_path)
    assert f"data.root={root} does not look like a DTU root" in message
    assert "add data=blendedmvs" in message
    scan = _config_error(["data=mvsnet_folder", f"data.root={root}/scene0"], tmp_path)
    assert f"add data=blendedmvs data.root={root}" in scan


def test_an_empty_root_says_so(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    message = _config_error(["data=blendedmvs", f"data.root={tmp_path}/empty"], tmp_path)
    assert "is an empty folder: point it at the BlendedMVS data" in message


def test_a_root_in_its_own_layout_passes(tmp_path: Path) -> None:
    validate_config(compose_app(["data=dtu", f"data.root={dtu_root(tmp_path / 'd')}"], tmp_path / "run"))


# ----------------------------------------------------------------------------- run mode and run dir


def test_table_without_multirun_gives_the_command(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"needs -m .*: python -m mscvp_lit -m table=table3 debug=smoke$"):
        check_run_mode("table3", False, ["table=table3", "debug=smoke"])
    check_run_mode("table3", True, ["table=table3"])
    check_run_mode(None, False, [])


def test_the_app_refuses_table_without_multirun_before_writing(tmp_path: Path) -> None:
    cfg = compose_app(["table=table3", "debug=smoke"], tmp_path / "run")  # hydra.overrides.task too
    with pytest.raises(ConfigError, match="python -m mscvp_lit -m table=table3 debug=smoke"):
        run(cfg)
    assert not (tmp_path / "run").exists()


def _finished_run(run_dir: Path) -> Path:
    (run_dir / "points").mkdir(parents=True)
    (run_dir / "points" / "scan1.ply").write_text("ply\n")
    (run_dir / "metrics.json").write_text(json.dumps({"status": "ok"}))
    return run_dir


def test_a_run_dir_with_results_is_refused_unless_overwrite(tmp_path: Path) -> None:
    run_dir = _finished_run(tmp_path / "run")
    with pytest.raises(RunDirInUse, match=r"already holds results \(metrics.json, points/\).*overwrite=true"):
        check_output_dir(run_dir, overwrite=False, ckpt_path=None, train=True)
    check_output_dir(run_dir, overwrite=True, ckpt_path=None, train=True)
    # a resume continues the run in its own dir; evaluating into it would overwrite its results
    ckpt = str(run_dir / "checkpoints" / "last.ckpt")
    check_output_dir(run_dir, overwrite=False, ckpt_path=ckpt, train=True)
    with pytest.raises(RunDirInUse):
        check_output_dir(run_dir, overwrite=False, ckpt_path=ckpt, train=False)
    check_output_dir(tmp_path / "new", overwrite=False, ckpt_path=None, train=True)


def test_checkpoints_count_and_the_refusal_offers_the_resume(tmp_path: Path) -> None:
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "last.ckpt").write_bytes(b"x")
    (tmp_path / "metrics.json").write_text(json.dumps({"status": "failed"}))
    assert existing_results(tmp_path) == ["checkpoints/"]
    last = tmp_path / "checkpoints" / "last.ckpt"
    with pytest.raises(RunDirInUse, match=rf"resume its training \(ckpt_path={last}\) or add overwrite=true"):
        check_output_dir(tmp_path, overwrite=False, ckpt_path=None, train=True)


def test_a_failed_record_alone_is_no_result(tmp_path: Path) -> None:
    (tmp_path / "metrics.json").write_text(json.dumps({"status": "failed"}))
    (tmp_path / "depth").mkdir()
    assert existing_results(tmp_path) == []


def test_the_refusal_keeps_the_earlier_metrics(tmp_path: Path) -> None:
    run_dir = _finished_run(tmp_path / "run")
    cfg = compose_app(["train=false"], run_dir)
    with pytest.raises(RunDirInUse):
        run(cfg)
    write_failure(cfg, RunDirInUse("in use"))
    assert json.loads((run_dir / "metrics.json").read_text()) == {"status": "ok"}
    assert not (run_dir / "config_resolved.yaml").exists()


def test_overwrite_and_skip_done_are_typed_keys(tmp_path: Path) -> None:
    cfg = compose_app(["overwrite=true", "sweep.skip_done=true"], tmp_path)
    assert cfg.overwrite is True and cfg.sweep.skip_done is True
    with (
        initialize_config_dir(config_dir=str(CONF), version_base="1.3"),
        pytest.raises(ConfigCompositionException, match="overwrite=maybe"),
    ):
        compose("main", overrides=["overwrite=maybe"])


def test_a_resume_keeps_the_csv_history(tmp_path: Path) -> None:
    log_dir = tmp_path / "csv"
    log_dir.mkdir()
    (log_dir / "metrics.csv").write_text("step,train/loss\n0,1.0\n")
    assert keep_csv_history([log_dir]) == [log_dir / "metrics.1.csv"]
    (log_dir / "metrics.csv").write_text("step,train/loss\n5,0.5\n")
    assert keep_csv_history([log_dir]) == [log_dir / "metrics.2.csv"]
    assert (log_dir / "metrics.1.csv").read_text().endswith("0,1.0\n")
    assert keep_csv_history([tmp_path / "none"]) == []


def test_interrupt_message_names_the_checkpoint_and_the_resume_command(tmp_path: Path) -> None:
    cfg = compose_app(["debug=smoke", "ckpt_path=/old.ckpt"], tmp_path / "run")
    saver = FitExceptionCheckpoint(tmp_path / "run" / "checkpoints")
    saver.ckpt_path.parent.mkdir(parents=True)
    saver.ckpt_path.write_bytes(b"x")
    progress = Progress(trainer=SimpleNamespace(global_step=7), callbacks=[saver])
    line = messages.interrupt_message(cfg, progress)
    assert line.count("\n") == 0 and "interrupted at step 7" in line
    assert line.endswith(
        f"resume with: python -m mscvp_lit debug=smoke ckpt_path={saver.ckpt_path} "
        f"hydra.run.dir={tmp_path / 'run'}"
    )
    nothing = messages.interrupt_message(cfg, Progress())
    assert "no checkpoint was written" in nothing


# ----------------------------------------------------------------------------- one paragraph each


@pytest.mark.parametrize(
    "content", ["hello world\n", "seed: 42\ntrain: true\n", "7 1 2 3\n" * 20, "\u00e9t\u00e9 " * 80]
)
def test_a_text_file_as_checkpoint_is_named(tmp_path: Path, content: str) -> None:
    path = tmp_path / "notes.ckpt"
    path.write_text(content, encoding="utf-8")
    with pytest.raises(CheckpointError, match=r"notes\.ckpt is a text file .*not a PyTorch checkpoint"):
        read_checkpoint(path)


def test_a_folder_as_ckpt_path_lists_its_checkpoints(tmp_path: Path) -> None:
    run = tmp_path / "old_run"
    (run / "checkpoints").mkdir(parents=True)
    for name in ("last.ckpt", "epoch=0-step=4.ckpt"):
        (run / "checkpoints" / name).write_bytes(b"")
    (run / "exported.ckpt").write_bytes(b"")
    message = _config_error(["debug=smoke", f"ckpt_path={run}"], tmp_path)
    listed = ", ".join(str(p) for p in sorted(run.glob("**/*.ckpt")))
    assert f"ckpt_path={run} is a folder, not a checkpoint file: it holds {listed}" in message
    assert f"(pick one, e.g. ckpt_path={run / 'checkpoints' / 'last.ckpt'})" in message
    with pytest.raises(CheckpointError, match=r"init_from=.* is a folder, not a checkpoint file: it holds"):
        read_checkpoint(run, key="init_from")
    (tmp_path / "empty").mkdir()
    message = _config_error(["debug=smoke", f"ckpt_path={tmp_path / 'empty'}"], tmp_path)
    assert "is a folder, not a checkpoint file, and holds no *.ckpt file" in message
    assert "ckpt_path=<run>/checkpoints/last.ckpt" in message


def test_too_few_views_per_sample_names_the_key_and_the_minimum(tmp_path: Path) -> None:
    from mscvp_lit.data import DTUDataModule

    message = _config_error(["debug=smoke", "data.test_views=1"], tmp_path)
    assert "data.test_views=1 is too few" in message and "data.test_views must be an integer >= 2" in message
    with pytest.raises(
        ValueError, match=r"data\.train_views=0 is too few: .* >= 2 \(e\.g\. data\.train_views=2\)"
    ):
        DTUDataModule(train_views=0)


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("trainer.max_epoch=3", "did you mean trainer.max_epochs=3?"),
        ("model.net.num_level=3", "did you mean model.net.num_levels=3?"),
        ("seeed=1", "did you mean seed=1?"),
        (
            "model.net.plan.levels.stage1.strategy.num_hypothesis=8",
            "did you mean model.net.plan.levels.stage1.strategy.num_hypotheses=8?",
        ),
        ("data.zzzz=1", "data has no key 'zzzz'; its keys: _target_, arrangement, batch_size"),
    ],
)
def test_nested_key_typos_get_the_right_override(override: str, expected: str) -> None:
    with (
        initialize_config_dir(config_dir=str(CONF), version_base="1.3"),
        pytest.raises(ConfigCompositionException) as info,
    ):
        compose("main", overrides=[override])
    message = messages.describe_compose_error(info.value)
    assert expected in message and "+" not in message, message


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("data.train_resize=128", "data.train_resize=128 has the wrong type: SyntheticDataModule expects"),
        (
            "model.net.plan.levels.stage1.strategy.num_hypotheses=abc",
            "num_hypotheses='abc' has the wrong type: UniformFullRange expects int",
        ),
        ("data.pin_memory=3", "data.pin_memory=3 has the wrong type: SyntheticDataModule expects bool"),
    ],
)
def test_wrong_value_types_are_refused_before_building(tmp_path: Path, override: str, expected: str) -> None:
    message = _config_error([override], tmp_path)
    assert expected in message, message
    if "resize" in override:
        assert "(a list: data.train_resize=[...])" in message


def test_every_experiment_passes_the_type_check(tmp_path: Path) -> None:
    from mscvp_lit.config.types import type_problems

    keys = ("data", "model", "trainer", "callbacks", "logger")
    for path in sorted((CONF / "experiment").glob("*.yaml")):
        cfg = compose_app([f"experiment={path.stem}", f"data.root={tmp_path}"], tmp_path)
        assert type_problems(cfg, keys) == [], path.stem


def test_gpu_trainer_without_a_gpu(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("torch.cuda.is_available", lambda: False)
    message = _config_error(["trainer=gpu"], tmp_path)
    assert "no CUDA GPU is visible" in message and "trainer.accelerator=cpu" in message


def test_slurm_launcher_without_slurm(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("shutil.which", lambda name: None)
    message = messages.check_launcher(["-m", "table=table3", "hydra/launcher=slurm"])
    assert message is not None and "sbatch/srun are not on this machine's PATH" in message
    assert messages.check_launcher(["-m", "hydra/launcher=local"]) is None
    monkeypatch.setattr("shutil.which", lambda name: f"/usr/bin/{name}")
    assert messages.check_launcher(["hydra/launcher=slurm"]) is None


def test_unwritable_output_dir_is_one_line(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    try:
        (blocker / "run").mkdir(parents=True)
    except OSError as err:
        message = messages.describe_os_error(err)
    assert str(blocker / "run") in message and "hydra.run.dir=DIR" in message


# ----------------------------------------------------------------------------- progress and summary


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_plain_when_the_output_is_not_a_terminal() -> None:
    from lightning.pytorch.callbacks import RichProgressBar

    from mscvp_lit.callbacks.progress import PlainProgress, progress_bar

    assert isinstance(progress_bar(stream=io.StringIO()), PlainProgress)
    assert isinstance(progress_bar(stream=_Terminal()), RichProgressBar)


def test_plain_progress_lines(monkeypatch: pytest.MonkeyPatch) -> None:
    from mscvp_lit.callbacks.progress import PlainProgress

    out = io.StringIO()
    bar = PlainProgress(every_n_steps=10, every_s=1e9, stream=out)
    trainer = SimpleNamespace(
        global_step=0, estimated_stepping_batches=100, max_epochs=2, current_epoch=0, is_global_zero=True
    )
    clock = iter([0.0, 1.0, 5.0])
    monkeypatch.setattr("time.monotonic", lambda: next(clock))
    bar.on_train_start(trainer, None)  # type: ignore[arg-type]
    for step in (1, 10):
        trainer.global_step = step
        bar.on_train_batch_end(trainer, None, {"loss": torch.tensor(2.5)}, None, step)  # type: ignore[arg-type]
    lines = out.getvalue().splitlines()
    # step 1 is skipped (not a multiple of 10, within every_s); step 10 after 5 s: 2 it/s, 90 steps left
    assert lines == ["training: 100 steps, epochs 2", "epoch 0 step 10/100 loss 2.5000 2.00 it/s ETA 0:00:45"]
    trainer.num_test_batches = [2]
    for batch_idx in (0, 1):
        bar.on_test_batch_end(trainer, None, None, None, batch_idx)  # type: ignore[arg-type]
    assert out.getvalue().splitlines()[2:] == ["test batch 2/2"]


def test_summary_ends_with_the_output_paths_and_warns_of_empty_clouds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from mscvp_lit.app.run_summary import cloud_warnings, print_summary

    for name in ("points", "previews", "figures"):
        (tmp_path / name).mkdir()
    (tmp_path / "metrics.json").write_text("{}")
    fusion = SimpleNamespace(
        preset="cvp", settings=SimpleNamespace(as_kwargs=lambda: {"conf_threshold": 0.9, "min_views": 3})
    )
    exporter = SimpleNamespace(
        scan_metrics={"scan1": {"num_points": 0, "num_views": 5}, "scan2": {"num_points": 10}}, fusion=fusion
    )
    warnings = cloud_warnings([exporter])
    assert len(warnings) == 1 and warnings[0].startswith("points/scan1.ply has 0 points")
    assert "conf_threshold=0.9, min_views=3" in warnings[0]
    assert "fusion_overrides='{conf_threshold: 0.45, min_views: 2}'" in warnings[0]
    assert "data.test_views" not in warnings[0]  # views per sample do not limit the fused views
    # a test set with fewer views than min_views needs: lower min_views (no view was left untested)
    few = SimpleNamespace(scan_metrics={"scan3": {"num_points": 0, "num_views": 3}}, fusion=fusion)
    (warning,) = cloud_warnings([few])
    assert (
        "the test set has 3 view(s) of the scan, and the fusion keeps a pixel only where min_views=3"
        in warning
    )
    assert "callbacks.test_export.fusion_overrides='{min_views: 2}'" in warning
    assert "limit_test_batches" not in warning and "data.test_views" not in warning
    payload = {
        "experiment": "x",
        "metrics": {"test/mae": 1.5},
        "wall_time_s": 2.0,
        "peak_memory_kind": "cpu",
        "peak_memory_bytes": 2**20,
        "test_seconds_per_view": None,
        "warnings": warnings,
    }
    print_summary(payload, tmp_path)
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines[-4:]] == ["metrics.json", "points/", "previews/", "figures/"]
    assert lines[-1].endswith(str(tmp_path / "figures"))
    assert any(line.startswith("warning: points/scan1.ply has 0 points") for line in lines)


def test_a_sparse_cloud_is_warned_with_the_check_that_thinned_it() -> None:
    from mscvp_lit.app.run_summary import SPARSE_CLOUD_SHARE, cloud_warnings

    settings = {"conf_threshold": 0.9, "reproj_px": 0.5, "rel_depth": 0.01, "min_views": 3}
    fusion = SimpleNamespace(preset="cvp", settings=SimpleNamespace(as_kwargs=lambda: settings))

    def warnings_for(fused: float, confident: float) -> list[str]:
        metrics = {"num_points": 1363, "num_views": 80, "points_per_view": 17.0,
                   "fused_pixel_share": fused, "confident_pixel_share": confident}  # fmt: skip
        return cloud_warnings([SimpleNamespace(scan_metrics={"scene": metrics}, fusion=fusion)])

    assert warnings_for(SPARSE_CLOUD_SHARE, 0.9) == []  # dense enough: no warning
    (unsure,) = warnings_for(0.0002, 0.01)  # few confident pixels: the confidence threshold
    assert unsure.startswith("points/scene.ply keeps 0.02% of its views' pixels (1363 points, 17 per view")
    assert "Only 1.0% of the pixels reach conf_threshold=0.9" in unsure
    assert "fusion_overrides='{conf_threshold: 0.45}'" in unsure
    (disagree,) = warnings_for(0.0002, 0.6)  # confident but inconsistent: the agreement between views
    assert "60.0% of the pixels pass conf_threshold=0.9, but few of them agree across views" in disagree
    assert "fusion_overrides='{reproj_px: 1.0, rel_depth: 0.02, min_views: 2}'" in disagree


def test_cloud_density_counts_points_against_the_views_pixels(tmp_path: Path) -> None:
    import numpy as np

    from mscvp_lit.export import ScanFusion, fuse_and_evaluate
    from mscvp_lit.export.scan import ScanViews

    views = 3
    depths = np.full((views, 8, 10), 500.0, dtype=np.float32)
    confidences = np.zeros_like(depths)
    confidences[:, :4] = 1.0  # the top half of every view is confident
    intrinsics = np.tile(np.array([[10.0, 0, 5], [0, 10.0, 4], [0, 0, 1]]), (views, 1, 1))
    extrinsics = np.tile(np.eye(4), (views, 1, 1))
    extrinsics[:, 0, 3] = [0.0, 1.0, 2.0]  # cameras side by side, 1 mm apart
    scan = ScanViews("s", [0, 1, 2], depths, confidences, intrinsics, extrinsics, None,
                     [[1, 2], [0, 2], [0, 1]])  # fmt: skip
    metrics = fuse_and_evaluate(scan, ScanFusion.from_config("synthetic"), None, tmp_path / "s.ply")
    assert metrics["confident_pixel_share"] == 0.5
    assert metrics["fused_pixel_share"] == metrics["num_points"] / (views * 80)
    assert metrics["points_per_view"] == metrics["num_points"] / views
    assert 0 < metrics["num_points"] <= views * 40  # only confident pixels can be fused
