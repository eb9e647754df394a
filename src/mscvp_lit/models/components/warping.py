"""Differentiable warping of source features onto the reference view's depth hypotheses."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from mscvp_lit.geometry.homography import (
    clamp_outside,
    reference_to_source_projection,
    source_pixel_coordinates,
)
from mscvp_lit.models.components.precision import full_precision


class HomographyWarper(nn.Module):
    """Warps ALL source views with one ``grid_sample`` call (bilinear, zero padding).

    Pixel coordinates are normalised as ``x / ((W - 1) / 2) - 1`` (pixel centres at -1 and +1).
    ``align_corners=True`` samples consistently with that normalisation (default);
    ``align_corners=False`` reproduces the official code's sub-pixel offset. ``float64_projection``
    computes the projection matrices in float64 (the official code uses float32).
    """

    def __init__(self, align_corners: bool = True, float64_projection: bool = True) -> None:
        super().__init__()
        self.align_corners = align_corners
        self.float64_projection = float64_projection

    def projection(
        self, ref_intrinsics: Tensor, ref_extrinsics: Tensor, src_intrinsics: Tensor, src_extrinsics: Tensor
    ) -> tuple[Tensor, Tensor]:
        """(rot [B, S, 3, 3], trans [B, S, 3, 1]) float32 for :meth:`forward`."""
        dtype = torch.float64 if self.float64_projection else torch.float32
        with torch.no_grad(), full_precision(ref_intrinsics.device):
            rot, trans = reference_to_source_projection(
                ref_intrinsics, ref_extrinsics, src_intrinsics, src_extrinsics, dtype=dtype
            )
        return rot.float(), trans.float()

    def forward(
        self,
        src_features: Tensor,
        rot: Tensor,
        trans: Tensor,
        hypotheses: Tensor,
        rows: tuple[int, int] | None = None,
    ) -> Tensor:
        """Sample the source features at the projections of the reference pixels.

        Args:
            src_features: [B, S, C, h, w] source-view features.
            rot, trans: from :meth:`projection`.
            hypotheses: [B, D, h, w] per-pixel depths or [B, D, 1, 1] planes.
            rows: (start, stop) of the reference rows to warp (all rows when None).
        Returns:
            [B, S, C, D, r, w] warped features, r = stop - start; 0 where a sample falls outside the
            source image or behind the source camera.
        """
        return self.sample(src_features, rot, trans, hypotheses, rows)[0]

    def sample(
        self,
        src_features: Tensor,
        rot: Tensor,
        trans: Tensor,
        hypotheses: Tensor,
        rows: tuple[int, int] | None = None,
    ) -> tuple[Tensor, Tensor]:
        """:meth:`forward`, and which reference pixels any source sees.

        Returns:
            (warped [B, S, C, D, r, w], seen [B, r, w] bool): ``seen`` is False where no sample of any
            source at any hypothesis reads the source image (all warped features exactly 0).
        """
        batch, views, channels, height, width = src_features.shape
        start, stop = rows if rows is not None else (0, height)
        num_depth = hypotheses.shape[1]
        with torch.no_grad(), full_precision(src_features.device):
            xy = source_pixel_coordinates(rot, trans, hypotheses.detach(), height, width, (start, stop))
            xy = clamp_outside(xy, height, width)
            seen = self._reads_image(xy, height, width).flatten(1, 2).any(1).view(batch, stop - start, width)
            grid = torch.stack(
                (xy[..., 0] / ((width - 1) / 2) - 1, xy[..., 1] / ((height - 1) / 2) - 1), dim=-1
            )
            grid = grid.view(batch * views, num_depth * (stop - start), width, 2)
            del xy
        warped = F.grid_sample(
            src_features.reshape(batch * views, channels, height, width),
            grid,
            mode="bilinear",
            padding_mode="zeros",
            align_corners=self.align_corners,
        )
        return warped.view(batch, views, channels, num_depth, stop - start, width), seen

    def _reads_image(self, xy: Tensor, height: int, width: int) -> Tensor:
        """[..., 2] pixel coordinates -> [...] bool: the bilinear footprint overlaps the image."""
        if self.align_corners:
            ix, iy = xy[..., 0], xy[..., 1]
        else:  # grid_sample's unnormalisation of x / ((W - 1) / 2) - 1 with align_corners=False
            ix = xy[..., 0] * (width / (width - 1)) - 0.5
            iy = xy[..., 1] * (height / (height - 1)) - 0.5
        return (ix > -1) & (ix < width) & (iy > -1) & (iy < height)
