"""Which dataset layouts a folder holds, so that a data root given with the wrong (or no) ``data=``
is refused at start-up with the option to use, instead of failing later or silently testing other data.

Only file and folder names are looked at (no file is read); at most :data:`MAX_CHILDREN` sub-folders.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .layout import Layout

MAX_CHILDREN = 500


def _layouts() -> list[type[Layout]]:
    """The registered layouts (every dataset module's; importing :mod:`mscvp_lit.data` registers them), in
    the order of their advice."""
    return sorted(Layout.detected.values(), key=lambda layout: layout.rank)


@dataclass(frozen=True)
class Found:
    """A layout found in a folder: its ``data=`` option, and where the data root for it is."""

    option: str
    root: Path

    def advice(self, key: str, given: Path) -> str:
        name = Layout.detected[self.option].title
        if self.root == given:
            return f"it looks like a {name} root: add data={self.option}"
        return f"{self.root} looks like a {name} root: add data={self.option} {key}={self.root}"


def _children(folder: Path) -> list[Path]:
    try:
        entries = sorted(folder.iterdir())[:MAX_CHILDREN]
    except OSError:
        return []
    return [entry for entry in entries if entry.is_dir()]


def recognise(folder: Path) -> list[Found]:
    """The layouts found at ``folder`` (as a data root), or in its sub-folders, or in its parent
    (a BlendedMVS scan folder given instead of the data set root). Empty when none is recognised."""
    children, layouts = _children(folder), _layouts()
    found = [Found(str(lay.option), root) for lay in layouts for root in lay.roots_at(folder, children)]
    if not found:
        found = [Found(str(lay.option), root) for lay in layouts for root in lay.roots_within(children)]
    return found


def is_empty(folder: Path) -> bool:
    try:
        return not any(folder.iterdir())
    except OSError:
        return False


def root_problem(option: str, key: str, root: Path) -> str | None:
    """What is wrong with ``key=root`` for ``data=option``, or None when its layout is there (or the
    folder holds none that is known: the loader then names the first file it misses)."""
    layout = Layout.detected.get(option)
    if layout is None or not root.is_dir():
        return None
    if is_empty(root):
        return f"{key}={root} is an empty folder: point it at the {layout.title} data ({layout.expected})"
    found = recognise(root)
    if not found or any(f.option == option and f.root == root for f in found):
        return None
    others = "; ".join(dict.fromkeys(f.advice(key, root) for f in found))
    return (
        f"{key}={root} does not look like a {layout.title} root (data={option} expects "
        f"{layout.expected}): {others}"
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
