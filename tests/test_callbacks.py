"""DepthMapExport driven by a real ``lightning.Trainer`` on CPU with a module that returns exact depth."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import pytest
import scipy.io
import torch
import trimesh
from lightning.pytorch.loggers import WandbLogger
from torch.utils.data import DataLoader, Dataset

from mscvp_lit.callbacks import DepthMapExport
from mscvp_lit.errors import DataFormatError
from mscvp_lit.evaluation.dtu_io import dtu_gt_paths
from mscvp_lit.evaluation.gt_depth import backproject_depth
from mscvp_lit.export import DTUEvaluator, GTDepthEvaluator, ViewFiles, make_evaluator
from mscvp_lit.formats import read_pfm
from test_fusion import make_scene

VIEW_IDS = [0, 3, 4, 7, 8, 9]  # not contiguous, like real DTU subsets
NUM_SOURCES = 2
NO_PREVIEWS = ViewFiles(previews=False)


def build_scans() -> dict[str, dict]:
    return {"scan1": make_scene(step_deg=25.0), "scan2": make_scene(step_deg=20.0)}


class SceneDataset(Dataset):
    """Test samples of the analytic scenes: reference view plus its two best sources."""

    def __init__(self, scenes: dict[str, dict]) -> None:
        self.scenes = scenes
        self.samples = [(scan, i) for scan in scenes for i in range(len(VIEW_IDS))]

    @property
    def scans(self) -> list[str]:
        return list(self.scenes)

    def pairs(self, scan: str) -> dict[int, list[int]]:
        return {VIEW_IDS[i]: [VIEW_IDS[j] for j in srcs] for i, srcs in enumerate(self.scenes[scan]["pairs"])}

    def reference_views(self, scan: str) -> list[int]:
        return [VIEW_IDS[i] for s, i in self.samples if s == scan]

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, index: int) -> dict[str, Any]:
        scan, ref = self.samples[index]
        scene = self.scenes[scan]
        views = [ref, *scene["pairs"][ref][:NUM_SOURCES]]
        depth = torch.from_numpy(scene["depths"][ref])
        return {
            "images": torch.from_numpy(scene["images"][views]).permute(0, 3, 1, 2).float() / 255,
            "intrinsics": torch.from_numpy(scene["intrinsics"][views]).float(),
            "extrinsics": torch.from_numpy(scene["extrinsics"][views]).float(),
            "depth_min": torch.tensor(4.0, dtype=torch.float64),
            "depth_max": torch.tensor(12.0, dtype=torch.float64),
            "depth": depth,
            "mask": depth > 0,
            "scan": scan,
            "view_ids": torch.tensor([VIEW_IDS[v] for v in views]),
        }


class SceneData(L.LightningDataModule):
    def __init__(self, scenes: dict[str, dict], batch_size: int = 4) -> None:
        super().__init__()
        self.test_dataset = SceneDataset(scenes)
        self.batch_size = batch_size

    def test_dataloader(self) -> DataLoader:
        return DataLoader(self.test_dataset, batch_size=self.batch_size, shuffle=False)


class ExactDepthModule(L.LightningModule):
    """Returns the ground truth as its prediction, with a two-level pyramid of search ranges."""

    def test_step(self, batch: dict[str, Any], batch_idx: int) -> dict[str, Any]:
        depth = batch["depth"]
        coarse = depth[:, ::2, ::2]
        return {
            "depth": depth,
            "confidence": torch.ones_like(depth),
            "levels": [
                {"depth": depth, "hyp_min": depth - 0.1, "hyp_max": depth + 0.1},
                {"depth": coarse, "hyp_min": coarse - 1.0, "hyp_max": coarse + 1.0},
            ],
        }


class FusionProbe(L.Callback):
    """Records which clouds exist after every batch (runs after the writer)."""

    def __init__(self, output_dir: Path) -> None:
        self.output_dir = output_dir
        self.seen: list[tuple[set[str], set[str]]] = []

    def on_test_batch_end(self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0) -> None:
        clouds = {p.stem for p in (self.output_dir / "points").glob("*.ply")}
        self.seen.append(({str(s) for s in batch["scan"]}, clouds))


class RecordingWandb(WandbLogger):
    """A disabled wandb logger that remembers the images it is asked to log."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(mode="disabled", **kwargs)
        self.images: list[tuple[str, int]] = []

    def log_image(self, key: str, images: list[Any], step: int | None = None, **kwargs: Any) -> None:
        self.images.append((key, len(images)))


@pytest.fixture(autouse=True)
def single_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def run_test(
    tmp_path: Path,
    scenes: dict[str, dict],
    loggers: list | bool = False,
    batch_size: int = 3,
    module: L.LightningModule | None = None,
    limit_test_batches: int | float = 1.0,
    **writer_args: Any,
):
    out = tmp_path / "run"
    writer = DepthMapExport(output_dir=str(out), fusion_overrides={"min_views": 2}, **writer_args)
    probe = FusionProbe(out)
    trainer = L.Trainer(
        accelerator="cpu",
        devices=1,
        logger=loggers,
        callbacks=[writer, probe],
        enable_progress_bar=False,
        enable_model_summary=False,
        default_root_dir=str(tmp_path),
        limit_test_batches=limit_test_batches,
    )
    trainer.test(module or ExactDepthModule(), datamodule=SceneData(scenes, batch_size))
    return out, trainer, writer, probe


def write_dtu_gt(root: Path, scan: int, scene: dict) -> None:
    stl = np.concatenate(
        [
            backproject_depth(d, k, e)
            for d, k, e in zip(scene["depths"], scene["intrinsics"], scene["extrinsics"])
        ]
    )
    paths = dtu_gt_paths(root, scan)
    for path in paths.values():
        path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.PointCloud(stl).export(paths["stl"])
    grid = np.ones((40, 40, 40), np.uint8)
    scipy.io.savemat(
        paths["obs_mask"], {"ObsMask": grid, "BB": np.array([[-4.0] * 3, [4.0] * 3]), "Res": 0.2}
    )
    scipy.io.savemat(paths["plane"], {"P": np.array([[0.0], [0.0], [1.0], [1.5]])})


def test_writes_every_file_for_a_two_scan_test_set(tmp_path: Path) -> None:
    scenes = build_scans()
    wandb = RecordingWandb(save_dir=str(tmp_path))
    out, trainer, _writer, probe = run_test(tmp_path, scenes, loggers=[wandb])
    for scan in scenes:
        for i, view in enumerate(VIEW_IDS):
            name = f"{view:08d}"
            depth = read_pfm(out / "depth" / scan / f"{name}.pfm")
            np.testing.assert_array_equal(depth, scenes[scan]["depths"][i])
            np.testing.assert_array_equal(read_pfm(out / "confidence" / scan / f"{name}.pfm"), 1.0)
            for kind in ("depth", "confidence", "error"):
                assert (out / "previews" / scan / f"{name}_{kind}.png").is_file()
        figures = sorted(p.name for p in (out / "figures").glob(f"{scan}_*_range.png"))
        assert figures == [f"{scan}_{VIEW_IDS[0]:08d}_range.png"]
        cloud = trimesh.load(out / "points" / f"{scan}.ply")
        assert len(cloud.vertices) > 1000
    assert wandb.images == [("test/depth_range", 1), ("test/depth_range", 1)]
    # scan1 was fused as soon as its last view arrived, before scan2 finished (batches of 3 views)
    first_with_scan2_only = next(clouds for scans, clouds in probe.seen if scans == {"scan2"})
    assert first_with_scan2_only == {"scan1"}
    # no DTU ground truth: the clouds are compared with the back-projected GT depth
    metrics = trainer.callback_metrics
    for key in (
        "test/gt_acc",
        "test/gt_comp",
        "test/gt_overall",
        "test/scan1/gt_overall",
        "test/scan2/gt_acc",
    ):
        assert key in metrics
    spacing = scenes["scan1"]["spacing"]
    assert float(metrics["test/gt_acc"]) < 0.2 * spacing
    assert float(metrics["test/gt_comp"]) < spacing
    assert "test/acc" not in metrics
    content = json.loads((out / "pointcloud_metrics.json").read_text())
    assert set(content["scans"]) == {"scan1", "scan2"}
    assert content["mean"]["gt_acc"] == pytest.approx(float(metrics["test/gt_acc"]))
    assert content["fusion"]["preset"] == "cvp" and content["fusion"]["min_views"] == 2
    assert not list(out.rglob("*.tmp"))


def test_dtu_ground_truth_gives_acc_comp_overall(tmp_path: Path) -> None:
    scenes = build_scans()
    gt_root = tmp_path / "dtu_gt"
    for scan, scene in scenes.items():
        write_dtu_gt(gt_root, int(scan.removeprefix("scan")), scene)
    out, trainer, _writer, _ = run_test(
        tmp_path,
        scenes,
        evaluator=DTUEvaluator(gt_root),
        view_files=NO_PREVIEWS,
        batch_size=4,
        export_gipuma=True,
    )
    metrics = trainer.callback_metrics
    per_scan = [float(metrics[f"test/{scan}/overall"]) for scan in scenes]
    assert float(metrics["test/overall"]) == pytest.approx(np.mean(per_scan), rel=1e-6)
    assert float(metrics["test/acc"]) < 0.2 * scenes["scan1"]["spacing"]
    assert "test/gt_acc" not in metrics
    content = json.loads((out / "pointcloud_metrics.json").read_text())
    assert content["scans"]["scan1"]["num_acc"] > 0
    assert content["mean"]["overall"] == pytest.approx(float(metrics["test/overall"]))
    assert not (out / "previews").exists()
    assert len(list((out / "gipuma" / "scan2" / "cams").glob("*.P"))) == len(VIEW_IDS)


def test_missing_dtu_ground_truth_fails_before_testing(tmp_path: Path) -> None:
    scenes = build_scans()
    gt_root = tmp_path / "dtu_gt"
    write_dtu_gt(gt_root, 1, scenes["scan1"])
    with pytest.raises(DataFormatError, match=r"stl002_total\.ply.*scan2.*incomplete"):
        run_test(tmp_path, scenes, evaluator=DTUEvaluator(gt_root))
    assert not (tmp_path / "run" / "depth").exists()


def test_bad_fusion_overrides_are_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown fusion_overrides"):
        DepthMapExport(output_dir=str(tmp_path), fusion_overrides={"reproj": 1.0})
    with pytest.raises(ValueError, match="unknown fusion preset"):
        DepthMapExport(output_dir=str(tmp_path), fusion="colmap")


def test_config_instantiates_the_writer(tmp_path: Path) -> None:
    from hydra.errors import InstantiationException
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    config = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf" / "callbacks" / "test_export.yaml")
    root = OmegaConf.create({"paths": {"output_dir": str(tmp_path)}, "data": {}, "seed": 3, "cb": config})
    writer = instantiate(root.cb.test_export)
    assert isinstance(writer, DepthMapExport)
    dynamic = instantiate(root.cb.test_export, fusion="dynamic", fusion_overrides={"conf_threshold": 0.5})
    assert (
        dynamic.fusion.settings.min_views == tuple(range(2, 11))
        and dynamic.fusion.settings.conf_threshold == 0.5
    )
    with pytest.raises(InstantiationException, match="differ in length"):
        instantiate(root.cb.test_export, fusion="dynamic", fusion_overrides={"min_views": [1, 2, 3]})
    assert writer.output_dir == tmp_path and writer.dtu_gt_root is None and writer.evaluator.seed == 3
    assert writer.fusion.settings.conf_threshold == 0.9


@pytest.mark.slow
def test_two_processes_gather_to_rank_zero(tmp_path: Path) -> None:
    """Under DDP each process sees half of the views; rank 0 still writes and fuses all of them."""
    scenes = build_scans()
    out = tmp_path / "run"
    writer = DepthMapExport(output_dir=str(out), fusion_overrides={"min_views": 2}, view_files=NO_PREVIEWS)
    trainer = L.Trainer(
        accelerator="cpu",
        devices=2,
        strategy="ddp_spawn",
        logger=False,
        callbacks=[writer],
        enable_progress_bar=False,
        enable_model_summary=False,
        default_root_dir=str(tmp_path),
    )
    results = trainer.test(ExactDepthModule(), datamodule=SceneData(scenes, batch_size=2))
    for scan in scenes:
        assert sorted(p.stem for p in (out / "depth" / scan).glob("*.pfm")) == [f"{v:08d}" for v in VIEW_IDS]
        assert (out / "points" / f"{scan}.ply").is_file()
    content = json.loads((out / "pointcloud_metrics.json").read_text())
    assert all(content["scans"][scan]["num_views"] == len(VIEW_IDS) for scan in scenes)
    assert results[0]["test/gt_acc"] == pytest.approx(content["mean"]["gt_acc"])


def test_maps_only_mode_keeps_no_buffers(tmp_path: Path) -> None:
    scenes = build_scans()
    out, trainer, writer, _ = run_test(tmp_path, scenes, fuse_points=False, range_figures_per_scan=0)
    assert len(list((out / "depth").rglob("*.pfm"))) == 2 * len(VIEW_IDS)
    assert not (out / "points").exists() and not (out / "figures").exists()
    assert not (out / "pointcloud_metrics.json").exists()
    assert writer._buffers == {}
    assert [key for key in trainer.callback_metrics if key.startswith("test/")] == ["test/nonfinite_views"]


def test_run_folder_can_be_fused_again(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mscvp_lit.export.__main__ import main as refuse

    scenes = build_scans()
    out, _, _, _ = run_test(tmp_path, scenes, view_files=NO_PREVIEWS, range_figures_per_scan=0)
    assert (out / "cams" / "scan1" / "pair.txt").is_file()
    assert len(list((out / "images" / "scan2").glob("*.jpg"))) == len(VIEW_IDS)
    original = trimesh.load(out / "points" / "scan1.ply")
    assert refuse(["--run-dir", str(out), "--scans", "scan1", "--preset", "cvp", "--min-views", "2"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["num_views"] == len(VIEW_IDS)
    again = trimesh.load(out / "points" / "scan1_cvp_min_views2.ply")
    # same depth maps, cameras and pairs: the same cloud (cameras are stored with 8 decimals)
    assert len(again.vertices) == len(original.vertices) == report["num_points"]
    np.testing.assert_allclose(again.vertices, original.vertices, atol=1e-4)
    strict = refuse(["--run-dir", str(out), "--scans", "scan1", "--preset", "cvp", "--min-views", "5"])
    assert strict == 0
    assert json.loads(capsys.readouterr().out)["num_points"] < report["num_points"]
    # other settings, another file; the same settings again only with --overwrite
    assert (out / "points" / "scan1_cvp_min_views5.ply").is_file()
    assert refuse(["--run-dir", str(out), "--scans", "scan1", "--preset", "cvp", "--min-views", "5"]) == 2
    assert "scan1_cvp_min_views5.ply exist(s)" in capsys.readouterr().err
    assert refuse(["--run-dir", str(out), "--scans", "scan1", "--min-views", "5", "--overwrite"]) == 0
    capsys.readouterr()
    assert refuse(["--run-dir", str(out), "--conf-threshold", "2"]) == 2
    assert "conf_threshold must be in [0, 1], got 2.0" in capsys.readouterr().err
    assert refuse(["--run-dir", str(tmp_path / "nothing")]) == 2
    assert f"--run-dir {tmp_path / 'nothing'} does not exist" in capsys.readouterr().err
    (tmp_path / "not_a_run").mkdir()
    assert refuse(["--run-dir", str(tmp_path / "not_a_run")]) == 2
    assert "no depth maps in this run folder" in capsys.readouterr().err


def test_refusing_names_the_scans_of_the_run_and_warns_of_an_empty_cloud(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from mscvp_lit.export.__main__ import EMPTY_CLOUD_STATUS
    from mscvp_lit.export.__main__ import main as refuse

    out, _, _, _ = run_test(tmp_path, build_scans(), view_files=NO_PREVIEWS, range_figures_per_scan=0)
    assert refuse(["--run-dir", str(out), "--scans", "scan1", "scan99"]) == 2
    err = capsys.readouterr().err
    assert (
        f"--scans scan99: no depth maps of that scan in {out / 'depth'}; the run holds: scan1, scan2" in err
    )
    # 6 views: a pixel cannot have 6 other views agreeing; the cloud is written, empty, and said so
    assert refuse(["--run-dir", str(out), "--scans", "scan1", "--min-views", "6"]) == EMPTY_CLOUD_STATUS == 3
    captured = capsys.readouterr()
    assert json.loads(captured.out)["num_points"] == 0
    assert captured.err.startswith("warning: scan1: the fused cloud has 0 points (--preset cvp, 6 view(s))")
    assert "min_views=6 other views agree" in captured.err and "pass --min-views 5" in captured.err
    # enough views but no confidence passes: the confidence option is named
    assert refuse(["--run-dir", str(out), "--scans", "scan1", "--conf-threshold", "1", "--overwrite"]) == 3
    err = capsys.readouterr().err
    assert "likely a low confidence" in err and "--conf-threshold 0.5" in err
    help_text = export_help()
    assert "exit status: 0 when every cloud has points; 3 when a cloud has 0 points" in help_text


def export_help() -> str:
    """``python -m mscvp_lit.export --help``, as argparse prints it."""
    import contextlib
    import io

    from mscvp_lit.export.__main__ import main as refuse

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer), pytest.raises(SystemExit):
        refuse(["--help"])
    return " ".join(buffer.getvalue().split())


def test_an_empty_cloud_names_the_test_batch_limit_that_cut_its_views(tmp_path: Path) -> None:
    """Two of scan1's six views tested (limit_test_batches=2, one view a batch) against min_views=2:
    the summary's advice is the batch limit, not the views per sample (data.test_views)."""
    from mscvp_lit.app.run_summary import cloud_warnings

    with pytest.warns(
        UserWarning,
        match=r"scan1: fusing without views \[4, 7, 8, 9\] \(not in the test output; trainer\.limit_test_batches=2 ",
    ):
        _, _, writer, _ = run_test(
            tmp_path,
            build_scans(),
            batch_size=1,
            limit_test_batches=2,
            view_files=NO_PREVIEWS,
            range_figures_per_scan=0,
        )
    assert list(writer.scan_metrics) == ["scan1"]  # scan2 was never reached
    assert (writer.scan_metrics["scan1"]["num_views"], writer.scan_metrics["scan1"]["num_points"]) == (2, 0)
    assert writer.untested_views == {"scan1": VIEW_IDS[2:]}
    assert (writer.test_batch_limit, writer.test_batch_size) == (2, 1)
    (warning,) = cloud_warnings([writer])
    assert warning.startswith("points/scan1.ply has 0 points")
    assert "trainer.limit_test_batches=2 left 4 of the scan's 6 views untested" in warning
    assert (
        "min_views=2 other tested views agree: test at least 3 views, e.g. trainer.limit_test_batches=3"
        in (warning)
    )
    assert "data.test_views" not in warning


def test_evaluator_is_chosen_in_config(tmp_path: Path) -> None:
    scenes = build_scans()
    out, trainer, writer, _ = run_test(
        tmp_path / "none", scenes, evaluator="none", view_files=NO_PREVIEWS, range_figures_per_scan=0
    )
    assert writer.evaluator is None and (out / "points" / "scan1.ply").is_file()
    content = json.loads((out / "pointcloud_metrics.json").read_text())
    # the cloud's size and density only (no metric without an evaluator)
    density = {"points_per_view", "fused_pixel_share", "confident_pixel_share"}
    assert set(content["scans"]["scan1"]) == {"num_views", "num_points", *density} and content["mean"] == {}
    # no point-cloud metric; only the count of views with non-finite depth
    assert [key for key in trainer.callback_metrics if key.startswith("test/")] == ["test/nonfinite_views"]
    # scans named like DTU scans but no DTU ground truth: fused, not evaluated
    with pytest.warns(UserWarning, match="evaluator dtu without dtu_gt_root"):
        out, trainer, _, _ = run_test(tmp_path / "dtu", scenes, evaluator="dtu", view_files=NO_PREVIEWS)
    assert set(json.loads((out / "pointcloud_metrics.json").read_text())["scans"]["scan2"]) == {
        "num_views",
        "num_points",
        *density,
    }
    with pytest.raises(ValueError, match="unknown point-cloud evaluator 'dtu_gt'"):
        make_evaluator("dtu_gt")


def test_dtu_evaluator_needs_dtu_scans(tmp_path: Path) -> None:
    from mscvp_lit.errors import ConfigError
    from mscvp_lit.export import DTUEvaluator

    (tmp_path / "gt").mkdir()
    with pytest.raises(ConfigError, match=r"not a DTU scan name: 'hololens000'.*gt_depth or none"):
        DTUEvaluator(tmp_path / "gt").check(["hololens000"])


def test_dataset_without_the_export_interface_is_refused(tmp_path: Path) -> None:
    from mscvp_lit.errors import ConfigError

    class NoViews(SceneDataset):
        reference_views = None  # type: ignore[assignment]

    data = SceneData(build_scans())
    data.test_dataset = NoViews(build_scans())
    trainer = L.Trainer(
        accelerator="cpu",
        logger=False,
        callbacks=[DepthMapExport(output_dir=str(tmp_path / "run"))],
        enable_progress_bar=False,
        enable_model_summary=False,
        default_root_dir=str(tmp_path),
    )
    with pytest.raises(ConfigError, match=r"NoViews lacks reference_views\(scan\)"):
        trainer.test(ExactDepthModule(), datamodule=data)
    assert not (tmp_path / "run" / "depth").exists()


def test_test_loop_and_run_folder_give_the_same_scan(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The scan structure the test loop fuses equals the one read back from the run folder."""
    import mscvp_lit.callbacks.depth_export as depth_export
    from mscvp_lit.export import fuse_and_evaluate, load_run_scan

    fused = {}

    def spy(scan, *args, **kwargs):
        fused[scan.scan] = scan
        return fuse_and_evaluate(scan, *args, **kwargs)

    monkeypatch.setattr(depth_export, "fuse_and_evaluate", spy)
    out, _, _, _ = run_test(tmp_path, build_scans(), view_files=NO_PREVIEWS, range_figures_per_scan=0)
    for name, live in fused.items():
        again = load_run_scan(out, name)
        assert again.views == live.views == VIEW_IDS and again.sources == live.sources
        np.testing.assert_array_equal(again.depths, live.depths)
        np.testing.assert_array_equal(again.confidences, live.confidences)
        np.testing.assert_allclose(again.intrinsics, live.intrinsics, atol=1e-6)
        np.testing.assert_allclose(again.extrinsics, live.extrinsics, atol=1e-6)
        assert again.images is not None and again.images.shape == live.images.shape
        assert live.depth_gt is not None and again.depth_gt is None  # GT depth stays in the test loop


def test_each_data_config_names_its_evaluator() -> None:
    from hydra import compose, initialize_config_dir

    from mscvp_lit.config.compose import config_dir

    expected = {"synthetic": "dtu", "dtu": "dtu", "blendedmvs": "gt_depth", "mvsnet_folder": "gt_depth"}
    for data, evaluator in expected.items():
        with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
            cfg = compose("main", overrides=[f"data={data}"])
        assert cfg.callbacks.test_export.evaluator.name == evaluator, data
    assert cfg.callbacks.test_export.evaluator.dtu_gt_root is None  # data.dtu_gt_root, the one route


def test_the_evaluator_and_the_view_files_are_built_by_hydra(tmp_path: Path) -> None:
    from hydra.utils import instantiate

    from helpers import compose_app

    default = instantiate(compose_app([], tmp_path).callbacks.test_export)
    assert isinstance(default.evaluator, DTUEvaluator) and default.evaluator.root is not None
    assert default.view_files == ViewFiles()
    overrides = ["callbacks.test_export.evaluator=none", "callbacks.test_export.view_files.previews=false"]
    writer = instantiate(compose_app(overrides, tmp_path).callbacks.test_export)
    assert writer.evaluator is None and writer.view_files == NO_PREVIEWS
    nested = [
        "callbacks.test_export.evaluator.name=gt_depth",
        "callbacks.test_export.evaluator.gt_max_points=7",
    ]
    writer = instantiate(compose_app(nested, tmp_path).callbacks.test_export)
    assert writer.evaluator == GTDepthEvaluator(max_points=7, max_dist=None, seed=writer.evaluator.seed)


class NonFiniteViewModule(ExactDepthModule):
    """Exact depth, but NaN in the given rows of the given (scan, view) references; unseen fractions."""

    def __init__(self, bad: dict[tuple[str, int], slice], unseen: dict[tuple[str, int], float]) -> None:
        super().__init__()
        self.bad = bad
        self.unseen = unseen

    def test_step(self, batch: dict[str, Any], batch_idx: int) -> dict[str, Any]:
        output = super().test_step(batch, batch_idx)
        depth = output["depth"].clone()
        keys = list(zip(batch["scan"], batch["view_ids"][:, 0].tolist(), strict=True))
        for b, key in enumerate(keys):
            if key in self.bad:
                depth[b, self.bad[key]] = torch.nan
        output["depth"] = depth
        output["unseen_fraction"] = torch.tensor([self.unseen.get(key, 0.0) for key in keys])
        return output


def test_a_nonfinite_view_is_named_zeroed_and_left_out_of_fusion(tmp_path: Path) -> None:
    scenes = build_scans()
    bad = {("scan1", 4): slice(None), ("scan1", 7): slice(5, 6)}
    bad.update({("scan2", view): slice(None) for view in VIEW_IDS})  # scan2: no usable view at all
    module = NonFiniteViewModule(bad, unseen={("scan1", 3): 0.75, ("scan1", 8): 0.25})
    with pytest.warns(UserWarning) as caught:
        out, trainer, _writer, _probe = run_test(tmp_path, scenes, module=module)
    messages = [str(w.message) for w in caught]
    pixels = 48 * 64

    def warned(text: str) -> bool:
        return any(text in m for m in messages)

    assert warned(f"scan1 view 00000004: {pixels} of {pixels} depth pixels (100.0 %) were NaN or inf")
    assert warned("scan1 view 00000007: 64 of 3072 depth pixels (2.1 %) were NaN or inf; written as 0")
    assert warned("left out of fusion") and warned("scan2: no usable view to fuse")
    assert warned("scan1 view 00000003: no source view sees 75.0 % of the depth map")
    assert not warned("scan1 view 00000008: no source")
    # written with the non-finite pixels 0 (invalid), the rest untouched
    np.testing.assert_array_equal(read_pfm(out / "depth" / "scan1" / "00000004.pfm"), 0.0)
    depth7 = read_pfm(out / "depth" / "scan1" / "00000007.pfm")
    expected = scenes["scan1"]["depths"][VIEW_IDS.index(7)].copy()
    expected[5] = 0.0
    np.testing.assert_array_equal(depth7, expected)
    assert (read_pfm(out / "confidence" / "scan1" / "00000007.pfm")[5] == 0).all()
    # scan1 is fused from its four usable views; scan2 has none and gets no cloud; the metrics are written
    assert (out / "points" / "scan1.ply").is_file() and not (out / "points" / "scan2.ply").exists()
    content = json.loads((out / "pointcloud_metrics.json").read_text())
    assert content["scans"]["scan1"]["num_views"] == 4 and content["scans"]["scan2"]["num_views"] == 0
    assert content["views"]["scan1"]["nonfinite_views"] == [4, 7]
    assert content["views"]["scan2"]["nonfinite_views"] == VIEW_IDS
    assert content["views"]["scan1"]["unseen_fraction"]["3"] == 0.75
    metrics = trainer.callback_metrics
    assert float(metrics["test/nonfinite_views"]) == 2 + len(VIEW_IDS)
    assert math.isfinite(float(metrics["test/gt_acc"])) and "test/scan2/gt_acc" not in metrics
    assert float(metrics["test/scan1/unseen_fraction"]) == pytest.approx((0.75 + 0.25) / len(VIEW_IDS))
