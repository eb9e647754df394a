"""The held-out validation segment of a sequence: disjoint views, restricted pair files, a read-only source."""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import make_hololens_split
from mscvp_lit.data import BlendedMVSDataModule
from mscvp_lit.data.holdout import split_views, write_holdout_split
from mscvp_lit.formats import read_pair_file, read_scan_list, write_pair_file


def _fake_scan(root: Path, num_views: int) -> Path:
    scan = root / "seq"
    for folder in ("cams", "blended_images", "rendered_depth_maps"):
        (scan / folder).mkdir(parents=True)
    for view in range(num_views):
        (scan / "cams" / f"{view:08d}_cam.txt").write_text("camera\n")
    # every view's sources: its neighbours, nearest first
    pairs = {
        v: [(s, 10.0 - abs(s - v)) for s in sorted(range(num_views), key=lambda s: abs(s - v)) if s != v][:4]
        for v in range(num_views)
    }
    write_pair_file(scan / "cams" / "pair.txt", pairs)
    return scan


def test_split_views_leaves_a_gap_and_rejects_empty_splits() -> None:
    assert split_views(list(range(10)), 6, None, 1) == ([0, 1, 2, 3, 4], [6, 7, 8, 9])
    assert split_views(list(range(10)), 3, 5, 0) == ([0, 1, 2, 6, 7, 8, 9], [3, 4, 5])
    with pytest.raises(ValueError, match="leaves 0 training"):
        split_views(list(range(10)), 0, None, 0)
    with pytest.raises(ValueError, match="gap must be >= 0"):
        split_views(list(range(10)), 5, None, -1)


def test_holdout_root_restricts_pairs_and_links_the_source(tmp_path: Path) -> None:
    source = _fake_scan(tmp_path / "src", 12)
    train, val = write_holdout_split(tmp_path / "src", tmp_path / "out", "seq", val_first=8, gap=2)
    out = tmp_path / "out"
    assert read_scan_list(out / "training_list.txt") == ["seq_train"]
    assert read_scan_list(out / "validation_list.txt") == ["seq_val"]
    train_pairs = read_pair_file(out / "seq_train" / "cams" / "pair.txt")
    val_pairs = read_pair_file(out / "seq_val" / "cams" / "pair.txt")
    assert train == list(train_pairs) == [0, 1, 2, 3, 4, 5] and val == list(val_pairs) == [8, 9, 10, 11]
    # no sample of one split reads a view of the other, and the gap views 6, 7 are in neither
    assert all(s <= 5 for sources in train_pairs.values() for s, _ in sources)
    assert all(s >= 8 for sources in val_pairs.values() for s, _ in sources)
    # sources keep their order and scores
    assert val_pairs[8] == [(9, 9.0), (10, 8.0)]  # of 7, 9, 6, 10
    link = out / "seq_val" / "blended_images"
    assert link.is_symlink() and link.resolve() == (source / "blended_images").resolve()
    assert (out / "seq_val" / "cams" / "00000008_cam.txt").resolve().parent == (source / "cams").resolve()
    with pytest.raises(ValueError, match="must differ from the source root"):
        write_holdout_split(tmp_path / "src", tmp_path / "src", "seq", val_first=8)


def test_views_with_too_few_sources_are_sources_only(tmp_path: Path) -> None:
    _fake_scan(tmp_path / "src", 12)
    # 3 validation views with 4 sources each in the full scan keep only 2 inside the segment
    _, val = write_holdout_split(tmp_path / "src", tmp_path / "out", "seq", val_first=9, min_sources=3)
    assert val == []
    _, val = write_holdout_split(tmp_path / "src", tmp_path / "out2", "seq", val_first=9, min_sources=2)
    assert val == [9, 10, 11]


def test_hololens_holdout_datamodule(
    shared_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    make_hololens_split(shared_dir / "data" / "hololens_mini", tmp_path)
    assert "56 training views 0..55, 15 validation views 60..74" in capsys.readouterr().out
    data = BlendedMVSDataModule(
        root=tmp_path, train_resize=[128, 192], val_resize=[128, 192], validate="quick"
    )
    data.setup("fit")
    assert data.train_dataset is not None and data.val_dataset is not None
    train_views = {v for s in data.train_dataset.samples for v in s.view_ids}
    val_views = {v for s in data.val_dataset.samples for v in s.view_ids}
    assert max(train_views) <= 55 and min(val_views) >= 60
    item = data.val_dataset[0]
    assert item["images"].shape == (3, 3, 128, 192) and item["mask"].any()
