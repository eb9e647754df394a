"""DTU point-cloud metrics: brute-force agreement, masks, plane, thinning, loaders and the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.io
import trimesh

from helpers import SUBPROCESS_TIMEOUT_S
from mscvp_lit.evaluation import (
    ObservationMask,
    evaluate,
    load_dtu_gt,
    load_obs_mask,
    load_plane,
    thin_points,
)
from mscvp_lit.evaluation.dtu import in_observation_mask, main
from mscvp_lit.evaluation.dtu_io import dtu_gt_paths


def full_mask(low: float, high: float, res: float = 1.0) -> ObservationMask:
    """An all-true mask covering [low, high]^3."""
    n = int(np.ceil((high - low) / res)) + 2
    return ObservationMask(
        mask=np.ones((n, n, n), bool), bb=np.array([[low] * 3, [high] * 3], float), res=res
    )


PLANE_BELOW = np.array([0.0, 0.0, 1.0, 1000.0])  # z > -1000: everything is above


def brute_force(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    return np.sqrt(((source[:, None, :] - target[None, :, :]) ** 2).sum(-1)).min(1)


def sequential_thinning(points: np.ndarray, min_dist: float, seed: int) -> np.ndarray:
    """The greedy pass of reducePts_haa written out point by point."""
    order = np.random.default_rng(seed).permutation(len(points))
    keep = np.ones(len(points), bool)
    for i in order:
        if keep[i]:
            close = np.linalg.norm(points - points[i], axis=1) <= min_dist
            keep[close] = False
            keep[i] = True
    return keep


def plane_patch(spacing: float, size: float = 20.0, offset: float = 0.0) -> np.ndarray:
    """A regular grid of points on z = 0 over [0, size]^2 (shifted by ``offset`` in x and y)."""
    axis = np.arange(0.0, size, spacing) + offset
    x, y = np.meshgrid(axis, axis)
    return np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_brute_force_nearest_neighbours(seed: int) -> None:
    rng = np.random.default_rng(seed)
    data = rng.uniform(0, 30, (400, 3))
    stl = rng.uniform(0, 30, (300, 3))
    result = evaluate(data, stl, full_mask(-1, 31), PLANE_BELOW, thin=0.0, max_dist=3.0)
    d_data, d_stl = brute_force(data, stl), brute_force(stl, data)
    assert result["acc"] == pytest.approx(d_data[d_data < 3.0].mean(), rel=1e-12)
    assert result["comp"] == pytest.approx(d_stl[d_stl < 3.0].mean(), rel=1e-12)
    assert result["overall"] == pytest.approx((result["acc"] + result["comp"]) / 2, rel=1e-12)
    assert result["num_acc"] == int((d_data < 3.0).sum()) < len(data)


def test_thinning_equals_the_sequential_greedy_pass() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(0, 2, (1500, 3))
    for seed in (0, 5):
        fast = thin_points(points, 0.15, seed=seed, chunk=400)
        np.testing.assert_array_equal(fast, sequential_thinning(points, 0.15, seed))
    kept = points[fast]
    pairwise = np.linalg.norm(kept[:, None] - kept[None], axis=-1)
    np.fill_diagonal(pairwise, np.inf)
    assert pairwise.min() > 0.15
    assert brute_force(points[~fast], kept).max() <= 0.15
    # the evaluation thins the reconstruction before measuring it
    result = evaluate(points, points, full_mask(-1, 3), PLANE_BELOW, thin=0.15, seed=5)
    assert result["num_thinned"] == int(fast.sum())


def test_shift_raises_accuracy_by_the_shift() -> None:
    stl = plane_patch(0.05)
    data = plane_patch(0.2, offset=0.013)
    mask = full_mask(-5, 25)
    base = evaluate(data, stl, mask, PLANE_BELOW)
    assert base["acc"] < 0.05
    for shift in (0.5, 1.5):
        shifted = evaluate(data + np.array([0, 0, shift]), stl, mask, PLANE_BELOW)
        # in-plane offsets add in quadrature, so the shifted accuracy is the shift itself
        assert shifted["acc"] == pytest.approx(shift, abs=0.01)
        assert shifted["acc"] - base["acc"] == pytest.approx(shift, abs=0.05)


def test_points_outside_the_observation_mask_do_not_count() -> None:
    stl = plane_patch(0.1)
    data = plane_patch(0.2, offset=0.05)
    outliers = data[:500] + np.array([0, 0, 5.0])
    mask = full_mask(-5, 25)
    base = evaluate(data, stl, mask, PLANE_BELOW)
    with_outliers = evaluate(np.r_[data, outliers], stl, mask, PLANE_BELOW)
    assert with_outliers["acc"] > base["acc"] + 0.1  # they count while the mask is true
    blocked = mask.mask.copy()
    index = np.round((outliers - mask.bb[0]) / mask.res).astype(int)
    blocked[index[:, 0], index[:, 1], index[:, 2]] = False
    assert not in_observation_mask(np.r_[data[:1], outliers], ObservationMask(blocked, mask.bb, mask.res))[
        1:
    ].any()
    masked = evaluate(np.r_[data, outliers], stl, ObservationMask(blocked, mask.bb, mask.res), PLANE_BELOW)
    # masking a few voxels also drops the in-plane points inside them, so compare over the same points
    kept = in_observation_mask(data, ObservationMask(blocked, mask.bb, mask.res))
    reference = evaluate(data[kept], stl, mask, PLANE_BELOW)
    assert masked["acc"] == pytest.approx(reference["acc"], rel=1e-12)
    # points outside the grid (or the mask's bounding box) are ignored too
    far = evaluate(np.r_[data, data[:100] + np.array([0, 0, -10])], stl, full_mask(-1, 21), PLANE_BELOW)
    assert far["acc"] == pytest.approx(evaluate(data, stl, full_mask(-1, 21), PLANE_BELOW)["acc"], rel=1e-12)


def test_reference_points_below_the_plane_do_not_count() -> None:
    data = plane_patch(0.2)
    stl = plane_patch(0.1)
    below = stl + np.array([0, 0, -5.0])
    mask = full_mask(-10, 25)
    plane = np.array([0.0, 0.0, 1.0, 1.0])  # z > -1
    base = evaluate(data, stl, mask, plane)
    counted = evaluate(data, np.r_[stl, below], mask, PLANE_BELOW)
    ignored = evaluate(data, np.r_[stl, below], mask, plane)
    assert counted["comp"] > base["comp"] + 1.0
    assert ignored["comp"] == pytest.approx(base["comp"], rel=1e-12)
    assert ignored["num_comp"] == base["num_comp"] == len(stl)


def test_max_dist_and_voxel_rounding_follow_matlab() -> None:
    stl = np.zeros((1, 3))
    mask = full_mask(0, 10)
    result = evaluate(
        np.array([[0.0, 0.0, 19.9], [0.0, 0.0, 25.0]]), stl, full_mask(-30, 30), PLANE_BELOW, thin=0
    )
    assert result["acc"] == pytest.approx(19.9) and result["num_acc"] == 1
    # MATLAB round(x / Res + 1) rounds halves away from zero: half a voxel below BB_min is voxel 0
    tie = np.array([[-0.5, 0.2, 0.2], [-0.51, 0.2, 0.2]])
    assert in_observation_mask(tie, mask).tolist() == [True, False]
    # the official search covers BB_min + 60 mm blocks: a point past the last block never counts,
    # even inside the mask grid and close to a reference point
    big = full_mask(0, 130)  # 3 blocks of 60 mm: x in [0, 180)
    near = np.array([[179.0, 5.0, 5.0]])
    beyond = np.array([[181.0, 5.0, 5.0]])
    stl_far = np.array([[180.0, 5.0, 5.0]])
    wide = ObservationMask(np.ones((200, 200, 200), bool), big.bb, 1.0)
    assert evaluate(near, stl_far, wide, PLANE_BELOW, thin=0)["num_acc"] == 1
    assert evaluate(beyond, stl_far, wide, PLANE_BELOW, thin=0)["num_acc"] == 0


@pytest.mark.slow
def test_speed_for_three_million_points() -> None:
    """3M reconstruction points against 2M reference points within 30 s on 2 cores, measured as process
    CPU time (<= 60 core-seconds) so that other load on the machine does not decide the outcome."""
    rng = np.random.default_rng(0)
    data = rng.uniform(0, 1, (3_000_000, 3)) * [400, 400, 2]
    stl = rng.uniform(0, 1, (2_000_000, 3)) * [400, 400, 2]
    start = time.process_time()
    result = evaluate(data, stl, full_mask(-1, 401, res=4.0), PLANE_BELOW)
    cpu_seconds = time.process_time() - start
    assert np.isfinite(result["overall"]) and result["num_thinned"] < len(data)
    assert cpu_seconds < 60.0, f"3M-point evaluation used {cpu_seconds:.1f} CPU seconds"


def write_gt(root: Path, scan: int, stl: np.ndarray, mask: ObservationMask, plane: np.ndarray) -> None:
    paths = dtu_gt_paths(root, scan)
    for path in paths.values():
        path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.PointCloud(stl).export(paths["stl"])
    scipy.io.savemat(
        paths["obs_mask"],
        {"ObsMask": mask.mask.astype(np.uint8), "BB": mask.bb, "Res": np.array([[mask.res]])},
    )
    scipy.io.savemat(paths["plane"], {"P": plane.reshape(4, 1)})


def test_loaders_read_the_dtu_files_and_name_bad_ones(tmp_path: Path) -> None:
    stl = plane_patch(0.5)
    mask = full_mask(-5, 25)
    write_gt(tmp_path, 7, stl, mask, np.array([0, 0, 1.0, 1.0]))
    loaded_stl, loaded_mask, plane = load_dtu_gt(tmp_path, "scan7")
    np.testing.assert_allclose(loaded_stl, stl)
    np.testing.assert_array_equal(loaded_mask.mask, mask.mask)
    np.testing.assert_array_equal(loaded_mask.bb, mask.bb)
    assert loaded_mask.res == 1.0 and plane.tolist() == [0, 0, 1.0, 1.0]
    broken = tmp_path / "ObsMask" / "ObsMask8_10.mat"
    scipy.io.savemat(broken, {"ObsMask": mask.mask, "Res": np.array([[1.0]])})
    with pytest.raises(ValueError, match=r"ObsMask8_10\.mat.*BB"):
        load_obs_mask(broken)
    with pytest.raises(ValueError, match=r"Plane9\.mat.*'P'"):
        scipy.io.savemat(tmp_path / "ObsMask" / "Plane9.mat", {"Q": np.zeros((4, 1))})
        load_plane(tmp_path / "ObsMask" / "Plane9.mat")
    with pytest.raises(FileNotFoundError, match=r"stl010_total\.ply"):
        load_dtu_gt(tmp_path, 10)


def test_cli_prints_the_metrics(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stl = plane_patch(0.1)
    mask = full_mask(-5, 25)
    write_gt(tmp_path / "gt", 24, stl, mask, np.array([0, 0, 1.0, 1.0]))
    data = plane_patch(0.25, offset=0.05) + np.array([0, 0, 0.3])
    ply = tmp_path / "scan24.ply"
    trimesh.PointCloud(data).export(ply)
    assert main(["--ply", str(ply), "--dtu-gt", str(tmp_path / "gt"), "--scan", "24"]) == 0
    printed = json.loads(capsys.readouterr().out)
    expected = evaluate(data, stl, mask, np.array([0, 0, 1.0, 1.0]))
    assert printed["acc"] == pytest.approx(expected["acc"]) and printed["acc"] == pytest.approx(0.3, abs=0.01)
    assert printed["comp"] == pytest.approx(expected["comp"])
    assert main(["--ply", str(ply), "--dtu-gt", str(tmp_path / "missing"), "--scan", "24"]) == 2
    assert "stl024_total.ply" in capsys.readouterr().err


def test_cli_prints_valid_json_when_nothing_counts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_gt(tmp_path / "gt", 24, plane_patch(0.5), full_mask(-5, 25), np.array([0, 0, 1.0, 1.0]))
    ply = tmp_path / "far.ply"
    trimesh.PointCloud(plane_patch(0.5) + np.array([0, 0, 500.0])).export(ply)
    assert main(["--ply", str(ply), "--dtu-gt", str(tmp_path / "gt"), "--scan", "24"]) == 0
    out = capsys.readouterr().out
    printed = json.loads(out, parse_constant=lambda name: pytest.fail(f"{name} in the JSON"))
    assert printed["acc"] is None and printed["overall"] is None and printed["num_acc"] == 0
    with pytest.raises(SystemExit):
        main(["--ply", str(ply), "--dtu-gt", str(tmp_path / "gt"), "--scan", "24", "--max-dist", "0"])


def test_cli_module_runs_without_a_runtime_warning() -> None:
    result = subprocess.run(
        [sys.executable, "-W", "error::RuntimeWarning", "-m", "mscvp_lit.evaluation.dtu", "--help"],
        capture_output=True,
        text=True,
        timeout=SUBPROCESS_TIMEOUT_S,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-2000:]
