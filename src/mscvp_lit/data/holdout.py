"""A held-out validation segment of one BlendedMVS-layout sequence, as a data root of symbolic links.

A video sequence has one scan, so a scan-level split cannot hold anything out. This writes a new
root with two scans: ``<scan>_train`` (the reference views outside the held-out segment and its
guard gap) and ``<scan>_val`` (the contiguous segment). Each has its own ``cams/pair.txt``, restricted
to the views of that scan, so no validation sample reads a training image and vice versa; images,
depth maps and camera files are links to the source, which stays read-only.
``training_list.txt`` / ``validation_list.txt`` name the two scans, so ``data=blendedmvs
data.root=<out>`` trains on one and validates on the other::

    python -m mscvp_lit.data.holdout /data/hololens_mini /tmp/hololens_split --scan hololens000 \
        --val-first 60 --gap 5
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from pathlib import Path

from mscvp_lit.formats import read_pair_file, write_pair_file, write_scan_list

LINKED_FOLDERS = ("blended_images", "rendered_depth_maps")


def split_views(
    views: Sequence[int], val_first: int, val_last: int | None, gap: int
) -> tuple[list[int], list[int]]:
    """(training views, validation views) of a sequence numbered in capture order.

    Validation: ``val_first <= v <= val_last`` (``val_last`` None: to the end). Training: the others,
    except the ``gap`` views on either side of the segment, which neither split uses.
    """
    if gap < 0:
        raise ValueError(f"gap must be >= 0, got {gap}")
    last = max(views) if val_last is None else val_last
    if last < val_first:
        raise ValueError(f"empty validation segment {val_first}..{last}")
    val = [v for v in views if val_first <= v <= last]
    train = [v for v in views if v < val_first - gap or v > last + gap]
    if not val or not train:
        raise ValueError(
            f"segment {val_first}..{last} with gap {gap} leaves {len(train)} training and {len(val)} "
            f"validation views of {len(views)}"
        )
    return train, val


def _link(target: Path, link: Path) -> None:
    if link.is_symlink() or link.exists():
        link.unlink()
    os.symlink(target.resolve(), link)


def _write_scan(
    source: Path, out: Path, views: list[int], pairs: dict[int, list[tuple[int, float]]], min_sources: int
) -> list[int]:
    """Link one scan's files and write its restricted pair.txt; returns its reference views."""
    (out / "cams").mkdir(parents=True, exist_ok=True)
    for folder in LINKED_FOLDERS:
        if (source / folder).is_dir():
            _link(source / folder, out / folder)
    keep = set(views)
    restricted = {v: [(s, score) for s, score in pairs[v] if s in keep] for v in views}
    # a view with too few sources inside its own split is a source only, not a reference
    restricted = {v: sources for v, sources in restricted.items() if len(sources) >= min_sources}
    for view in views:
        _link(source / "cams" / f"{view:08d}_cam.txt", out / "cams" / f"{view:08d}_cam.txt")
    write_pair_file(out / "cams" / "pair.txt", restricted)
    return list(restricted)


def write_holdout_split(
    root: str | os.PathLike[str],
    out: str | os.PathLike[str],
    scan: str,
    val_first: int,
    val_last: int | None = None,
    gap: int = 0,
    min_sources: int = 2,
) -> tuple[list[int], list[int]]:
    """Write the split root ``out`` (see the module docstring).

    Views with fewer than ``min_sources`` sources inside their own split are kept as sources but not
    as references. Returns the (training, validation) reference views.
    """
    source = Path(root) / scan
    pairs = read_pair_file(source / "cams" / "pair.txt")
    train, val = split_views(sorted(pairs), val_first, val_last, gap)
    out_path = Path(out)
    if out_path.resolve() == Path(root).resolve():
        raise ValueError("the split root must differ from the source root (the source stays read-only)")
    names = (f"{scan}_train", f"{scan}_val")
    train_refs = _write_scan(source, out_path / names[0], train, pairs, min_sources)
    val_refs = _write_scan(source, out_path / names[1], val, pairs, min_sources)
    write_scan_list(out_path / "training_list.txt", [names[0]])
    write_scan_list(out_path / "validation_list.txt", [names[1]])
    return train_refs, val_refs


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", help="source data root (BlendedMVS layout)")
    parser.add_argument("out", help="folder to write the split root to")
    parser.add_argument("--scan", required=True, help="the sequence's scan folder name")
    parser.add_argument(
        "--val-first", type=int, required=True, help="first view id of the validation segment"
    )
    parser.add_argument("--val-last", type=int, default=None, help="last view id (default: the last view)")
    parser.add_argument("--gap", type=int, default=0, help="views left out on either side of the segment")
    parser.add_argument("--min-sources", type=int, default=2, help="sources a reference view needs")
    args = parser.parse_args(argv)
    train, val = write_holdout_split(
        args.root, args.out, args.scan, args.val_first, args.val_last, args.gap, args.min_sources
    )
    print(
        f"{args.out}: {len(train)} training views {train[0]}..{train[-1]}, {len(val)} validation views "
        f"{val[0]}..{val[-1]}"
    )


if __name__ == "__main__":
    main()
