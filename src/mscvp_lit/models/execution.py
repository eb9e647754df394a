"""How a :class:`~mscvp_lit.models.network.PyramidMVSNet` is run, apart from what it computes.

:class:`ExecutionSettings` holds every execution choice (band limits, memory format, inference dtype);
:class:`Executor` applies them to the network's stages. None of them changes the result beyond float
rounding: bands overlap by more than the receptive field, and the geometry stays in float32 / float64.

"Inference" has one definition here: no gradient is needed (``torch.is_grad_enabled()`` is false).
Only then do the stages run in bands and under the inference dtype. The UNet is banded only when the
network says its BatchNorm layers use running statistics as well: batch statistics must come from a
level's whole volume.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass

import torch
from torch import Tensor, nn

from mscvp_lit.models.components.cost_volume import CostVolume
from mscvp_lit.models.components.features import FeatureExtractor, extract_tiled, image_pyramid
from mscvp_lit.models.components.unet import regularize_in_row_bands
from mscvp_lit.models.components.warping import HomographyWarper
from mscvp_lit.models.feature_cache import FeatureCache

MEMORY_FORMATS = ("auto", "channels_last", "contiguous")
INFERENCE_DTYPES: dict[str | None, torch.dtype | None] = {
    None: None,
    "float32": None,
    "bfloat16": torch.bfloat16,
    "float16": torch.float16,
}


def inference() -> bool:
    """True when no gradient is needed: the one condition for banding and the inference dtype."""
    return not torch.is_grad_enabled()


@dataclass(frozen=True)
class ExecutionSettings:
    """Execution choices of a network (``model.net.execution``).

    max_feature_pixels: in inference, run the feature extractor on at most this many pixels per call
        (one view, one band of rows at a time; None: all views at once).
    max_warp_elements: in inference, warp the cost volume in row chunks so that one warped chunk holds
        at most this many elements (None: never chunk).
    max_unet_elements: in inference, regularise in bands of rows (with a halo, same result) so that the
        widest UNet activation of a band holds at most this many elements (None: never).
    memory_format: layout of the 2-D and 3-D convolutions' activations: "channels_last" (NHWC / NDHWC),
        "contiguous" (NCHW / NCDHW) or "auto" (channels-last on the CPU, where oneDNN is faster with
        it; contiguous elsewhere).
    inference_dtype: "bfloat16" or "float16" runs the learned layers (feature extractor, UNets, AUF
        head) under autocast of that dtype in inference; None or "float32": no autocast. Training
        precision is the trainer's (``trainer.precision``).
    feature_cache_bytes: in inference, keep the pyramid features of recently seen images up to this many
        bytes and reuse them for a later sample holding the same pixels (a scan's test loop shows each
        image about five times; :mod:`~mscvp_lit.models.feature_cache`). None: compute every time.
    """

    max_feature_pixels: int | None = 2**18
    max_warp_elements: int | None = 2**22
    max_unet_elements: int | None = 2**25
    memory_format: str = "auto"
    inference_dtype: str | None = None
    feature_cache_bytes: int | None = None

    def __post_init__(self) -> None:
        if self.memory_format not in MEMORY_FORMATS:
            raise ValueError(f"memory_format must be one of {MEMORY_FORMATS}, got {self.memory_format!r}")
        if self.inference_dtype not in INFERENCE_DTYPES:
            raise ValueError(
                f"inference_dtype must be one of {list(INFERENCE_DTYPES)}, got {self.inference_dtype!r}"
            )
        for name in ("max_feature_pixels", "max_warp_elements", "max_unet_elements", "feature_cache_bytes"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, int) or value < 1):
                raise ValueError(f"{name} must be a positive integer or null, got {value!r}")

    def channels_last(self, device: torch.device) -> bool:
        """Whether the convolutions run channels-last on ``device`` ("auto" resolved)."""
        if self.memory_format == "auto":
            return device.type == "cpu"
        return self.memory_format == "channels_last"


class Executor:
    """Runs the network's stages as :class:`ExecutionSettings` say."""

    def __init__(self, settings: ExecutionSettings) -> None:
        self.settings = settings
        size = settings.feature_cache_bytes
        self.feature_cache = FeatureCache(size) if size is not None else None

    @contextlib.contextmanager
    def learned_layers(self, device: torch.device) -> Iterator[None]:
        """Autocast to ``inference_dtype`` around learned layers in inference (else the caller's)."""
        dtype = INFERENCE_DTYPES[self.settings.inference_dtype]
        if dtype is None or not inference():
            yield
            return
        with torch.autocast(device.type, dtype=dtype):
            yield

    def features(self, extractor: FeatureExtractor, images: Tensor, num_levels: int) -> list[Tensor]:
        """Features of every pyramid level, finest first.

        Args:
            images: [N, 3, H, W] (all views of all samples).
        Returns:
            num_levels tensors [N, C, H_l, W_l], contiguous float32 (warping samples them with a
            float32 grid, as autocast does for ``grid_sample``).
        """
        if self.feature_cache is not None and inference():
            return self.feature_cache.features(
                extractor, images, num_levels, lambda batch: self._features(extractor, batch, num_levels)
            )
        return self._features(extractor, images, num_levels)

    def _features(self, extractor: FeatureExtractor, images: Tensor, num_levels: int) -> list[Tensor]:
        tile = self.settings.max_feature_pixels if inference() else None
        channels_last = self.settings.channels_last(images.device)
        features = []
        for level_images in image_pyramid(images, num_levels):
            with self.learned_layers(images.device):
                feat = extract_tiled(extractor, level_images, tile, channels_last)
            features.append(feat.float())
        return features

    def cost(
        self,
        warper: HomographyWarper,
        cost_volume: CostVolume,
        ref_feature: Tensor,
        src_features: Tensor,
        hypotheses: Tensor,
        rot: Tensor,
        trans: Tensor,
    ) -> tuple[Tensor, Tensor]:
        """Cost volume [B, C', D, h, w] of ref [B, C, h, w] and sources [B, S, C, h, w], and ``seen``
        [B, h, w] bool (some source sees the pixel, :meth:`HomographyWarper.sample`); in inference,
        warped in row chunks of at most ``max_warp_elements`` when the cost volume is row-local."""
        batch, views, channels, height, width = src_features.shape
        per_row = batch * views * channels * hypotheses.shape[1] * width
        limit = self.settings.max_warp_elements
        if not inference() or limit is None or per_row * height <= limit or not cost_volume.row_local:
            warped, seen = warper.sample(src_features, rot, trans, hypotheses)
            return cost_volume(ref_feature, warped), seen
        rows = max(1, limit // per_row)
        cost: Tensor | None = None
        seen = torch.empty(batch, height, width, dtype=torch.bool, device=src_features.device)
        for start in range(0, height, rows):
            stop = min(start + rows, height)
            warped, seen[:, start:stop] = warper.sample(
                src_features, rot, trans, hypotheses, rows=(start, stop)
            )
            chunk = cost_volume(ref_feature[:, :, start:stop], warped)
            del warped  # free the chunk's warped features before the next one
            if cost is None:
                cost = chunk.new_empty(*chunk.shape[:3], height, width)
            cost[..., start:stop, :] = chunk
        assert cost is not None
        return cost, seen

    def regularize(self, unet: nn.Module, cost: Tensor, batch_stats: bool) -> Tensor:
        """Logits [B, D, h, w] of a cost volume [B, C, D, h, w]; in inference banded by rows, unless the
        UNet normalises with batch statistics (``batch_stats``), which must come from the whole volume."""
        channels_last = self.settings.channels_last(cost.device)
        limit = self.settings.max_unet_elements
        with self.learned_layers(cost.device):
            if not inference() or limit is None or batch_stats:
                return unet(cost, channels_last=channels_last)
            return regularize_in_row_bands(unet, cost, limit, channels_last=channels_last)
