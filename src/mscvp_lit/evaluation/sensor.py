"""A photo reconstruction against a depth sensor: depth maps and fused cloud in the sensor's units.

``python -m mscvp_lit.reconstruct`` works in COLMAP's frame (arbitrary scale, origin and orientation). Where
the photos come with a depth sensor's frames (cameras and depth maps in the BlendedMVS layout, e.g. a
HoloLens or RGB-D capture), a similarity fitted on the cameras (orientations and centres) maps the reconstruction
onto the sensor's frame, and then

- every predicted depth pixel is back-projected with its COLMAP camera, moved into the sensor frame and
  projected into the frame's own sensor camera, where its depth is compared with the sensor depth
  (nearest pixel, valid sensor pixels only): the depth error in sensor units;
- every point of the fused cloud is compared with the sensor surface (all the frames' sensor depth maps
  back-projected; nearest neighbour): points, points per view, share of the views' pixels fused, median
  distance and the share within ``near`` sensor units.

    python -m mscvp_lit.evaluation.sensor --out OUT --scan SCAN [--ply OTHER.ply ...] [--json F]

``OUT`` is reconstruct's ``--out`` (``OUT/scene``: ``cams/``, ``source_images.txt``; ``OUT/run``: the
depth maps and ``points/scene.ply``); ``SCAN`` holds ``cams/<photo stem>_cam.txt`` and
``rendered_depth_maps/<photo stem>.pfm`` for the photos. The similarity takes its rotation from the
cameras' orientations and its scale and shift from their centres (:func:`similarity_from_cameras`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from mscvp_lit.errors import DataFormatError
from mscvp_lit.evaluation.dtu_io import load_ply_points
from mscvp_lit.formats import read_cam_file, read_pfm


def similarity_align(source: np.ndarray, target: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(s, R [3,3], t [3]) minimising sum |s R source_i + t - target_i|^2 over [N,3] point sets (Umeyama)."""
    mu_s, mu_t = source.mean(0), target.mean(0)
    xs, xt = source - mu_s, target - mu_t
    u, d, vt = np.linalg.svd(xt.T @ xs / len(xs))
    flip = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    rot = u @ flip @ vt
    scale = float(np.trace(np.diag(d) @ flip) / xs.var(0).sum())
    return scale, rot, mu_t - scale * rot @ mu_s


def similarity_from_cameras(
    source: Sequence[np.ndarray], target: Sequence[np.ndarray]
) -> tuple[float, np.ndarray, np.ndarray]:
    """(s, R [3,3], t [3]) mapping the world of the ``source`` cameras onto that of the ``target`` ones
    (world-to-camera [4,4] each, the same views in both): R is the chordal mean of the per-view rotations
    R_target^T R_source, then s and t fit the camera centres. Unlike a fit on the centres alone it is
    well posed for a nearly straight camera path (a hand-held sweep), whose roll about the path the
    centres leave open."""
    summed = sum(t[:3, :3].T @ s[:3, :3] for s, t in zip(source, target, strict=True))
    u, _, vt = np.linalg.svd(np.asarray(summed))
    rot = u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt
    xs = np.array([camera_centre(e) for e in source]) @ rot.T
    xt = np.array([camera_centre(e) for e in target])
    xs_c, xt_c = xs - xs.mean(0), xt - xt.mean(0)
    scale = float((xs_c * xt_c).sum() / max((xs_c**2).sum(), 1e-30))
    return scale, rot, xt.mean(0) - scale * xs.mean(0)


def camera_centre(extrinsic: np.ndarray) -> np.ndarray:
    """Centre [3] of a world-to-camera [4,4]."""
    return -extrinsic[:3, :3].T @ extrinsic[:3, 3]


def back_project(depth: np.ndarray, intrinsic: np.ndarray, extrinsic: np.ndarray) -> np.ndarray:
    """World points [N,3] of the pixels of ``depth`` [H,W] with depth > 0 (pixel centres at integers)."""
    v, u = np.nonzero(depth > 0)
    z = depth[v, u].astype(np.float64)
    rays = np.linalg.inv(intrinsic) @ np.stack([u, v, np.ones_like(u)]).astype(np.float64)
    world = np.linalg.inv(extrinsic) @ np.vstack([rays * z, np.ones_like(z)])
    return world[:3].T


def depth_errors(
    points: np.ndarray, intrinsic: np.ndarray, extrinsic: np.ndarray, depth: np.ndarray
) -> np.ndarray:
    """|z - depth| [M] of world points [N,3] that land on valid pixels (> 0) of one camera's ``depth`` [H,W]."""
    cam = extrinsic[:3, :3] @ points.T + extrinsic[:3, 3:4]
    cam = cam[:, cam[2] > 1e-6]
    proj = intrinsic @ cam
    us = np.rint(proj[0] / proj[2]).astype(np.int64)
    vs = np.rint(proj[1] / proj[2]).astype(np.int64)
    height, width = depth.shape
    inside = (us >= 0) & (us < width) & (vs >= 0) & (vs < height)
    measured = depth[vs[inside], us[inside]]
    valid = measured > 0
    return np.abs(cam[2][inside][valid] - measured[valid])


@dataclass
class CloudCheck:
    """One fused cloud against the sensor surface (distances in sensor units)."""

    ply: str
    points: int
    points_per_view: float
    fused_pixel_share: float
    median_distance: float | None = None
    share_near: float | None = None


@dataclass
class SensorCheck:
    """A reconstruction against the sensor: depth error per view and overall, and each cloud's fit."""

    views: int
    alignment_scale: float
    near: float
    depth_mae: float | None
    depth_mae_median_view: float | None
    per_view: list[dict[str, object]] = field(default_factory=list)
    clouds: list[CloudCheck] = field(default_factory=list)

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def _require(path: Path, what: str) -> Path:
    if not path.exists():
        raise DataFormatError(f"{path}: missing ({what})")
    return path


def check_reconstruction(out: Path, scan: Path, plys: Sequence[Path] = (), near: float = 50.0) -> SensorCheck:
    """Score reconstruct's ``out`` against the sensor frames in ``scan`` (see the module docstring)."""
    scene, run = out / "scene", out / "run"
    names = _require(scene / "source_images.txt", "reconstruct's list of photos").read_text().split()
    ours = [read_cam_file(scene / "cams" / f"{k:08d}_cam.txt") for k in range(len(names))]
    theirs = [
        read_cam_file(_require(scan / "cams" / f"{Path(n).stem}_cam.txt", f"sensor camera of {n}"))
        for n in names
    ]
    scale, rot, shift = similarity_from_cameras([c.extrinsic for c in ours], [c.extrinsic for c in theirs])

    def to_sensor(points: np.ndarray) -> np.ndarray:
        return scale * points @ rot.T + shift

    sensor_depths = [
        np.asarray(
            read_pfm(_require(scan / "rendered_depth_maps" / f"{Path(n).stem}.pfm", f"sensor depth of {n}"))
        )
        for n in names
    ]
    per_view: list[dict[str, object]] = []
    errors: list[np.ndarray] = []
    pixels = 0
    for k, (cam, truth, sensor_depth) in enumerate(zip(ours, theirs, sensor_depths, strict=True)):
        path = run / "depth" / "scene" / f"{k:08d}.pfm"
        if not path.is_file():
            continue
        depth = np.asarray(read_pfm(path), dtype=np.float64)
        pixels += depth.size
        error = depth_errors(
            to_sensor(back_project(depth, cam.intrinsic, cam.extrinsic)),
            truth.intrinsic,
            truth.extrinsic,
            sensor_depth,
        )
        errors.append(error)
        per_view.append(
            {
                "view": k,
                "photo": names[k],
                "size": list(depth.shape),
                "mae": float(error.mean()) if error.size else None,
            }
        )
    surface = np.concatenate(
        [back_project(d, c.intrinsic, c.extrinsic) for d, c in zip(sensor_depths, theirs, strict=True)]
    )
    tree = cKDTree(surface)
    clouds = [
        _check_cloud(ply, tree, to_sensor, len(per_view), pixels, near)
        for ply in plys or [run / "points" / "scene.ply"]
    ]
    every = np.concatenate(errors) if errors else np.zeros(0)
    view_maes = [float(v["mae"]) for v in per_view if v["mae"] is not None]  # type: ignore[arg-type]
    return SensorCheck(
        views=len(per_view),
        alignment_scale=scale,
        near=near,
        depth_mae=float(every.mean()) if every.size else None,
        depth_mae_median_view=float(np.median(view_maes)) if view_maes else None,
        per_view=per_view,
        clouds=clouds,
    )


def _check_cloud(
    ply: Path,
    surface: cKDTree,
    to_sensor: Callable[[np.ndarray], np.ndarray],
    views: int,
    pixels: int,
    near: float,
) -> CloudCheck:
    vertices = load_ply_points(_require(ply, "fused cloud"))
    entry = CloudCheck(
        ply=str(ply),
        points=len(vertices),
        points_per_view=len(vertices) / max(views, 1),
        fused_pixel_share=len(vertices) / max(pixels, 1),
    )
    if len(vertices):
        distance, _ = surface.query(to_sensor(vertices))
        entry.median_distance = float(np.median(distance))
        entry.share_near = float((distance <= near).mean())
    return entry


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m mscvp_lit.evaluation.sensor",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--out", type=Path, required=True, help="python -m mscvp_lit.reconstruct's --out folder"
    )
    parser.add_argument(
        "--scan", type=Path, required=True, help="the sensor's frames: cams/, rendered_depth_maps/"
    )
    parser.add_argument(
        "--ply", type=Path, action="append", default=[], help="clouds to check (default: the run's)"
    )
    parser.add_argument(
        "--near", type=float, default=50.0, help="distance counted as on the surface (sensor units)"
    )
    parser.add_argument("--json", type=Path, help="also write the result here")
    args = parser.parse_args(argv)
    try:
        result = check_reconstruction(args.out, args.scan, args.ply, args.near)
    except DataFormatError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    text = json.dumps(result.to_dict(), indent=2)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
