"""Colourised previews of depth / confidence / error maps and the depth-search-range figure (paper Fig. 3b).

Everything is drawn with numpy + OpenCV and returned as RGB uint8 arrays ``[H,W,3]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from mscvp_lit.formats import write_bytes_atomic

# RGB colours of the range figure
_BAND = (173, 206, 240)
_BAND_EDGE = (70, 130, 200)
_GT = (20, 150, 40)
_PRED = (220, 40, 40)
_AXIS = (60, 60, 60)
_TEXT = (20, 20, 20)


def colorize(
    values: np.ndarray,
    vmin: float,
    vmax: float,
    valid: np.ndarray | None = None,
    colormap: int = cv2.COLORMAP_TURBO,
) -> np.ndarray:
    """Map values [H,W] linearly from [vmin, vmax] through an OpenCV colormap; invalid pixels are black.

    Returns: RGB uint8 [H,W,3].
    """
    values = np.asarray(values, dtype=np.float64)
    valid = np.isfinite(values) if valid is None else np.asarray(valid, dtype=bool) & np.isfinite(values)
    scale = max(float(vmax) - float(vmin), 1e-12)
    normalised = np.clip((np.where(valid, values, vmin) - vmin) / scale, 0.0, 1.0)
    bgr = cv2.applyColorMap(np.round(normalised * 255).astype(np.uint8), colormap)
    rgb = bgr[..., ::-1].copy()
    rgb[~valid] = 0
    return rgb


def colorize_depth(depth: np.ndarray, depth_min: float, depth_max: float) -> np.ndarray:
    """Depth [H,W] in [depth_min, depth_max] (<= 0 = none) as RGB uint8 [H,W,3] (turbo)."""
    return colorize(depth, depth_min, depth_max, valid=np.asarray(depth) > 0)


def colorize_confidence(confidence: np.ndarray) -> np.ndarray:
    """Confidence [H,W] in [0, 1] as RGB uint8 [H,W,3] (inferno)."""
    return colorize(confidence, 0.0, 1.0, colormap=cv2.COLORMAP_INFERNO)


def colorize_error(depth: np.ndarray, depth_gt: np.ndarray, mask: np.ndarray, vmax: float) -> np.ndarray:
    """Absolute depth error [H,W] clipped at ``vmax`` where ``mask`` is true, as RGB uint8 [H,W,3]
    (black outside the mask)."""
    error = np.abs(np.asarray(depth, np.float64) - np.asarray(depth_gt, np.float64))
    return colorize(error, 0.0, vmax, valid=np.asarray(mask, bool), colormap=cv2.COLORMAP_JET)


ERROR_PERCENTILE = 95.0
"""The error preview's colour scale ends at this percentile of the view's errors (unless fixed)."""


def error_scale(
    depth: np.ndarray, depth_gt: np.ndarray, mask: np.ndarray, vmax: float | None = None
) -> tuple[float, str]:
    """(colour-scale maximum, how it was chosen) of a view's error preview: ``vmax`` where given (a
    fixed clip, the same for every view), else the :data:`ERROR_PERCENTILE` th percentile of the absolute
    errors where ``mask`` is true, so that the map shows where a view is worse than its typical error;
    the largest error where that percentile is 0, and 1 where there is no error at all."""
    if vmax is not None:
        if not vmax > 0:
            raise ValueError(
                f"error_vmax={vmax}: the error preview's colour-scale maximum must be > 0 (depth units, mm "
                "on DTU), or null for the 95th percentile of each view's errors"
            )
        return float(vmax), "fixed clip (error_vmax)"
    error = np.abs(np.asarray(depth, np.float64) - np.asarray(depth_gt, np.float64))
    values = error[np.asarray(mask, bool) & np.isfinite(error)]
    how = f"clip: {ERROR_PERCENTILE:g}th percentile"
    if values.size == 0:
        return 1.0, how
    top = float(np.percentile(values, ERROR_PERCENTILE))
    if top <= 0.0:
        top = float(values.max())
    return (top if top > 0.0 else 1.0), how


PREVIEW_MIN_WIDTH = 320
_BAR_HEIGHT = 14
_LABEL_HEIGHT = 22
_SWATCH = 10  # side of the invalid-pixel key's square


def bar_labels(vmin: float, vmax: float, unit: str = "", clipped: bool = False) -> tuple[str, str]:
    """The texts at the left and right ends of a colour bar: ``"0 mm"``, ``">= 12.5 mm"`` (``clipped``:
    larger values get the colour of ``vmax``)."""
    suffix = f" {unit}" if unit else ""
    return f"{vmin:.4g}{suffix}", f"{'>= ' if clipped else ''}{vmax:.4g}{suffix}"


def colour_bar(
    width: int,
    vmin: float,
    vmax: float,
    colormap: int,
    label: str,
    *,
    unit: str = "",
    clipped: bool = False,
    invalid_key: str | None = None,
    note: str | None = None,
) -> np.ndarray:
    """A horizontal colour bar (RGB uint8, ``width`` wide) from ``vmin`` (left) to ``vmax`` (right), with
    both values (:func:`bar_labels`, in ``unit``) and ``label`` written under it: [_BAR_HEIGHT +
    _LABEL_HEIGHT, width, 3]. ``invalid_key`` (what black pixels mean) and ``note`` (e.g. how the scale
    was chosen) add a key row of _LABEL_HEIGHT: a black square with ``invalid_key`` on the left, ``note``
    on the right."""
    ramp = np.tile(np.linspace(0.0, 1.0, width), (_BAR_HEIGHT, 1))
    bar = colorize(ramp, 0.0, 1.0, colormap=colormap)
    text = np.full((_LABEL_HEIGHT, width, 3), 255, np.uint8)
    low, high = bar_labels(vmin, vmax, unit, clipped)
    _put_text(text, low, (2, 15), 0.4)
    _put_text(text, label, (max((width - _text_width(label)) // 2, 0), 15), 0.4)
    _put_text(text, high, (max(width - _text_width(high) - 2, 0), 15), 0.4)
    rows = [bar, text]
    if invalid_key is not None or note is not None:
        key = np.full((_LABEL_HEIGHT, width, 3), 255, np.uint8)
        if invalid_key is not None:
            top = (_LABEL_HEIGHT - _SWATCH) // 2
            key[top : top + _SWATCH, 2 : 2 + _SWATCH] = 0
            _put_text(key, invalid_key, (2 + _SWATCH + 4, 15), 0.4)
        if note is not None:
            _put_text(key, note, (max(width - _text_width(note) - 2, 0), 15), 0.4)
        rows.append(key)
    return np.concatenate(rows, axis=0)


def _text_width(text: str, scale: float = 0.4) -> int:
    (width, _), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    return int(width)


def preview_panel(
    rgb: np.ndarray,
    vmin: float,
    vmax: float,
    colormap: int,
    label: str,
    min_width: int = PREVIEW_MIN_WIDTH,
    **bar: Any,
) -> np.ndarray:
    """A colourised map [H,W,3] enlarged by a whole factor (nearest, pixels stay visible) to at least
    ``min_width`` wide, over its colour bar (``bar``: the keywords of :func:`colour_bar`): RGB uint8
    [k*H + 36 (+ 22 with a key row), k*W, 3]."""
    factor = max(1, -(-min_width // rgb.shape[1]))
    big = np.repeat(np.repeat(rgb, factor, axis=0), factor, axis=1)
    return np.concatenate([big, colour_bar(big.shape[1], vmin, vmax, colormap, label, **bar)], axis=0)


def error_panel(
    depth: np.ndarray,
    depth_gt: np.ndarray,
    mask: np.ndarray,
    vmax: float | None = None,
    unit: str = "mm",
    min_width: int = PREVIEW_MIN_WIDTH,
) -> np.ndarray:
    """The error preview of a view: |depth - depth_gt| where ``mask`` is true, coloured (jet) from 0 to
    the :func:`error_scale` maximum, larger errors in its colour; over a bar in ``unit`` that reads
    ``>= <max>`` at its top, says how the scale was chosen and keys the black pixels (no ground truth)."""
    top, how = error_scale(depth, depth_gt, mask, vmax)
    rgb = colorize_error(depth, depth_gt, mask, top)
    return preview_panel(
        rgb,
        0.0,
        top,
        cv2.COLORMAP_JET,
        "|depth error|",
        min_width,
        unit=unit,
        clipped=True,
        invalid_key="no ground truth",
        note=how,
    )


def write_png(path: str | Path, rgb: np.ndarray) -> Path:
    """Write an RGB uint8 image atomically (temp file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, encoded = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError(f"could not encode PNG for {path}")
    write_bytes_atomic(path, encoded.tobytes())
    return path


def _put_text(canvas: np.ndarray, text: str, origin: tuple[int, int], scale: float = 0.45) -> None:
    cv2.putText(canvas, text, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, _TEXT, 1, cv2.LINE_AA)


def _polyline(
    canvas: np.ndarray, xs: np.ndarray, ys: np.ndarray, valid: np.ndarray, color: tuple[int, ...]
) -> None:
    """Draw connected runs of valid samples."""
    points = np.stack([xs, ys], axis=1).round().astype(np.int32)
    start = None
    for i in range(len(points) + 1):
        ok = i < len(points) and bool(valid[i])
        if ok and start is None:
            start = i
        elif not ok and start is not None:
            run = points[start:i]
            if len(run) == 1:
                cv2.circle(canvas, tuple(int(v) for v in run[0]), 1, color, -1, cv2.LINE_AA)
            else:
                cv2.polylines(canvas, [run.reshape(-1, 1, 2)], False, color, 1, cv2.LINE_AA)
            start = None


def depth_range_figure(
    levels: Sequence[dict[str, np.ndarray]],
    depth_gt: np.ndarray | None = None,
    mask_gt: np.ndarray | None = None,
    *,
    row_fraction: float = 0.5,
    panel_width: int = 800,
    panel_height: int = 180,
    title: str = "",
) -> np.ndarray:
    """The per-level depth search range along one image row (paper Fig. 3b).

    Args:
        levels: coarsest first (stage order); each with ``depth``, ``hyp_min``, ``hyp_max`` as [h,w] arrays.
        depth_gt: [H,W] ground truth at the finest size (0 / ``mask_gt`` false = unknown), or None.
        row_fraction: which row, as a fraction of the height (the same image row at every level).
    Returns:
        RGB uint8 image: one panel per level (coarsest on top), x = image column, y = depth; the band is
        [hyp_min, hyp_max], green = GT (nearest-sampled to the level's grid), red = prediction.
    """
    if not levels:
        raise ValueError("depth_range_figure: no levels given")
    if not 0.0 <= row_fraction <= 1.0:
        raise ValueError(f"depth_range_figure: row_fraction must be in [0, 1], got {row_fraction}")
    full_h, full_w = np.asarray(levels[-1]["depth"]).shape
    if depth_gt is not None:
        full_h, full_w = np.asarray(depth_gt).shape
    rows = []
    for level in levels:
        depth = np.asarray(level["depth"], dtype=np.float64)
        h, w = depth.shape
        r = round(row_fraction * (h - 1))
        entry = {
            "size": (h, w),
            "x": (np.arange(w) + 0.5) * full_w / w,
            "pred": depth[r],
            "lo": np.asarray(level["hyp_min"], dtype=np.float64)[r],
            "hi": np.asarray(level["hyp_max"], dtype=np.float64)[r],
        }
        if depth_gt is not None:
            gt = np.asarray(depth_gt, dtype=np.float64)
            valid = gt > 0 if mask_gt is None else (np.asarray(mask_gt, bool) & (gt > 0))
            gr = min(int(r * full_h / h), full_h - 1)
            gc = np.minimum((np.arange(w) * full_w / w).astype(np.int64), full_w - 1)
            entry["gt"], entry["gt_valid"] = gt[gr, gc], valid[gr, gc]
        rows.append(entry)
    finite = np.concatenate([np.r_[e["lo"], e["hi"], e["pred"]] for e in rows])
    finite = finite[np.isfinite(finite)]
    if depth_gt is not None:
        gts = np.concatenate([e["gt"][e["gt_valid"]] for e in rows])
        finite = np.r_[finite, gts]
    lo_all, hi_all = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    margin = 0.05 * max(hi_all - lo_all, 1e-6)
    y_lo, y_hi = lo_all - margin, hi_all + margin
    left, right, top, bottom = 70, 10, 22, 18
    plot_w, plot_h = panel_width - left - right, panel_height - top - bottom

    def to_px(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        px = left + x / full_w * plot_w
        py = top + (y_hi - y) / (y_hi - y_lo) * plot_h
        return px, py

    panels = []
    for index, e in enumerate(rows):  # coarsest on top
        canvas = np.full((panel_height, panel_width, 3), 255, np.uint8)
        band_ok = np.isfinite(e["lo"]) & np.isfinite(e["hi"])
        xs_lo, ys_lo = to_px(e["x"], e["lo"])
        xs_hi, ys_hi = to_px(e["x"], e["hi"])
        half = 0.5 * plot_w / len(e["x"])
        for i in np.nonzero(band_ok)[0]:  # one filled column per level pixel
            x0, x1 = round(xs_lo[i] - half), round(xs_lo[i] + half)
            cv2.rectangle(canvas, (x0, round(ys_hi[i])), (max(x1, x0), round(ys_lo[i])), _BAND, -1)
        _polyline(canvas, xs_lo, ys_lo, band_ok, _BAND_EDGE)
        _polyline(canvas, xs_hi, ys_hi, band_ok, _BAND_EDGE)
        if "gt" in e:
            gx, gy = to_px(e["x"], e["gt"])
            _polyline(canvas, gx, gy, e["gt_valid"], _GT)
        px_, py_ = to_px(e["x"], e["pred"])
        _polyline(canvas, px_, py_, np.isfinite(e["pred"]) & (e["pred"] > 0), _PRED)
        cv2.rectangle(canvas, (left, top), (left + plot_w, top + plot_h), _AXIS, 1)
        h, w = e["size"]
        width_mean = float(np.nanmean(e["hi"] - e["lo"])) if band_ok.any() else float("nan")
        _put_text(canvas, f"stage {index} ({w}x{h})  mean range {width_mean:.3g}", (left, top - 6))
        _put_text(canvas, f"{y_hi:.4g}", (2, top + 10), 0.38)
        _put_text(canvas, f"{y_lo:.4g}", (2, top + plot_h), 0.38)
        panels.append(canvas)
    header = np.full((24, panel_width, 3), 255, np.uint8)
    legend = f"{title}  band: [hyp_min, hyp_max]  red: prediction" + (
        "  green: GT" if depth_gt is not None else ""
    )
    _put_text(header, legend.strip(), (6, 16))
    return np.concatenate([header, *panels], axis=0)
