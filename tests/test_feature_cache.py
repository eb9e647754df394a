"""The inference feature cache: exact reuse, invalidation, its byte budget, and the network with it."""

from __future__ import annotations

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from mscvp_lit.config.compose import config_dir
from mscvp_lit.models.components import FeatureExtractor
from mscvp_lit.models.feature_cache import FeatureCache
from mscvp_lit.models.network import PyramidMVSNet

LEVELS = 2


def _images(count: int, seed: int, height: int = 16, width: int = 20) -> torch.Tensor:
    return torch.rand(count, 3, height, width, generator=torch.Generator().manual_seed(seed))


class CountingExtractor:
    """``compute`` for the cache: a real extractor at two levels that counts the images it sees."""

    def __init__(self) -> None:
        torch.manual_seed(0)
        self.module = FeatureExtractor((3, 8, 4))
        self.images_seen = 0

    def __call__(self, images: torch.Tensor) -> list[torch.Tensor]:
        self.images_seen += len(images)
        return [self.module(images), self.module(images[..., ::2, ::2])]


def test_cached_features_equal_computed_ones_and_seen_images_are_not_recomputed() -> None:
    extractor = CountingExtractor()
    cache = FeatureCache(max_bytes=2**24)
    pool = _images(6, seed=1)
    with torch.no_grad():
        first = cache.features(extractor.module, pool[0:4], LEVELS, extractor)
        second = cache.features(extractor.module, pool[2:6], LEVELS, extractor)  # 2 seen, 2 new
        direct = extractor(pool[2:6])
    assert extractor.images_seen == 4 + 2 + 4  # the last 4: the direct call
    assert (cache.hits, cache.misses) == (2, 6)
    for cached, computed in zip(second, direct, strict=True):
        assert torch.allclose(cached, computed, atol=1e-6, rtol=0)
    assert torch.equal(first[0][2:], second[0][:2])  # the hits are the stored features


def test_an_image_with_one_changed_pixel_is_a_miss() -> None:
    extractor = CountingExtractor()
    cache = FeatureCache(max_bytes=2**24)
    images = _images(2, seed=2)
    changed = images.clone()
    changed[1, 0, 5, 5] += 1e-3
    with torch.no_grad():
        cache.features(extractor.module, images, LEVELS, extractor)
        cache.features(extractor.module, changed, LEVELS, extractor)
    assert (cache.hits, cache.misses) == (1, 3)


def test_new_weights_empty_the_cache() -> None:
    extractor = CountingExtractor()
    cache = FeatureCache(max_bytes=2**24)
    images = _images(3, seed=3)
    with torch.no_grad():
        before = cache.features(extractor.module, images, LEVELS, extractor)
        next(extractor.module.parameters()).add_(0.5)  # an optimiser step works in place, like this
        after = cache.features(extractor.module, images, LEVELS, extractor)
    assert (cache.hits, cache.misses) == (0, 6)
    assert not torch.allclose(before[0], after[0])


def test_an_extractor_normalising_with_batch_statistics_is_never_cached() -> None:
    extractor = CountingExtractor()
    extractor.module = torch.nn.Sequential(extractor.module, torch.nn.BatchNorm2d(4)).train()
    cache = FeatureCache(max_bytes=2**24)
    images = _images(2, seed=6)
    with torch.no_grad():
        cache.features(extractor.module, images, LEVELS, extractor)
        cache.features(extractor.module, images, LEVELS, extractor)
        assert (cache.hits, len(cache), extractor.images_seen) == (0, 0, 4)
        extractor.module.eval()  # running statistics: features depend on the image alone again
        cache.features(extractor.module, images, LEVELS, extractor)
        cache.features(extractor.module, images, LEVELS, extractor)
    assert cache.hits == 2


def test_the_byte_budget_drops_the_least_recently_used_image() -> None:
    extractor = CountingExtractor()
    images = _images(3, seed=4)
    per_image = sum(level[0].numel() * 4 for level in extractor(images[:1]))
    cache = FeatureCache(max_bytes=2 * per_image)
    with torch.no_grad():
        cache.features(extractor.module, images[0:2], LEVELS, extractor)  # holds 0, 1
        cache.features(extractor.module, images[0:1], LEVELS, extractor)  # 0 used last
        cache.features(extractor.module, images[2:3], LEVELS, extractor)  # 2 in, 1 out
        assert len(cache) == 2
        hits = cache.hits
        cache.features(extractor.module, images[0:1], LEVELS, extractor)
        assert cache.hits == hits + 1
        cache.features(extractor.module, images[1:2], LEVELS, extractor)
        assert cache.hits == hits + 1  # image 1 was dropped
    with pytest.raises(ValueError, match="max_bytes must be >= 1, got 0"):
        FeatureCache(0)


def _net(cache_bytes: int | None) -> PyramidMVSNet:
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        value = "null" if cache_bytes is None else str(cache_bytes)
        cfg = compose("model/net/mscvp", overrides=[f"model.net.execution.feature_cache_bytes={value}"])
    torch.manual_seed(0)
    return instantiate(cfg.model.net).eval()


def _walk(height: int = 32, width: int = 40, views: int = 3, samples: int = 3):
    """Samples k of images k .. k+views-1 of one pool, with fixed cameras and depth range."""
    pool = _images(views + samples - 1, seed=5, height=height, width=width)
    k = torch.tensor([[1.2 * width, 0, width / 2], [0, 1.2 * width, height / 2], [0, 0, 1]])
    intrinsics = k.expand(1, views, 3, 3).clone()
    extrinsics = torch.eye(4).expand(1, views, 4, 4).clone()
    for v in range(1, views):
        extrinsics[:, v, 0, 3] = -15.0 * v
    depth_min = torch.tensor([400.0], dtype=torch.float64)
    for s in range(samples):
        yield pool[s : s + views].unsqueeze(0), intrinsics, extrinsics, depth_min, depth_min + 400.0


def test_the_network_with_the_cache_gives_the_same_depth_from_fewer_feature_computations() -> None:
    plain, cached = _net(None), _net(2**26)
    assert plain.feature_cache is None and cached.feature_cache is not None
    with torch.inference_mode():
        for sample in _walk():
            expected, got = plain(*sample), cached(*sample)
            assert torch.allclose(got["depth"], expected["depth"], atol=1e-3, rtol=0)
            assert torch.allclose(got["confidence"], expected["confidence"], atol=1e-5, rtol=0)
    assert (cached.feature_cache.hits, cached.feature_cache.misses) == (4, 5)


def test_training_never_uses_the_cache() -> None:
    net = _net(2**26).train()
    for sample in _walk(samples=2):
        net(*sample)["depth"].sum().backward()
    assert net.feature_cache is not None
    assert (net.feature_cache.hits, net.feature_cache.misses, len(net.feature_cache)) == (0, 0, 0)


def test_going_back_to_training_empties_the_cache() -> None:
    net = _net(2**26)
    with torch.inference_mode():
        net(*next(_walk()))
    assert net.feature_cache is not None and len(net.feature_cache) == 3
    net.eval()
    assert len(net.feature_cache) == 3
    net.train()
    assert len(net.feature_cache) == 0


def test_the_app_config_turns_the_cache_on() -> None:
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("main")
    assert cfg.model.net.execution.feature_cache_bytes == 2**29
