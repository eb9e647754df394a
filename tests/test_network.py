"""PyramidMVSNet: configs, any size / level count / batch / source count, validation, gradients."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from mscvp_lit.geometry import pyramid_sizes
from mscvp_lit.models.components import (
    EpipolarHypotheses,
    FeatureExtractor,
    GroupCorrelationCost,
    LongRangeRefineRegularizers,
    UniformFullRange,
    VarianceBasedRange,
)
from mscvp_lit.models.execution import ExecutionSettings
from mscvp_lit.models.network import PyramidMVSNet
from mscvp_lit.models.plan import HypothesisPlan, LevelPlan

CONF = Path(__file__).resolve().parents[1] / "conf"
NETS = ["mscvp", "cvp", "cvp_official", "mscvp_official"]
PLANS = ["cvp", "mscvp", "dhs1", "dhs1_dhs2", "dhs1_dhs3", "dhs1_dhs2_dhs3"]


def _net(name: str = "mscvp", overrides: list[str] | None = None) -> PyramidMVSNet:
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(f"model/net/{name}", overrides=overrides or [])
    torch.manual_seed(0)
    return instantiate(cfg.model.net)


def _batch(
    batch: int = 1, views: int = 3, height: int = 24, width: int = 32, dmin=(400.0,), span: float = 400.0
):
    gen = torch.Generator().manual_seed(1)
    images = torch.rand(batch, views, 3, height, width, generator=gen)
    k = torch.tensor([[1.2 * width, 0, width / 2], [0, 1.2 * width, height / 2], [0, 0, 1]])
    intrinsics = k.expand(batch, views, 3, 3).clone()
    extrinsics = torch.eye(4).expand(batch, views, 4, 4).clone()
    for v in range(1, views):
        extrinsics[:, v, 0, 3] = -15.0 * v
        extrinsics[:, v, 1, 3] = 4.0 * v
    depth_min = torch.tensor(list(dmin) * (batch // len(dmin)), dtype=torch.float64)
    return images, intrinsics, extrinsics, depth_min, depth_min + span


@pytest.mark.parametrize("name", NETS)
def test_net_configs_instantiate_and_run(name: str) -> None:
    net = _net(name).eval()
    with torch.no_grad():
        out = net(*_batch())
    assert out["depth"].shape == out["confidence"].shape == (1, 24, 32)
    # coarsest first, as the plan
    assert [lv["depth"].shape[-2:] for lv in out["levels"]] == [(6, 8), (12, 16), (24, 32)]
    assert out["levels"][0]["strategy"] == "dhs1" and out["levels"][0]["hypotheses"].shape == (1, 48, 6, 8)
    assert out["depth"] is out["levels"][-1]["depth"]
    assert torch.isfinite(out["depth"]).all()
    conf = out["confidence"]
    assert (conf >= 0).all() and (conf <= 1 + 1e-6).all()
    if "mscvp" in name:
        assert out["levels"][1]["strategy"] == "dhs2" and "auf_sigma" in out["levels"][1]
    else:
        assert "auf_confidence" not in out["levels"][1]


@pytest.mark.parametrize("plan", PLANS)
def test_plan_options_compose(plan: str) -> None:
    net = _net("mscvp", [f"model/net/plan={plan}"])
    assert len(net.plan) >= 2
    assert net.plan.entry(0).strategy.num_hypotheses == 48


def test_odd_sizes_and_six_levels() -> None:
    net = _net("mscvp").eval()
    images, k, e, dmin, dmax = _batch(height=67, width=99)
    with torch.no_grad():
        out = net(images, k, e, dmin, dmax, num_levels=6)
    sizes = pyramid_sizes(67, 99, 6)
    assert sizes[-1] == (2, 3)
    assert [tuple(lv["depth"].shape[-2:]) for lv in out["levels"]] == sizes[::-1]
    assert [lv["strategy"] for lv in out["levels"]] == ["dhs1", "dhs2"] + ["dhs3"] * 4
    assert ["auf_sigma" in lv for lv in out["levels"]] == [False, True] + [False] * 4
    assert torch.isfinite(out["depth"]).all()


def test_batch_of_two_with_different_depth_ranges() -> None:
    net = _net("mscvp").eval()
    images, k, e, dmin, dmax = _batch(batch=2, dmin=(400.0, 1500.0), span=300.0)
    with torch.no_grad():
        out = net(images, k, e, dmin, dmax)
        single = net(images[1:], k[1:], e[1:], dmin[1:], dmax[1:])
    coarse = out["levels"][0]["hypotheses"]
    assert coarse[0, 0, 0, 0].item() == 400.0 and coarse[0, -1, 0, 0].item() == 700.0
    assert coarse[1, 0, 0, 0].item() == 1500.0 and coarse[1, -1, 0, 0].item() == 1800.0
    band = out["levels"][1]["hypotheses"]
    assert band[1].min() >= 1500.0 and band[1].max() <= 1800.0  # DHS2 default keeps the band valid
    assert torch.allclose(out["depth"][1], single["depth"][0], atol=1e-3)


def test_single_source_view() -> None:
    net = _net("cvp").eval()
    with torch.no_grad():
        out = net(*_batch(views=2))
    assert torch.isfinite(out["depth"]).all()
    with pytest.raises(ValueError, match="at least one source view"):
        net(*_batch(views=1))


def test_gradients_reach_dhs2_and_auf_scalars() -> None:
    net = _net("mscvp").train()
    out = net(*_batch(height=16, width=20))
    band = out["levels"][1]
    loss = band["depth"].mean() + band["auf_sigma"].mean() + out["depth"].mean()
    loss.backward()
    dhs2 = net.plan.entry(1).strategy
    for name, param in [
        ("gamma", dhs2.gamma),
        ("beta", dhs2.beta),
        ("alpha_c", net.auf.alpha_c),
        ("beta_c", net.auf.beta_c),
    ]:
        assert param.grad is not None and param.grad.abs().item() > 0, name


def test_row_chunked_cost_volume_matches_full() -> None:
    net = _net("mscvp").eval()
    batch = _batch(height=16, width=20)
    with torch.no_grad():
        full = net(*batch)
        net.execution = dataclasses.replace(net.execution, max_warp_elements=3000)
        chunked = net(*batch)
    for a, b in zip(full["levels"], chunked["levels"]):
        assert torch.allclose(a["depth"], b["depth"], atol=1e-4)


def _plan(*entries: LevelPlan) -> HypothesisPlan:
    return HypothesisPlan(list(entries))


def _build(plan: HypothesisPlan, num_levels: int = 3, **options: Any) -> PyramidMVSNet:
    return PyramidMVSNet(
        feature=FeatureExtractor(),
        cost_volume=GroupCorrelationCost(4),
        regularizers=LongRangeRefineRegularizers,
        plan=plan,
        num_levels=num_levels,
        **options,
    )


def test_constructor_validates_plan() -> None:
    coarse = LevelPlan(UniformFullRange(48), regularizer="long_range")
    refine = LevelPlan(EpipolarHypotheses(8), regularizer="refine")
    with pytest.raises(ValueError, match="the plan has 3 levels but num_levels is 2"):
        _build(
            _plan(coarse, LevelPlan(VarianceBasedRange(32), regularizer="long_range"), refine), num_levels=2
        )
    with pytest.raises(ValueError, match="unknown regularizer role 'middle'"):
        LevelPlan(EpipolarHypotheses(8), regularizer="middle")
    with pytest.raises(ValueError, match="num_hypotheses must be >= 2, got 1"):
        UniformFullRange(1)
    with pytest.raises(ValueError, match="num_levels must be >= 1, got 0"):
        _build(_plan(coarse), num_levels=0)
    net = _build(_plan(coarse, refine), num_levels=3)
    with pytest.raises(ValueError, match="num_levels=1 is smaller than the plan's 2 levels"):
        net(*_batch(), num_levels=1)


def test_plan_stages_by_name_keep_the_stage_order() -> None:
    """The config form names stages stage1, stage2, ...: the order is the numbers', not the keys'."""
    stages = {
        "stage2": {"strategy": EpipolarHypotheses(8), "regularizer": "refine"},
        "stage1": {"strategy": UniformFullRange(48), "regularizer": "long_range"},
    }
    plan = HypothesisPlan(stages)
    assert [type(e.strategy).__name__ for e in plan.levels] == ["UniformFullRange", "EpipolarHypotheses"]
    with pytest.raises(ValueError, match=r"named stage1, stage2, .* got 'fine'"):
        HypothesisPlan({"stage1": stages["stage1"], "fine": stages["stage2"]})
    with pytest.raises(ValueError, match=r"stage1..stage2 without gaps"):
        HypothesisPlan({"stage1": stages["stage1"], "stage3": stages["stage2"]})


def test_memory_formats_give_the_same_depth() -> None:
    batch = _batch(height=32, width=40)
    depths = {}
    for fmt in ("contiguous", "channels_last", "auto"):
        net = _net("mscvp", [f"model.net.execution.memory_format={fmt}"]).eval()
        assert net.execution.channels_last(torch.device("cpu")) == (fmt != "contiguous")
        with torch.no_grad():
            depths[fmt] = net(*batch)["depth"]
    assert torch.allclose(depths["channels_last"], depths["contiguous"], atol=1e-3)
    assert torch.equal(depths["auto"], depths["channels_last"])


def test_bf16_inference_dtype_stays_close_to_float32_and_returns_float32() -> None:
    batch = _batch(height=32, width=40)
    net = _net("mscvp").eval()
    with torch.no_grad():
        reference = net(*batch)
        net.execution = dataclasses.replace(net.execution, inference_dtype="bfloat16")
        reduced = net(*batch)
    assert reduced["depth"].dtype == reduced["levels"][-1]["prob"].dtype == torch.float32
    assert reduced["levels"][-1]["logits"].dtype == torch.bfloat16  # the UNets did run in bf16
    deviation = (reduced["depth"] - reference["depth"]).abs()
    assert deviation.max() > 0 and deviation.median() < 0.5  # mm, on a 400 mm range
    # with gradients (training) the option does nothing: precision is the trainer's
    with torch.enable_grad():
        trained = net(*batch)
    assert trained["levels"][-1]["logits"].dtype == torch.float32


def test_network_options_are_validated() -> None:
    plan = _plan(LevelPlan(UniformFullRange(48), regularizer="long_range"))
    with pytest.raises(ValueError, match=r"memory_format must be one of .* got 'nhwc'"):
        _build(plan, execution={"memory_format": "nhwc"})
    with pytest.raises(ValueError, match=r"inference_dtype must be one of .* got 'int8'"):
        _build(plan, execution=ExecutionSettings(inference_dtype="int8"))
    with pytest.raises(ValueError, match=r"max_unet_elements must be a positive integer or null, got 0"):
        ExecutionSettings(max_unet_elements=0)
    net = _build(plan)
    with pytest.raises(ValueError, match=r"batchnorm must be one of .* got 'train'"):
        net(*_batch(), batchnorm="train")
    with pytest.raises(ValueError, match=r'batchnorm="running" needs the network in eval mode'):
        net.train()(*_batch(), batchnorm="running")


def test_warping_geometry_ignores_an_ambient_bf16_autocast() -> None:
    """Under autocast the sampling grid is still computed in float32 (bf16 would shift it by pixels)."""
    height, width = 300, 400  # coordinates above 256 are not integers in bf16
    _, intrinsics, extrinsics, _, _ = _batch(views=2, height=height, width=width)
    angle = torch.tensor(0.05)
    extrinsics[:, 1, 0, 0] = extrinsics[:, 1, 2, 2] = torch.cos(angle)
    extrinsics[:, 1, 0, 2] = torch.sin(angle)
    extrinsics[:, 1, 2, 0] = -torch.sin(angle)
    net = _net("mscvp").eval()
    args = (intrinsics[:, 0], extrinsics[:, 0], intrinsics[:, 1:], extrinsics[:, 1:])
    features = torch.rand(1, 1, 2, height, width)
    planes = torch.linspace(400.0, 800.0, 3, dtype=torch.float64).view(1, 3, 1, 1)
    with torch.no_grad():
        reference = net.warping(features, *net.warping.projection(*args), planes)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            warped = net.warping(features, *net.warping.projection(*args), planes)
    assert torch.allclose(warped.float(), reference, atol=1e-5)


def test_compile_hot_paths_marks_the_heavy_modules_and_keeps_the_state_dict_keys() -> None:
    net = _net("mscvp")
    keys = list(net.state_dict())
    names = net.compile_hot_paths()
    assert names == ["feature", "regularizers.long_range", "regularizers.refine"]
    assert all(net.get_submodule(name)._compiled_call_impl is not None for name in names)
    assert list(net.state_dict()) == keys


@pytest.mark.slow
def test_compiled_network_matches_eager() -> None:
    """Compiles with inductor (needs a C++ compiler; about a minute on 2 CPU cores)."""
    net = _net("mscvp").eval()
    batch = _batch(height=32, width=40)
    with torch.no_grad():
        eager = net(*batch)["depth"]
        net.compile_hot_paths()
        compiled = net(*batch)["depth"]
    assert torch.allclose(compiled, eager, atol=1e-3)


def _randomise_batchnorm(net: torch.nn.Module) -> None:
    gen = torch.Generator().manual_seed(3)
    for m in net.modules():
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.running_mean.normal_(0.0, 0.3, generator=gen)
            m.running_var.uniform_(0.5, 1.5, generator=gen)


def test_batch_statistics_batchnorm_uses_each_volume_and_keeps_running_stats() -> None:
    """batchnorm="batch" (model.test_batchnorm=batch): every BatchNorm normalises with its input's statistics (as a network
    left in train mode does), whole volumes even where inference would band the UNet, and no running
    statistic changes."""
    net = _net("cvp").eval()
    _randomise_batchnorm(net)
    before = {k: v.clone() for k, v in net.state_dict().items()}
    batch = _batch(height=40, width=48)
    with torch.no_grad():
        running = net(*batch)
        # would band the finest UNet into rows
        net.execution = dataclasses.replace(net.execution, max_unet_elements=16 * 8 * 60 * 48)
        banded_request = net(*batch, batchnorm="batch")
        assert not any(m.training for m in net.modules() if isinstance(m, torch.nn.BatchNorm3d))
        # the reference: a network in train mode (batch statistics), but eval-mode hypotheses
        reference_net = _net("cvp").eval()
        reference_net.load_state_dict(before)
        for m in reference_net.modules():
            if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
                m.train()
        reference = reference_net(*batch)
    for key, value in net.state_dict().items():
        assert torch.equal(value, before[key]), key
    torch.testing.assert_close(banded_request["depth"], reference["depth"], rtol=0, atol=1e-3)
    assert (banded_request["depth"] - running["depth"]).abs().max() > 1.0  # the mode matters


class _RowMixingCost(GroupCorrelationCost):
    """A cost volume that mixes rows (a vertical running sum): row bands would change it."""

    row_local = False

    def forward(self, ref_feature: torch.Tensor, warped: torch.Tensor) -> torch.Tensor:
        return super().forward(ref_feature, warped).cumsum(dim=3)


def test_warp_chunking_only_for_row_local_cost_volumes() -> None:
    net = _net("mscvp").eval()
    batch = _batch(height=16, width=20)
    net.cost_volume = _RowMixingCost(groups=4)
    with torch.no_grad():
        whole = net(*batch)["depth"]
        net.execution = dataclasses.replace(net.execution, max_warp_elements=3000)
        limited = net(*batch)["depth"]
        _RowMixingCost.row_local = True  # pretend it is row-local: the bands now change the result
        try:
            wrong = net(*batch)["depth"]
        finally:
            _RowMixingCost.row_local = False
    torch.testing.assert_close(limited, whole, rtol=0, atol=1e-4)
    assert (wrong - whole).abs().max() > 1e-2
