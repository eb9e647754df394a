"""Network components from first principles."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from mscvp_lit.models.components import (
    AUFHead,
    CostRegularizationUNet,
    EpipolarHypotheses,
    FeatureExtractor,
    GroupCorrelationCost,
    HomographyWarper,
    LevelContext,
    LongRangeRefineRegularizers,
    SharedRegularizers,
    UniformAroundDepth,
    UniformFullRange,
    VarianceBasedRange,
    image_pyramid,
    photometric_confidence,
)
from mscvp_lit.models.components.bands import balanced_band_rows
from mscvp_lit.models.components.cost_volume import VarianceCost
from mscvp_lit.models.components.features import extract_tiled
from mscvp_lit.models.components.unet import UNET_TILE_HALO, regularize_in_row_bands
from mscvp_lit.types import LevelOutput


def _texture(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Smooth RGB texture on the plane, [3, ...]."""
    return torch.stack(
        (torch.sin(0.21 * x) * torch.cos(0.17 * y), torch.cos(0.13 * x + 0.07 * y), torch.sin(0.05 * (x - y)))
    )


def _render_plane(k: torch.Tensor, centre_x: float, plane_z: float, height: int, width: int) -> torch.Tensor:
    """Image [3, h, w] of the fronto-parallel plane z = plane_z seen by a camera at (centre_x, 0, 0)."""
    y, x = torch.meshgrid(
        torch.arange(height, dtype=torch.float64), torch.arange(width, dtype=torch.float64), indexing="ij"
    )
    wx = (x - k[0, 2]) / k[0, 0] * plane_z + centre_x
    wy = (y - k[1, 2]) / k[1, 1] * plane_z
    return _texture(wx, wy).float()


def _plane_scene(height: int = 24, width: int = 32, plane_z: float = 100.0):
    k = torch.tensor([[40.0, 0, width / 2 - 0.5], [0, 40.0, height / 2 - 0.5], [0, 0, 1]])
    e_ref = torch.eye(4)
    e_src = torch.eye(4)
    e_src[0, 3] = -5.0  # source centre at x = +5
    ref = _render_plane(k.double(), 0.0, plane_z, height, width)
    src = _render_plane(k.double(), 5.0, plane_z, height, width)
    return k, e_ref, e_src, ref, src


def test_warping_plane_at_true_depth_reproduces_reference() -> None:
    k, e_ref, e_src, ref, src = _plane_scene()
    hyps = torch.tensor([[100.0]]).view(1, 1, 1, 1)
    errors = {}
    for align in (True, False):
        warper = HomographyWarper(align_corners=align)
        rot, trans = warper.projection(k[None], e_ref[None], k[None, None], e_src[None, None])
        warped = warper(src[None, None], rot, trans, hyps)  # [1, 1, 3, 1, h, w]
        # interior: the source sees these reference pixels (disparity 40 * 5 / 100 = 2 px)
        errors[align] = (warped[0, 0, :, 0, 2:-2, 4:-4] - ref[:, 2:-2, 4:-4]).abs().max().item()
    assert errors[True] < 5e-3
    assert errors[False] > 5 * errors[True]  # the official convention is half a pixel off


def test_warping_batches_all_sources_in_one_call_and_row_chunks() -> None:
    k, e_ref, e_src, _, src = _plane_scene()
    e_src2 = e_src.clone()
    e_src2[0, 3] = 3.0
    warper = HomographyWarper()
    ks = torch.stack((k, k))[None]
    rot, trans = warper.projection(k[None], e_ref[None], ks, torch.stack((e_src, e_src2))[None])
    feats = torch.stack((src, src.flip(-1)))[None]
    hyps = torch.linspace(90, 110, 5).view(1, 5, 1, 1)
    full = warper(feats, rot, trans, hyps)
    assert full.shape == (1, 2, 3, 5, 24, 32)
    for view in range(2):
        single = warper(feats[:, view : view + 1], rot[:, view : view + 1], trans[:, view : view + 1], hyps)
        assert torch.allclose(full[:, view], single[:, 0])
    rows = warper(feats, rot, trans, hyps, rows=(5, 11))
    assert torch.equal(rows, full[..., 5:11, :])


def test_variance_cost_of_identical_views_is_zero() -> None:
    ref = torch.randn(2, 16, 6, 7)
    warped = ref[:, None, :, None].expand(2, 3, 16, 4, 6, 7)
    assert VarianceCost()(ref, warped).abs().max().item() < 1e-5
    # the official quirk: the reference enters both sums as r^2
    quirk = VarianceCost(ref_squared=True)(ref, warped)
    r = ref[:, :, None]
    expected = (r**2 + 3 * r**2) / 4 - ((r**2 + 3 * r) / 4) ** 2
    assert torch.allclose(quirk, expected.expand_as(quirk), atol=1e-5)
    assert quirk.abs().max().item() > 1e-2


def test_true_variance_matches_torch_var() -> None:
    ref = torch.randn(1, 16, 3, 4)
    warped = torch.randn(1, 2, 16, 5, 3, 4)
    stack = torch.cat((ref[:, None, :, None].expand(1, 1, 16, 5, 3, 4), warped), dim=1)
    expected = stack.var(dim=1, unbiased=False)
    assert torch.allclose(VarianceCost()(ref, warped), expected, atol=1e-5)


def test_group_correlation_equals_explicit_per_group_correlation() -> None:
    ref = torch.randn(2, 16, 3, 5)
    warped = torch.randn(2, 3, 16, 4, 3, 5)
    cost = GroupCorrelationCost(groups=4)(ref, warped)
    assert cost.shape == (2, 4, 4, 3, 5)
    expected = torch.zeros_like(cost)
    for g in range(4):
        channels = slice(4 * g, 4 * g + 4)
        for view in range(3):
            expected[:, g] += (ref[:, channels, None] * warped[:, view, channels]).mean(1) / 3
    assert torch.allclose(cost, expected, atol=1e-6)
    with pytest.raises(ValueError, match="do not split into 3 groups"):
        GroupCorrelationCost(groups=3).output_channels(16)


def test_feature_extractor_and_pyramid() -> None:
    net = FeatureExtractor()
    convs = [m for m in net.modules() if isinstance(m, torch.nn.Conv2d)]
    assert [c.out_channels for c in convs] == [64, 64, 64, 32, 32, 32, 16, 16, 16]
    assert all(c.kernel_size == (3, 3) and c.bias is not None for c in convs)
    levels = image_pyramid(torch.rand(2, 3, 37, 75), 3)
    assert [tuple(x.shape[-2:]) for x in levels] == [(37, 75), (18, 37), (9, 18)]
    assert net(levels[-1]).shape == (2, 16, 9, 18)


@pytest.mark.parametrize("shape", [(8, 6, 10), (7, 9, 11)])
def test_unet_handles_even_and_odd_sizes(shape: tuple[int, int, int]) -> None:
    unet = CostRegularizationUNet(4)
    out = unet(torch.randn(2, 4, *shape))
    assert out.shape == (2, *shape)


def test_unet_sharing_policies() -> None:
    shared = SharedRegularizers(4)
    assert shared.select("long_range") is shared.select("refine")
    pair = LongRangeRefineRegularizers(4)
    assert pair.select("long_range") is not pair.select("refine")
    with pytest.raises(ValueError, match="unknown regularizer role 'middle'"):
        pair.select("middle")


def test_photometric_confidence_matches_explicit_window() -> None:
    prob = torch.softmax(torch.randn(2, 8, 3, 4) * 3, dim=1)
    conf = photometric_confidence(prob)
    for b in range(2):
        for y in range(3):
            for x in range(4):
                p = prob[b, :, y, x]
                i = int(float((p * torch.arange(8)).sum()))
                expected = p[max(i - 1, 0) : i + 3].sum()
                assert conf[b, y, x].item() == pytest.approx(expected.item(), abs=1e-6)


def _ctx(
    previous: LevelOutput | None, size=(8, 10), batch=1, dmin=400.0, dmax=1000.0, stage=1
) -> LevelContext:
    k = torch.tensor([[50.0, 0, 5], [0, 50.0, 4], [0, 0, 1]]).expand(batch, 3, 3)
    e = torch.eye(4).expand(batch, 4, 4)
    e_src = torch.eye(4).clone()
    e_src[0, 3] = -20.0
    return LevelContext(
        stage=stage,
        size=size,
        depth_min=torch.full((batch,), dmin, dtype=torch.float64),
        depth_max=torch.full((batch,), dmax, dtype=torch.float64),
        previous=previous,
        ref_intrinsics=k,
        ref_extrinsics=e,
        src_intrinsics=k[:, None],
        src_extrinsics=e_src.expand(batch, 1, 4, 4),
    )


def _peaked_previous(truth: float, spread: float = 15.0, size=(4, 5)) -> LevelOutput:
    hyps = torch.linspace(400, 1000, 48).view(1, 48, 1, 1)
    logits = -((hyps - truth) ** 2) / (2 * spread**2) * torch.ones(1, 48, *size)
    prob = torch.softmax(logits, dim=1)
    depth = (prob * hyps).sum(1)
    return LevelOutput(
        depth=depth, hypotheses=hyps.expand(1, 48, *size), prob=prob, logits=logits, strategy="dhs1"
    )


@pytest.mark.parametrize("keep_valid", [True, False])
def test_dhs2_range_contains_truth_for_peaked_distribution(keep_valid: bool) -> None:
    dhs2 = VarianceBasedRange(32, keep_valid=keep_valid)
    hyps = dhs2(_ctx(_peaked_previous(713.0)))
    assert hyps.shape == (1, 32, 8, 10)
    assert (hyps[:, 0] <= 713.0).all() and (hyps[:, -1] >= 713.0).all()
    assert (hyps[:, -1] - hyps[:, 0]).min() < 200  # a band, not the full range


def test_dhs2_default_keeps_band_valid_while_faithful_inverts() -> None:
    previous = _peaked_previous(990.0, spread=30.0)
    valid, faithful = VarianceBasedRange(32), VarianceBasedRange(32, keep_valid=False)
    for m in (valid, faithful):
        with torch.no_grad():
            m.gamma.fill_(-3.0)  # (gamma + 1) < 0: the released band inverts
    good = valid(_ctx(previous))
    bad = faithful(_ctx(previous))
    assert (good[:, 1:] - good[:, :-1] > 0).all()
    assert good.min() >= 400.0 and good.max() <= 1000.0
    assert (bad[:, -1] < bad[:, 0]).all()


def test_uniform_full_range_is_inclusive_and_per_sample() -> None:
    ctx = _ctx(None, batch=2, stage=0)
    ctx.depth_min = torch.tensor([425.0, 100.0], dtype=torch.float64)
    ctx.depth_max = torch.tensor([1065.0, 200.0], dtype=torch.float64)
    planes = UniformFullRange(48)(ctx)
    assert planes.shape == (2, 48, 1, 1)
    assert planes[0, 0].item() == 425.0 and planes[0, -1].item() == 1065.0
    assert planes[1, 0].item() == 100.0 and planes[1, -1].item() == 200.0
    assert torch.allclose(planes[0, 1] - planes[0, 0], torch.tensor(640 / 47))


def test_uniform_around_depth_uses_stage_range_and_stays_inside() -> None:
    previous = _peaked_previous(700.0)
    strategy = UniformAroundDepth(8, ranges=[40.0, 20.0])
    band = strategy(_ctx(previous, stage=2))
    assert torch.allclose(band[:, -1] - band[:, 0], torch.tensor(20.0))
    edge = strategy(_ctx(_peaked_previous(999.0, spread=2.0), stage=1))
    assert edge.max() <= 1000.0 + 1e-3 and torch.allclose(
        edge[:, -1] - edge[:, 0], torch.tensor(40.0), atol=1e-3
    )
    with pytest.raises(ValueError, match="num_hypotheses must be >= 2"):
        UniformAroundDepth(1, ranges=[4.0])


def test_dhs3_fixed_interval_in_training_geometric_in_eval() -> None:
    previous = _peaked_previous(600.0, size=(4, 5))
    dhs3 = EpipolarHypotheses(8, train_interval=6.8085)
    dhs3.train()
    hyps = dhs3(_ctx(previous))
    steps = hyps[:, 1:] - hyps[:, :-1]
    assert torch.allclose(steps, torch.tensor(6.8085), atol=1e-3)
    assert torch.allclose(hyps[:, 4], F.interpolate(previous["depth"][None], size=(8, 10), mode="bicubic")[0])
    # horizontal baseline b = 20, focal f = 50: disparity f b / d; one pixel towards +x in the source
    # (the source sits at +x) lowers the disparity by 1, i.e. depth f b / (f b / d - 1)
    d = hyps[:, 4].mean().item()
    expected = 1000.0 / (1000.0 / d - 1.0) - d
    # (the official solver is singular for this horizontal geometry; least squares without clamping)
    unclamped = EpipolarHypotheses(8, keep_valid=False).eval()
    geo = unclamped(_ctx(previous))
    assert (geo[:, 1] - geo[:, 0]).mean().item() == pytest.approx(expected, rel=1e-3)
    # the default keeps the band inside [400, 1000]: 7 intervals of ~900 do not fit, so the spacing
    # shrinks to the range / 7 and the band covers the whole range
    dhs3.eval()
    valid = dhs3(_ctx(previous))
    assert torch.allclose(valid[:, 1] - valid[:, 0], torch.tensor(600.0 / 7), rtol=1e-4)
    assert valid.min() >= 400.0 - 1e-3 and valid.max() <= 1000.0 + 1e-3


def test_auf_head_shapes_and_sigma() -> None:
    head = AUFHead(32)
    convs = [m for m in head.modules() if isinstance(m, torch.nn.Conv2d)]
    assert [(c.in_channels, c.out_channels, c.kernel_size, c.bias) for c in convs] == [
        (32, 10, (3, 3), None),
        (10, 1, (1, 1), None),
    ]
    f, sigma = head(torch.randn(2, 32, 5, 6))
    assert f.shape == sigma.shape == (2, 5, 6)
    assert torch.allclose(sigma, 5 * (1 * (1 - f) + 1))
    with pytest.raises(ValueError, match="expects 32 hypotheses, got 8"):
        head(torch.randn(1, 8, 4, 4))


def test_tiled_feature_extraction_equals_direct_call() -> None:
    net = FeatureExtractor()
    images = torch.rand(2, 3, 23, 17)
    with torch.no_grad():
        direct = net(images)
        tiled = extract_tiled(net, images, max_pixels=17 * 4)
    assert torch.allclose(tiled, direct, atol=1e-5)


def _unet_with_running_stats(in_channels: int = 4) -> CostRegularizationUNet:
    torch.manual_seed(0)
    unet = CostRegularizationUNet(in_channels)
    for m in unet.modules():
        if isinstance(m, torch.nn.BatchNorm3d):
            m.running_mean.normal_(0, 0.1)
            m.running_var.uniform_(0.5, 1.5)
            m.weight.data.uniform_(0.8, 1.2)
            m.bias.data.uniform_(-0.1, 0.1)
    return unet.eval()


def test_unet_folded_batch_norm_inference_matches_eval_batch_norm() -> None:
    unet = _unet_with_running_stats()
    volume = torch.randn(1, 4, 8, 6, 10)
    with torch.enable_grad():  # with gradients the BatchNorm layers run as modules
        reference = unet(volume).detach()
    with torch.no_grad():  # without, they are folded into the convolutions
        folded = unet(volume)
    assert torch.allclose(folded, reference, atol=1e-5)


@pytest.mark.parametrize("grad", [False, True])
def test_unet_channels_last_matches_contiguous(grad: bool) -> None:
    unet = _unet_with_running_stats()
    volume = torch.randn(1, 4, 6, 10, 12)  # depth is not the smallest axis: no reordering
    thin = torch.randn(1, 4, 4, 10, 12)  # the reordered path
    with torch.set_grad_enabled(grad):
        for vol in (volume, thin):
            direct = unet(vol)
            cl = unet(vol, channels_last=True)
            assert cl.shape == direct.shape == (1, *vol.shape[2:])
            assert torch.allclose(cl, direct, atol=1e-5)


def test_tiled_channels_last_feature_extraction_equals_direct_call() -> None:
    net = FeatureExtractor()
    images = torch.rand(2, 3, 23, 17)
    with torch.no_grad():
        direct = net(images)
        tiled = extract_tiled(net, images, max_pixels=17 * 4, channels_last=True)
        whole = extract_tiled(net, images, max_pixels=None, channels_last=True)
    assert tiled.is_contiguous() and whole.is_contiguous()
    assert torch.allclose(tiled, direct, atol=1e-5)
    assert torch.allclose(whole, direct, atol=1e-5)


def test_unet_row_bands_equal_direct_call() -> None:
    torch.manual_seed(0)
    unet = CostRegularizationUNet(4).eval()
    volume = torch.randn(1, 4, 4, 75, 6)  # odd height: four bands of 24 rows, the last one odd
    with torch.no_grad():
        direct = unet(volume)
        banded = regularize_in_row_bands(unet, volume, max_elements=16 * 4 * 6 * 88)
    assert banded.shape == direct.shape
    assert torch.allclose(banded, direct, atol=1e-5)


def test_unet_halo_covers_the_receptive_field() -> None:
    """A change in one input row reaches fewer output rows each side than the row bands' halo."""
    torch.manual_seed(0)
    unet = CostRegularizationUNet(4).eval()
    volume = torch.randn(1, 4, 4, 96, 8)
    changed = volume.clone()
    changed[:, :, :, 48] += 10.0
    with torch.no_grad():
        moved = (unet(changed) - unet(volume)).abs().amax(dim=(0, 1, 3)) > 0
    rows = moved.nonzero().flatten()
    radius = max(48 - int(rows.min()), int(rows.max()) - 48)
    assert 0 < radius < UNET_TILE_HALO


@pytest.mark.parametrize(
    ("height", "max_rows", "multiple", "expected"),
    [
        (512, 409, 1, 256),  # two equal bands instead of 409 + 103
        (512, 361, 2, 256),
        (1184, 115, 2, 108),  # 11 bands
        (10, 3, 1, 3),  # 4 bands: 3, 3, 3, 1
        (5, 10, 1, 5),  # no banding
        (7, 1, 2, 2),  # never below the multiple
    ],
)
def test_balanced_band_rows(height: int, max_rows: int, multiple: int, expected: int) -> None:
    rows = balanced_band_rows(height, max_rows, multiple)
    assert rows == expected
    assert rows % multiple == 0
    bands = -(-height // rows)
    assert bands == -(-height // max(max_rows // multiple * multiple, multiple))  # as few bands as allowed
