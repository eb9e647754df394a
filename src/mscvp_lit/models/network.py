"""``PyramidMVSNet``: a coarse-to-fine cost-volume pyramid built from injected components."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

import torch
from torch import Tensor, nn

from mscvp_lit.geometry.cameras import level_intrinsics, pyramid_sizes
from mscvp_lit.models.components.auf import AUFHead
from mscvp_lit.models.components.confidence import photometric_confidence
from mscvp_lit.models.components.cost_volume import CostVolume
from mscvp_lit.models.components.features import FeatureExtractor, extract_tiled, image_pyramid
from mscvp_lit.models.components.hypotheses import LevelContext
from mscvp_lit.models.components.precision import full_precision
from mscvp_lit.models.components.unet import (
    BATCHNORM_MODES,
    CostRegularizationUNet,
    RegularizerPolicy,
    normalises_with_batch_statistics,
    regularize_in_row_bands,
)
from mscvp_lit.models.components.warping import HomographyWarper
from mscvp_lit.models.plan import HypothesisPlan
from mscvp_lit.types import LevelOutput, NetworkOutput

MEMORY_FORMATS = ("auto", "channels_last", "contiguous")
INFERENCE_DTYPES: dict[str | None, torch.dtype | None] = {
    None: None,
    "float32": None,
    "bfloat16": torch.bfloat16,
    "float16": torch.float16,
}


class PyramidMVSNet(nn.Module):
    """Multi-view stereo on an image pyramid (CVP-MVSNet / MSCVP-MVSNet family).

    Args:
        feature: per-level feature extractor (shared by all views and levels).
        cost_volume: module ``(ref [B,C,r,w], warped [B,S,C,D,r,w]) -> [B,C',D,r,w]`` with
            ``output_channels(C)``.
        unet: callable ``in_channels -> regulariser policy`` whose ``select(role)`` returns the UNet for a
            plan entry (e.g. a ``functools.partial`` of ``SharedRegularizer``).
        plan: the per-level hypothesis plan (coarsest first).
        auf: callable ``in_channels -> AUFHead`` (or None) for the plan entry that sets ``auf: true``.
        warping: source-feature warper (default: consistent grid convention).
        num_levels: pyramid levels during training (``forward(num_levels=...)`` may change it).
        max_warp_elements: without gradients, warp the cost volume in row chunks so that one warped
            chunk holds at most this many elements (None: never chunk).
        max_feature_pixels: without gradients, run the feature extractor on at most this many pixels
            per call (one view, one band of rows at a time; None: all views at once).
        max_unet_elements: in inference (eval mode, no gradients), regularise the cost volume in bands of
            rows (with a halo, same result) so that the widest UNet activation of a band holds at most this
            many elements (None: never).
        memory_format: layout of the 2-D and 3-D convolutions' activations: "channels_last" (NHWC /
            NDHWC), "contiguous" (NCHW / NCDHW) or "auto" (channels-last on the CPU, where oneDNN is
            faster with it; contiguous elsewhere). Results are the same up to float rounding.
        inference_dtype: "bfloat16" or "float16" runs the learned layers (feature extractor, UNets, AUF
            head) under autocast of that dtype when no gradient is needed; None or "float32": no autocast.
            Training precision is the trainer's (``trainer.precision``).
        eval_num_levels: pyramid levels this network is evaluated with unless the caller says otherwise
            (None: ``num_levels``); the released eval.sh scripts use 5.
        eval_batchnorm: how its BatchNorm layers normalise at evaluation unless the caller says otherwise:
            "running" (running statistics, ``model.eval()``) or "batch" (the statistics of each level's
            whole cost volume, as the released eval.py scripts, which never call ``model.eval()``).

    Geometry (projections, hypotheses, sampling grids), the softmax over hypotheses, the depth
    expectation and the confidence always run in float32 or float64, outside any autocast region.
    """

    def __init__(
        self,
        feature: FeatureExtractor,
        cost_volume: CostVolume,
        unet: Callable[[int], RegularizerPolicy],
        plan: HypothesisPlan,
        auf: Callable[[int], AUFHead] | None = None,
        warping: HomographyWarper | None = None,
        num_levels: int = 3,
        max_warp_elements: int | None = 2**22,
        max_feature_pixels: int | None = 2**18,
        max_unet_elements: int | None = 2**25,
        memory_format: str = "auto",
        inference_dtype: str | None = None,
        eval_num_levels: int | None = None,
        eval_batchnorm: str = "running",
    ) -> None:
        super().__init__()
        if eval_batchnorm not in BATCHNORM_MODES:
            raise ValueError(f"eval_batchnorm must be one of {BATCHNORM_MODES}, got {eval_batchnorm!r}")
        if eval_num_levels is not None and eval_num_levels < len(plan):
            raise ValueError(
                f"eval_num_levels={eval_num_levels} is smaller than the plan's {len(plan)} levels"
            )
        if memory_format not in MEMORY_FORMATS:
            raise ValueError(f"memory_format must be one of {MEMORY_FORMATS}, got {memory_format!r}")
        if inference_dtype not in INFERENCE_DTYPES:
            raise ValueError(
                f"inference_dtype must be one of {list(INFERENCE_DTYPES)}, got {inference_dtype!r}"
            )
        if not isinstance(plan, HypothesisPlan):
            plan = HypothesisPlan(plan)  # type: ignore[arg-type]
        if num_levels < 1:
            raise ValueError(f"num_levels must be >= 1, got {num_levels}")
        if len(plan) > num_levels:
            raise ValueError(f"the plan has {len(plan)} levels but num_levels is {num_levels}")
        self.feature = feature
        self.cost_volume = cost_volume
        self.regularizers = unet(cost_volume.output_channels(feature.out_channels))
        self.plan = plan
        for stage in range(len(plan)):
            try:
                self.regularizers.select(plan.entry(stage).unet_role)
            except ValueError as err:
                raise ValueError(f"plan entry {stage}: {err}") from err
        self.auf: AUFHead | None = None
        if auf:  # None or an empty config node (auf=none) mean no AUF head
            if plan.auf_stage is None:
                raise ValueError("the network has an AUF head but no plan entry sets auf: true")
            if plan.auf_stage >= num_levels:
                raise ValueError(
                    f"the plan's AUF level {plan.auf_stage} does not exist with num_levels={num_levels}"
                )
            self.auf = auf(plan.entry(plan.auf_stage).num_hypotheses)
        self.warping = warping if warping is not None else HomographyWarper()
        self.num_levels = num_levels
        self.max_warp_elements = max_warp_elements
        self.max_feature_pixels = max_feature_pixels
        self.max_unet_elements = max_unet_elements
        self.memory_format = memory_format
        self.inference_dtype = INFERENCE_DTYPES[inference_dtype]
        self.eval_num_levels = num_levels if eval_num_levels is None else int(eval_num_levels)
        self.eval_batchnorm = eval_batchnorm

    def uses_channels_last(self, device: torch.device) -> bool:
        """Whether the convolutions run channels-last on ``device`` (``memory_format``, "auto" resolved)."""
        if self.memory_format == "auto":
            return device.type == "cpu"
        return self.memory_format == "channels_last"

    @contextlib.contextmanager
    def _learned_layers(self, device: torch.device) -> Iterator[None]:
        """Autocast to ``inference_dtype`` around the learned layers in inference (else the caller's)."""
        dtype = self.inference_dtype
        if dtype is None or torch.is_grad_enabled():
            yield
            return
        with torch.autocast(device.type, dtype=dtype):
            yield

    def _check_inputs(
        self, images: Tensor, intrinsics: Tensor, extrinsics: Tensor, depth_min: Tensor
    ) -> None:
        if images.dim() != 5 or images.shape[2] != 3:
            raise ValueError(f"images must be [B, V, 3, H, W], got {tuple(images.shape)}")
        batch, views = images.shape[:2]
        if views < 2:
            raise ValueError(f"need a reference and at least one source view, got V={views}")
        if intrinsics.shape != (batch, views, 3, 3):
            raise ValueError(
                f"intrinsics must be [B, V, 3, 3] = {(batch, views, 3, 3)}, got {tuple(intrinsics.shape)}"
            )
        if extrinsics.shape != (batch, views, 4, 4):
            raise ValueError(
                f"extrinsics must be [B, V, 4, 4] = {(batch, views, 4, 4)}, got {tuple(extrinsics.shape)}"
            )
        if depth_min.shape != (batch,):
            raise ValueError(f"depth_min/depth_max must be [B] = ({batch},), got {tuple(depth_min.shape)}")

    def _cost(
        self, ref_feature: Tensor, src_features: Tensor, hypotheses: Tensor, rot: Tensor, trans: Tensor
    ) -> Tensor:
        """Cost volume [B, C', D, h, w]; warped in row chunks when no gradient is needed and it is large."""
        batch, views, channels, height, width = src_features.shape
        per_row = batch * views * channels * hypotheses.shape[1] * width
        limit = self.max_warp_elements
        if torch.is_grad_enabled() or limit is None or per_row * height <= limit:
            warped = self.warping(src_features, rot, trans, hypotheses)
            return self.cost_volume(ref_feature, warped)
        rows = max(1, limit // per_row)
        cost: Tensor | None = None
        for start in range(0, height, rows):
            stop = min(start + rows, height)
            warped = self.warping(src_features, rot, trans, hypotheses, rows=(start, stop))
            chunk = self.cost_volume(ref_feature[:, :, start:stop], warped)
            del warped
            if cost is None:
                cost = chunk.new_empty(*chunk.shape[:3], height, width)
            cost[..., start:stop, :] = chunk
        assert cost is not None
        return cost

    def _regularize(self, unet: nn.Module, cost: Tensor) -> Tensor:
        """Logits [B, D, h, w]; in row bands at inference when the volume is large (never with batch-statistics
        BatchNorm, whose statistics must come from the whole volume)."""
        channels_last = self.uses_channels_last(cost.device)
        with self._learned_layers(cost.device):
            if (
                self.training
                or torch.is_grad_enabled()
                or self.max_unet_elements is None
                or normalises_with_batch_statistics(unet)
            ):
                return unet(cost, channels_last=channels_last)
            return regularize_in_row_bands(unet, cost, self.max_unet_elements, channels_last=channels_last)

    def compile_hot_paths(self, **options: Any) -> list[str]:
        """``torch.compile`` the feature extractor and the UNets in place (``nn.Module.compile``).

        These hold almost all of the FLOPs and have no data-dependent control flow; the plan, the
        hypotheses and the chunking stay eager. State-dict keys do not change. ``options`` go to
        ``torch.compile`` (e.g. ``mode="max-autotune"``); shapes are static unless ``dynamic`` is given
        (each pyramid level compiles once; inductor's dynamic-shape lowering of the UNet fails in torch
        2.13). Returns the compiled submodules' names.
        """
        options = {"dynamic": False, **options}
        names = []
        for name, module in self.named_modules():
            if isinstance(module, FeatureExtractor | CostRegularizationUNet):
                module.compile(**options)
                names.append(name)
        return names

    def extract_features(self, images: Tensor, num_levels: int) -> list[Tensor]:
        """Features of every pyramid level, finest first, as the forward computes them.

        Without gradients the extractor runs in bands of ``max_feature_pixels``, in the configured memory
        format and under ``inference_dtype`` autocast; the features come back float32 (warping samples
        them with a float32 grid, as autocast does for ``grid_sample``).

        Args:
            images: [N, 3, H, W] (all views of all samples).
        Returns:
            num_levels tensors [N, C, H_l, W_l], contiguous float32.
        """
        tile = None if torch.is_grad_enabled() else self.max_feature_pixels
        channels_last = self.uses_channels_last(images.device)
        features = []
        for level_images in image_pyramid(images, num_levels):
            with self._learned_layers(images.device):
                feat = extract_tiled(self.feature, level_images, tile, channels_last)
            features.append(feat.float())
        return features

    def forward(
        self,
        images: Tensor,
        intrinsics: Tensor,
        extrinsics: Tensor,
        depth_min: Tensor,
        depth_max: Tensor,
        num_levels: int | None = None,
    ) -> NetworkOutput:
        """Estimate the reference view's depth.

        Args:
            images: [B, V, 3, H, W] reference first; intrinsics [B, V, 3, 3] at H x W;
            extrinsics: [B, V, 4, 4] world-to-camera; depth_min, depth_max: [B] (float64).
            num_levels: pyramid levels (None: the training value).
        Returns:
            NetworkOutput with levels coarsest first (plan order); ``depth`` is the finest level's.
        """
        self._check_inputs(images, intrinsics, extrinsics, depth_min)
        num_levels = self.num_levels if num_levels is None else int(num_levels)
        if num_levels < len(self.plan):
            raise ValueError(f"num_levels={num_levels} is smaller than the plan's {len(self.plan)} levels")
        if self.auf is not None and self.plan.auf_stage is not None and self.plan.auf_stage >= num_levels:
            raise ValueError(
                f"num_levels={num_levels} has no level for the AUF head (stage {self.plan.auf_stage})"
            )
        batch, views, _, height, width = images.shape
        sizes = pyramid_sizes(height, width, num_levels)
        features: list[Tensor | None] = [
            feat.view(batch, views, *feat.shape[1:])
            for feat in self.extract_features(images.flatten(0, 1), num_levels)
        ]

        levels: list[LevelOutput] = []
        previous: LevelOutput | None = None
        for stage in range(num_levels):
            level = num_levels - 1 - stage
            size = sizes[level]
            k_level = level_intrinsics(intrinsics, height, size[0])
            ctx = LevelContext(
                stage=stage,
                size=size,
                depth_min=depth_min,
                depth_max=depth_max,
                previous=previous,
                ref_intrinsics=k_level[:, 0],
                ref_extrinsics=extrinsics[:, 0],
                src_intrinsics=k_level[:, 1:],
                src_extrinsics=extrinsics[:, 1:],
            )
            entry = self.plan.entry(stage)
            with full_precision(images.device):
                hypotheses = entry.strategy(ctx)
            # the warper keeps its own projection and sampling grid out of autocast
            rot, trans = self.warping.projection(
                k_level[:, 0], extrinsics[:, 0], k_level[:, 1:], extrinsics[:, 1:]
            )
            level_features = features[level]
            assert level_features is not None
            features[level] = None
            cost = self._cost(level_features[:, 0], level_features[:, 1:], hypotheses, rot, trans)
            del level_features
            logits = self._regularize(self.regularizers.select(entry.unet_role), cost)
            del cost
            # float32 even under bf16 autocast: near-uniform probabilities would otherwise bias the depth
            prob = torch.softmax(logits, dim=1, dtype=torch.float32)
            depth = torch.sum(prob * hypotheses, dim=1)
            output = LevelOutput(
                depth=depth,
                hypotheses=hypotheses.expand(-1, -1, *size),
                prob=prob,
                logits=logits,
                strategy=entry.strategy.name,
            )
            if self.auf is not None and self.plan.carries_auf(stage):
                with self._learned_layers(logits.device):
                    output["auf_confidence"], output["auf_sigma"] = self.auf(logits)
            levels.append(output)
            previous = output
        confidence = photometric_confidence(levels[-1]["prob"])
        return NetworkOutput(depth=levels[-1]["depth"], confidence=confidence, levels=levels)
