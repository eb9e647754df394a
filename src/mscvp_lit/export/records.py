"""Per-view test results, moved off the device as plain numpy so that they can be gathered and buffered."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from torch import Tensor

from mscvp_lit.types import MVSBatch, TestStepOutput


@dataclass
class ViewRecord:
    """One reference view's test output (CPU, numpy).

    depth, confidence: [H,W] float32. image: [H,W,3] uint8 RGB at the depth's size.
    intrinsic: [3,3] float64 at the depth's size. extrinsic: [4,4] float64 world-to-camera.
    depth_gt: [H,W] float32 (0 where unknown) or None. levels: coarsest first, each ``depth``, ``hyp_min``,
    ``hyp_max`` as [h,w] float32, kept only for the views that get a range figure.
    nonfinite_pixels: pixels whose depth or confidence was NaN or inf, set to 0 (invalid) in both maps;
    such a view is not fused. unseen_fraction: fraction of the depth map no source view sees (None: the
    network does not say).
    """

    scan: str
    view: int
    depth: np.ndarray
    confidence: np.ndarray
    image: np.ndarray
    intrinsic: np.ndarray
    extrinsic: np.ndarray
    depth_min: float
    depth_max: float
    depth_gt: np.ndarray | None = None
    levels: list[dict[str, np.ndarray]] | None = None
    nonfinite_pixels: int = 0
    unseen_fraction: float | None = None


def _numpy(tensor: Tensor, dtype: Any = np.float32) -> np.ndarray:
    return tensor.detach().float().cpu().numpy().astype(dtype, copy=False)


def _zero_nonfinite(depth: np.ndarray, confidence: np.ndarray) -> int:
    """Set the pixels whose depth or confidence is NaN or inf to 0 in both maps (in place); their count."""
    bad = ~(np.isfinite(depth) & np.isfinite(confidence))
    depth[bad] = 0.0
    confidence[bad] = 0.0
    return int(bad.sum())


def records_from_batch(
    outputs: TestStepOutput, batch: MVSBatch, keep_levels: set[tuple[str, int]] | None = None
) -> list[ViewRecord]:
    """Split a test batch and the ``test_step`` outputs into per-view records.

    Args:
        outputs: the :class:`~mscvp_lit.types.TestStepOutput` of the batch (depth, confidence [B,H,W]).
        batch: the MVSBatch (reference view at index 0).
        keep_levels: (scan, view) pairs whose per-level outputs are kept (None: none).
    """
    for key in ("depth", "confidence"):
        if not isinstance(outputs, dict) or key not in outputs:
            raise KeyError(f"test_step output lacks {key!r}; expected keys depth, confidence, levels")
    depth = outputs["depth"]
    confidence = outputs["confidence"]
    if depth.ndim != 3 or confidence.shape != depth.shape:
        raise ValueError(
            f"test_step output: depth {tuple(depth.shape)} and confidence {tuple(confidence.shape)} must be [B,H,W]"
        )
    batch_size, height, width = depth.shape
    records = []
    for b in range(batch_size):
        scan = str(batch["scan"][b])
        view = int(batch["view_ids"][b, 0])
        image = batch["images"][b, 0].detach().float().clamp(0, 1).mul(255).round().byte().permute(1, 2, 0)
        image_np = image.cpu().numpy()
        intrinsic = batch["intrinsics"][b, 0].detach().double().cpu().numpy().copy()
        img_h, img_w = image_np.shape[:2]
        if (img_h, img_w) != (height, width):
            # bring image and K to the depth map's size (K rows 0-1 scale with the height ratio)
            image_np = cv2.resize(image_np, (width, height), interpolation=cv2.INTER_AREA)
            intrinsic[:2] *= height / img_h
        depth_gt = None
        if "depth" in batch:
            gt = batch["depth"][b].detach().float()
            if "mask" in batch:
                gt = gt * batch["mask"][b].to(gt.dtype)
            depth_gt = gt.cpu().numpy().astype(np.float32)
            if depth_gt.shape != (height, width):
                depth_gt = np.asarray(
                    cv2.resize(depth_gt, (width, height), interpolation=cv2.INTER_NEAREST), dtype=np.float32
                )
        levels = None
        if keep_levels is not None and (scan, view) in keep_levels and "levels" in outputs:
            levels = [
                {k: _numpy(level[k][b]) for k in ("depth", "hyp_min", "hyp_max")}
                for level in outputs["levels"]
            ]
        depth_np, confidence_np = _numpy(depth[b]).copy(), _numpy(confidence[b]).copy()
        nonfinite = _zero_nonfinite(depth_np, confidence_np)
        unseen = outputs.get("unseen_fraction")
        records.append(
            ViewRecord(
                scan=scan,
                view=view,
                depth=depth_np,
                confidence=confidence_np,
                image=np.ascontiguousarray(image_np),
                intrinsic=intrinsic,
                extrinsic=batch["extrinsics"][b, 0].detach().double().cpu().numpy().copy(),
                depth_min=float(batch["depth_min"][b]),
                depth_max=float(batch["depth_max"][b]),
                depth_gt=depth_gt,
                levels=levels,
                nonfinite_pixels=nonfinite,
                unseen_fraction=None if unseen is None else float(unseen[b]),
            )
        )
    return records
