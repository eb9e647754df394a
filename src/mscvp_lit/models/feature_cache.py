"""Pyramid features of recently seen images, reused in inference.

A scan's test loop shows every image about five times (once as a reference, then as its neighbours'
source). The feature extractor has no normalisation, so an image's features do not depend on the other
images of its batch: computed once, they serve every later sample that holds the same pixels. Entries are
matched by exact pixel equality (a checksum first, then ``torch.equal``), so a hit returns the features
the extractor would compute again, up to the float rounding of another batch size in the convolutions.
The cache empties itself when the extractor's weights change (a parameter's storage or in-place version)
or the autocast state differs, is bypassed for an extractor whose BatchNorm layers use batch statistics
(a replacement extractor; the default one has none), and holds at most ``max_bytes`` of features (least recently used first out).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import Tensor, nn


@dataclass
class _Entry:
    image: Tensor  # [3, H, W], the pixels the features belong to
    levels: list[Tensor]  # num_levels tensors [C, H_l, W_l], finest first
    nbytes: int


class FeatureCache:
    """Least-recently-used store of per-image pyramid features, at most ``max_bytes`` of them."""

    def __init__(self, max_bytes: int) -> None:
        if max_bytes < 1:
            raise ValueError(f"feature cache: max_bytes must be >= 1, got {max_bytes!r}")
        self.max_bytes = max_bytes
        self.hits = 0
        self.misses = 0
        self._entries: OrderedDict[tuple[object, ...], _Entry] = OrderedDict()
        self._bytes = 0
        self._state: tuple[object, ...] | None = None

    def __len__(self) -> int:
        return len(self._entries)

    def clear(self) -> None:
        self._entries.clear()
        self._bytes = 0

    def features(
        self,
        extractor: nn.Module,
        images: Tensor,
        num_levels: int,
        compute: Callable[[Tensor], list[Tensor]],
    ) -> list[Tensor]:
        """``compute(images)`` with the images seen before taken from the cache.

        Args:
            images: [N, 3, H, W]. compute: [M, 3, H, W] -> num_levels tensors [M, C, H_l, W_l].
        Returns:
            num_levels tensors [N, C, H_l, W_l], contiguous, finest first.
        """
        if _uses_batch_statistics(extractor):  # then an image's features depend on its batch
            return compute(images)
        state = _extractor_state(extractor, images.device)
        if state != self._state:
            self.clear()
            self._state = state
        keys = [self._key(image, num_levels) for image in images]
        found = [self._find(key, image) for key, image in zip(keys, images, strict=True)]
        missing = [k for k, levels in enumerate(found) if levels is None]
        self.hits += len(images) - len(missing)
        self.misses += len(missing)
        if missing:
            computed = compute(images[missing])
            for row, k in enumerate(missing):
                levels = [level[row] for level in computed]
                found[k] = levels
                self._store(keys[k], images[k], levels)
        return [torch.stack([levels[level] for levels in found]) for level in range(num_levels)]  # type: ignore[index]

    def _key(self, image: Tensor, num_levels: int) -> tuple[object, ...]:
        checksum = float(image.double().sum())
        return (tuple(image.shape), image.dtype, image.device, num_levels, checksum)

    def _find(self, key: tuple[object, ...], image: Tensor) -> list[Tensor] | None:
        entry = self._entries.get(key)
        if entry is None or not torch.equal(entry.image, image):
            return None
        self._entries.move_to_end(key)
        return entry.levels

    def _store(self, key: tuple[object, ...], image: Tensor, levels: list[Tensor]) -> None:
        levels = [level.clone() for level in levels]  # not a view that keeps the whole batch alive
        nbytes = sum(level.numel() * level.element_size() for level in levels)
        if nbytes > self.max_bytes:
            return
        old = self._entries.pop(key, None)
        if old is not None:
            self._bytes -= old.nbytes
        self._entries[key] = _Entry(image.clone(), levels, nbytes)
        self._bytes += nbytes
        while self._bytes > self.max_bytes:
            _, evicted = self._entries.popitem(last=False)
            self._bytes -= evicted.nbytes


def _uses_batch_statistics(extractor: nn.Module) -> bool:
    """Whether a BatchNorm layer of ``extractor`` normalises with its batch's statistics (training mode,
    or no running statistics): the one layer that makes an image's features depend on the others."""
    return any(
        isinstance(m, nn.modules.batchnorm._BatchNorm) and (m.training or not m.track_running_stats)
        for m in extractor.modules()
    )


def _extractor_state(extractor: nn.Module, device: torch.device) -> tuple[object, ...]:
    """What the cached features depend on besides the pixels: the weights (storage and in-place version,
    which an optimiser step or ``load_state_dict`` bumps) and the autocast state on ``device``."""
    weights = tuple((p.data_ptr(), p._version) for p in extractor.parameters())
    autocast = torch.is_autocast_enabled(device.type)
    dtype = torch.get_autocast_dtype(device.type) if autocast else None
    return (weights, autocast, dtype)
