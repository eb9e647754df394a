"""``PyramidMVSNet``: a coarse-to-fine cost-volume pyramid built from injected components."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Mapping
from typing import Any

import torch
from torch import Tensor, nn

from mscvp_lit.geometry.cameras import check_intrinsics_convention, level_intrinsics, pyramid_sizes
from mscvp_lit.models.components.auf import AUFHead
from mscvp_lit.models.components.confidence import photometric_confidence
from mscvp_lit.models.components.cost_volume import CostVolume
from mscvp_lit.models.components.features import FeatureExtractor
from mscvp_lit.models.components.hypotheses import LevelContext, upsample_map
from mscvp_lit.models.components.precision import full_precision
from mscvp_lit.models.components.unet import (
    BATCHNORM_MODES,
    CostRegularizationUNet,
    Regularizers,
    batch_statistics,
)
from mscvp_lit.models.components.warping import HomographyWarper
from mscvp_lit.models.execution import ExecutionSettings, Executor
from mscvp_lit.models.feature_cache import FeatureCache
from mscvp_lit.models.plan import HypothesisPlan
from mscvp_lit.types import LevelOutput, NetworkOutput

UNSEEN_PIXELS = ("coarser", "official")


class PyramidMVSNet(nn.Module):
    """Multi-view stereo on an image pyramid (CVP-MVSNet / MSCVP-MVSNet family).

    Args:
        feature: per-level feature extractor (shared by all views and levels).
        cost_volume: module ``(ref [B,C,r,w], warped [B,S,C,D,r,w]) -> [B,C',D,r,w]`` with
            ``output_channels(C)``.
        regularizers: callable ``in_channels -> Regularizers`` whose ``select(role)`` returns the 3D UNet of
            a plan entry's regularizer role (e.g. a ``functools.partial`` of ``SharedRegularizers``).
        plan: the per-level hypothesis plan (coarsest first).
        auf: callable ``in_channels -> AUFHead`` (or None) for the plan entry that sets ``auf: true``.
        warping: source-feature warper (default: consistent grid convention).
        num_levels: pyramid levels during training (``forward(num_levels=...)`` may change it).
        execution: how the network runs (band limits, memory format, inference dtype), apart from what
            it computes; an :class:`~mscvp_lit.models.execution.ExecutionSettings` or a mapping of its
            fields (None: the defaults).
        unseen_pixels: the depth of a pixel that no source view sees at any hypothesis (its cost volume
            is all zero): "coarser" (the coarser level's depth, the range middle at the coarsest level,
            with confidence 0) or "official" (the soft-argmax over the zero cost, as the released code;
            such pixels occur at the image borders of ordinary inputs, so the faithful networks keep it).
        level_intrinsics: K of each pyramid level, ``scale`` (rows 0-1 / the size ratio, the released
            code's) or ``pixel_centres`` (``geometry.cameras.level_intrinsics``).

    Geometry (projections, hypotheses, sampling grids), the softmax over hypotheses, the depth
    expectation and the confidence always run in float32 or float64, outside any autocast region.
    """

    def __init__(
        self,
        feature: FeatureExtractor,
        cost_volume: CostVolume,
        regularizers: Callable[[int], Regularizers],
        plan: HypothesisPlan,
        auf: Callable[[int], AUFHead] | None = None,
        warping: HomographyWarper | None = None,
        num_levels: int = 3,
        execution: ExecutionSettings | Mapping[str, Any] | None = None,
        unseen_pixels: str = "coarser",
        level_intrinsics: str = "scale",
    ) -> None:
        super().__init__()
        if unseen_pixels not in UNSEEN_PIXELS:
            raise ValueError(f"unseen_pixels must be one of {UNSEEN_PIXELS}, got {unseen_pixels!r}")
        self.level_intrinsics = check_intrinsics_convention(level_intrinsics)
        if not isinstance(plan, HypothesisPlan):
            plan = HypothesisPlan(plan)  # type: ignore[arg-type]
        if num_levels < 1:
            raise ValueError(f"num_levels must be >= 1, got {num_levels}")
        if len(plan) > num_levels:
            raise ValueError(f"the plan has {len(plan)} levels but num_levels is {num_levels}")
        self.feature = feature
        self.cost_volume = cost_volume
        self.regularizers = regularizers(cost_volume.output_channels(feature.out_channels))
        self.plan = plan
        for stage in range(len(plan)):
            try:
                self.regularizers.select(plan.entry(stage).regularizer_role)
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
        self.execution = execution
        self.unseen_pixels = unseen_pixels

    @property
    def execution(self) -> ExecutionSettings:
        """How the network runs; assign new :class:`ExecutionSettings` (or a mapping) to change it."""
        return self._executor.settings

    @execution.setter
    def execution(self, settings: ExecutionSettings | Mapping[str, Any] | None) -> None:
        if settings is None:
            settings = ExecutionSettings()
        elif not isinstance(settings, ExecutionSettings):
            settings = ExecutionSettings(**dict(settings))
        self._executor = Executor(settings)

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

    def _stage(self, ctx: LevelContext, features: Tensor, batch_stats: bool) -> LevelOutput:
        """One pyramid level: hypotheses, warp and cost, regularise, softmax, depth (and AUF).

        Args:
            ctx: the level's cameras, depth range and the coarser level's output.
            features: [B, V, C, h, w] of this level, reference first.
            batch_stats: the BatchNorm layers normalise with their input's statistics (the UNet then
                regularises the level's whole volume at once).
        """
        entry = self.plan.entry(ctx.stage)
        with full_precision(features.device):
            hypotheses = entry.strategy(ctx)  # [B, D, h, w] or [B, D, 1, 1]
        # the warper keeps its own projection and sampling grid out of autocast
        rot, trans = self.warping.projection(
            ctx.ref_intrinsics, ctx.ref_extrinsics, ctx.src_intrinsics, ctx.src_extrinsics
        )
        cost, seen = self._executor.cost(
            self.warping, self.cost_volume, features[:, 0], features[:, 1:], hypotheses, rot, trans
        )
        del features  # the caller holds no other reference: freed before the UNet runs
        unet = self.regularizers.select(entry.regularizer_role)
        logits = self._executor.regularize(unet, cost, batch_stats=batch_stats)
        del cost
        # float32 even under bf16 autocast: near-uniform probabilities would otherwise bias the depth
        prob = torch.softmax(logits, dim=1, dtype=torch.float32)
        depth = torch.sum(prob * hypotheses, dim=1)
        if self.unseen_pixels == "coarser":  # a pixel that no source sees has nothing to match
            depth = torch.where(seen, depth, unseen_depth(ctx).to(depth.dtype))
        output = LevelOutput(
            depth=depth,
            hypotheses=hypotheses.expand(-1, -1, *ctx.size),
            prob=prob,
            logits=logits,
            strategy=entry.strategy.name,
            seen=seen,
        )
        if self.auf is not None and self.plan.carries_auf(ctx.stage):
            with self._executor.learned_layers(logits.device):
                output["auf_confidence"], output["auf_sigma"] = self.auf(logits)
        return output

    @property
    def feature_cache(self) -> FeatureCache | None:
        """The inference feature cache (``execution.feature_cache_bytes``; None when off)."""
        return self._executor.feature_cache

    def train(self, mode: bool = True) -> PyramidMVSNet:
        """``nn.Module.train``; entering training also empties the feature cache, so that the features of
        the last validation do not hold memory while the network trains."""
        if mode and self._executor.feature_cache is not None:
            self._executor.feature_cache.clear()
        return super().train(mode)

    def extract_features(self, images: Tensor, num_levels: int) -> list[Tensor]:
        """Features of every pyramid level, finest first, as the forward computes them.

        Args:
            images: [N, 3, H, W] (all views of all samples).
        Returns:
            num_levels tensors [N, C, H_l, W_l], contiguous float32.
        """
        return self._executor.features(self.feature, images, num_levels)

    def forward(
        self,
        images: Tensor,
        intrinsics: Tensor,
        extrinsics: Tensor,
        depth_min: Tensor,
        depth_max: Tensor,
        num_levels: int | None = None,
        batchnorm: str | None = None,
    ) -> NetworkOutput:
        """Estimate the reference view's depth.

        Args:
            images: [B, V, 3, H, W] reference first; intrinsics [B, V, 3, 3] at H x W;
            extrinsics: [B, V, 4, 4] world-to-camera; depth_min, depth_max: [B] (float64).
            num_levels: pyramid levels (None: the training value).
            batchnorm: how the BatchNorm layers normalise: "batch" (the statistics of each level's
                volume, as in training and as the released eval.py scripts, which never call
                ``model.eval()``; running statistics are not updated), "running" (running statistics;
                only in eval mode) or None (as the layers' mode says: batch in training, running in eval).
        Returns:
            NetworkOutput with levels coarsest first (plan order); ``depth`` is the finest level's.
        """
        if batchnorm is not None and batchnorm not in BATCHNORM_MODES:
            raise ValueError(f"batchnorm must be one of {BATCHNORM_MODES} or None, got {batchnorm!r}")
        if batchnorm == "running" and self.training:
            raise ValueError('batchnorm="running" needs the network in eval mode (net.eval())')
        batch_stats = batchnorm == "batch" or self.training  # BatchNorm uses its input's statistics
        with batch_statistics(self) if batchnorm == "batch" else contextlib.nullcontext():
            self._check_inputs(images, intrinsics, extrinsics, depth_min)
            num_levels = self.num_levels if num_levels is None else int(num_levels)
            if num_levels < len(self.plan):
                raise ValueError(
                    f"num_levels={num_levels} is smaller than the plan's {len(self.plan)} levels"
                )
            if self.auf is not None and self.plan.auf_stage is not None and self.plan.auf_stage >= num_levels:
                raise ValueError(
                    f"num_levels={num_levels} has no level for the AUF head (stage {self.plan.auf_stage})"
                )
            batch, views, _, height, width = images.shape
            sizes = pyramid_sizes(height, width, num_levels)[::-1]  # coarsest first, as the stages
            # features of every level, finest first; each stage pops its own (the coarsest left)
            features = [
                f.view(batch, views, *f.shape[1:])
                for f in self.extract_features(images.flatten(0, 1), num_levels)
            ]
            levels: list[LevelOutput] = []
            for stage, size in enumerate(sizes):
                k_level = level_intrinsics(intrinsics, height, size[0], self.level_intrinsics)
                ctx = LevelContext(
                    stage=stage,
                    size=size,
                    depth_min=depth_min,
                    depth_max=depth_max,
                    previous=levels[-1] if levels else None,
                    ref_intrinsics=k_level[:, 0],
                    ref_extrinsics=extrinsics[:, 0],
                    src_intrinsics=k_level[:, 1:],
                    src_extrinsics=extrinsics[:, 1:],
                )
                levels.append(self._stage(ctx, features.pop(), batch_stats))
            finest = levels[-1]
            seen = finest["seen"]
            confidence = photometric_confidence(finest["prob"])
            if self.unseen_pixels == "coarser":
                confidence = torch.where(seen, confidence, 0.0)
            unseen_fraction = 1.0 - seen.flatten(1).float().mean(1)
            return NetworkOutput(
                depth=finest["depth"], confidence=confidence, levels=levels, unseen_fraction=unseen_fraction
            )


def unseen_depth(ctx: LevelContext) -> Tensor:
    """[B, h, w] depth of the pixels no source sees: the coarser level's (upsampled), or the middle of
    the depth range at the coarsest level."""
    if ctx.previous is not None:
        return upsample_map(ctx.previous["depth"], ctx.size)
    middle = ((ctx.depth_min.double() + ctx.depth_max.double()) / 2).float()
    return middle.view(-1, 1, 1).expand(-1, *ctx.size)
