"""PFM, MVSNet camera, pair.txt, image and scan-list readers and writers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats import (
    CameraFile,
    atomic_open,
    read_cam_file,
    read_image,
    read_image_size,
    read_pair_file,
    read_pfm,
    read_pfm_header,
    read_scan_list,
    write_cam_file,
    write_image,
    write_pair_file,
    write_pfm,
    write_scan_list,
)

RNG = np.random.default_rng(0)


def _camera(depth_line: str = "425.0 2.5") -> str:
    return (
        "extrinsic\n1 0 0 10\n0 1 0 -20\n0 0 1 30\n0 0 0 1\n\n"
        "intrinsic\n361.5 0 82.9\n0 360.4 66.3\n0 0 1\n\n" + depth_line + "\n"
    )


# --------------------------------------------------------------------------------------------- PFM


@pytest.mark.parametrize("little_endian", [True, False])
@pytest.mark.parametrize("shape", [(5, 7), (4, 6, 3)])
def test_pfm_round_trip(tmp_path: Path, little_endian: bool, shape: tuple[int, ...]) -> None:
    data = RNG.normal(size=shape).astype(np.float32)
    path = tmp_path / "x.pfm"
    write_pfm(path, data, little_endian=little_endian)
    back = read_pfm(path)
    assert back.dtype == np.float32 and back.shape == shape
    np.testing.assert_array_equal(back, data)
    assert read_pfm_header(path) == (shape[0], shape[1], 1 if len(shape) == 2 else 3)


def test_pfm_layout_is_standard(tmp_path: Path) -> None:
    """Header 'Pf', 'W H', negative scale for little endian, first stored row = bottom image row."""
    data = np.arange(12, dtype=np.float32).reshape(3, 4)
    path = tmp_path / "d.pfm"
    write_pfm(path, data)
    raw = path.read_bytes()
    header, rest = raw.split(b"\n", 3)[:3], raw.split(b"\n", 3)[3]
    assert header == [b"Pf", b"4 3", b"-1.0"]
    first_row = np.frombuffer(rest[:16], dtype="<f4")
    np.testing.assert_array_equal(first_row, data[-1])


def test_pfm_big_endian_file_written_by_hand(tmp_path: Path) -> None:
    data = np.array([[1.5, -2.0], [3.25, 4.0]], dtype=np.float32)
    path = tmp_path / "be.pfm"
    path.write_bytes(b"Pf\n2 2\n1.0\n" + np.flipud(data).astype(">f4").tobytes())
    np.testing.assert_array_equal(read_pfm(path), data)


def test_pfm_errors_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "t.pfm"
    write_pfm(path, np.ones((8, 8), np.float32))
    path.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(DataFormatError, match=r"t\.pfm: truncated PFM"):
        read_pfm(path)
    with pytest.raises(DataFormatError, match="truncated PFM"):
        read_pfm_header(path)
    bad = tmp_path / "bad.pfm"
    bad.write_bytes(b"P6\n2 2\n-1.0\n" + bytes(16))
    with pytest.raises(DataFormatError, match=r"bad\.pfm:1: not a PFM"):
        read_pfm(bad)
    bad.write_bytes(b"Pf\n2 x\n-1.0\n" + bytes(16))
    with pytest.raises(DataFormatError, match=r"bad\.pfm:2: bad PFM size"):
        read_pfm(bad)
    with pytest.raises(DataFormatError, match=r"missing\.pfm: cannot read"):
        read_pfm(tmp_path / "missing.pfm")


# ------------------------------------------------------------------------------------------ camera


def test_dtu_camera_depth_range(tmp_path: Path) -> None:
    path = tmp_path / "00000000_cam.txt"
    path.write_text(_camera())
    cam = read_cam_file(path)
    assert cam.extrinsic.shape == (4, 4) and cam.intrinsic.shape == (3, 3)
    assert cam.extrinsic[1, 3] == -20 and cam.intrinsic[0, 2] == pytest.approx(82.9)
    assert cam.depth_range() == (425.0, 425.0 + 256 * 2.5)
    assert cam.depth_range(num_planes=192) == (425.0, 425.0 + 192 * 2.5)
    assert cam.depth_num is None


def test_blendedmvs_camera_uses_its_depth_max(tmp_path: Path) -> None:
    path = tmp_path / "c.txt"
    path.write_text(_camera("775.8 24.5 128 3890.7"))
    cam = read_cam_file(path)
    assert cam.depth_num == 128
    assert cam.depth_range() == (775.8, 3890.7)


@pytest.mark.parametrize("depth_max", [None, 1500.0])
def test_camera_round_trip(tmp_path: Path, depth_max: float | None) -> None:
    angle = 0.3
    ext = np.eye(4)
    ext[:3, :3] = [[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]]
    ext[:3, 3] = [1.5, -2.25, 640.125]
    k = np.array([[290.0, 0, 79.5], [0, 291.0, 63.5], [0, 0, 1]])
    cam = CameraFile(ext, k, 425.0, 2.5, 128 if depth_max else None, depth_max)
    path = tmp_path / "cam.txt"
    write_cam_file(path, cam)
    back = read_cam_file(path)
    np.testing.assert_allclose(back.extrinsic, ext, atol=1e-8)
    np.testing.assert_allclose(back.intrinsic, k, atol=1e-8)
    assert back.depth_range() == pytest.approx(cam.depth_range())


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        (_camera("425.0"), r"c\.txt:12: depth line: expected 2 .* found 1"),
        (_camera("425.0 2.5 128"), r"c\.txt:12: .*found 3"),
        (_camera().replace("0 1 0 -20", "0 1 0"), r"c\.txt:3: extrinsic row 2: expected 4 numbers, found 3"),
        (_camera().replace("0 360.4 66.3", "0 360.4 abc"), r"c\.txt:9: intrinsic row 2: not a number"),
        (_camera().replace("intrinsic", "intrinsics"), r"c\.txt:7: expected the line 'intrinsic'"),
        (_camera().replace("0 0 1 30", "0 0 0 30"), r"c\.txt: extrinsic is not invertible"),
        (_camera().replace("1 0 0 10", "2 0 0 10"), r"c\.txt: extrinsic: R is not a rotation"),
        (_camera().replace("0 0 0 1\n", "0 0 1 1\n"), r"c\.txt: extrinsic: last row"),
        (_camera("-5 2.5"), r"c\.txt:12: bad depth range"),
        (_camera().replace("361.5", "-361.5"), r"c\.txt: intrinsic: need fx > 0"),
        (_camera().replace("10\n", "nan\n", 1), r"c\.txt:2: extrinsic row 1: non-finite"),
        (_camera() + "1 2\n", r"c\.txt:13: unexpected extra lines"),
        ("extrinsic\n", r"c\.txt: extrinsic: expected 4 rows"),
    ],
)
def test_camera_errors_name_file_and_line(tmp_path: Path, text: str, pattern: str) -> None:
    path = tmp_path / "c.txt"
    path.write_text(text)
    with pytest.raises(DataFormatError, match=pattern):
        read_cam_file(path)


# -------------------------------------------------------------------------------------------- pair


def test_pair_round_trip_keeps_order(tmp_path: Path) -> None:
    pairs = {0: [(10, 5.5), (1, 3.25)], 10: [(0, 5.5)], 1: [(0, 3.25), (10, 1.0)]}
    path = tmp_path / "pair.txt"
    write_pair_file(path, pairs)
    back = read_pair_file(path)
    assert list(back) == [0, 10, 1]
    assert back == pairs


def test_pair_reads_the_official_format(tmp_path: Path) -> None:
    path = tmp_path / "pair.txt"
    path.write_text("2\n0\n1 1 100.5\n1\n1 0 100.5\n")
    assert read_pair_file(path) == {0: [(1, 100.5)], 1: [(0, 100.5)]}


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("3\n0\n1 1 2.0\n1\n1 0 2.0\n", r"header says 3 views"),
        ("2\n0\n2 1 2.0\n1\n1 0 2.0\n", r"pair\.txt:3: view 0: says 2 sources"),
        ("2\n0\n1 0 2.0\n1\n1 0 2.0\n", r"pair\.txt:3: view 0 lists itself"),
        ("2\n0\n1 1 2.0\n0\n1 1 2.0\n", r"pair\.txt:4: view 0 listed twice"),
        ("x\n", r"pair\.txt:1: number of views"),
        ("", r"empty pair file"),
        ("1\n0\n1 x 2.0\n", r"pair\.txt:3: source view id"),
    ],
)
def test_pair_errors(tmp_path: Path, text: str, pattern: str) -> None:
    path = tmp_path / "pair.txt"
    path.write_text(text)
    with pytest.raises(DataFormatError, match=pattern):
        read_pair_file(path)


# ------------------------------------------------------------------------------------ images, lists


@pytest.mark.parametrize("suffix", [".png", ".jpg"])
def test_image_round_trip_and_header_size(tmp_path: Path, suffix: str) -> None:
    rgb = np.zeros((6, 9, 3), np.float32)
    rgb[..., 0] = 1.0  # pure red: checks the BGR/RGB order
    path = tmp_path / f"im{suffix}"
    write_image(path, rgb)
    back = read_image(path)
    assert back.shape == (6, 9, 3) and back.dtype == np.float32
    assert back[..., 0].mean() > 0.95 and back[..., 2].mean() < 0.05
    assert read_image_size(path) == (6, 9)


def test_image_errors(tmp_path: Path) -> None:
    path = tmp_path / "bad.png"
    path.write_bytes(b"not an image at all")
    with pytest.raises(DataFormatError, match=r"bad\.png: cannot decode"):
        read_image(path)
    with pytest.raises(DataFormatError, match=r"bad\.png: not a PNG or JPEG"):
        read_image_size(path)
    with pytest.raises(DataFormatError, match="does not exist"):
        read_image(tmp_path / "none.png")


def test_scan_list(tmp_path: Path) -> None:
    path = tmp_path / "list.txt"
    write_scan_list(path, ["a", "b"])
    path.write_text(path.read_text() + "\n  c \n")
    assert read_scan_list(path) == ["a", "b", "c"]
    path.write_text("\n")
    with pytest.raises(DataFormatError, match="scan list is empty"):
        read_scan_list(path)


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path: Path) -> None:
    path = tmp_path / "f.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError), atomic_open(path, "w") as handle:
        handle.write("half")
        raise RuntimeError("interrupted")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]
    with pytest.raises(ValueError, match="PFM data must be"):
        write_pfm(tmp_path / "x.pfm", np.zeros((2, 2, 2)))
    assert not (tmp_path / "x.pfm").exists()
