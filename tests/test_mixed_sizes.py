"""Views of different sizes: SizeFit keeps K exact, the loaders bring source views to the reference's
size, refuse only fits that would crop most of a view away, and the scene writer's common size."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from mscvp_lit.colmap.common_size import common_size, fit_views
from mscvp_lit.colmap.scene import SparseView
from mscvp_lit.data import BlendedMVSLayout, Layout, MVSNetFolderLayout
from mscvp_lit.data.dataset import MVSDataset
from mscvp_lit.data.transforms import SizeFit, ViewTransform
from mscvp_lit.errors import DataFormatError
from mscvp_lit.formats import (
    CameraFile,
    read_image,
    read_image_size,
    write_cam_file,
    write_image,
    write_pair_file,
)


def ramp(height: int, width: int) -> np.ndarray:
    """[H, W, 3] float32: channel 0 = x, channel 1 = y of each pixel centre (corner convention), 2 = 0."""
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float32) + 0.5
    return np.stack([xs, ys, np.zeros_like(xs)], axis=2)


def camera(width: int, height: int, focal: float) -> np.ndarray:
    return np.array([[focal, 0, 0.47 * width], [0, 1.02 * focal, 0.53 * height], [0, 0, 1.0]])


@pytest.mark.parametrize(
    ("source", "target"),
    [
        ((200, 300), (160, 240)),  # same aspect, shrink: plain resize
        ((160, 240), (200, 300)),  # same aspect, enlarge
        ((200, 300), (180, 180)),  # other aspect: cover and centre-crop
        ((150, 300), (120, 160)),
        ((240, 360), (80, 120)),  # shrink by 3: area resampling
    ],
)
def test_size_fit_keeps_pixels_and_intrinsics_consistent(
    source: tuple[int, int], target: tuple[int, int]
) -> None:
    height, width = source
    fit = SizeFit.create(height, width, target)
    image = fit.image(ramp(height, width))
    assert image.shape[:2] == target
    k_src = camera(width, height, 250.0)
    k_fit = fit.intrinsics(k_src)
    # every fitted pixel centre, back-projected with the new K and projected with the old one, lands at
    # the source position whose (ramp) value the fitted image holds there
    ys, xs = np.mgrid[4 : target[0] - 4, 4 : target[1] - 4] + 0.5
    rays = np.linalg.inv(k_fit) @ np.stack([xs.ravel(), ys.ravel(), np.ones(xs.size)])
    uv = (k_src @ rays)[:2]
    got = image[4 : target[0] - 4, 4 : target[1] - 4, :2].reshape(-1, 2).T
    assert np.abs(got - uv).max() < 0.02  # bilinear / area resampling of a linear ramp is exact
    same_aspect = abs((width / height) / (target[1] / target[0]) - 1) < 0.02
    assert (fit.origin == (0, 0)) == same_aspect
    if not same_aspect:  # the uniform scale covers the target and fills it along one axis
        assert fit.resized[0] >= target[0] and fit.resized[1] >= target[1]
        assert target[0] in fit.resized or target[1] in fit.resized
        assert fit.kept_fraction == pytest.approx(target[0] * target[1] / (fit.resized[0] * fit.resized[1]))
        assert fit.kept_fraction < 1


def test_size_fit_refuses_an_image_of_another_size() -> None:
    with pytest.raises(ValueError, match="30x20, expected 40x30"):
        SizeFit.create(30, 40, (15, 20)).image(np.zeros((20, 30, 3), np.float32))


# --------------------------------------------------------------------------------------- loaders


def write_folder(root: Path, layout: str, sizes: list[tuple[int, int]]) -> Layout:
    """A scan of len(sizes) views of the given (height, width); every view lists all others as sources."""
    scan = root / "scan1"
    images, cams = (
        (scan / "images", scan / "cams")
        if layout == "folder"
        else (
            scan / "blended_images",
            scan / "cams",
        )
    )
    rng = np.random.default_rng(0)
    for view, (height, width) in enumerate(sizes):
        write_image(images / f"{view:08d}.png", rng.integers(0, 256, (height, width, 3), dtype=np.uint8))
        ext = np.eye(4)
        ext[0, 3] = 10.0 * view
        write_cam_file(
            cams / f"{view:08d}_cam.txt",
            CameraFile(ext, camera(width, height, 0.9 * width), 500.0, 2.0, 128, 754.0),
        )
    pairs = {v: [(s, 1.0) for s in range(len(sizes)) if s != v] for v in range(len(sizes))}
    if layout == "folder":
        write_pair_file(scan / "pair.txt", pairs)
        return MVSNetFolderLayout(root)
    write_pair_file(cams / "pair.txt", pairs)
    (images / "00000000.png").rename(images / "00000000.jpg")  # BlendedMVS names its images .jpg
    for view in range(1, len(sizes)):
        write_image(images / f"{view:08d}.jpg", read_image(images / f"{view:08d}.png"))
    return BlendedMVSLayout(root)


@pytest.mark.parametrize("layout", ["folder", "blendedmvs"])
def test_source_views_of_another_size_come_at_the_reference_size(tmp_path: Path, layout: str) -> None:
    # reference 48x64; a source shrunk by 0.8 (same aspect) and one 48x48 (cover and crop)
    sizes = [(48, 64), (38, 51), (48, 48)]
    source = write_folder(tmp_path, layout, sizes)
    transform = ViewTransform.create(crop=[32, 48], crop_mode="center")
    dataset = MVSDataset(source, ["scan1"], 3, transform=transform, depth="none", num_threads=1)
    item = dataset[0]
    assert item["view_ids"].tolist() == [0, 1, 2]
    assert tuple(item["images"].shape) == (3, 3, 32, 48)
    for index, view in enumerate((1, 2)):
        path = source.image_file("scan1", view, None)
        fit = SizeFit.create(*sizes[view], sizes[0])
        expected = transform.image(fit.image(read_image(path)))
        assert np.allclose(item["images"][index + 1].permute(1, 2, 0).numpy(), expected, atol=1e-6)
        k = transform.intrinsics(
            fit.intrinsics(camera(sizes[view][1], sizes[view][0], 0.9 * sizes[view][1])), 48, 64
        )
        assert np.allclose(item["intrinsics"][index + 1].numpy(), k, atol=1e-4)
    # a view as a reference keeps its own size
    assert tuple(dataset[1]["images"].shape[2:]) == (32, 48)
    assert dataset.camera("scan1", 1)[0][0, 2] == pytest.approx(0.47 * 51 - 1)


def test_a_fit_that_would_crop_most_of_a_view_away_is_refused_with_the_sizes(tmp_path: Path) -> None:
    # 16:9 landscape reference, 9:16 portrait source: cover-and-crop would keep 32 % of the source
    source = write_folder(tmp_path, "folder", [(36, 64), (36, 64), (64, 36)])
    with pytest.raises(DataFormatError) as caught:
        MVSDataset(source, ["scan1"], 3, depth="none", num_threads=1)
    message = str(caught.value)
    assert "00000002.png" in message and "36x64" in message and "64x36" in message and "32 %" in message
    assert "data.on_bad_sample=skip" in caught.value.hint and "replace the file" not in caught.value.hint
    # skip leaves out only the samples that mix them
    with pytest.warns(UserWarning, match=re.escape("64x36")):
        skipped = MVSDataset(
            source, ["scan1"], 2, depth="none", on_bad_sample="skip", num_threads=1, validate="quick"
        )
    assert sorted(s.view_ids for s in skipped.samples) == [(0, 1), (1, 0)]


# ------------------------------------------------------------------------------ scene writer size


def view(tmp_path: Path, k: int, size: tuple[int, int]) -> SparseView:
    image = tmp_path / f"u{k}.png"
    write_image(image, ramp(*size) / max(size))
    return SparseView(f"p{k}", image, camera(size[1], size[0], 300.0), np.eye(4), size, np.zeros(0, np.int64))


def test_common_size_is_the_most_frequent_then_the_largest(tmp_path: Path) -> None:
    views = [view(tmp_path, k, s) for k, s in enumerate([(40, 60), (32, 48), (32, 48), (40, 60)])]
    assert common_size(views) == (40, 60)
    assert common_size(views[1:]) == (32, 48)


def test_fit_views_writes_one_size_and_adjusts_k(tmp_path: Path) -> None:
    views = [view(tmp_path, k, s) for k, s in enumerate([(40, 60), (32, 48), (40, 60), (60, 40)])]
    fitted, note = fit_views(views, (40, 60), tmp_path / "out")
    assert [v.size for v in fitted] == [(40, 60)] * 4
    assert fitted[0] is views[0] and fitted[2] is views[2]  # untouched
    for k in (1, 3):
        assert read_image_size(fitted[k].image) == (40, 60)
        fit = SizeFit.create(*views[k].size, (40, 60))
        assert np.allclose(fitted[k].intrinsic, fit.intrinsics(views[k].intrinsic))
    assert note.startswith("2 of 4 views resized to 60x40") and "keeps 44 %" in note
    assert fit_views(views[:1], (40, 60), tmp_path / "none") == (views[:1], "")
