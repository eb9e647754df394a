"""Which photos share a camera: ``--camera-mode auto | single | per-image``.

``auto`` (the default) gives one camera to every group of photos with the same image size and the same
EXIF camera (make, model and focal length, as COLMAP reads them; photos without EXIF form one group per
size), so that the photos of one device and zoom level share intrinsics that COLMAP refines from all of
them; a different device, zoom or image size gets its own camera. ``single`` puts every photo into one
camera (one image size needed), ``per-image`` gives each photo its own.

Pure Python: :func:`read_photo_info` takes the pycolmap module, :func:`group_photos` only the facts.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from mscvp_lit.colmap.scene import SceneError

CAMERA_MODES = ("auto", "single", "per-image")


@dataclass(frozen=True)
class PhotoInfo:
    """One photo: ``name`` relative to the image folder, ``size`` (width, height), ``exif`` COLMAP's EXIF
    camera string (make, model, focal length) or None, ``focal`` the EXIF focal length in pixels or None."""

    name: str
    size: tuple[int, int]
    exif: str | None = None
    focal: float | None = None


@dataclass(frozen=True)
class CameraGroup:
    """Photos that share one camera; ``size`` (width, height), ``exif`` as in :class:`PhotoInfo`."""

    names: tuple[str, ...]
    size: tuple[int, int]
    exif: str | None
    focal: float | None


def read_photo_info(pycolmap: ModuleType, images: Path, name: str) -> PhotoInfo:
    """Size and EXIF camera of ``images / name`` as COLMAP reads them (SceneError if it cannot decode it)."""
    bitmap = pycolmap.Bitmap.read(images / name, False)
    if bitmap is None:
        raise SceneError(f"{images / name}: cannot decode image")
    focal = bitmap.exif_focal_length()
    return PhotoInfo(name, (int(bitmap.width), int(bitmap.height)), bitmap.exif_camera_model(), focal)


def _sizes_text(photos: list[PhotoInfo]) -> str:
    counts = Counter(p.size for p in photos)
    return ", ".join(f"{w}x{h}: {n}" for (w, h), n in sorted(counts.items(), key=lambda kv: -kv[1]))


def group_photos(photos: list[PhotoInfo], mode: str) -> list[CameraGroup]:
    """The camera groups of ``photos`` under ``mode``, largest first (ties: first photo's name).

    Raises SceneError for an unknown mode, or ``single`` on photos of more than one size.
    """
    if mode not in CAMERA_MODES:
        raise SceneError(f"--camera-mode {mode!r}: choose one of {', '.join(CAMERA_MODES)}")
    if not photos:
        return []
    if mode == "per-image":
        return [CameraGroup((p.name,), p.size, p.exif, p.focal) for p in photos]
    if mode == "single":
        if len({p.size for p in photos}) > 1:
            raise SceneError(
                f"--camera-mode single: one camera needs one image size, the photos have several "
                f"({_sizes_text(photos)}); use --camera-mode auto (one camera per size and device)"
            )
        first = photos[0]
        return [CameraGroup(tuple(p.name for p in photos), first.size, first.exif, first.focal)]
    groups: dict[tuple[tuple[int, int], str | None, float | None], list[PhotoInfo]] = {}
    for photo in photos:
        focal = None if photo.focal is None else round(photo.focal, 1)
        groups.setdefault((photo.size, photo.exif, focal), []).append(photo)
    found = [
        CameraGroup(tuple(p.name for p in members), members[0].size, members[0].exif, members[0].focal)
        for members in groups.values()
    ]
    return sorted(found, key=lambda g: (-len(g.names), g.names[0]))


def describe_groups(groups: list[CameraGroup], mode: str) -> str:
    """One line for the user, e.g. ``1 camera for 84 photos (same size, no EXIF)``."""
    count = sum(len(g.names) for g in groups)
    cameras = f"{len(groups)} camera{'s' if len(groups) != 1 else ''} for {count} photos"
    has_exif = any(g.exif for g in groups)
    if mode == "per-image":
        return f"{cameras} (--camera-mode per-image: one camera per photo)"
    if mode == "single":
        return f"{cameras} (--camera-mode single)"
    if len(groups) == 1:
        return f"{cameras} (same size, {'same EXIF camera' if has_exif else 'no EXIF'})"
    parts = [
        f"{len(g.names)} at {g.size[0]}x{g.size[1]}" + (f" ({g.exif})" if g.exif else "") for g in groups
    ]
    basis = "image size and EXIF camera" if has_exif else "image size, no EXIF"
    return f"{cameras} (by {basis}): {'; '.join(parts)}"
