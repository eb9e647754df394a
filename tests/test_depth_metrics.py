"""Depth metrics: values against hand computations, batch-order independence, empty input."""

from __future__ import annotations

import math

import torch

from mscvp_lit.evaluation.depth_metrics import DepthMetrics, PyramidDepthMetrics, resize_depth_nearest


def test_depth_metrics_match_hand_computation() -> None:
    gt = torch.tensor([[[100.0, 200.0], [300.0, 0.0]]])
    pred = torch.tensor([[[101.0, 195.0], [309.0, 50.0]]])
    mask = gt > 0
    metric = DepthMetrics(thresholds=(2.0, 8.0))
    metric.update(pred, gt, mask)
    out = metric.compute()
    errors = [1.0, 5.0, 9.0]
    assert math.isclose(float(out["mae"]), sum(errors) / 3)
    assert math.isclose(float(out["rmse"]), math.sqrt(sum(e * e for e in errors) / 3))
    assert math.isclose(float(out["abs_rel"]), (1 / 100 + 5 / 200 + 9 / 300) / 3)
    assert math.isclose(float(out["thres2mm"]), 1 / 3)
    assert math.isclose(float(out["thres8mm"]), 2 / 3)


def test_metrics_are_pixel_weighted_across_batches() -> None:
    torch.manual_seed(0)
    gt = torch.rand(4, 8, 8) * 500 + 500
    pred = gt + torch.randn(4, 8, 8) * 5
    mask = torch.rand(4, 8, 8) > 0.3
    whole = DepthMetrics()
    whole.update(pred, gt, mask)
    split = DepthMetrics()
    for i in range(4):
        split.update(pred[i : i + 1], gt[i : i + 1], mask[i : i + 1])
    for key, value in whole.compute().items():
        assert torch.allclose(value, split.compute()[key]), key


def test_empty_metrics_are_nan_not_zero() -> None:
    metric = DepthMetrics()
    metric.update(torch.ones(1, 2, 2), torch.zeros(1, 2, 2), torch.zeros(1, 2, 2, dtype=torch.bool))
    assert math.isnan(float(metric.compute()["mae"]))


def test_pyramid_metrics_names_levels_and_downsamples_gt() -> None:
    gt = torch.arange(1, 65, dtype=torch.float32).reshape(1, 8, 8)
    mask = torch.ones_like(gt, dtype=torch.bool)
    metrics = PyramidDepthMetrics("val")
    coarse_gt, _ = resize_depth_nearest(gt, mask, (4, 4))
    assert torch.equal(coarse_gt, gt[:, ::2, ::2])
    metrics.update(gt, [coarse_gt + 1.0, gt], gt, mask)  # coarsest first
    out = metrics.compute()
    assert out["val/mae"] == 0.0
    assert math.isclose(out["val/stage0/mae"], 1.0)
    assert out["val/stage1/mae"] == 0.0
