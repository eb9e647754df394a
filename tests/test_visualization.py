"""Colourised previews and the depth-search-range figure."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from mscvp_lit.export.visualization import (
    ERROR_PERCENTILE,
    colorize,
    colorize_confidence,
    colorize_depth,
    colorize_error,
    depth_range_figure,
    error_scale,
    write_png,
)


def test_colorize_maps_range_and_blacks_out_invalid() -> None:
    depth = np.tile(np.linspace(500, 900, 50, dtype=np.float32), (20, 1))
    depth[:5] = 0
    rgb = colorize_depth(depth, 500, 900)
    assert rgb.shape == (20, 50, 3) and rgb.dtype == np.uint8
    assert (rgb[:5] == 0).all() and (rgb[5:].sum(-1) > 0).all()
    # the ends of the range get the colormap's ends (turbo: dark blue -> dark red)
    assert rgb[10, 0, 2] > rgb[10, 0, 0] and rgb[10, -1, 0] > rgb[10, -1, 2]
    conf = colorize_confidence(np.array([[0.0, 1.0]]))
    assert conf[0, 1].astype(int).sum() > conf[0, 0].astype(int).sum()


def test_error_preview_is_black_outside_the_mask_and_saturates() -> None:
    gt = np.full((4, 4), 600.0)
    pred = gt + np.array([0.0, 1.0, 5.0, 50.0])[None]
    mask = np.ones((4, 4), bool)
    mask[0] = False
    rgb = colorize_error(pred, gt, mask, vmax=5.0)
    assert (rgb[0] == 0).all()
    np.testing.assert_array_equal(rgb[1, 2], rgb[1, 3])  # both at or above vmax
    assert not np.array_equal(rgb[1, 0], rgb[1, 2])


def _levels() -> list[dict[str, np.ndarray]]:
    """Three levels, coarsest first, with ranges that narrow towards the finest level around a slope."""
    levels = []
    for i, half_width in enumerate([2.0, 10.0, 60.0]):
        h, w = 32 // 2**i, 48 // 2**i
        cols = (np.arange(w) + 0.5) * 2**i
        depth = np.tile(600 + cols, (h, 1))
        levels.append({"depth": depth, "hyp_min": depth - half_width, "hyp_max": depth + half_width})
    return levels[::-1]


def test_range_figure_draws_band_prediction_and_gt(tmp_path: Path) -> None:
    levels = _levels()
    gt = np.tile(600 + np.arange(48) + 0.5, (32, 1))
    figure = depth_range_figure(levels, gt, title="scan1 view 0")
    assert figure.dtype == np.uint8 and figure.shape[1] == 800
    assert figure.shape[0] > 3 * 150  # one panel per level
    red = (figure[..., 0] > 180) & (figure[..., 1] < 90) & (figure[..., 2] < 90)
    green = (figure[..., 1] > 120) & (figure[..., 0] < 60) & (figure[..., 2] < 90)
    band = np.all(np.abs(figure.astype(int) - [173, 206, 240]) < 8, axis=-1)
    assert red.sum() > 100 and green.sum() > 100 and band.sum() > 1000
    # the coarsest (top) panel has the widest band
    panels = np.array_split(band[24:], 3)
    assert panels[0].sum() > panels[1].sum() > panels[2].sum()
    without_gt = depth_range_figure(levels, None)
    green2 = (without_gt[..., 1] > 120) & (without_gt[..., 0] < 60) & (without_gt[..., 2] < 90)
    assert green2.sum() == 0
    path = write_png(tmp_path / "fig" / "range.png", figure)
    np.testing.assert_array_equal(cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB), figure)
    assert not list(path.parent.glob("*.tmp"))


def test_range_figure_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match="no levels"):
        depth_range_figure([])
    with pytest.raises(ValueError, match="row_fraction"):
        depth_range_figure(_levels(), row_fraction=1.5)


def test_preview_panel_is_at_least_320_wide_over_its_colour_bar() -> None:
    from mscvp_lit.export.visualization import colour_bar, preview_panel

    depth = np.linspace(500.0, 900.0, 48 * 64).reshape(48, 64)
    rgb = colorize_depth(depth, 500.0, 900.0)
    panel = preview_panel(rgb, 500.0, 900.0, cv2.COLORMAP_TURBO, "depth")
    assert panel.shape[1] == 320 and panel.shape[0] == 48 * 5 + colour_bar(320, 0, 1, 0, "x").shape[0]
    # whole-factor nearest enlargement: each map pixel is a 5x5 block of its colour
    assert (panel[:5, :5] == rgb[0, 0]).all() and (panel[235:240, 315:320] == rgb[-1, -1]).all()
    # the bar runs from the colour of vmin (left) to that of vmax (right)
    bar = panel[48 * 5 + 2]
    assert (np.abs(bar[0].astype(int) - colorize_depth(np.array([[500.0]]), 500, 900)[0, 0]) <= 2).all()
    assert (np.abs(bar[-1].astype(int) - colorize_depth(np.array([[900.0]]), 500, 900)[0, 0]) <= 2).all()
    wide = np.zeros((10, 400, 3), np.uint8)
    assert preview_panel(wide, 0, 1, cv2.COLORMAP_JET, "e").shape[1] == 400  # never shrunk


def _ramp_error_view() -> tuple[np.ndarray, np.ndarray]:
    """(prediction, GT) [48, 64] on DTU's depth range: errors rising from 0 to 60 mm across the columns,
    no ground truth in the top 5 rows."""
    gt = np.full((48, 64), 700.0, np.float32)
    gt[:5] = 0
    error = np.tile(np.linspace(0.0, 60.0, 64, dtype=np.float32), (48, 1))
    return gt + error, gt


def test_error_preview_scale_shows_the_structure_of_the_errors(tmp_path: Path) -> None:
    """The written error preview must not saturate at 2 % of the depth range (12.8 mm on DTU's 425-1065 mm,
    where most of these 0-60 mm errors would all be dark red): its scale ends at the 95th percentile."""
    from mscvp_lit.export import RunLayout, ViewFiles, ViewRecord

    depth, gt = _ramp_error_view()
    image = np.zeros((48, 64, 3), np.uint8)
    record = ViewRecord(
        "scan1", 0, depth, np.ones_like(depth), image, np.eye(3), np.eye(4), 425.0, 1065.0, gt
    )
    layout = RunLayout(tmp_path)
    ViewFiles(maps=False, cameras=False, images=False).write(layout, record)
    panel = cv2.cvtColor(cv2.imread(str(layout.preview("scan1", 0, "error"))), cv2.COLOR_BGR2RGB)
    factor = panel.shape[1] // 64
    error_map = panel[: 48 * factor : factor, ::factor][5:]  # one pixel per map pixel, GT rows only
    top = colorize(np.array([[1.0]]), 0.0, 1.0, colormap=cv2.COLORMAP_JET)[0, 0]
    saturated = np.all(error_map == top, axis=-1).mean()
    assert saturated < 0.1, saturated
    assert len({tuple(c) for c in error_map.reshape(-1, 3)}) > 30  # a ramp of colours, not one red


def test_error_scale_is_a_robust_percentile_or_the_fixed_clip() -> None:
    depth, gt = _ramp_error_view()
    mask = gt > 0
    vmax, how = error_scale(depth, gt, mask)
    assert vmax == pytest.approx(np.percentile(np.abs(depth - gt)[mask], ERROR_PERCENTILE))
    assert 50.0 < vmax < 60.0 and how == "clip: 95th percentile"
    depth[10, 10] = 1e6  # one outlier does not move the scale
    assert error_scale(depth, gt, mask)[0] == pytest.approx(vmax, rel=1e-3)
    assert error_scale(depth, gt, mask, vmax=5.0) == (5.0, "fixed clip (error_vmax)")
    assert error_scale(gt, gt, mask) == (1.0, "clip: 95th percentile")  # no error at all
    with pytest.raises(ValueError, match=r"error_vmax=0\.0: .* must be > 0 .* or null"):
        error_scale(depth, gt, mask, vmax=0.0)


def test_error_bar_has_a_unit_a_clipping_mark_and_a_key_for_black_pixels() -> None:
    from mscvp_lit.export.visualization import bar_labels, colour_bar, error_panel

    assert bar_labels(0.0, 42.125, "mm", clipped=True) == ("0 mm", ">= 42.12 mm")
    assert bar_labels(500.0, 900.0) == ("500", "900")
    depth, gt = _ramp_error_view()
    panel = error_panel(depth, gt, gt > 0)
    plain = colour_bar(320, 0.0, 1.0, cv2.COLORMAP_JET, "x")
    assert panel.shape == (48 * 5 + plain.shape[0] + 22, 320, 3)  # a key row under the bar
    assert (panel[5:25, :] == 0).all()  # no GT (top rows): black
    key = panel[-22:]
    assert (key[6:16, 2:12] == 0).all()  # the black square of the key
    assert (key[:, 14:] < 128).any() and (key[:, -100:] < 128).any()  # its text, and the scale note
    label_row = panel[-44:-22]
    assert (label_row[:, -80:] < 128).any()  # ">= X mm" at the top end
