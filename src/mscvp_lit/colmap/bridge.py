"""Photos -> MVSNet scene, the bridge behind ``python -m mscvp_lit.colmap --images DIR --out SCENE`` and
``python -m mscvp_lit.reconstruct``: :func:`build_parser` (the options) and :func:`build_scene` (the run).

Runs COLMAP (pycolmap, on the CPU): SIFT features, exhaustive or sequential matching, incremental mapping,
then undistorts the registered images to pinhole cameras and writes the ``mvsnet_folder`` layout
(:mod:`mscvp_lit.colmap.scene`) plus ``sparse/``, the COLMAP model it came from. ``--sparse MODEL`` reads
an existing model instead of reconstructing. Progress goes to stderr (:mod:`mscvp_lit.colmap.progress`).

Photos of one size and EXIF camera share one camera whose intrinsics COLMAP refines (``--camera-mode``,
:mod:`mscvp_lit.colmap.cameras`); every view is written at one size (:mod:`mscvp_lit.colmap.common_size`).
Known intrinsics help on small or hard sets: ``--intrinsics fx,fy,cx,cy`` (PINHOLE, or the parameters of
``--camera-model`` in COLMAP's order) fixes them for every image. Images that do not register are named
on stderr and left out. Bad input raises SceneError, a missing pycolmap MissingDependency.
"""

from __future__ import annotations

import argparse
import contextlib
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mscvp_lit.colmap.cameras import CAMERA_MODES
from mscvp_lit.colmap.progress import Progress
from mscvp_lit.colmap.reconstruct import (
    EXHAUSTIVE_MAX_IMAGES,
    INIT_MIN_TRI_ANGLE_DEG,
    SIFT_PEAK_THRESHOLD,
    MissingDependency,
    SfMOptions,
    list_images,
    load_pycolmap,
    read_model,
    run_sfm,
    to_sparse_scene,
)
from mscvp_lit.colmap.scene import (
    DEPTH_MARGIN,
    DEPTH_PERCENTILES,
    MVSNET_VIEW_ANGLES,
    NUM_SOURCES,
    SIGMA1_DEG,
    SIGMA2_DEG,
    THETA0_DEG,
    SceneError,
    check_output_dir,
    write_scene,
)
from mscvp_lit.formats import DTU_NUM_DEPTH_PLANES


def parse_intrinsics(text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.replace(",", " ").split())
    except ValueError as err:
        raise SceneError(f"--intrinsics: expected numbers separated by commas, got {text!r}") from err
    if not values:
        raise SceneError("--intrinsics: empty")
    return values


@contextlib.contextmanager
def work_dir(path: str | None) -> Iterator[Path]:
    """``path`` (kept) or a temporary folder (removed afterwards) for the database and COLMAP models."""
    if path is not None:
        Path(path).mkdir(parents=True, exist_ok=True)
        yield Path(path)
        return
    with tempfile.TemporaryDirectory(prefix="mscvp_colmap_") as tmp:
        yield Path(tmp)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m mscvp_lit.colmap", description=__doc__.split("\n")[0])
    parser.add_argument("--images", required=True, help="folder of photos (searched recursively)")
    parser.add_argument("--out", required=True, help="scene folder to write (must be absent or empty)")
    parser.add_argument("--sparse", default=None, help="existing COLMAP model folder: skip reconstruction")
    parser.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
    parser.add_argument(
        "--matcher",
        default="auto",
        choices=("auto", "exhaustive", "sequential"),
        help=f"auto: exhaustive up to {EXHAUSTIVE_MAX_IMAGES} images, else sequential (names in capture order)",
    )
    parser.add_argument("--camera-model", default=None, help="COLMAP camera model (default SIMPLE_RADIAL)")
    parser.add_argument(
        "--intrinsics",
        default=None,
        help="fixed camera parameters, e.g. fx,fy,cx,cy (implies PINHOLE, one camera)",
    )
    parser.add_argument(
        "--camera-mode",
        default="auto",
        choices=CAMERA_MODES,
        help="auto: one camera per image size and EXIF camera (make, model, focal length); single: one "
        "camera for all photos; per-image: one camera per photo",
    )
    parser.add_argument(
        "--single-camera",
        dest="camera_mode",
        action="store_const",
        const="single",
        help="the same as --camera-mode single",
    )
    parser.add_argument(
        "--init-min-tri-angle",
        type=float,
        default=INIT_MIN_TRI_ANGLE_DEG,
        help="minimum triangulation angle (deg) of the first image pair (COLMAP's default is 16)",
    )
    parser.add_argument(
        "--sift-peak-threshold",
        type=float,
        default=SIFT_PEAK_THRESHOLD,
        help="SIFT detection threshold, lower finds more keypoints (COLMAP's default is 0.0067)",
    )
    parser.add_argument(
        "--refine-principal-point",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="bundle adjustment refines the principal point of each camera that 10 or more photos share "
        "(off: kept at the image centre, COLMAP's default)",
    )
    parser.add_argument("--max-image-size", type=int, default=-1, help="longest side of the written images")
    parser.add_argument(
        "--num-sources", type=int, default=NUM_SOURCES, help="source views per view in pair.txt"
    )
    parser.add_argument(
        "--view-angles",
        type=float,
        nargs=3,
        default=(THETA0_DEG, SIGMA1_DEG, SIGMA2_DEG),
        metavar=("THETA0", "SIGMA1", "SIGMA2"),
        help="pair.txt's view selection: the best triangulation angle and the fall-off below and above it "
        f"(deg; MVSNet's DTU choice: {' '.join(f'{a:g}' for a in MVSNET_VIEW_ANGLES)})",
    )
    parser.add_argument(
        "--depth-percentiles", type=float, nargs=2, default=DEPTH_PERCENTILES, metavar=("LOW", "HIGH")
    )
    parser.add_argument(
        "--depth-margin",
        type=float,
        nargs=2,
        default=DEPTH_MARGIN,
        metavar=("NEAR", "FAR"),
        help="range = [(1 - NEAR) low, (1 + FAR) high] of the depths of the points in a view's frustum",
    )
    parser.add_argument(
        "--depth-planes", type=int, default=DTU_NUM_DEPTH_PLANES, help="depth_num in cam files"
    )
    parser.add_argument(
        "--min-views",
        type=int,
        default=MIN_VIEWS,
        help="fewest registered views to write a scene (default: data.test_views of the app, 5)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=-1, help="-1: all cores")
    parser.add_argument("--work", default=None, help="keep COLMAP's database and models here")
    parser.add_argument("--verbose", action="store_true", help="also show COLMAP's own log")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


MIN_VIEWS = 5
STAGES_FROM_PHOTOS = 5


def too_few_advice(min_views: int) -> str:
    """What to do when a scene has fewer than ``min_views`` views."""
    return (
        f"A scene needs at least {min_views} registered views: the depth of each view is estimated "
        f"against {min_views - 1} others (data.test_views={min_views}). Take more photos: 20 or more of "
        "the object or place, each overlapping its neighbours by about two thirds, from positions a small "
        "step apart (not by turning on the spot); or, for a few photos that do register, pass --min-views 3 "
        "and run the app with data.test_views=3"
    )


STAGES_FROM_MODEL = 3

# what :func:`build_scene` raises for the user's input or machine (each command prints it in one line)
SCENE_ERRORS = (MissingDependency, SceneError, OSError, ValueError)


def scene_error_line(err: BaseException) -> str:
    """The line a command prints for one of ``SCENE_ERRORS`` (a missing pycolmap is its own advice)."""
    return str(err) if isinstance(err, MissingDependency) else f"error: {err}"


def build_scene(args: argparse.Namespace, progress: Progress) -> dict[str, Any]:
    """Photos (or ``--sparse``) -> scene folder ``args.out``, in ``STAGES_FROM_PHOTOS`` (or
    ``STAGES_FROM_MODEL``) progress stages; returns the summary.

    Raises :class:`SceneError` (bad input, too few registered views), :class:`MissingDependency`, OSError.
    """
    images, out = Path(args.images), Path(args.out)
    check_output_dir(out, args.overwrite)
    names = list_images(images)
    intrinsics = parse_intrinsics(args.intrinsics)
    if args.num_sources < 1 or args.min_views < 2:
        raise SceneError("--num-sources must be >= 1 and --min-views >= 2")
    if not args.sift_peak_threshold > 0:
        raise SceneError(
            f"--sift-peak-threshold must be > 0 (COLMAP's is 0.0067), got {args.sift_peak_threshold}"
        )
    pycolmap = load_pycolmap()
    if len(names) < args.min_views:
        raise SceneError(f"{images}: {len(names)} photos are too few. {too_few_advice(args.min_views)}")
    opts = SfMOptions(
        matcher=args.matcher,
        camera_model=args.camera_model or ("PINHOLE" if intrinsics else "SIMPLE_RADIAL"),
        intrinsics=intrinsics,
        camera_mode=args.camera_mode,
        init_min_tri_angle=args.init_min_tri_angle,
        sift_peak_threshold=args.sift_peak_threshold,
        refine_principal_point=args.refine_principal_point,
        seed=args.seed,
        threads=args.threads,
        max_image_size=args.max_image_size,
    )
    pycolmap.logging.minloglevel = 0 if args.verbose else 2
    with work_dir(args.work) as work:
        if args.sparse:
            progress.stage("reading model")
            rec = read_model(pycolmap, Path(args.sparse))
            unregistered = sorted(im.name for im in rec.images.values() if not im.has_pose)
            grouping = f"{len(rec.cameras)} camera(s) in the model"
            progress.done(
                f"{rec.num_reg_images()} registered images, {rec.num_points3D()} points, {grouping}"
            )
        else:
            rec, grouping = run_sfm(pycolmap, images, names, work, opts, progress)
            posed = {im.name for im in rec.images.values() if im.has_pose}
            unregistered = [name for name in names if name not in posed]
        total = rec.num_reg_images() + len(unregistered)
        if rec.num_reg_images() < args.min_views:
            raise SceneError(
                f"{args.sparse or images}: only {rec.num_reg_images()} of {total} images registered. "
                + too_few_advice(args.min_views)
            )
        scene = to_sparse_scene(pycolmap, rec, images, work, args.max_image_size, progress)
        progress.stage("writing scene")

        def add_model(tmp: Path) -> None:
            (tmp / "sparse").mkdir()
            rec.write_binary(tmp / "sparse")

        pairs = write_scene(
            scene,
            out,
            overwrite=args.overwrite,
            num_sources=args.num_sources,
            depth_planes=args.depth_planes,
            percentiles=tuple(args.depth_percentiles),
            margin=tuple(args.depth_margin),
            view_angles=tuple(args.view_angles),
            extra=add_model,
            progress=lambda done, count: progress.update(f"{done}/{count} views"),
        )
        fewest = min(len(sources) for sources in pairs.values())
        progress.done(f"{len(scene.views)} views -> {out} (fewest sources of a view: {fewest})")
    if unregistered:
        progress.note(f"not registered, left out ({len(unregistered)}): {', '.join(unregistered)}")
    height, width = scene.views[0].size
    return {
        "scene": str(out),
        "views": len(scene.views),
        "points": len(scene.points),
        "registered": rec.num_reg_images(),
        "images": total,
        "unregistered": unregistered,
        "cameras": grouping,
        "size": f"{width}x{height}",
    }
