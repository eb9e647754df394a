"""`debug=smoke` through the CLI on the real samples in ../shared/data, one run per layout (BlendedMVS,
DTU evaluation, generic MVSNet folder), the BlendedMVS experiment on synthetic scenes in its layout, and a
fit stopped by a pixel error that leaves its progress. Each run takes a minute or two on a CPU."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from helpers import SHARED, read_metrics, run_cli
from mscvp_lit.formats import write_pfm

pytestmark = pytest.mark.slow

HOLOLENS = SHARED / "data" / "hololens_mini"
DTU_SCAN24 = SHARED / "data" / "dtu_scan24_mini"


def needs(folder: Path) -> None:
    if not folder.is_dir():
        pytest.skip(f"{folder} not present")


def assert_ok(result, run_dir: Path) -> dict:
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    metrics = read_metrics(run_dir)
    assert metrics["status"] == "ok"
    return metrics


def mvsnet_folder(tmp_path: Path) -> Path:
    """The HoloLens scan as a generic MVSNet scene folder (images/, cams/, pair.txt, depths/), linked."""
    source, scene = HOLOLENS / "hololens000", tmp_path / "scenes" / "hololens000"
    for sub, name in (("blended_images", "images"), ("cams", "cams"), ("rendered_depth_maps", "depths")):
        (scene / name).mkdir(parents=True)
        for path in (source / sub).iterdir():
            if path.name != "pair.txt":
                os.symlink(path, scene / name / path.name)
    os.symlink(source / "cams" / "pair.txt", scene / "pair.txt")
    return scene.parent


def test_blendedmvs_layout_on_hololens(tmp_path: Path) -> None:
    needs(HOLOLENS)
    args = ("data=blendedmvs", f"data.root={HOLOLENS}", "debug=smoke", "data.test_views=4")
    metrics = assert_ok(run_cli(*args, f"hydra.run.dir={tmp_path}"), tmp_path)
    assert metrics["metrics"]["val/mae"] is not None and metrics["metrics"]["test/mae"] is not None
    assert len(list((tmp_path / "depth" / "hololens000").glob("*.pfm"))) == 4  # limit_test_batches
    assert metrics["global_step"] == 4


def test_dtu_evaluation_layout_on_scan24(tmp_path: Path) -> None:
    needs(DTU_SCAN24)
    args = ("data=dtu", f"data.root={DTU_SCAN24}", "data.test_scans=[24]", "train=false", "debug=smoke")
    assert_ok(run_cli(*args, f"hydra.run.dir={tmp_path}"), tmp_path)
    depths = sorted((tmp_path / "depth" / "scan24").glob("*.pfm"))
    # the first 4 reference views (debug=smoke's limit_test_batches), ids from pair.txt
    assert [p.stem for p in depths] == ["00000000", "00000001", "00000002", "00000008"]
    assert (tmp_path / "points" / "scan24.ply").is_file()


def test_mvsnet_folder_layout(tmp_path: Path) -> None:
    needs(HOLOLENS)
    root = mvsnet_folder(tmp_path)
    run_dir = tmp_path / "run"
    args = ("data=mvsnet_folder", f"data.root={root}", "debug=smoke", "data.test_views=4")
    metrics = assert_ok(run_cli(*args, f"hydra.run.dir={run_dir}"), run_dir)
    assert metrics["metrics"]["test/mae"] is not None and (run_dir / "checkpoints" / "last.ckpt").is_file()


def test_blendedmvs_experiment_smoke_runs_the_blendedmvs_layout(tmp_path: Path) -> None:
    metrics = assert_ok(
        run_cli("experiment=main_blendedmvs", "debug=smoke", f"hydra.run.dir={tmp_path}"), tmp_path
    )
    assert metrics["experiment"] == "main_blendedmvs"
    resolved = (tmp_path / "config_resolved.yaml").read_text()
    assert "layout: blendedmvs" in resolved and "_blendedmvs/dtu_gt" in resolved


def test_pixel_error_during_fit_stops_with_the_progress_saved(tmp_path: Path) -> None:
    """validate=quick reads only headers before training; a NaN depth map stops the fit when loaded."""
    needs(HOLOLENS)
    root = mvsnet_folder(tmp_path)
    depths = root / "hololens000" / "depths"
    for path in depths.iterdir():
        path.unlink()
        write_pfm(path, np.full((256, 384), np.nan, np.float32))
    run_dir = tmp_path / "run"
    args = ("data=mvsnet_folder", f"data.root={root}", "debug=smoke", "data.validate=quick", "test=false")
    result = run_cli(*args, f"hydra.run.dir={run_dir}")
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.startswith("mscvp_lit: error:")]
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr[-4000:]
    assert f"{depths}/" in lines[0] and "NaN/inf" in lines[0] and "data.on_bad_sample=skip" in lines[0]
    saved = run_dir / "checkpoints" / "on_exception.ckpt"
    assert saved.is_file() and f"resume with ckpt_path={saved}" in lines[0]
    assert json.loads((run_dir / "metrics.json").read_text())["status"] == "failed"
