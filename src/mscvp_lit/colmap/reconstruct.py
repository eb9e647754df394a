"""COLMAP through pycolmap: features, matching, incremental mapping and undistortion into a SparseScene.

pycolmap is an optional dependency (``pip install -e ".[colmap]"``); it is imported only by
:func:`load_pycolmap`, so the rest of the package imports without it.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from mscvp_lit.colmap.cameras import CameraGroup, PhotoInfo, describe_groups, group_photos, read_photo_info
from mscvp_lit.colmap.common_size import common_size, fit_views
from mscvp_lit.colmap.progress import Progress
from mscvp_lit.colmap.scene import SceneError, SparseScene, SparseView
from mscvp_lit.formats import write_image

INSTALL_HINT = 'pycolmap is not installed: pip install -e ".[colmap]"'
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp")
EXHAUSTIVE_MAX_IMAGES = 200
# COLMAP's default (16 deg) keeps looking for a wide-baseline first pair; on hand-held sequences with small
# steps that picks a pair whose geometry is ambiguous and the whole model comes out twisted.
INIT_MIN_TRI_ANGLE_DEG = 8.0
# SIFT's difference-of-Gaussians threshold: COLMAP's 0.02 / 3 finds ~700 keypoints in a 383x255 frame, a
# third of this one's; the fuller tracks hold the scale of a hand-held sweep (experiments/README.md)
SIFT_PEAK_THRESHOLD = 0.002
# a principal point is refined only for a camera that this many registered photos share (fewer leave it
# tied up with the pose: COLMAP keeps it at the centre by default)
PRINCIPAL_POINT_MIN_PHOTOS = 10
MODEL_FILES = ("cameras", "images", "points3D")


class MissingDependency(ImportError):
    """pycolmap is not importable."""


def load_pycolmap() -> ModuleType:
    try:
        return importlib.import_module("pycolmap")
    except ImportError as err:
        raise MissingDependency(INSTALL_HINT) from err


@dataclass(frozen=True)
class SfMOptions:
    """How to reconstruct.

    matcher: exhaustive | sequential (file names in capture order) | auto (exhaustive up to
    EXHAUSTIVE_MAX_IMAGES images, else sequential). camera_model: a COLMAP model name.
    intrinsics: that model's parameters in COLMAP's order (PINHOLE: fx, fy, cx, cy), kept fixed; implies
    one camera for all images. camera_mode: which photos share a (refined) camera,
    :mod:`mscvp_lit.colmap.cameras` (auto | single | per-image). sift_peak_threshold: SIFT's detection
    threshold (lower: more keypoints). refine_principal_point: bundle adjustment also refines each shared
    camera's principal point (a cropped or off-centre sensor); never with fixed ``intrinsics``.
    """

    matcher: str = "auto"
    camera_model: str = "SIMPLE_RADIAL"
    intrinsics: tuple[float, ...] | None = None
    camera_mode: str = "auto"
    init_min_tri_angle: float = INIT_MIN_TRI_ANGLE_DEG
    sift_peak_threshold: float = SIFT_PEAK_THRESHOLD
    refine_principal_point: bool = True
    seed: int = 0
    threads: int = -1
    max_image_size: int = -1


def list_images(folder: Path) -> list[str]:
    """Image files under ``folder`` (recursive, hidden entries skipped) as sorted relative posix names."""
    if not folder.exists():
        raise SceneError(f"{folder}: image folder does not exist")
    if not folder.is_dir():
        raise SceneError(f"{folder}: not a folder")
    names: list[str] = []
    try:
        for root, dirs, files in os.walk(folder, onerror=_raise):
            dirs[:] = sorted(d for d in dirs if not d.startswith("."))
            rel = Path(root).relative_to(folder)
            names += [
                (rel / f).as_posix()
                for f in files
                if not f.startswith(".") and Path(f).suffix.lower() in IMAGE_SUFFIXES
            ]
    except OSError as err:
        raise SceneError(
            f"{err.filename or folder}: cannot read the image folder ({err.strerror or err})"
        ) from err
    if not names:
        raise SceneError(f"{folder}: no images ({', '.join(IMAGE_SUFFIXES)}) found")
    return sorted(names)


def _raise(err: OSError) -> None:
    raise err


def camera_params_count(pycolmap: ModuleType, model: str) -> int:
    """Number of parameters of a COLMAP camera model; SceneError for an unknown name."""
    names = [n for n in pycolmap.CameraModelId.__members__ if n != "INVALID"]
    if model not in names:
        raise SceneError(f"unknown camera model {model!r}; COLMAP knows {', '.join(names)}")
    return len(pycolmap.Camera.create_from_model_name(1, model, 1.0, 100, 100).params)


def camera_groups(
    pycolmap: ModuleType, images: Path, names: list[str], opts: SfMOptions, progress: Progress
) -> tuple[list[CameraGroup], str]:
    """The camera groups of the photos (:func:`~mscvp_lit.colmap.cameras.group_photos`) and the line that
    describes them; photos COLMAP cannot decode are named and left out."""
    photos: list[PhotoInfo] = []
    unreadable: list[str] = []
    for k, name in enumerate(names):
        try:
            photos.append(read_photo_info(pycolmap, images, name))
        except SceneError:
            unreadable.append(name)
        progress.update(f"reading {k + 1}/{len(names)}")
    if not photos:
        raise SceneError(f"{images}: COLMAP could read none of the {len(names)} images")
    if unreadable:
        progress.note(f"cannot decode, left out ({len(unreadable)}): {', '.join(unreadable)}")
    if opts.intrinsics is not None:
        sizes = sorted({p.size for p in photos})
        if len(sizes) > 1:
            raise SceneError(
                f"--intrinsics: fixed intrinsics are for one image size, the photos have "
                f"{', '.join(f'{w}x{h}' for w, h in sizes)}; leave --intrinsics out (COLMAP then finds "
                "one camera per size and device) or pass photos of one size"
            )
        groups = group_photos(photos, "single")
        return groups, f"1 camera for {len(photos)} photos (--intrinsics, fixed)"
    groups = group_photos(photos, opts.camera_mode)
    return groups, describe_groups(groups, opts.camera_mode)


def refines_principal_point(opts: SfMOptions, photos_per_camera: list[int]) -> bool:
    """Whether bundle adjustment refines the principal points: asked for, intrinsics not fixed, and every
    camera shared by at least PRINCIPAL_POINT_MIN_PHOTOS photos (never one camera per photo)."""
    return (
        opts.refine_principal_point
        and opts.intrinsics is None
        and opts.camera_mode != "per-image"
        and all(n >= PRINCIPAL_POINT_MIN_PHOTOS for n in photos_per_camera)
    )


def run_sfm(
    pycolmap: ModuleType, images: Path, names: list[str], work: Path, opts: SfMOptions, progress: Progress
) -> tuple[Any, str]:
    """Features, matching and incremental mapping on the CPU.

    Returns the largest pycolmap Reconstruction and the line describing the camera grouping.
    """
    num_params = camera_params_count(pycolmap, opts.camera_model)
    if opts.intrinsics is not None and len(opts.intrinsics) != num_params:
        raise SceneError(
            f"--intrinsics: {opts.camera_model} takes {num_params} parameters, got {len(opts.intrinsics)}"
        )
    pycolmap.set_random_seed(opts.seed)
    work.mkdir(parents=True, exist_ok=True)
    database = work / "database.db"
    database.unlink(missing_ok=True)
    cpu = pycolmap.Device.cpu

    progress.stage("features")
    groups, grouping = camera_groups(pycolmap, images, names, opts, progress)
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = opts.camera_model
    if opts.intrinsics is not None:
        reader.camera_params = ",".join(repr(float(v)) for v in opts.intrinsics)
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.num_threads = opts.threads
    extraction.sift.peak_threshold = opts.sift_peak_threshold
    # one SINGLE-mode pass per group: each pass opens one camera that all of its photos share
    mode = pycolmap.CameraMode.SINGLE
    batches = [list(g.names) for g in groups]
    if opts.camera_mode == "per-image" and opts.intrinsics is None:
        mode, batches = pycolmap.CameraMode.PER_IMAGE, [[n for g in groups for n in g.names]]
    for batch in batches:
        pycolmap.extract_features(
            database,
            images,
            image_names=batch,
            camera_mode=mode,
            reader_options=reader,
            extraction_options=extraction,
            device=cpu,
        )
    with pycolmap.Database.open(database) as db:
        num_images, num_keypoints = db.num_images(), db.num_keypoints()
    if num_images == 0:
        raise SceneError(f"{images}: COLMAP could read none of the {len(names)} images")
    progress.done(f"{num_images}/{len(names)} images, {num_keypoints} keypoints; {grouping}")

    matcher = opts.matcher
    if matcher == "auto":
        matcher = "exhaustive" if num_images <= EXHAUSTIVE_MAX_IMAGES else "sequential"
    progress.stage(f"matching ({matcher})")
    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = opts.threads
    if matcher == "exhaustive":
        pycolmap.match_exhaustive(database, matching_options=matching, device=cpu)
    elif matcher == "sequential":
        pycolmap.match_sequential(database, matching_options=matching, device=cpu)
    else:
        raise SceneError(f"unknown matcher {opts.matcher!r} (auto, exhaustive, sequential)")
    with pycolmap.Database.open(database) as db:
        tried = db.num_matched_image_pairs()
        verified = sum(1 for n in db.read_two_view_geometry_num_inliers()[1] if n > 0)
    progress.done(f"{verified} of {tried} image pairs verified")

    progress.stage("mapping")
    mapping = pycolmap.IncrementalPipelineOptions()
    mapping.num_threads = opts.threads
    mapping.random_seed = opts.seed
    mapping.mapper.init_min_tri_angle = opts.init_min_tri_angle
    mapping.ba_refine_principal_point = refines_principal_point(opts, [len(g.names) for g in groups])
    if opts.intrinsics is not None:
        mapping.ba_refine_focal_length = False
        mapping.ba_refine_extra_params = False
    steps = [0]

    def next_image() -> None:
        steps[0] += 1
        progress.update(f"{steps[0] + 2} images registered")

    models = pycolmap.incremental_mapping(
        database, images, work / "sparse", options=mapping, next_image_callback=next_image
    )
    if not models:
        raise SceneError(
            f"{images}: COLMAP could not register any image pair (too little overlap or texture)"
        )
    best = max(models.values(), key=lambda rec: rec.num_reg_images())
    others = f"; {len(models) - 1} smaller model(s) dropped" if len(models) > 1 else ""
    progress.done(
        f"{best.num_reg_images()}/{len(names)} images registered, {best.num_points3D()} points, "
        f"reprojection error {best.compute_mean_reprojection_error():.2f} px{others}"
    )
    return best, grouping


def read_model(pycolmap: ModuleType, path: Path) -> Any:
    """Read an existing COLMAP model (cameras, images, points3D as .bin or .txt)."""
    if not path.is_dir():
        raise SceneError(f"{path}: sparse model folder does not exist")
    for ext in (".bin", ".txt"):
        if all((path / f"{name}{ext}").is_file() for name in MODEL_FILES):
            break
    else:
        hint = ""
        subs = sorted(
            p.name for p in path.iterdir() if (p / "cameras.bin").is_file() or (p / "cameras.txt").is_file()
        )
        if subs:
            hint = f" (models in sub-folders: {', '.join(subs)}; pass one of them)"
        raise SceneError(f"{path}: no COLMAP model (cameras, images, points3D as .bin or .txt){hint}")
    try:
        return pycolmap.Reconstruction(path)
    except (ValueError, RuntimeError) as err:
        raise SceneError(f"{path}: cannot read the COLMAP model ({err})") from err


def _is_identity_undistortion(camera: Any, undistorted: Any) -> bool:
    return camera.model_name in ("SIMPLE_PINHOLE", "PINHOLE") and (camera.width, camera.height) == (
        undistorted.width,
        undistorted.height,
    )


def to_sparse_scene(
    pycolmap: ModuleType, rec: Any, images: Path, work: Path, max_image_size: int, progress: Progress
) -> SparseScene:
    """Undistort the registered images (COLMAP's undistortion, pinhole K) into ``work/undistorted``, then
    bring them to one size (:mod:`~mscvp_lit.colmap.common_size`, into ``work/common_size``).

    Views are sorted by image name. A JPEG whose camera is already a pinhole at full size is used as is.
    """
    options = pycolmap.UndistortCameraOptions()
    options.max_image_size = max_image_size
    registered = sorted((im for im in rec.images.values() if im.has_pose), key=lambda im: im.name)
    point_index = {pid: row for row, pid in enumerate(sorted(rec.points3D))}
    points = np.array([rec.points3D[pid].xyz for pid in sorted(rec.points3D)], dtype=np.float64).reshape(
        -1, 3
    )
    cameras: dict[int, Any] = {}
    views: list[SparseView] = []
    progress.stage("undistorting")
    for k, image in enumerate(registered):
        source = images / image.name
        if not source.is_file():
            raise SceneError(f"{source}: image of the model not found under {images}")
        camera = rec.cameras[image.camera_id]
        if image.camera_id not in cameras:
            cameras[image.camera_id] = pycolmap.undistort_camera(options, camera)
        undistorted = cameras[image.camera_id]
        bitmap = pycolmap.Bitmap.read(source, True)
        if bitmap is None:
            raise SceneError(f"{source}: cannot decode image")
        if (bitmap.width, bitmap.height) != (camera.width, camera.height):
            raise SceneError(
                f"{source}: image is {bitmap.width}x{bitmap.height}, its COLMAP camera {camera.width}x{camera.height}"
            )
        plain = source.suffix.lower() in (".jpg", ".jpeg") and bitmap.exif_orientation() in (None, 1)
        if plain and _is_identity_undistortion(camera, undistorted):
            pixels = source
        else:
            warped, _ = pycolmap.undistort_image(options, bitmap, camera)
            pixels = work / "undistorted" / f"{k:08d}.jpg"
            write_image(pixels, warped.to_array())
        extrinsic = np.eye(4)
        extrinsic[:3, :] = image.cam_from_world().matrix()
        ids = [
            point_index[p.point3D_id] for p in image.get_observation_points2D() if p.point3D_id in point_index
        ]
        views.append(
            SparseView(
                name=image.name,
                image=pixels,
                intrinsic=np.asarray(undistorted.calibration_matrix(), dtype=np.float64),
                extrinsic=extrinsic,
                size=(int(undistorted.height), int(undistorted.width)),
                point_ids=np.asarray(ids, dtype=np.int64),
            )
        )
        progress.update(f"{k + 1}/{len(registered)}")
    sizes = sorted({f"{v.size[1]}x{v.size[0]}" for v in views})
    size = common_size(views)
    views, note = fit_views(views, size, work / "common_size")
    where = f"{len(sizes)} undistorted sizes ({', '.join(sizes)}); {note}" if note else sizes[0]
    progress.done(f"{len(views)} views, pinhole, {where}")
    return SparseScene(views=views, points=points)
