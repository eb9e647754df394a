"""Gipuma's fusibile depth-map fusion, with MVSNet-style input, in torch (CPU or CUDA, following the inputs).

The paper fused its depth maps with fusibile (Galliani et al., "Massively Parallel Multiview Stereopsis
by Surface Normal Diffusion", ICCV 2015; repository kysucix/fusibile), fed the way MVSNet's
``mvsnet/depthfusion.py`` (repository YoYo000/MVSNet) feeds it. This module restates that rule; it
needs neither CUDA nor the compiled binary.

Input preparation (``depthfusion.py``): ``probability_filter`` zeroes the depth where probability <
``prob_threshold`` (0.8 in the released MSCVP scripts); ``mvsnet_to_gipuma_cam`` writes P = K [R | t];
``fake_colmap_normal`` writes the constant normal (1, 1, 1)/sqrt(3) wherever depth > 0; and
``depth_map_fusion`` calls fusibile with ``--depth_min=0.001 --depth_max=100000 --normal_thresh=360``
plus ``--disp_thresh`` (0.13) and ``--num_consistent`` (3).

The rule (``fusibile.cu``, kernel ``fusibile`` and ``fusibile_cu``; cameras from
``cameraGeometryUtils.h``, ``getCameraParameters``):

- Cameras: each P is decomposed and rebuilt as K_0 [R_i | t_i] with the *first* view's K for every view
  (K "assumed the same for all cameras"), and the focal length f is K_0[0,0] for every pair.
  ``shared_intrinsics=False`` uses each view's own K instead.
- Views: ``selectViews`` is called without view selection, so every view is a source of every other;
  pair.txt plays no part. References are processed in index order, 0 first.
- Per reference pixel (x, y) (integer coordinates = pixel centres) with depth d: skip it when an earlier
  reference marked it *used*. X = M^-1 (d [x, y, 1] - p_4) (M, p_4: P's left 3x3 and last column). For
  every other view j: project X (pixel x_j, depth z_j); skip j unless 0 <= x_j < W and 0 <= y_j < H;
  sample j's depth d_j bilinearly at x_j (CUDA linear texture, clamped at the border, zeros of filtered
  pixels included). With baseline b = |C_ref - C_j|, view j is *consistent* when
  |f b / z_j - f b / d_j| < disp_thresh (the disparity test of ``disparityDepthConversion_cu2``).
  The normal-angle test that follows always passes here: MVSNet's normals are constant and
  ``--normal_thresh=360`` exceeds any angle, so it is left out.
- A consistent view adds the back-projection of its pixel *truncated to integers*, (int x_j, int y_j),
  at the sampled depth d_j, and its image sampled bilinearly at x_j. The point is the mean of X and those
  points, its colour the mean of the reference pixel's and those samples, truncated to an integer.
- When at least ``num_consistent`` views are consistent the point is stored and the truncated pixels of
  the consistent views are marked used (so a later reference skips them). Stored points with a zero
  coordinate are dropped (zero is fusibile's "no point" marker, ``copy_point_cloud_to_host``).
- No depth-range test: ``--depth_min``/``--depth_max`` are parsed but the kernel never reads them, and a
  reference pixel of depth 0 is not skipped (it back-projects to the camera centre and, in practice,
  never finds consistent views); a source depth of 0 gives an infinite disparity and fails the test.

What differs, and why:

- Colour: fusibile averages the grey image (``-color_processing`` is not passed; the PLY gets r = g = b);
  here each RGB channel is averaged the same way, which keeps colour and does not touch geometry.
- Arithmetic: fusibile works in float32 with the texture unit's 8-bit interpolation weights; here the
  geometry is float64 with exact bilinear weights (elementwise ops only, so CPU and CUDA agree). Points
  can differ in the last float32 digits and a pixel exactly at a threshold can flip.
- The probability filter keeps probability >= threshold (MVSNet's ``depth[prob < t] = 0``); the
  geometric presets keep confidence > threshold.
- Taller images (``image_rows``): the released ``depthfusion.py`` hands fusibile the uncropped 1600x1200
  DTU images with 1600x1184 depth maps. fusibile sizes its loops and inside-image tests by the images
  and samples depth through a texture (``cudaAddressModeWrap`` with unnormalised coordinates, which CUDA
  treats as clamping), so rows 1184-1199 read row 1183's depth, as references and as sources. With
  ``image_rows`` the filtered depth maps are extended by repeating their last row; the images here are
  the cropped ones, so the extra rows' colours repeat the last image row too (colour only).
- Non-finite averaged points are dropped (fusibile writes them as the origin); fusibile's 64-view limit
  (``MAX_IMAGES``) does not apply.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import torch
from torch import Tensor

from mscvp_lit.fusion.inputs import FusionInputs
from mscvp_lit.fusion.settings import MethodSettings, option


@dataclass(frozen=True)
class FusibileCameras:
    """Per-view camera constants as Python floats (float64, device independent).

    projection [V][3][4] P = K [R | t]; m_inv [V][3][3] inverse of P's left 3x3; p4 [V][3] P's last
    column; centres [V][3] camera centres; focal [V] the f of the disparity test.
    """

    projection: list[list[list[float]]]
    m_inv: list[list[list[float]]]
    p4: list[list[float]]
    centres: list[list[float]]
    focal: list[float]

    def baseline(self, ref: int, src: int) -> float:
        return float(np.linalg.norm(np.subtract(self.centres[ref], self.centres[src])))


@dataclass(frozen=True)
class FusibileResult:
    """points [N,3] float32, colors [N,3] uint8 (numpy, reference-major then row-major order);
    kept [V,H,W] bool: reference pixels that produced a point; skipped [V,H,W] bool: pixels not tried
    because an earlier reference had used them. Masks are on the inputs' device."""

    points: np.ndarray
    colors: np.ndarray
    kept: Tensor
    skipped: Tensor


def fusibile_cameras(intrinsics: Tensor, extrinsics: Tensor, shared_intrinsics: bool) -> FusibileCameras:
    """Cameras as fusibile builds them (``intrinsics`` [V,3,3], ``extrinsics`` [V,4,4] world-to-camera)."""
    k = intrinsics.detach().cpu().double().numpy()
    e = extrinsics.detach().cpu().double().numpy()
    if shared_intrinsics:
        k = np.broadcast_to(k[:1], k.shape)
    projection = k @ e[:, :3, :4]
    m_inv = np.linalg.inv(projection[:, :, :3])
    p4 = projection[:, :, 3]
    centres = -np.einsum("vij,vj->vi", m_inv, p4)
    return FusibileCameras(
        projection=projection.tolist(),
        m_inv=m_inv.tolist(),
        p4=p4.tolist(),
        centres=centres.tolist(),
        focal=k[:, 0, 0].tolist(),
    )


def _backproject(m_inv: list[list[float]], p4: list[float], x: Tensor, y: Tensor, d: Tensor) -> Tensor:
    """World points [3,N] of pixels x, y [N] at depths d [N]: M^-1 (d [x, y, 1] - p_4)."""
    q = (d * x - p4[0], d * y - p4[1], d - p4[2])
    return torch.stack([row[0] * q[0] + row[1] * q[1] + row[2] * q[2] for row in m_inv])


def _project(projection: list[list[float]], points: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Pixel x, y [N] and depth z [N] of world points [3,N] (x, y are NaN/inf where z = 0)."""
    u, v, z = (row[0] * points[0] + row[1] * points[1] + row[2] * points[2] + row[3] for row in projection)
    return u / z, v / z, z


def _bilinear(image: Tensor, x: Tensor, y: Tensor) -> Tensor:
    """Sample ``image`` [H,W] or [H,W,C] at x, y [N] (0 <= x < W, 0 <= y < H) bilinearly with the border
    clamped, like a CUDA linear texture read at (x + 0.5, y + 0.5): [N] or [N,C] float64."""
    height, width = image.shape[:2]
    flat = image.reshape(height * width, -1)
    x0f, y0f = torch.floor(x), torch.floor(y)
    fx, fy = (x - x0f)[:, None], (y - y0f)[:, None]
    x0 = x0f.long().clamp(0, width - 1)
    y0 = y0f.long().clamp(0, height - 1)
    x1 = (x0 + 1).clamp(max=width - 1)
    y1 = (y0 + 1).clamp(max=height - 1)

    def tap(yy: Tensor, xx: Tensor) -> Tensor:
        return flat[yy * width + xx].double()

    top = (1 - fx) * tap(y0, x0) + fx * tap(y0, x1)
    bottom = (1 - fx) * tap(y1, x0) + fx * tap(y1, x1)
    sampled = (1 - fy) * top + fy * bottom
    return sampled[:, 0] if image.ndim == 2 else sampled


def _clamped_rows(depths: Tensor, images: Tensor | None, rows: int) -> tuple[Tensor, Tensor | None]:
    """Depths [V,H,W] (and images [V,H,W,3]) extended to ``rows`` rows by repeating the last row, what
    fusibile's clamped texture reads return below the depth map."""
    height = depths.shape[1]
    if rows < height:
        raise ValueError(f"fusibile: image_rows {rows} is less than the depth maps' {height} rows")
    extra = rows - height
    depths = torch.cat([depths, depths[:, -1:].expand(-1, extra, -1)], dim=1)
    if images is not None:
        images = torch.cat([images, images[:, -1:].expand(-1, extra, -1, -1)], dim=1)
    return depths, images


def fuse_fusibile(inputs: FusionInputs, settings: FusibileSettings) -> FusibileResult:
    """Fuse checked inputs with fusibile's rule (see the module docstring).

    Args:
        inputs: depths [V,H,W], confidences [V,H,W] (probabilities), intrinsics [V,3,3], extrinsics
            [V,4,4], images [V,H,W,3] uint8 or None (then all points are grey 128).
        settings: probability threshold, disparity threshold, number of consistent views, intrinsics mode,
            image rows.

    Returns ``kept`` / ``skipped`` [V, rows, W] with rows = ``settings.image_rows`` or H.
    """
    depth_t, conf_t, k_t, e_t, image_t = inputs
    num_views, height, width = depth_t.shape
    device = depth_t.device
    # MVSNet's probability_filter runs first: later bilinear reads see the zeros
    depths = torch.where(conf_t >= settings.conf_threshold, depth_t, torch.zeros_like(depth_t))
    if settings.image_rows is not None and settings.image_rows != height:
        depths, image_t = _clamped_rows(depths, image_t, settings.image_rows)
        height = settings.image_rows
    cams = fusibile_cameras(k_t, e_t, settings.shared_intrinsics)
    used = torch.zeros((num_views, height * width), dtype=torch.bool, device=device)
    kept = torch.zeros_like(used)
    skipped = used.clone()
    all_points: list[np.ndarray] = []
    all_colors: list[np.ndarray] = []
    for ref in range(num_views):
        skipped[ref] = used[ref]
        active = torch.nonzero(~used[ref]).squeeze(1)  # flat pixel indices, ascending
        x_ref, y_ref = (active % width).double(), torch.div(active, width, rounding_mode="floor").double()
        points = _backproject(
            cams.m_inv[ref], cams.p4[ref], x_ref, y_ref, depths[ref].view(-1)[active].double()
        )
        point_sum = points.clone()
        color_sum = image_t[ref].reshape(-1, 3)[active].double() if image_t is not None else None
        count = torch.zeros(active.numel(), dtype=torch.int64, device=device)
        marks: list[tuple[int, Tensor, Tensor]] = []  # later views: consistent positions, their pixels
        for src in range(num_views):
            if src == ref:
                continue
            x, y, z = _project(cams.projection[src], points)
            inside = (x >= 0) & (x < width) & (y >= 0) & (y < height)
            x = torch.where(inside, x, torch.zeros_like(x))
            y = torch.where(inside, y, torch.zeros_like(y))
            d_src = _bilinear(depths[src], x, y)
            fb = cams.focal[ref] * cams.baseline(ref, src)
            consistent = inside & ((fb / z - fb / d_src).abs() < settings.disp_threshold)
            pos = torch.nonzero(consistent).squeeze(1)
            if pos.numel() == 0:
                continue
            x, y = x[pos], y[pos]
            x_int, y_int = torch.floor(x), torch.floor(y)
            point_sum[:, pos] += _backproject(cams.m_inv[src], cams.p4[src], x_int, y_int, d_src[pos])
            if color_sum is not None and image_t is not None:
                color_sum[pos] += _bilinear(image_t[src], x, y)
            count[pos] += 1
            if src > ref:  # marks on views already processed have no effect
                marks.append((src, pos, y_int.long() * width + x_int.long()))
        stored = count >= settings.min_views
        for src, pos, pixels in marks:
            used[src, pixels[stored[pos]]] = True
        mean = (point_sum / (count + 1).double()).float()
        out = stored & (mean != 0).all(0) & torch.isfinite(mean).all(0)
        kept[ref, active[out]] = True
        all_points.append(mean[:, out].T.cpu().numpy())
        if color_sum is not None:
            color = torch.floor(color_sum[out] / (count[out] + 1).double()[:, None]).clamp(0, 255)
            all_colors.append(color.to(torch.uint8).cpu().numpy())
        else:
            all_colors.append(np.full((int(out.sum()), 3), 128, dtype=np.uint8))
    shape = (num_views, height, width)
    return FusibileResult(
        points=np.concatenate(all_points).astype(np.float32, copy=False),
        colors=np.concatenate(all_colors),
        kept=kept.view(shape),
        skipped=skipped.view(shape),
    )


@dataclass(frozen=True)
class FusibileSettings(MethodSettings):
    """fusibile settings (see ``fusibile.py``).

    conf_threshold: depths with probability below it are zeroed first (MVSNet's ``probability_filter``:
        a pixel survives when probability >= the threshold). disp_threshold: fusibile ``--disp_thresh``.
    min_views: ``--num_consistent``. shared_intrinsics: build every camera from the first view's K, as
        fusibile does (False: each view's own K). image_rows: None, or the height of the images fusibile
        is handed when it exceeds the depth maps': the released ``depthfusion.py`` copies the uncropped
        1600x1200 DTU images beside 1600x1184 depth maps, fusibile runs over the images' rows and its
        clamped texture reads give rows 1184-1199 the depth of row 1183 (``image_rows=1200`` reproduces
        that; None fuses the depth maps' own rows, the paper's 1184 crop).
    """

    method: ClassVar[str] = "fusibile"
    needs_pairs: ClassVar[bool] = False  # every view is checked against all the others

    conf_threshold: float
    disp_threshold: float = field(metadata=option(float, "override (fusibile)"))
    min_views: int
    shared_intrinsics: bool = True
    image_rows: int | None = field(
        default=None, metadata=option(int, "fusibile: rows of the images (1200: the released DTU run)")
    )

    def __post_init__(self) -> None:
        if not 0 <= self.conf_threshold <= 1:
            raise ValueError(f"fusibile: conf_threshold must be in [0, 1], got {self.conf_threshold!r}")
        if not self.disp_threshold > 0:
            raise ValueError(f"fusibile: disp_threshold must be > 0, got {self.disp_threshold!r}")
        if isinstance(self.min_views, bool) or not isinstance(self.min_views, int) or self.min_views < 0:
            raise ValueError(f"fusibile: min_views must be an integer >= 0, got {self.min_views!r}")
        if not isinstance(self.shared_intrinsics, bool):
            raise ValueError(
                f"fusibile: shared_intrinsics must be true/false, got {self.shared_intrinsics!r}"
            )
        rows = self.image_rows
        if rows is not None and (isinstance(rows, bool) or not isinstance(rows, int) or rows < 1):
            raise ValueError(f"fusibile: image_rows must be a positive integer or null, got {rows!r}")

    def fuse(self, inputs: FusionInputs, pairs: list[list[int]] | None) -> tuple[np.ndarray, np.ndarray]:
        result = fuse_fusibile(inputs, self)
        return result.points, result.colors
