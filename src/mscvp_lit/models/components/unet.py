"""3D UNet cost regularisation and the regularizers: which UNet regularises which pyramid level.

Vocabulary: a plan entry names a regularizer *role* ("long_range" or "refine"); a network's
:class:`Regularizers` (config group ``model/net/regularizers``: ``shared`` or ``u2net``) own the UNets and
map each role to one of them.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import cast

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from mscvp_lit.models.components.bands import balanced_band_rows

REGULARIZER_ROLES = ("long_range", "refine")
BATCHNORM_MODES = ("running", "batch")


@contextlib.contextmanager
def batch_statistics(module: nn.Module) -> Iterator[None]:
    """Every BatchNorm in ``module`` normalises with its input's own statistics, running ones untouched.

    This is how a network normalises when its evaluation script never calls ``model.eval()`` (the released
    CVP-MVSNet and MSCVP-MVSNet eval.py): at batch size 1, each level's whole cost volume supplies the mean
    and variance. The running statistics and ``num_batches_tracked`` are not updated, and every layer's
    mode is restored on exit.
    """
    layers = [m for m in module.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    saved = [(m.training, m.track_running_stats) for m in layers]
    for m in layers:
        m.training, m.track_running_stats = True, False
    try:
        yield
    finally:
        for m, (training, track) in zip(layers, saved):
            m.training, m.track_running_stats = training, track


def _folds_batch_norm(bn: nn.BatchNorm3d) -> bool:
    """In inference (eval mode, no gradients) the BatchNorm is folded into the convolution before it."""
    return not bn.training and not torch.is_grad_enabled() and bn.running_var is not None


def _folded_batch_norm(bn: nn.BatchNorm3d) -> tuple[Tensor, Tensor]:
    """(scale [C], shift [C]) with ``bn(x) == x * scale + shift`` in eval mode."""
    assert bn.running_mean is not None and bn.running_var is not None
    scale = torch.rsqrt(bn.running_var + bn.eps)
    shift = -bn.running_mean * scale
    if bn.affine:
        scale = scale * bn.weight
        shift = shift * bn.weight + bn.bias
    return scale, shift


def _add_skip(skip: Tensor, x: Tensor) -> Tensor:
    """skip + x, reusing x's memory when no gradient is needed."""
    if torch.is_grad_enabled():
        return skip + x
    return x.add_(skip)


class ConvBnReLU3d(nn.Module):
    """Conv3d 3x3x3 (no bias) + BatchNorm3d + ReLU (the BatchNorm folded into the kernel in inference)."""

    def __init__(self, c_in: int, c_out: int, stride: int = 1) -> None:
        super().__init__()
        self.conv = nn.Conv3d(c_in, c_out, 3, stride=stride, padding=1, bias=False)
        self.bn = nn.BatchNorm3d(c_out)

    def forward(self, x: Tensor, order: tuple[int, int, int] = (2, 3, 4)) -> Tensor:
        """x [B, C, ...] with its spatial axes permuted by ``order`` (the kernel is permuted alike)."""
        conv = self.conv
        weight = conv.weight if order == (2, 3, 4) else conv.weight.permute(0, 1, *order)
        if _folds_batch_norm(self.bn):
            scale, shift = _folded_batch_norm(self.bn)
            weight = weight * scale.view(-1, 1, 1, 1, 1)
            return F.conv3d(x, weight, shift, conv.stride, conv.padding).relu_()
        return F.relu(self.bn(F.conv3d(x, weight, None, conv.stride, conv.padding)), inplace=True)


class DeconvBnReLU3d(nn.Module):
    """ConvTranspose3d 3x3x3 (no bias, padding 1) + BatchNorm3d + ReLU (BatchNorm folded in inference)."""

    def __init__(self, c_in: int, c_out: int, stride: int) -> None:
        super().__init__()
        self.conv = nn.ConvTranspose3d(
            c_in, c_out, 3, stride=stride, padding=1, output_padding=stride - 1, bias=False
        )
        self.bn = nn.BatchNorm3d(c_out)

    def forward(self, x: Tensor, order: tuple[int, int, int] = (2, 3, 4)) -> Tensor:
        """x [B, C, ...] with its spatial axes permuted by ``order`` (the kernel is permuted alike)."""
        conv = self.conv
        weight = conv.weight if order == (2, 3, 4) else conv.weight.permute(0, 1, *order)
        padding = cast(tuple[int, int, int], conv.padding)  # always numeric here (never 'same')
        if _folds_batch_norm(self.bn):
            scale, shift = _folded_batch_norm(self.bn)
            weight = weight * scale.view(1, -1, 1, 1, 1)  # transposed kernels are [in, out, k, k, k]
            out = F.conv_transpose3d(x, weight, shift, conv.stride, padding, conv.output_padding)
            return out.relu_()
        out = F.conv_transpose3d(x, weight, None, conv.stride, padding, conv.output_padding)
        return F.relu(self.bn(out), inplace=True)


def _fast_axis_order(spatial: tuple[int, ...]) -> tuple[int, int, int]:
    """Permutation of the spatial axes (2, 3, 4) that moves the smallest one last (stable otherwise)."""
    if spatial[2] <= min(spatial):
        return (2, 3, 4)
    smallest = 2 + min(range(3), key=lambda i: (spatial[i], i))
    rest = tuple(a for a in (2, 3, 4) if a != smallest)
    return (rest[0], rest[1], smallest)


class CostRegularizationUNet(nn.Module):
    """The CVP-MVSNet 3D UNet: cost volume [B, C, D, h, w] -> logits [B, D, h, w].

    in->16, 16->16 | 16->32 (stride 2), 32->32, 32->32 | 32->64, 64->64, 64->64 |
    deconv 64->32 + skip | deconv 32->16 (stride 2) + skip | Conv3d 16->1 (bias).
    Odd D, h or w are zero-padded at the end to even size inside and cropped back.
    """

    def __init__(self, in_channels: int) -> None:
        super().__init__()
        self.enc0 = nn.Sequential(ConvBnReLU3d(in_channels, 16), ConvBnReLU3d(16, 16))
        self.enc1 = nn.Sequential(ConvBnReLU3d(16, 32, stride=2), ConvBnReLU3d(32, 32), ConvBnReLU3d(32, 32))
        self.enc2 = nn.Sequential(ConvBnReLU3d(32, 64), ConvBnReLU3d(64, 64), ConvBnReLU3d(64, 64))
        self.dec1 = DeconvBnReLU3d(64, 32, stride=1)
        self.dec0 = DeconvBnReLU3d(32, 16, stride=2)
        self.head = nn.Conv3d(16, 1, 3, stride=1, padding=1, bias=True)

    def forward(self, volume: Tensor, channels_last: bool = False) -> Tensor:
        """[B, C, D, h, w] -> [B, D, h, w]; ``channels_last`` runs the layers on NDHWC activations."""
        depth, height, width = volume.shape[-3:]
        pad = (0, width % 2, 0, height % 2, 0, depth % 2)
        if any(pad):
            volume = F.pad(volume, pad)
        # every layer is isotropic (3x3x3 kernels, same stride and padding on all axes), so the volume may be
        # processed with its spatial axes permuted; putting the smallest axis last lets the CPU use its
        # fast convolution kernels for batch-1 volumes with few depth planes
        order = _fast_axis_order(tuple(volume.shape[-3:]))
        x = volume if order == (2, 3, 4) else volume.permute(0, 1, *order)
        x = x.contiguous(memory_format=torch.channels_last_3d if channels_last else torch.contiguous_format)
        del volume
        for block in self.enc0:
            x = block(x, order)
        skip0 = x
        for block in self.enc1:
            x = block(x, order)
        skip1 = x
        for block in self.enc2:
            x = block(x, order)
        x = _add_skip(skip1, self.dec1(x, order))
        del skip1
        x = _add_skip(skip0, self.dec0(x, order))
        del skip0
        head = self.head.weight if order == (2, 3, 4) else self.head.weight.permute(0, 1, *order)
        logits = F.conv3d(x, head, self.head.bias, self.head.stride, self.head.padding).squeeze(1)
        if order != (2, 3, 4):
            logits = logits.permute(0, *[order.index(axis) + 1 for axis in (2, 3, 4)]).contiguous()
        return logits[:, :depth, :height, :width]


# rows of context each side of a row band: more than the UNet's receptive radius (16 rows; the test
# test_unet_halo_covers_the_receptive_field measures it)
UNET_TILE_HALO = 24


@torch.no_grad()
def regularize_in_row_bands(
    unet: nn.Module, volume: Tensor, max_elements: int, width_channels: int = 16, channels_last: bool = False
) -> Tensor:
    """``unet(volume)`` over bands of rows with a halo, for inference on large volumes.

    The bands are of equal size (:func:`balanced_band_rows`). Each starts on an even row (the stride-2
    layers then sample the same grid as on the whole volume) and carries ``UNET_TILE_HALO`` rows of
    context on each side, more than the receptive radius, so the kept rows equal the direct call. ``max_elements`` bounds the widest activation
    (``width_channels`` x D x rows x w) of one band.

    Args:
        volume: [B, C, D, h, w] cost volume; channels_last: passed on to the UNet.
    Returns:
        [B, D, h, w] logits.
    """
    batch, _, depth, height, width = volume.shape
    per_row = batch * width_channels * depth * width
    rows = balanced_band_rows(height, max_elements // per_row - 2 * UNET_TILE_HALO, multiple=2)
    if rows >= height:
        return unet(volume, channels_last=channels_last)
    out = volume.new_empty(batch, depth, height, width)
    for start in range(0, height, rows):
        stop = min(start + rows, height)
        lo, hi = max(0, start - UNET_TILE_HALO), min(height, stop + UNET_TILE_HALO)
        band = unet(volume[:, :, :, lo:hi], channels_last=channels_last)
        out[:, :, start:stop] = band[:, :, start - lo : stop - lo]
    return out


UNetFactory = Callable[[int], nn.Module]


def _default_factory(in_channels: int) -> nn.Module:
    return CostRegularizationUNet(in_channels)


class Regularizers(nn.Module):
    """Owns the UNets of a network and says which one regularises a plan entry's role."""

    def select(self, role: str) -> nn.Module:
        raise NotImplementedError


class SharedRegularizers(Regularizers):
    """One UNet for every pyramid level (CVP-MVSNet)."""

    def __init__(self, in_channels: int, unet: UNetFactory | None = None) -> None:
        super().__init__()
        self.shared = (unet or _default_factory)(in_channels)

    def select(self, role: str) -> nn.Module:
        """The UNet for a plan entry's role (always the shared one)."""
        if role not in REGULARIZER_ROLES:
            raise ValueError(f"unknown regularizer role {role!r}; expected one of {REGULARIZER_ROLES}")
        return self.shared


class LongRangeRefineRegularizers(Regularizers):
    """MSCVP's "U^2Net": one UNet for the long-range levels, a second one for the refine levels."""

    def __init__(self, in_channels: int, unet: UNetFactory | None = None) -> None:
        super().__init__()
        factory = unet or _default_factory
        self.long_range = factory(in_channels)
        self.refine = factory(in_channels)

    def select(self, role: str) -> nn.Module:
        """The UNet for a plan entry's role ("long_range" or "refine")."""
        if role not in REGULARIZER_ROLES:
            raise ValueError(f"unknown regularizer role {role!r}; expected one of {REGULARIZER_ROLES}")
        return self.long_range if role == "long_range" else self.refine
