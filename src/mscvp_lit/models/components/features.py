"""Image pyramid and the shared per-level feature extractor."""

from __future__ import annotations

import itertools

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from mscvp_lit.models.components.bands import balanced_band_rows


def image_pyramid(images: Tensor, num_levels: int) -> list[Tensor]:
    """Bilinear x0.5 pyramid (align_corners False, no antialias), finest (the input) first.

    Args:
        images: [N, 3, H, W].
    Returns:
        num_levels tensors [N, 3, H_l, W_l], H_l = floor(H_{l-1} / 2); coarser levels are detached.
    """
    levels = [images]
    for _ in range(num_levels - 1):
        levels.append(
            F.interpolate(levels[-1], scale_factor=0.5, mode="bilinear", align_corners=False).detach()
        )
    return levels


class FeatureExtractor(nn.Module):
    """Nine 3x3 convolutions (stride 1, padding 1, bias), each followed by LeakyReLU(0.1).

    Channels 3-64-64-64-32-32-32-16-16-16, no normalisation. Applied to every pyramid level. The
    activations work in place (a convolution's backward needs its input, not its output).
    """

    def __init__(
        self,
        channels: tuple[int, ...] | list[int] = (3, 64, 64, 64, 32, 32, 32, 16, 16, 16),
        negative_slope: float = 0.1,
    ) -> None:
        super().__init__()
        channels = list(channels)
        if len(channels) < 2:
            raise ValueError(f"FeatureExtractor needs at least two channel counts, got {channels}")
        layers: list[nn.Module] = []
        for c_in, c_out in itertools.pairwise(channels):
            layers += [
                nn.Conv2d(c_in, c_out, 3, stride=1, padding=1, bias=True),
                nn.LeakyReLU(negative_slope, inplace=True),
            ]
        self.layers = nn.Sequential(*layers)
        self.out_channels = channels[-1]
        # each 3x3 convolution widens the receptive field by one pixel on every side
        self.receptive_radius = len(channels) - 1

    def forward(self, images: Tensor) -> Tensor:
        """[N, 3, h, w] -> [N, C, h, w] (in the memory format of ``images``)."""
        return self.layers(images)


def extract_tiled(
    extractor: FeatureExtractor, images: Tensor, max_pixels: int | None, channels_last: bool = False
) -> Tensor:
    """``extractor(images)`` one image and one band of rows at a time, for inference on large images.

    Bands overlap by the extractor's receptive radius, so the result equals the direct call (zero
    padding applies only at the true image border). Used when no gradient is needed. Bands of a few
    hundred thousand pixels (the network's default is 2^18) run faster on the CPU than whole images,
    their activations staying in the caches across the nine layers.

    Args:
        images: [N, 3, h, w]; max_pixels: pixels per call (None: one call for everything).
        channels_last: run the convolutions on NHWC copies (faster with oneDNN on the CPU).
    Returns:
        [N, C, h, w], contiguous.
    """

    def run(batch: Tensor) -> Tensor:
        if channels_last:
            batch = batch.contiguous(memory_format=torch.channels_last)
        return extractor(batch)

    count, _, height, width = images.shape
    if max_pixels is None or count * height * width <= max_pixels:
        return run(images).contiguous()
    rows = balanced_band_rows(height, max(1, max_pixels // width))
    halo = extractor.receptive_radius
    out: Tensor | None = None
    for index in range(count):
        for start in range(0, height, rows):
            stop = min(start + rows, height)
            lo, hi = max(0, start - halo), min(height, stop + halo)
            band = run(images[index : index + 1, :, lo:hi])
            if out is None:
                out = band.new_empty(count, band.shape[1], height, width)
            out[index, :, start:stop] = band[0, :, start - lo : stop - lo]
    assert out is not None
    return out
