"""Colourised previews and the depth-search-range figure."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from mscvp_lit.visualization import (
    colorize_confidence,
    colorize_depth,
    colorize_error,
    depth_range_figure,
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
    from mscvp_lit.visualization import colour_bar, preview_panel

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
