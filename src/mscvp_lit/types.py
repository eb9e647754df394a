"""Data contracts shared by the data, network, loss, metric and test-time modules.

Every module that produces or consumes these dictionaries follows the shapes below.
``B`` batch, ``V`` views (reference first), ``D`` hypotheses, ``H x W`` input size,
``h x w`` the size of one pyramid level.
"""

from __future__ import annotations

from typing import NotRequired, TypedDict

from torch import Tensor


class MVSBatch(TypedDict):
    """One collated batch, as produced by every DataModule.

    images:      [B, V, 3, H, W] float32 RGB in [0, 1], reference view first, sources in pair.txt order.
    intrinsics:  [B, V, 3, 3] float32, K at the resolution of ``images``.
    extrinsics:  [B, V, 4, 4] float32, world-to-camera ``[R | t; 0 0 0 1]``.
    depth_min:   [B] float64, per-sample depth range (scene units, DTU: mm).
    depth_max:   [B] float64.
    depth:       [B, H, W] float32 ground-truth depth of the reference view (0 where unknown), if any.
    mask:        [B, H, W] bool, valid ground truth, if any.
    scan:        list[str] of length B, the scene name.
    view_ids:    [B, V] int64, the dataset's view ids (reference first).
    """

    images: Tensor
    intrinsics: Tensor
    extrinsics: Tensor
    depth_min: Tensor
    depth_max: Tensor
    depth: NotRequired[Tensor]
    mask: NotRequired[Tensor]
    scan: list[str]
    view_ids: Tensor


class LevelOutput(TypedDict):
    """What the network returns for one pyramid level.

    depth:          [B, h, w] expected depth at this level.
    hypotheses:     [B, D, h, w] depth hypotheses (plane sweeps are broadcast to full size).
    prob:           [B, D, h, w] softmax over D of ``logits``.
    logits:         [B, D, h, w] regularised cost (before softmax).
    strategy:       name of the hypothesis strategy that produced ``hypotheses`` (e.g. "dhs1").
    auf_confidence: [B, h, w] AUF confidence f in [0, 1] (only at levels with an AUF head).
    auf_sigma:      [B, h, w] unimodal-target spread (only at levels with an AUF head).
    seen:           [B, h, w] bool, False where no source view sees the pixel at any hypothesis (its
                    depth is then the coarser level's, or the range middle at the coarsest).
    """

    depth: Tensor
    hypotheses: Tensor
    prob: Tensor
    logits: Tensor
    strategy: str
    auf_confidence: NotRequired[Tensor]
    auf_sigma: NotRequired[Tensor]
    seen: NotRequired[Tensor]


class NetworkOutput(TypedDict):
    """Output of ``PyramidMVSNet.forward``.

    depth:       [B, H, W] final (finest-level) depth.
    confidence:  [B, H, W] photometric confidence of the final depth, in [0, 1] (0 where no source
                 sees the pixel).
    levels:      list of LevelOutput, COARSEST FIRST (stage order, as the plan and the paper number
                 them); levels[-1] is the finest. ``mscvp_lit.compat`` converts to the official
                 finest-first lists.
    unseen_fraction: [B] fraction of the final depth map's pixels that no source view sees.
    """

    depth: Tensor
    confidence: Tensor
    levels: list[LevelOutput]
    unseen_fraction: NotRequired[Tensor]


class TestLevelOutput(TypedDict):
    """One pyramid level of a test result.

    depth:   [B, h, w] the level's depth.
    hyp_min: [B, h, w] smallest depth hypothesis per pixel (with ``hyp_max``: the level's search range).
    hyp_max: [B, h, w] largest depth hypothesis per pixel.
    """

    depth: Tensor
    hyp_min: Tensor
    hyp_max: Tensor


class TestStepOutput(TypedDict):
    """What ``MVSModule.test_step`` returns per batch (detached), read by the test-time export.

    depth:      [B, H, W] final depth.
    confidence: [B, H, W] its confidence in [0, 1].
    levels:     list of TestLevelOutput, coarsest first.
    unseen_fraction: [B] fraction of each depth map that no source view sees (when the network says).
    """

    depth: Tensor
    confidence: Tensor
    levels: list[TestLevelOutput]
    unseen_fraction: NotRequired[Tensor]
