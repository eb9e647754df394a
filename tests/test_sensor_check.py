"""``mscvp_lit.evaluation.sensor``: a reconstruction in another similarity frame scored against sensor frames."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mscvp_lit.errors import DataFormatError
from mscvp_lit.evaluation.sensor import (
    back_project,
    check_reconstruction,
    main,
    similarity_align,
    similarity_from_cameras,
)
from mscvp_lit.formats import write_pfm, write_ply
from mscvp_lit.formats.cameras import CameraFile, write_cam_file

K = np.array([[60.0, 0, 31.5], [0, 60.0, 23.5], [0, 0, 1]])
SCALE = 0.01  # reconstruction unit per sensor unit (COLMAP's arbitrary scale)


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    skew = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * skew + (1 - np.cos(angle)) * skew @ skew


def extrinsic(rot: np.ndarray, centre: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = -rot @ centre
    return out


def write_capture(root: Path, depth_error: float) -> None:
    """Three sensor frames of the plane z = 1000 and their reconstruction in a rotated, scaled, shifted frame
    whose depth maps are off by ``depth_error`` sensor units; the cloud is the reconstruction's pixels."""
    frame_rot, frame_shift = rotation(np.array([1.0, 2.0, 0.5]), 0.7), np.array([3.0, -1.0, 2.0])
    names = [f"{k:08d}.jpg" for k in range(3)]
    (root / "scan" / "cams").mkdir(parents=True)
    (root / "scan" / "rendered_depth_maps").mkdir()
    (root / "out" / "scene" / "cams").mkdir(parents=True)
    (root / "out" / "run" / "depth" / "scene").mkdir(parents=True)
    (root / "out" / "scene" / "source_images.txt").write_text("\n".join(names) + "\n")
    cloud = []
    for k, name in enumerate(names):
        sensor_rot, sensor_centre = (
            rotation(np.array([0.0, 1.0, 0.0]), 0.05 * k),
            np.array([40.0 * k, 10.0 * k * k, 5.0 * k]),
        )
        sensor_ext = extrinsic(sensor_rot, sensor_centre)
        # plane depth seen from this camera: z_cam for world z = 1000 along each pixel's ray
        v, u = np.mgrid[0:48, 0:64]
        rays = sensor_rot.T @ (np.linalg.inv(K) @ np.stack([u.ravel(), v.ravel(), np.ones(u.size)]))
        depth = ((1000.0 - sensor_centre[2]) / rays[2]).reshape(48, 64).astype(np.float32)
        write_cam_file(
            root / "scan" / "cams" / f"{Path(name).stem}_cam.txt", CameraFile(sensor_ext, K, 900.0, 1.0)
        )
        write_pfm(root / "scan" / "rendered_depth_maps" / f"{Path(name).stem}.pfm", depth)
        # the same camera in the reconstruction's frame: x_rec = SCALE * frame_rot @ x_sensor + frame_shift
        rec_ext = extrinsic(sensor_rot @ frame_rot.T, SCALE * frame_rot @ sensor_centre + frame_shift)
        rec_depth = (SCALE * (depth + depth_error)).astype(np.float32)
        write_cam_file(
            root / "out" / "scene" / "cams" / f"{k:08d}_cam.txt", CameraFile(rec_ext, K, 9.0, 0.01)
        )
        write_pfm(root / "out" / "run" / "depth" / "scene" / f"{k:08d}.pfm", rec_depth)
        cloud.append(back_project(rec_depth, K, rec_ext))
    points = np.concatenate(cloud)
    write_ply(root / "out" / "run" / "points" / "scene.ply", points, np.zeros((len(points), 3), np.uint8))


def test_similarity_align_recovers_a_known_similarity() -> None:
    rng = np.random.default_rng(0)
    source = rng.normal(size=(10, 3))
    rot = rotation(np.array([0.3, -1.0, 0.2]), 1.1)
    target = 2.5 * source @ rot.T + np.array([1.0, 2.0, 3.0])
    scale, found, shift = similarity_align(source, target)
    assert scale == pytest.approx(2.5) and np.allclose(found, rot) and np.allclose(shift, [1, 2, 3])


def test_similarity_from_cameras_holds_for_a_straight_path() -> None:
    """Centres on one line leave the roll about it open; the cameras' orientations fix it."""
    frame_rot, frame_shift = rotation(np.array([0.2, 1.0, -0.4]), 0.9), np.array([5.0, 1.0, -2.0])
    sensor, rec = [], []
    for k in range(6):
        rot, centre = rotation(np.array([0.0, 1.0, 0.1]), 0.04 * k), np.array([30.0 * k, 0.0, 0.0])
        sensor.append(extrinsic(rot, centre))
        rec.append(extrinsic(rot @ frame_rot.T, SCALE * frame_rot @ centre + frame_shift))
    scale, found, shift = similarity_from_cameras(rec, sensor)
    assert scale == pytest.approx(1 / SCALE) and np.allclose(found, frame_rot.T, atol=1e-9)
    assert np.allclose(shift, -frame_rot.T @ frame_shift / SCALE)


@pytest.mark.parametrize("depth_error", [0.0, 20.0])
def test_depth_error_and_cloud_distance_come_out_in_sensor_units(tmp_path: Path, depth_error: float) -> None:
    write_capture(tmp_path, depth_error)
    result = check_reconstruction(tmp_path / "out", tmp_path / "scan", near=10.0)
    assert result.views == 3
    assert result.alignment_scale == pytest.approx(1 / SCALE)
    assert result.depth_mae == pytest.approx(depth_error, abs=0.05 + 0.05 * depth_error)
    (cloud,) = result.clouds
    assert cloud.points == 3 * 48 * 64 and cloud.fused_pixel_share == pytest.approx(1.0)
    assert cloud.points_per_view == pytest.approx(48 * 64)
    # a point moved along its ray by e lies e cos(ray angle) off the plane (rays within 34 deg of its normal);
    # the surface is sampled about 17 units apart, so the nearest sample adds at most half of that in the plane
    assert cloud.median_distance is not None
    if depth_error == 0:
        # depth maps and the PLY hold float32: about 1e-4 of rounding at a depth of 1000
        assert cloud.median_distance < 1e-2 and cloud.share_near == 1.0
    else:
        assert 0.8 * depth_error <= cloud.median_distance <= 1.2 * depth_error
        assert cloud.share_near == 0.0


def test_a_missing_sensor_frame_is_named_and_the_cli_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_capture(tmp_path, 0.0)
    (tmp_path / "scan" / "rendered_depth_maps" / "00000001.pfm").unlink()
    with pytest.raises(DataFormatError, match=r"00000001\.pfm: missing"):
        check_reconstruction(tmp_path / "out", tmp_path / "scan")
    assert main(["--out", str(tmp_path / "out"), "--scan", str(tmp_path / "scan")]) == 2
    assert "00000001.pfm" in capsys.readouterr().err


def test_cli_writes_the_json_it_prints(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_capture(tmp_path, 0.0)
    target = tmp_path / "check.json"
    assert (
        main(["--out", str(tmp_path / "out"), "--scan", str(tmp_path / "scan"), "--json", str(target)]) == 0
    )
    assert json.loads(capsys.readouterr().out) == json.loads(target.read_text())
    assert json.loads(target.read_text())["clouds"][0]["points"] == 3 * 48 * 64
