"""Which dataset layouts a folder holds, so that a data root given with the wrong (or no) ``data=``
is refused at start-up with the option to use, instead of failing later or silently testing other data.

Only file and folder names are looked at (no file is read); at most :data:`MAX_CHILDREN` sub-folders.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

MAX_CHILDREN = 500

LAYOUT_NAMES = {"dtu": "DTU", "blendedmvs": "BlendedMVS", "mvsnet_folder": "MVSNet scene folder"}

EXPECTED = {
    "dtu": "Cameras/pair.txt and Rectified/<scan>/",
    "blendedmvs": "<scan>/cams/pair.txt and <scan>/blended_images/",
    "mvsnet_folder": "pair.txt, cams/ and images/ (or sub-folders holding them)",
}


@dataclass(frozen=True)
class Found:
    """A layout found in a folder: its ``data=`` option, and where the data root for it is."""

    option: str
    root: Path

    def advice(self, key: str, given: Path) -> str:
        name = LAYOUT_NAMES[self.option]
        if self.root == given:
            return f"it looks like a {name} root: add data={self.option}"
        return f"{self.root} looks like a {name} root: add data={self.option} {key}={self.root}"


def _is_dtu(folder: Path) -> bool:
    return (folder / "Cameras" / "pair.txt").is_file() and (folder / "Rectified").is_dir()


def _is_blendedmvs_scan(folder: Path) -> bool:
    return (folder / "cams").is_dir() and (folder / "blended_images").is_dir()


def _is_mvsnet_scene(folder: Path) -> bool:
    return (folder / "pair.txt").is_file() and ((folder / "images").is_dir() or (folder / "cams").is_dir())


def _children(folder: Path) -> list[Path]:
    try:
        entries = sorted(folder.iterdir())[:MAX_CHILDREN]
    except OSError:
        return []
    return [entry for entry in entries if entry.is_dir()]


def recognise(folder: Path) -> list[Found]:
    """The layouts found at ``folder`` (as a data root), or in its sub-folders, or in its parent
    (a BlendedMVS scan folder given instead of the data set root). Empty when none is recognised."""
    found: list[Found] = []
    if _is_dtu(folder):
        found.append(Found("dtu", folder))
    if _is_mvsnet_scene(folder):
        found.append(Found("mvsnet_folder", folder))
    if _is_blendedmvs_scan(folder):
        found.append(Found("blendedmvs", folder.parent))
    children = _children(folder)
    if any(_is_blendedmvs_scan(child) for child in children):
        found.append(Found("blendedmvs", folder))
    if not any(f.option == "mvsnet_folder" for f in found) and any(_is_mvsnet_scene(c) for c in children):
        found.append(Found("mvsnet_folder", folder))
    if not found:  # a folder holding DTU roots, e.g. dtu-train-128/ and dtu-test-1200/
        found.extend(Found("dtu", child) for child in children if _is_dtu(child))
    return found


def is_empty(folder: Path) -> bool:
    try:
        return not any(folder.iterdir())
    except OSError:
        return False


def root_problem(option: str, key: str, root: Path) -> str | None:
    """What is wrong with ``key=root`` for ``data=option``, or None when its layout is there (or the
    folder holds none that is known: the loader then names the first file it misses)."""
    if option not in EXPECTED or not root.is_dir():
        return None
    if is_empty(root):
        return (
            f"{key}={root} is an empty folder: point it at the {LAYOUT_NAMES[option]} data "
            f"({EXPECTED[option]})"
        )
    found = recognise(root)
    if not found or any(f.option == option and f.root == root for f in found):
        return None
    others = "; ".join(dict.fromkeys(f.advice(key, root) for f in found))
    return (
        f"{key}={root} does not look like a {LAYOUT_NAMES[option]} root (data={option} expects "
        f"{EXPECTED[option]}): {others}"
    )


def synthetic_root_problem(root: Path, cache_dir: Path | None) -> str | None:
    """The built-in scenes are generated only under the cache: refuse a ``data.root`` elsewhere (a user's
    data folder given without ``data=``), naming the layouts found there."""
    if cache_dir is None:
        return None
    root, cache_dir = root.expanduser().resolve(), cache_dir.expanduser().resolve()
    if root == cache_dir or cache_dir in root.parents:
        return None
    found = recognise(root) if root.is_dir() else []
    if found:
        advice = "; ".join(dict.fromkeys(f.advice("data.root", root) for f in found))
    else:
        advice = "for your own data choose data=dtu | blendedmvs | mvsnet_folder"
    return (
        f"data.root={root} is given without data=, so the built-in synthetic scenes would be generated "
        f"into it: {advice} (the built-in scenes live under paths.cache_dir={cache_dir}, set by "
        "MSCVP_CACHE=DIR)"
    )
